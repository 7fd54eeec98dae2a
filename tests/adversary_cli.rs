//! The command line against an adversary: non-finite flag values are named with
//! their value, a write-protected output file is refused and left as it was, and
//! a directory output given a file is refused before any work.

use acld_testkit::cli::{hidden_temporaries, Cli, THREE_ROW_SWEEP};

/// The program; temporary folders `acld-adversary-*`.
const ACLD: Cli = Cli::new(env!("CARGO_BIN_EXE_acld"), "acld-adversary");

/// `args` fails with a clean error whose `error:` line holds every needle.
fn refused(args: &[&str], needles: &[&str]) -> String {
    ACLD.refused(args, needles)
}

/// A NaN or an infinity on a flag is shown as such in the error (the CSV
/// formatter, which writes an empty cell for them, once left `= ;`).
#[test]
fn non_finite_flags_are_named_with_their_value() {
    for (args, shown) in [
        (
            vec!["eval", "paper-ss", "--freq", "100", "--max-voltage", "nan"],
            "`--max-voltage` = NaN;",
        ),
        (
            vec!["eval", "paper-ss", "--freq", "100", "--max-voltage", "inf"],
            "`--max-voltage` = inf;",
        ),
        (
            vec!["eval", "paper-ss", "--freq", "100", "--patches", "0.1-nan"],
            "`--patches` item 1 = 0.1-NaN;",
        ),
        (
            vec!["eval", "paper-ss", "--freq", "100", "--accuracy", "inf"],
            "`--accuracy` = inf;",
        ),
        (
            vec!["frf", "paper-ss", "--at", "nan", "--out", "-"],
            "`--at` = NaN;",
        ),
        (
            vec![
                "sensitivity",
                "paper-ss",
                "--freq",
                "100",
                "--range-percent",
                "nan",
            ],
            "invalid input: `--range-percent` = NaN;",
        ),
        (
            vec![
                "sensitivity",
                "paper-ss",
                "--freq",
                "100",
                "--range-mm",
                "inf",
            ],
            "invalid input: `--range-mm` = inf;",
        ),
        (
            vec![
                "sensitivity",
                "paper-ss",
                "--band",
                "10-100",
                "--points",
                "1",
            ],
            "invalid input: `--points` = 1; allowed: 2 to 10000",
        ),
        (
            vec!["sensitivity", "paper-ss", "--band", "ten-100"],
            "invalid input: `--band` = ten-100;",
        ),
    ] {
        refused(&args, &[shown, "allowed"]);
    }
}

/// A write-protected file given as `--out` is refused, whole and untouched, with
/// no temporary left beside it (a rename would replace it, and does for root);
/// once writable it is replaced.
#[cfg(unix)]
#[test]
fn a_read_only_output_file_is_refused_and_kept() {
    use std::os::unix::fs::PermissionsExt as _;
    let dir = ACLD.temp_dir("readonly");
    let out = dir.join("kept.csv");
    std::fs::write(&out, "old contents\n").unwrap();
    std::fs::set_permissions(&out, std::fs::Permissions::from_mode(0o444)).unwrap();
    let path = out.to_str().unwrap();
    let sweep = [&THREE_ROW_SWEEP[..], &["--out", path]].concat();
    refused(&sweep, &["cannot write", "read-only"]);
    assert_eq!(std::fs::read_to_string(&out).unwrap(), "old contents\n");
    assert!(hidden_temporaries(&dir).is_empty());
    let mode = std::fs::metadata(&out).unwrap().permissions().mode() & 0o777;
    assert_eq!(mode, 0o444);
    std::fs::set_permissions(&out, std::fs::Permissions::from_mode(0o644)).unwrap();
    let (code, _, err) = ACLD.run(&sweep).parts();
    assert_eq!(code, 0, "{err}");
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(
        text.starts_with("freq [Hz]") && text.lines().count() == 4,
        "{text}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// The commands whose `--out` is a directory refuse an existing file there as not
/// a directory, leave it as it was, and (`control`, with its feature) print no
/// report first.
#[test]
fn a_file_given_as_an_output_directory_is_refused() {
    let dir = ACLD.temp_dir("notdir");
    let file = dir.join("a-file");
    std::fs::write(&file, "mine\n").unwrap();
    let path = file.to_str().unwrap();
    #[cfg(feature = "control")]
    {
        let stdout = refused(
            &[
                "control", "paper-ss", "--sensor", "0.5", "--points", "5", "--out", path,
            ],
            &["cannot write into", "not a directory"],
        );
        assert!(stdout.is_empty(), "a report before the refusal: {stdout}");
    }
    for args in [
        vec!["sensitivity", "validation", "--slide", "--out", path],
        vec!["study", "paper-ss", "--out", path],
        vec!["reproduce", "--out", path],
    ] {
        refused(&args, &["cannot write into", "not a directory"]);
    }
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "mine\n");
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1);
    let _ = std::fs::remove_dir_all(&dir);
}

/// `study` holds every row for its report: `--points` and `--log` (which it
/// would ignore) and a step giving more rows than it keeps are refused before
/// any work, naming the flag, and no output directory is made.
#[test]
fn study_refuses_what_it_cannot_honour() {
    let dir = ACLD.temp_dir("study");
    let out = dir.join("study");
    let path = out.to_str().unwrap();
    refused(
        &["study", "paper-ss", "--points", "50", "--out", path],
        &["`--points` with study", "--step"],
    );
    refused(
        &["study", "paper-ss", "--log", "--out", path],
        &["`--log` with study"],
    );
    refused(
        &["study", "paper-ss", "--step", "1e-4", "--out", path],
        &["`--step` = 0.0001", "keeps every row"],
    );
    assert!(!out.exists());
    let _ = std::fs::remove_dir_all(&dir);
}
