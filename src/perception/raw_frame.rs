//! A frame as its input held it, before it was placed in the RoI frame: a cloud in its sensor
//! frame, or a depth image with its pinhole and colour image. Placing it again with the same
//! transform gives the same points to the last bit, which is what lets a recording carry its
//! input and be re-planned.

use super::deproject::{ColourImage, DeprojectError, DepthImage, Intrinsics, deproject_into};
use super::extrinsics::transform_cloud_in_place;
use crate::model::Cloud;
use nalgebra::Isometry3;

/// One frame of an input as read.
#[derive(Clone, Debug, PartialEq)]
pub enum RawFrame {
    /// A cloud (PCD, PLY or PointCloud2) in its sensor frame.
    Cloud(Cloud),
    /// A depth image (metres) with the camera_info it was read with and the colour image of
    /// its stamp.
    Depth {
        depth: DepthImage,
        intrinsics: Intrinsics,
        colour: Option<ColourImage>,
        frame_id: String,
        stamp_ns: u64,
    },
}

impl RawFrame {
    /// The frame's points moved by `target_from_sensor` (none: left in the sensor frame), as
    /// the readers place them: a cloud point by point, a depth image deprojected straight
    /// into the target frame.
    pub fn place(
        &self,
        target_from_sensor: Option<&Isometry3<f64>>,
    ) -> Result<Cloud, DeprojectError> {
        match self {
            RawFrame::Cloud(cloud) => {
                let mut cloud = cloud.clone();
                if let Some(target_from_sensor) = target_from_sensor {
                    transform_cloud_in_place(target_from_sensor, &mut cloud);
                }
                Ok(cloud)
            }
            RawFrame::Depth {
                depth,
                intrinsics,
                colour,
                frame_id,
                stamp_ns,
            } => {
                let identity = Isometry3::identity();
                let mut cloud = deproject_into(
                    depth,
                    intrinsics,
                    colour.clone(),
                    target_from_sensor.unwrap_or(&identity),
                )?;
                cloud.frame_id = frame_id.clone();
                cloud.timestamp_ns = Some(*stamp_ns);
                Ok(cloud)
            }
        }
    }

    /// The sensor frame's name (`header.frame_id`), empty when unknown.
    pub fn frame_id(&self) -> &str {
        match self {
            RawFrame::Cloud(cloud) => &cloud.frame_id,
            RawFrame::Depth { frame_id, .. } => frame_id,
        }
    }

    /// The pinhole of a depth image.
    pub fn intrinsics(&self) -> Option<Intrinsics> {
        match self {
            RawFrame::Cloud(_) => None,
            RawFrame::Depth { intrinsics, .. } => Some(*intrinsics),
        }
    }
}
