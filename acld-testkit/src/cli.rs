//! One runner for the command-line tests: run the program with arguments, get
//! its status and output, or check that it refuses them cleanly; fresh
//! temporary folders named after the test file; a quick sweep that writes a file.
//!
//! A test file names its program once, from Cargo's `CARGO_BIN_EXE_<name>`:
//! ```ignore
//! const ACLD: Cli = Cli::new(env!("CARGO_BIN_EXE_acld"), "acld-cli");
//! let (code, stdout, stderr) = ACLD.run(&["scenarios"]).parts();
//! ```

use std::path::{Path, PathBuf};
use std::process::Command;

/// A sweep of three rows (10, 20 and 30 Hz on paper-ss, no sound power): the
/// quick run the output tests write with (`--out` and any flag go after it).
pub const THREE_ROW_SWEEP: [&str; 9] = [
    "sweep",
    "paper-ss",
    "--from",
    "10",
    "--to",
    "30",
    "--step",
    "10",
    "--no-sound-power",
];

/// A program under test and the prefix of the temporary folders its tests use.
#[derive(Clone, Copy, Debug)]
pub struct Cli {
    exe: &'static str,
    prefix: &'static str,
}

/// One finished run: the exit code (-1 when ended by a signal) and the output
/// (read lossily as UTF-8).
#[derive(Clone, Debug)]
pub struct Run {
    /// The exit code, -1 when the process was ended by a signal.
    pub code: i32,
    /// Standard output.
    pub stdout: String,
    /// Standard error.
    pub stderr: String,
}

impl Run {
    /// `(code, stdout, stderr)`.
    pub fn parts(self) -> (i32, String, String) {
        (self.code, self.stdout, self.stderr)
    }

    /// `(success, stdout, stderr)`.
    pub fn success_parts(self) -> (bool, String, String) {
        (self.code == 0, self.stdout, self.stderr)
    }
}

impl Cli {
    /// The program at `exe`; temporary folders start with `prefix`.
    pub const fn new(exe: &'static str, prefix: &'static str) -> Self {
        Self { exe, prefix }
    }

    /// A command for the program, for the tests that need more than
    /// [`Cli::run`] (environment, standard input, signals).
    pub fn command(&self) -> Command {
        Command::new(self.exe)
    }

    /// Runs the program with `args` in the current folder.
    pub fn run(&self, args: &[&str]) -> Run {
        finished(self.command().args(args))
    }

    /// Runs the program with `args` in `dir`.
    pub fn run_in(&self, dir: &Path, args: &[&str]) -> Run {
        finished(self.command().args(args).current_dir(dir))
    }

    /// Runs the program with `args`, which it must refuse cleanly: a non-zero
    /// exit, no panic, and an `error:` line holding every one of `needles`.
    /// Returns the standard output (for a test that wants nothing printed first).
    pub fn refused(&self, args: &[&str], needles: &[&str]) -> String {
        let Run {
            code,
            stdout,
            stderr,
        } = self.run(args);
        assert_ne!(code, 0, "{args:?} should fail; stdout: {stdout}");
        assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
        let line = stderr
            .lines()
            .find(|l| l.starts_with("error:"))
            .unwrap_or_else(|| panic!("{args:?}: no error line in {stderr}"));
        for n in needles {
            assert!(line.contains(n), "{args:?}: expected `{n}` in: {line}");
        }
        stdout
    }

    /// A fresh, empty folder `<tmp>/<prefix>-<tag>-<pid>` (emptied if it exists).
    pub fn temp_dir(&self, tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("{}-{tag}-{}", self.prefix, std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).expect("create a temporary folder");
        d
    }

    /// The path `name` in this file's shared folder `<tmp>/<prefix>-<pid>`
    /// (created, never emptied; the file itself is not touched).
    pub fn temp_file(&self, name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("{}-{}", self.prefix, std::process::id()));
        std::fs::create_dir_all(&d).expect("create a temporary folder");
        d.join(name)
    }
}

/// The hidden temporaries (`.NAME.tmp-PID[-N]`) of unfinished writes in `dir`:
/// what a failed or interrupted run must not leave behind.
pub fn hidden_temporaries(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .expect("read the folder")
        .map(|e| {
            e.expect("a folder entry")
                .file_name()
                .to_string_lossy()
                .into_owned()
        })
        .filter(|n| n.starts_with('.') && n.contains(".tmp-"))
        .collect()
}

fn finished(cmd: &mut Command) -> Run {
    let out = cmd.output().expect("run the program under test");
    Run {
        code: out.status.code().unwrap_or(-1),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    }
}
