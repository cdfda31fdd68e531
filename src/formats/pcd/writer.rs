//! Writing PCD 0.7 files (ASCII, binary, binary_compressed), as the synthetic sessions, the
//! tests and `pushdrag export` need them.

use super::PcdEncoding;
use crate::formats::lzf;
use crate::model::{Cloud, pack_rgb};

/// How the packed `rgb` field is typed; its bits are `0x00RRGGBB` either way.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum PcdRgb {
    /// `TYPE U` (what pushdrag has always written for its sessions).
    #[default]
    Unsigned,
    /// `TYPE F`: the bits read as a float, as PCL's `PointXYZRGB` declares `rgb` (PCL's
    /// readers match a field by name *and* type, so this is the one they put in a point's
    /// colour).
    Float,
}

/// Everything a PCD file is written with beyond its cloud.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PcdLayout {
    pub encoding: PcdEncoding,
    pub rgb: PcdRgb,
    /// The `VIEWPOINT` line: where the sensor was in the cloud's frame, `tx ty tz qw qx qy qz`
    /// (PCL's `sensor_origin_` and `sensor_orientation_`).
    pub viewpoint: [f64; 7],
}

impl PcdLayout {
    /// `encoding`, `rgb` typed `U`, the sensor at the origin.
    pub fn new(encoding: PcdEncoding) -> PcdLayout {
        PcdLayout {
            encoding,
            rgb: PcdRgb::Unsigned,
            viewpoint: [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0],
        }
    }
}

/// Writes a cloud as PCD 0.7 with fields x y z (F4) and, with colour, rgb (U4).
pub fn write_pcd(cloud: &Cloud, encoding: PcdEncoding) -> Vec<u8> {
    write_pcd_with(cloud, &PcdLayout::new(encoding))
}

/// Writes a cloud as PCD 0.7 with fields x y z (F4) and, with colour, rgb (4 bytes, typed as
/// `layout` says); `WIDTH` x `HEIGHT` is the cloud's organization, else `points` x 1.
pub fn write_pcd_with(cloud: &Cloud, layout: &PcdLayout) -> Vec<u8> {
    let encoding = layout.encoding;
    let has_colour = cloud.colours.is_some();
    let (width, height) = cloud.dimensions();
    let points = cloud.len();
    let rgb_type = match layout.rgb {
        PcdRgb::Unsigned => "U",
        PcdRgb::Float => "F",
    };
    let (fields, sizes, types, counts) = if has_colour {
        (
            "x y z rgb",
            "4 4 4 4",
            format!("F F F {rgb_type}"),
            "1 1 1 1",
        )
    } else {
        ("x y z", "4 4 4", "F F F".to_owned(), "1 1 1")
    };
    let viewpoint = layout.viewpoint.map(|value| value.to_string()).join(" ");
    let mut out = format!(
        "# .PCD v0.7 - Point Cloud Data file format (written by pushdrag)\nVERSION 0.7\n\
         FIELDS {fields}\nSIZE {sizes}\nTYPE {types}\nCOUNT {counts}\nWIDTH {width}\n\
         HEIGHT {height}\nVIEWPOINT {viewpoint}\nPOINTS {points}\nDATA {}\n",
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
                    let _ = match layout.rgb {
                        PcdRgb::Unsigned => write!(out, " {}", colour_bits(index)),
                        // The shortest text that reads back as the same float.
                        PcdRgb::Float => write!(out, " {:e}", f32::from_bits(colour_bits(index))),
                    };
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

#[cfg(test)]
mod tests {
    use super::super::read_pcd;
    use super::*;

    #[test]
    fn float_typed_rgb_reads_back_as_the_same_colours_in_every_encoding() {
        // Every red, green and blue level, and the corners of the cube.
        let mut colours: Vec<[u8; 3]> = (0..=255u8)
            .flat_map(|level| [[level, 0, 0], [0, level, 0], [0, 0, level], [level; 3]])
            .collect();
        colours.extend([[255, 255, 0], [255, 0, 255], [0, 255, 255], [1, 254, 127]]);
        let cloud = Cloud {
            positions: vec![[0.25, -0.5, f32::NAN]; colours.len()],
            colours: Some(colours),
            ..Cloud::default()
        };
        for encoding in [
            PcdEncoding::Ascii,
            PcdEncoding::Binary,
            PcdEncoding::BinaryCompressed,
        ] {
            let layout = PcdLayout {
                rgb: PcdRgb::Float,
                ..PcdLayout::new(encoding)
            };
            let bytes = write_pcd_with(&cloud, &layout);
            let text = String::from_utf8_lossy(&bytes);
            assert!(text.contains("\nTYPE F F F F\n"), "{encoding:?}");
            let file = read_pcd(&bytes).expect("reads back");
            assert_eq!(file.cloud.colours, cloud.colours, "{encoding:?}");
        }
    }

    #[test]
    fn the_viewpoint_line_holds_the_sensor_pose() {
        let layout = PcdLayout {
            viewpoint: [0.5, -0.25, 1.0, 0.5, -0.5, 0.5, -0.5],
            ..PcdLayout::new(PcdEncoding::Binary)
        };
        let bytes = write_pcd_with(&Cloud::default(), &layout);
        assert!(
            String::from_utf8_lossy(&bytes).contains("\nVIEWPOINT 0.5 -0.25 1 0.5 -0.5 0.5 -0.5\n")
        );
    }
}
