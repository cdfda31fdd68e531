//! The message definitions a bag carries beside its messages, so that other tools (rosbag2,
//! rosbags, Foxglove) can decode what pushdrag writes: ROS 2 `ros2msg` texts for MCAP schemas,
//! ROS 1 texts and md5 sums for `.bag` connection records. Each is the main message's fields,
//! then every message it uses after a `MSG:` line.

const SEPARATOR: &str =
    "================================================================================\n";

fn with_dependencies(main: &str, dependencies: &[(&str, &str)]) -> String {
    let mut text = main.to_owned();
    for (name, fields) in dependencies {
        text.push_str(SEPARATOR);
        text.push_str(&format!("MSG: {name}\n{fields}"));
    }
    text
}

const ROS2_HEADER: (&str, &str) = (
    "std_msgs/Header",
    "builtin_interfaces/Time stamp\nstring frame_id\n",
);
const ROS2_TIME: (&str, &str) = ("builtin_interfaces/Time", "int32 sec\nuint32 nanosec\n");
const ROS1_HEADER: (&str, &str) = (
    "std_msgs/Header",
    "uint32 seq\ntime stamp\nstring frame_id\n",
);
const VECTOR3: (&str, &str) = ("geometry_msgs/Vector3", "float64 x\nfloat64 y\nfloat64 z\n");
const QUATERNION: (&str, &str) = (
    "geometry_msgs/Quaternion",
    "float64 x\nfloat64 y\nfloat64 z\nfloat64 w\n",
);
const POINT: (&str, &str) = ("geometry_msgs/Point", "float64 x\nfloat64 y\nfloat64 z\n");
const POSE: (&str, &str) = (
    "geometry_msgs/Pose",
    "geometry_msgs/Point position\ngeometry_msgs/Quaternion orientation\n",
);
const POSE_STAMPED: (&str, &str) = (
    "geometry_msgs/PoseStamped",
    "std_msgs/Header header\ngeometry_msgs/Pose pose\n",
);
const PATH: &str = "std_msgs/Header header\ngeometry_msgs/PoseStamped[] poses\n";
const TRANSFORM: (&str, &str) = (
    "geometry_msgs/Transform",
    "geometry_msgs/Vector3 translation\ngeometry_msgs/Quaternion rotation\n",
);
const TRANSFORM_STAMPED: (&str, &str) = (
    "geometry_msgs/TransformStamped",
    "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/Transform transform\n",
);
const REGION_OF_INTEREST: (&str, &str) = (
    "sensor_msgs/RegionOfInterest",
    "uint32 x_offset\nuint32 y_offset\nuint32 height\nuint32 width\nbool do_rectify\n",
);

const IMAGE: &str = "std_msgs/Header header\nuint32 height\nuint32 width\nstring encoding\n\
                     uint8 is_bigendian\nuint32 step\nuint8[] data\n";
const COMPRESSED_IMAGE: &str = "std_msgs/Header header\nstring format\nuint8[] data\n";
const TF_MESSAGE: &str = "geometry_msgs/TransformStamped[] transforms\n";

fn camera_info(d: &str, k: &str, r: &str, p: &str) -> String {
    format!(
        "std_msgs/Header header\nuint32 height\nuint32 width\nstring distortion_model\n\
         float64[] {d}\nfloat64[9] {k}\nfloat64[9] {r}\nfloat64[12] {p}\nuint32 binning_x\n\
         uint32 binning_y\nsensor_msgs/RegionOfInterest roi\n"
    )
}

/// The `ros2msg` definition of a ROS 2 type pushdrag writes, if it knows it.
pub fn ros2_definition(schema: &str) -> Option<String> {
    Some(match schema {
        "sensor_msgs/msg/Image" => with_dependencies(IMAGE, &[ROS2_HEADER, ROS2_TIME]),
        "sensor_msgs/msg/CompressedImage" => {
            with_dependencies(COMPRESSED_IMAGE, &[ROS2_HEADER, ROS2_TIME])
        }
        "sensor_msgs/msg/CameraInfo" => with_dependencies(
            &camera_info("d", "k", "r", "p"),
            &[ROS2_HEADER, ROS2_TIME, REGION_OF_INTEREST],
        ),
        "tf2_msgs/msg/TFMessage" => with_dependencies(
            TF_MESSAGE,
            &[
                TRANSFORM_STAMPED,
                ROS2_HEADER,
                ROS2_TIME,
                TRANSFORM,
                VECTOR3,
                QUATERNION,
            ],
        ),
        "nav_msgs/msg/Path" => with_dependencies(
            PATH,
            &[
                ROS2_HEADER,
                ROS2_TIME,
                POSE_STAMPED,
                POSE,
                POINT,
                QUATERNION,
            ],
        ),
        "vision_msgs/msg/Detection3DArray" => format!(
            "{}{}{}",
            super::detection3d::DETECTION3D_ARRAY_DEFINITION,
            super::writer::HEADER_DEFINITION,
            super::detection3d::DETECTION3D_DEFINITIONS
        ),
        _ => return None,
    })
}

/// The ROS 1 definition and md5 sum of a type pushdrag writes (`sensor_msgs/Image`, ...).
pub fn ros1_definition(kind: &str) -> Option<(String, &'static str)> {
    Some(match kind {
        "sensor_msgs/Image" => (
            with_dependencies(IMAGE, &[ROS1_HEADER]),
            "060021388200f6f0f447d0fcd9c64743",
        ),
        "sensor_msgs/CompressedImage" => (
            with_dependencies(COMPRESSED_IMAGE, &[ROS1_HEADER]),
            "8f7a12909da2c9d3332d540a0977563f",
        ),
        "sensor_msgs/CameraInfo" => (
            with_dependencies(
                &camera_info("D", "K", "R", "P"),
                &[ROS1_HEADER, REGION_OF_INTEREST],
            ),
            "c9a58c1b0b154e0e6da7578cb991d214",
        ),
        "tf2_msgs/TFMessage" => (
            with_dependencies(
                TF_MESSAGE,
                &[
                    TRANSFORM_STAMPED,
                    ROS1_HEADER,
                    TRANSFORM,
                    VECTOR3,
                    QUATERNION,
                ],
            ),
            "94810edda583a504dfda3829e70d7eec",
        ),
        _ => return None,
    })
}
