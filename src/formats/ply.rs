//! PLY 1.0: ascii, binary_little_endian and binary_big_endian.
//!
//! The `vertex` element gives the points (x, y, z as any type; red, green, blue as uchar or
//! as reals in 0..1); other elements and properties, list properties included, are stepped
//! over. Nothing is allocated before the vertex count is checked against the bytes present.

use super::scalar::{Scalar, colour_channel};
use super::{CloudFile, Format, FormatError, next_header_line};
use crate::model::Cloud;

/// The comment this writer adds for organized clouds, read back by this reader.
const ORGANIZED_COMMENT: &str = "pushdrag organized";

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Encoding {
    Ascii,
    LittleEndian,
    BigEndian,
}

impl Encoding {
    fn as_str(self) -> &'static str {
        match self {
            Encoding::Ascii => "ascii",
            Encoding::LittleEndian => "binary_little_endian",
            Encoding::BigEndian => "binary_big_endian",
        }
    }
}

#[derive(Clone, Debug)]
enum Property {
    Scalar {
        name: String,
        scalar: Scalar,
    },
    List {
        name: String,
        count: Scalar,
        item: Scalar,
    },
}

impl Property {
    fn name(&self) -> &str {
        match self {
            Property::Scalar { name, .. } | Property::List { name, .. } => name,
        }
    }
}

#[derive(Clone, Debug)]
struct Element {
    name: String,
    count: usize,
    properties: Vec<Property>,
}

struct Header {
    encoding: Encoding,
    elements: Vec<Element>,
    organized: Option<(u32, u32)>,
    body_start: usize,
}

fn scalar_of(name: &str) -> Option<Scalar> {
    Some(match name {
        "char" | "int8" => Scalar::I8,
        "uchar" | "uint8" => Scalar::U8,
        "short" | "int16" => Scalar::I16,
        "ushort" | "uint16" => Scalar::U16,
        "int" | "int32" => Scalar::I32,
        "uint" | "uint32" => Scalar::U32,
        "float" | "float32" => Scalar::F32,
        "double" | "float64" => Scalar::F64,
        _ => return None,
    })
}

fn parse_header(bytes: &[u8]) -> Result<Header, FormatError> {
    let mut position = 0;
    let mut line_number = 0;
    let mut encoding = None;
    let mut elements: Vec<Element> = Vec::new();
    let mut organized = None;
    loop {
        let header_line = next_header_line(bytes, position, line_number, "end_header")?;
        line_number = header_line.number;
        position = header_line.end;
        let line = header_line.text.as_str();
        let tokens: Vec<&str> = line.split_ascii_whitespace().collect();
        let fail = |message: String| FormatError::at_line(line_number, message);
        if line_number == 1 {
            if line != "ply" {
                return Err(fail(
                    "not a PLY file: the first line is not `ply`".to_owned(),
                ));
            }
            continue;
        }
        match tokens.first().copied() {
            None => {}
            Some("format") => {
                encoding = Some(match tokens.get(1).copied() {
                    Some("ascii") => Encoding::Ascii,
                    Some("binary_little_endian") => Encoding::LittleEndian,
                    Some("binary_big_endian") => Encoding::BigEndian,
                    other => {
                        return Err(fail(format!(
                            "format `{}` is not ascii, binary_little_endian or \
                             binary_big_endian",
                            other.unwrap_or("")
                        )));
                    }
                })
            }
            Some("comment") => {
                if let Some(rest) = line
                    .strip_prefix("comment")
                    .map(str::trim)
                    .and_then(|rest| rest.strip_prefix(ORGANIZED_COMMENT))
                {
                    let mut numbers = rest.split_ascii_whitespace().map(str::parse::<u32>);
                    if let (Some(Ok(width)), Some(Ok(height))) = (numbers.next(), numbers.next()) {
                        organized = Some((width, height));
                    }
                }
            }
            Some("obj_info") => {}
            Some("element") => {
                let (Some(name), Some(count)) = (tokens.get(1), tokens.get(2)) else {
                    return Err(fail("element needs a name and a count".to_owned()));
                };
                let count = count.parse::<u64>().map_err(|_| {
                    fail(format!(
                        "element {name}: count `{count}` is not a whole number"
                    ))
                })?;
                let count = usize::try_from(count)
                    .map_err(|_| fail(format!("element {name}: {count} is too many")))?;
                elements.push(Element {
                    name: name.to_string(),
                    count,
                    properties: Vec::new(),
                });
            }
            Some("property") => {
                let element = elements
                    .last_mut()
                    .ok_or_else(|| fail("property before any element".to_owned()))?;
                let property = match tokens[1..] {
                    ["list", count, item, name] => Property::List {
                        name: name.to_owned(),
                        count: scalar_of(count)
                            .ok_or_else(|| fail(format!("list count type `{count}`")))?,
                        item: scalar_of(item)
                            .ok_or_else(|| fail(format!("list item type `{item}`")))?,
                    },
                    [kind, name] => Property::Scalar {
                        name: name.to_owned(),
                        scalar: scalar_of(kind)
                            .ok_or_else(|| fail(format!("unknown property type `{kind}`")))?,
                    },
                    _ => return Err(fail(format!("cannot read `{line}`"))),
                };
                element.properties.push(property);
            }
            Some("end_header") => break,
            Some(other) => return Err(fail(format!("unknown header keyword `{other}`"))),
        }
    }
    let encoding = encoding.ok_or_else(|| FormatError::new("the header has no format line"))?;
    Ok(Header {
        encoding,
        elements,
        organized,
        body_start: position,
    })
}

/// The vertex properties this reader uses.
struct VertexSelection {
    xyz: [usize; 3],
    colour: Option<[usize; 3]>,
}

fn select(vertex: &Element) -> Result<VertexSelection, FormatError> {
    let find = |name: &str| {
        vertex
            .properties
            .iter()
            .position(|p| p.name() == name && matches!(p, Property::Scalar { .. }))
    };
    let (Some(x), Some(y), Some(z)) = (find("x"), find("y"), find("z")) else {
        let names: Vec<&str> = vertex.properties.iter().map(Property::name).collect();
        return Err(FormatError::new(format!(
            "element vertex has no x, y and z (it has {})",
            names.join(", ")
        )));
    };
    let colour = match (find("red"), find("green"), find("blue")) {
        (Some(r), Some(g), Some(b)) => Some([r, g, b]),
        _ => match (find("r"), find("g"), find("b")) {
            (Some(r), Some(g), Some(b)) => Some([r, g, b]),
            _ => None,
        },
    };
    Ok(VertexSelection {
        xyz: [x, y, z],
        colour,
    })
}

/// A reader over a binary or ascii body, one value at a time.
struct Body<'a> {
    bytes: &'a [u8],
    position: usize,
    encoding: Encoding,
}

impl Body<'_> {
    fn value(&mut self, scalar: Scalar, what: &str) -> Result<f64, FormatError> {
        match self.encoding {
            Encoding::Ascii => {
                let rest = &self.bytes[self.position..];
                let start = rest
                    .iter()
                    .position(|b| !b.is_ascii_whitespace())
                    .ok_or_else(|| FormatError::new(format!("data ends in {what}")))?;
                let length = rest[start..]
                    .iter()
                    .position(|b| b.is_ascii_whitespace())
                    .unwrap_or(rest.len() - start);
                let token = &rest[start..start + length];
                self.position += start + length;
                std::str::from_utf8(token)
                    .ok()
                    .and_then(|text| text.parse::<f64>().ok())
                    .ok_or_else(|| {
                        FormatError::new(format!(
                            "{what}: `{}` is not a number",
                            String::from_utf8_lossy(token)
                        ))
                    })
            }
            Encoding::LittleEndian | Encoding::BigEndian => {
                let raw = self
                    .bytes
                    .get(self.position..self.position + scalar.size())
                    .ok_or_else(|| FormatError::new(format!("data ends in {what}")))?;
                self.position += scalar.size();
                Ok(scalar.read_f64(raw, self.encoding == Encoding::BigEndian))
            }
        }
    }

    /// Steps over one instance of `element`, reading list lengths as it goes.
    fn skip(&mut self, element: &Element, index: usize) -> Result<(), FormatError> {
        for property in &element.properties {
            match property {
                Property::Scalar { scalar, name } => {
                    self.skip_values(*scalar, 1, &element.name, index, name)?;
                }
                Property::List { count, item, name } => {
                    let what = format!("{} {index}: {name}", element.name);
                    let length = self.value(*count, &what)?;
                    if !(0.0..=1e9).contains(&length) || length.fract() != 0.0 {
                        return Err(FormatError::new(format!("{what}: list length {length}")));
                    }
                    self.skip_values(*item, length as usize, &element.name, index, name)?;
                }
            }
        }
        Ok(())
    }

    fn skip_values(
        &mut self,
        scalar: Scalar,
        count: usize,
        element: &str,
        index: usize,
        name: &str,
    ) -> Result<(), FormatError> {
        if self.encoding == Encoding::Ascii {
            for _ in 0..count {
                self.value(scalar, &format!("{element} {index}: {name}"))?;
            }
            return Ok(());
        }
        let bytes = scalar.size().saturating_mul(count);
        if self.position.saturating_add(bytes) > self.bytes.len() {
            return Err(FormatError::new(format!(
                "data ends in {element} {index}: {name}"
            )));
        }
        self.position += bytes;
        Ok(())
    }
}

/// The fewest bytes one instance of `element` takes in this encoding.
fn minimum_size(element: &Element, encoding: Encoding) -> usize {
    element
        .properties
        .iter()
        .map(|property| match (encoding, property) {
            (Encoding::Ascii, _) => 2,
            (_, Property::Scalar { scalar, .. }) => scalar.size(),
            (_, Property::List { count, .. }) => count.size(),
        })
        .sum::<usize>()
        .max(1)
}

/// Reads a PLY file from memory.
pub fn read_ply(bytes: &[u8]) -> Result<CloudFile, FormatError> {
    let header = parse_header(bytes)?;
    let vertex_index = header
        .elements
        .iter()
        .position(|e| e.name == "vertex")
        .ok_or_else(|| FormatError::new("the header has no vertex element"))?;
    let vertex = &header.elements[vertex_index];
    let selection = select(vertex)?;
    let mut body = Body {
        bytes: &bytes[header.body_start.min(bytes.len())..],
        position: 0,
        encoding: header.encoding,
    };
    for element in &header.elements[..vertex_index] {
        if element
            .count
            .saturating_mul(minimum_size(element, header.encoding))
            > body.bytes.len()
        {
            return Err(FormatError::new(format!(
                "element {} declares {} instances, more than the data can hold",
                element.name, element.count
            )));
        }
        for index in 0..element.count {
            body.skip(element, index)?;
        }
    }
    let remaining = body.bytes.len() - body.position;
    let minimum = minimum_size(vertex, header.encoding);
    if vertex.count.saturating_mul(minimum) > remaining + 1 {
        return Err(FormatError::new(format!(
            "element vertex declares {} vertices of at least {minimum} bytes but only {remaining} \
             bytes of data follow",
            vertex.count
        )));
    }
    let cloud = read_vertices(&mut body, vertex, &selection)?;
    let organized = header
        .organized
        .filter(|&(w, h)| u64::from(w) * u64::from(h) == cloud.len() as u64 && h > 1);
    Ok(CloudFile {
        cloud: Cloud { organized, ..cloud },
        format: Format::Ply,
        encoding: header.encoding.as_str().to_owned(),
        fields: vertex
            .properties
            .iter()
            .map(|p| p.name().to_owned())
            .collect(),
    })
}

fn read_vertices(
    body: &mut Body<'_>,
    vertex: &Element,
    selection: &VertexSelection,
) -> Result<Cloud, FormatError> {
    let count = vertex.count;
    let mut positions = Vec::with_capacity(count);
    let mut colours = selection.colour.map(|_| Vec::with_capacity(count));
    let fixed_layout: Option<Vec<(usize, Scalar)>> = (body.encoding != Encoding::Ascii)
        .then(|| {
            let mut offset = 0;
            vertex
                .properties
                .iter()
                .map(|property| match property {
                    Property::Scalar { scalar, .. } => {
                        let at = offset;
                        offset += scalar.size();
                        Some((at, *scalar))
                    }
                    Property::List { .. } => None,
                })
                .collect()
        })
        .flatten();
    if let Some(layout) = fixed_layout {
        // Every vertex has the same size: read straight from fixed offsets.
        let step: usize = layout.iter().map(|(_, s)| s.size()).sum();
        let big_endian = body.encoding == Encoding::BigEndian;
        let data = &body.bytes[body.position..];
        if count.saturating_mul(step) > data.len() {
            return Err(FormatError::new(format!(
                "element vertex: {count} vertices of {step} bytes need {} bytes, {} follow",
                count.saturating_mul(step),
                data.len()
            )));
        }
        let [x, y, z] = selection.xyz.map(|index| layout[index]);
        let colour_layout = selection.colour.map(|indices| indices.map(|i| layout[i]));
        let f32_xyz = [x, y, z].iter().all(|(_, scalar)| *scalar == Scalar::F32);
        let u8_colour = colour_layout.is_none_or(|c| c.iter().all(|(_, s)| *s == Scalar::U8));
        if f32_xyz && u8_colour && !big_endian {
            // The usual layout (RealSense, Open3D, this writer): straight little-endian reads.
            let at = |row: &[u8], offset: usize| {
                f32::from_le_bytes([
                    row[offset],
                    row[offset + 1],
                    row[offset + 2],
                    row[offset + 3],
                ])
            };
            for row in data.chunks_exact(step.max(1)).take(count) {
                positions.push([at(row, x.0), at(row, y.0), at(row, z.0)]);
                if let (Some(colours), Some([r, g, b])) = (colours.as_mut(), colour_layout) {
                    colours.push([row[r.0], row[g.0], row[b.0]]);
                }
            }
            body.position += count * step;
            return Ok(Cloud {
                positions,
                colours,
                ..Cloud::default()
            });
        }
        for row in data.chunks_exact(step.max(1)).take(count) {
            let value =
                |(offset, scalar): (usize, Scalar)| scalar.read_f32(&row[offset..], big_endian);
            positions.push([value(x), value(y), value(z)]);
            if let (Some(colours), Some(channels)) = (colours.as_mut(), colour_layout) {
                colours.push(channels.map(|(offset, scalar)| {
                    colour_channel(scalar, scalar.read_f64(&row[offset..], big_endian))
                }));
            }
        }
        body.position += count * step;
    } else {
        let mut values = vec![0.0f64; vertex.properties.len()];
        for index in 0..count {
            for (slot, property) in values.iter_mut().zip(&vertex.properties) {
                match property {
                    Property::Scalar { scalar, name } => {
                        *slot = body.value(*scalar, &format!("vertex {index}: {name}"))?;
                    }
                    Property::List { .. } => {
                        let single = Element {
                            name: "vertex".to_owned(),
                            count: 1,
                            properties: vec![property.clone()],
                        };
                        body.skip(&single, index)?;
                    }
                }
            }
            let [x, y, z] = selection.xyz;
            positions.push([values[x] as f32, values[y] as f32, values[z] as f32]);
            if let (Some(colours), Some(channels)) = (colours.as_mut(), selection.colour) {
                colours.push(channels.map(|i| {
                    let scalar = match &vertex.properties[i] {
                        Property::Scalar { scalar, .. } => *scalar,
                        Property::List { item, .. } => *item,
                    };
                    colour_channel(scalar, values[i])
                }));
            }
        }
    }
    Ok(Cloud {
        positions,
        colours,
        ..Cloud::default()
    })
}

/// Writes a cloud as binary little-endian PLY: x y z float, and red green blue uchar when
/// the cloud has colour. An organized cloud's width and height go in a comment.
pub fn write_ply(cloud: &Cloud) -> Vec<u8> {
    let mut header =
        String::from("ply\nformat binary_little_endian 1.0\ncomment written by pushdrag\n");
    if let Some((width, height)) = cloud.organized {
        header.push_str(&format!("comment {ORGANIZED_COMMENT} {width} {height}\n"));
    }
    header.push_str(&format!(
        "element vertex {}\nproperty float x\nproperty float y\nproperty float z\n",
        cloud.len()
    ));
    if cloud.colours.is_some() {
        header.push_str("property uchar red\nproperty uchar green\nproperty uchar blue\n");
    }
    header.push_str("end_header\n");
    let step = if cloud.colours.is_some() { 15 } else { 12 };
    let mut out = header.into_bytes();
    out.reserve(cloud.len() * step);
    for (index, p) in cloud.positions.iter().enumerate() {
        for value in p {
            out.extend_from_slice(&value.to_le_bytes());
        }
        if let Some(colours) = &cloud.colours {
            out.extend_from_slice(&colours.get(index).copied().unwrap_or([0; 3]));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_ascii_with_faces_and_float_colour() {
        let text = "ply\r\nformat ascii 1.0\r\ncomment hi\r\nobj_info x\r\nelement vertex 3 \r\n\
            property float x\r\nproperty float y\r\nproperty double z\r\n\
            property float red\r\nproperty float green\r\nproperty float blue\r\n\
            element face 1\r\nproperty list uchar int vertex_indices\r\nend_header\r\n\
            0 0 0 1 0 0\r\n1 0 0 0 1 0\r\n0 1 0 0 0 0.5\r\n3 0 1 2\r\n";
        let file = read_ply(text.as_bytes()).expect("valid");
        assert_eq!(file.cloud.len(), 3);
        assert_eq!(file.fields, ["x", "y", "z", "red", "green", "blue"]);
        assert_eq!(file.cloud.colours.as_ref().map(|c| c[2]), Some([0, 0, 128]));
    }

    #[test]
    fn round_trips_binary_and_rejects_short_data() {
        let cloud = Cloud {
            positions: vec![[1.0, 2.0, 3.0], [f32::NAN, 0.0, -1.0]],
            colours: Some(vec![[9, 8, 7], [1, 2, 3]]),
            organized: Some((1, 2)),
            ..Cloud::default()
        };
        let bytes = write_ply(&cloud);
        let file = read_ply(&bytes).expect("reads back");
        assert_eq!(file.encoding, "binary_little_endian");
        assert_eq!(file.cloud.colours, cloud.colours);
        assert_eq!(file.cloud.organized, Some((1, 2)));
        assert!(read_ply(&bytes[..bytes.len() - 1]).is_err());
    }

    #[test]
    fn huge_vertex_counts_fail_at_once() {
        let text = "ply\nformat binary_little_endian 1.0\nelement vertex 1000000000000\n\
            property float x\nproperty float y\nproperty float z\nend_header\n";
        let error = read_ply(text.as_bytes()).expect_err("too many");
        assert!(error.to_string().contains("1000000000000"), "{error}");
    }
}
