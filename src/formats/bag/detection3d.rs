//! `vision_msgs/Detection3DArray` (vision_msgs 4, CDR): the boxes a detector publishes, with
//! the message definitions a ROS 2 bag carries.

use super::serialization::{CdrWriter, Message, MessageError};

pub use crate::perception::detect::{Detection, IDENTITY_ORIENTATION};

/// Decodes a vision_msgs/msg/Detection3DArray (ROS 2, vision_msgs 4) in CDR.
pub fn decode_detection3d_array(data: &[u8]) -> Result<(u64, Vec<Detection>), MessageError> {
    let mut message = Message::cdr(data)?;
    let (stamp, array_frame) = message.header()?;
    let count = message.sequence(16, "detections")?;
    let mut detections = Vec::with_capacity(count);
    for index in 0..count {
        let (_, frame_id) = message.header()?;
        let results = message.sequence(8, "results")?;
        let mut best = (String::new(), f64::NEG_INFINITY);
        for _ in 0..results {
            let class_id = message.string("hypothesis.class_id")?;
            let score = message.f64("hypothesis.score")?;
            for _ in 0..7 + 36 {
                message.f64("pose")?;
            }
            if score > best.1 {
                best = (class_id, score);
            }
        }
        let mut center = [0.0; 3];
        for value in &mut center {
            *value = message.f64("bbox.center.position")?;
        }
        let mut orientation = [0.0; 4];
        for value in &mut orientation {
            *value = message.f64("bbox.center.orientation")?;
        }
        let mut size = [0.0; 3];
        for value in &mut size {
            *value = message.f64("bbox.size")?;
        }
        let id = message.string("id")?;
        detections.push(Detection {
            id: if id.is_empty() { index.to_string() } else { id },
            class_id: best.0,
            score: if best.1.is_finite() { best.1 } else { 0.0 },
            center,
            orientation,
            size,
            frame_id: if frame_id.is_empty() {
                array_frame.clone()
            } else {
                frame_id
            },
        });
    }
    Ok((stamp, detections))
}

/// Encodes detections as a vision_msgs/msg/Detection3DArray in CDR little endian.
pub fn encode_detection3d_array(
    detections: &[Detection],
    stamp_ns: u64,
    frame_id: &str,
) -> Vec<u8> {
    let mut out = CdrWriter::new();
    out.header(stamp_ns, frame_id);
    out.u32(detections.len() as u32);
    for detection in detections {
        out.header(stamp_ns, frame_id);
        out.u32(1);
        out.string(&detection.class_id);
        out.f64(detection.score);
        for value in detection.center {
            out.f64(value);
        }
        for value in [0.0, 0.0, 0.0, 1.0] {
            out.f64(value);
        }
        for _ in 0..36 {
            out.f64(0.0);
        }
        for value in detection.center {
            out.f64(value);
        }
        for value in detection.orientation {
            out.f64(value);
        }
        for value in detection.size {
            out.f64(value);
        }
        out.string(&detection.id);
    }
    out.bytes
}

pub(super) const DETECTION3D_ARRAY_DEFINITION: &str = "std_msgs/Header header
vision_msgs/Detection3D[] detections
";

pub(super) const DETECTION3D_DEFINITIONS: &str =
    "================================================================================
MSG: vision_msgs/Detection3D
std_msgs/Header header
vision_msgs/ObjectHypothesisWithPose[] results
vision_msgs/BoundingBox3D bbox
string id
================================================================================
MSG: vision_msgs/ObjectHypothesisWithPose
vision_msgs/ObjectHypothesis hypothesis
geometry_msgs/PoseWithCovariance pose
================================================================================
MSG: vision_msgs/ObjectHypothesis
string class_id
float64 score
================================================================================
MSG: geometry_msgs/PoseWithCovariance
geometry_msgs/Pose pose
float64[36] covariance
================================================================================
MSG: geometry_msgs/Pose
geometry_msgs/Point position
geometry_msgs/Quaternion orientation
================================================================================
MSG: geometry_msgs/Point
float64 x
float64 y
float64 z
================================================================================
MSG: geometry_msgs/Quaternion
float64 x
float64 y
float64 z
float64 w
================================================================================
MSG: vision_msgs/BoundingBox3D
geometry_msgs/Pose center
geometry_msgs/Vector3 size
================================================================================
MSG: geometry_msgs/Vector3
float64 x
float64 y
float64 z
";
