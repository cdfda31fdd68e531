//! `export`: one frame of an input (a bag, a cloud file, a session, a recording) as pushdrag
//! plans it, placed in the RoI frame before any HSI filter (or left in its sensor's optical
//! frame), written as a PCD (organized, PCL's `x y z rgb`, binary) or a PLY (the finite
//! points, binary little endian), atomically and never over a file the input was read from
//! or one that someone else wrote meanwhile.

use super::bag::Placement;
use super::{FrameSource, Input, OpenOptions, check_finite_points, open_input_with};
use crate::formats::FileError;
use crate::formats::atomic::{commit, temporary_beside};
use crate::formats::pcd::{PcdEncoding, PcdLayout, PcdRgb, write_pcd_with};
use crate::formats::ply::write_ply;
use crate::model::Cloud;
use crate::perception::extrinsics::transform_cloud_in_place;
use nalgebra::Isometry3;
use std::path::{Path, PathBuf};

/// The file format of an export, told by the output's extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ExportFormat {
    /// Organized PCD: every pixel a point (NaN where there was no return), binary.
    Pcd,
    /// PLY: the finite points, binary little endian.
    Ply,
}

impl ExportFormat {
    /// The format `.pcd` or `.ply` (any case) names; another extension is an error.
    pub fn of_path(path: &Path) -> Result<ExportFormat, FileError> {
        let extension = path
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase());
        match extension.as_deref() {
            Some("pcd") => Ok(ExportFormat::Pcd),
            Some("ply") => Ok(ExportFormat::Ply),
            _ => Err(FileError::new(
                path,
                "the output must end in .pcd or .ply (the format written)",
            )),
        }
    }

    pub fn as_str(self) -> &'static str {
        match self {
            ExportFormat::Pcd => "pcd",
            ExportFormat::Ply => "ply",
        }
    }
}

/// The frame an export's positions are in.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ExportFrame {
    /// The RoI frame, as the planner sees the cloud.
    #[default]
    Roi,
    /// The sensor's own frame (a depth image's optical frame, a PointCloud2's `frame_id`).
    Sensor,
}

/// What to export and where.
#[derive(Clone, Debug)]
pub struct ExportRequest {
    /// Anything `plan` takes: a bag (folder or file), a cloud file, a session, a recording.
    pub input: PathBuf,
    pub options: OpenOptions,
    /// The frame to export (default: the session's frame, else 0).
    pub frame: Option<usize>,
    pub positions_in: ExportFrame,
    /// `OUT.pcd` or `OUT.ply`.
    pub output: PathBuf,
}

/// One frame's cloud ready to write: in the frame asked for, with the sensor's pose in it.
#[derive(Clone, Debug)]
pub struct FrameCloud {
    pub cloud: Cloud,
    /// The frame's number in the input.
    pub number: usize,
    pub stamp_ns: Option<u64>,
    /// Where the sensor was in the cloud's frame (identity in the sensor's own frame).
    pub cloud_from_sensor: Isometry3<f64>,
    /// The frame the positions are in, for a reader (e.g. `the RoI frame (fixed to TF frame
    /// base_link, REP 103)`).
    pub positions_in: String,
}

/// What an export wrote.
#[derive(Clone, Debug, PartialEq)]
pub struct Exported {
    pub output: PathBuf,
    pub format: ExportFormat,
    pub frame: usize,
    pub stamp_ns: Option<u64>,
    /// The file's `WIDTH` x `HEIGHT` (a PLY's: its points x 1).
    pub width: u64,
    pub height: u64,
    /// Points in the file (a PCD's include its NaN points).
    pub points: usize,
    /// Points whose x, y and z are finite.
    pub finite: usize,
    pub colour: bool,
    pub positions_in: String,
}

/// Frame `number` of `input`'s cloud, as planned (placed, unfiltered) or in its sensor frame.
pub fn frame_cloud(
    input: &Input,
    number: usize,
    positions_in: ExportFrame,
) -> Result<FrameCloud, FileError> {
    let frames = input.frames.len();
    if number >= frames {
        return Err(FileError::new(
            &input.cloud_path,
            format!("no frame {number} (the input has {frames})"),
        ));
    }
    match (input.frames.as_ref(), positions_in) {
        (FrameSource::Bag(bag), ExportFrame::Sensor) => {
            // Decoded again without placing it: no TF is needed, no rounding added.
            let cloud = bag.bag().frame(number, None)?.cloud;
            check_finite_points(&input.cloud_path, &format!("frame {number}"), &cloud)?;
            let positions_in = if cloud.frame_id.is_empty() {
                "the sensor's frame (the message names none)".to_owned()
            } else {
                format!("the sensor's frame {}", cloud.frame_id)
            };
            Ok(FrameCloud {
                stamp_ns: cloud.timestamp_ns,
                cloud,
                number,
                cloud_from_sensor: Isometry3::identity(),
                positions_in,
            })
        }
        (source, ExportFrame::Roi) => {
            let frame = input.frame(number)?;
            let positions_in = match source {
                FrameSource::Bag(bag) => match bag.placement() {
                    Placement::Tf { frame, .. } => {
                        format!("the RoI frame (fixed to TF frame {frame}, REP 103)")
                    }
                    Placement::Fixed(_) => {
                        "the RoI frame (the session's roi_from_camera)".to_owned()
                    }
                    Placement::AsIs => {
                        "the RoI frame (the bag has no TF: its cloud as recorded)".to_owned()
                    }
                },
                FrameSource::Loaded(_) if frame.camera.is_some() => {
                    "the RoI frame (the session's roi_from_camera)".to_owned()
                }
                FrameSource::Loaded(_) => {
                    "the RoI frame (a cloud file is taken to be in it already)".to_owned()
                }
            };
            Ok(FrameCloud {
                cloud: frame.cloud_in_roi.as_ref().clone(),
                number,
                stamp_ns: frame.stamp_ns,
                cloud_from_sensor: frame
                    .camera
                    .map_or_else(Isometry3::identity, |camera| camera.roi_from_camera),
                positions_in,
            })
        }
        (FrameSource::Loaded(_), ExportFrame::Sensor) => {
            let frame = input.frame(number)?;
            let mut cloud = frame.cloud_in_roi.as_ref().clone();
            let positions_in = match frame.camera {
                Some(camera) => {
                    transform_cloud_in_place(&camera.roi_from_camera.inverse(), &mut cloud);
                    "the camera's frame (the session's roi_from_camera undone)".to_owned()
                }
                None => "the file's own frame (no camera pose is known)".to_owned(),
            };
            Ok(FrameCloud {
                cloud,
                number,
                stamp_ns: frame.stamp_ns,
                cloud_from_sensor: Isometry3::identity(),
                positions_in,
            })
        }
    }
}

/// The bytes of `frame` in `format`, and the cloud they hold (a PLY's: the finite points).
pub fn encode(frame: &FrameCloud, format: ExportFormat) -> (Vec<u8>, Cloud) {
    match format {
        ExportFormat::Pcd => {
            let sensor = &frame.cloud_from_sensor;
            let (t, q) = (sensor.translation.vector, sensor.rotation.quaternion());
            // binary, not binary_compressed: every PCD reader has it (pcl_ros's bag_to_pcd
            // writes it too), and a reader can map it without trusting an LZF stream.
            let layout = PcdLayout {
                encoding: PcdEncoding::Binary,
                rgb: PcdRgb::Float,
                viewpoint: [t.x, t.y, t.z, q.w, q.i, q.j, q.k],
            };
            (write_pcd_with(&frame.cloud, &layout), frame.cloud.clone())
        }
        ExportFormat::Ply => {
            let finite = finite_points(&frame.cloud);
            (write_ply(&finite), finite)
        }
    }
}

/// The finite points of `cloud` with their colours, unorganized.
pub fn finite_points(cloud: &Cloud) -> Cloud {
    let keep: Vec<usize> = (0..cloud.len())
        .filter(|&index| cloud.positions[index].iter().all(|v| v.is_finite()))
        .collect();
    Cloud {
        positions: keep.iter().map(|&index| cloud.positions[index]).collect(),
        colours: cloud.colours.as_ref().map(|colours| {
            keep.iter()
                .map(|&index| colours.get(index).copied().unwrap_or([0; 3]))
                .collect()
        }),
        organized: None,
        frame_id: cloud.frame_id.clone(),
        timestamp_ns: cloud.timestamp_ns,
    }
}

/// Exports one frame as `request` says.
pub fn export(request: &ExportRequest) -> Result<Exported, FileError> {
    export_with(request, || {})
}

/// [`export`] with a step run between the complete temporary file and the check that the
/// output is as it was found (so tests can write it meanwhile).
pub fn export_with(
    request: &ExportRequest,
    before_commit: impl FnOnce(),
) -> Result<Exported, FileError> {
    let output = &request.output;
    let found = OutputState::of(output)?;
    let format = ExportFormat::of_path(output)?;
    let input = open_input_with(&request.input, &request.options)?;
    refuse_an_input_as_output(request, &input)?;
    let number = request.frame.unwrap_or(input.default_frame);
    let frame = frame_cloud(&input, number, request.positions_in)?;
    let (bytes, written) = encode(&frame, format);
    let temporary = temporary_beside(output);
    let saved = std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&temporary)
        .and_then(|mut file| std::io::Write::write_all(&mut file, &bytes));
    if let Err(error) = saved {
        std::fs::remove_file(&temporary).ok();
        return Err(FileError::new(output, format!("cannot save: {error}")));
    }
    before_commit();
    let now = OutputState::of(output);
    if now.as_ref() != Ok(&found) {
        std::fs::remove_file(&temporary).ok();
        return Err(FileError::new(
            output,
            "was written by someone else while the export ran: kept it, wrote nothing",
        ));
    }
    commit(&temporary, output)?;
    let (width, height) = written.dimensions();
    Ok(Exported {
        output: output.clone(),
        format,
        frame: number,
        stamp_ns: frame.stamp_ns,
        width,
        height,
        points: written.len(),
        finite: written.finite_count(),
        colour: written.colours.is_some(),
        positions_in: frame.positions_in,
    })
}

/// Refuses an output that is a file the input was read from (a cloud file or a session's).
fn refuse_an_input_as_output(request: &ExportRequest, input: &Input) -> Result<(), FileError> {
    let read = [request.input.as_path(), input.cloud_path.as_path()];
    if read.iter().any(|path| same_file(path, &request.output)) {
        return Err(FileError::new(
            &request.output,
            "is the input itself: export never replaces what it reads (name another file)",
        ));
    }
    Ok(())
}

/// Whether two paths name one existing file (through links too).
fn same_file(a: &Path, b: &Path) -> bool {
    match (std::fs::metadata(a), std::fs::metadata(b)) {
        #[cfg(unix)]
        (Ok(a), Ok(b)) => {
            use std::os::unix::fs::MetadataExt;
            a.dev() == b.dev() && a.ino() == b.ino()
        }
        #[cfg(not(unix))]
        (Ok(_), Ok(_)) => match (a.canonicalize(), b.canonicalize()) {
            (Ok(a), Ok(b)) => a == b,
            _ => false,
        },
        _ => false,
    }
}

/// What is at the output path: nothing, or a file of this size, time and identity.
#[derive(Clone, Debug, PartialEq, Eq)]
enum OutputState {
    Missing,
    File {
        bytes: u64,
        modified: Option<std::time::SystemTime>,
        identity: u64,
    },
}

impl OutputState {
    fn of(path: &Path) -> Result<OutputState, FileError> {
        match std::fs::metadata(path) {
            Err(error) if error.kind() == std::io::ErrorKind::NotFound => Ok(OutputState::Missing),
            Err(error) => Err(FileError::new(path, format!("cannot save: {error}"))),
            Ok(metadata) if metadata.is_dir() => Err(FileError::new(
                path,
                "is a folder: name the .pcd or .ply file to write",
            )),
            Ok(metadata) => Ok(OutputState::File {
                bytes: metadata.len(),
                modified: metadata.modified().ok(),
                identity: identity_of(&metadata),
            }),
        }
    }
}

#[cfg(unix)]
fn identity_of(metadata: &std::fs::Metadata) -> u64 {
    use std::os::unix::fs::MetadataExt;
    metadata.ino()
}

#[cfg(not(unix))]
fn identity_of(_metadata: &std::fs::Metadata) -> u64 {
    0
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::formats::pcd::read_pcd;
    use crate::formats::ply::read_ply;
    use crate::test_scratch::Scratch;

    fn organized_cloud() -> Cloud {
        Cloud {
            positions: vec![
                [0.1, 0.2, 0.3],
                [f32::NAN, f32::NAN, f32::NAN],
                [-0.5, 0.25, 1.0],
                [f32::NAN, 0.0, 0.0],
            ],
            colours: Some(vec![[255, 0, 0], [0, 0, 0], [1, 2, 3], [9, 9, 9]]),
            organized: Some((2, 2)),
            ..Cloud::default()
        }
    }

    fn frame_of(cloud: Cloud) -> FrameCloud {
        FrameCloud {
            cloud,
            number: 0,
            stamp_ns: None,
            cloud_from_sensor: Isometry3::identity(),
            positions_in: String::new(),
        }
    }

    #[test]
    fn the_extension_names_the_format() {
        assert_eq!(
            ExportFormat::of_path(Path::new("a/b.PCD")).ok(),
            Some(ExportFormat::Pcd)
        );
        assert_eq!(
            ExportFormat::of_path(Path::new("b.ply")).ok(),
            Some(ExportFormat::Ply)
        );
        for bad in ["b.xyz", "b", "pcd"] {
            assert!(ExportFormat::of_path(Path::new(bad)).is_err(), "{bad}");
        }
    }

    #[test]
    fn a_pcd_keeps_the_grid_and_its_nan_and_a_ply_the_finite_points() {
        let frame = frame_of(organized_cloud());
        let (pcd, _) = encode(&frame, ExportFormat::Pcd);
        let text = String::from_utf8_lossy(&pcd).into_owned();
        for line in [
            "FIELDS x y z rgb\n",
            "TYPE F F F F\n",
            "WIDTH 2\nHEIGHT 2\n",
        ] {
            assert!(text.contains(line), "{line}: {text}");
        }
        assert!(text.contains("DATA binary\n"), "{text}");
        let read = read_pcd(&pcd).expect("reads back").cloud;
        assert_eq!(read.organized, Some((2, 2)));
        assert_eq!(read.colours, frame.cloud.colours);
        assert_eq!(read.finite_count(), 2);
        let (ply, written) = encode(&frame, ExportFormat::Ply);
        let read = read_ply(&ply).expect("reads back").cloud;
        assert_eq!(read.positions, vec![[0.1, 0.2, 0.3], [-0.5, 0.25, 1.0]]);
        assert_eq!(read.colours, Some(vec![[255, 0, 0], [1, 2, 3]]));
        assert_eq!(read.organized, None);
        assert_eq!(written.positions, read.positions);
    }

    #[test]
    fn the_viewpoint_is_the_sensor_pose_in_the_cloud_frame() {
        let mut frame = frame_of(organized_cloud());
        frame.cloud_from_sensor = Isometry3::translation(0.5, -0.25, 2.0);
        let (pcd, _) = encode(&frame, ExportFormat::Pcd);
        assert!(String::from_utf8_lossy(&pcd).contains("VIEWPOINT 0.5 -0.25 2 1 0 0 0\n"));
    }

    fn write_input(folder: &Path) -> PathBuf {
        let input = folder.join("cloud.pcd");
        std::fs::write(
            &input,
            write_pcd_with(&organized_cloud(), &PcdLayout::new(PcdEncoding::Ascii)),
        )
        .expect("written");
        input
    }

    #[test]
    fn a_file_written_meanwhile_is_kept() {
        let folder = Scratch::new("export-meanwhile");
        let input = write_input(&folder);
        for existed in [false, true] {
            let output = folder.join("out.ply");
            std::fs::remove_file(&output).ok();
            if existed {
                std::fs::write(&output, "mine").expect("written");
            }
            let request = ExportRequest {
                input: input.clone(),
                options: OpenOptions::default(),
                frame: None,
                positions_in: ExportFrame::Roi,
                output: output.clone(),
            };
            let error = export_with(&request, || {
                std::fs::write(&output, "someone else's words").expect("written");
            })
            .expect_err("refused");
            assert!(error.to_string().contains("someone else"), "{error}");
            assert_eq!(
                std::fs::read_to_string(&output).expect("kept"),
                "someone else's words"
            );
            let left: Vec<_> = std::fs::read_dir(&*folder)
                .expect("listed")
                .filter_map(|e| e.ok())
                .filter(|e| e.file_name().to_string_lossy().ends_with(".tmp"))
                .collect();
            assert!(left.is_empty(), "no temporary left");
            // Without a writer meanwhile the same request replaces the file it was given.
            export(&request).expect("exported");
            assert!(read_ply(&std::fs::read(&output).expect("read")).is_ok());
        }
    }

    #[test]
    fn the_input_is_never_the_output() {
        let folder = Scratch::new("export-itself");
        let input = write_input(&folder);
        let before = std::fs::read(&input).expect("read");
        let request = ExportRequest {
            input: input.clone(),
            options: OpenOptions::default(),
            frame: None,
            positions_in: ExportFrame::Roi,
            output: folder.join(".").join("cloud.pcd"),
        };
        let error = export(&request).expect_err("refused");
        assert!(error.to_string().contains("the input itself"), "{error}");
        assert_eq!(std::fs::read(&input).expect("read"), before);
    }
}
