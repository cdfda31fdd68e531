//! PCD 0.5-0.7 (the Point Cloud Library's format): ascii, binary and binary_compressed.
//!
//! Any field set is read; x, y and z are required, `rgb`/`rgba` (packed in F4, U4 or I4) or
//! separate `r`, `g`, `b` are colour, `_` padding and COUNT > 1 fields are stepped over.
//! Nothing is allocated before the header's sizes are checked against the bytes present.

mod writer;

use super::scalar::{Scalar, colour_channel};
use super::{CloudFile, Format, FormatError, lzf, next_header_line};
use crate::model::{Cloud, unpack_rgb};

/// LZF expands at most 88-fold (a 3-byte reference yields 264 bytes).
const LZF_MAX_EXPANSION: usize = 90;

/// The encodings of a PCD body.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PcdEncoding {
    Ascii,
    Binary,
    BinaryCompressed,
}

impl PcdEncoding {
    pub fn as_str(self) -> &'static str {
        match self {
            PcdEncoding::Ascii => "ascii",
            PcdEncoding::Binary => "binary",
            PcdEncoding::BinaryCompressed => "binary_compressed",
        }
    }
}

#[derive(Clone, Debug)]
struct Field {
    name: String,
    scalar: Scalar,
    count: usize,
    /// Byte offset of the field in a point (binary) or its first value (ascii: value index).
    offset: usize,
    value_index: usize,
}

#[derive(Debug)]
struct Header {
    fields: Vec<Field>,
    width: u64,
    height: u64,
    points: usize,
    encoding: PcdEncoding,
    point_step: usize,
    values_per_point: usize,
    body_start: usize,
}

fn error_at(line: usize, message: impl Into<String>) -> FormatError {
    FormatError::at_line(line, message)
}

fn scalar_of(kind: &str, size: usize) -> Option<Scalar> {
    Some(match (kind, size) {
        ("F", 4) => Scalar::F32,
        ("F", 8) => Scalar::F64,
        ("I", 1) => Scalar::I8,
        ("I", 2) => Scalar::I16,
        ("I", 4) => Scalar::I32,
        ("I", 8) => Scalar::I64,
        ("U", 1) => Scalar::U8,
        ("U", 2) => Scalar::U16,
        ("U", 4) => Scalar::U32,
        ("U", 8) => Scalar::U64,
        _ => return None,
    })
}

fn parse_header(bytes: &[u8]) -> Result<Header, FormatError> {
    let mut names: Option<(usize, Vec<String>)> = None;
    let mut sizes: Option<(usize, Vec<usize>)> = None;
    let mut kinds: Option<(usize, Vec<String>)> = None;
    let mut counts: Option<(usize, Vec<usize>)> = None;
    let mut width: Option<u64> = None;
    let mut height: Option<u64> = None;
    let mut points: Option<(usize, u64)> = None;
    let mut position = 0;
    let mut line_number = 0;
    let (encoding, data_line, body_start) = loop {
        let header_line = next_header_line(bytes, position, line_number, "a DATA line")?;
        line_number = header_line.number;
        position = header_line.end;
        let line = header_line.text.as_str();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let mut tokens = line.split_ascii_whitespace();
        let key = tokens.next().unwrap_or_default().to_ascii_uppercase();
        let values: Vec<&str> = tokens.collect();
        let number = |text: &str, what: &str| -> Result<u64, FormatError> {
            text.parse::<u64>().map_err(|_| {
                error_at(
                    line_number,
                    format!("{what} `{text}` is not a whole number"),
                )
            })
        };
        let numbers = |what: &str| -> Result<Vec<usize>, FormatError> {
            values
                .iter()
                .map(|v| number(v, what).map(|n| n as usize))
                .collect()
        };
        match key.as_str() {
            "VERSION" | "VIEWPOINT" => {}
            "FIELDS" | "COLUMNS" => {
                names = Some((line_number, values.iter().map(|v| v.to_string()).collect()))
            }
            "SIZE" => sizes = Some((line_number, numbers("SIZE")?)),
            "TYPE" => {
                kinds = Some((
                    line_number,
                    values.iter().map(|v| v.to_ascii_uppercase()).collect(),
                ))
            }
            "COUNT" => counts = Some((line_number, numbers("COUNT")?)),
            "WIDTH" | "HEIGHT" | "POINTS" => {
                let [value] = values[..] else {
                    return Err(error_at(line_number, format!("{key} needs one value")));
                };
                let value = number(value, &key)?;
                match key.as_str() {
                    "WIDTH" => width = Some(value),
                    "HEIGHT" => height = Some(value),
                    _ => points = Some((line_number, value)),
                }
            }
            "DATA" => {
                let encoding = match values.first().map(|v| v.to_ascii_lowercase()).as_deref() {
                    Some("ascii") => PcdEncoding::Ascii,
                    Some("binary") => PcdEncoding::Binary,
                    Some("binary_compressed") => PcdEncoding::BinaryCompressed,
                    other => {
                        return Err(error_at(
                            line_number,
                            format!(
                                "DATA `{}` is not ascii, binary or binary_compressed",
                                other.unwrap_or("")
                            ),
                        ));
                    }
                };
                break (encoding, line_number, position);
            }
            // Unknown keys are tolerated, as PCL does.
            _ => {}
        }
    };

    let (_, names) = names.ok_or_else(|| error_at(data_line, "the header has no FIELDS line"))?;
    let (sizes_line, sizes) =
        sizes.ok_or_else(|| error_at(data_line, "the header has no SIZE line"))?;
    let (kinds_line, kinds) =
        kinds.ok_or_else(|| error_at(data_line, "the header has no TYPE line"))?;
    if sizes.len() != names.len() {
        return Err(error_at(
            sizes_line,
            format!(
                "FIELDS lists {} fields but SIZE {}",
                names.len(),
                sizes.len()
            ),
        ));
    }
    if kinds.len() != names.len() {
        return Err(error_at(
            kinds_line,
            format!(
                "FIELDS lists {} fields but TYPE {}",
                names.len(),
                kinds.len()
            ),
        ));
    }
    let counts = match counts {
        Some((line, counts)) if counts.len() != names.len() => {
            return Err(error_at(
                line,
                format!(
                    "FIELDS lists {} fields but COUNT {}",
                    names.len(),
                    counts.len()
                ),
            ));
        }
        Some((line, counts)) => {
            if counts.contains(&0) {
                return Err(error_at(line, "COUNT 0 is not a field"));
            }
            counts
        }
        None => vec![1; names.len()],
    };
    let mut fields = Vec::with_capacity(names.len());
    let mut offset = 0usize;
    let mut value_index = 0usize;
    for (index, name) in names.iter().enumerate() {
        let scalar = scalar_of(&kinds[index], sizes[index]).ok_or_else(|| {
            error_at(
                kinds_line,
                format!(
                    "field {name}: TYPE {} with SIZE {} is not a PCD type",
                    kinds[index], sizes[index]
                ),
            )
        })?;
        let count = counts[index];
        fields.push(Field {
            name: name.clone(),
            scalar,
            count,
            offset,
            value_index,
        });
        offset = count
            .checked_mul(scalar.size())
            .and_then(|bytes| offset.checked_add(bytes))
            .ok_or_else(|| error_at(sizes_line, "the point size overflows"))?;
        value_index = value_index.saturating_add(count);
    }
    let width = width.ok_or_else(|| error_at(data_line, "the header has no WIDTH line"))?;
    let height = height.unwrap_or(1);
    let declared = width
        .checked_mul(height)
        .ok_or_else(|| error_at(data_line, "WIDTH x HEIGHT overflows"))?;
    let points = match points {
        Some((line, points)) if points != declared => {
            return Err(error_at(
                line,
                format!("WIDTH {width} x HEIGHT {height} = {declared} but POINTS {points}"),
            ));
        }
        Some((_, points)) => points,
        None => declared,
    };
    let points = usize::try_from(points)
        .map_err(|_| error_at(data_line, format!("POINTS {points} is too many")))?;
    Ok(Header {
        fields,
        width,
        height,
        points,
        encoding,
        point_step: offset,
        values_per_point: value_index,
        body_start,
    })
}

/// Where the values this reader uses sit.
struct Selection {
    xyz: [usize; 3],
    colour: Option<ColourSource>,
}

enum ColourSource {
    Packed(usize),
    Channels([usize; 3]),
}

fn select(header: &Header) -> Result<Selection, FormatError> {
    let find = |name: &str| header.fields.iter().position(|f| f.name == name);
    let (Some(x), Some(y), Some(z)) = (find("x"), find("y"), find("z")) else {
        let names: Vec<&str> = header.fields.iter().map(|f| f.name.as_str()).collect();
        return Err(FormatError::new(format!(
            "FIELDS has no x, y and z (it has {})",
            names.join(", ")
        )));
    };
    let colour = match (
        find("rgb").or_else(|| find("rgba")),
        find("r"),
        find("g"),
        find("b"),
    ) {
        (Some(packed), _, _, _) if header.fields[packed].scalar.size() == 4 => {
            Some(ColourSource::Packed(packed))
        }
        (_, Some(r), Some(g), Some(b)) => Some(ColourSource::Channels([r, g, b])),
        _ => None,
    };
    Ok(Selection {
        xyz: [x, y, z],
        colour,
    })
}

/// Reads a PCD file from memory.
pub fn read_pcd(bytes: &[u8]) -> Result<CloudFile, FormatError> {
    let header = parse_header(bytes)?;
    let selection = select(&header)?;
    let body = &bytes[header.body_start.min(bytes.len())..];
    let points = header.points;
    let mut cloud = match header.encoding {
        PcdEncoding::Ascii => read_ascii(&header, &selection, body)?,
        PcdEncoding::Binary => {
            let needed = points.checked_mul(header.point_step);
            if needed.is_none_or(|needed| needed > body.len()) {
                return Err(FormatError::new(format!(
                    "binary data holds {} bytes but POINTS {points} x point size {} needs {}",
                    body.len(),
                    header.point_step,
                    needed.map_or("more".to_owned(), |n| n.to_string())
                )));
            }
            let strides = header
                .fields
                .iter()
                .map(|f| (f.offset, header.point_step))
                .collect::<Vec<_>>();
            extract(&header, &selection, body, &strides)
        }
        PcdEncoding::BinaryCompressed => {
            let data = decompress_body(&header, body)?;
            let strides = header
                .fields
                .iter()
                .map(|f| (f.offset * points, f.scalar.size() * f.count))
                .collect::<Vec<_>>();
            extract(&header, &selection, &data, &strides)
        }
    };
    if header.height > 1 {
        cloud.organized = Some((
            u32::try_from(header.width).unwrap_or(u32::MAX),
            u32::try_from(header.height).unwrap_or(u32::MAX),
        ));
    }
    Ok(CloudFile {
        cloud,
        format: Format::Pcd,
        encoding: header.encoding.as_str().to_owned(),
        fields: header.fields.iter().map(|f| f.name.clone()).collect(),
    })
}

fn decompress_body(header: &Header, body: &[u8]) -> Result<Vec<u8>, FormatError> {
    let word = |at: usize| -> Option<usize> {
        let raw = body.get(at..at + 4)?;
        Some(u32::from_le_bytes([raw[0], raw[1], raw[2], raw[3]]) as usize)
    };
    let (Some(compressed_size), Some(uncompressed_size)) = (word(0), word(4)) else {
        return Err(FormatError::new(
            "binary_compressed data ends before its two size words",
        ));
    };
    let expected = header.points.checked_mul(header.point_step);
    if expected != Some(uncompressed_size) {
        return Err(FormatError::new(format!(
            "binary_compressed block decompresses to {uncompressed_size} bytes but POINTS {} x \
             point size {} needs {}",
            header.points,
            header.point_step,
            expected.map_or("more".to_owned(), |n| n.to_string())
        )));
    }
    let compressed = body.get(8..8 + compressed_size).ok_or_else(|| {
        FormatError::new(format!(
            "binary_compressed block of {compressed_size} bytes is cut off: only {} follow",
            body.len().saturating_sub(8)
        ))
    })?;
    if uncompressed_size > compressed_size.saturating_mul(LZF_MAX_EXPANSION) + 64 {
        return Err(FormatError::new(format!(
            "binary_compressed block claims {uncompressed_size} bytes from {compressed_size}: \
             more than LZF can expand"
        )));
    }
    if uncompressed_size == 0 {
        return Ok(Vec::new());
    }
    lzf::decompress(compressed, uncompressed_size)
        .map_err(|error| FormatError::new(format!("binary_compressed block: {error}")))
}

/// Copies positions and colours out of binary data laid out as `(base, stride)` per field.
fn extract(
    header: &Header,
    selection: &Selection,
    data: &[u8],
    strides: &[(usize, usize)],
) -> Cloud {
    let points = header.points;
    let field = |index: usize| (&header.fields[index], strides[index]);
    let axes = selection.xyz.map(field);
    let mut positions = Vec::with_capacity(points);
    let all_f32 = axes.iter().all(|(f, _)| f.scalar == Scalar::F32);
    if all_f32 {
        for point in 0..points {
            let value = |axis: usize| {
                let (_, (base, stride)) = axes[axis];
                let at = base + point * stride;
                f32::from_le_bytes([data[at], data[at + 1], data[at + 2], data[at + 3]])
            };
            positions.push([value(0), value(1), value(2)]);
        }
    } else {
        for point in 0..points {
            let value = |axis: usize| {
                let (field, (base, stride)) = axes[axis];
                field.scalar.read_f32(&data[base + point * stride..], false)
            };
            positions.push([value(0), value(1), value(2)]);
        }
    }
    let colours = selection.colour.as_ref().map(|source| match source {
        ColourSource::Packed(index) => {
            let (field, (base, stride)) = field(*index);
            (0..points)
                .map(|point| {
                    unpack_rgb(
                        field
                            .scalar
                            .read_bits(&data[base + point * stride..], false),
                    )
                })
                .collect()
        }
        ColourSource::Channels(indices) => {
            let channels = indices.map(field);
            (0..points)
                .map(|point| {
                    channels.map(|(field, (base, stride))| {
                        let value = field.scalar.read_f64(&data[base + point * stride..], false);
                        colour_channel(field.scalar, value)
                    })
                })
                .collect()
        }
    });
    Cloud {
        positions,
        colours,
        ..Cloud::default()
    }
}

fn read_ascii(header: &Header, selection: &Selection, body: &[u8]) -> Result<Cloud, FormatError> {
    let points = header.points;
    let values_per_point = header.values_per_point.max(1);
    // Each value takes at least one character and one separator.
    if points.saturating_mul(values_per_point) > body.len() / 2 + 1 {
        return Err(FormatError::new(format!(
            "POINTS {points} x {values_per_point} values cannot fit in {} bytes of ascii data",
            body.len()
        )));
    }
    let text = std::str::from_utf8(body)
        .map_err(|error| FormatError::new(format!("ascii data is not text: {error}")))?;
    let mut tokens = text.split_ascii_whitespace();
    let mut positions = Vec::with_capacity(points);
    let mut colours = selection
        .colour
        .as_ref()
        .map(|_| Vec::with_capacity(points));
    let mut values = vec![""; values_per_point];
    let value_of = |values: &[&str], index: usize, point: usize| -> Result<f64, FormatError> {
        let field = &header.fields[index];
        let text = values[field.value_index];
        text.parse::<f64>().map_err(|_| {
            FormatError::new(format!(
                "point {point}: {} `{text}` is not a number",
                field.name
            ))
        })
    };
    for point in 0..points {
        for slot in values.iter_mut() {
            *slot = tokens.next().ok_or_else(|| {
                FormatError::new(format!(
                    "ascii data ends in point {point} of {points} (POINTS says {points})"
                ))
            })?;
        }
        let [x, y, z] = selection.xyz;
        positions.push([
            value_of(&values, x, point)? as f32,
            value_of(&values, y, point)? as f32,
            value_of(&values, z, point)? as f32,
        ]);
        if let (Some(colours), Some(source)) = (colours.as_mut(), selection.colour.as_ref()) {
            let colour = match source {
                ColourSource::Packed(index) => {
                    let field = &header.fields[*index];
                    let value = value_of(&values, *index, point)?;
                    let bits = match field.scalar {
                        Scalar::F32 | Scalar::F64 => (value as f32).to_bits(),
                        _ => value as i64 as u32,
                    };
                    unpack_rgb(bits)
                }
                ColourSource::Channels(indices) => {
                    let mut colour = [0u8; 3];
                    for (channel, &index) in colour.iter_mut().zip(indices) {
                        let value = value_of(&values, index, point)?;
                        *channel = colour_channel(header.fields[index].scalar, value);
                    }
                    colour
                }
            };
            colours.push(colour);
        }
    }
    Ok(Cloud {
        positions,
        colours,
        ..Cloud::default()
    })
}

pub use writer::{PcdLayout, PcdRgb, write_pcd, write_pcd_with};

#[cfg(test)]
mod tests {
    use super::*;

    const ASCII: &str = "# comment\nVERSION 0.7\nFIELDS x y z rgb\nSIZE 4 4 4 4\nTYPE F F F U\n\
        COUNT 1 1 1 1\nWIDTH 2\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 2\nDATA ascii\n\
        1 2 3 16711680\nnan 0.5 -1 255\n";

    #[test]
    fn reads_ascii_with_nan_and_colour() {
        let file = read_pcd(ASCII.as_bytes()).expect("valid");
        assert_eq!(file.fields, ["x", "y", "z", "rgb"]);
        assert_eq!(file.cloud.len(), 2);
        assert_eq!(file.cloud.positions[0], [1.0, 2.0, 3.0]);
        assert!(file.cloud.positions[1][0].is_nan());
        assert_eq!(file.cloud.colours, Some(vec![[255, 0, 0], [0, 0, 255]]));
        assert_eq!(file.cloud.finite_count(), 1);
    }

    #[test]
    fn header_errors_name_the_line() {
        let bad = ASCII.replace("SIZE 4 4 4 4", "SIZE 4 4 4");
        let error = read_pcd(bad.as_bytes()).expect_err("mismatch");
        assert_eq!(
            error.to_string(),
            "line 4: FIELDS lists 4 fields but SIZE 3"
        );
        let bad = ASCII.replace("POINTS 2", "POINTS 3");
        let error = read_pcd(bad.as_bytes()).expect_err("points");
        assert!(error.to_string().contains("but POINTS 3"), "{error}");
        let no_z = ASCII.replace("x y z rgb", "x y q rgb");
        assert!(read_pcd(no_z.as_bytes()).is_err());
    }

    #[test]
    fn huge_point_counts_fail_before_allocating() {
        let claim = ASCII
            .replace("WIDTH 2", "WIDTH 1000000000000")
            .replace("POINTS 2", "POINTS 1000000000000");
        let error = read_pcd(claim.as_bytes()).expect_err("too many");
        assert!(error.to_string().contains("cannot fit"), "{error}");
        for data in ["binary", "binary_compressed"] {
            let claim = claim.replace("DATA ascii", &format!("DATA {data}"));
            assert!(read_pcd(claim.as_bytes()).is_err(), "{data}");
        }
    }

    #[test]
    fn every_encoding_round_trips() {
        let cloud = Cloud {
            positions: vec![[0.1, -0.2, 0.3], [f32::NAN, 1.0, 2.0], [1e-7, 5e6, -0.0]],
            colours: Some(vec![[1, 2, 3], [250, 128, 0], [0, 0, 0]]),
            organized: Some((3, 1)),
            ..Cloud::default()
        };
        for encoding in [
            PcdEncoding::Ascii,
            PcdEncoding::Binary,
            PcdEncoding::BinaryCompressed,
        ] {
            let file = read_pcd(&write_pcd(&cloud, encoding)).expect("reads back");
            assert_eq!(file.encoding, encoding.as_str());
            assert_eq!(file.cloud.colours, cloud.colours);
            for (read, written) in file.cloud.positions.iter().zip(&cloud.positions) {
                for axis in 0..3 {
                    assert_eq!(
                        read[axis].to_bits(),
                        written[axis].to_bits(),
                        "{encoding:?}"
                    );
                }
            }
        }
    }
}
