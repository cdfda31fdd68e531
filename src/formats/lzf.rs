//! LZF, the compression of PCD's `binary_compressed` data (liblzf's format).

/// A compressed block that does not decode to the expected size.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum LzfError {
    #[error("LZF data ends inside a literal run at byte {0}")]
    TruncatedLiteral(usize),
    #[error("LZF data ends inside a back reference at byte {0}")]
    TruncatedReference(usize),
    #[error("LZF back reference at byte {0} points before the start of the output")]
    BadReference(usize),
    #[error("LZF data decodes to more than the declared {0} bytes")]
    TooLong(usize),
    #[error("LZF data decodes to {actual} bytes, not the declared {expected}")]
    WrongLength { expected: usize, actual: usize },
}

/// Decompresses `input` into exactly `expected_len` bytes (the caller bounds `expected_len`).
pub fn decompress(input: &[u8], expected_len: usize) -> Result<Vec<u8>, LzfError> {
    let mut output = Vec::with_capacity(expected_len);
    let mut position = 0;
    while position < input.len() {
        let control = usize::from(input[position]);
        position += 1;
        if control < 32 {
            let length = control + 1;
            let literal = input
                .get(position..position + length)
                .ok_or(LzfError::TruncatedLiteral(position))?;
            if output.len() + length > expected_len {
                return Err(LzfError::TooLong(expected_len));
            }
            output.extend_from_slice(literal);
            position += length;
        } else {
            let mut length = control >> 5;
            if length == 7 {
                length += usize::from(
                    *input
                        .get(position)
                        .ok_or(LzfError::TruncatedReference(position))?,
                );
                position += 1;
            }
            length += 2;
            let low = usize::from(
                *input
                    .get(position)
                    .ok_or(LzfError::TruncatedReference(position))?,
            );
            position += 1;
            let distance = ((control & 0x1f) << 8) + low + 1;
            let start = output
                .len()
                .checked_sub(distance)
                .ok_or(LzfError::BadReference(position))?;
            if output.len() + length > expected_len {
                return Err(LzfError::TooLong(expected_len));
            }
            if distance >= length {
                output.extend_from_within(start..start + length);
            } else {
                for index in start..start + length {
                    let byte = output[index];
                    output.push(byte);
                }
            }
        }
    }
    if output.len() != expected_len {
        return Err(LzfError::WrongLength {
            expected: expected_len,
            actual: output.len(),
        });
    }
    Ok(output)
}

const HASH_BITS: u32 = 14;
const MAX_DISTANCE: usize = 1 << 13;
const MAX_MATCH: usize = 264;
const MAX_LITERAL: usize = 32;

/// Compresses `input` in liblzf's format (greedy matching with a 16k-entry hash table).
pub fn compress(input: &[u8]) -> Vec<u8> {
    let mut output = Vec::with_capacity(input.len() / 2 + 16);
    let mut table = vec![usize::MAX; 1 << HASH_BITS];
    let mut literal_start = 0;
    let mut position = 0;
    let flush_literals = |output: &mut Vec<u8>, literals: &[u8]| {
        for run in literals.chunks(MAX_LITERAL) {
            output.push((run.len() - 1) as u8);
            output.extend_from_slice(run);
        }
    };
    while position + 2 < input.len() {
        let key = u32::from(input[position]) << 16
            | u32::from(input[position + 1]) << 8
            | u32::from(input[position + 2]);
        let slot = (key.wrapping_mul(2_654_435_761) >> (32 - HASH_BITS)) as usize;
        let candidate = table[slot];
        table[slot] = position;
        let matches = candidate != usize::MAX
            && position - candidate <= MAX_DISTANCE
            && input[candidate..candidate + 3] == input[position..position + 3];
        if !matches {
            position += 1;
            continue;
        }
        let limit = MAX_MATCH.min(input.len() - position);
        let mut length = 3;
        while length < limit && input[candidate + length] == input[position + length] {
            length += 1;
        }
        flush_literals(&mut output, &input[literal_start..position]);
        let distance = position - candidate - 1;
        let encoded_length = length - 2;
        if encoded_length < 7 {
            output.push(((encoded_length << 5) | (distance >> 8)) as u8);
        } else {
            output.push(((7 << 5) | (distance >> 8)) as u8);
            output.push((encoded_length - 7) as u8);
        }
        output.push((distance & 0xff) as u8);
        position += length;
        literal_start = position;
    }
    flush_literals(&mut output, &input[literal_start..]);
    output
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips_repetitive_and_random_data() {
        let mut state = 12345u32;
        let random: Vec<u8> = (0..5000)
            .map(|_| {
                state = state.wrapping_mul(1_103_515_245).wrapping_add(12345);
                (state >> 16) as u8
            })
            .collect();
        let repetitive: Vec<u8> = (0..20_000).map(|i| (i % 7) as u8).collect();
        let zeros = vec![0u8; 10_000];
        for data in [random, repetitive, zeros, Vec::new(), vec![1, 2]] {
            let packed = compress(&data);
            assert_eq!(decompress(&packed, data.len()), Ok(data.clone()));
        }
        assert!(compress(&vec![0u8; 10_000]).len() < 200, "runs compress");
    }

    #[test]
    fn rejects_damaged_data() {
        let packed = compress(b"abcabcabcabcabcabc");
        assert!(decompress(&packed, 17).is_err(), "wrong length");
        assert!(
            decompress(&packed[..packed.len() - 1], 18).is_err(),
            "truncated"
        );
        assert!(matches!(
            decompress(&[0x20, 0x00], 4),
            Err(LzfError::BadReference(_))
        ));
        assert!(matches!(
            decompress(&[5, 1], 6),
            Err(LzfError::TruncatedLiteral(_))
        ));
    }
}
