//! The camera models' rays checked by an independent implementation: OpenCV
//! (`opencv-python-headless`), named by `PUSHDRAG_PYTHON`: `cv2.undistortPoints` iterated to
//! convergence for plumb_bob and rational_polynomial, `cv2.fisheye.undistortPoints` for
//! equidistant, and `cv2.projectPoints` of the normalized pixel for Inverse Brown Conrady (its
//! formula runs from the pixel to the ray). Every 7th pixel of each image, and every ray
//! projected back by `cv2.projectPoints` / `cv2.fisheye.projectPoints`. By hand:
//! `PUSHDRAG_PYTHON=V/bin/python cargo test --test camera_models -- --ignored`.

use pushdrag::perception::camera_model::{CameraModel, RayTable};
use serde_json::json;
use std::process::Command;

const CHECK: &str = r#"
import json, sys
import numpy as np
import cv2
cases = json.load(open(sys.argv[1]))
worst_ray = 0.0
worst_pixel = 0.0
for case in cases:
    K = np.array(case["k"], dtype=np.float64).reshape(3, 3)
    D = np.array(case["d"], dtype=np.float64)
    pixels = np.array(case["pixels"], dtype=np.float64).reshape(-1, 1, 2)
    ours = np.array(case["rays"], dtype=np.float64).reshape(-1, 2)
    model = case["model"]
    if model in ("plumb_bob", "rational_polynomial", "Brown Conrady"):
        criteria = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 200, 1e-12)
        theirs = cv2.undistortPoints(pixels, K, D, criteria=criteria).reshape(-1, 2)
        object_points = np.hstack([ours, np.ones((len(ours), 1))]).reshape(-1, 1, 3)
        back, _ = cv2.projectPoints(object_points, np.zeros(3), np.zeros(3), K, D)
    elif model == "equidistant":
        criteria = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 100, 1e-14)
        theirs = cv2.fisheye.undistortPoints(pixels, K, D, criteria=criteria).reshape(-1, 2)
        finite = np.nan_to_num(ours, nan=0.0)
        object_points = np.hstack([finite, np.ones((len(ours), 1))]).reshape(-1, 1, 3)
        back, _ = cv2.fisheye.projectPoints(object_points, np.zeros(3), np.zeros(3), K, D)
    elif model == "Inverse Brown Conrady":
        normalized = (pixels.reshape(-1, 2) - K[:2, 2]) / np.array([K[0, 0], K[1, 1]])
        object_points = np.hstack([normalized, np.ones((len(ours), 1))]).reshape(-1, 1, 3)
        theirs, _ = cv2.projectPoints(object_points, np.zeros(3), np.zeros(3), np.eye(3), D)
        theirs = theirs.reshape(-1, 2)
        back = None
    else:
        raise SystemExit("unknown model " + model)
    # Where we give no ray, the pixel must lie past the fisheye's widest view (its theta_d
    # at 90 degrees, or where theta_d stops growing); nowhere else.
    missing = np.isnan(ours[:, 0])
    if model == "equidistant":
        theta = np.linspace(0.0, np.pi / 2, 100001)[1:-1]
        theta_d = theta * (1 + D[0] * theta**2 + D[1] * theta**4 + D[2] * theta**6 + D[3] * theta**8)
        growing = np.diff(theta_d) > 0
        end = len(theta_d) if growing.all() else int(np.argmin(growing))
        widest = float(np.max(theta_d[: end + 1]))
        normalized = (pixels.reshape(-1, 2) - K[:2, 2]) / np.array([K[0, 0], K[1, 1]])
        radius = np.hypot(normalized[:, 0], normalized[:, 1])
        clear = np.abs(radius - widest) > 1e-4
        assert (missing[clear] == (radius[clear] >= widest)).all(), "rays missing where the lens sees"
        print(f"equidistant: {int(missing.sum())} of {len(missing)} pixels past the view", file=sys.stderr)
    else:
        assert not missing.any(), f"{model}: {int(missing.sum())} pixels without a ray"
    seen = ~missing
    ours = ours[seen]
    theirs = theirs[seen]
    if back is not None:
        back = back.reshape(-1, 2)[seen]
        pixels = pixels.reshape(-1, 2)[seen]
    # At range R a ray error moves the point by R |d ray| / sqrt(1 + |ray|^2).
    ray_error = float(np.max(np.hypot(*(theirs - ours).T) / np.sqrt(1 + np.sum(ours**2, axis=1))))
    assert np.isfinite(ray_error), model
    worst_ray = max(worst_ray, ray_error)
    if back is not None:
        pixel_error = float(np.max(np.abs(back - pixels)))
        worst_pixel = max(worst_pixel, pixel_error)
    print(f"{model} {case['d']}: largest ray difference {ray_error:.2e} (per metre of range)", file=sys.stderr)
# 1e-5 is ten micrometres at a metre's range; rays are stored as f32.
assert worst_ray < 1e-5, worst_ray
assert worst_pixel < 0.01, worst_pixel
print(f"ok {worst_ray:.2e} {worst_pixel:.2e}")
"#;

#[test]
#[ignore = "needs PUSHDRAG_PYTHON with opencv-python-headless and numpy; run with --ignored"]
fn opencv_finds_the_rays_we_find() {
    let python = std::env::var_os("PUSHDRAG_PYTHON")
        .expect("set PUSHDRAG_PYTHON to a python with opencv-python-headless");
    // A D435-like colour camera, an Azure Kinect-like one and a fisheye.
    let d435 = [615.0, 0.0, 424.0, 0.0, 615.0, 240.0, 0.0, 0.0, 1.0];
    let kinect = [505.0, 0.0, 322.0, 0.0, 505.5, 331.0, 0.0, 0.0, 1.0];
    let fisheye = [285.0, 0.0, 424.0, 0.0, 285.0, 400.0, 0.0, 0.0, 1.0];
    let cases = [
        (
            "plumb_bob",
            vec![-0.0553, 0.0642, 0.0005, -0.0007, -0.0203],
            d435,
            848,
            480,
        ),
        (
            "Brown Conrady",
            vec![0.12, -0.25, 0.001, 0.0015, 0.09],
            d435,
            848,
            480,
        ),
        (
            "rational_polynomial",
            vec![0.52, -2.68, 0.0007, -0.0002, 1.55, 0.40, -2.50, 1.47],
            kinect,
            640,
            576,
        ),
        (
            "equidistant",
            vec![-0.0053, 0.0418, -0.0381, 0.0061],
            fisheye,
            848,
            800,
        ),
        (
            "Inverse Brown Conrady",
            vec![-0.0553, 0.0642, 0.0005, -0.0007, -0.0203],
            d435,
            848,
            480,
        ),
    ];
    let mut documents = Vec::new();
    for (name, d, k, width, height) in cases {
        let model = CameraModel::from_camera_info(name, &d, &k, width, height).expect("model");
        let table = RayTable::new(&model).unwrap_or_else(|e| panic!("{name}: {e}"));
        let mut pixels = Vec::new();
        let mut rays = Vec::new();
        for v in (0..height).step_by(7).chain([height - 1]) {
            for u in (0..width).step_by(7).chain([width - 1]) {
                let ray = table.ray(u, v).expect("inside the image");
                pixels.push([f64::from(u), f64::from(v)]);
                rays.push([f64::from(ray[0]), f64::from(ray[1])]);
            }
        }
        documents.push(json!({
            "model": name, "d": d, "k": k, "pixels": pixels, "rays": rays,
        }));
    }
    let folder = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("camera-models");
    std::fs::create_dir_all(&folder).expect("folder");
    let cases_path = folder.join("cases.json");
    std::fs::write(&cases_path, serde_json::to_vec(&documents).expect("json")).expect("write");
    let output = Command::new(python)
        .arg("-c")
        .arg(CHECK)
        .arg(&cases_path)
        .output()
        .expect("python runs");
    assert!(
        output.status.success(),
        "OpenCV disagrees: {}{}",
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    );
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(stdout.starts_with("ok "), "{stdout}");
    eprint!("{}", String::from_utf8_lossy(&output.stderr));
}
