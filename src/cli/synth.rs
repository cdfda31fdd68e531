//! `pushdrag synth`: a synthetic session folder from a scenario and a seed.

use super::CliError;
use clap::Args;
use pushdrag::formats::FileError;
use pushdrag::formats::atomic::write_atomically;
use pushdrag::formats::bag::realsense::GRIPPER_FRAME;
use pushdrag::formats::pcd::{PcdEncoding, write_pcd};
use pushdrag::perception::synth::{Scenario, render, scene};
use pushdrag::store::owned_folder::OwnedFolder;
use std::fmt::Write;
use std::path::PathBuf;

#[derive(Debug, Args)]
pub struct SynthArgs {
    /// The scenario (isolated-berry, fig4a-single-push, fig8a-drag, fig8b-zigzag,
    /// dense-cluster, smeared-table, two-targets).
    #[arg(long, value_parser = parse_scenario)]
    pub scenario: Scenario,
    /// The seed of the noise, texture and flying pixels.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// The session folder to write (created if missing).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Write a ROS 2 bag (cloud.mcap) of this many frames (seeds seed, seed+1, ...) with a
    /// Detection3DArray of the targets, instead of one PCD.
    #[arg(long)]
    pub frames: Option<u32>,
    /// With --frames: MCAP chunks uncompressed (rosbag2's default) instead of zstd.
    #[arg(long, requires = "frames", conflicts_with = "image_bag")]
    pub uncompressed: bool,
    /// Write a realsense2_camera-style image bag instead (colour and aligned depth images,
    /// camera_info, TF, detections), in this container: `mcap` or `sqlite3` (a ROS 2 bag
    /// folder `bag/`) or `ros1` (`bag.bag`); with `truth.json`, what a reader must find.
    #[arg(long, value_name = "CONTAINER", value_parser = ["mcap", "sqlite3", "ros1"])]
    pub image_bag: Option<String>,
    /// With --image-bag: JPEG colour and compressedDepth PNG instead of raw images.
    #[arg(long, requires = "image_bag")]
    pub compressed: bool,
    /// With --image-bag: the camera moves 4 mm a frame along x, its pose on /tf.
    #[arg(long, requires = "image_bag")]
    pub moving: bool,
    /// With --image-bag: after the last frame, the arm's path on /tf (base_link ->
    /// gripper_link) along the last frame's plan, 3 mm off it in the middle of stage 2.
    #[arg(long, requires = "image_bag")]
    pub gripper: bool,
    /// With --image-bag: move the camera by DX,DY,DZ metres in the RoI frame.
    #[arg(long, requires = "image_bag", value_name = "DX,DY,DZ", value_parser = parse_shift, allow_hyphen_values = true)]
    pub camera_shift: Option<[f64; 3]>,
    /// With --image-bag: both lenses distorted by this model (plumb_bob,
    /// rational_polynomial, equidistant, "Brown Conrady", "Inverse Brown Conrady"), written
    /// in camera_info and rendered through.
    #[arg(long, requires = "image_bag", value_name = "MODEL")]
    pub distortion: Option<String>,
    /// With --image-bag: the colour camera's own image size (unaligned: the depth image on
    /// its own camera_info and optical frame), e.g. 640x360.
    #[arg(long, requires = "image_bag", value_name = "WxH", value_parser = parse_size)]
    pub colour_size: Option<(u32, u32)>,
    /// With --image-bag: the colour camera's optical frame in the depth camera's, as
    /// X,Y,Z metres and optionally ROLL,PITCH,YAW radians (unaligned, as --colour-size).
    #[arg(long, requires = "image_bag", value_name = "X,Y,Z[,R,P,Y]", value_parser = parse_pose, allow_hyphen_values = true)]
    pub colour_pose: Option<[f64; 6]>,
    /// Replace the files an earlier `synth` wrote in `--out`, even where they were changed
    /// since (labelled); files it did not write are kept, and one in the way is refused.
    #[arg(long)]
    pub force: bool,
}

/// What `synth` writes in `--out` for these arguments, relative to it.
fn files_to_write(args: &SynthArgs) -> Vec<&'static str> {
    let mut names = match (args.image_bag.as_deref(), args.frames) {
        (Some("ros1"), _) => vec!["truth.json", "bag.bag"],
        (Some("sqlite3"), _) => vec!["truth.json", "bag/bag_0.db3", "bag/metadata.yaml"],
        (Some(_), _) => vec!["truth.json", "bag/bag_0.mcap", "bag/metadata.yaml"],
        (None, None) => vec!["cloud.pcd"],
        (None, Some(_)) => vec!["cloud.mcap"],
    };
    names.extend(["labels.bin", "session.toml"]);
    names
}

/// `A,B,C...` as numbers, each named when it is not one.
fn comma_numbers(text: &str) -> Result<Vec<f64>, String> {
    text.split(',')
        .map(|part| {
            part.trim()
                .parse::<f64>()
                .map_err(|e| format!("{part}: {e}"))
        })
        .collect()
}

fn parse_shift(text: &str) -> Result<[f64; 3], String> {
    let numbers = comma_numbers(text)?;
    let shift: [f64; 3] = numbers
        .try_into()
        .map_err(|_| "needs three numbers DX,DY,DZ in metres".to_owned())?;
    if shift.iter().any(|v| !v.is_finite() || v.abs() > 0.1) {
        return Err("each shift must be finite and at most 0.1 m".to_owned());
    }
    Ok(shift)
}

/// `WxH`, each from 64 to 4096, at most as many pixels as a ray table is made for.
fn parse_size(text: &str) -> Result<(u32, u32), String> {
    let (width, height) = text
        .split_once(['x', 'X'])
        .ok_or_else(|| "needs WIDTHxHEIGHT, e.g. 640x360".to_owned())?;
    let parse = |part: &str| {
        part.trim()
            .parse::<u32>()
            .map_err(|e| format!("{part}: {e}"))
            .and_then(|n| {
                (64..=4096)
                    .contains(&n)
                    .then_some(n)
                    .ok_or_else(|| format!("{n}: each side must be 64 to 4096 pixels"))
            })
    };
    let size = (parse(width)?, parse(height)?);
    if u64::from(size.0) * u64::from(size.1) > pushdrag::perception::camera_model::MOST_PIXELS {
        return Err(format!(
            "at most {} pixels",
            pushdrag::perception::camera_model::MOST_PIXELS
        ));
    }
    Ok(size)
}

/// `X,Y,Z` metres (each at most 0.1) and optionally `ROLL,PITCH,YAW` radians (each at most
/// 0.3).
fn parse_pose(text: &str) -> Result<[f64; 6], String> {
    let numbers = comma_numbers(text)?;
    let mut pose = [0.0; 6];
    match numbers.len() {
        3 | 6 => pose[..numbers.len()].copy_from_slice(&numbers),
        _ => return Err("needs X,Y,Z or X,Y,Z,ROLL,PITCH,YAW".to_owned()),
    }
    if pose[..3].iter().any(|v| !v.is_finite() || v.abs() > 0.1) {
        return Err("each of X, Y, Z must be finite and at most 0.1 m".to_owned());
    }
    if pose[3..].iter().any(|v| !v.is_finite() || v.abs() > 0.3) {
        return Err("each angle must be finite and at most 0.3 rad".to_owned());
    }
    Ok(pose)
}

/// The magic of a labels file: "PDLB", then the point count (u32 LE), the LZF size (u32 LE)
/// and the LZF-compressed labels, one byte a point.
pub const LABELS_MAGIC: &[u8; 4] = b"PDLB";

/// A scenario by name, for clap: an unknown name lists the known ones.
fn parse_scenario(name: &str) -> Result<Scenario, String> {
    Scenario::from_name(name).ok_or_else(|| {
        format!(
            "unknown scenario `{name}` (scenarios: {})",
            Scenario::names_text()
        )
    })
}

/// Writes `cloud.pcd` (or a bag), `labels.bin` and `session.toml` of the scenario into
/// `--out`, a folder that holds nothing but what an earlier `synth` wrote there (unchanged,
/// or changed with `--force`), and notes what it wrote for the next run.
pub fn synth_command(args: &SynthArgs) -> Result<String, CliError> {
    let to_write = files_to_write(args);
    let mut claimed = OwnedFolder::claim(&args.out, "pushdrag synth", &to_write, args.force)?;
    let written = write_session(args);
    // What was written, even by a run that failed midway, stays this command's own.
    for name in to_write {
        if claimed.path(name).is_file() {
            claimed.wrote(name)?;
        }
    }
    claimed.finish()?;
    written
}

fn write_session(args: &SynthArgs) -> Result<String, CliError> {
    let scene = scene(args.scenario);
    let scenario = args.scenario.as_str();
    let rendered = render(&scene, args.seed);
    let cloud_name = match (&args.image_bag, args.frames) {
        (Some(container), frames) => write_image_bag(args, &scene, container, frames.unwrap_or(2))?,
        (None, None) => {
            let cloud_path = args.out.join("cloud.pcd");
            write_atomically(
                &cloud_path,
                &write_pcd(&rendered.cloud_in_camera, PcdEncoding::BinaryCompressed),
            )?;
            "cloud.pcd"
        }
        (None, Some(frames)) => {
            let cloud_path = args.out.join("cloud.mcap");
            write_cloud_bag(&scene, args, frames.max(1), &cloud_path)?;
            "cloud.mcap"
        }
    };
    let labels: Vec<u8> = rendered.labels.iter().map(|&l| l as u8).collect();
    let packed = pushdrag::formats::lzf::compress(&labels);
    let mut labels_file = LABELS_MAGIC.to_vec();
    labels_file.extend_from_slice(&(labels.len() as u32).to_le_bytes());
    labels_file.extend_from_slice(&(packed.len() as u32).to_le_bytes());
    labels_file.extend_from_slice(&packed);
    write_atomically(&args.out.join("labels.bin"), &labels_file)?;

    let mut toml = String::new();
    let mut flags = String::new();
    if let Some(container) = &args.image_bag {
        let _ = write!(flags, " --image-bag {container}");
    }
    if args.compressed {
        flags.push_str(" --compressed");
    }
    if args.moving {
        flags.push_str(" --moving");
    }
    if let Some(frames) = args.frames {
        let _ = write!(flags, " --frames {frames}");
    }
    if args.uncompressed {
        flags.push_str(" --uncompressed");
    }
    if args.gripper {
        flags.push_str(" --gripper");
    }
    if let Some([x, y, z]) = args.camera_shift {
        let _ = write!(flags, " --camera-shift={x},{y},{z}");
    }
    let _ = writeln!(
        toml,
        "# Generated by `pushdrag synth --scenario {} --seed {}{flags}`: regenerate rather than \
         edit.",
        scenario, args.seed
    );
    let name = args
        .out
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| scenario.to_owned());
    // Values through toml_edit, so any name (a `"` in a folder's name) stays valid TOML.
    let _ = writeln!(toml, "name = {}", toml_string(&name));
    let _ = writeln!(toml, "description = {}\n", toml_string(scene.description));
    let _ = writeln!(
        toml,
        "[tags]\nsite = \"synthetic\"\ncultivar = \"synthetic\"\nsetting = \"separation\"\n\
         scenario = \"{}\"\nseed = \"{}\"{}{}\n",
        scenario,
        args.seed,
        args.frames
            .map(|frames| format!("\nframes = \"{frames}\""))
            .unwrap_or_default(),
        args.image_bag
            .as_ref()
            .map(|container| format!(
                "\nimage_bag = \"{container}\"\ncompressed = \"{}\"\nmoving = \"{}\"",
                args.compressed, args.moving
            ))
            .unwrap_or_default()
    );
    if args.image_bag.is_some() {
        // Root keys before the first table.
        let at = toml.find("[tags]").unwrap_or(toml.len());
        let gripper = if args.gripper {
            format!("gripper_frame = \"{GRIPPER_FRAME}\"\n")
        } else {
            String::new()
        };
        toml.insert_str(at, &format!("roi_frame = \"base_link\"\n{gripper}\n"));
    }
    let _ = writeln!(
        toml,
        "[cloud]\npath = \"{cloud_name}\"{}\n# labels.bin: one label a point of the first frame \
         (see src/perception/synth.rs)\n",
        if args.image_bag.is_some() {
            "\nframe = 0"
        } else if args.frames.is_some() {
            "\ntopic = \"/camera/depth/color/points\"\nframe = 0"
        } else {
            ""
        }
    );
    if args.image_bag.is_none() {
        let ([tx, ty, tz], [roll, pitch, yaw]) = scene.camera_pose;
        let _ = writeln!(
            toml,
            "[roi_from_camera]\ntranslation = [{tx:?}, {ty:?}, {tz:?}]\nrpy = [{roll:?}, {pitch:?}, {yaw:?}]\n"
        );
    }
    for (id, target) in &scene.targets {
        let c = target.center;
        let s = target.size;
        let _ = writeln!(
            toml,
            "[[targets]]\nid = \"{id}\"\ncenter = [{:?}, {:?}, {:?}]\nsize = [{:?}, {:?}, {:?}]\n\
             source = \"{}\"",
            c.x,
            c.y,
            c.z,
            s.x,
            s.y,
            s.z,
            if args.frames.is_some() || args.image_bag.is_some() {
                "mcap"
            } else {
                "synthetic"
            }
        );
        if let Some((_, decision)) = scene
            .expected
            .iter()
            .find(|(expected_id, _)| expected_id == id)
        {
            let _ = writeln!(
                toml,
                "\n[targets.expected]\nhorizontal = \"{}\"\nvertical = \"{}\"\ndrag = \"{}\"",
                decision.horizontal.as_str(),
                decision.vertical.as_str(),
                decision.drag.as_str()
            );
        }
        let _ = writeln!(toml);
    }
    let session_path = args.out.join("session.toml");
    toml.parse::<toml_edit::DocumentMut>()
        .map_err(|e| FileError::new(&session_path, format!("would not be valid TOML: {e}")))?;
    write_atomically(&session_path, toml.as_bytes())?;
    Ok(format!(
        "wrote {} ({} points, {} targets)\n",
        args.out.display(),
        rendered.cloud_in_camera.len(),
        scene.targets.len()
    ))
}

/// Writes the scene as a realsense-style image bag (`bag/` or `bag.bag`) and `truth.json`;
/// returns the bag's name in the session folder.
fn write_image_bag(
    args: &SynthArgs,
    scene: &pushdrag::perception::synth::Scene,
    container: &str,
    frames: u32,
) -> Result<&'static str, CliError> {
    use pushdrag::formats::bag::image_writer::{
        metadata_yaml, write_mcap, write_ros1, write_sqlite,
    };
    use pushdrag::formats::bag::realsense::{RecordingOptions, record_scene_with};
    use pushdrag::perception::synth::Rig;
    let options = RecordingOptions {
        frames: frames.max(1),
        seed: args.seed,
        compressed: args.compressed,
        moving: args.moving,
        ros1: container == "ros1",
        camera_shift: args.camera_shift.unwrap_or([0.0; 3]),
        gripper: args.gripper,
    };
    let depth_from_colour = args.colour_pose.map(|[x, y, z, roll, pitch, yaw]| {
        nalgebra::Isometry3::from_parts(
            nalgebra::Translation3::new(x, y, z),
            nalgebra::UnitQuaternion::from_euler_angles(roll, pitch, yaw),
        )
    });
    let rig = Rig::new(
        args.distortion.as_deref(),
        args.colour_size,
        depth_from_colour,
    )
    .map_err(|e| FileError::new(&args.out, format!("--distortion: {e}")))?;
    let recording = record_scene_with(scene, &options, &rig)
        .map_err(|e| FileError::new(&args.out, format!("cannot record the scene: {e}")))?;
    let truth_path = args.out.join("truth.json");
    let mut truth = serde_json::to_string_pretty(&recording.truth).unwrap_or_default();
    truth.push('\n');
    write_atomically(&truth_path, truth.as_bytes())?;
    if container == "ros1" {
        let path = args.out.join("bag.bag");
        let bytes = write_ros1(&recording.messages, "lz4").map_err(|e| e.in_file(&path))?;
        write_atomically(&path, &bytes)?;
        return Ok("bag.bag");
    }
    // An earlier run's bag was cleared when the folder was claimed.
    let folder = args.out.join("bag");
    std::fs::create_dir_all(&folder)
        .map_err(|e| FileError::new(&folder, format!("cannot create the folder: {e}")))?;
    let (file_name, storage) = if container == "sqlite3" {
        let path = folder.join("bag_0.db3");
        write_sqlite(&path, &recording.messages).map_err(|e| e.in_file(&path))?;
        ("bag_0.db3", "sqlite3")
    } else {
        let path = folder.join("bag_0.mcap");
        let bytes = write_mcap(&recording.messages).map_err(|e| e.in_file(&path))?;
        write_atomically(&path, &bytes)?;
        ("bag_0.mcap", "mcap")
    };
    write_atomically(
        &folder.join("metadata.yaml"),
        metadata_yaml(file_name, storage, &recording.messages).as_bytes(),
    )?;
    Ok("bag")
}

/// Writes a ROS 2 bag of `frames` renderings (seeds `seed`, `seed + 1`, ...), 100 ms apart,
/// each with a Detection3DArray of the scene's targets in the camera's optical frame. Each
/// frame is rendered, written and dropped in turn, into a temporary file that then replaces
/// `path`, so that a long bag never sits in memory.
fn write_cloud_bag(
    scene: &pushdrag::perception::synth::Scene,
    args: &SynthArgs,
    frames: u32,
    path: &std::path::Path,
) -> Result<(), CliError> {
    use pushdrag::formats::atomic::{commit, temporary_beside};
    use pushdrag::formats::bag::FrameToWrite;
    use pushdrag::formats::bag::writer::BagWriter;
    let detections = pushdrag::formats::bag::realsense::scene_detections(scene);
    let temporary = temporary_beside(path);
    let written = (|| -> Result<(), FileError> {
        let file = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&temporary)
            .map_err(|error| FileError::new(path, format!("cannot save: {error}")))?;
        let mut writer = BagWriter::new(
            std::io::BufWriter::new(file),
            "/camera/depth/color/points",
            (!detections.is_empty()).then_some("/detections"),
            !args.uncompressed,
        )
        .map_err(|error| error.in_file(path))?;
        for index in 0..frames {
            let mut cloud = render(scene, args.seed + u64::from(index)).cloud_in_camera;
            cloud.timestamp_ns = Some(1_760_000_000_000_000_000 + u64::from(index) * 100_000_000);
            writer
                .write(&FrameToWrite {
                    cloud: &cloud,
                    detections: &detections,
                })
                .map_err(|error| error.in_file(path))?;
        }
        use std::io::Write;
        writer
            .finish()
            .map_err(|error| error.in_file(path))?
            .flush()
            .map_err(|error| FileError::new(path, format!("cannot save: {error}")))
    })();
    if let Err(error) = written {
        std::fs::remove_file(&temporary).ok();
        return Err(error.into());
    }
    commit(&temporary, path)?;
    Ok(())
}

/// A string as a TOML value, quoted and escaped as TOML needs.
fn toml_string(text: &str) -> String {
    toml_edit::Value::from(text).to_string()
}
