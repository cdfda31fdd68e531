//! Where a session's pick attempts are in its bag: each found by the header stamp it was
//! saved with (the frame of that stamp, within 1 ms), so a bag trimmed or exported again
//! (its frames numbered anew) still counts each label on its own frame. An attempt whose
//! stamp no frame has is orphaned: reported, never counted on another frame. An attempt
//! saved without a stamp (older sessions) is found by its frame index, and a note says so.

use super::{FrameSource, session_input};
use crate::formats::FileError;
use crate::formats::session::{Attempt, Session};
use crate::model::Params;
use crate::perception::pipeline::FrameAnalysis;

/// How far a frame's stamp may be from an attempt's saved stamp for the attempt to be at it.
pub const ATTEMPT_STAMP_TOLERANCE_NS: u64 = 1_000_000;

/// Where one attempt is in the bag.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AttemptPlace {
    /// At the frame of its saved stamp.
    Stamped(usize),
    /// Saved without a stamp: at its saved frame index.
    ByIndex(usize),
    /// No frame of the bag has its stamp (or, without a stamp, its index).
    Orphaned,
}

impl AttemptPlace {
    /// The frame it is at (none when orphaned).
    pub fn frame(self) -> Option<usize> {
        match self {
            AttemptPlace::Stamped(frame) | AttemptPlace::ByIndex(frame) => Some(frame),
            AttemptPlace::Orphaned => None,
        }
    }
}

/// Where `attempt` is among a bag's `frame_count` frames (`stamp_of` gives each frame's
/// header stamp): the frame whose stamp is within [`ATTEMPT_STAMP_TOLERANCE_NS`] of its own
/// (its saved index first, then the nearest), else orphaned; without a stamp, its saved index.
///
/// The frames are in stamp order (a bag's are, as opened), so the frames near the saved stamp
/// are found by binary search: `O(log n)` calls of `stamp_of`, as the app's panel asks on every
/// redraw.
pub fn place_of(
    attempt: &Attempt,
    frame_count: usize,
    stamp_of: &dyn Fn(usize) -> Option<u64>,
) -> AttemptPlace {
    let Some(saved) = attempt.stamp_ns else {
        return match attempt.frame < frame_count {
            true => AttemptPlace::ByIndex(attempt.frame),
            false => AttemptPlace::Orphaned,
        };
    };
    let distance = |frame: usize| {
        stamp_of(frame)
            .map(|stamp| stamp.abs_diff(saved))
            .filter(|distance| *distance <= ATTEMPT_STAMP_TOLERANCE_NS)
    };
    if attempt.frame < frame_count && distance(attempt.frame).is_some() {
        return AttemptPlace::Stamped(attempt.frame);
    }
    let earliest = saved.saturating_sub(ATTEMPT_STAMP_TOLERANCE_NS);
    let latest = saved.saturating_add(ATTEMPT_STAMP_TOLERANCE_NS);
    let first_near = first_frame_not(frame_count, &|frame| {
        stamp_of(frame).is_none_or(|stamp| stamp < earliest)
    });
    (first_near..frame_count)
        .take_while(|&frame| stamp_of(frame).is_some_and(|stamp| stamp <= latest))
        .filter_map(|frame| distance(frame).map(|d| (d, frame)))
        .min()
        .map_or(AttemptPlace::Orphaned, |(_, frame)| {
            AttemptPlace::Stamped(frame)
        })
}

/// The first of `0..count` for which `before` is false, `before` being true up to some
/// frame and false from it on (a partition point over frame numbers).
fn first_frame_not(count: usize, before: &dyn Fn(usize) -> bool) -> usize {
    let (mut low, mut high) = (0, count);
    while low < high {
        let middle = low + (high - low) / 2;
        if before(middle) {
            low = middle + 1;
        } else {
            high = middle;
        }
    }
    low
}

/// Every attempt's place, in the session's order.
pub fn place_attempts(session: &Session, frames: &FrameSource) -> Vec<AttemptPlace> {
    let stamp_of = |frame: usize| frames.stamp_ns(frame);
    session
        .attempts
        .iter()
        .map(|attempt| place_of(attempt, frames.len(), &stamp_of))
        .collect()
}

/// What a reader should know of the attempts' places: each orphan, and how many were found
/// by index for want of a stamp.
pub fn attempt_notes(session: &Session, places: &[AttemptPlace]) -> Vec<String> {
    let mut notes: Vec<String> = session
        .attempts
        .iter()
        .zip(places)
        .filter(|(_, place)| **place == AttemptPlace::Orphaned)
        .map(|(attempt, _)| orphan_note(attempt))
        .collect();
    let by_index = places
        .iter()
        .filter(|p| matches!(p, AttemptPlace::ByIndex(_)))
        .count();
    if by_index > 0 {
        notes.push(format!(
            "{by_index} pick attempt{} saved without a stamp: found by frame index (a trimmed \
             or re-exported bag would put {} on another frame)",
            if by_index == 1 { "" } else { "s" },
            if by_index == 1 { "it" } else { "them" },
        ));
    }
    notes
}

/// `attempt 1 @ frame 42 (stamp 17...) is orphaned: no frame of the bag has its stamp`.
pub fn orphan_note(attempt: &Attempt) -> String {
    match attempt.stamp_ns {
        Some(stamp) => format!(
            "attempt {} (stamp {stamp} ns) is orphaned: no frame of the bag has its stamp; \
             it is not counted",
            attempt.name()
        ),
        None => format!(
            "attempt {} is orphaned: the bag has no frame {}; it is not counted",
            attempt.name(),
            attempt.frame
        ),
    }
}

/// A session's attempts placed in its bag, and the analysis of each frame that holds one.
pub struct AttemptAnalyses {
    /// Per attempt, in the session's order.
    pub places: Vec<AttemptPlace>,
    /// Each frame with an attempt, analysed once, in frame order.
    pub frames: Vec<(usize, FrameAnalysis)>,
}

impl AttemptAnalyses {
    /// The attempts at `frame`, with their index in the session's list.
    pub fn attempts_at<'s>(
        &self,
        session: &'s Session,
        frame: usize,
    ) -> impl Iterator<Item = (usize, &'s Attempt)> + use<'s, '_> {
        session
            .attempts
            .iter()
            .enumerate()
            .zip(&self.places)
            .filter(move |(_, place)| place.frame() == Some(frame))
            .map(|(attempt, _)| attempt)
    }
}

/// The analysis of each frame of a session's bag that holds a pick attempt, under `params`,
/// in frame order (the bag opened once; nothing for a session without attempts), with every
/// attempt's place.
pub fn analyse_attempt_frames(
    session: &Session,
    params: &Params,
) -> Result<AttemptAnalyses, FileError> {
    if session.attempts.is_empty() {
        return Ok(AttemptAnalyses {
            places: Vec::new(),
            frames: Vec::new(),
        });
    }
    let input = session_input(session.clone())?;
    let places = place_attempts(session, &input.frames);
    let mut frames: Vec<usize> = places.iter().filter_map(|p| p.frame()).collect();
    frames.sort_unstable();
    frames.dedup();
    let frames = frames
        .into_iter()
        .map(|frame| Ok((frame, input.analyse(frame, &session.hsi_filter, params)?)))
        .collect::<Result<Vec<_>, FileError>>()?;
    Ok(AttemptAnalyses { places, frames })
}

/// What a reader of a session's plan should know beyond the plan: its frame's notes (a
/// detection too far from its stamp) and where its pick attempts are (each orphan named).
pub fn session_plan_notes(input: &super::Input) -> Result<Vec<String>, FileError> {
    let mut notes = input.frame(input.default_frame)?.notes.clone();
    if let Some(session) = &input.session {
        notes.extend(attempt_notes(
            session,
            &place_attempts(session, &input.frames),
        ));
    }
    Ok(notes)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn attempt(frame: usize, stamp_ns: Option<u64>) -> Attempt {
        Attempt {
            frame,
            stamp_ns,
            target: "1".to_owned(),
            outcome: None,
        }
    }

    #[test]
    fn an_attempt_is_found_by_its_stamp_not_its_index() {
        // Frames 0..5 of the bag as recorded, the first two dropped.
        let stamps: Vec<u64> = (2..5).map(|n| 1_000_000_000 + n * 33_333_333).collect();
        let stamp_of = |frame: usize| stamps.get(frame).copied();
        let at_3 = attempt(3, Some(1_000_000_000 + 3 * 33_333_333 + 400_000));
        assert_eq!(place_of(&at_3, 3, &stamp_of), AttemptPlace::Stamped(1));
        let at_0 = attempt(0, Some(1_000_000_000));
        assert_eq!(place_of(&at_0, 3, &stamp_of), AttemptPlace::Orphaned);
        // 1.2 ms away: another moment.
        let near = attempt(0, Some(1_000_000_000 + 2 * 33_333_333 + 1_200_000));
        assert_eq!(place_of(&near, 3, &stamp_of), AttemptPlace::Orphaned);
        assert_eq!(
            place_of(&attempt(2, None), 3, &stamp_of),
            AttemptPlace::ByIndex(2)
        );
        assert_eq!(
            place_of(&attempt(3, None), 3, &stamp_of),
            AttemptPlace::Orphaned
        );
    }

    /// The scan binary search replaced: the saved index, else the nearest within tolerance.
    fn place_by_scan(attempt: &Attempt, stamps: &[u64]) -> AttemptPlace {
        let Some(saved) = attempt.stamp_ns else {
            return place_of(attempt, stamps.len(), &|frame| stamps.get(frame).copied());
        };
        let distance = |frame: usize| {
            Some(stamps[frame].abs_diff(saved)).filter(|d| *d <= ATTEMPT_STAMP_TOLERANCE_NS)
        };
        if attempt.frame < stamps.len() && distance(attempt.frame).is_some() {
            return AttemptPlace::Stamped(attempt.frame);
        }
        (0..stamps.len())
            .filter_map(|frame| distance(frame).map(|d| (d, frame)))
            .min()
            .map_or(AttemptPlace::Orphaned, |(_, frame)| {
                AttemptPlace::Stamped(frame)
            })
    }

    #[test]
    fn binary_search_places_every_attempt_where_a_scan_does() {
        // 20000 frames 33.3 ms apart with jitter, runs of repeated stamps and a gap, and
        // attempts on, near, between and beyond them.
        let mut state = 11_u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        let mut stamps: Vec<u64> = (0..20_000_u64)
            .map(|n| 1_000_000_000 + n * 33_333_333 + next() % 900_000)
            .collect();
        for frame in 500..505 {
            stamps[frame] = stamps[499];
        }
        for stamp in &mut stamps[10_000..] {
            *stamp += 5_000_000_000;
        }
        stamps.sort_unstable();
        let stamp_of = |frame: usize| stamps.get(frame).copied();
        let count = stamps.len();
        for round in 0..4000_usize {
            let near_frame = (next() as usize) % count;
            let saved = match round % 4 {
                0 => stamps[near_frame],
                1 => stamps[near_frame] + next() % 1_500_000,
                2 => stamps[near_frame].saturating_sub(next() % 1_500_000),
                _ => next() % 800_000_000_000,
            };
            let saved_frame = (next() as usize) % (count + 3);
            let attempt = attempt(saved_frame, Some(saved));
            assert_eq!(
                place_of(&attempt, count, &stamp_of),
                place_by_scan(&attempt, &stamps),
                "attempt saved at frame {saved_frame}, stamp {saved}"
            );
        }
        assert_eq!(
            place_of(&attempt(0, Some(stamps[502])), count, &stamp_of),
            AttemptPlace::Stamped(499),
            "of frames with one stamp, the first"
        );
    }

    #[test]
    fn of_frames_with_one_stamp_the_saved_index_is_kept() {
        let stamp_of = |_: usize| Some(7);
        assert_eq!(
            place_of(&attempt(2, Some(7)), 4, &stamp_of),
            AttemptPlace::Stamped(2)
        );
    }
}
