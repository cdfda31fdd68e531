//! What a pushdrag recording carries to be reopened and re-planned, as named parts (the
//! recording stores each as a blob under `pushdrag/source`):
//!
//! - `session.toml`: the session file as saved when the recording was made;
//! - `source.toml`: the frame's description (its number and stamp in the input, the sensor
//!   frame, the transform that placed it in the RoI frame, the pinhole, the detections), the
//!   parameters and the versions it was recorded with;
//! - `hsi_filter.toml`: the HSI filter in use;
//! - `points` and `colours` (a cloud: `f32` x, y, z little-endian in the sensor frame; 8-bit
//!   r, g, b), or `depth` and `colour_image` (a depth image: `f32` metres little-endian, row
//!   by row; 8-bit r, g, b).
//!
//! Numbers are written so that they read back to the same bits (transforms as translation and
//! quaternion), so that placing the frame again gives the same points. Reading checks every
//! size against the bytes that are there: nothing is allocated from a declared size.

use super::FormatError;
use crate::model::{Cloud, Params, TargetBox};
use crate::perception::deproject::{ColourImage, DepthImage, Intrinsics};
use crate::perception::hsi::HsiFilter;
use crate::perception::raw_frame::RawFrame;
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
use serde::{Deserialize, Serialize};

/// The version of the parts' layout this build writes and reads.
pub const SOURCE_FORMAT: u32 = 1;

/// One frame of an input as read, with where it was placed.
#[derive(Clone, Debug, PartialEq)]
pub struct SourceFrame {
    pub raw: RawFrame,
    /// The transform that placed it in the RoI frame (none: the cloud already was).
    pub roi_from_sensor: Option<Isometry3<f64>>,
    /// The frame's detections in the RoI frame (a bag's), as the input placed them.
    pub detections: Vec<(String, TargetBox)>,
    /// The frame's number in its input and its header stamp.
    pub frame_number: usize,
    pub stamp_ns: Option<u64>,
}

/// Everything a recording carries to redo its analysis.
#[derive(Clone, Debug, PartialEq)]
pub struct RecordedSource {
    /// The session file's text as saved.
    pub session_text: String,
    pub frame: SourceFrame,
    /// The parameters and filter in use when it was recorded (tuned, in a bug report).
    pub params: Params,
    pub hsi_filter: HsiFilter,
    /// Where the session was when it was recorded.
    pub origin: String,
    /// `pushdrag` and `rerun` versions that wrote it.
    pub pushdrag_version: String,
    pub rerun_version: String,
}

#[derive(Serialize, Deserialize)]
struct PoseToml {
    translation: [f64; 3],
    /// `[x, y, z, w]`.
    quaternion: [f64; 4],
}

#[derive(Serialize, Deserialize)]
struct CloudToml {
    points: usize,
    colours: bool,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    organized: Option<[u32; 2]>,
}

#[derive(Serialize, Deserialize)]
struct DepthToml {
    width: u32,
    height: u32,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    colour: Option<[u32; 2]>,
}

#[derive(Serialize, Deserialize)]
struct IntrinsicsToml {
    fx: f64,
    fy: f64,
    cx: f64,
    cy: f64,
    width: u32,
    height: u32,
}

#[derive(Serialize, Deserialize)]
struct DetectionToml {
    id: String,
    center: [f64; 3],
    size: [f64; 3],
}

#[derive(Serialize, Deserialize)]
struct SourceToml {
    format: u32,
    pushdrag: String,
    rerun: String,
    origin: String,
    frame: usize,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    stamp_ns: Option<u64>,
    sensor_frame: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    roi_from_sensor: Option<PoseToml>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    cloud: Option<CloudToml>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    depth: Option<DepthToml>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    intrinsics: Option<IntrinsicsToml>,
    #[serde(default)]
    detections: Vec<DetectionToml>,
    params: String,
}

/// The part names, in the order they are written.
pub const PART_NAMES: [&str; 7] = [
    "session.toml",
    "source.toml",
    "hsi_filter.toml",
    "points",
    "colours",
    "depth",
    "colour_image",
];

fn pose_toml(pose: &Isometry3<f64>) -> PoseToml {
    let t = pose.translation.vector;
    let q = pose.rotation.coords;
    PoseToml {
        translation: [t.x, t.y, t.z],
        quaternion: [q.x, q.y, q.z, q.w],
    }
}

fn pose_of(pose: &PoseToml) -> Result<Isometry3<f64>, FormatError> {
    let [x, y, z, w] = pose.quaternion;
    let all = pose.translation.iter().chain(&pose.quaternion);
    if !all.clone().all(|v| v.is_finite()) {
        return Err(FormatError::new("roi_from_sensor: not finite"));
    }
    let norm = (x * x + y * y + z * z + w * w).sqrt();
    if (norm - 1.0).abs() > 1e-6 {
        return Err(FormatError::new(format!(
            "roi_from_sensor: the quaternion's norm is {norm}, not 1"
        )));
    }
    // The stored quaternion as it was, not renormalized: the same bits place the same points.
    let rotation = UnitQuaternion::new_unchecked(Quaternion::new(w, x, y, z));
    let [tx, ty, tz] = pose.translation;
    Ok(Isometry3::from_parts(
        Translation3::new(tx, ty, tz),
        rotation,
    ))
}

fn f32_bytes(values: impl Iterator<Item = f32>) -> Vec<u8> {
    values.flat_map(f32::to_le_bytes).collect()
}

fn f32s_of(bytes: &[u8]) -> Vec<f32> {
    bytes
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect()
}

fn rgb_of(bytes: &[u8]) -> Vec<[u8; 3]> {
    bytes.chunks_exact(3).map(|b| [b[0], b[1], b[2]]).collect()
}

impl RecordedSource {
    /// The parts to store, by name (empty parts left out).
    pub fn to_parts(&self) -> Result<Vec<(&'static str, Vec<u8>)>, FormatError> {
        let frame = &self.frame;
        let mut description = SourceToml {
            format: SOURCE_FORMAT,
            pushdrag: self.pushdrag_version.clone(),
            rerun: self.rerun_version.clone(),
            origin: self.origin.clone(),
            frame: frame.frame_number,
            stamp_ns: frame.stamp_ns,
            sensor_frame: frame.raw.frame_id().to_owned(),
            roi_from_sensor: frame.roi_from_sensor.as_ref().map(pose_toml),
            cloud: None,
            depth: None,
            intrinsics: None,
            detections: frame
                .detections
                .iter()
                .map(|(id, target)| DetectionToml {
                    id: id.clone(),
                    center: target.center.coords.into(),
                    size: target.size.into(),
                })
                .collect(),
            params: self.params.to_toml_string(),
        };
        let mut parts: Vec<(&'static str, Vec<u8>)> = Vec::new();
        match &frame.raw {
            RawFrame::Cloud(cloud) => {
                description.cloud = Some(CloudToml {
                    points: cloud.positions.len(),
                    colours: cloud.colours.is_some(),
                    organized: cloud.organized.map(|(w, h)| [w, h]),
                });
                parts.push((
                    "points",
                    f32_bytes(cloud.positions.iter().flatten().copied()),
                ));
                if let Some(colours) = &cloud.colours {
                    parts.push(("colours", colours.iter().flatten().copied().collect()));
                }
            }
            RawFrame::Depth {
                depth,
                intrinsics,
                colour,
                ..
            } => {
                description.depth = Some(DepthToml {
                    width: depth.width,
                    height: depth.height,
                    colour: colour.as_ref().map(|c| [c.width, c.height]),
                });
                description.intrinsics = Some(IntrinsicsToml {
                    fx: intrinsics.fx,
                    fy: intrinsics.fy,
                    cx: intrinsics.cx,
                    cy: intrinsics.cy,
                    width: intrinsics.width,
                    height: intrinsics.height,
                });
                parts.push(("depth", f32_bytes(depth.depth_m.iter().copied())));
                if let Some(colour) = colour {
                    parts.push((
                        "colour_image",
                        colour.rgb.iter().flatten().copied().collect(),
                    ));
                }
            }
        }
        let source = toml::to_string(&description)
            .map_err(|e| FormatError::new(format!("source.toml: cannot write: {e}")))?;
        let filter = toml::to_string(&self.hsi_filter)
            .map_err(|e| FormatError::new(format!("hsi_filter.toml: cannot write: {e}")))?;
        let mut all = vec![
            ("session.toml", self.session_text.clone().into_bytes()),
            ("source.toml", source.into_bytes()),
            ("hsi_filter.toml", filter.into_bytes()),
        ];
        all.extend(parts);
        Ok(all)
    }

    /// Reads the parts back (`part` gives a part's bytes by name), checking each size
    /// against the bytes there are.
    pub fn from_parts<'a>(
        part: impl Fn(&str) -> Option<&'a [u8]>,
    ) -> Result<RecordedSource, FormatError> {
        let text = |name: &str| -> Result<String, FormatError> {
            let bytes = part(name).ok_or_else(|| FormatError::new(format!("no part {name}")))?;
            String::from_utf8(bytes.to_vec())
                .map_err(|_| FormatError::new(format!("{name}: not UTF-8")))
        };
        let description: SourceToml = toml::from_str(&text("source.toml")?)
            .map_err(|e| FormatError::new(format!("source.toml: {}", e.message().trim())))?;
        if description.format != SOURCE_FORMAT {
            return Err(FormatError::new(format!(
                "source.toml: format {} (this build reads {SOURCE_FORMAT}; recorded by pushdrag {})",
                description.format, description.pushdrag
            )));
        }
        let params = Params::from_toml_str(&description.params)
            .map_err(|e| FormatError::new(format!("source.toml: params: {e}")))?;
        let hsi_filter = HsiFilter::from_toml_str(&text("hsi_filter.toml")?)
            .map_err(|e| FormatError::new(format!("hsi_filter.toml: {e}")))?;
        let raw = raw_frame_of(&description, &part)?;
        let detections = description
            .detections
            .iter()
            .map(|d| {
                TargetBox::new(d.center, d.size)
                    .map(|target| (d.id.clone(), target))
                    .map_err(|e| FormatError::new(format!("source.toml: detection {}: {e}", d.id)))
            })
            .collect::<Result<_, _>>()?;
        Ok(RecordedSource {
            session_text: text("session.toml")?,
            frame: SourceFrame {
                raw,
                roi_from_sensor: description
                    .roi_from_sensor
                    .as_ref()
                    .map(pose_of)
                    .transpose()?,
                detections,
                frame_number: description.frame,
                stamp_ns: description.stamp_ns,
            },
            params,
            hsi_filter,
            origin: description.origin,
            pushdrag_version: description.pushdrag,
            rerun_version: description.rerun,
        })
    }
}

/// `count` items of `item_bytes` each in part `name`, which must hold exactly that.
fn sized<'a>(
    part: &impl Fn(&str) -> Option<&'a [u8]>,
    name: &str,
    count: u64,
    item_bytes: u64,
) -> Result<&'a [u8], FormatError> {
    let bytes = part(name).ok_or_else(|| FormatError::new(format!("no part {name}")))?;
    let wanted = count.checked_mul(item_bytes);
    if wanted != Some(bytes.len() as u64) {
        return Err(FormatError::new(format!(
            "{name}: {} bytes, not {count} x {item_bytes}",
            bytes.len()
        )));
    }
    Ok(bytes)
}

fn raw_frame_of<'a>(
    description: &SourceToml,
    part: &impl Fn(&str) -> Option<&'a [u8]>,
) -> Result<RawFrame, FormatError> {
    match (
        &description.cloud,
        &description.depth,
        &description.intrinsics,
    ) {
        (Some(cloud), None, _) => {
            let points = cloud.points as u64;
            if let Some([w, h]) = cloud.organized
                && u64::from(w) * u64::from(h) != points
            {
                return Err(FormatError::new(format!(
                    "source.toml: an organized cloud of {w} x {h} has {points} points"
                )));
            }
            let positions = f32s_of(sized(part, "points", points, 12)?)
                .chunks_exact(3)
                .map(|p| [p[0], p[1], p[2]])
                .collect();
            let colours = match cloud.colours {
                true => Some(rgb_of(sized(part, "colours", points, 3)?)),
                false => None,
            };
            Ok(RawFrame::Cloud(Cloud {
                positions,
                colours,
                organized: cloud.organized.map(|[w, h]| (w, h)),
                frame_id: description.sensor_frame.clone(),
                timestamp_ns: description.stamp_ns,
            }))
        }
        (None, Some(depth), Some(k)) => {
            let pixels = u64::from(depth.width) * u64::from(depth.height);
            let depth_m = f32s_of(sized(part, "depth", pixels, 4)?);
            let colour = match depth.colour {
                Some([width, height]) => Some(ColourImage {
                    width,
                    height,
                    rgb: rgb_of(sized(
                        part,
                        "colour_image",
                        u64::from(width) * u64::from(height),
                        3,
                    )?),
                }),
                None => None,
            };
            Ok(RawFrame::Depth {
                depth: DepthImage {
                    width: depth.width,
                    height: depth.height,
                    depth_m,
                },
                intrinsics: Intrinsics {
                    fx: k.fx,
                    fy: k.fy,
                    cx: k.cx,
                    cy: k.cy,
                    width: k.width,
                    height: k.height,
                },
                colour,
                frame_id: description.sensor_frame.clone(),
                stamp_ns: description.stamp_ns.unwrap_or(0),
            })
        }
        _ => Err(FormatError::new(
            "source.toml: needs [cloud], or [depth] with [intrinsics]",
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn source(raw: RawFrame) -> RecordedSource {
        RecordedSource {
            session_text: "name = \"x\"\n".to_owned(),
            frame: SourceFrame {
                raw,
                roi_from_sensor: Some(crate::perception::extrinsics::roi_from_camera_pose(
                    [0.1, -0.25, 0.3],
                    -1.19,
                    0.01,
                    0.2,
                )),
                detections: vec![(
                    "7".to_owned(),
                    TargetBox::new([0.01, 0.02, 0.03], [0.034, 0.03, 0.044]).expect("a box"),
                )],
                frame_number: 4,
                stamp_ns: Some(1_718_000_000_123_456_789),
            },
            params: Params {
                t_h: 6,
                a_h: 0.0123456789,
                ..Params::default()
            },
            hsi_filter: HsiFilter::default(),
            origin: "/somewhere/session".to_owned(),
            pushdrag_version: "0.1.0".to_owned(),
            rerun_version: "0.36.3".to_owned(),
        }
    }

    fn round_trip(recorded: &RecordedSource) -> Result<RecordedSource, FormatError> {
        let parts = recorded.to_parts()?;
        RecordedSource::from_parts(|name| {
            parts
                .iter()
                .find(|(n, _)| *n == name)
                .map(|(_, b)| b.as_slice())
        })
    }

    #[test]
    fn a_cloud_and_a_depth_image_read_back_to_the_same_bits() {
        let cloud = RawFrame::Cloud(Cloud {
            positions: vec![[0.1, -0.2, f32::NAN], [1e-7, 3.0, -0.0]],
            colours: Some(vec![[1, 2, 3], [250, 0, 9]]),
            organized: Some((2, 1)),
            frame_id: "camera_depth_optical_frame".to_owned(),
            timestamp_ns: Some(1_718_000_000_123_456_789),
        });
        let depth = RawFrame::Depth {
            depth: DepthImage {
                width: 3,
                height: 2,
                depth_m: vec![0.3, 0.0, f32::INFINITY, 0.301, 0.7, 1.25],
            },
            intrinsics: Intrinsics {
                fx: 615.123456789,
                fy: 615.5,
                cx: 1.5,
                cy: 0.75,
                width: 3,
                height: 2,
            },
            colour: Some(ColourImage {
                width: 1,
                height: 2,
                rgb: vec![[9, 8, 7], [6, 5, 4]],
            }),
            frame_id: "camera_color_optical_frame".to_owned(),
            stamp_ns: 1_718_000_000_123_456_789,
        };
        for raw in [cloud, depth] {
            let recorded = source(raw);
            let back = round_trip(&recorded).expect("reads back");
            let pose = |r: &RecordedSource| r.frame.roi_from_sensor.expect("a pose");
            assert_eq!(pose(&back).rotation.coords, pose(&recorded).rotation.coords);
            assert_eq!(
                pose(&back).translation.vector,
                pose(&recorded).translation.vector
            );
            let placed = |r: &RecordedSource| {
                r.frame
                    .raw
                    .place(r.frame.roi_from_sensor.as_ref())
                    .expect("places")
                    .positions
                    .iter()
                    .flatten()
                    .map(|v| v.to_bits())
                    .collect::<Vec<_>>()
            };
            assert_eq!(placed(&back), placed(&recorded));
            assert_eq!(back.params, recorded.params);
            assert_eq!(back.frame.detections, recorded.frame.detections);
            assert_eq!(back.frame.stamp_ns, recorded.frame.stamp_ns);
            assert_eq!(back.session_text, recorded.session_text);
        }
    }

    #[test]
    fn a_part_of_the_wrong_size_or_a_bad_pose_is_refused() {
        let recorded = source(RawFrame::Cloud(Cloud {
            positions: vec![[0.0; 3]; 4],
            ..Cloud::default()
        }));
        let parts = recorded.to_parts().expect("parts");
        let with = |name: &str, bytes: &[u8]| {
            let mut changed = parts.clone();
            for (n, b) in &mut changed {
                if *n == name {
                    *b = bytes.to_vec();
                }
            }
            RecordedSource::from_parts(|wanted| {
                changed
                    .iter()
                    .find(|(n, _)| *n == wanted)
                    .map(|(_, b)| b.as_slice())
            })
            .map(|_| ())
            .map_err(|e| e.message)
        };
        assert_eq!(
            with("points", &[0; 47]),
            Err("points: 47 bytes, not 4 x 12".to_owned())
        );
        let source_text = String::from_utf8(
            parts
                .iter()
                .find(|(n, _)| *n == "source.toml")
                .expect("source.toml")
                .1
                .clone(),
        )
        .expect("UTF-8");
        let huge = source_text.replace("points = 4", "points = 18446744073709551615");
        assert!(
            with("source.toml", huge.as_bytes())
                .expect_err("refused")
                .starts_with("points:")
        );
        let bad = regex_free_replace_quaternion(&source_text);
        assert_eq!(
            with("source.toml", bad.as_bytes()),
            Err("roi_from_sensor: the quaternion's norm is 2, not 1".to_owned())
        );
    }

    /// The source text with its quaternion made `[0, 0, 0, 2]`.
    fn regex_free_replace_quaternion(text: &str) -> String {
        text.lines()
            .map(|line| {
                if line.starts_with("quaternion") {
                    "quaternion = [0.0, 0.0, 0.0, 2.0]".to_owned()
                } else {
                    line.to_owned()
                }
            })
            .collect::<Vec<_>>()
            .join("\n")
    }
}
