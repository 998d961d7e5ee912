//! The texts of the six values of a target's `robax` (`rax_1..rax_6`) or `extax`
//! (`eax_a..eax_f`), exactly as written or printed, kept in one buffer: one allocation per
//! target instead of one per number.

use std::fmt;
use std::ops::Index;

/// Six number texts, in axis order.
#[derive(Clone, Default)]
pub struct AxisTexts {
    /// The texts (and, when taken from a literal, the separators between them).
    buf: String,
    /// Where each text lies in `buf`.
    spans: [(usize, usize); 6],
    /// How many texts there are (6 once complete).
    len: usize,
}

impl AxisTexts {
    /// Six texts from anything that reads as strings.
    pub fn from_strs<S: AsRef<str>>(texts: &[S; 6]) -> AxisTexts {
        let mut t = AxisTexts::with_capacity(texts.iter().map(|s| s.as_ref().len()).sum());
        for s in texts {
            t.push(s.as_ref());
        }
        t
    }

    /// The six texts at `spans` (byte ranges) of `source`, copied in one piece; `None` if a
    /// span is not inside `source` at character boundaries.
    pub(crate) fn from_spans(source: &str, spans: [(usize, usize); 6]) -> Option<AxisTexts> {
        let first = spans.iter().map(|s| s.0).min()?;
        let last = spans.iter().map(|s| s.1).max()?;
        let buf = source.get(first..last)?.to_owned();
        let spans = spans.map(|(a, b)| (a - first, b.max(a) - first));
        let t = AxisTexts { buf, spans, len: 6 };
        (0..6)
            .all(|k| t.buf.get(t.spans[k].0..t.spans[k].1).is_some())
            .then_some(t)
    }

    /// An empty set with room for `bytes` bytes of text.
    pub(crate) fn with_capacity(bytes: usize) -> AxisTexts {
        AxisTexts {
            buf: String::with_capacity(bytes),
            spans: [(0, 0); 6],
            len: 0,
        }
    }

    /// Appends the next text (ignored once six are there).
    pub(crate) fn push(&mut self, text: &str) {
        if self.len < 6 {
            let a = self.buf.len();
            self.buf.push_str(text);
            self.spans[self.len] = (a, self.buf.len());
            self.len += 1;
        }
    }

    /// Appends the next text from bytes, replacing what is not UTF-8.
    pub(crate) fn push_bytes(&mut self, bytes: &[u8]) {
        match std::str::from_utf8(bytes) {
            Ok(t) => self.push(t),
            Err(_) => self.push(&String::from_utf8_lossy(bytes)),
        }
    }

    /// Text `k` (0-based), or `None` past the sixth.
    pub fn get(&self, k: usize) -> Option<&str> {
        if k >= self.len {
            return None;
        }
        let (a, b) = self.spans[k];
        self.buf.get(a..b)
    }

    /// The buffer that holds every text (and, when taken from a literal, the separators
    /// between them): escaping can be decided once for all six.
    pub fn buffer(&self) -> &str {
        &self.buf
    }

    /// The texts in axis order.
    pub fn iter(&self) -> impl Iterator<Item = &str> + '_ {
        (0..self.len).filter_map(move |k| self.get(k))
    }

    /// The texts as owned strings.
    pub fn to_vec(&self) -> Vec<String> {
        self.iter().map(str::to_owned).collect()
    }
}

impl Index<usize> for AxisTexts {
    type Output = str;

    /// Text `k`; the empty string past the sixth.
    fn index(&self, k: usize) -> &str {
        self.get(k).unwrap_or("")
    }
}

impl PartialEq for AxisTexts {
    fn eq(&self, other: &AxisTexts) -> bool {
        self.len == other.len && self.iter().eq(other.iter())
    }
}

impl Eq for AxisTexts {}

impl std::hash::Hash for AxisTexts {
    fn hash<H: std::hash::Hasher>(&self, h: &mut H) {
        for t in self.iter() {
            t.hash(h);
        }
    }
}

impl fmt::Debug for AxisTexts {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_list().entries(self.iter()).finish()
    }
}

impl<S: AsRef<str>> PartialEq<[S; 6]> for AxisTexts {
    fn eq(&self, other: &[S; 6]) -> bool {
        self.len == 6 && self.iter().zip(other).all(|(a, b)| a == b.as_ref())
    }
}

impl serde::Serialize for AxisTexts {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_seq(self.iter())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn six_texts_round_trip() {
        let t = AxisTexts::from_strs(&["10", "-20.5", "9E+09", "", "0", "1"]);
        assert_eq!(t.to_vec(), ["10", "-20.5", "9E+09", "", "0", "1"]);
        assert_eq!(&t[2], "9E+09");
        assert_eq!(&t[3], "");
        assert_eq!(&t[6], "");
        assert_eq!(t.get(6), None);
        assert_eq!(t, ["10", "-20.5", "9E+09", "", "0", "1"]);
        assert_ne!(t, ["10", "-20.5", "9E+09", "x", "0", "1"]);
        assert_eq!(
            format!("{t:?}"),
            r#"["10", "-20.5", "9E+09", "", "0", "1"]"#
        );
        assert_eq!(
            serde_json::to_string(&t).unwrap(),
            r#"["10","-20.5","9E+09","","0","1"]"#
        );
        // Texts cut from a literal equal the same texts pushed one by one.
        let source = "[[10,-20.5, 9E+09,,0,1]]";
        let cut = AxisTexts::from_spans(
            source,
            [(2, 4), (5, 10), (12, 17), (18, 18), (19, 20), (21, 22)],
        )
        .unwrap();
        assert_eq!(cut, t);
        assert_eq!(&cut[2], "9E+09");
        assert!(AxisTexts::from_spans(
            source,
            [(2, 4), (5, 10), (12, 17), (18, 18), (19, 20), (21, 99)]
        )
        .is_none());
        // The split matters, not only the bytes.
        assert_ne!(
            AxisTexts::from_strs(&["1", "23", "", "", "", ""]),
            AxisTexts::from_strs(&["12", "3", "", "", "", ""])
        );
    }
}
