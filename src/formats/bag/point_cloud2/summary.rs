//! Counting and bounding a PointCloud2 message's points without decoding them into a cloud
//! (what `info` needs of every frame): from its bytes in memory, or read piece by piece from
//! a file, so that each piece is counted while it is still in the core's cache.

use super::{DataSpan, Head, Layout};
use crate::formats::bag::serialization::MessageError;
use crate::formats::bag::xyz_bounds::XyzBounds;

/// What a PointCloud2 message holds, counted without keeping its points.
#[derive(Clone, Debug, PartialEq)]
pub struct CloudSummary {
    pub width: u32,
    pub height: u32,
    pub fields: Vec<String>,
    pub points: usize,
    /// Points whose x, y and z are all finite.
    pub finite: usize,
    /// `(min, max)` over the finite points.
    pub bounds: Option<([f32; 3], [f32; 3])>,
    pub colour: bool,
    pub frame_id: String,
    pub stamp_ns: u64,
}

impl Head {
    /// Counts `rows` rows of `row_step` bytes from the start of `data` (the last one's
    /// padding may be missing), `x y z` at `x_at` of each point.
    fn add_rows(&self, counted: &mut XyzBounds, data: &[u8], rows: usize, x_at: usize) {
        for row in 0..rows {
            let start = row * self.row_step;
            counted.add_row(
                &data[start..start + self.row_bytes()],
                self.point_step,
                x_at,
            );
        }
    }

    fn summary(self, counted: XyzBounds) -> CloudSummary {
        CloudSummary {
            width: self.width,
            height: self.height,
            fields: self.field_names(),
            points: self.points(),
            finite: counted.finite,
            bounds: counted.bounds(),
            colour: self.colour.is_some(),
            frame_id: self.frame_id,
            stamp_ns: self.stamp,
        }
    }
}

/// Counts and bounds a PointCloud2 message's points in one pass over its bytes.
pub fn summarize_point_cloud2(data: &[u8], cdr: bool) -> Result<CloudSummary, MessageError> {
    let layout = Layout::parse(data, cdr)?;
    let head = &layout.head;
    let mut counted = XyzBounds::default();
    match head.xyz_at() {
        Some(x_at) => head.add_rows(&mut counted, layout.data, head.height as usize, x_at),
        // Any other layout, point by point.
        None => layout.visit(false, |position, _| counted.add(position)),
    }
    Ok(layout.head.summary(counted))
}

/// The most bytes read at once: well inside a core's L2 cache, and few enough reads that
/// their cost does not count (a D435 frame of 6.5 MB is 25 reads).
const PIECE_BYTES: usize = 256 * 1024;

/// The first bytes read of a message, to find its layout: enough for any header and field
/// list a camera driver writes.
const HEAD_BYTES: usize = 64 * 1024;

/// [`summarize_point_cloud2`] of a message of `message_length` bytes read piece by piece by
/// `read(at, bytes)`, which fills `bytes` from the message's byte `at`; `buffer` holds one
/// piece. `Ok(None)` when the message is not for this reader (a layout its first bytes do not
/// hold, or whose `x y z` are not three consecutive little-endian floats): the caller reads
/// it whole and summarizes that, which also names what is wrong with a bad message.
pub fn summarize_point_cloud2_read<E>(
    message_length: usize,
    cdr: bool,
    buffer: &mut Vec<u8>,
    read: impl FnMut(usize, &mut [u8]) -> Result<(), E>,
) -> Result<Option<CloudSummary>, E> {
    summarize_in_pieces(message_length, cdr, buffer, read, HEAD_BYTES, PIECE_BYTES)
}

/// [`summarize_point_cloud2_read`] with the sizes of its reads given (small in the tests, so
/// that pieces end inside rows and points).
fn summarize_in_pieces<E>(
    message_length: usize,
    cdr: bool,
    buffer: &mut Vec<u8>,
    mut read: impl FnMut(usize, &mut [u8]) -> Result<(), E>,
    head_bytes: usize,
    piece_bytes: usize,
) -> Result<Option<CloudSummary>, E> {
    buffer.resize(message_length.min(head_bytes), 0);
    read(0, buffer)?;
    let Ok((head, data)) = Head::parse(buffer, message_length, cdr) else {
        return Ok(None);
    };
    let Some(x_at) = head.xyz_at() else {
        return Ok(None);
    };
    let mut counted = XyzBounds::default();
    for piece in pieces(&head, data, piece_bytes) {
        buffer.resize(piece.length, 0);
        read(piece.at, buffer)?;
        match piece.rows {
            None => counted.add_row(buffer, head.point_step, x_at),
            Some(rows) => head.add_rows(&mut counted, buffer, rows, x_at),
        }
    }
    Ok(Some(head.summary(counted)))
}

/// Bytes of a message to read and count at once.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Piece {
    /// The first byte, from the message's start.
    at: usize,
    length: usize,
    /// Whole rows of `row_step` (the last without its padding), or, when `None`, whole points
    /// of rows that follow one another without padding.
    rows: Option<usize>,
}

/// The pieces that cover the rows of `data`: runs of whole points when the rows have no
/// padding between them, else whole rows (one at least, however long).
fn pieces(head: &Head, data: DataSpan, piece_bytes: usize) -> Vec<Piece> {
    let needed = head.needed();
    if needed == 0 {
        return Vec::new();
    }
    if head.row_step == head.row_bytes() || head.height == 1 {
        // `needed` is whole points: height x width x point_step.
        let most = (piece_bytes / head.point_step).max(1) * head.point_step;
        (0..needed)
            .step_by(most)
            .map(|offset| Piece {
                at: data.start + offset,
                length: most.min(needed - offset),
                rows: None,
            })
            .collect()
    } else {
        let height = head.height as usize;
        let most_rows = (piece_bytes / head.row_step).max(1);
        (0..height)
            .step_by(most_rows)
            .map(|first_row| {
                let rows = most_rows.min(height - first_row);
                Piece {
                    at: data.start + first_row * head.row_step,
                    length: (rows - 1) * head.row_step + head.row_bytes(),
                    rows: Some(rows),
                }
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::formats::bag::serialization::CdrWriter;
    use proptest::prelude::*;

    /// A PointCloud2 of `width` x `height` points of `point_step` bytes, `x y z` floats at
    /// `x_at`, each row padded by `padding` bytes, in CDR when `cdr`.
    fn message(
        points: &[[f32; 3]],
        width: u32,
        point_step: u32,
        x_at: u32,
        padding: u32,
        cdr: bool,
    ) -> Vec<u8> {
        let height = points.len() as u32 / width.max(1);
        let mut out = CdrWriter::of(cdr);
        out.header(7_000_000_123, "camera_depth_optical_frame");
        out.u32(height);
        out.u32(width);
        out.u32(3);
        for (axis, name) in ["x", "y", "z"].into_iter().enumerate() {
            out.string(name);
            out.u32(x_at + 4 * axis as u32);
            out.u8(7);
            out.u32(1);
        }
        out.u8(0);
        out.u32(point_step);
        let row_step = width * point_step + padding;
        out.u32(row_step);
        let mut data = Vec::new();
        for row in points.chunks(width.max(1) as usize).take(height as usize) {
            for position in row {
                let mut point = vec![0xA5u8; point_step as usize];
                for (axis, value) in position.iter().enumerate() {
                    let at = (x_at as usize) + 4 * axis;
                    point[at..at + 4].copy_from_slice(&value.to_le_bytes());
                }
                data.extend(point);
            }
            data.extend(std::iter::repeat_n(0x5Au8, padding as usize));
        }
        out.byte_sequence(&data);
        out.u8(0);
        out.bytes
    }

    fn coordinate() -> impl Strategy<Value = f32> {
        prop_oneof![
            8 => -5.0f32..5.0,
            1 => Just(-0.0),
            1 => Just(f32::NAN),
            1 => Just(f32::INFINITY),
        ]
    }

    /// A read outside the message.
    #[derive(Debug, PartialEq, thiserror::Error)]
    #[error("bytes {start}..{end} are outside the message")]
    struct OutsideMessage {
        start: usize,
        end: usize,
    }

    /// Reads `message` as a file would be read, refusing any read outside it.
    fn read_from(
        message: &[u8],
    ) -> impl FnMut(usize, &mut [u8]) -> Result<(), OutsideMessage> + '_ {
        |at, bytes| {
            let end = at + bytes.len();
            let source = message
                .get(at..end)
                .ok_or(OutsideMessage { start: at, end })?;
            bytes.copy_from_slice(source);
            Ok(())
        }
    }

    proptest! {
        /// Any layout with consecutive `x y z`, any row padding, reads of any size: what
        /// counting the whole message gives.
        #[test]
        fn pieces_count_as_the_whole_message(
            points in proptest::collection::vec([coordinate(), coordinate(), coordinate()], 0..60),
            width in 1u32..9,
            (point_step, x_at) in prop_oneof![
                Just((12u32, 0u32)), Just((16, 0)), Just((32, 0)), Just((20, 4)), Just((16, 4)),
            ],
            padding in prop_oneof![Just(0u32), Just(4), Just(7)],
            cdr in any::<bool>(),
            piece_bytes in 1usize..300,
        ) {
            let message = message(&points, width, point_step, x_at, padding, cdr);
            let whole = summarize_point_cloud2(&message, cdr).expect("a whole message");
            let mut buffer = Vec::new();
            let read = summarize_in_pieces(
                message.len(), cdr, &mut buffer, read_from(&message), 4096, piece_bytes,
            );
            prop_assert_eq!(read, Ok(Some(whole)));
        }

        /// A message cut anywhere, or first bytes too few for its layout: declined, for the
        /// caller's reader of whole messages to refuse it by name.
        #[test]
        fn a_cut_message_is_left_to_the_whole_reader(
            cut in 0usize..400,
            head_bytes in 1usize..200,
        ) {
            let points = vec![[1.0f32, 2.0, 3.0]; 16];
            let message = message(&points, 4, 16, 0, 4, true);
            let cut = cut.min(message.len() - 1);
            let mut buffer = Vec::new();
            let read = summarize_in_pieces(
                cut, true, &mut buffer, read_from(&message[..cut]), head_bytes, 64,
            );
            prop_assert_eq!(read, Ok(None));
            prop_assert!(summarize_point_cloud2(&message[..cut], true).is_err());
        }
    }

    #[test]
    fn a_read_error_is_passed_on() {
        let message = message(&[[1.0, 2.0, 3.0]; 8], 4, 16, 0, 0, true);
        let mut reads = 0;
        let read = summarize_in_pieces(
            message.len(),
            true,
            &mut Vec::new(),
            |at, bytes: &mut [u8]| {
                reads += 1;
                if at == 0 {
                    bytes.copy_from_slice(&message[..bytes.len()]);
                    Ok(())
                } else {
                    Err("the disk went away")
                }
            },
            4096,
            32,
        );
        assert_eq!(read, Err("the disk went away"));
        assert_eq!(reads, 2, "the head, then the first piece");
    }
}
