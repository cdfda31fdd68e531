//! Perception: from a raw RGB-D cloud to targets and obstacle points, as in the paper's
//! pipeline: HSI colour thresholding removes noise points ([`hsi`]), a detector finds ripe
//! strawberries ([`detect`]), and extrinsics bring the cloud into the RoI frame
//! ([`extrinsics`]); [`pipeline`] runs the steps on one frame and redoes only those a change
//! needs; [`contacts`] finds what the gripper touches. The block counting itself is
//! [`crate::roi`].

pub mod camera_model;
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
