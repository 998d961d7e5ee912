//! A line codec for a proxy: it yields each line as raw bytes with its ending (`\n` or
//! `\r\n`) kept, accepts any bytes (no UTF-8 requirement) and refuses a line longer than a
//! limit. The limit is part of the constructor because the input is untrusted: without
//! it one endless line would grow the buffer without bound.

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

/// Splits a byte stream into lines, endings kept.
#[derive(Clone, Debug)]
pub struct RawLineCodec {
    /// Longest line, bytes before the line feed (a carriage return counts).
    max_line_bytes: usize,
    /// Where to resume looking for `\n` in the buffer: bytes before it hold none.
    next_index: usize,
}

impl RawLineCodec {
    /// A codec refusing lines longer than `max_line_bytes` before the line feed.
    pub fn new(max_line_bytes: usize) -> RawLineCodec {
        RawLineCodec {
            max_line_bytes,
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
    type Item = Bytes;
    type Error = LineCodecError;

    fn decode(&mut self, buf: &mut BytesMut) -> Result<Option<Bytes>, LineCodecError> {
        // Never look further than one byte past the limit: a longer line is an error anyway.
        let end = buf.len().min(self.max_line_bytes.saturating_add(1));
        let start = self.next_index.min(end);
        match buf[start..end].iter().position(|b| *b == b'\n') {
            Some(offset) => {
                let lf = start + offset;
                self.next_index = 0;
                Ok(Some(buf.split_to(lf + 1).freeze()))
            }
            None if buf.len() > self.max_line_bytes => Err(self.too_long()),
            None => {
                self.next_index = end;
                Ok(None)
            }
        }
    }

    fn decode_eof(&mut self, buf: &mut BytesMut) -> Result<Option<Bytes>, LineCodecError> {
        match self.decode(buf)? {
            Some(line) => Ok(Some(line)),
            None if buf.is_empty() => Ok(None),
            None => {
                // The last line has no line feed: it is still a line.
                self.next_index = 0;
                Ok(Some(buf.split().freeze()))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lines(codec: &mut RawLineCodec, buf: &mut BytesMut) -> Vec<Vec<u8>> {
        let mut out = Vec::new();
        while let Some(l) = codec.decode(buf).unwrap() {
            out.push(l.to_vec());
        }
        out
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
        assert_eq!(c.decode_eof(&mut buf).unwrap().unwrap(), &b"rest"[..]);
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
        assert_eq!(c.decode(&mut buf).unwrap().unwrap(), &b"abcd\n"[..]);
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
}
