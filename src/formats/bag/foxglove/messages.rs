//! Foxglove messages (as [`Node`] trees) turned into what the ROS readers make: a `RawImage`
//! or `CompressedImage` into an [`ImageMessage`], a `CameraCalibration` into a
//! [`CameraInfo`], `FrameTransform(s)` into TF's [`StampedTransform`]s, a `PointCloud` into a
//! [`DecodedCloud`] placed by its `pose`. The stamp is the message's `timestamp`
//! (`google.protobuf.Timestamp` `seconds`/`nanos` in protobuf, `sec`/`nsec` in JSON).

use super::FoxgloveSchema;
use super::node::Node;
use crate::formats::bag::camera_info::CameraInfo;
use crate::formats::bag::image::{CompressedImage, ImageMessage, RawImage};
use crate::formats::bag::point_cloud2::{
    CloudSummary, DecodedCloud, PackedField, decode_packed_points,
};
use crate::formats::bag::serialization::MessageError;
use crate::formats::bag::tf_message::StampedTransform;
use crate::formats::scalar::Scalar;
use crate::perception::extrinsics::transform_cloud_in_place;
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
use std::borrow::Cow;

const NANOS_PER_SECOND: u64 = 1_000_000_000;

fn not_of(schema: FoxgloveSchema, wanted: &str) -> MessageError {
    MessageError::Invalid(format!("a foxglove.{schema:?} message is not {wanted}"))
}

/// A `timestamp` field in nanoseconds (0 when absent).
fn stamp(message: &mut Node) -> Result<u64, MessageError> {
    let mut time = message.message("timestamp")?;
    let (seconds, nanos) = match &time {
        Node::Object(fields)
            if fields
                .iter()
                .any(|(name, _)| name == "sec" || name == "nsec") =>
        {
            (
                time.unsigned("sec", u64::MAX)?,
                time.unsigned("nsec", u64::MAX)?,
            )
        }
        _ => (
            time.unsigned("seconds", u64::MAX)?,
            time.unsigned("nanos", u64::MAX)?,
        ),
    };
    if nanos >= NANOS_PER_SECOND {
        return Err(MessageError::Invalid(format!(
            "field timestamp: {nanos} nanoseconds is a second or more"
        )));
    }
    seconds
        .checked_mul(NANOS_PER_SECOND)
        .and_then(|ns| ns.checked_add(nanos))
        .ok_or_else(|| {
            MessageError::Invalid(format!(
                "field timestamp: {seconds} s is past what nanoseconds since 1970 hold"
            ))
        })
}

/// A message's `timestamp` and `frame_id`.
pub(super) fn header(message: &mut Node) -> Result<(u64, String), MessageError> {
    Ok((stamp(message)?, message.text("frame_id")?))
}

fn u32_field(message: &mut Node, name: &str) -> Result<u32, MessageError> {
    // Bounded by u32::MAX, so the conversion holds.
    Ok(message.unsigned(name, u64::from(u32::MAX))? as u32)
}

/// A `RawImage` or `CompressedImage` as the ROS readers' image (no byte-order flag: a
/// Foxglove image is little-endian).
pub(super) fn image(
    schema: FoxgloveSchema,
    mut message: Node,
) -> Result<ImageMessage<'static>, MessageError> {
    let (stamp_ns, frame_id) = header(&mut message)?;
    match schema {
        FoxgloveSchema::RawImage => Ok(ImageMessage::Raw(RawImage {
            stamp_ns,
            frame_id,
            width: u32_field(&mut message, "width")?,
            height: u32_field(&mut message, "height")?,
            encoding: message.text("encoding")?,
            big_endian: false,
            step: u32_field(&mut message, "step")?,
            data: Cow::Owned(message.bytes("data")?),
        })),
        FoxgloveSchema::CompressedImage => Ok(ImageMessage::Compressed(CompressedImage {
            stamp_ns,
            frame_id,
            format: message.text("format")?,
            data: Cow::Owned(message.bytes("data")?),
        })),
        other => Err(not_of(other, "an image")),
    }
}

/// A `CameraCalibration` as a camera_info (`K` must have its 9 values).
pub(super) fn camera_info(
    schema: FoxgloveSchema,
    mut message: Node,
) -> Result<CameraInfo, MessageError> {
    if schema != FoxgloveSchema::CameraCalibration {
        return Err(not_of(schema, "a CameraCalibration"));
    }
    let (stamp_ns, frame_id) = header(&mut message)?;
    let k_values = message.floats("K")?;
    let k: [f64; 9] = k_values.as_slice().try_into().map_err(|_| {
        MessageError::Invalid(format!("field K has {} values, not 9", k_values.len()))
    })?;
    Ok(CameraInfo {
        stamp_ns,
        frame_id,
        width: u32_field(&mut message, "width")?,
        height: u32_field(&mut message, "height")?,
        distortion_model: message.text("distortion_model")?,
        distortion: message.floats("D")?,
        k,
    })
}

/// `x y z` (and `w`) of a `Vector3` or `Quaternion`.
fn components<const N: usize>(
    mut vector: Node,
    names: [&str; N],
) -> Result<[f64; N], MessageError> {
    let mut values = [0.0; N];
    for (value, name) in values.iter_mut().zip(names) {
        *value = vector.float(name)?;
    }
    Ok(values)
}

/// A `Pose` (`position`, `orientation`) or a transform's `translation` and `rotation` as an
/// isometry; an absent rotation is the identity, a zero or non-finite one an error.
fn isometry(translation: Node, rotation: Node, what: &str) -> Result<Isometry3<f64>, MessageError> {
    let [x, y, z] = components(translation, ["x", "y", "z"])?;
    let [qx, qy, qz, qw] = match rotation {
        Node::Null => [0.0, 0.0, 0.0, 1.0],
        rotation => components(rotation, ["x", "y", "z", "w"])?,
    };
    if [x, y, z, qx, qy, qz, qw].iter().any(|v| !v.is_finite()) {
        return Err(MessageError::Invalid(format!(
            "{what} has a non-finite value"
        )));
    }
    let quaternion = Quaternion::new(qw, qx, qy, qz);
    if quaternion.norm() < 1e-9 {
        return Err(MessageError::Invalid(format!(
            "{what} has a zero quaternion"
        )));
    }
    Ok(Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_quaternion(quaternion),
    ))
}

fn transform(mut message: Node, index: usize) -> Result<StampedTransform, MessageError> {
    let stamp_ns = stamp(&mut message)?;
    let parent = message.text("parent_frame_id")?;
    let child = message.text("child_frame_id")?;
    let what = format!("transform {index} ({parent} -> {child})");
    let parent_from_child = isometry(
        message.message("translation")?,
        message.message("rotation")?,
        &what,
    )?;
    Ok(StampedTransform {
        stamp_ns,
        parent,
        child,
        parent_from_child,
    })
}

/// A `FrameTransform` or `FrameTransforms` as TF's transforms.
pub(super) fn transforms(
    schema: FoxgloveSchema,
    mut message: Node,
) -> Result<Vec<StampedTransform>, MessageError> {
    match schema {
        FoxgloveSchema::FrameTransform => Ok(vec![transform(message, 0)?]),
        FoxgloveSchema::FrameTransforms => message
            .list("transforms")?
            .into_iter()
            .enumerate()
            .map(|(index, item)| transform(item, index))
            .collect(),
        other => Err(not_of(other, "a transform")),
    }
}

/// `PackedElementField.NumericType`, by number.
const NUMERIC_TYPES: [&str; 9] = [
    "UNKNOWN", "UINT8", "INT8", "UINT16", "INT16", "UINT32", "INT32", "FLOAT32", "FLOAT64",
];

fn scalar_of_numeric_type(number: u64) -> Option<Scalar> {
    Some(match number {
        1 => Scalar::U8,
        2 => Scalar::I8,
        3 => Scalar::U16,
        4 => Scalar::I16,
        5 => Scalar::U32,
        6 => Scalar::I32,
        7 => Scalar::F32,
        8 => Scalar::F64,
        _ => return None,
    })
}

/// A `PointCloud` as a cloud in its `frame_id`: each point moved by the cloud's `pose`.
pub(super) fn point_cloud(
    schema: FoxgloveSchema,
    mut message: Node,
) -> Result<DecodedCloud, MessageError> {
    if schema != FoxgloveSchema::PointCloud {
        return Err(not_of(schema, "a PointCloud"));
    }
    let header = header(&mut message)?;
    let mut pose = message.message("pose")?;
    let frame_from_points = match pose {
        Node::Null => Isometry3::identity(),
        _ => isometry(
            pose.message("position")?,
            pose.message("orientation")?,
            "the pose",
        )?,
    };
    let point_step = usize::try_from(u32_field(&mut message, "point_stride")?)
        .map_err(|_| MessageError::Invalid("point_stride does not fit".to_owned()))?;
    let fields = message
        .list("fields")?
        .into_iter()
        .map(|mut field| {
            let name = field.text("name")?;
            let offset = u32_field(&mut field, "offset")? as usize;
            let number = field.enumeration("type", &NUMERIC_TYPES)?;
            let scalar = scalar_of_numeric_type(number).ok_or_else(|| {
                MessageError::Invalid(format!("field {name}: type {number} is not 1..8"))
            })?;
            Ok(PackedField {
                name,
                offset,
                scalar,
            })
        })
        .collect::<Result<Vec<_>, MessageError>>()?;
    let data = message.bytes("data")?;
    let mut decoded = decode_packed_points(header, fields, point_step, &data)?;
    if frame_from_points != Isometry3::identity() {
        transform_cloud_in_place(&frame_from_points, &mut decoded.cloud);
    }
    Ok(decoded)
}

/// What `info` tells of a decoded cloud: its points counted and bounded.
pub(super) fn summary_of(decoded: DecodedCloud) -> CloudSummary {
    let cloud = decoded.cloud;
    let mut finite = 0;
    let mut bounds: Option<([f32; 3], [f32; 3])> = None;
    for point in cloud
        .positions
        .iter()
        .filter(|p| p.iter().all(|v| v.is_finite()))
    {
        finite += 1;
        let (low, high) = bounds.get_or_insert((*point, *point));
        for axis in 0..3 {
            low[axis] = low[axis].min(point[axis]);
            high[axis] = high[axis].max(point[axis]);
        }
    }
    CloudSummary {
        width: decoded.width,
        height: decoded.height,
        fields: decoded.fields,
        points: cloud.positions.len(),
        finite,
        bounds,
        colour: cloud.colours.is_some(),
        frame_id: cloud.frame_id,
        stamp_ns: cloud.timestamp_ns.unwrap_or(0),
    }
}
