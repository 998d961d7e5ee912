//! A line codec for a proxy: it yields the complete lines at the front of the buffer as
//! raw bytes, endings (`\n` or `\r\n`) kept and counted, accepts any bytes (no UTF-8
//! requirement) and refuses a line longer than a limit. The limit is part of the
//! constructor because the input is untrusted: without it one endless line would grow the
//! buffer without bound. Lines come in runs, not one by one, because the daemon feeds them
//! to one rewriter that does not care where a chunk ends; a run ends at the first line
//! that reaches a size bound, so that the daemon forwards in bounded pieces.

use bytes::{Bytes, BytesMut};
use tokio_util::codec::Decoder;

/// Why a line could not be decoded.
#[derive(Debug, thiserror::Error)]
pub enum LineCodecError {
    /// More than the allowed bytes arrived without a line feed.
    #[error("line longer than {max_line_bytes} bytes")]
    MaxLineLengthExceeded {
        /// The limit, bytes before the line feed.
        max_line_bytes: usize,
    },
    /// Reading failed.
    #[error(transparent)]
    Io(#[from] std::io::Error),
}

/// A run of whole lines, endings kept.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Lines {
    /// The lines' bytes; each ends with `\n`, but for a last line at the end of the stream.
    pub bytes: Bytes,
    /// How many lines `bytes` holds (at least one).
    pub count: u64,
}

/// Splits a byte stream into runs of lines, endings kept.
#[derive(Clone, Debug)]
pub struct RawLineCodec {
    /// Longest line, bytes before the line feed (a carriage return counts).
    max_line_bytes: usize,
    /// A run ends with the first line that brings it to this many bytes or more.
    max_run_bytes: usize,
    /// Where to resume looking for `\n` in the buffer: bytes before it hold none.
    next_index: usize,
}

impl RawLineCodec {
    /// A codec refusing lines longer than `max_line_bytes` before the line feed.
    pub fn new(max_line_bytes: usize) -> RawLineCodec {
        RawLineCodec::with_max_run(max_line_bytes, usize::MAX)
    }

    /// The same, each run ending with the first line that brings it to `max_run_bytes` or
    /// more (a run holds at least one line).
    pub fn with_max_run(max_line_bytes: usize, max_run_bytes: usize) -> RawLineCodec {
        RawLineCodec {
            max_line_bytes,
            max_run_bytes,
            next_index: 0,
        }
    }

    fn too_long(&self) -> LineCodecError {
        LineCodecError::MaxLineLengthExceeded {
            max_line_bytes: self.max_line_bytes,
        }
    }
}

impl Decoder for RawLineCodec {
    type Item = Lines;
    type Error = LineCodecError;

    /// Every complete line at the front of `buf`. A line over the limit is an error once
    /// the lines before it have been taken (so they are decoded first).
    fn decode(&mut self, buf: &mut BytesMut) -> Result<Option<Lines>, LineCodecError> {
        let mut start = 0usize;
        let mut count = 0u64;
        let mut from = self.next_index;
        loop {
            // Never look further than one byte past the limit: a longer line is an error.
            let end = buf
                .len()
                .min(start.saturating_add(self.max_line_bytes.saturating_add(1)));
            match memchr::memchr(b'\n', &buf[from.min(end)..end]) {
                Some(offset) => {
                    count += 1;
                    start = from.min(end) + offset + 1;
                    from = start;
                    if start >= self.max_run_bytes {
                        self.next_index = 0;
                        break;
                    }
                }
                None if buf.len() - start > self.max_line_bytes => {
                    if count == 0 {
                        return Err(self.too_long());
                    }
                    // The next call starts at the long line and refuses it.
                    self.next_index = 0;
                    break;
                }
                None => {
                    self.next_index = end - start;
                    break;
                }
            }
        }
        if count == 0 {
            return Ok(None);
        }
        Ok(Some(Lines {
            bytes: buf.split_to(start).freeze(),
            count,
        }))
    }

    fn decode_eof(&mut self, buf: &mut BytesMut) -> Result<Option<Lines>, LineCodecError> {
        match self.decode(buf)? {
            Some(lines) => Ok(Some(lines)),
            None if buf.is_empty() => Ok(None),
            None => {
                // The last line has no line feed: it is still a line.
                self.next_index = 0;
                Ok(Some(Lines {
                    bytes: buf.split().freeze(),
                    count: 1,
                }))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The lines of every run decoded, each run's count checked.
    fn lines(codec: &mut RawLineCodec, buf: &mut BytesMut) -> Vec<Vec<u8>> {
        let mut out = Vec::new();
        while let Some(run) = codec.decode(buf).unwrap() {
            split(&run, &mut out);
        }
        out
    }

    fn split(run: &Lines, out: &mut Vec<Vec<u8>>) {
        let before = out.len();
        out.extend(
            run.bytes
                .split_inclusive(|b| *b == b'\n')
                .map(<[u8]>::to_vec),
        );
        assert_eq!(out.len() - before, run.count as usize, "{run:?}");
    }

    #[test]
    fn partial_input_waits_for_the_line_feed_and_keeps_endings() {
        let mut c = RawLineCodec::new(64);
        let mut buf = BytesMut::from(&b"MoveAbsJ j1,"[..]);
        assert!(c.decode(&mut buf).unwrap().is_none());
        buf.extend_from_slice(b" v100, fine, tool0;\r\n  ! done\nrest");
        assert_eq!(
            lines(&mut c, &mut buf),
            vec![
                b"MoveAbsJ j1, v100, fine, tool0;\r\n".to_vec(),
                b"  ! done\n".to_vec()
            ]
        );
        assert_eq!(&buf[..], b"rest");
        assert_eq!(c.decode_eof(&mut buf).unwrap().unwrap().bytes, &b"rest"[..]);
        assert!(c.decode_eof(&mut buf).unwrap().is_none());
    }

    #[test]
    fn any_bytes_pass_including_invalid_utf8_and_a_lone_cr() {
        let mut c = RawLineCodec::new(64);
        let mut buf = BytesMut::from(&b"! \xff\xfe caf\xc3\xa9\rstill\n"[..]);
        assert_eq!(
            lines(&mut c, &mut buf),
            vec![b"! \xff\xfe caf\xc3\xa9\rstill\n".to_vec()]
        );
    }

    #[test]
    fn byte_by_byte_input_gives_the_same_lines() {
        let text = b"a\r\nbb\n\nccc\r\n";
        let mut c = RawLineCodec::new(8);
        let mut buf = BytesMut::new();
        let mut got = Vec::new();
        for b in text {
            buf.extend_from_slice(&[*b]);
            got.extend(lines(&mut c, &mut buf));
        }
        assert_eq!(
            got,
            vec![
                b"a\r\n".to_vec(),
                b"bb\n".to_vec(),
                b"\n".to_vec(),
                b"ccc\r\n".to_vec()
            ]
        );
    }

    #[test]
    fn the_limit_is_exact() {
        let mut c = RawLineCodec::new(4);
        let mut buf = BytesMut::from(&b"abcd\n"[..]);
        assert_eq!(c.decode(&mut buf).unwrap().unwrap().bytes, &b"abcd\n"[..]);
        let mut buf = BytesMut::from(&b"abcd"[..]);
        assert!(c.decode(&mut buf).unwrap().is_none());
        buf.extend_from_slice(b"e");
        assert!(matches!(
            c.decode(&mut buf),
            Err(LineCodecError::MaxLineLengthExceeded { max_line_bytes: 4 })
        ));
        let mut c = RawLineCodec::new(4);
        let mut buf = BytesMut::from(&b"abcde\nx\n"[..]);
        assert!(
            c.decode(&mut buf).is_err(),
            "a complete but long line is refused"
        );
        let mut c = RawLineCodec::new(4);
        let mut buf = BytesMut::from(&b"abcdefgh"[..]);
        assert!(
            c.decode_eof(&mut buf).is_err(),
            "a long unterminated tail is refused"
        );
    }

    #[test]
    fn the_lines_before_a_long_one_come_first_then_the_error() {
        let mut c = RawLineCodec::new(4);
        let mut buf = BytesMut::from(&b"ab\r\nc\n\nabcdefg\nz\n"[..]);
        let run = c.decode(&mut buf).unwrap().unwrap();
        assert_eq!((&run.bytes[..], run.count), (&b"ab\r\nc\n\n"[..], 3));
        assert!(matches!(
            c.decode(&mut buf),
            Err(LineCodecError::MaxLineLengthExceeded { max_line_bytes: 4 })
        ));
        // An unterminated long tail after whole lines: the same, and at the end of stream.
        let mut c = RawLineCodec::new(4);
        let mut buf = BytesMut::from(&b"ab\nabcdef"[..]);
        assert_eq!(c.decode_eof(&mut buf).unwrap().unwrap().count, 1);
        assert!(c.decode_eof(&mut buf).is_err());
    }

    #[test]
    fn a_run_ends_at_the_line_that_reaches_its_bound() {
        let mut c = RawLineCodec::with_max_run(64, 6);
        let mut buf = BytesMut::from(&b"ab\ncd\nef\ngh\nlong line\nx"[..]);
        let mut runs = Vec::new();
        while let Some(run) = c.decode(&mut buf).unwrap() {
            runs.push((run.bytes.to_vec(), run.count));
        }
        assert_eq!(
            runs,
            vec![
                (b"ab\ncd\n".to_vec(), 2),
                (b"ef\ngh\n".to_vec(), 2),
                (b"long line\n".to_vec(), 1)
            ]
        );
        assert_eq!(&buf[..], b"x");
    }

    #[test]
    fn runs_split_anywhere_give_the_same_lines() {
        let text: &[u8] = b"MODULE m\r\n  a := 1;\n\n  ! x\r\n  MoveAbsJ j, v, z, t;\nENDMODULE";
        let mut want = Vec::new();
        split(
            &Lines {
                bytes: Bytes::from_static(text),
                count: 6,
            },
            &mut want,
        );
        for a in 0..text.len() {
            for b in a..text.len() {
                let mut c = RawLineCodec::with_max_run(24, 1 + (a + b) % 30);
                let mut buf = BytesMut::new();
                let mut got = Vec::new();
                for piece in [&text[..a], &text[a..b], &text[b..]] {
                    buf.extend_from_slice(piece);
                    got.extend(lines(&mut c, &mut buf));
                }
                if let Some(run) = c.decode_eof(&mut buf).unwrap() {
                    split(&run, &mut got);
                }
                assert_eq!(got, want, "split at {a} and {b}");
            }
        }
    }
}
