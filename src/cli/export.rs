//! `pushdrag export`: one frame's cloud as planned (or in its sensor frame) written as a PCD
//! or PLY file; the work is `pushdrag::input::export`'s.

use super::CliError;
use clap::Args;
use pushdrag::input::OpenOptions;
use pushdrag::input::export::{ExportFrame, ExportRequest, export};
use std::path::PathBuf;

#[derive(Debug, Args)]
pub struct ExportArgs {
    /// What `plan` takes: a robot's bag (a ROS 2 folder, .mcap, .db3 or ROS 1 .bag, placed
    /// through its TF), a cloud file (PCD, PLY: taken to be in the RoI frame already), a
    /// session folder (through its extrinsics; no HSI filter is applied) or a recording.
    #[arg(value_name = "INPUT")]
    pub input: PathBuf,
    /// The frame to export (0 is the first, in stamp order; default: a session's frame, else 0).
    #[arg(long, value_name = "N")]
    pub frame: Option<usize>,
    /// The PointCloud2 or depth image topic of a bag (default: its only one).
    #[arg(long)]
    pub topic: Option<String>,
    /// The TF frame a bag's RoI frame is fixed to, read as REP 103 (default: a session's, else
    /// base_link).
    #[arg(long, value_name = "FRAME")]
    pub roi_frame: Option<String>,
    /// The camera_info topic a bag's depth images are deprojected with (default: the one of
    /// their own namespace and frame).
    #[arg(long, value_name = "TOPIC")]
    pub camera_info: Option<String>,
    /// Keep the positions in the sensor's frame (a depth image's optical frame) instead of
    /// the RoI frame.
    #[arg(long)]
    pub camera_frame: bool,
    /// The file to write, by its extension: `.pcd` (organized WIDTH x HEIGHT, NaN where there
    /// was no return, fields x y z rgb as PCL packs them, binary) or `.ply` (the finite points
    /// with red green blue, binary little endian). It is written atomically; an existing file
    /// of that name is replaced (as `record -o` does), unless it is the input itself or
    /// someone else wrote it while the export ran: then it is kept and nothing is written.
    #[arg(short = 'o', long = "output", value_name = "OUT.pcd | OUT.ply")]
    pub output: PathBuf,
}

/// Runs `pushdrag export`; prints what was written.
pub fn export_command(args: &ExportArgs) -> Result<String, CliError> {
    let request = ExportRequest {
        input: args.input.clone(),
        options: OpenOptions {
            topic: args.topic.clone(),
            roi_frame: args.roi_frame.clone(),
            camera_info: args.camera_info.clone(),
            detection_tolerance: None,
        },
        frame: args.frame,
        positions_in: if args.camera_frame {
            ExportFrame::Sensor
        } else {
            ExportFrame::Roi
        },
        output: args.output.clone(),
    };
    let exported = export(&request)?;
    let stamp = exported
        .stamp_ns
        .map_or_else(String::new, |stamp| format!(", stamp {stamp} ns"));
    Ok(format!(
        "wrote {} (frame {}{stamp}: {} x {} = {} points, {} finite, {}; in {})\n",
        exported.output.display(),
        exported.frame,
        exported.width,
        exported.height,
        exported.points,
        exported.finite,
        if exported.colour {
            "colour"
        } else {
            "no colour"
        },
        exported.positions_in
    ))
}
