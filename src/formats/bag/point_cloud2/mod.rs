//! `sensor_msgs/PointCloud2`: decoding (CDR or ROS 1; any field layout with x, y, z and an
//! optional packed rgb/rgba) and encoding (CDR little endian), with the message definition a
//! ROS 2 bag carries.

mod summary;

pub use summary::{CloudSummary, summarize_point_cloud2, summarize_point_cloud2_read};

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

/// A PointCloud2 message's header and layout: everything before its `data`, checked
/// against the length of the data it declares.
struct Head {
    stamp: u64,
    frame_id: String,
    width: u32,
    height: u32,
    fields: Vec<PointField>,
    x: usize,
    y: usize,
    z: usize,
    /// The packed rgb/rgba field, when there is one.
    colour: Option<usize>,
    is_bigendian: bool,
    point_step: usize,
    row_step: usize,
}

/// A message's stamp and frame id.
struct Header {
    stamp: u64,
    frame_id: String,
}

/// Where a message's `data` lies in its bytes.
#[derive(Clone, Copy, Debug)]
struct DataSpan {
    start: usize,
    length: usize,
}

/// A PointCloud2 message's layout and the data it holds.
struct Layout<'a> {
    head: Head,
    data: &'a [u8],
}

impl Head {
    /// Reads the header and fields (CDR when `cdr`, else ROS 1) from `first`, the first bytes
    /// (or all) of a message of `message_length` bytes; checks that every point lies within
    /// the declared data and that the data and `is_dense` fit in the message.
    fn parse(
        first: &[u8],
        message_length: usize,
        cdr: bool,
    ) -> Result<(Head, DataSpan), MessageError> {
        let mut message = if cdr {
            Message::cdr(first)?
        } else {
            Message::ros1(first)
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
        let data_length = message.u32("data")? as usize;
        let start = message.position();
        let left = message_length.saturating_sub(start);
        if data_length > left {
            return Err(MessageError::TooManyElements {
                what: "data".to_owned(),
                length: data_length,
                left,
            });
        }
        // is_dense only promises that no point is NaN; the points are read either way, but
        // the byte must be there.
        if data_length == left {
            return Err(MessageError::Truncated("is_dense".to_owned()));
        }
        let data = DataSpan {
            start,
            length: data_length,
        };
        let head = Head::checked(
            Header { stamp, frame_id },
            (width, height),
            fields,
            is_bigendian,
            (point_step, row_step),
            data_length,
        )?;
        Ok((head, data))
    }

    /// A layout from its parts, checked: x, y and z are there, every field used lies within
    /// a point, and `height` rows of `width` points fit in `data_length` bytes.
    fn checked(
        header: Header,
        (width, height): (u32, u32),
        fields: Vec<PointField>,
        is_bigendian: bool,
        (point_step, row_step): (usize, usize),
        data_length: usize,
    ) -> Result<Head, MessageError> {
        let Header { stamp, frame_id } = header;

        let position = |name: &str| fields.iter().position(|f| f.name == name);
        let (Some(x), Some(y), Some(z)) = (position("x"), position("y"), position("z")) else {
            let names: Vec<&str> = fields.iter().map(|f| f.name.as_str()).collect();
            return Err(MessageError::Invalid(format!(
                "fields have no x, y and z (they are {})",
                names.join(", ")
            )));
        };
        let colour = position("rgb")
            .or_else(|| position("rgba"))
            .filter(|&at| fields[at].scalar.size() == 4);
        for field in [Some(x), Some(y), Some(z), colour]
            .into_iter()
            .flatten()
            .map(|at| &fields[at])
        {
            let end = field.offset + field.scalar.size() * field.count.max(1);
            if end > point_step {
                return Err(MessageError::Invalid(format!(
                    "point_step {point_step} smaller than field {} end {end}",
                    field.name
                )));
            }
        }
        let head = Head {
            stamp,
            frame_id,
            width,
            height,
            fields,
            x,
            y,
            z,
            colour,
            is_bigendian,
            point_step,
            row_step,
        };
        if head.row_bytes() > row_step {
            return Err(MessageError::Invalid(format!(
                "row_step {row_step} is smaller than width {width} x point_step {point_step}"
            )));
        }
        let needed = head.needed();
        if needed > data_length {
            return Err(MessageError::Invalid(format!(
                "data holds {data_length} bytes but {height} rows of row_step {row_step} need \
                 {needed}"
            )));
        }
        Ok(head)
    }

    /// The bytes of one row's points (not its padding up to `row_step`).
    fn row_bytes(&self) -> usize {
        (self.width as usize).saturating_mul(self.point_step)
    }

    /// The bytes of data the rows take: every row_step but the last row's padding.
    fn needed(&self) -> usize {
        if self.height == 0 || self.width == 0 {
            0
        } else {
            (self.height as usize - 1)
                .saturating_mul(self.row_step)
                .saturating_add(self.row_bytes())
        }
    }

    fn points(&self) -> usize {
        self.width as usize * self.height as usize
    }

    /// Where `x` starts when `x y z` are three consecutive little-endian floats (the layout
    /// of every camera driver and of PCL), for [`super::super::xyz_bounds`].
    fn xyz_at(&self) -> Option<usize> {
        let (x, y, z) = (
            &self.fields[self.x],
            &self.fields[self.y],
            &self.fields[self.z],
        );
        let floats = [x, y, z].iter().all(|f| f.scalar == Scalar::F32);
        (!self.is_bigendian && floats && y.offset == x.offset + 4 && z.offset == x.offset + 8)
            .then_some(x.offset)
    }

    fn field_names(&self) -> Vec<String> {
        self.fields.iter().map(|f| f.name.clone()).collect()
    }
}

impl<'a> Layout<'a> {
    /// Reads a whole message (CDR when `cdr`, else ROS 1) and checks that every point lies
    /// within its data.
    fn parse(message_bytes: &'a [u8], cdr: bool) -> Result<Layout<'a>, MessageError> {
        let (head, span) = Head::parse(message_bytes, message_bytes.len(), cdr)?;
        let data = &message_bytes[span.start..span.start + span.length];
        Ok(Layout { head, data })
    }

    /// Hands every point's position (and packed colour, when `with_colour` and the message
    /// has one) to `visit`, in row order.
    fn visit(&self, with_colour: bool, mut visit: impl FnMut([f32; 3], Option<u32>)) {
        let (width, height) = (self.head.width as usize, self.head.height as usize);
        let (x, y, z) = (
            &self.head.fields[self.head.x],
            &self.head.fields[self.head.y],
            &self.head.fields[self.head.z],
        );
        let colour = self
            .head
            .colour
            .filter(|_| with_colour)
            .map(|at| &self.head.fields[at]);
        // The common layout (little-endian float x, y, z and a 4-byte colour) is read with
        // fixed offsets: a reader of each field's type per value is several times slower.
        let common_layout =
            !self.head.is_bigendian && [x, y, z].iter().all(|f| f.scalar == Scalar::F32);
        if common_layout {
            let u32_at = |point: &[u8], offset: usize| {
                let mut raw = [0u8; 4];
                raw.copy_from_slice(&point[offset..offset + 4]);
                u32::from_le_bytes(raw)
            };
            let f32_at = |point: &[u8], offset: usize| f32::from_bits(u32_at(point, offset));
            let (x_at, y_at, z_at) = (x.offset, y.offset, z.offset);
            let colour_at = colour.map(|f| f.offset);
            for row in 0..height {
                let start = row * self.head.row_step;
                let row_data = &self.data[start..start + width * self.head.point_step];
                for point in row_data.chunks_exact(self.head.point_step) {
                    visit(
                        [
                            f32_at(point, x_at),
                            f32_at(point, y_at),
                            f32_at(point, z_at),
                        ],
                        colour_at.map(|at| u32_at(point, at)),
                    );
                }
            }
        } else {
            let big = self.head.is_bigendian;
            for row in 0..height {
                let row_data = &self.data[row * self.head.row_step..];
                for column in 0..width {
                    let point = &row_data[column * self.head.point_step..];
                    let value =
                        |field: &PointField| field.scalar.read_f32(&point[field.offset..], big);
                    visit(
                        [value(x), value(y), value(z)],
                        colour.map(|field| field.scalar.read_bits(&point[field.offset..], big)),
                    );
                }
            }
        }
    }
}

/// Decodes a PointCloud2 message (CDR when `cdr`, else ROS 1).
pub fn decode_point_cloud2(data: &[u8], cdr: bool) -> Result<DecodedCloud, MessageError> {
    Ok(Layout::parse(data, cdr)?.decode())
}

impl Layout<'_> {
    /// Every point decoded into a cloud.
    fn decode(&self) -> DecodedCloud {
        let layout = self;
        let head = &layout.head;
        let points = head.points();
        let mut positions = Vec::with_capacity(points);
        let mut colours = head.colour.map(|_| Vec::with_capacity(points));
        layout.visit(true, |position, colour| {
            positions.push(position);
            if let (Some(colours), Some(packed)) = (colours.as_mut(), colour) {
                colours.push(unpack_rgb(packed));
            }
        });
        let (width, height) = (head.width, head.height);
        let fields = head.field_names();
        let cloud = Cloud {
            positions,
            colours,
            organized: (height > 1).then_some((width, height)),
            frame_id: head.frame_id.clone(),
            timestamp_ns: Some(head.stamp),
        };
        DecodedCloud {
            cloud,
            width,
            height,
            fields,
        }
    }
}

/// One field of a packed point cloud that is not a PointCloud2 (a Foxglove `PointCloud`'s
/// `PackedElementField`): its name, byte offset in a point and type.
pub struct PackedField {
    pub name: String,
    pub offset: usize,
    pub scalar: Scalar,
}

/// Decodes an unorganized cloud of little-endian points `point_step` bytes apart in `data`
/// (a Foxglove `PointCloud`), checked as a PointCloud2's layout is.
pub fn decode_packed_points(
    (stamp, frame_id): (u64, String),
    fields: Vec<PackedField>,
    point_step: usize,
    data: &[u8],
) -> Result<DecodedCloud, MessageError> {
    if point_step == 0 || !data.len().is_multiple_of(point_step) {
        return Err(MessageError::Invalid(format!(
            "{} data bytes are not a whole number of points of point_stride {point_step}",
            data.len()
        )));
    }
    let width = u32::try_from(data.len() / point_step)
        .map_err(|_| MessageError::Invalid("more than 2^32 points".to_owned()))?;
    let fields = fields
        .into_iter()
        .map(|field| PointField {
            name: field.name,
            offset: field.offset,
            scalar: field.scalar,
            count: 1,
        })
        .collect();
    let head = Head::checked(
        Header { stamp, frame_id },
        (width, 1),
        fields,
        false,
        (point_step, data.len()),
        data.len(),
    )?;
    Ok(Layout { head, data }.decode())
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
