//! Perception: from a raw RGB-D frame to targets and obstacle points, as in the paper's
//! pipeline: a depth image becomes a cloud through its camera model ([`deproject`],
//! [`camera_model`]; [`depth_summary`] counts one without building it), extrinsics or TF
//! ([`extrinsics`], [`tf`]) bring it into the RoI frame ([`raw_frame`] keeps it as read), HSI
//! colour thresholding removes noise points ([`hsi`]) and a detector finds ripe strawberries
//! ([`detect`]); [`pipeline`] runs the steps on one frame and redoes only those a change
//! needs; [`contacts`] finds what the gripper touches, [`executed`] how far the arm's path
//! strayed from a plan and [`robustness`] how firm each decision is. [`synth`] makes
//! synthetic scenes (and their realsense-style recordings) for tests. No I/O: files are
//! [`crate::formats`]'. The block counting itself is [`crate::roi`].

pub mod camera_model;
mod colour_lanes;
pub mod contacts;
pub mod deproject;
pub mod depth_summary;
pub mod detect;
pub mod executed;
pub mod extrinsics;
pub mod hsi;
pub mod pipeline;
pub mod raw_frame;
pub mod registration;
pub mod robustness;
pub mod synth;
pub mod tf;
