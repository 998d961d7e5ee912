//! The texts of the six values of a target's `robax` (`rax_1..rax_6`) or `extax`
//! (`eax_a..eax_f`), exactly as written or printed, kept in one buffer: one allocation per
//! target instead of one per number.

use std::fmt;
use std::ops::Index;

/// Six number texts, in axis order.
#[derive(Clone, Default, PartialEq, Eq, Hash)]
pub struct AxisTexts {
    /// The six texts, one after the other.
    buf: String,
    /// Where each text ends in `buf`.
    ends: [usize; 6],
    /// How many texts have been pushed (6 once complete).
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

    /// An empty set with room for `bytes` bytes of text.
    pub(crate) fn with_capacity(bytes: usize) -> AxisTexts {
        AxisTexts {
            buf: String::with_capacity(bytes),
            ends: [0; 6],
            len: 0,
        }
    }

    /// Appends the next text (ignored once six are there).
    pub(crate) fn push(&mut self, text: &str) {
        if self.len < 6 {
            self.buf.push_str(text);
            self.ends[self.len] = self.buf.len();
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
        let a = if k == 0 { 0 } else { self.ends[k - 1] };
        self.buf.get(a..self.ends[k])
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
        // The split matters, not only the bytes.
        assert_ne!(
            AxisTexts::from_strs(&["1", "23", "", "", "", ""]),
            AxisTexts::from_strs(&["12", "3", "", "", "", ""])
        );
    }
}
