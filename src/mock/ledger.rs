//! The ledger: one CSV row per move the mock controller executed, `n,q1..q6,x,y,z`, with the
//! joints as received (degrees) and the actual measured point (mm). The header is written
//! when the file is created and every row is flushed at once, so that a crash or SIGTERM
//! loses nothing: the file is the record of what the robot would have done.

use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::Path;

/// The CSV header.
pub const HEADER: &str = "n,q1,q2,q3,q4,q5,q6,x,y,z";

/// An open ledger.
#[derive(Debug)]
pub struct Ledger {
    /// The file, appended to; unbuffered so that each row is one write.
    file: File,
    /// Rows written so far: the next row's `n` is one more.
    rows: u64,
    /// One row's text, reused.
    line: String,
}

impl Ledger {
    /// Creates (truncating) `path` and writes the header.
    pub fn create(path: &Path) -> std::io::Result<Ledger> {
        let mut file = OpenOptions::new()
            .create(true)
            .write(true)
            .truncate(true)
            .open(path)?;
        file.write_all(format!("{HEADER}\n").as_bytes())?;
        file.flush()?;
        Ok(Ledger {
            file,
            rows: 0,
            line: String::new(),
        })
    }

    /// Appends one move: joints as received (degrees), point (mm); returns its `n`.
    pub fn record(&mut self, q_deg: &[f64; 6], point_mm: &[f64; 3]) -> std::io::Result<u64> {
        use std::fmt::Write as _;
        let n = self.rows + 1;
        self.line.clear();
        let _ = write!(self.line, "{n}");
        for q in q_deg {
            let _ = write!(self.line, ",{q}");
        }
        for p in point_mm {
            let _ = write!(self.line, ",{p:.6}");
        }
        self.line.push('\n');
        self.file.write_all(self.line.as_bytes())?;
        self.file.flush()?;
        self.rows = n;
        Ok(n)
    }

    /// Rows written.
    pub fn rows(&self) -> u64 {
        self.rows
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_row_is_on_disk_as_soon_as_it_is_recorded() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("ledger.csv");
        let mut l = Ledger::create(&path).unwrap();
        assert_eq!(
            std::fs::read_to_string(&path).unwrap(),
            format!("{HEADER}\n")
        );
        l.record(
            &[1.5, -2.0, 3.0, 4.0, 5.0, 6.25],
            &[374.0, 0.5, 630.123_456_7],
        )
        .unwrap();
        assert_eq!(
            l.record(&[0.0; 6], &[1.0, 2.0, 3.0]).unwrap(),
            2,
            "n counts the rows"
        );
        // Read while the ledger is still open: nothing waits in a buffer.
        let text = std::fs::read_to_string(&path).unwrap();
        let rows: Vec<&str> = text.lines().collect();
        assert_eq!(rows.len(), 3);
        assert_eq!(
            rows[1],
            "1,1.5,-2,3,4,5,6.25,374.000000,0.500000,630.123457"
        );
        assert_eq!(l.rows(), 2);
    }
}
