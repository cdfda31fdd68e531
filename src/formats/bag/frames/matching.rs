//! Which messages of other topics go with a frame: by header stamp, the nearest within a
//! window (colour images, camera_info: 20 ms; detections: a tolerance, 50 ms by default).

/// Messages of another topic go with a frame when their stamps are this close.
pub const MATCH_WINDOW_NS: u64 = 20_000_000;

/// A Detection3DArray goes with a frame when its header stamp is this close to the frame's,
/// unless the bag is opened with another tolerance.
pub const DETECTION_TOLERANCE_NS: u64 = 50_000_000;

/// How a frame's detections were found.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum DetectionMatch {
    /// The bag has no Detection3DArray message.
    #[default]
    NoDetections,
    /// The array nearest the frame's stamp, within the tolerance, stamped `stamp_ns`.
    Matched { stamp_ns: u64 },
    /// No array within `tolerance_ns` of the frame's stamp: the nearest is `nearest_ns` away.
    TooFar { nearest_ns: u64, tolerance_ns: u64 },
}

impl DetectionMatch {
    /// What a plan's notes say when the frame's detections were left out (none otherwise).
    pub fn note(&self) -> Option<String> {
        match self {
            DetectionMatch::TooFar {
                nearest_ns,
                tolerance_ns,
            } => Some(format!(
                "no detection within {} of the frame's stamp: the nearest is {} away",
                milliseconds(*tolerance_ns),
                milliseconds(*nearest_ns)
            )),
            DetectionMatch::NoDetections | DetectionMatch::Matched { .. } => None,
        }
    }
}

/// `50 ms`, `1.5 ms`, `2400 ms`: nanoseconds as milliseconds, as notes write them.
fn milliseconds(ns: u64) -> String {
    let ms = ns as f64 / 1e6;
    if ns.is_multiple_of(1_000_000) {
        format!("{} ms", ns / 1_000_000)
    } else {
        format!("{ms:.1} ms")
    }
}

/// The index of the stamp in `stamps` nearest `stamp`, within `window` ns.
pub(super) fn nearest(stamps: &[u64], stamp: u64, window: u64) -> Option<usize> {
    stamps
        .iter()
        .enumerate()
        .map(|(index, &other)| (index, other.abs_diff(stamp)))
        .filter(|(_, distance)| *distance <= window)
        .min_by_key(|(_, distance)| *distance)
        .map(|(index, _)| index)
}
