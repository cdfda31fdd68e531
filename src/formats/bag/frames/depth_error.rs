//! Why one depth message of a bag cannot be made a frame: the cause beneath each, typed.

use crate::formats::FileError;
use crate::formats::bag::serialization::MessageError;
use crate::perception::deproject::DeprojectError;

/// Why a depth message (with its camera_info and colour image) cannot be made a frame.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum DepthFrameError {
    /// The depth image message does not decode, or holds no depth.
    #[error(transparent)]
    Image(#[from] MessageError),
    /// The bag has no camera_info for the depth image.
    #[error("no camera_info")]
    NoCameraInfo,
    /// The camera_info nearest the image's stamp holds no usable pinhole.
    #[error("{topic}: message {number}: {source}")]
    CameraInfo {
        topic: String,
        number: usize,
        source: MessageError,
    },
    /// The depth image does not fit its camera_info.
    #[error(transparent)]
    Deproject(#[from] DeprojectError),
    /// The colour image of the depth image's stamp cannot be read from the bag.
    #[error("{}", .0.message)]
    ColourRead(#[source] FileError),
    /// The colour image of the depth image's stamp does not decode.
    #[error("{topic}: message {number}: {source}")]
    Colour {
        topic: String,
        number: usize,
        source: MessageError,
    },
    /// The camera_info's lens cannot be used, or the colour cannot be registered through it
    /// (the topic, the message and why).
    #[error("{0}")]
    Lens(String),
    /// The frame is a point cloud where a depth image was wanted.
    #[error("not a depth image")]
    NotDepth,
}
