//! The audit log: one JSON object per line for every target the daemon rewrote, written and
//! flushed before the rewritten statement is forwarded, so that everything that reached the
//! controller is on record.

use serde::Serialize;
use std::fs::{File, OpenOptions};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::{SystemTime, UNIX_EPOCH};

use crate::compensate::Mode;
use crate::rapid::AxisTexts;

/// Bytes the audit log collects before it writes; each batch is flushed anyway. A
/// daemon batch of 64 KiB of program holds a few hundred records of about 300 bytes.
const AUDIT_BUFFER_BYTES: usize = 64 * 1024;

/// One rewritten target.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct AuditRecord<'a> {
    /// When it was rewritten, RFC 3339 UTC with milliseconds.
    pub time: &'a str,
    /// The session number (counts from 1 since the daemon started).
    pub session: u64,
    /// The sender's address.
    pub peer: &'a str,
    /// 1-based line of the target in the sender's stream.
    pub line: u64,
    /// 1-based column of the target.
    pub column: u64,
    /// The target's name for a declaration, none for an inline target.
    pub name: Option<&'a str>,
    /// The six joint values as the sender wrote them, degrees.
    pub old_rax: &'a AxisTexts,
    /// The six joint values forwarded, degrees.
    pub new_rax: &'a AxisTexts,
    /// Predicted distance of the measured point from nominal after compensation, mm.
    pub residual_mm: f64,
    /// Predicted flange orientation error after compensation, rad.
    pub orientation_residual_rad: f64,
    /// SHA-256 of the parameter file used for this statement.
    pub params_sha256: &'a str,
    /// The compensation mode.
    pub mode: Mode,
}

/// The audit log file, shared by the sessions (one at a time) and safe to call from any.
#[derive(Debug)]
pub struct AuditLog {
    /// Where it is, for messages.
    path: PathBuf,
    /// The open file, appended to.
    file: Mutex<BufWriter<File>>,
}

impl AuditLog {
    /// Opens (creating if needed) `path` for appending.
    pub fn open(path: &Path) -> std::io::Result<AuditLog> {
        let file = OpenOptions::new().create(true).append(true).open(path)?;
        Ok(AuditLog {
            path: path.to_path_buf(),
            file: Mutex::new(BufWriter::with_capacity(AUDIT_BUFFER_BYTES, file)),
        })
    }

    /// The file's path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Writes `records` and flushes them to the file. An error means they may not be on
    /// record, and the caller must not forward what they describe.
    pub fn write_all(&self, records: &[AuditRecord<'_>]) -> std::io::Result<()> {
        if records.is_empty() {
            return Ok(());
        }
        let mut file = self
            .file
            .lock()
            .map_err(|_| std::io::Error::other("audit log lock poisoned"))?;
        // The fields a batch shares (time, session, peer; file checksum, mode) are
        // rendered once per run of records that agree on them.
        let (mut head, mut tail) = (Vec::new(), Vec::new());
        let mut line = Vec::with_capacity(320);
        let mut previous: Option<&AuditRecord<'_>> = None;
        for r in records {
            if !previous.is_some_and(|p| p.same_head(r)) {
                head.clear();
                r.write_head(&mut head);
            }
            if !previous.is_some_and(|p| p.same_tail(r)) {
                tail.clear();
                r.write_tail(&mut tail);
            }
            line.clear();
            line.extend_from_slice(&head);
            r.write_body(&mut line);
            line.extend_from_slice(&tail);
            file.write_all(&line)?;
            previous = Some(r);
        }
        file.flush()
    }
}

impl AuditRecord<'_> {
    /// Appends the record as one line of JSON (the object `serde_json` would write for
    /// it, then a line feed): written by hand because the daemon writes one per target.
    pub fn write_json_line(&self, out: &mut Vec<u8>) {
        self.write_head(out);
        self.write_body(out);
        self.write_tail(out);
    }

    /// Whether `other` renders the same [`AuditRecord::write_head`].
    fn same_head(&self, other: &AuditRecord<'_>) -> bool {
        self.time == other.time && self.session == other.session && self.peer == other.peer
    }

    /// Whether `other` renders the same [`AuditRecord::write_tail`].
    fn same_tail(&self, other: &AuditRecord<'_>) -> bool {
        self.params_sha256 == other.params_sha256 && self.mode == other.mode
    }

    /// The fields before `line`: `{"time":…,"session":…,"peer":…`.
    fn write_head(&self, out: &mut Vec<u8>) {
        out.extend_from_slice(b"{\"time\":");
        json_str(self.time, out);
        out.extend_from_slice(b",\"session\":");
        push_u64(self.session, out);
        out.extend_from_slice(b",\"peer\":");
        json_str(self.peer, out);
    }

    /// The target's own fields, `line` to `orientation_residual_rad`, each after a comma.
    fn write_body(&self, out: &mut Vec<u8>) {
        out.extend_from_slice(b",\"line\":");
        push_u64(self.line, out);
        out.extend_from_slice(b",\"column\":");
        push_u64(self.column, out);
        out.extend_from_slice(b",\"name\":");
        match self.name {
            Some(n) => json_str(n, out),
            None => out.extend_from_slice(b"null"),
        }
        out.extend_from_slice(b",\"old_rax\":");
        json_texts(self.old_rax, out);
        out.extend_from_slice(b",\"new_rax\":");
        json_texts(self.new_rax, out);
        out.extend_from_slice(b",\"residual_mm\":");
        json_f64(self.residual_mm, out);
        out.extend_from_slice(b",\"orientation_residual_rad\":");
        json_f64(self.orientation_residual_rad, out);
    }

    /// The fields after the target's own, and the end of the line.
    fn write_tail(&self, out: &mut Vec<u8>) {
        out.extend_from_slice(b",\"params_sha256\":");
        json_str(self.params_sha256, out);
        out.extend_from_slice(b",\"mode\":");
        json_str(self.mode.as_str(), out);
        out.extend_from_slice(b"}\n");
    }
}

/// Appends the decimal digits of `v`.
fn push_u64(v: u64, out: &mut Vec<u8>) {
    out.extend_from_slice(itoa::Buffer::new().format(v).as_bytes());
}

/// Appends `v` as a JSON number (the shortest digits that read back as `v`), or `null` if
/// it is not finite, as `serde_json` does.
fn json_f64(v: f64, out: &mut Vec<u8>) {
    if v.is_finite() {
        out.extend_from_slice(zmij::Buffer::new().format_finite(v).as_bytes());
    } else {
        out.extend_from_slice(b"null");
    }
}

/// Whether `bytes` need no escape in a JSON string (the usual case: digits, names,
/// addresses, hex): one branch-free scan.
fn is_plain(bytes: &[u8]) -> bool {
    bytes
        .iter()
        .fold(true, |ok, &b| ok & (b >= 0x20) & (b != b'"') & (b != b'\\'))
}

/// Appends six number texts as a JSON array of strings. Their buffer is checked once; only
/// if something in it needs an escape is each text escaped on its own.
fn json_texts(texts: &AxisTexts, out: &mut Vec<u8>) {
    let plain = is_plain(texts.buffer().as_bytes());
    out.push(b'[');
    for (k, t) in texts.iter().enumerate() {
        if k > 0 {
            out.push(b',');
        }
        if plain {
            out.push(b'"');
            out.extend_from_slice(t.as_bytes());
            out.push(b'"');
        } else {
            json_str(t, out);
        }
    }
    out.push(b']');
}

/// Appends `s` as a JSON string: `"` and `\` escaped, control characters as `\u00XX`.
fn json_str(s: &str, out: &mut Vec<u8>) {
    out.push(b'"');
    let bytes = s.as_bytes();
    if is_plain(bytes) {
        out.extend_from_slice(bytes);
        out.push(b'"');
        return;
    }
    let mut from = 0;
    for (i, &b) in bytes.iter().enumerate() {
        let escape: &[u8] = match b {
            b'"' => b"\\\"",
            b'\\' => b"\\\\",
            b'\n' => b"\\n",
            b'\r' => b"\\r",
            b'\t' => b"\\t",
            0x00..=0x1f => b"",
            _ => continue,
        };
        out.extend_from_slice(&bytes[from..i]);
        if escape.is_empty() {
            const HEX: &[u8; 16] = b"0123456789abcdef";
            out.extend_from_slice(b"\\u00");
            out.push(HEX[usize::from(b >> 4)]);
            out.push(HEX[usize::from(b & 15)]);
        } else {
            out.extend_from_slice(escape);
        }
        from = i + 1;
    }
    out.extend_from_slice(&bytes[from..]);
    out.push(b'"');
}

/// `t` as RFC 3339 UTC with milliseconds, e.g. `2026-12-13T09:42:06.123Z`: the project's
/// whole-second form ([`crate::identify::output::rfc3339_utc`]) with the milliseconds added.
pub fn rfc3339_utc(t: SystemTime) -> String {
    let whole = crate::identify::output::rfc3339_utc(t);
    let ms = t
        .duration_since(UNIX_EPOCH)
        .map(|d| d.subsec_millis())
        .unwrap_or(0);
    format!("{}.{ms:03}Z", whole.trim_end_matches('Z'))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    #[test]
    fn timestamps_match_known_dates() {
        let at = |s: u64, ms: u64| UNIX_EPOCH + Duration::from_millis(s * 1000 + ms);
        assert_eq!(rfc3339_utc(at(0, 0)), "1970-01-01T00:00:00.000Z");
        assert_eq!(rfc3339_utc(at(951_782_400, 5)), "2000-02-29T00:00:00.005Z");
        assert_eq!(
            rfc3339_utc(at(1_781_343_726, 999)),
            "2026-06-13T09:42:06.999Z"
        );
        assert_eq!(
            rfc3339_utc(at(4_107_542_399, 0)),
            "2100-02-28T23:59:59.000Z"
        );
    }

    #[test]
    fn hand_written_json_equals_serde_json() {
        let old = AxisTexts::from_strs(&["- 1", "+2.5", "3E+1", "\t4", ".5", "6."]);
        let new = AxisTexts::from_strs(&["-1.0001", "2.5", "30", "4", "0.5", "6"]);
        let odd = "a\"b\\c\nd\re\tf\u{1}g\u{1f}é€";
        for (name, peer, residual, orientation, mode) in [
            (Some("j1"), "127.0.0.1:4000", 1e-7, 2.5e-9, Mode::Pose),
            (None, "[::1]:5", 0.0, 1.0 / 3.0, Mode::Position),
            (Some(odd), odd, 123456.789, f64::NAN, Mode::Paper),
            (Some(""), "", -0.0, f64::INFINITY, Mode::Pose),
        ] {
            let rec = AuditRecord {
                time: "2026-12-13T09:42:06.123Z",
                session: u64::MAX,
                peer,
                line: 17,
                column: 0,
                name,
                old_rax: &old,
                new_rax: &new,
                residual_mm: residual,
                orientation_residual_rad: orientation,
                params_sha256: "ab01",
                mode,
            };
            let mut ours = Vec::new();
            rec.write_json_line(&mut ours);
            assert!(ours.ends_with(b"}\n"));
            assert_eq!(ours.iter().filter(|b| **b == b'\n').count(), 1);
            let ours: serde_json::Value = serde_json::from_slice(&ours).unwrap();
            let theirs = serde_json::to_value(&rec).unwrap();
            assert_eq!(ours, theirs, "{name:?}");
        }
    }

    #[test]
    fn a_batch_renders_each_record_as_it_would_alone() {
        // Runs of records that share the head or the tail fields, and changes of each field
        // between neighbours: the batch must be the records' own lines, in order.
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("audit.jsonl");
        let log = AuditLog::open(&path).unwrap();
        let old = AxisTexts::from_strs(&["1", "2", "3", "4", "5", "6"]);
        let new = AxisTexts::from_strs(&["1.5", "2", "3", "4", "5", "6"]);
        let base = AuditRecord {
            time: "2026-12-13T09:42:06.123Z",
            session: 1,
            peer: "127.0.0.1:4000",
            line: 1,
            column: 1,
            name: None,
            old_rax: &old,
            new_rax: &new,
            residual_mm: 1e-7,
            orientation_residual_rad: 0.0,
            params_sha256: "aa",
            mode: Mode::Pose,
        };
        let batch = [
            base.clone(),
            AuditRecord {
                line: 2,
                ..base.clone()
            },
            AuditRecord {
                time: "2026-12-13T09:42:06.124Z",
                line: 3,
                ..base.clone()
            },
            AuditRecord {
                session: 2,
                line: 4,
                ..base.clone()
            },
            AuditRecord {
                peer: "[::1]:9",
                line: 5,
                ..base.clone()
            },
            AuditRecord {
                params_sha256: "bb",
                line: 6,
                ..base.clone()
            },
            AuditRecord {
                params_sha256: "bb",
                mode: Mode::Position,
                line: 7,
                ..base.clone()
            },
            AuditRecord {
                line: 8,
                name: Some("j8"),
                ..base.clone()
            },
        ];
        log.write_all(&batch).unwrap();
        let mut want = Vec::new();
        for r in &batch {
            r.write_json_line(&mut want);
        }
        assert_eq!(std::fs::read(&path).unwrap(), want);
        let text = String::from_utf8(want).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), batch.len());
        assert!(lines[2].contains("06.124Z") && lines[3].contains("\"session\":2"));
        assert!(lines[4].contains("[::1]:9") && lines[5].contains("\"bb\""));
        assert!(lines[6].contains("position") && lines[7].contains("\"params_sha256\":\"aa\""));
    }

    #[test]
    fn six_texts_are_escaped_only_where_needed() {
        // Plain texts whose buffer holds a tab between them (cut from a literal), plain
        // texts alone, and a text that needs an escape: each array as serde_json writes it.
        let tab_between = AxisTexts::from_spans(
            "[[1,\t2,3,4,5,6]]",
            [(2, 3), (5, 6), (7, 8), (9, 10), (11, 12), (13, 14)],
        )
        .unwrap();
        let plain = AxisTexts::from_strs(&["1", "-2.5", "3E+1", "4", ".5", "6."]);
        let quoted = AxisTexts::from_strs(&["1", "2\"", "3\\", "\u{7}", "é", ""]);
        for texts in [&tab_between, &plain, &quoted] {
            let mut ours = Vec::new();
            json_texts(texts, &mut ours);
            let ours: serde_json::Value = serde_json::from_slice(&ours).unwrap();
            assert_eq!(ours, serde_json::to_value(texts).unwrap(), "{texts:?}");
        }
        let mut out = Vec::new();
        json_texts(&tab_between, &mut out);
        assert_eq!(out, br#"["1","2","3","4","5","6"]"#);
    }

    #[test]
    fn records_are_one_json_object_per_line() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("audit.jsonl");
        let log = AuditLog::open(&path).unwrap();
        let old = AxisTexts::from_strs(&["1", "2", "3", "4", "5", "6"]);
        let new = AxisTexts::from_strs(&["1.0001", "2", "3", "4", "5", "6.0002"]);
        let time = rfc3339_utc(SystemTime::now());
        let rec = AuditRecord {
            time: &time,
            session: 3,
            peer: "127.0.0.1:4000",
            line: 17,
            column: 5,
            name: Some("j1"),
            old_rax: &old,
            new_rax: &new,
            residual_mm: 1e-7,
            orientation_residual_rad: 2e-9,
            params_sha256: "ab",
            mode: Mode::Pose,
        };
        log.write_all(&[rec.clone(), AuditRecord { name: None, ..rec }])
            .unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        let rows: Vec<serde_json::Value> = text
            .lines()
            .map(|l| serde_json::from_str(l).unwrap())
            .collect();
        assert_eq!(rows.len(), 2);
        assert_eq!(rows[0]["line"], 17);
        assert_eq!(rows[0]["name"], "j1");
        assert_eq!(rows[1]["name"], serde_json::Value::Null);
        assert_eq!(rows[0]["new_rax"][5], "6.0002");
        assert_eq!(rows[0]["mode"], "pose");
        assert_eq!(rows[0]["params_sha256"], "ab");
    }
}
