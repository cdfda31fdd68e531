//! `sensor_msgs/Image` and `sensor_msgs/CompressedImage` (CDR or ROS 1) into depth in metres
//! or 8-bit RGB: raw depth `16UC1` (millimetres) and `32FC1` (metres), raw colour `rgb8`,
//! `bgr8`, `rgba8`, `bgra8`, `mono8` with `step` padding and either byte order; JPEG and PNG
//! colour; `image_transport`'s `compressedDepth` (a 12-byte header, then a 16-bit PNG) and a
//! plain 16-bit PNG depth. A compressed image whose header claims more pixels than
//! [`MAX_PIXELS`] is refused before it is decoded.

use super::serialization::{Message, MessageError};
use crate::perception::deproject::{ColourImage, DepthImage, millimetres_to_metres};
use image::GenericImageView as _;
use std::borrow::Cow;

/// The most pixels a compressed image may claim (2048 x 1536, 3.1 megapixels): larger is
/// refused unread. A depth image that large, decoded (2 bytes a pixel), in metres (4) and
/// deprojected (12), stays within 64 MiB, the fixed part of every reader's allocation bound;
/// colour cameras record at most 1920 x 1080 on a D435.
pub const MAX_PIXELS: u64 = 2048 * 1536;

/// A depth image as decoded, in the unit it holds: millimetres (`16UC1`, 0 for no return)
/// or metres (`32FC1`, NaN for no return).
#[derive(Clone, Debug, PartialEq)]
pub enum DepthPixels {
    Millimetres {
        width: u32,
        height: u32,
        depth_mm: Vec<u16>,
    },
    Metres(DepthImage),
}

impl DepthPixels {
    /// The depths in metres, as deprojection takes them.
    pub fn into_metres(self) -> DepthImage {
        match self {
            DepthPixels::Millimetres {
                width,
                height,
                depth_mm,
            } => DepthImage {
                width,
                height,
                depth_m: depth_mm.into_iter().map(millimetres_to_metres).collect(),
            },
            DepthPixels::Metres(depth) => depth,
        }
    }

    /// Width and height.
    pub fn size(&self) -> (u32, u32) {
        match self {
            DepthPixels::Millimetres { width, height, .. } => (*width, *height),
            DepthPixels::Metres(depth) => (depth.width, depth.height),
        }
    }
}

/// A `sensor_msgs/Image`, its pixel bytes borrowed from the message.
#[derive(Clone, Debug)]
pub struct RawImage<'a> {
    pub stamp_ns: u64,
    pub frame_id: String,
    pub width: u32,
    pub height: u32,
    pub encoding: String,
    pub big_endian: bool,
    pub step: u32,
    /// Borrowed from a ROS message; owned when decoded from a Foxglove one.
    pub data: Cow<'a, [u8]>,
}

/// A `sensor_msgs/CompressedImage`, its bytes borrowed from the message.
#[derive(Clone, Debug)]
pub struct CompressedImage<'a> {
    pub stamp_ns: u64,
    pub frame_id: String,
    /// `jpeg`, `png`, `rgb8; jpeg compressed bgr8`, `16UC1; compressedDepth png`, ...
    pub format: String,
    /// Borrowed from a ROS message; owned when decoded from a Foxglove one.
    pub data: Cow<'a, [u8]>,
}

/// Either kind of image message.
#[derive(Clone, Debug)]
pub enum ImageMessage<'a> {
    Raw(RawImage<'a>),
    Compressed(CompressedImage<'a>),
}

/// Decodes a `sensor_msgs/Image` (CDR when `cdr`, else ROS 1).
pub fn decode_image(data: &[u8], cdr: bool) -> Result<RawImage<'_>, MessageError> {
    let mut message = Message::of(data, cdr)?;
    let (stamp_ns, frame_id) = message.header()?;
    let height = message.u32("height")?;
    let width = message.u32("width")?;
    let encoding = message.string("encoding")?;
    let big_endian = message.u8("is_bigendian")? != 0;
    let step = message.u32("step")?;
    let length = message.sequence(1, "data")?;
    let data = Cow::Borrowed(message.bytes(length, "data")?);
    Ok(RawImage {
        stamp_ns,
        frame_id,
        width,
        height,
        encoding,
        big_endian,
        step,
        data,
    })
}

/// Decodes a `sensor_msgs/CompressedImage` (CDR when `cdr`, else ROS 1).
pub fn decode_compressed_image(
    data: &[u8],
    cdr: bool,
) -> Result<CompressedImage<'_>, MessageError> {
    let mut message = Message::of(data, cdr)?;
    let (stamp_ns, frame_id) = message.header()?;
    let format = message.string("format")?;
    let length = message.sequence(1, "data")?;
    let data = Cow::Borrowed(message.bytes(length, "data")?);
    Ok(CompressedImage {
        stamp_ns,
        frame_id,
        format,
        data,
    })
}

impl ImageMessage<'_> {
    pub fn stamp_ns(&self) -> u64 {
        match self {
            ImageMessage::Raw(image) => image.stamp_ns,
            ImageMessage::Compressed(image) => image.stamp_ns,
        }
    }

    pub fn frame_id(&self) -> &str {
        match self {
            ImageMessage::Raw(image) => &image.frame_id,
            ImageMessage::Compressed(image) => &image.frame_id,
        }
    }

    /// The encoding (raw) or format (compressed), for messages and `info`.
    pub fn encoding(&self) -> &str {
        match self {
            ImageMessage::Raw(image) => &image.encoding,
            ImageMessage::Compressed(image) => &image.format,
        }
    }

    /// The image as depth in metres.
    pub fn depth(&self) -> Result<DepthImage, MessageError> {
        self.depth_pixels().map(DepthPixels::into_metres)
    }

    /// The image as depth, in the unit it holds.
    pub fn depth_pixels(&self) -> Result<DepthPixels, MessageError> {
        match self {
            ImageMessage::Raw(image) => image.depth_pixels(),
            ImageMessage::Compressed(image) => image.depth_pixels(),
        }
    }

    /// The image as 8-bit RGB.
    pub fn colour(&self) -> Result<ColourImage, MessageError> {
        match self {
            ImageMessage::Raw(image) => image.colour(),
            ImageMessage::Compressed(image) => image.colour(),
        }
    }
}

fn invalid(message: String) -> MessageError {
    MessageError::Invalid(message)
}

impl RawImage<'_> {
    /// The rows of the image, `bytes_per_pixel` each, after checking `step` and the data size.
    fn rows(&self, bytes_per_pixel: usize) -> Result<impl Iterator<Item = &[u8]>, MessageError> {
        let row_bytes = (self.width as usize)
            .checked_mul(bytes_per_pixel)
            .ok_or_else(|| invalid(format!("width {} overflows", self.width)))?;
        let step = self.step as usize;
        if step < row_bytes {
            return Err(invalid(format!(
                "step {step} is less than width {} x {bytes_per_pixel} bytes",
                self.width
            )));
        }
        let needed = step
            .checked_mul(self.height as usize)
            .filter(|&needed| needed <= self.data.len())
            .ok_or_else(|| {
                invalid(format!(
                    "{}x{} with step {step} needs more than the {} data bytes",
                    self.width,
                    self.height,
                    self.data.len()
                ))
            })?;
        Ok(self.data[..needed]
            .chunks_exact(step.max(1))
            .take(self.height as usize)
            .map(move |row| &row[..row_bytes]))
    }

    /// Every pixel, `N` bytes each, through `convert` (one loop per encoding, so that each
    /// is compiled for its own pixel layout).
    fn pixels<const N: usize, T>(
        &self,
        convert: impl Fn([u8; N]) -> T,
    ) -> Result<Vec<T>, MessageError> {
        let rows = self.rows(N)?;
        // Bounded by the data: `rows` checked that height rows of width pixels are there.
        let mut out = Vec::with_capacity(self.width as usize * self.height as usize);
        for row in rows {
            out.extend(row.chunks_exact(N).map(|pixel| {
                let mut bytes = [0u8; N];
                bytes.copy_from_slice(pixel);
                convert(bytes)
            }));
        }
        Ok(out)
    }

    /// The image as depth in metres.
    pub fn depth(&self) -> Result<DepthImage, MessageError> {
        self.depth_pixels().map(DepthPixels::into_metres)
    }

    pub fn depth_pixels(&self) -> Result<DepthPixels, MessageError> {
        let metres = |value: f32| if value > 0.0 { value } else { f32::NAN };
        let millimetres = |depth_mm: Vec<u16>| DepthPixels::Millimetres {
            width: self.width,
            height: self.height,
            depth_mm,
        };
        let in_metres = |depth_m: Vec<f32>| {
            DepthPixels::Metres(DepthImage {
                width: self.width,
                height: self.height,
                depth_m,
            })
        };
        Ok(match (self.encoding.as_str(), self.big_endian) {
            ("16UC1" | "mono16", false) => millimetres(self.pixels(u16::from_le_bytes)?),
            ("16UC1" | "mono16", true) => millimetres(self.pixels(u16::from_be_bytes)?),
            ("32FC1", false) => in_metres(self.pixels(|b: [u8; 4]| metres(f32::from_le_bytes(b)))?),
            ("32FC1", true) => in_metres(self.pixels(|b: [u8; 4]| metres(f32::from_be_bytes(b)))?),
            (other, _) => {
                return Err(invalid(format!(
                    "encoding {other} is not a depth encoding (16UC1 or 32FC1)"
                )));
            }
        })
    }

    pub fn colour(&self) -> Result<ColourImage, MessageError> {
        let rgb = match self.encoding.as_str() {
            "rgb8" => self.pixels(|[r, g, b]: [u8; 3]| [r, g, b])?,
            "bgr8" => self.pixels(|[b, g, r]: [u8; 3]| [r, g, b])?,
            "rgba8" => self.pixels(|[r, g, b, _]: [u8; 4]| [r, g, b])?,
            "bgra8" => self.pixels(|[b, g, r, _]: [u8; 4]| [r, g, b])?,
            "mono8" | "8UC1" => self.pixels(|[grey]: [u8; 1]| [grey, grey, grey])?,
            other => {
                return Err(invalid(format!(
                    "encoding {other} is not a colour encoding (rgb8, bgr8, rgba8, bgra8, mono8)"
                )));
            }
        };
        Ok(ColourImage {
            width: self.width,
            height: self.height,
            rgb,
        })
    }
}

/// The header `image_transport`'s compressedDepth puts before its PNG.
const COMPRESSED_DEPTH_HEADER: usize = 12;

impl CompressedImage<'_> {
    fn is_compressed_depth(&self) -> bool {
        self.format.contains("compressedDepth")
    }

    /// The image as depth in metres.
    pub fn depth(&self) -> Result<DepthImage, MessageError> {
        self.depth_pixels().map(DepthPixels::into_metres)
    }

    pub fn depth_pixels(&self) -> Result<DepthPixels, MessageError> {
        let declared = self.format.split(';').next().unwrap_or("").trim();
        if self.format.contains("rvl") {
            return Err(invalid(format!(
                "format `{}`: RVL depth compression is not read (use png)",
                self.format
            )));
        }
        let (png, quantization) = if self.is_compressed_depth() {
            let header = self
                .data
                .get(..COMPRESSED_DEPTH_HEADER)
                .ok_or_else(|| MessageError::Truncated("the compressedDepth header".to_owned()))?;
            let float = |at: usize| {
                f32::from_le_bytes([header[at], header[at + 1], header[at + 2], header[at + 3]])
            };
            (
                &self.data[COMPRESSED_DEPTH_HEADER..],
                Some((float(4), float(8))),
            )
        } else {
            (&self.data[..], None)
        };
        let decoded = decode_compressed(png, &self.format)?;
        let (width, height) = decoded.dimensions();
        let image::DynamicImage::ImageLuma16(pixels) = decoded else {
            return Err(invalid(format!(
                "format `{}`: the image is not a 16-bit single-channel PNG",
                self.format
            )));
        };
        Ok(match (declared, quantization) {
            ("32FC1", Some((quant_a, quant_b))) => DepthPixels::Metres(DepthImage {
                width,
                height,
                depth_m: pixels
                    .as_raw()
                    .iter()
                    .map(|&inverse| {
                        let metres = quant_a / (f32::from(inverse) - quant_b);
                        if inverse == 0 || !(metres > 0.0 && metres.is_finite()) {
                            f32::NAN
                        } else {
                            metres
                        }
                    })
                    .collect(),
            }),
            ("32FC1", None) => {
                return Err(invalid(format!(
                    "format `{}`: 32FC1 depth needs compressedDepth's quantization",
                    self.format
                )));
            }
            _ => DepthPixels::Millimetres {
                width,
                height,
                depth_mm: pixels.into_raw(),
            },
        })
    }

    pub fn colour(&self) -> Result<ColourImage, MessageError> {
        if self.is_compressed_depth() {
            return Err(invalid(format!(
                "format `{}` is depth, not colour",
                self.format
            )));
        }
        let decoded = decode_compressed(&self.data, &self.format)?;
        let (width, height) = decoded.dimensions();
        let rgb = decoded
            .into_rgb8()
            .into_raw()
            .chunks_exact(3)
            .map(|p| [p[0], p[1], p[2]])
            .collect();
        Ok(ColourImage { width, height, rgb })
    }
}

/// The width and height a JPEG or PNG's header claims, without decoding it.
pub fn compressed_dimensions(bytes: &[u8]) -> Option<(u32, u32)> {
    let bytes = if bytes.len() > COMPRESSED_DEPTH_HEADER
        && !bytes.starts_with(b"\x89PNG")
        && !bytes.starts_with(&[0xFF, 0xD8])
    {
        &bytes[COMPRESSED_DEPTH_HEADER..]
    } else {
        bytes
    };
    image::ImageReader::new(std::io::Cursor::new(bytes))
        .with_guessed_format()
        .ok()?
        .into_dimensions()
        .ok()
}

/// Decodes a JPEG or PNG, refusing one whose header claims more than [`MAX_PIXELS`] before
/// anything the size of the image is allocated.
fn decode_compressed(bytes: &[u8], format: &str) -> Result<image::DynamicImage, MessageError> {
    let fail = |error: image::ImageError| invalid(format!("format `{format}`: {error}"));
    let reader = || {
        image::ImageReader::new(std::io::Cursor::new(bytes))
            .with_guessed_format()
            .map_err(|error| invalid(format!("format `{format}`: {error}")))
    };
    let probe = reader()?;
    if probe.format().is_none() {
        return Err(invalid(format!(
            "format `{format}`: the data is neither JPEG nor PNG"
        )));
    }
    let (width, height) = probe.into_dimensions().map_err(fail)?;
    if u64::from(width) * u64::from(height) > MAX_PIXELS || width == 0 || height == 0 {
        return Err(invalid(format!(
            "format `{format}`: the image claims {width}x{height} pixels, more than this tool \
             decodes ({MAX_PIXELS} at most)"
        )));
    }
    let mut limits = image::Limits::default();
    limits.max_image_width = Some(width);
    limits.max_image_height = Some(height);
    limits.max_alloc = Some(MAX_PIXELS * 4);
    let mut decoder = reader()?;
    decoder.limits(limits);
    let decoded = decoder.decode().map_err(fail)?;
    debug_assert_eq!(decoded.dimensions(), (width, height));
    Ok(decoded)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn raw<'a>(encoding: &str, width: u32, height: u32, step: u32, data: &'a [u8]) -> RawImage<'a> {
        RawImage {
            stamp_ns: 0,
            frame_id: String::new(),
            width,
            height,
            encoding: encoding.to_owned(),
            big_endian: false,
            step,
            data: Cow::Borrowed(data),
        }
    }

    #[test]
    fn raw_depth_honours_step_padding_and_byte_order() {
        // 2x2 16UC1 with 2 bytes of padding a row.
        let data = [0xE8, 0x03, 0x00, 0x00, 9, 9, 0xD0, 0x07, 0x01, 0x00, 9, 9];
        let depth = raw("16UC1", 2, 2, 6, &data).depth().expect("decodes");
        assert_eq!(depth.depth_m[0], 1.0);
        assert!(depth.depth_m[1].is_nan(), "0 is no return");
        assert_eq!(depth.depth_m[2], 2.0);
        assert_eq!(depth.depth_m[3], 0.001);
        let mut big = raw("16UC1", 2, 2, 6, &data);
        big.big_endian = true;
        assert_eq!(big.depth().expect("decodes").depth_m[0], 59.395);
        let error = raw("16UC3", 2, 2, 6, &data).depth().expect_err("not depth");
        assert_eq!(
            error.to_string(),
            "encoding 16UC3 is not a depth encoding (16UC1 or 32FC1)"
        );
        assert!(
            raw("16UC1", 2, 3, 6, &data).depth().is_err(),
            "too few bytes"
        );
        assert!(
            raw("16UC1", 4, 2, 6, &data).depth().is_err(),
            "step too small"
        );
    }

    #[test]
    fn raw_colour_orders_channels() {
        let data = [1, 2, 3, 4, 5, 6, 7, 8];
        assert_eq!(
            raw("bgra8", 2, 1, 8, &data).colour().expect("ok").rgb,
            [[3, 2, 1], [7, 6, 5]]
        );
        assert_eq!(
            raw("rgb8", 2, 1, 8, &data).colour().expect("ok").rgb,
            [[1, 2, 3], [4, 5, 6]]
        );
        assert_eq!(
            raw("mono8", 2, 1, 8, &data).colour().expect("ok").rgb,
            [[1, 1, 1], [2, 2, 2]]
        );
    }

    #[test]
    fn compressed_depth_skips_its_header() {
        let mut data = vec![0u8; 12];
        data.extend(super::super::image_writer::encode_png16(2, 1, &[250, 0]));
        let message = CompressedImage {
            stamp_ns: 0,
            frame_id: String::new(),
            format: "16UC1; compressedDepth png".to_owned(),
            data: Cow::Borrowed(&data),
        };
        let depth = message.depth().expect("decodes");
        assert_eq!((depth.width, depth.height), (2, 1));
        assert_eq!(depth.depth_m[0], 0.25);
        assert!(depth.depth_m[1].is_nan());
        assert!(message.colour().is_err(), "depth is not colour");
    }
    // An image bomb (a PNG claiming 60000 x 60000 pixels) inside a bag: tests/robustness.rs
    // and tests/robot_bags.rs.
}
