//! The image messages of a depth channel decoded, and the camera namespace of an image topic.

use super::*;

/// A kept image message decoded (a ROS message's pixels still borrowed).
pub(super) fn image_message<'a>(
    kind: Kind,
    wire: &Wire,
    data: &'a [u8],
) -> Result<ImageMessage<'a>, MessageError> {
    wire.image(kind == Kind::Image, data)
}

/// The parent namespace of an image topic: `/a/b/image_raw/compressedDepth` -> `/a/b`.
pub(crate) fn camera_namespace(topic: &str) -> &str {
    let topic = topic
        .strip_suffix("/compressedDepth")
        .or_else(|| topic.strip_suffix("/compressed"))
        .unwrap_or(topic);
    topic
        .rsplit_once('/')
        .map_or("", |(namespace, _)| namespace)
}
