//! The fast path for the commonest statements an OLP system writes, in plain ASCII text
//! without comments or strings, read straight from the bytes instead of through tokens:
//! `MoveAbsJ [[…],[…]] …;` with an inline literal, `MoveAbsJ name, …;`, and a `CONST` or
//! `VAR` jointtarget declaration with a literal value.
//!
//! It accepts only what the token path accepts the same way (the same number grammar,
//! signs, white space and spans), and returns `None` for anything else, including every
//! statement the token path would reject: those go through the token path, which gives
//! the error. `tests/rapid_props.rs` checks that both paths agree on random chunkings
//! (a statement split across chunks takes the token path).

use super::jointtarget::{JointLiteral, NumLit};
use super::lexer::{is_blank, number_at};
use super::number::{fast_prefix, parse_number, plain_decimal};

/// Where a statement read by the fast path ends: the bytes after its keyword.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Extent {
    /// Bytes after the keyword through the `;`.
    pub len: usize,
    /// Line feeds in those bytes.
    pub newlines: u64,
    /// Offset of the last line feed in those bytes, if any.
    pub last_newline: Option<usize>,
}

/// The target of a `MoveAbsJ` read by the fast path.
// Lives on the stack for one statement; boxing the literal would allocate once per target.
#[allow(clippy::large_enum_variant)]
#[derive(Debug)]
pub(crate) enum FastTarget {
    /// An inline literal.
    Literal(JointLiteral),
    /// A plain name (no array element, record component or function call).
    Name {
        /// Its offsets in the bytes after the keyword.
        span: (usize, usize),
        /// Its 1-based line.
        line: u64,
    },
}

/// A `MoveAbsJ` statement read from the bytes after its keyword.
#[derive(Debug)]
pub(crate) struct FastMove {
    /// The target.
    pub target: FastTarget,
    /// Where the statement ends.
    pub extent: Extent,
}

/// Reads `bytes` (which follow a `MoveAbsJ` keyword ending at absolute offset `origin`, at
/// `line` and `col`) through the statement's `;`, if its target is a literal or a name in
/// plain text. The statement is scanned once, whichever the target is.
pub(crate) fn moveabsj(bytes: &[u8], origin: u64, line: u64, col: u64) -> Option<FastMove> {
    let (mut r, extent) = Reader::statement(bytes)?;
    let first = r.text.iter().position(|&c| !is_blank(c))?;
    let target = if r.text[first] == b'[' {
        FastTarget::Literal(r.literal(origin, line, col)?)
    } else {
        let span = r.name()?;
        r.blanks();
        FastTarget::Name {
            span,
            line: line + crate::lines::count_line_feeds(&r.text[..span.0]),
        }
    };
    // The first argument ends here, at depth 0.
    if !matches!(r.peek(), Some(b',' | b'\\' | b';')) {
        return None;
    }
    Some(FastMove { target, extent })
}

/// `name := [[…],[…]];` after the `jointtarget` keyword of a declaration.
#[derive(Debug)]
pub(crate) struct FastDecl {
    /// The declared name, offsets in the bytes after the keyword.
    pub name: (usize, usize),
    /// Its value.
    pub lit: JointLiteral,
    /// Where the statement ends.
    pub extent: Extent,
}

/// Reads `bytes` (which follow the `jointtarget` keyword of a declaration, ending at
/// absolute offset `origin`, at `line` and `col`) through the `;`, if they are a name,
/// `:=` and a literal value in plain text (no array, no other value).
pub(crate) fn declaration(bytes: &[u8], origin: u64, line: u64, col: u64) -> Option<FastDecl> {
    let (mut r, extent) = Reader::statement(bytes)?;
    let name = r.name()?;
    r.blanks();
    r.expect(b':')?;
    r.expect(b'=')?;
    let lit = r.literal(origin, line, col)?;
    if r.peek() != Some(b';') {
        return None;
    }
    Some(FastDecl { name, lit, extent })
}

/// One pass through the statement's `;`: the length, the line feeds and the offset of the
/// last one. `None` if there is no `;` or the text before it is not plain: comments and
/// strings (which could hide or hold a `;`) and non-ASCII text (whose columns count
/// characters) are the token path's.
fn plain_statement(bytes: &[u8]) -> Option<Extent> {
    let mut newlines = 0;
    let mut last_newline = None;
    // One byte at offset `at`: `Some` ends the scan, with the extent at the `;`.
    let mut byte = |b: u8, at: usize| match b {
        b';' => Some(Some(Extent::new(at, newlines, last_newline))),
        b'\n' => {
            newlines += 1;
            last_newline = Some(at);
            None
        }
        b'!' | b'"' | 0x80.. => Some(None),
        _ => None,
    };
    // Eight bytes at a time while none of them matters; byte by byte where one does.
    let words = bytes.chunks_exact(8);
    let rest = words.remainder();
    let mut at = 0;
    for word in words {
        let w = u64::from_le_bytes([
            word[0], word[1], word[2], word[3], word[4], word[5], word[6], word[7],
        ]);
        if matters(w) {
            for (k, &b) in word.iter().enumerate() {
                if let Some(end) = byte(b, at + k) {
                    return end;
                }
            }
        }
        at += 8;
    }
    for (k, &b) in rest.iter().enumerate() {
        if let Some(end) = byte(b, at + k) {
            return end;
        }
    }
    None
}

impl Extent {
    /// The extent of a statement whose `;` is at `semi`.
    fn new(semi: usize, newlines: u64, last_newline: Option<usize>) -> Extent {
        Extent {
            len: semi + 1,
            newlines,
            last_newline,
        }
    }
}

/// Whether any of the eight bytes of `w` is `;`, a line feed, `!`, `"` or not ASCII.
fn matters(w: u64) -> bool {
    const ONES: u64 = 0x0101_0101_0101_0101;
    const HIGHS: u64 = 0x8080_8080_8080_8080;
    // Nonzero exactly when some byte of `w` equals `b` (the classic zero-byte test).
    let has = |b: u8| {
        let v = w ^ (ONES * u64::from(b));
        v.wrapping_sub(ONES) & !v & HIGHS
    };
    (w & HIGHS) | has(b';') | has(b'\n') | has(b'!') | has(b'"') != 0
}

/// A position in the statement's bytes.
struct Reader<'a> {
    text: &'a [u8],
    at: usize,
}

impl Reader<'_> {
    /// A reader at the start of the plain statement that `bytes` begin with, and its extent.
    fn statement(bytes: &[u8]) -> Option<(Reader<'_>, Extent)> {
        let extent = plain_statement(bytes)?;
        Some((
            Reader {
                text: &bytes[..extent.len],
                at: 0,
            },
            extent,
        ))
    }

    /// Blanks, then `[[six],[six]]` and the blanks after it. The literal's line and column
    /// count from `line` and `col` at the start of the text.
    fn literal(&mut self, origin: u64, line: u64, col: u64) -> Option<JointLiteral> {
        self.blanks();
        let open = self.at;
        self.expect(b'[')?;
        self.blanks();
        self.expect(b'[')?;
        let rax = self.six(origin)?;
        self.blanks();
        self.expect(b',')?;
        self.blanks();
        self.expect(b'[')?;
        let eax = self.six(origin)?;
        self.blanks();
        self.expect(b']')?;
        self.blanks();
        let before = &self.text[..open];
        let (line, col) = match before.iter().rposition(|&c| c == b'\n') {
            Some(last) => (
                line + crate::lines::count_line_feeds(before),
                (open - last) as u64,
            ),
            None => (line, col + open as u64),
        };
        Some(JointLiteral {
            line,
            col,
            rax,
            eax,
        })
    }

    /// Blanks, at least one (the keyword before ended at a byte that is not a name's), then
    /// a name as the lexer reads one: its offsets.
    fn name(&mut self) -> Option<(usize, usize)> {
        self.blanks();
        let start = self.at;
        if start == 0
            || !self
                .peek()
                .is_some_and(|c| c.is_ascii_alphabetic() || c == b'_')
        {
            return None;
        }
        while self
            .peek()
            .is_some_and(|c| c.is_ascii_alphanumeric() || c == b'_')
        {
            self.at += 1;
        }
        Some((start, self.at))
    }

    fn peek(&self) -> Option<u8> {
        self.text.get(self.at).copied()
    }

    /// Skips the lexer's white space.
    fn blanks(&mut self) {
        while self.peek().is_some_and(is_blank) {
            self.at += 1;
        }
    }

    fn expect(&mut self, b: u8) -> Option<()> {
        (self.peek() == Some(b)).then(|| self.at += 1)
    }

    /// Six comma-separated signed numbers and the closing `]`.
    fn six(&mut self, origin: u64) -> Option<[NumLit; 6]> {
        match self.unused_axes(origin) {
            Some(unused) => Some(unused),
            None => self.six_numbers(origin),
        }
    }

    /// [`Reader::six`], number by number.
    fn six_numbers(&mut self, origin: u64) -> Option<[NumLit; 6]> {
        let mut out = [NumLit::default(); 6];
        for (k, slot) in out.iter_mut().enumerate() {
            self.blanks();
            if k > 0 {
                self.expect(b',')?;
                self.blanks();
            }
            *slot = match self.plain(origin) {
                Some(n) => n,
                None => self.signed(origin)?,
            };
        }
        self.blanks();
        self.expect(b']')?;
        Some(out)
    }

    /// `9E9,9E9,9E9,9E9,9E9,9E9]`, the external axes of a robot that has none, as
    /// [`Reader::six`] reads it, in one comparison.
    fn unused_axes(&mut self, origin: u64) -> Option<[NumLit; 6]> {
        const UNUSED: &[u8] = b"9E9,9E9,9E9,9E9,9E9,9E9]";
        if !self.text.get(self.at..)?.starts_with(UNUSED) {
            return None;
        }
        let first = origin + self.at as u64;
        self.at += UNUSED.len();
        Some(std::array::from_fn(|k| NumLit {
            start: first + 4 * k as u64,
            end: first + 4 * k as u64 + 3,
            value: 9e9,
        }))
    }

    /// An optional `-` and a plain decimal ended by `,` or `]` ([`plain_decimal`]): what
    /// [`Reader::signed`] reads there, in one pass; `None` (nothing read) for other forms.
    fn plain(&mut self, origin: u64) -> Option<NumLit> {
        let rest = self.text.get(self.at..)?;
        let negative = rest.first() == Some(&b'-');
        let sign = usize::from(negative);
        let (n, value) = plain_decimal(rest.get(sign..)?)?;
        let start = origin + self.at as u64;
        self.at += sign + n;
        Some(NumLit {
            start,
            end: origin + self.at as u64,
            value: if negative { -value } else { value },
        })
    }

    /// An optional sign, white space, and a complete number literal that a separator ends.
    fn signed(&mut self, origin: u64) -> Option<NumLit> {
        let start = self.at;
        let negative = match self.peek() {
            Some(b'-') => true,
            Some(b'+') => false,
            _ => {
                return self.number(origin, start, false);
            }
        };
        self.at += 1;
        self.blanks();
        self.number(origin, start, negative)
    }

    fn number(&mut self, origin: u64, start: usize, negative: bool) -> Option<NumLit> {
        let rest = self.text.get(self.at..)?;
        let (n, value) = match simple_number(rest) {
            Some(found) => found,
            None => {
                let (n, ok) = number_at(rest)?;
                if !ok {
                    return None;
                }
                (n, parse_number(&rest[..n])?)
            }
        };
        self.at += n;
        // A number must be followed by a separator, not by a name or another number.
        if !self
            .peek()
            .is_some_and(|c| is_blank(c) || c == b',' || c == b']')
        {
            return None;
        }
        Some(NumLit {
            start: origin + start as u64,
            end: origin + self.at as u64,
            value: if negative { -value } else { value },
        })
    }
}

/// The commonest literals in one pass ([`fast_prefix`]), when a separator follows: not a
/// letter, a digit, `_` or `.` (`None` otherwise, for the general reader).
fn simple_number(bytes: &[u8]) -> Option<(usize, f64)> {
    let (n, v) = fast_prefix(bytes)?;
    match bytes.get(n) {
        Some(c) if c.is_ascii_alphanumeric() || *c == b'.' || *c == b'_' => None,
        _ => Some((n, v)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The literal target of a MoveAbsJ the fast path read.
    fn literal(m: FastMove) -> JointLiteral {
        match m.target {
            FastTarget::Literal(lit) => lit,
            FastTarget::Name { .. } => panic!("a name, not a literal"),
        }
    }

    /// The name target (offsets, line) of a MoveAbsJ the fast path read.
    fn named(m: &FastMove) -> Option<((usize, usize), u64)> {
        match m.target {
            FastTarget::Name { span, line } => Some((span, line)),
            FastTarget::Literal(_) => None,
        }
    }

    #[test]
    fn reads_a_plain_literal_with_its_spans_and_position() {
        let text =
            b" [[-1.5,+2, - 3,.5,5.,9E-1],[9E9,9E+09,0,0,0,0]]\\NoEOffs, v100, fine, tool0;rest";
        let m = moveabsj(text, 100, 7, 9).unwrap();
        assert_eq!(m.extent.len, text.len() - 4);
        let lit = literal(m);
        assert_eq!((lit.line, lit.col), (7, 10));
        let v: Vec<f64> = lit.rax.iter().map(|n| n.value).collect();
        assert_eq!(v, [-1.5, 2.0, -3.0, 0.5, 5.0, 0.9]);
        assert_eq!((lit.rax[0].start, lit.rax[0].end), (103, 107));
        assert_eq!((lit.rax[2].start, lit.rax[2].end), (112, 115));
        assert_eq!(lit.eax[1].value, 9e9);
    }

    #[test]
    fn reads_a_plain_declaration_with_its_name_and_literal() {
        let text = b" Home_2 :=\n [[1,-2.5,3,4,5,6],[9E9,9E9,9E9,9E9,9E9,9E9]] ;\nrest";
        let d = declaration(text, 1000, 3, 20).unwrap();
        assert_eq!(&text[d.name.0..d.name.1], b"Home_2");
        assert_eq!(d.extent.len, text.len() - 5);
        assert_eq!((d.extent.newlines, d.extent.last_newline), (1, Some(10)));
        assert_eq!((d.lit.line, d.lit.col), (4, 2));
        assert_eq!(d.lit.rax[1].value, -2.5);
        assert_eq!((d.lit.rax[1].start, d.lit.rax[1].end), (1016, 1020));
        assert!(declaration(b" j:=[[1,2,3,4,5,6],[0,0,0,0,0,0]];", 0, 1, 1).is_some());
    }

    #[test]
    fn reads_a_named_target_and_leaves_the_rest_to_the_token_path() {
        let text = b" \n  jHome_1 , v100, z10, tool0 \\WObj:=w;\nrest";
        let m = moveabsj(text, 0, 7, 1).unwrap();
        let (span, line) = named(&m).unwrap();
        assert_eq!(&text[span.0..span.1], b"jHome_1");
        assert_eq!(line, 8);
        assert_eq!(m.extent.len, text.len() - 5);
        assert_eq!((m.extent.newlines, m.extent.last_newline), (1, Some(1)));
        for ok in [" j;", " j\\NoEOffs, v, z, t;", "\tj,v,z,t;"] {
            let m = moveabsj(ok.as_bytes(), 0, 1, 1);
            assert!(m.as_ref().and_then(named).is_some(), "{ok}");
        }
        for text in [
            " j{1}, v, z, t;",
            " f(1), v, z, t;",
            " r.x, v, z, t;",
            " \\Conc, j, v, z, t;",
            "j, v, z, t;",
            " 2j, v, z, t;",
            " j , v, z, t ! note\n;",
            " j, \"v\", z, t;",
            " jé, v, z, t;",
            " j, v, z, t",
            " j k, v, z, t;",
            " [[1,2,3,4,5,6],[9E9,9E9,9E9,9E9,9E9,9E9]], v, z, t;",
        ] {
            let m = moveabsj(text.as_bytes(), 0, 1, 1);
            assert!(m.as_ref().and_then(named).is_none(), "{text}");
        }
    }

    #[test]
    fn leaves_every_other_declaration_to_the_token_path() {
        let lit = "[[1,2,3,4,5,6],[9E9,9E9,9E9,9E9,9E9,9E9]]";
        for text in [
            format!(" j{{2}} := [{lit},{lit}];"),
            " j := CJointT();".to_string(),
            " j;".to_string(),
            format!(" j := {lit}, x;"),
            format!(" j := {lit} ! note\n;"),
            format!(" \"j\" := {lit};"),
            format!(" 2j := {lit};"),
            format!("j := {lit};"),
            format!(" j : = {lit};"),
            format!(" j := {lit}"),
            format!(" jé := {lit};"),
            format!(" j := [{lit}];"),
        ] {
            assert!(declaration(text.as_bytes(), 0, 1, 1).is_none(), "{text}");
        }
    }

    #[test]
    fn the_word_test_finds_every_byte_that_matters() {
        for b in 0..=255u8 {
            let wanted = matches!(b, b';' | b'\n' | b'!' | b'"' | 0x80..);
            for k in 0..8 {
                let mut bytes = *b"abcdefgh";
                bytes[k] = b;
                assert_eq!(matters(u64::from_le_bytes(bytes)), wanted, "{b} at {k}");
            }
        }
        assert!(!matters(u64::from_le_bytes(*b"[[1,2.5,")));
        // Every position of the `;` and of a line feed, across word boundaries.
        let found = |t: &[u8]| plain_statement(t).map(|e| (e.len, e.newlines, e.last_newline));
        for n in 0..40 {
            let mut text = vec![b' '; n];
            text.push(b';');
            assert_eq!(found(&text), Some((n + 1, 0, None)), "{n}");
            if n > 0 {
                text[n / 2] = b'\n';
                assert_eq!(found(&text), Some((n + 1, 1, Some(n / 2))), "{n}");
                text[n - 1] = b'"';
                assert_eq!(found(&text), None, "{n}");
            }
        }
    }

    #[test]
    fn counts_the_line_feeds_up_to_the_semicolon() {
        let text = b"\n  [[1,2,3,4,5,6],\n[9E9,9E9,9E9,9E9,9E9,9E9]], v100,\r\n fine, tool0;\nx\n";
        let m = moveabsj(text, 0, 4, 9).unwrap();
        assert_eq!(m.extent.len, text.len() - 3);
        assert_eq!(m.extent.newlines, 3);
        assert_eq!(m.extent.last_newline, Some(53));
        assert_eq!(text[53], b'\n');
        let lit = literal(m);
        assert_eq!((lit.line, lit.col), (5, 3));
        let one = moveabsj(b" [[1,2,3,4,5,6],[0,0,0,0,0,0]], v1, z1, t;", 0, 1, 1).unwrap();
        assert_eq!((one.extent.newlines, one.extent.last_newline), (0, None));
    }

    #[test]
    fn simple_numbers_read_like_the_standard_parser() {
        for t in [
            "0",
            "12",
            "12.",
            "12.5",
            "-0",
            "174.6677",
            "0.000001",
            "123456789012345",
        ] {
            let t = t.trim_start_matches('-');
            let (n, v) = simple_number(t.as_bytes()).unwrap();
            assert_eq!((n, v), (t.len(), t.parse::<f64>().unwrap()), "{t}");
        }
        assert_eq!(simple_number(b"12.5,"), Some((4, 12.5)));
        for t in [
            "9E9",
            "9E+09",
            "9e+9",
            "1.5e3",
            "245E-2",
            "1E22",
            "1E-22",
            "3.25E-01",
            "1234567890123456",
            "9007199254740992",
            "0.000000000000000001",
        ] {
            let (n, v) = simple_number(t.as_bytes()).unwrap();
            assert_eq!((n, v), (t.len(), t.parse::<f64>().unwrap()), "{t}");
        }
        for t in [
            "1E23",
            "9E",
            "9E+",
            "9E1234",
            "9007199254740993",
            "12345678901234567890",
            "1.2.3",
            "12x",
            "1_",
            "9E9x",
        ] {
            assert_eq!(simple_number(t.as_bytes()), None, "{t}");
        }
    }

    #[test]
    fn unused_external_axes_read_as_number_by_number() {
        let unused = b"9E9,9E9,9E9,9E9,9E9,9E9]";
        for lead in 0..3 {
            let mut text = vec![b'x'; lead];
            text.extend_from_slice(unused);
            text.extend_from_slice(b"], v100;");
            let at = |k: usize| Reader { text: &text, at: k };
            let (mut fast, mut slow) = (at(lead), at(lead));
            let got = fast.unused_axes(100).unwrap();
            assert_eq!(Some(got), slow.six_numbers(100), "{lead}");
            assert_eq!(fast.at, slow.at);
            assert_eq!(got[5].end, 100 + (lead + unused.len() - 1) as u64);
        }
        // Anything else is read number by number, or not at all.
        for (text, value) in [
            (&b"9E9,9E9,9E9,9E9,9E9,9E8]"[..], Some(9e8)),
            (b"9E9,9E9,9E9,9E9,9E9 ,9E9]", Some(9e9)),
            (b"9E9,9E9,9E9,9E9,9E9,9E9 ]", Some(9e9)),
            (b"9E9,9E9,9E9,9E9,9E9,9E90]", Some(9e90)),
            (b"9E9,9E9,9E9,9E9,9E9,9E9,9E9]", None),
            (b"9E9,9E9,9E9,9E9,9E9,9E9", None),
        ] {
            let mut r = Reader { text, at: 0 };
            assert!(r.unused_axes(0).is_none());
            let mut r = Reader { text, at: 0 };
            assert_eq!(r.six(0).map(|n| n[5].value), value);
        }
    }

    #[test]
    fn plain_decimals_read_as_the_general_reader_reads_them() {
        let general = |t: &[u8]| {
            let mut r = Reader { text: t, at: 0 };
            r.signed(7).map(|n| (n, r.at))
        };
        let plain = |t: &[u8]| {
            let mut r = Reader { text: t, at: 0 };
            r.plain(7).map(|n| (n, r.at))
        };
        for t in [
            "42.003,",
            "-21.999]",
            "0,",
            "-0]",
            ".5,",
            "-.25]",
            "5.,",
            "174.6677,",
            "123456789012345.6,",
            "9007199254740992]",
            "0.000000000000000001,",
        ] {
            let got = plain(t.as_bytes());
            assert!(got.is_some(), "{t}");
            assert_eq!(got, general(t.as_bytes()), "{t}");
        }
        assert!(plain(b"-0]").unwrap().0.value.is_sign_negative());
        // Other forms are the general reader's (which may still read them).
        for t in [
            "9E9,",
            "+1,",
            "- 1,",
            "1 ,",
            "1",
            "1x,",
            ".,",
            "-,",
            "1.2.3,",
            "1_,",
            "9007199254740993,",
            "12345678901234567890,",
            "0.0000000000000000001,",
            "1.5e3]",
        ] {
            assert_eq!(plain(t.as_bytes()), None, "{t}");
        }
    }

    proptest::proptest! {
        #[test]
        fn plain_decimals_agree_with_the_general_reader(t in "[-+]?[0-9.]{0,22}[,\\] E]?") {
            let mut p = Reader { text: t.as_bytes(), at: 0 };
            if let Some(n) = p.plain(3) {
                let mut g = Reader { text: t.as_bytes(), at: 0 };
                proptest::prop_assert_eq!(g.signed(3), Some(n));
                proptest::prop_assert_eq!(g.at, p.at);
            }
        }
    }

    #[test]
    fn the_line_and_column_follow_newlines() {
        let m = moveabsj(b"\r\n    [[1,2,3,4,5,6],[0,0,0,0,0,0]]\n , v100;", 0, 3, 20).unwrap();
        let lit = literal(m);
        assert_eq!((lit.line, lit.col), (4, 5));
    }

    #[test]
    fn anything_unusual_is_left_to_the_token_path() {
        for text in [
            &b" \\Conc, [[1,2,3,4,5,6],[0,0,0,0,0,0]], v100;"[..],
            b" jHome, v100;",
            b" [[1,2,3,4,5,6],[0,0,0,0,0,0]] ! no\n;",
            b" [[1,2,3,4,5,6],[0,0,0,0,0,0]], \"s;\";",
            b" [[1,2,3,4,5],[0,0,0,0,0,0]], v100;",
            b" [[1,2,3,4,5,6,7],[0,0,0,0,0,0]], v100;",
            b" [[1,2,3,4,5,6x],[0,0,0,0,0,0]], v100;",
            b" [[1,2,3,4,5,9E],[0,0,0,0,0,0]], v100;",
            b" [[1,2,3,4,5,--6],[0,0,0,0,0,0]], v100;",
            b" [[1,2,3,4,5,6],[0,0,0,0,0,0]] x, v100;",
            b" [[1,2,3,4,5,6],[0,0,0,0,0,0]], v100",
            "  [[1,2,3,4,5,6],[0,0,0,0,0,0]], vé;".as_bytes(),
        ] {
            // No literal is read from any of them (` jHome` is the name path's).
            assert!(
                moveabsj(text, 0, 1, 1)
                    .filter(|m| named(m).is_none())
                    .is_none(),
                "{}",
                String::from_utf8_lossy(text)
            );
        }
    }
}
