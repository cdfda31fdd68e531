//! Positional reads: bytes at an offset of a file, without moving a cursor (so one open file
//! serves many readers), on Unix (`pread`) and Windows (`ReadFile` at an offset) alike.

use std::fs::File;
use std::io;

/// Fills `buffer` from byte `offset` of `file`; an end of file before it is full is
/// [`io::ErrorKind::UnexpectedEof`].
#[cfg(unix)]
pub fn read_exact_at(file: &File, buffer: &mut [u8], offset: u64) -> io::Result<()> {
    std::os::unix::fs::FileExt::read_exact_at(file, buffer, offset)
}

/// Fills `buffer` from byte `offset` of `file`; an end of file before it is full is
/// [`io::ErrorKind::UnexpectedEof`]. (`seek_read` moves the file's cursor, which no reader
/// here relies on, and may read less than asked: it is called until the buffer is full.)
#[cfg(windows)]
pub fn read_exact_at(file: &File, mut buffer: &mut [u8], mut offset: u64) -> io::Result<()> {
    use std::os::windows::fs::FileExt;
    while !buffer.is_empty() {
        match file.seek_read(buffer, offset) {
            Ok(0) => {
                return Err(io::Error::new(
                    io::ErrorKind::UnexpectedEof,
                    "failed to fill whole buffer",
                ));
            }
            Ok(read) => {
                let rest = buffer;
                buffer = &mut rest[read..];
                offset += read as u64;
            }
            Err(error) if error.kind() == io::ErrorKind::Interrupted => {}
            Err(error) => return Err(error),
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;

    #[test]
    fn reads_at_an_offset_and_refuses_a_read_past_the_end() {
        let scratch = crate::test_scratch::Scratch::new("positional");
        let path = scratch.join("bytes");
        std::fs::File::create(&path)
            .and_then(|mut file| file.write_all(b"0123456789"))
            .expect("written");
        let file = File::open(&path).expect("opened");
        let mut middle = [0u8; 4];
        read_exact_at(&file, &mut middle, 3).expect("read");
        assert_eq!(&middle, b"3456");
        let mut past_end = [0u8; 4];
        let error = read_exact_at(&file, &mut past_end, 8).expect_err("past the end");
        assert_eq!(error.kind(), io::ErrorKind::UnexpectedEof);
    }
}
