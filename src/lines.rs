//! Line numbers of CSV records, from byte offsets.

/// Line numbers from byte offsets. The csv crate's own line count lags by one after a CRLF
/// line end (the `\n` of `\r\n` is counted only once the next record has begun), so a
/// file with Windows line ends would be reported one line early.
pub struct LineIndex<'a> {
    bytes: &'a [u8],
    /// Byte offset where each line starts.
    starts: Vec<u64>,
}

impl<'a> LineIndex<'a> {
    /// The line starts of `bytes`.
    pub fn new(bytes: &'a [u8]) -> LineIndex<'a> {
        let mut starts = vec![0u64];
        for (i, b) in bytes.iter().enumerate() {
            let ends_line = *b == b'\n' || (*b == b'\r' && bytes.get(i + 1) != Some(&b'\n'));
            if ends_line {
                starts.push(i as u64 + 1);
            }
        }
        LineIndex { bytes, starts }
    }

    /// The 1-based line of the first character at or after `byte` that is not a line end.
    pub fn line_of(&self, mut byte: u64) -> u64 {
        while let Some(b'\r' | b'\n') = usize::try_from(byte).ok().and_then(|i| self.bytes.get(i)) {
            byte += 1;
        }
        self.starts.partition_point(|s| *s <= byte) as u64
    }
}
