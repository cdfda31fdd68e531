//! Writing PCD 0.7 files (ASCII, binary, binary_compressed), as the synthetic sessions and
//! the tests need them.

use super::PcdEncoding;
use crate::formats::lzf;
use crate::model::{Cloud, pack_rgb};

/// Writes a cloud as PCD 0.7 with fields x y z (F4) and, with colour, rgb (U4).
pub fn write_pcd(cloud: &Cloud, encoding: PcdEncoding) -> Vec<u8> {
    let has_colour = cloud.colours.is_some();
    let (width, height) = cloud.dimensions();
    let points = cloud.len();
    let (fields, sizes, types, counts) = if has_colour {
        ("x y z rgb", "4 4 4 4", "F F F U", "1 1 1 1")
    } else {
        ("x y z", "4 4 4", "F F F", "1 1 1")
    };
    let mut out = format!(
        "# .PCD v0.7 - Point Cloud Data file format (written by pushdrag)\nVERSION 0.7\n\
         FIELDS {fields}\nSIZE {sizes}\nTYPE {types}\nCOUNT {counts}\nWIDTH {width}\n\
         HEIGHT {height}\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {points}\nDATA {}\n",
        encoding.as_str()
    )
    .into_bytes();
    let colour_bits = |index: usize| {
        cloud
            .colours
            .as_ref()
            .and_then(|colours| colours.get(index))
            .map_or(0, |&c| pack_rgb(c))
    };
    match encoding {
        PcdEncoding::Ascii => {
            use std::io::Write;
            let text = |value: f32| {
                if value.is_nan() {
                    "nan".to_owned()
                } else {
                    value.to_string()
                }
            };
            for (index, p) in cloud.positions.iter().enumerate() {
                let _ = write!(out, "{} {} {}", text(p[0]), text(p[1]), text(p[2]));
                if has_colour {
                    let _ = write!(out, " {}", colour_bits(index));
                }
                out.push(b'\n');
            }
        }
        PcdEncoding::Binary => {
            let step = if has_colour { 16 } else { 12 };
            out.reserve(points * step);
            for (index, p) in cloud.positions.iter().enumerate() {
                for value in p {
                    out.extend_from_slice(&value.to_le_bytes());
                }
                if has_colour {
                    out.extend_from_slice(&colour_bits(index).to_le_bytes());
                }
            }
        }
        PcdEncoding::BinaryCompressed => {
            let fields = if has_colour { 4 } else { 3 };
            let mut field_major = Vec::with_capacity(points * 4 * fields);
            for axis in 0..3 {
                for p in &cloud.positions {
                    field_major.extend_from_slice(&p[axis].to_le_bytes());
                }
            }
            if has_colour {
                for index in 0..points {
                    field_major.extend_from_slice(&colour_bits(index).to_le_bytes());
                }
            }
            let compressed = lzf::compress(&field_major);
            out.extend_from_slice(&(compressed.len() as u32).to_le_bytes());
            out.extend_from_slice(&(field_major.len() as u32).to_le_bytes());
            out.extend_from_slice(&compressed);
        }
    }
    out
}
