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

/// Stamps of one topic's messages, sorted once so that the nearest to a frame's stamp is
/// found by binary search (a long bag matches each frame in `O(log n)`, not a scan).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub(super) struct StampIndex {
    /// `(stamp, message number)`, by stamp then number.
    sorted: Vec<(u64, usize)>,
}

impl StampIndex {
    /// The index of `stamps`, message `n` being the `n`th stamp.
    pub(super) fn new(stamps: impl IntoIterator<Item = u64>) -> StampIndex {
        let mut sorted: Vec<(u64, usize)> = stamps
            .into_iter()
            .enumerate()
            .map(|(number, stamp)| (stamp, number))
            .collect();
        sorted.sort_unstable();
        StampIndex { sorted }
    }

    /// The message whose stamp is nearest `stamp`, with its distance; of several as near,
    /// the lowest numbered. None when there is no message.
    pub(super) fn nearest_with_distance(&self, stamp: u64) -> Option<(usize, u64)> {
        let above = self.sorted.partition_point(|(other, _)| *other < stamp);
        // The first entry of a stamp's run holds its lowest number.
        let first_of_run = |at: usize| {
            let run_stamp = self.sorted[at].0;
            self.sorted[self.sorted.partition_point(|(other, _)| *other < run_stamp)]
        };
        let after = (above < self.sorted.len()).then(|| self.sorted[above]);
        let before = above.checked_sub(1).map(first_of_run);
        [before, after]
            .into_iter()
            .flatten()
            .map(|(other, number)| (other.abs_diff(stamp), number))
            .min()
            .map(|(distance, number)| (number, distance))
    }

    /// The message whose stamp is nearest `stamp`, within `window` ns.
    pub(super) fn nearest(&self, stamp: u64, window: u64) -> Option<usize> {
        self.nearest_with_distance(stamp)
            .filter(|(_, distance)| *distance <= window)
            .map(|(number, _)| number)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The plain scan the index replaces: the first of the nearest, within `window`.
    fn nearest_by_scan(stamps: &[u64], stamp: u64, window: u64) -> Option<usize> {
        stamps
            .iter()
            .enumerate()
            .map(|(index, &other)| (index, other.abs_diff(stamp)))
            .filter(|(_, distance)| *distance <= window)
            .min_by_key(|(_, distance)| *distance)
            .map(|(index, _)| index)
    }

    #[test]
    fn the_index_finds_what_a_scan_finds_ties_and_repeats_included() {
        let cases: [&[u64]; 6] = [
            &[],
            &[100],
            &[100, 200, 300, 400],
            // Unordered, repeated stamps and equal distances either side.
            &[300, 100, 200, 200, 100, 400, 0, u64::MAX],
            &[50, 50, 50],
            &[10, 30, 20, 30, 10],
        ];
        for stamps in cases {
            let index = StampIndex::new(stamps.iter().copied());
            for stamp in [
                0,
                1,
                10,
                15,
                20,
                25,
                49,
                50,
                51,
                99,
                150,
                200,
                250,
                301,
                1000,
                u64::MAX,
            ] {
                for window in [0, 5, 50, 100, u64::MAX] {
                    assert_eq!(
                        index.nearest(stamp, window),
                        nearest_by_scan(stamps, stamp, window),
                        "stamps {stamps:?}, stamp {stamp}, window {window}"
                    );
                }
            }
        }
    }

    #[test]
    fn a_long_generated_topic_matches_as_a_scan_does() {
        // Camera-like stamps: 33.3 ms apart with jitter, a dropped frame and a repeat.
        let mut state = 7_u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        let mut stamps: Vec<u64> = (0..2000_u64)
            .map(|n| 1_000_000_000 + n * 33_333_333 + next() % 3_000_000)
            .collect();
        stamps.remove(700);
        stamps[900] = stamps[899];
        let index = StampIndex::new(stamps.iter().copied());
        for _ in 0..3000 {
            let stamp = 990_000_000 + next() % 70_000_000_000;
            for window in [0, 1_000_000, super::MATCH_WINDOW_NS, u64::MAX] {
                assert_eq!(
                    index.nearest(stamp, window),
                    nearest_by_scan(&stamps, stamp, window)
                );
            }
        }
    }
}
