//! The command line against an adversary: non-finite flag values are named with
//! their value, a write-protected output file is refused and left as it was, a
//! directory output given a file is refused before any work, and no command
//! loses, replaces or mixes a user's file: an `--out` naming an input is refused,
//! a directory's files move into place only whole, a signal partway leaves the
//! old files as they were.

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

// ---------------------------------------------------------------------------
// No command loses, replaces or mixes a user's file
// ---------------------------------------------------------------------------

/// Every file under `dir` (relative path, bytes), hidden ones included, sorted:
/// what a refused or interrupted run must leave exactly as it was.
fn snapshot(dir: &std::path::Path) -> Vec<(String, Vec<u8>)> {
    let mut files = Vec::new();
    let mut dirs = vec![dir.to_path_buf()];
    while let Some(d) = dirs.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                dirs.push(p);
            } else {
                let rel = p.strip_prefix(dir).unwrap().display().to_string();
                files.push((rel, std::fs::read(&p).unwrap()));
            }
        }
    }
    files.sort();
    files
}

/// The hidden entries of `dir` (a staging directory, a temporary).
fn hidden(dir: &std::path::Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.'))
        .collect()
}

/// A scenario file (the embedded paper-ss) in `dir`.
fn scenario_file(dir: &std::path::Path) -> std::path::PathBuf {
    let (code, toml, err) = ACLD.run(&["scenario", "show", "paper-ss"]).parts();
    assert_eq!(code, 0, "{err}");
    let p = dir.join("s.toml");
    std::fs::write(&p, toml).unwrap();
    p
}

/// An `--out` that is the scenario file the run reads (by its name, a symbolic
/// link or a hard link) is refused before any work, naming the flag, and the
/// scenario is left byte for byte; without the check, `sweep` and `frf` replace
/// it with a CSV, `optimize`, `tune` and `fit-controller` with a TOML of their own.
#[test]
fn an_out_naming_the_scenario_file_is_refused_and_the_file_kept() {
    let dir = ACLD.temp_dir("input");
    let s = scenario_file(&dir);
    let before = std::fs::read(&s).unwrap();
    std::os::unix::fs::symlink("s.toml", dir.join("link.csv")).unwrap();
    std::fs::hard_link(&s, dir.join("hard.csv")).unwrap();
    let scen = s.to_str().unwrap();
    for out in ["s.toml", "link.csv", "hard.csv"] {
        let out = dir.join(out);
        let out = out.to_str().unwrap();
        let grid = ["--from", "10", "--to", "30", "--step", "10"];
        let mut runs: Vec<Vec<&str>> = vec![
            [&["sweep", scen][..], &grid, &["--out", out]].concat(),
            [&["frf", scen, "--at", "0.3"][..], &grid, &["--out", out]].concat(),
        ];
        if cfg!(feature = "design") {
            runs.push(vec!["optimize", scen, "--out", out]);
        }
        if cfg!(feature = "control") {
            runs.push(vec![
                "tune",
                scen,
                "--sensor",
                "0.3",
                "--objective",
                "ke",
                "--band",
                "100-300",
                "--out",
                out,
            ]);
            runs.push(vec![
                "fit-controller",
                scen,
                "--strategy",
                "max",
                "--sensor",
                "0.3",
                "--order",
                "2",
                "--band",
                "100-300",
                "--out",
                out,
            ]);
            runs.push(vec![
                "simulate",
                scen,
                "--sensor",
                "0.3",
                "--kp",
                "1",
                "--input",
                "impulse",
                "--duration",
                "0.001",
                "--out",
                out,
            ]);
        }
        for args in runs {
            refused(
                &args,
                &["`--out`", "the scenario file", "which this run reads"],
            );
            assert_eq!(std::fs::read(&s).unwrap(), before, "{args:?} changed it");
        }
    }
    assert!(hidden(&dir).is_empty(), "{:?}", hidden(&dir));
    let _ = std::fs::remove_dir_all(&dir);
}

/// The modulus table a scenario names is an input too: a sweep whose `--out` is
/// that CSV is refused, naming the flag and the patch's field, and the table kept.
#[test]
fn an_out_naming_a_modulus_table_is_refused_and_the_table_kept() {
    let dir = ACLD.temp_dir("table");
    let s = scenario_file(&dir);
    let table = "freq_hz,storage_pa,loss_factor\n1,1e6,1.0\n100,2e6,1.1\n10000,4e6,1.2\n";
    std::fs::write(dir.join("g.csv"), table).unwrap();
    let text = std::fs::read_to_string(&s).unwrap();
    // The patch's modulus (Eq. 24, inline) replaced by the CSV table.
    let start = text.find("modulus = {").expect("an inline modulus");
    let end = start + text[start..].find('\n').unwrap();
    let with_table = format!(
        "{}modulus = {{ model = \"table\", file = \"g.csv\", extrapolation = \"constant\" }}{}",
        &text[..start],
        &text[end..]
    );
    std::fs::write(&s, with_table).unwrap();
    let out = dir.join("g.csv");
    refused(
        &[
            "sweep",
            s.to_str().unwrap(),
            "--from",
            "10",
            "--to",
            "30",
            "--step",
            "10",
            "--out",
            out.to_str().unwrap(),
        ],
        &[
            "`--out`",
            "the modulus table g.csv of patch[1].viscoelastic.modulus",
        ],
    );
    assert_eq!(std::fs::read_to_string(&out).unwrap(), table);
    let _ = std::fs::remove_dir_all(&dir);
}

/// Two outputs of one run naming one file: the carpet figure goes beside the
/// temperature sweep's CSV as FILE.svg, so `--out x.svg` would leave only the
/// figure (and `simulate --out x.svg` only its figure); refused before the work,
/// and nothing is written.
#[test]
fn an_out_whose_figure_is_itself_is_refused() {
    let dir = ACLD.temp_dir("twice");
    let out = dir.join("x.svg");
    let out = out.to_str().unwrap();
    let mut runs = vec![vec![
        "sweep",
        "paper-ss",
        "--temperature",
        "10:20:10",
        "--from",
        "10",
        "--to",
        "30",
        "--step",
        "10",
        "--out",
        out,
    ]];
    if cfg!(feature = "control") {
        runs.push(vec![
            "simulate",
            "paper-ss",
            "--sensor",
            "0.3",
            "--kp",
            "1",
            "--input",
            "impulse",
            "--duration",
            "0.001",
            "--out",
            out,
        ]);
    }
    for args in runs {
        refused(&args, &["`--out` = ", "the same file"]);
    }
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0);
    let _ = std::fs::remove_dir_all(&dir);
}

/// A study of paper-ss into `out` on a coarse grid (step in Hz), quiet.
fn study_into(out: &std::path::Path, step: &str) -> acld_testkit::cli::Run {
    ACLD.run(&[
        "study",
        "paper-ss",
        "--step",
        step,
        "--no-sections",
        "--no-strategies",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ])
}

/// A directory's files are moved into place only when every one can be: a
/// read-only report.md, or a directory where report.md goes, refuses the move
/// before the first file, so the earlier run's files stay whole (a run moving
/// file by file would leave the new sweep.csv beside the old report), the user's
/// own file stays, and no staging directory is left.
#[test]
fn a_move_that_cannot_finish_moves_nothing() {
    use std::os::unix::fs::PermissionsExt as _;
    let dir = ACLD.temp_dir("nomove");
    let out = dir.join("out");
    let (code, _, err) = study_into(&out, "50").parts();
    assert_eq!(code, 0, "{err}");
    std::fs::write(out.join("notes.txt"), "mine\n").unwrap();
    let report = out.join("report.md");
    std::fs::set_permissions(&report, std::fs::Permissions::from_mode(0o444)).unwrap();
    let before = snapshot(&out);
    let args = [
        "study",
        "paper-ss",
        "--step",
        "25",
        "--no-sections",
        "--no-strategies",
        "--out",
        out.to_str().unwrap(),
    ];
    refused(&args, &["report.md", "read-only", "nothing was moved"]);
    assert!(snapshot(&out) == before, "the directory changed");
    assert!(hidden(&out).is_empty(), "{:?}", hidden(&out));
    std::fs::set_permissions(&report, std::fs::Permissions::from_mode(0o644)).unwrap();
    std::fs::remove_file(&report).unwrap();
    std::fs::create_dir(&report).unwrap();
    let before = snapshot(&out);
    refused(&args, &["report.md", "directory", "nothing was moved"]);
    assert!(snapshot(&out) == before, "the directory changed");
    assert!(hidden(&out).is_empty(), "{:?}", hidden(&out));
    // Once the way is clear, the new run replaces the old files and keeps the user's.
    std::fs::remove_dir(&report).unwrap();
    let (code, _, err) = ACLD.run(&args).parts();
    assert_eq!(code, 0, "{err}");
    let csv = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 40, "1 to 1000 Hz at 25 Hz");
    assert_eq!(
        std::fs::read_to_string(out.join("notes.txt")).unwrap(),
        "mine\n"
    );
    assert!(out.join("report.md").is_file());
    assert!(hidden(&out).is_empty(), "{:?}", hidden(&out));
    let _ = std::fs::remove_dir_all(&dir);
}

/// Waits until `ready` holds (polling), at most 60 s.
fn wait_for(what: &str, mut ready: impl FnMut() -> bool) {
    let start = std::time::Instant::now();
    while !ready() {
        assert!(
            start.elapsed().as_secs() < 60,
            "timed out waiting for {what}"
        );
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
}

/// SIGINT, SIGTERM or SIGHUP partway through `study` and `reproduce` (as soon as
/// the staging directory exists, and once files are being written into it) ends
/// the run as the signal does and leaves the output directory exactly as it was:
/// the earlier run's files whole and unmixed, the user's own file, no staging
/// directory and no temporary. Without the staging, the new figures would sit
/// beside the old report; without the clean-up, `.acld-run-PID` would stay.
#[test]
fn a_signal_partway_leaves_the_old_files_whole() {
    use std::os::unix::process::ExitStatusExt as _;
    let dir = ACLD.temp_dir("signal");
    let out = dir.join("out");
    let (code, _, err) = study_into(&out, "50").parts();
    assert_eq!(code, 0, "{err}");
    std::fs::write(out.join("notes.txt"), "mine\n").unwrap();
    let before = snapshot(&out);
    let staged = |out: &std::path::Path| {
        std::fs::read_dir(out)
            .unwrap()
            .map(|e| e.unwrap().path())
            .find(|p| {
                p.file_name()
                    .unwrap()
                    .to_string_lossy()
                    .starts_with(".acld-run-")
            })
    };
    let o = out.to_str().unwrap();
    let study = ["study", "paper-ss", "--quiet", "--out", o];
    let reproduce = ["reproduce", "--quiet", "--out", o];
    for (args, signal, files_first) in [
        (&study[..], libc::SIGINT, false),
        (&study[..], libc::SIGTERM, true),
        (&reproduce[..], libc::SIGINT, true),
        (&reproduce[..], libc::SIGHUP, false),
    ] {
        let mut child = ACLD
            .command()
            .args(args)
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        wait_for("the staging directory", || {
            staged(&out).is_some() || child.try_wait().unwrap().is_some()
        });
        if files_first {
            wait_for("a file in the staging directory", || {
                staged(&out).is_some_and(|s| std::fs::read_dir(s).unwrap().count() > 0)
                    || child.try_wait().unwrap().is_some()
            });
        }
        assert!(
            child.try_wait().unwrap().is_none(),
            "{args:?} ended before the signal"
        );
        unsafe {
            libc::kill(child.id() as libc::pid_t, signal);
        }
        let status = child.wait().unwrap();
        assert_eq!(status.signal(), Some(signal), "{args:?}: {status:?}");
        assert!(snapshot(&out) == before, "{args:?}: the directory changed");
        assert!(hidden(&out).is_empty(), "{args:?}: {:?}", hidden(&out));
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// A run interrupted while computing into a new directory leaves no directory.
#[test]
fn a_signal_partway_into_a_new_directory_leaves_none() {
    let dir = ACLD.temp_dir("signal-new");
    let out = dir.join("new");
    let mut child = ACLD
        .command()
        .args([
            "study",
            "paper-ss",
            "--quiet",
            "--out",
            out.to_str().unwrap(),
        ])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    wait_for("the output directory", || {
        out.exists() || child.try_wait().unwrap().is_some()
    });
    assert!(
        child.try_wait().unwrap().is_none(),
        "ended before the signal"
    );
    unsafe {
        libc::kill(child.id() as libc::pid_t, libc::SIGINT);
    }
    child.wait().unwrap();
    assert!(
        !out.exists(),
        "left {:?}",
        std::fs::read_dir(&out).map(|d| d.count())
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// The leftovers of a run killed while moving its files in (SIGKILL, power loss)
/// are reported as a mix and cleared by the next run; a staging directory of a
/// live process is another run writing there, and refused.
#[test]
fn leftovers_of_a_cut_off_move_are_reported_and_a_live_run_refused() {
    let dir = ACLD.temp_dir("leftovers");
    let out = dir.join("out");
    std::fs::create_dir_all(out.join(".acld-moving-4194303")).unwrap();
    std::fs::write(out.join(".acld-moving-4194303").join("report.md"), "x").unwrap();
    let (code, _, err) = study_into(&out, "50").parts();
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("cut off while moving"), "{err}");
    assert!(hidden(&out).is_empty(), "{:?}", hidden(&out));
    // This test's own process is alive.
    let live = out.join(format!(".acld-run-{}", std::process::id()));
    std::fs::create_dir(&live).unwrap();
    let before = snapshot(&out);
    refused(
        &[
            "study",
            "paper-ss",
            "--step",
            "50",
            "--out",
            out.to_str().unwrap(),
        ],
        &["cannot write into", "another acld run"],
    );
    assert!(snapshot(&out) == before);
    assert!(live.is_dir());
    let _ = std::fs::remove_dir_all(&dir);
}

/// A symbolic link as a directory `--out` keeps pointing where it did and its
/// target receives the files; a symbolic link as a file `--out` is written through.
#[test]
fn symbolic_links_as_out_are_written_through() {
    let dir = ACLD.temp_dir("links");
    std::fs::create_dir(dir.join("real")).unwrap();
    std::os::unix::fs::symlink("real", dir.join("link")).unwrap();
    let (code, _, err) = study_into(&dir.join("link"), "50").parts();
    assert_eq!(code, 0, "{err}");
    assert!(std::fs::symlink_metadata(dir.join("link"))
        .unwrap()
        .file_type()
        .is_symlink());
    assert!(dir.join("real").join("report.md").is_file());
    assert!(hidden(&dir.join("real")).is_empty());
    std::fs::write(dir.join("target.csv"), "old\n").unwrap();
    std::os::unix::fs::symlink("target.csv", dir.join("file-link.csv")).unwrap();
    let (code, _, err) = ACLD
        .run(&[
            "sweep",
            "paper-ss",
            "--from",
            "10",
            "--to",
            "30",
            "--step",
            "10",
            "--out",
            dir.join("file-link.csv").to_str().unwrap(),
        ])
        .parts();
    assert_eq!(code, 0, "{err}");
    assert!(std::fs::symlink_metadata(dir.join("file-link.csv"))
        .unwrap()
        .file_type()
        .is_symlink());
    assert!(std::fs::read_to_string(dir.join("target.csv"))
        .unwrap()
        .starts_with("freq [Hz]"));
    let _ = std::fs::remove_dir_all(&dir);
}

/// One frequency is "1 frequency", not "1 frequencies"; two are plural.
#[test]
fn counts_of_one_are_singular() {
    let dir = ACLD.temp_dir("plural");
    let out = dir.join("one.csv");
    let o = out.to_str().unwrap();
    let (code, _, err) = ACLD
        .run(&[
            "sweep", "paper-ss", "--from", "10", "--to", "10.5", "--step", "1", "--out", o,
        ])
        .parts();
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("(1 frequency,"), "{err}");
    let (code, _, err) = ACLD
        .run(&[
            "frf", "paper-ss", "--at", "0.3", "--from", "10", "--to", "11", "--step", "1", "--out",
            o,
        ])
        .parts();
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("(2 frequencies,"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}
