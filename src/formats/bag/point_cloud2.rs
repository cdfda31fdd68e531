//! `sensor_msgs/PointCloud2`: decoding (CDR or ROS 1; any field layout with x, y, z and an
//! optional packed rgb/rgba) and encoding (CDR little endian), with the message definition a
//! ROS 2 bag carries.

use super::serialization::{CdrWriter, Message, MessageError};
use crate::formats::scalar::Scalar;
use crate::model::{Cloud, pack_rgb, unpack_rgb};

struct PointField {
    name: String,
    offset: usize,
    scalar: Scalar,
    count: usize,
}

fn scalar_of_datatype(datatype: u8) -> Option<Scalar> {
    Some(match datatype {
        1 => Scalar::I8,
        2 => Scalar::U8,
        3 => Scalar::I16,
        4 => Scalar::U16,
        5 => Scalar::I32,
        6 => Scalar::U32,
        7 => Scalar::F32,
        8 => Scalar::F64,
        _ => return None,
    })
}

/// Decodes a PointCloud2 message (CDR when `cdr`, else ROS 1).
pub fn decode_point_cloud2(data: &[u8], cdr: bool) -> Result<DecodedCloud, MessageError> {
    let mut message = if cdr {
        Message::cdr(data)?
    } else {
        Message::ros1(data)
    };
    let (stamp, frame_id) = message.header()?;
    let height = message.u32("height")?;
    let width = message.u32("width")?;
    let field_count = message.sequence(13, "fields")?;
    let mut fields = Vec::with_capacity(field_count);
    for _ in 0..field_count {
        let name = message.string("field name")?;
        let offset = message.u32("field offset")? as usize;
        let datatype = message.u8("field datatype")?;
        let count = message.u32("field count")? as usize;
        let scalar = scalar_of_datatype(datatype).ok_or_else(|| {
            MessageError::Invalid(format!("field {name}: datatype {datatype} is not 1..8"))
        })?;
        fields.push(PointField {
            name,
            offset,
            scalar,
            count,
        });
    }
    let is_bigendian = message.u8("is_bigendian")? != 0;
    let point_step = message.u32("point_step")? as usize;
    let row_step = message.u32("row_step")? as usize;
    let data_length = message.sequence(1, "data")?;
    let cloud_data = message.bytes(data_length, "data")?;
    // is_dense only promises that no point is NaN; the points are read either way.
    message.u8("is_dense")?;

    let find = |name: &str| fields.iter().find(|f| f.name == name);
    let (Some(x), Some(y), Some(z)) = (find("x"), find("y"), find("z")) else {
        let names: Vec<&str> = fields.iter().map(|f| f.name.as_str()).collect();
        return Err(MessageError::Invalid(format!(
            "fields have no x, y and z (they are {})",
            names.join(", ")
        )));
    };
    let colour = find("rgb")
        .or_else(|| find("rgba"))
        .filter(|f| f.scalar.size() == 4);
    for field in [Some(x), Some(y), Some(z), colour].into_iter().flatten() {
        let end = field.offset + field.scalar.size() * field.count.max(1);
        if end > point_step {
            return Err(MessageError::Invalid(format!(
                "point_step {point_step} smaller than field {} end {end}",
                field.name
            )));
        }
    }
    let (width_usize, height_usize) = (width as usize, height as usize);
    if width_usize.saturating_mul(point_step) > row_step {
        return Err(MessageError::Invalid(format!(
            "row_step {row_step} is smaller than width {width} x point_step {point_step}"
        )));
    }
    let needed = if height_usize == 0 || width_usize == 0 {
        0
    } else {
        (height_usize - 1)
            .saturating_mul(row_step)
            .saturating_add(width_usize * point_step)
    };
    if needed > cloud_data.len() {
        return Err(MessageError::Invalid(format!(
            "data holds {} bytes but {height} rows of row_step {row_step} need {needed}",
            cloud_data.len()
        )));
    }
    let points = width_usize * height_usize;
    let mut positions = Vec::with_capacity(points);
    let mut colours = colour.map(|_| Vec::with_capacity(points));
    // The common layout (little-endian float x, y, z and a 4-byte colour) is read with
    // fixed offsets: a reader of each field's type per value is several times slower.
    let common_layout = !is_bigendian && [x, y, z].iter().all(|f| f.scalar == Scalar::F32);
    if common_layout {
        let f32_at = |point: &[u8], offset: usize| {
            let mut raw = [0u8; 4];
            raw.copy_from_slice(&point[offset..offset + 4]);
            f32::from_le_bytes(raw)
        };
        let (x_at, y_at, z_at) = (x.offset, y.offset, z.offset);
        let colour_at = colour.map(|f| f.offset);
        for row in 0..height_usize {
            let row_data = &cloud_data[row * row_step..row * row_step + width_usize * point_step];
            for point in row_data.chunks_exact(point_step) {
                positions.push([
                    f32_at(point, x_at),
                    f32_at(point, y_at),
                    f32_at(point, z_at),
                ]);
                if let (Some(colours), Some(at)) = (colours.as_mut(), colour_at) {
                    let mut raw = [0u8; 4];
                    raw.copy_from_slice(&point[at..at + 4]);
                    colours.push(unpack_rgb(u32::from_le_bytes(raw)));
                }
            }
        }
    } else {
        for row in 0..height_usize {
            let row_data = &cloud_data[row * row_step..];
            for column in 0..width_usize {
                let point = &row_data[column * point_step..];
                let value = |field: &PointField| {
                    field.scalar.read_f32(&point[field.offset..], is_bigendian)
                };
                positions.push([value(x), value(y), value(z)]);
                if let (Some(colours), Some(field)) = (colours.as_mut(), colour) {
                    colours.push(unpack_rgb(
                        field.scalar.read_bits(&point[field.offset..], is_bigendian),
                    ));
                }
            }
        }
    }
    let cloud = Cloud {
        positions,
        colours,
        organized: (height > 1).then_some((width, height)),
        frame_id,
        timestamp_ns: Some(stamp),
    };
    Ok(DecodedCloud {
        cloud,
        width,
        height,
        fields: fields.into_iter().map(|f| f.name).collect(),
    })
}

/// A decoded PointCloud2 message.
pub struct DecodedCloud {
    pub cloud: Cloud,
    pub width: u32,
    pub height: u32,
    pub fields: Vec<String>,
}

/// Encodes a cloud as a PointCloud2 in CDR little endian: x y z FLOAT32 and, with colour,
/// rgb UINT32 (point_step 16), organized when the cloud is.
pub fn encode_point_cloud2(cloud: &Cloud, stamp_ns: u64) -> Vec<u8> {
    let (width, height) = match cloud.organized {
        Some((width, height)) => (width, height),
        None => (cloud.len() as u32, 1),
    };
    let has_colour = cloud.colours.is_some();
    let point_step: u32 = if has_colour { 16 } else { 12 };
    let mut out = CdrWriter::new();
    out.header(stamp_ns, &cloud.frame_id);
    out.u32(height);
    out.u32(width);
    let mut fields = vec![("x", 0u32, 7u8), ("y", 4, 7), ("z", 8, 7)];
    if has_colour {
        fields.push(("rgb", 12, 6));
    }
    out.u32(fields.len() as u32);
    for (name, offset, datatype) in fields {
        out.string(name);
        out.u32(offset);
        out.u8(datatype);
        out.u32(1);
    }
    out.u8(0); // is_bigendian
    out.u32(point_step);
    out.u32(point_step * width);
    out.u32(point_step * cloud.len() as u32);
    for (index, p) in cloud.positions.iter().enumerate() {
        for value in p {
            out.bytes.extend_from_slice(&value.to_le_bytes());
        }
        if let Some(colours) = &cloud.colours {
            let colour = colours.get(index).copied().unwrap_or([0; 3]);
            out.bytes.extend_from_slice(&pack_rgb(colour).to_le_bytes());
        }
    }
    let dense = cloud
        .positions
        .iter()
        .all(|p| p.iter().all(|v| v.is_finite()));
    out.u8(u8::from(dense));
    out.bytes
}

pub(super) const POINT_CLOUD2_DEFINITION: &str = "std_msgs/Header header
uint32 height
uint32 width
sensor_msgs/PointField[] fields
bool is_bigendian
uint32 point_step
uint32 row_step
uint8[] data
bool is_dense
";

pub(super) const POINT_FIELD_DEFINITION: &str =
    "================================================================================
MSG: sensor_msgs/PointField
uint8 INT8=1
uint8 UINT8=2
uint8 INT16=3
uint8 UINT16=4
uint8 INT32=5
uint8 UINT32=6
uint8 FLOAT32=7
uint8 FLOAT64=8
string name
uint32 offset
uint8 datatype
uint32 count
";
