//! Reopening a pushdrag recording (`.rrd`) as a session: the session file, frame, parameters
//! and filter it carries under `pushdrag/source` (see [`crate::formats::recorded`]).
//!
//! The recording is read in full (at most [`CLOUD_FILE_LIMIT`]) and its framing walked before
//! Rerun's decoder sees it: every message must fit in the bytes left, and a compressed
//! message may not claim to grow more than LZ4 can, so no allocation is sized by a hostile
//! header, and what all of them decode to is within the budget of
//! [`crate::formats::budget`], checked before any is decoded. Only the part up to the
//! stream's end marker is decoded, one message at a time.
//!
//! Labels of a reopened recording are kept in a session folder beside it, `NAME.session/`
//! for `NAME.rrd`, whose `[cloud]` is the recording: it is made the first time the recording
//! is opened for labelling, never over one already there.

use super::{FrameSource, Input};
use crate::formats::recorded::RecordedSource;
use crate::formats::session::{SESSION_FILE, Session};
use crate::formats::{CLOUD_FILE_LIMIT, FileError, read_bytes};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The entity a recording's source parts are logged to.
pub const SOURCE_ENTITY: &str = "pushdrag/source";

/// The session folder that keeps a recording's labels: `NAME.session` beside `NAME.rrd`.
pub fn labels_folder(recording: &Path) -> PathBuf {
    let stem = recording
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "recording".to_owned());
    recording.with_file_name(format!("{stem}.session"))
}

#[cfg(feature = "record")]
mod decode {
    use super::*;
    use crate::formats::budget::{Budget, size_text};
    use crate::formats::recorded::PART_NAMES;
    use rerun::external::re_log_encoding::DecoderApp;
    use rerun::log::{Chunk, LogMsg};

    const STREAM_HEADER: usize = 12;
    const MESSAGE_HEADER: usize = 16;
    const END: u64 = 0;
    const ARROW_MSG: u64 = 2;
    /// LZ4 grows data at most about 255 times.
    const LZ4_MAX_RATIO: u64 = 256;

    /// A protobuf varint at `at`, and where it ends.
    fn varint(bytes: &[u8], mut at: usize) -> Option<(u64, usize)> {
        let mut value = 0u64;
        for shift in (0..64).step_by(7) {
            let byte = *bytes.get(at)?;
            at += 1;
            value |= u64::from(byte & 0x7f) << shift;
            if byte & 0x80 == 0 {
                return Some((value, at));
            }
        }
        None
    }

    /// An `ArrowMsg`'s claimed uncompressed size (field 3) and its payload's length
    /// (field 5), walking its top-level fields.
    fn arrow_sizes(message: &[u8]) -> Option<(u64, u64)> {
        let (mut uncompressed, mut payload, mut at) = (0, 0, 0);
        while at < message.len() {
            let (key, next) = varint(message, at)?;
            at = next;
            match key & 7 {
                0 => {
                    let (value, next) = varint(message, at)?;
                    if key >> 3 == 3 {
                        uncompressed = value;
                    }
                    at = next;
                }
                1 => at = at.checked_add(8)?,
                2 => {
                    let (length, next) = varint(message, at)?;
                    if key >> 3 == 5 {
                        payload = length;
                    }
                    at = next.checked_add(usize::try_from(length).ok()?)?;
                }
                5 => at = at.checked_add(4)?,
                _ => return None,
            }
            if at > message.len() {
                return None;
            }
        }
        Some((uncompressed, payload))
    }

    /// The recording's bytes up to its end marker, once every message is seen to fit and
    /// what they decode to is seen to be within `budget`: no message may decode to more than
    /// a quarter of it (the decoder holds a message's bytes about three times over), nor all
    /// of them together to more than [`Budget::inflation_limit`] of the recording's size.
    pub(super) fn checked_stream(bytes: &[u8], budget: Budget) -> Result<&[u8], String> {
        if bytes.len() < STREAM_HEADER || &bytes[..4] != b"RRF2" {
            return Err("not a Rerun recording (no RRF2 header)".to_owned());
        }
        let total_limit = budget.inflation_limit(bytes.len() as u64);
        let mut decoded = 0u64;
        let mut at = STREAM_HEADER;
        while at < bytes.len() {
            let header = bytes
                .get(at..at + MESSAGE_HEADER)
                .ok_or("cut short in a message header")?;
            let kind = u64::from_le_bytes(header[..8].try_into().map_err(|_| "header")?);
            let length = u64::from_le_bytes(header[8..].try_into().map_err(|_| "header")?);
            at += MESSAGE_HEADER;
            let left = (bytes.len() - at) as u64;
            if length > left {
                return Err(format!(
                    "a message of {length} bytes at byte {at}, but {left} bytes are left"
                ));
            }
            let message = &bytes[at..at + length as usize];
            at += length as usize;
            if kind == END {
                return Ok(&bytes[..at]);
            }
            let mut decodes_to = length;
            if kind == ARROW_MSG {
                let (uncompressed, payload) =
                    arrow_sizes(message).ok_or("a malformed data message")?;
                if uncompressed > payload.saturating_mul(LZ4_MAX_RATIO) + 65_536 {
                    return Err(format!(
                        "a data message claims {uncompressed} bytes from {payload}"
                    ));
                }
                decodes_to = decodes_to.max(uncompressed);
            }
            let start = at - length as usize - MESSAGE_HEADER;
            if decodes_to > budget.bytes / 4 {
                return Err(budget
                    .exceeded(&format!(
                        "the message at byte {start} decodes to {}",
                        size_text(decodes_to)
                    ))
                    .message);
            }
            decoded = decoded.saturating_add(decodes_to);
            if decoded > total_limit {
                return Err(budget
                    .exceeded(&format!(
                        "its messages decode to more than {} (at byte {start})",
                        size_text(total_limit)
                    ))
                    .message);
            }
        }
        Ok(bytes)
    }

    /// The source parts logged under [`SOURCE_ENTITY`].
    pub(super) fn source_parts(stream: &[u8]) -> Result<Vec<(String, Vec<u8>)>, String> {
        let mut parts: Vec<(String, Vec<u8>)> = Vec::new();
        let messages = DecoderApp::decode_eager(stream).map_err(|e| e.to_string())?;
        for message in messages {
            let message = message.map_err(|e| e.to_string())?;
            let LogMsg::ArrowMsg(store_id, arrow_msg) = &message else {
                continue;
            };
            if !store_id.is_recording() {
                continue;
            }
            let chunk = Chunk::from_arrow_msg(arrow_msg).map_err(|e| e.to_string())?;
            if chunk.entity_path().to_string().trim_start_matches('/') != SOURCE_ENTITY {
                continue;
            }
            for name in PART_NAMES {
                let component = rerun::ComponentDescriptor::partial(name).component;
                for blob in chunk
                    .iter_component::<rerun::components::Blob>(component)
                    .flat_map(|batch| batch.to_vec())
                {
                    parts.retain(|(n, _)| n != name);
                    parts.push((name.to_owned(), blob.0.to_vec()));
                }
            }
        }
        Ok(parts)
    }
}

/// What the recording at `path` carries to be re-planned.
pub fn read_source(path: &Path) -> Result<RecordedSource, FileError> {
    read_source_bytes(path, &read_bytes(path, CLOUD_FILE_LIMIT)?)
}

#[cfg(feature = "record")]
fn read_source_bytes(path: &Path, bytes: &[u8]) -> Result<RecordedSource, FileError> {
    let fail = |message: String| FileError::new(path, message);
    let budget = crate::formats::budget::Budget::from_env().map_err(|e| e.in_file(path))?;
    let stream = decode::checked_stream(bytes, budget).map_err(fail)?;
    let parts = decode::source_parts(stream).map_err(fail)?;
    if parts.is_empty() {
        return Err(fail(format!(
            "no {SOURCE_ENTITY}: not recorded from a session by pushdrag 0.1 or later, so it \
             cannot be reopened"
        )));
    }
    RecordedSource::from_parts(|name| {
        parts
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, bytes)| bytes.as_slice())
    })
    .map_err(|e| fail(format!("{SOURCE_ENTITY}: {}", e.message)))
}

#[cfg(not(feature = "record"))]
fn read_source_bytes(path: &Path, _bytes: &[u8]) -> Result<RecordedSource, FileError> {
    Err(FileError::new(
        path,
        "reading a Rerun recording needs pushdrag built with the `record` feature",
    ))
}

/// The recording's frame, placed in the RoI frame as its input placed it.
pub fn recorded_frames(path: &Path) -> Result<FrameSource, FileError> {
    let recorded = read_source(path)?;
    Ok(FrameSource::Loaded(vec![super::source::place_frame(
        path,
        &recorded.frame,
    )?]))
}

/// The recording at `path` as the session it was recorded from, its frame the only one; its
/// labels folder named as home (not made). `plan NAME.rrd` plans this.
pub fn open_recorded_session(path: &Path) -> Result<Input, FileError> {
    let recorded = read_source(path)?;
    let folder = labels_folder(path);
    let session = Session::from_recording(
        path,
        &folder,
        &recorded.session_text,
        recorded.frame.frame_number,
    )?;
    let frame = super::source::place_frame(path, &recorded.frame)?;
    Ok(Input {
        session: Some(session),
        cloud_path: path.to_owned(),
        frames: Arc::new(FrameSource::Loaded(vec![frame])),
        default_frame: 0,
        notes: vec![format!(
            "reopened from a recording of {} (pushdrag {}, rerun {})",
            recorded.origin, recorded.pushdrag_version, recorded.rerun_version
        )],
        recorded: Some(Arc::new(recorded)),
    })
}

/// Opens a recording to re-tune and label: its labels folder (made now, when there is none)
/// as the session, on the frame the recording carries (read once). When the folder cannot be
/// made (a read-only place), the recording opens as it is and says labels cannot be kept.
pub fn open_recording(path: &Path) -> Result<Input, FileError> {
    let mut reopened = open_recorded_session(path)?;
    let folder = labels_folder(path);
    match keep_labels_folder(path, &folder, &reopened) {
        Ok(session) => {
            reopened.session = Some(session);
            reopened.notes.push(format!(
                "labels are kept in {}",
                folder.join(SESSION_FILE).display()
            ));
        }
        Err(error) => reopened.notes.push(format!(
            "labels cannot be kept beside the recording: {}",
            error.message
        )),
    }
    Ok(reopened)
}

/// The labels folder's session: `folder/session.toml` as it is (written by an earlier
/// opening, maybe labelled since: never replaced), else made now from the reopened session.
fn keep_labels_folder(
    recording: &Path,
    folder: &Path,
    reopened: &Input,
) -> Result<Session, FileError> {
    let file = folder.join(SESSION_FILE);
    if file.is_file() {
        let kept = Session::load(&file)?;
        let points_here = kept
            .cloud
            .as_ref()
            .is_some_and(|cloud| same_file(&cloud.path, recording));
        if !points_here {
            return Err(FileError::new(
                &file,
                format!("is not the labels of {}", recording.display()),
            ));
        }
        return Ok(kept);
    }
    let Some(session) = &reopened.session else {
        return Err(FileError::new(recording, "no session"));
    };
    std::fs::create_dir_all(folder)
        .map_err(|e| FileError::new(folder, format!("cannot make the folder: {e}")))?;
    let temporary = crate::formats::atomic::temporary_beside(&file);
    let written = std::fs::File::create(&temporary).and_then(|mut out| {
        use std::io::Write;
        out.write_all(session.to_toml_string().as_bytes())?;
        out.sync_all()
    });
    if let Err(error) = written {
        std::fs::remove_file(&temporary).ok();
        return Err(FileError::new(&file, format!("cannot write: {error}")));
    }
    // A link, not a rename: it fails rather than replace a file another opening made.
    let linked = std::fs::hard_link(&temporary, &file);
    std::fs::remove_file(&temporary).ok();
    match linked {
        Ok(()) => Session::load(&file),
        Err(error) if error.kind() == std::io::ErrorKind::AlreadyExists => Session::load(&file),
        Err(error) => Err(FileError::new(&file, format!("cannot write: {error}"))),
    }
}

fn same_file(a: &Path, b: &Path) -> bool {
    match (std::fs::canonicalize(a), std::fs::canonicalize(b)) {
        (Ok(a), Ok(b)) => a == b,
        _ => a == b,
    }
}

#[cfg(all(test, feature = "record"))]
mod tests {
    use super::decode;
    use crate::formats::budget::Budget;

    fn checked_stream(bytes: &[u8]) -> Result<&[u8], String> {
        decode::checked_stream(bytes, Budget::default())
    }

    fn stream(messages: &[(u64, Vec<u8>)]) -> Vec<u8> {
        let mut bytes = b"RRF2\0\0\x24\0\x01\x02\0\0".to_vec();
        for (kind, payload) in messages {
            bytes.extend_from_slice(&kind.to_le_bytes());
            bytes.extend_from_slice(&(payload.len() as u64).to_le_bytes());
            bytes.extend_from_slice(payload);
        }
        bytes
    }

    #[test]
    fn a_message_longer_than_the_file_or_a_huge_claimed_size_is_refused() {
        let mut cut = stream(&[(1, vec![0; 10])]);
        cut.truncate(cut.len() - 1);
        assert_eq!(
            checked_stream(&cut),
            Err("a message of 10 bytes at byte 28, but 9 bytes are left".to_owned())
        );
        // field 3 (uncompressed_size) = 2^40, field 5 (payload) of 2 bytes.
        let claim = vec![0x18, 0x80, 0x80, 0x80, 0x80, 0x80, 0x20, 0x2a, 2, 0, 0];
        assert_eq!(
            checked_stream(&stream(&[(2, claim)])),
            Err("a data message claims 1099511627776 bytes from 2".to_owned())
        );
        let fine = vec![0x18, 4, 0x2a, 2, 0, 0];
        let whole = stream(&[(2, fine), (0, vec![1, 2]), (2, vec![0xff])]);
        // Decoded up to the end marker; what follows it is not looked at.
        assert_eq!(
            checked_stream(&whole).map(<[u8]>::len),
            Ok(whole.len() - 17)
        );
        assert!(checked_stream(b"RRF0....").is_err());
    }

    /// A varint of `value`.
    fn varint(mut value: u64) -> Vec<u8> {
        let mut bytes = Vec::new();
        while value >= 0x80 {
            bytes.push((value as u8) | 0x80);
            value >>= 7;
        }
        bytes.push(value as u8);
        bytes
    }

    /// An LZ4 data message of `payload` bytes claiming to decode to `claim`.
    fn claiming(claim: u64, payload: usize) -> Vec<u8> {
        let mut message = vec![0x10, 2, 0x18];
        message.extend(varint(claim));
        message.extend([0x20, 1, 0x2a]);
        message.extend(varint(payload as u64));
        message.extend(vec![0; payload]);
        message
    }

    #[test]
    fn messages_decoding_past_the_budget_are_refused_before_any_is_decoded() {
        let budget = Budget { bytes: 64 << 20 };
        // One message of a quarter of the budget: fine; one more byte: refused.
        let quarter = stream(&[(2, claiming(16 << 20, 1 << 16))]);
        assert!(decode::checked_stream(&quarter, budget).is_ok());
        let past = stream(&[(2, claiming((16 << 20) + 1, 1 << 16))]);
        let refusal = decode::checked_stream(&past, budget).expect_err("refused");
        assert!(refusal.contains("budget of 64 MiB"), "{refusal}");
        // Eight of 12 MiB: each fine, together past 16 MiB and 32 times the recording.
        let many = vec![(2, claiming(12 << 20, 1 << 16)); 8];
        let refusal = decode::checked_stream(&stream(&many), budget).expect_err("refused");
        assert!(
            refusal.contains("its messages decode to more than")
                && refusal.contains("PUSHDRAG_BAG_BUDGET"),
            "{refusal}"
        );
    }
}
