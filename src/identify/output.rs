//! Writing results: the parameter file, validated by reading it back and written
//! atomically (a temporary file in the same folder, synced, then renamed over the target),
//! so a reader never sees half a file; and the RFC 3339 date of the metadata.

use std::io::Write;
use std::path::Path;
use std::time::SystemTime;

use crate::config::{with_content_sha256, ParamFile, ParamFileError};

/// Why an output file was not written.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// The file would not load back: nothing was written.
    #[error("refusing to write {path}: the parameter file would not load back: {source}")]
    Invalid {
        /// The target.
        path: String,
        /// Why it would not load.
        source: ParamFileError,
    },
    /// The file system refused.
    #[error("cannot write {path}: {source}")]
    Io {
        /// The target.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
}

/// Writes `bytes` to `path` atomically: temp file beside it, fsync, rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), OutputError> {
    let io = |source| OutputError::Io {
        path: path.display().to_string(),
        source,
    };
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => std::path::PathBuf::from("."),
    };
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".to_string());
    let tmp = dir.join(format!(".{name}.tmp-{}", std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        drop(f);
        std::fs::rename(&tmp, path)
    })();
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(io(e));
    }
    Ok(())
}

/// Writes a parameter file after checking that its text loads back unchanged. The file
/// carries `[identification] content_sha256` first (`config/README.md`): a copy cut short
/// or edited later is refused by every loader.
pub fn write_param_file(path: &Path, params: &ParamFile) -> Result<(), OutputError> {
    let mut params = params.clone();
    params
        .identification
        .get_or_insert_with(Default::default)
        .content_sha256 = None;
    let text = with_content_sha256(&params.to_toml_string());
    let shown = path.display().to_string();
    let back =
        ParamFile::from_bytes(text.as_bytes(), &shown).map_err(|source| OutputError::Invalid {
            path: shown.clone(),
            source,
        })?;
    if back.errors != params.errors || back.tool_mm != params.tool_mm {
        return Err(OutputError::Invalid {
            path: shown,
            source: ParamFileError::Parse {
                path: path.display().to_string(),
                message: "the values did not survive the round trip".into(),
            },
        });
    }
    write_atomic(path, text.as_bytes())
}

/// `time` as RFC 3339 UTC with whole seconds, e.g. `2024-05-01T12:00:00Z`
/// ([`crate::config::timestamp`]).
pub fn rfc3339_utc(time: SystemTime) -> String {
    crate::config::timestamp::rfc3339_utc_seconds(time)
}

/// The current time as RFC 3339 UTC.
pub fn now_rfc3339() -> String {
    rfc3339_utc(SystemTime::now())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::{Duration, UNIX_EPOCH};

    #[test]
    fn known_dates() {
        let at = |s: u64| rfc3339_utc(UNIX_EPOCH + Duration::from_secs(s));
        assert_eq!(at(0), "1970-01-01T00:00:00Z");
        assert_eq!(at(951_782_400), "2000-02-29T00:00:00Z");
        assert_eq!(at(1_709_251_199), "2024-02-29T23:59:59Z");
        assert_eq!(at(4_102_444_800), "2100-01-01T00:00:00Z");
    }

    #[test]
    fn atomic_write_replaces_and_leaves_no_temp_file() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("p.toml");
        std::fs::write(&p, "old").unwrap();
        write_param_file(&p, &ParamFile::paper_table_ii()).unwrap();
        let back = ParamFile::load(&p).unwrap();
        assert_eq!(back.errors, ParamFile::paper_table_ii().errors);
        let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
        assert_eq!(names.len(), 1);
    }

    #[test]
    fn the_written_file_carries_its_content_checksum_first_and_a_cut_copy_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("p.toml");
        let mut params = ParamFile::paper_table_ii();
        params.tool_mm = [0.0, 0.0, 17.8109];
        write_param_file(&p, &params).unwrap();
        let text = std::fs::read_to_string(&p).unwrap();
        let first_key = text
            .lines()
            .find(|l| !l.starts_with('#') && !l.starts_with('['))
            .unwrap();
        assert!(first_key.starts_with("content_sha256 = \""), "{text}");
        let back = ParamFile::load(&p).unwrap();
        let recorded = back.identification.unwrap().content_sha256.unwrap();
        let without: String = text
            .split_inclusive('\n')
            .filter(|l| !l.starts_with("content_sha256"))
            .collect();
        assert_eq!(recorded, crate::config::sha256_hex(without.as_bytes()));
        // Cut inside the last number: still valid TOML (z_mm = 17), refused.
        let cut = &text[..text.find("17.8109").unwrap() + 2];
        assert!(toml::from_str::<toml::Value>(cut).is_ok());
        let e = ParamFile::from_bytes(cut.as_bytes(), "cut.toml").unwrap_err();
        assert!(e.to_string().contains("content_sha256"), "{e}");
        // An edit is refused the same way; without the line the file loads.
        let edited = text.replace("17.8109", "17.8108");
        assert!(ParamFile::from_bytes(edited.as_bytes(), "e.toml").is_err());
        let unchecked: String = edited
            .split_inclusive('\n')
            .filter(|l| !l.starts_with("content_sha256"))
            .collect();
        assert_eq!(
            ParamFile::from_bytes(unchecked.as_bytes(), "u.toml")
                .unwrap()
                .tool_mm[2],
            17.8108
        );
    }

    #[test]
    fn an_implausible_file_is_not_written() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("p.toml");
        let mut params = ParamFile::paper_table_ii();
        params.errors.dd_mm[5] = 1255.0;
        let e = write_param_file(&p, &params).unwrap_err();
        assert!(e.to_string().contains("dd_mm[5]"), "{e}");
        assert!(!p.exists());
    }
}
