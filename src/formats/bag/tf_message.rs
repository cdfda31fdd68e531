//! `tf2_msgs/TFMessage` (CDR or ROS 1): the transforms of `/tf` and `/tf_static`.

use super::serialization::{Message, MessageError};
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};

pub use crate::perception::tf::StampedTransform;

/// Decodes a `tf2_msgs/TFMessage` (CDR when `cdr`, else ROS 1). A transform with a non-finite
/// value or a zero quaternion is an error; quaternions are normalized.
pub fn decode_tf_message(data: &[u8], cdr: bool) -> Result<Vec<StampedTransform>, MessageError> {
    let mut message = Message::of(data, cdr)?;
    // A TransformStamped is at least a header, a child frame and 7 doubles.
    let count = message.sequence(8 + 4 + 4 + 56, "transforms")?;
    let mut transforms = Vec::with_capacity(count);
    for index in 0..count {
        let (stamp_ns, parent) = message.header()?;
        let child = message.string("child_frame_id")?;
        let mut values = [0.0; 7];
        for value in &mut values {
            *value = message.f64("transform")?;
        }
        if values.iter().any(|v| !v.is_finite()) {
            return Err(MessageError::Invalid(format!(
                "transform {index} ({parent} -> {child}) has a non-finite value"
            )));
        }
        let [x, y, z, qx, qy, qz, qw] = values;
        let quaternion = Quaternion::new(qw, qx, qy, qz);
        if quaternion.norm() < 1e-9 {
            return Err(MessageError::Invalid(format!(
                "transform {index} ({parent} -> {child}) has a zero quaternion"
            )));
        }
        transforms.push(StampedTransform {
            stamp_ns,
            parent,
            child,
            parent_from_child: Isometry3::from_parts(
                Translation3::new(x, y, z),
                UnitQuaternion::from_quaternion(quaternion),
            ),
        });
    }
    Ok(transforms)
}
