//! Rates, percentiles and the "missing" rules.

use super::*;

const SECOND: u64 = 1_000_000_000;

fn counter(schema: &str, arrivals: &[u64]) -> TopicCounter {
    let mut counter = TopicCounter::new(schema, 0);
    for at in arrivals {
        counter.count(100, *at);
    }
    counter
}

#[test]
fn a_rate_is_measured_over_the_last_seconds_of_arrivals() {
    let at_30_hz: Vec<u64> = (0..31).map(|n| n * SECOND / 30).collect();
    let counter = counter("sensor_msgs/msg/Image", &at_30_hz);
    let rate = counter.rate_hz(SECOND).expect("a rate");
    assert!((rate - 30.0).abs() < 1e-6, "{rate}");
    // Silent for longer than the window: no rate.
    assert_eq!(counter.rate_hz(10 * SECOND), None);
    assert_eq!(counter.messages, 31);
    assert_eq!(counter.bytes, 3100);
}

#[test]
fn latency_percentiles_are_nearest_rank() {
    let mut samples = LatencySamples::default();
    assert_eq!(samples.summary().p50_ms, None);
    for ms in 1..=100u64 {
        samples.add(ms * 1_000_000);
    }
    let summary = samples.summary();
    assert_eq!(summary.p50_ms, Some(50.0));
    assert_eq!(summary.p99_ms, Some(99.0));
    assert_eq!(summary.samples, 100);
}

fn topics(entries: &[(&str, &str, u64)]) -> BTreeMap<String, TopicCounter> {
    entries
        .iter()
        .map(|(name, schema, messages)| {
            let arrivals: Vec<u64> = (0..*messages).map(|n| SECOND + n).collect();
            (name.to_string(), counter(schema, &arrivals))
        })
        .collect()
}

#[test]
fn a_graph_without_a_camera_says_so() {
    let missing = missing(&BTreeMap::new(), None, SECOND);
    assert_eq!(
        missing,
        ["no depth image or PointCloud2 topic on the graph: is the camera driver running?"]
    );
}

#[test]
fn a_depth_image_without_its_own_camera_info_is_named() {
    let graph = topics(&[
        (
            "/camera/camera/depth/image_rect_raw",
            "sensor_msgs/msg/Image",
            3,
        ),
        // Another camera's camera_info is not the depth image's.
        (
            "/camera/camera/color/camera_info",
            "sensor_msgs/msg/CameraInfo",
            3,
        ),
        ("/camera/camera/color/image_raw", "sensor_msgs/msg/Image", 3),
        ("/tf_static", "tf2_msgs/msg/TFMessage", 1),
        ("/detections", "vision_msgs/msg/Detection3DArray", 3),
    ]);
    assert_eq!(
        missing(&graph, None, SECOND),
        ["no camera_info on /camera/camera/depth: is the camera driver running?"]
    );
}

#[test]
fn a_full_camera_lacks_nothing_until_a_topic_falls_silent() {
    let graph = topics(&[
        (
            "/camera/camera/aligned_depth_to_color/image_raw/compressedDepth",
            "sensor_msgs/msg/CompressedImage",
            3,
        ),
        (
            "/camera/camera/aligned_depth_to_color/camera_info",
            "sensor_msgs/msg/CameraInfo",
            3,
        ),
        (
            "/camera/camera/color/image_raw/compressed",
            "sensor_msgs/msg/CompressedImage",
            3,
        ),
        ("/tf", "tf2_msgs/msg/TFMessage", 3),
        ("/detections", "vision_msgs/msg/Detection3DArray", 3),
    ]);
    assert_eq!(missing(&graph, None, SECOND), Vec::<String>::new());
    let later = missing(&graph, None, 5 * SECOND);
    assert!(
        later
            .iter()
            .any(|m| m == "/camera/camera/color/image_raw/compressed: nothing for 4 s"),
        "{later:?}"
    );
}

#[test]
fn no_colour_no_tf_no_detections_are_each_named() {
    let graph = topics(&[
        ("/cam/depth/image", "sensor_msgs/msg/Image", 3),
        ("/cam/depth/camera_info", "sensor_msgs/msg/CameraInfo", 0),
    ]);
    let said = missing(&graph, None, SECOND);
    assert_eq!(
        said,
        [
            "/cam/depth/camera_info has sent nothing yet: /cam/depth/image cannot be \
             deprojected without it",
            "no colour image topic: the cloud is planned uncoloured",
            "no TF (/tf_static, /tf): the cloud is taken to be in the RoI frame already",
            "no vision_msgs/msg/Detection3DArray topic: the frames have no detections",
        ]
    );
}
