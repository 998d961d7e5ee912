//! Golden tests on the small hand-written programs of `protocol/samples/`: each `X.mod`
//! rewritten with the Table II errors (measured point 17.8109 mm, pose mode, 4 decimals)
//! must equal `X.expected.mod` byte for byte, however the input is split into chunks.
//!
//! The expected files were made by this rewriter and then checked by hand, number by
//! number (see `protocol/samples/README.md`). `ABSCOMP_BLESS=1` rewrites them after a
//! deliberate change; review the diff before committing.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod rapid_support;

use std::path::PathBuf;

use abscomp::rapid::{rewrite_all, scan_targets, Event, RewriteOptions};
use rapid_support::{changes, first_diff, restore_numbers, run_chunked, samples_dir, table_ii};

/// The sample inputs (`*.mod` that are not `*.expected.mod`), sorted.
fn samples() -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(samples_dir())
        .expect("protocol/samples")
        .map(|e| e.expect("entry").path())
        .filter(|p| {
            let n = p.file_name().unwrap().to_string_lossy().into_owned();
            n.ends_with(".mod") && !n.ends_with(".expected.mod")
        })
        .collect();
    v.sort();
    v
}

fn expected_path(p: &std::path::Path) -> PathBuf {
    p.with_extension("expected.mod")
}

/// Targets rewritten per sample, counted by hand from the files (declarations count each
/// array element; named MoveAbsJ, comments, strings and MoveExtJ count nothing).
const HAND_COUNTS: [(&str, usize); 8] = [
    ("array.mod", 7),
    ("crlf_bom_nofinal.mod", 2),
    ("eax_spellings.mod", 4),
    ("lowercase.mod", 4),
    ("multiline.mod", 2),
    ("speeddata.mod", 2),
    ("string_comment.mod", 1),
    ("switches.mod", 6),
];

#[test]
fn every_sample_matches_its_expected_output() {
    let comp = table_ii();
    let bless = std::env::var_os("ABSCOMP_BLESS").is_some();
    let files = samples();
    assert_eq!(
        files.len(),
        HAND_COUNTS.len(),
        "a sample without a hand count"
    );
    for path in &files {
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        let input = std::fs::read(path).unwrap();
        let out = rewrite_all(&input, &comp, RewriteOptions::default())
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        let want = HAND_COUNTS
            .iter()
            .find(|(n, _)| *n == name)
            .unwrap_or_else(|| panic!("{name}: no hand count"))
            .1;
        assert_eq!(out.rewritten as usize, want, "{name}: targets rewritten");
        assert_eq!(out.findings, 0, "{name}: {:?}", out.events);
        if bless {
            std::fs::write(expected_path(path), &out.output).unwrap();
            continue;
        }
        let expected = std::fs::read(expected_path(path))
            .unwrap_or_else(|e| panic!("{name}: expected output: {e}"));
        assert!(
            out.output == expected,
            "{name}: {}",
            first_diff(&out.output, &expected)
        );
        // Only numbers changed: putting the old text back gives the input.
        let restored = restore_numbers(&input, &out.output);
        assert!(
            restored == input,
            "{name}: {}",
            first_diff(&restored, &input)
        );
    }
}

#[test]
fn every_split_of_every_sample_gives_the_same_output_and_events() {
    let comp = table_ii();
    let files = samples();
    assert!(!files.is_empty());
    for path in &files {
        let input = std::fs::read(path).unwrap();
        let whole = rewrite_all(&input, &comp, RewriteOptions::default()).unwrap();
        for split in 0..=input.len() {
            let run = run_chunked(&input, &[split], &comp, RewriteOptions::default());
            assert!(
                run.error.is_none(),
                "{path:?} split {split}: {:?}",
                run.error
            );
            assert!(
                run.output == whole.output,
                "{path:?} split {split}: {}",
                first_diff(&run.output, &whole.output)
            );
            assert_eq!(run.events, whole.events, "{path:?} split {split}");
            assert_eq!(run.statements, whole.statements);
        }
        // And one byte at a time.
        let cuts: Vec<usize> = (1..input.len()).collect();
        let run = run_chunked(&input, &cuts, &comp, RewriteOptions::default());
        assert!(run.output == whole.output, "{path:?} byte by byte");
        assert_eq!(run.events, whole.events);
    }
}

#[test]
fn rescanning_the_samples_finds_the_compensated_values() {
    let comp = table_ii();
    for path in samples() {
        let input = std::fs::read(&path).unwrap();
        let out = rewrite_all(&input, &comp, RewriteOptions::default()).unwrap();
        let before = scan_targets(&input).unwrap();
        let after = scan_targets(&out.output).unwrap();
        let ch = changes(&out.events);
        assert_eq!(before.targets.len(), after.targets.len());
        assert_eq!(ch.len(), after.targets.len());
        for ((b, a), c) in before.targets.iter().zip(&after.targets).zip(&ch) {
            let want = comp.compensate(&b.rax_deg).unwrap();
            // Positions are the input's (later targets on a line may shift in the output).
            assert_eq!((b.line, b.column), (c.line, c.column));
            assert_eq!(a.line, c.line);
            assert_eq!(a.rax_text, c.new_rax);
            assert_eq!(b.rax_text, c.old_rax);
            assert_eq!(b.eax_text, a.eax_text, "external axes keep their text");
            assert!(c.residual_mm < 1e-5, "{path:?}: {c:?}");
            for k in 0..6 {
                assert!(
                    (a.rax_deg[k] - want.q_deg[k]).abs() <= 0.5e-4 + 1e-12,
                    "{path:?} line {}: rax_{} {} vs {}",
                    a.line,
                    k + 1,
                    &a.rax_text[k],
                    want.q_deg[k]
                );
            }
        }
    }
}

#[test]
fn the_string_and_comment_sample_rewrites_only_the_real_move() {
    let comp = table_ii();
    let input = std::fs::read(samples_dir().join("string_comment.mod")).unwrap();
    let out = rewrite_all(&input, &comp, RewriteOptions::default()).unwrap();
    let Some(Event::Rewritten(c)) = out.events.first() else {
        panic!("no change: {:?}", out.events);
    };
    assert_eq!(c.line, 7);
    assert_eq!(&c.old_rax[0], "10");
    let text = String::from_utf8(out.output).unwrap();
    assert!(text.contains("MoveAbsJ [[1,2,3,4,5,6],[9E9,9E9,9E9,9E9,9E9,9E9]] \"\"is\"\""));
    assert!(text.contains("!MoveAbsJ [[10,20,30,40,50,60],"));
    assert!(text.contains("TPWrite \"next: MoveAbsJ [[7,8,9,10,11,12],[9E9]];\";"));
}
