//! The `acld` program end to end: output formats and every error path.

use acld_testkit::cli::{hidden_temporaries, Cli};
use std::process::Command;

/// The program; temporary folders `acld-cli-*`.
const ACLD: Cli = Cli::new(env!("CARGO_BIN_EXE_acld"), "acld-cli");

fn acld(args: &[&str]) -> (i32, String, String) {
    ACLD.run(args).parts()
}

fn assert_clean_error(args: &[&str], needles: &[&str]) {
    let (code, stdout, stderr) = acld(args);
    assert_ne!(code, 0, "{args:?} should fail; stdout: {stdout}");
    assert!(!stderr.contains("panicked"), "{args:?} panicked: {stderr}");
    for n in needles {
        assert!(stderr.contains(n), "{args:?}: expected `{n}` in: {stderr}");
    }
}

fn temp_toml(name: &str, edit: impl Fn(String) -> String) -> std::path::PathBuf {
    let (_, text, _) = acld(&["scenario", "show", "paper-ss"]);
    let path = ACLD.temp_file(&format!("{name}.toml"));
    std::fs::write(&path, edit(text)).unwrap();
    path
}

#[test]
fn scenarios_are_listed_and_shown_as_toml_that_reads_back() {
    let (code, out, _) = acld(&["scenarios"]);
    assert_eq!(code, 0);
    for n in [
        "validation",
        "paper-ss",
        "paper-clamped",
        "paper-cantilever",
    ] {
        assert!(out.contains(n), "{out}");
    }
    let path = temp_toml("roundtrip", |t| t);
    let (code, a, _) = acld(&["modes", path.to_str().unwrap(), "--count", "3", "--json"]);
    let (_, b, _) = acld(&["modes", "paper-ss", "--count", "3", "--json"]);
    assert_eq!(code, 0);
    assert_eq!(a, b);
}

#[test]
fn modes_json_has_the_documented_key() {
    let (code, out, _) = acld(&["modes", "validation", "--count", "2", "--json"]);
    assert_eq!(code, 0);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let f = v["natural_frequencies_hz"].as_array().unwrap();
    assert_eq!(f.len(), 2);
    assert!(f[0].as_f64().unwrap() < f[1].as_f64().unwrap());
}

#[test]
fn eval_json_has_the_documented_keys() {
    let (code, out, err) = acld(&["eval", "paper-ss", "--freq", "60", "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["freq_hz"].as_f64(), Some(60.0));
    for s in ["passive", "paper", "max"] {
        let st = &v["strategies"][s];
        for k in [
            "voltages",
            "loss_factor",
            "kinetic_energy_db",
            "sound_power_db",
        ] {
            assert!(!st[k].is_null(), "strategies.{s}.{k} missing: {st}");
        }
        let volt = &st["voltages"][0];
        for k in ["re", "im", "abs"] {
            assert!(volt[k].is_f64(), "{s}.voltages[0].{k}");
        }
        assert_eq!(st["second_variation_re"].is_null(), s == "passive");
    }
    for k in ["kinetic_energy_db", "sound_power_db"] {
        assert!(v["bare"][k].is_f64());
    }
    assert!(
        v["strategies"]["max"]["loss_factor"].as_f64()
            >= v["strategies"]["passive"]["loss_factor"].as_f64()
    );
    assert_eq!(v["strategies"]["max"]["solver"].as_str(), Some("eigen"));
    assert!(!out.contains("NaN") && !out.contains("inf"));
    // Issue 15: the discretization and an error estimate from a second solve.
    // The default since issue 15: elements of order 8 (an added `order` key
    // beside `elements`), the count used at 60 Hz (it follows the frequency).
    assert_eq!(
        v["discretization"]["method"].as_str(),
        Some("finite-elements")
    );
    let paper_ss = acld::core::scenarios::builtin("paper-ss").unwrap();
    assert_eq!(
        v["discretization"]["elements"].as_u64(),
        Some(acld::core::resolution::elements_at(&paper_ss, 60.0) as u64)
    );
    assert_eq!(acld::core::resolution::elements_at(&paper_ss, 60.0), 2);
    assert_eq!(v["discretization"]["order"].as_u64(), Some(8));
    assert_eq!(v["discretization"]["flexural"].as_u64(), Some(12));
    let e = &v["error_estimate"];
    for k in [
        "passive_loss_factor",
        "max_loss_factor",
        "max_voltages",
        "passive_kinetic_energy_db",
        "reference_error",
    ] {
        let x = e[k].as_f64().unwrap_or(f64::NAN);
        assert!(x.is_finite() && x >= 0.0, "error_estimate.{k} = {x}");
    }
    assert!(e["reference_error"].as_f64().unwrap() < 1e-5);
}

/// The error estimate is honest: the default 12/12 modes miss 1e-4 on the
/// paper-ss max loss factor at 640 Hz (1.7e-2 by independent finite elements,
/// issue 15), which the estimate shows and a warning says; at 48/48 the estimate
/// falls by more than 10x.
#[test]
fn error_estimate_warns_where_the_modes_miss_the_target() {
    let (code, out, err) = acld(&[
        "eval",
        "paper-ss",
        "--freq",
        "640",
        "--json",
        "--no-sound-power",
        "--discretization",
        "modes",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let e12 = v["error_estimate"]["max_loss_factor"].as_f64().unwrap();
    assert!((1e-2..3e-2).contains(&e12), "{e12}");
    assert!(
        err.contains("warning") && err.contains("miss the 1e-4 target"),
        "{err}"
    );
    let (code, out, err) = acld(&[
        "eval",
        "paper-ss",
        "--freq",
        "640",
        "--json",
        "--no-sound-power",
        "--modes-flexural",
        "48",
        "--modes-longitudinal",
        "48",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let e48 = v["error_estimate"]["max_loss_factor"].as_f64().unwrap();
    assert!(e48 < e12 / 10.0, "{e48} vs {e12}");
}

#[test]
fn bad_input_is_refused_clearly() {
    assert_clean_error(
        &["eval", "nope", "--freq", "60"],
        &["unknown scenario `nope`", "paper-ss"],
    );
    assert_clean_error(
        &["eval", "missing.toml", "--freq", "60"],
        &["no such scenario file"],
    );
    assert_clean_error(
        &["eval", "paper-ss", "--freq", "-5"],
        &["--freq", "allowed"],
    );
    assert_clean_error(
        &["eval", "paper-ss", "--freq", "NaN"],
        &["--freq", "allowed"],
    );
    assert_clean_error(
        &["eval", "paper-ss", "--freq", "inf"],
        &["--freq", "allowed"],
    );
    assert_clean_error(
        &["eval", "paper-ss", "--freq", "60", "--modes-flexural", "0"],
        &["`--modes-flexural` = 0", "1 to 128"],
    );
    assert_clean_error(
        &["eval", "paper-ss", "--freq", "60", "--patches", "0.5-0.2"],
        &["`--patches` item 1", "allowed"],
    );
    assert_clean_error(
        &["eval", "paper-ss", "--freq", "60", "--patches", "0.1-1.3"],
        &["`--patches` item 1", "0 <= xi <= 1"],
    );
    assert_clean_error(
        &[
            "eval",
            "paper-ss",
            "--freq",
            "60",
            "--patches",
            "0.1-0.5,0.4-0.6",
        ],
        &["overlap"],
    );
    assert_clean_error(
        &["eval", "paper-ss", "--freq", "60", "--patches", "abc"],
        &["--patches", "START-END"],
    );
    assert_clean_error(
        &["eval", "paper-ss", "--freq", "60", "--solver", "magic"],
        &["unknown solver `magic`", "eigen"],
    );
    assert_clean_error(
        &["eval", "paper-ss", "--freq", "60", "--max-voltage", "-1"],
        &["--max-voltage", "allowed"],
    );
    assert_clean_error(
        &[
            "eval",
            "paper-ss",
            "--freq",
            "60",
            "--patches",
            "0.1-0.3,0.6-0.8",
            "--solver",
            "paper",
        ],
        &["paper", "at most 1 patch"],
    );
    assert_clean_error(
        &["modes", "paper-ss", "--count", "0"],
        &["--count", "allowed"],
    );
    let neg = temp_toml("neg", |t| {
        t.replace("thickness = 0.002286", "thickness = -0.002286")
    });
    assert_clean_error(
        &["eval", neg.to_str().unwrap(), "--freq", "60"],
        &["beam.thickness", "-0.002286", "> 0"],
    );
    let broken = temp_toml("broken", |t| t.replace("[beam]", "[beam"));
    assert_clean_error(&["modes", broken.to_str().unwrap()], &["line"]);
    let unknown = temp_toml("unknown", |t| {
        t.replace("density = 2700.0", "densty = 2700.0")
    });
    assert_clean_error(&["modes", unknown.to_str().unwrap()], &["densty"]);
}

#[test]
fn modes_damped_json_has_the_documented_keys() {
    let (code, out, err) = acld(&[
        "modes",
        "paper-clamped",
        "--count",
        "3",
        "--damped",
        "--json",
        "--patches",
        "0.1-0.3,0.6-0.8",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let nat = v["natural_frequencies_hz"].as_array().unwrap();
    let damped = v["damped_modes"].as_array().unwrap();
    assert_eq!(nat.len(), 3);
    assert_eq!(damped.len(), 3);
    let mut last = 0.0;
    for (d, f) in damped.iter().zip(nat) {
        let fd = d["freq_hz"].as_f64().unwrap();
        assert!(fd > last, "sorted by frequency");
        last = fd;
        // Light-to-moderate damping: damped and undamped frequencies within 5 %.
        assert!((fd / f.as_f64().unwrap() - 1.0).abs() < 0.05);
        let (eta, mse) = (
            d["loss_factor"].as_f64().unwrap(),
            d["mse_loss_factor"].as_f64().unwrap(),
        );
        assert!(eta > 0.0 && mse > 0.0 && (mse / eta - 1.0).abs() < 0.3);
    }
}

// ---------------------------------------------------------------------------
// Issue 14: nothing clobbered, nothing lost, nothing silent
// ---------------------------------------------------------------------------

fn acld_in(dir: &std::path::Path, args: &[&str]) -> (i32, String, String) {
    ACLD.run_in(dir, args).parts()
}

fn temp_dir(tag: &str) -> std::path::PathBuf {
    ACLD.temp_dir(tag)
}

/// The paper-ss TOML with `edit` applied, written to `dir/name`.
fn scenario_file(dir: &std::path::Path, name: &str, edit: impl Fn(String) -> String) -> String {
    let (_, text, _) = acld(&["scenario", "show", "paper-ss"]);
    let p = dir.join(name);
    std::fs::write(&p, edit(text)).unwrap();
    p.to_str().unwrap().to_string()
}

const SHORT: [&str; 5] = ["--from", "1", "--to", "3", "--no-sound-power"];

/// Item 1: `--out -` is standard output; a symbolic link stays a link (its target is
/// written); a FIFO stays a FIFO (its reader gets the CSV); a character device
/// stays a device.
#[test]
fn special_outputs_are_written_in_place_and_dash_is_stdout() {
    use std::os::unix::fs::FileTypeExt as _;
    let dir = temp_dir("special");
    let mut args = vec!["sweep", "paper-ss", "--out", "-"];
    args.extend(SHORT);
    let (code, out, err) = acld_in(&dir, &args);
    assert_eq!(code, 0, "{err}");
    assert!(out.starts_with("freq [Hz],"), "{out}");
    assert_eq!(out.lines().count(), 6, "{out}");
    assert!(!dir.join("-").exists(), "a file named `-` was created");
    let (code, out, err) = acld_in(
        &dir,
        &["frf", "paper-ss", "--at", "0.5", "--to", "3", "--out", "-"],
    );
    assert_eq!(code, 0, "{err}");
    assert!(out.starts_with("freq [Hz],status"), "{out}");

    // A symbolic link: kept, its target replaced.
    std::fs::write(dir.join("target.csv"), "old").unwrap();
    std::os::unix::fs::symlink("target.csv", dir.join("link.csv")).unwrap();
    let mut args = vec!["sweep", "paper-ss", "--out", "link.csv"];
    args.extend(SHORT);
    let (code, _, err) = acld_in(&dir, &args);
    assert_eq!(code, 0, "{err}");
    let m = std::fs::symlink_metadata(dir.join("link.csv")).unwrap();
    assert!(
        m.file_type().is_symlink(),
        "the link was replaced by a file"
    );
    let text = std::fs::read_to_string(dir.join("target.csv")).unwrap();
    assert!(
        text.starts_with("freq [Hz],") && text.lines().count() == 6,
        "{text}"
    );

    // A FIFO with a reader: kept, the reader gets every row.
    let fifo = dir.join("pipe.csv");
    assert!(Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap()
        .success());
    let reader = {
        let fifo = fifo.clone();
        std::thread::spawn(move || std::fs::read_to_string(fifo).unwrap())
    };
    let mut args = vec!["sweep", "paper-ss", "--out", "pipe.csv"];
    args.extend(SHORT);
    let (code, _, err) = acld_in(&dir, &args);
    assert_eq!(code, 0, "{err}");
    let got = reader.join().unwrap();
    assert!(
        got.starts_with("freq [Hz],") && got.lines().count() == 6,
        "{got}"
    );
    assert!(std::fs::symlink_metadata(&fifo)
        .unwrap()
        .file_type()
        .is_fifo());
    assert!(hidden_temporaries(&dir).is_empty());

    // /dev/null stays a character device (only root could replace it).
    let mut args = vec!["sweep", "paper-ss", "--out", "/dev/null"];
    args.extend(SHORT);
    let (code, _, err) = acld(&args);
    assert_eq!(code, 0, "{err}");
    let m = std::fs::symlink_metadata("/dev/null").unwrap();
    assert!(
        m.file_type().is_char_device(),
        "/dev/null is no longer a device"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Item 1: `/dev/stdout` and `/dev/stderr` are the open descriptors, whatever they
/// are: a pipe (whose `/proc/self/fd` link names no path) gets the rows, and a file
/// opened for appending (`>> log.csv`) keeps what it held. `--out -` on the
/// commands that print a summary leaves standard output to the result alone.
#[test]
fn standard_descriptors_as_out_are_written_in_place() {
    let dir = temp_dir("descriptors");
    let sweep = |out: &'static str| {
        let mut a = vec!["sweep", "paper-ss", "--out", out];
        a.extend(SHORT);
        a
    };
    // A pipe on standard output.
    let (code, out, err) = acld(&sweep("/dev/stdout"));
    assert_eq!(code, 0, "{err}");
    assert!(
        out.starts_with("freq [Hz],") && out.lines().count() == 6,
        "{out}"
    );
    // A pipe on standard error: the rows among the notes.
    let (code, _, err) = acld(&sweep("/dev/stderr"));
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("freq [Hz],"), "{err}");
    // A file opened for appending on standard output: the old line stays first.
    let log = dir.join("log.csv");
    std::fs::write(&log, "old line\n").unwrap();
    let f = std::fs::OpenOptions::new().append(true).open(&log).unwrap();
    let status = ACLD
        .command()
        .args(sweep("/dev/stdout"))
        .stdout(std::process::Stdio::from(f))
        .stderr(std::process::Stdio::null())
        .status()
        .unwrap();
    assert!(status.success());
    let text = std::fs::read_to_string(&log).unwrap();
    assert!(text.starts_with("old line\nfreq [Hz],"), "{text}");
    assert_eq!(text.lines().count(), 7, "{text}");
    assert!(hidden_temporaries(&dir).is_empty());

    // material fit and show with `--out -`: standard output is the TOML (it reads
    // back) and the SVG, with no "fitted"/"wrote" lines after them.
    let data = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/examples/materials/isd112-eq24-table.csv"
    );
    let (code, toml, err) = acld_in(
        &dir,
        &[
            "material",
            "fit",
            data,
            "--model",
            "fractional",
            "--out",
            "-",
        ],
    );
    assert_eq!(code, 0, "{err}");
    assert!(
        !toml.contains("wrote") && !toml.contains("fitted "),
        "{toml}"
    );
    assert!(err.contains("rms log residual"), "{err}");
    let m = dir.join("fit.toml");
    std::fs::write(&m, &toml).unwrap();
    let (code, _, err) = acld(&["material", "show", m.to_str().unwrap(), "--freq", "100"]);
    assert_eq!(
        code, 0,
        "the TOML on standard output does not read back: {err}"
    );
    let (code, svg, err) = acld_in(
        &dir,
        &["material", "show", m.to_str().unwrap(), "--out", "-"],
    );
    assert_eq!(code, 0, "{err}");
    assert!(
        svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"),
        "{}",
        &svg[svg.len().saturating_sub(200)..]
    );
    assert!(!dir.join("-").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

/// Items 4 and 10: rows are written as they are computed (the hidden temporary
/// grows during a long sweep), and SIGTERM or SIGINT removes it; the target is
/// never created.
#[test]
fn a_signal_removes_the_hidden_temporary_of_a_streamed_sweep() {
    for signal in ["-TERM", "-INT"] {
        let dir = temp_dir(&format!("signal{signal}"));
        let mut child = ACLD
            .command()
            .args([
                "sweep",
                "paper-ss",
                "--points",
                "10000000",
                "--no-sound-power",
                "--out",
                "long.csv",
            ])
            .current_dir(&dir)
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        // Wait until rows have reached the temporary (a 10-million-point sweep would
        // take many minutes to hold in memory first).
        let mut seen = false;
        for _ in 0..1200 {
            let grown = hidden_temporaries(&dir)
                .iter()
                .any(|n| std::fs::metadata(dir.join(n)).is_ok_and(|m| m.len() > 100_000));
            if grown {
                seen = true;
                break;
            }
            std::thread::sleep(std::time::Duration::from_millis(50));
        }
        if !seen {
            let _ = child.kill();
        }
        assert!(
            seen,
            "no growing temporary within 60 s: rows are not streamed"
        );
        let ok = Command::new("kill")
            .args([signal, &child.id().to_string()])
            .status()
            .unwrap();
        assert!(ok.success());
        let status = child.wait().unwrap();
        assert!(!status.success());
        assert_eq!(hidden_temporaries(&dir), Vec::<String>::new(), "{signal}");
        assert!(!dir.join("long.csv").exists());
        let _ = std::fs::remove_dir_all(&dir);
    }
}

/// Item 7: a point force at a support and no pressure: the error says the load
/// excites nothing, and no file is written.
#[test]
fn a_load_at_a_support_is_said_to_excite_nothing() {
    let dir = temp_dir("load");
    let path = scenario_file(&dir, "support.toml", |t| {
        t.replace(
            "[excitation]\npressure = 1.0",
            "[excitation]\npressure = 0.0\n\n[[excitation.point_force]]\nat = 1.0\nforce = 1.0",
        )
    });
    assert_clean_error(
        &["eval", &path, "--freq", "60"],
        &["excites nothing", "xi = 1"],
    );
    let out = dir.join("s.csv");
    assert_clean_error(
        &["sweep", &path, "--to", "3", "--out", out.to_str().unwrap()],
        &["excites nothing"],
    );
    assert!(!out.exists());
    // Off the support the same force is a load.
    let off = scenario_file(&dir, "off.toml", |t| {
        t.replace(
            "[excitation]\npressure = 1.0",
            "[excitation]\npressure = 0.0\n\n[[excitation.point_force]]\nat = 0.9\nforce = 1.0",
        )
    });
    let (code, _, err) = acld(&["eval", &off, "--freq", "60"]);
    assert_eq!(code, 0, "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The simply supported paper beam's `n`-th natural frequency, Euler-Bernoulli.
fn host_frequency_ss(n: f64) -> f64 {
    let (a, h, e, rho) = (0.261f64, 0.002286f64, 7.1e10f64, 2700.0f64);
    (n * std::f64::consts::PI).powi(2) / (2.0 * std::f64::consts::PI * a * a)
        * (e * h * h / (12.0 * rho)).sqrt()
}

/// Item 8: beyond the highest retained flexural mode (closed form for the host
/// beam) a warning gives the estimate; below it, or with more modes, none.
#[test]
fn frequencies_beyond_the_basis_are_warned() {
    let f12 = host_frequency_ss(12.0);
    let modes = ["--discretization", "modes"];
    let (code, _, err) = acld(&[
        "eval",
        "paper-ss",
        "--freq",
        "1e6",
        "--no-sound-power",
        modes[0],
        modes[1],
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("warning") && err.contains("beyond"), "{err}");
    let shown = format!("{:.1}", f12);
    assert!(err.contains(&shown), "estimate {shown} Hz not in: {err}");
    let at = format!("{}", 1.5 * f12);
    let (_, _, err) = acld(&[
        "eval",
        "paper-ss",
        "--freq",
        &at,
        "--no-sound-power",
        modes[0],
        modes[1],
    ]);
    assert!(err.contains("beyond"), "{err}");
    let (_, _, err) = acld(&[
        "eval",
        "paper-ss",
        "--freq",
        &at,
        "--no-sound-power",
        "--modes-flexural",
        "24",
    ]);
    assert!(!err.contains("beyond"), "24 modes reach 4 f12: {err}");
    let (_, _, err) = acld(&["eval", "paper-ss", "--freq", "100"]);
    assert!(!err.contains("beyond"), "{err}");
}

/// Item 9: the bare beam takes the scenario's beam.loss_factor when above zero and
/// says so; at the bare beam's first natural frequency (closed form) its kinetic
/// energy falls by 20 log10(0.05 / 1e-3) = 34 dB against the default 1e-3.
#[test]
fn the_bare_beam_uses_the_scenarios_loss_factor() {
    let dir = temp_dir("bare");
    let damped = scenario_file(&dir, "damped.toml", |t| {
        t.replace(
            "loss_factor = 0.0       # eta_b",
            "loss_factor = 0.05       # eta_b",
        )
    });
    let f1 = format!("{}", host_frequency_ss(1.0));
    let bare = |path: &str| {
        let (code, out, err) = acld(&["eval", path, "--freq", &f1, "--json", "--no-sound-power"]);
        assert_eq!(code, 0, "{err}");
        let v: serde_json::Value = serde_json::from_str(&out).unwrap();
        v["bare"].clone()
    };
    let (d, u) = (bare(&damped), bare("paper-ss"));
    assert_eq!(d["loss_factor"].as_f64(), Some(0.05), "{d}");
    assert_eq!(d["loss_factor_source"].as_str(), Some("beam.loss_factor"));
    assert_eq!(u["loss_factor"].as_f64(), Some(1e-3), "{u}");
    assert_eq!(u["loss_factor_source"].as_str(), Some("default"));
    let drop = u["kinetic_energy_db"].as_f64().unwrap() - d["kinetic_energy_db"].as_f64().unwrap();
    let expected = 20.0 * (0.05f64 / 1e-3).log10();
    assert!(
        (drop - expected).abs() < 0.5,
        "drop {drop} dB, expected {expected}"
    );
    let (_, out, _) = acld(&["eval", &damped, "--freq", "60"]);
    assert!(out.contains("eta_b = 0.05 scenario"), "{out}");
    let (_, out, _) = acld(&["eval", "paper-ss", "--freq", "60"]);
    assert!(out.contains("eta_b = 0.001 default"), "{out}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Item 10: absurd sizes are refused naming the flag and the limit; figures of long
/// curves are decimated keeping the extremes.
#[test]
fn absurd_sizes_are_refused_and_long_curves_decimated() {
    assert_clean_error(
        &[
            "sweep",
            "paper-ss",
            "--points",
            "20000000",
            "--out",
            "/dev/null",
        ],
        &["--points", "10000000"],
    );
    assert_clean_error(
        &["sweep", "paper-ss", "--step", "1e-6", "--out", "/dev/null"],
        &["--step", "10000000"],
    );
    let dir = temp_dir("repro");
    assert_clean_error(
        &[
            "reproduce",
            "--step",
            "0.001",
            "--out",
            dir.to_str().unwrap(),
        ],
        &["--step", "100000", "allowed"],
    );
    assert_eq!(
        std::fs::read_dir(&dir).unwrap().count(),
        0,
        "reproduce wrote files"
    );
    let n = 1_000_000;
    let pts: Vec<(f64, Option<f64>)> = (0..n)
        .map(|i| {
            let x = i as f64;
            let y = if i == 123_457 {
                1e3
            } else if i == 765_431 {
                -1e3
            } else {
                (x * 1e-3).sin()
            };
            (x, if i == 500_000 { None } else { Some(y) })
        })
        .collect();
    let d = acld::plots::decimate(&pts);
    assert!(d.len() <= acld::plots::MAX_DRAWN + 1, "{}", d.len());
    assert!(d.iter().any(|p| p.1 == Some(1e3)) && d.iter().any(|p| p.1 == Some(-1e3)));
    assert!(d.iter().any(|p| p.1.is_none()), "the gap is kept");
    assert_eq!((d[0].0, d[d.len() - 1].0), (0.0, (n - 1) as f64));
    assert!(d.windows(2).all(|w| w[0].0 < w[1].0));
    let _ = std::fs::remove_dir_all(&dir);
}

/// Item 11: `--quiet` leaves stderr empty; piped stderr never carries a bar; on a
/// terminal (a pty from `script`) a run longer than a second shows one.
#[test]
fn progress_only_on_a_terminal_and_never_with_quiet() {
    let mut args = vec!["sweep", "paper-ss", "--out", "/dev/null", "--quiet"];
    args.extend(SHORT);
    let (code, _, err) = acld(&args);
    assert_eq!(code, 0);
    assert_eq!(err, "", "--quiet");
    // Two patches: the paper's rule is unsupported at every frequency; the note
    // saying so is a note (the status column has it), left out with --quiet too.
    args.extend(["--patches", "0.1-0.3,0.6-0.8"]);
    let (code, _, err) = acld(&args);
    assert_eq!(code, 0);
    assert_eq!(err, "", "--quiet with two patches");
    let (code, _, err) = acld(&[
        "sweep",
        "paper-ss",
        "--points",
        "60000",
        "--no-sound-power",
        "--out",
        "/dev/null",
    ]);
    assert_eq!(code, 0);
    assert!(
        !err.contains('\r') && !err.contains("=>") && !err.contains("[="),
        "{err}"
    );
    if Command::new("script").arg("--version").output().is_err() {
        return;
    }
    let bin = env!("CARGO_BIN_EXE_acld");
    let pty = |extra: &str| {
        let cmd = format!(
            "{bin} sweep paper-ss --points 150000 --no-sound-power --out /dev/null {extra}"
        );
        let out = Command::new("script")
            .args(["-qec", &cmd, "/dev/null"])
            .output()
            .unwrap();
        String::from_utf8_lossy(&out.stdout).into_owned()
    };
    let shown = pty("");
    assert!(
        shown.contains("/150000 frequencies"),
        "no bar on a terminal: {shown}"
    );
    let hidden = pty("--quiet");
    assert!(
        !hidden.contains("frequencies"),
        "a bar with --quiet: {hidden}"
    );
}

/// Item 12: overrides are named by their flag, numbers are readable, odd scenario
/// paths say what they are, `modes` hints when the fixed point does not settle,
/// and patches are numbered from 1.
#[test]
fn messages_name_the_flag_the_file_kind_and_patches_from_one() {
    let e = |extra: &[&str], needles: &[&str]| {
        let mut args = vec!["eval", "paper-ss", "--freq", "60"];
        args.extend(extra);
        assert_clean_error(&args, needles);
        let (_, _, err) = acld(&args);
        assert!(
            !err.contains("patch[0]") && !err.contains("modes.flexural ="),
            "{err}"
        );
    };
    e(
        &["--max-voltage", "1e300"],
        &["`--max-voltage` = 1e300", "1e9"],
    );
    e(
        &["--modes-flexural", "0"],
        &["`--modes-flexural` = 0", "1 to 128"],
    );
    e(
        &["--modes-longitudinal", "129"],
        &["`--modes-longitudinal` = 129"],
    );
    e(
        &["--patches", "0.1-0.3,0.5-0.2"],
        &["`--patches` item 2", "allowed"],
    );
    let dir = temp_dir("messages");
    let huge = scenario_file(&dir, "huge.toml", |t| {
        t.replace("thickness = 0.002286", "thickness = 1e308")
    });
    let (_, _, err) = acld(&["eval", &huge, "--freq", "60"]);
    assert!(
        err.contains("= 1e308;") && !err.contains("00000000000"),
        "{err}"
    );
    let second = scenario_file(&dir, "second.toml", |t| {
        let patch = &t[t.find("[[patch]]").unwrap()..t.find("# Primary").unwrap()];
        let two = patch
            .replace("start = 0.3", "start = 0.8")
            .replace("end = 0.7", "end = 0.9");
        let two = two.replace("thickness = 0.00025", "thickness = -1.0");
        t.replace("# Primary", &format!("{two}# Primary"))
    });
    assert_clean_error(
        &["eval", &second, "--freq", "60"],
        &["`patch[2].viscoelastic.thickness`"],
    );
    assert_clean_error(
        &["eval", "paper-ss", "--freq", "60", "--patches", "0.5-0.2"],
        &["`--patches` item 1"],
    );
    assert_clean_error(
        &["eval", dir.to_str().unwrap(), "--freq", "60"],
        &["is a directory"],
    );
    assert_clean_error(
        &["eval", "/dev/zero", "--freq", "60"],
        &["is a character device"],
    );
    let fifo = dir.join("pipe.toml");
    assert!(Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap()
        .success());
    assert_clean_error(
        &["eval", fifo.to_str().unwrap(), "--freq", "60"],
        &["is a FIFO"],
    );
    let lp = dir.join("loop.toml");
    std::os::unix::fs::symlink("loop.toml", &lp).unwrap();
    assert_clean_error(
        &["eval", lp.to_str().unwrap(), "--freq", "60"],
        &["loop of symbolic links"],
    );
    let list: Vec<String> = (0..16)
        .map(|i| {
            format!(
                "{:.3}-{:.3}",
                0.01 + 0.06 * i as f64,
                0.06 + 0.06 * i as f64
            )
        })
        .collect();
    let (code, _, err) = acld(&["modes", "paper-ss", "--patches", &list.join(",")]);
    if code != 0 {
        assert!(err.contains("hint:") && err.contains("16 patch"), "{err}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// Item 13: an embedded name wins over a file of that name (`./NAME` reads the
/// file), and stderr says which was loaded.
#[test]
fn embedded_names_win_and_the_loaded_scenario_is_named() {
    let dir = temp_dir("shadow");
    scenario_file(&dir, "paper-ss", |t| {
        t.replace("length = 0.261", "length = 0.5")
    });
    let (code, emb, err) = acld_in(&dir, &["modes", "paper-ss", "--count", "1", "--json"]);
    assert_eq!(code, 0, "{err}");
    assert!(
        err.contains("embedded `paper-ss`") && err.contains("./paper-ss"),
        "{err}"
    );
    let (code, file, err) = acld_in(&dir, &["modes", "./paper-ss", "--count", "1", "--json"]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("scenario: file ./paper-ss"), "{err}");
    let f = |s: &str| {
        let v: serde_json::Value = serde_json::from_str(s).unwrap();
        v["natural_frequencies_hz"][0].as_f64().unwrap()
    };
    // Twice the length: about a quarter of the first natural frequency.
    let ratio = f(&file) / f(&emb);
    assert!((0.2..0.35).contains(&ratio), "{ratio}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Item 15: frf has --points/--log; sweep and frf write JSON with the same numbers
/// as their CSV; --solver help lists the values and the range flags their defaults;
/// an empty --strategies and --at without min-disp are refused; frf at a support
/// warns; the [sweep] table takes points and log.
#[test]
fn one_vocabulary_across_commands() {
    let (code, csv, err) = acld(&[
        "frf", "paper-ss", "--at", "0.5", "--from", "10", "--to", "1000", "--points", "3", "--log",
        "--out", "-",
    ]);
    assert_eq!(code, 0, "{err}");
    let f: Vec<f64> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap().parse().unwrap())
        .collect();
    assert_eq!(f.len(), 3);
    assert!((f[1] - 100.0).abs() < 1e-9, "{f:?}");
    let (code, json, err) = acld(&[
        "frf", "paper-ss", "--at", "0.5", "--from", "10", "--to", "1000", "--points", "3", "--log",
        "--out", "-", "--format", "json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    let a = v.as_array().unwrap();
    assert_eq!(a.len(), 3);
    let abs: f64 = csv
        .lines()
        .nth(2)
        .unwrap()
        .split(',')
        .nth(2)
        .unwrap()
        .parse()
        .unwrap();
    assert_eq!(a[1]["w_per_v_abs"].as_f64(), Some(abs));

    let (code, json, err) = acld(&[
        "sweep", "paper-ss", "--from", "60", "--to", "61", "--out", "-", "--format", "json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    let (_, one, _) = acld(&["eval", "paper-ss", "--freq", "60", "--json"]);
    let mut one: serde_json::Value = serde_json::from_str(&one).unwrap();
    // eval alone adds its discretization error estimate (a second solve).
    for k in ["discretization", "error_estimate"] {
        assert!(one.as_object_mut().unwrap().remove(k).is_some(), "{k}");
    }
    assert_eq!(v.as_array().unwrap().len(), 3);
    assert_eq!(v[0], one, "a sweep's JSON row is the eval document");

    let (_, help, _) = acld(&["sweep", "--help"]);
    for needle in [
        "newton",
        "dual",
        "clarabel",
        "paper",
        "default: the scenario's sweep.from_hz",
        "sweep.to_hz",
        "sweep.step_hz",
        "--format",
    ] {
        assert!(help.contains(needle), "`{needle}` not in sweep --help");
    }
    let (_, help, _) = acld(&["frf", "--help"]);
    for needle in ["--points", "--log", "sweep.from_hz", "--format"] {
        assert!(help.contains(needle), "`{needle}` not in frf --help");
    }
    assert_clean_error(
        &["eval", "paper-ss", "--freq", "60", "--strategies", ""],
        &["`--strategies` is empty"],
    );
    assert_clean_error(
        &["eval", "paper-ss", "--freq", "60", "--at", "0.5"],
        &["`--at`", "min-disp"],
    );
    let (code, _, err) = acld(&[
        "frf",
        "paper-ss",
        "--at",
        "1",
        "--to",
        "3",
        "--out",
        "/dev/null",
    ]);
    assert_eq!(code, 0);
    assert!(err.contains("support"), "{err}");
    let (_, _, err) = acld(&[
        "frf",
        "paper-cantilever",
        "--at",
        "1",
        "--to",
        "3",
        "--out",
        "/dev/null",
    ]);
    assert!(
        !err.contains("support"),
        "the cantilever's tip is free: {err}"
    );

    let dir = temp_dir("vocab");
    let path = scenario_file(&dir, "pts.toml", |t| {
        t.replace("[sweep]", "[sweep]\npoints = 3\nlog = true")
    });
    let (code, out, err) = acld(&[
        "sweep",
        &path,
        "--from",
        "10",
        "--to",
        "1000",
        "--no-sound-power",
        "--out",
        "-",
    ]);
    assert_eq!(code, 0, "{err}");
    let f: Vec<&str> = out
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap())
        .collect();
    assert_eq!(f.len(), 3, "{out}");
    assert!((f[1].parse::<f64>().unwrap() - 100.0).abs() < 1e-9, "{f:?}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Item 16: --to is included or a note says where the steps end, frequencies carry no float noise, a one-frequency
/// range with several points is refused, and the eval table lines up for two
/// patches and prints small loss factors with their digits.
#[test]
fn grids_end_on_to_without_noise_and_tables_line_up() {
    let freqs = |extra: &[&str]| {
        let mut args = vec!["sweep", "paper-ss", "--no-sound-power", "--out", "-"];
        args.extend(extra);
        let (code, out, err) = acld(&args);
        assert_eq!(code, 0, "{err}");
        out.lines()
            .skip(1)
            .map(|l| l.split(',').next().unwrap().to_string())
            .collect::<Vec<_>>()
    };
    // --to is included when the steps land on it; otherwise a note says where they end.
    assert_eq!(
        freqs(&["--from", "1", "--to", "2", "--step", "0.3"]),
        ["1", "1.3", "1.6", "1.9"]
    );
    let (_, _, err) = acld(&[
        "sweep",
        "paper-ss",
        "--from",
        "1",
        "--to",
        "2",
        "--step",
        "0.3",
        "--out",
        "/dev/null",
    ]);
    assert!(
        err.contains("do not land on --to = 2 Hz") && err.contains("is 1.9 Hz"),
        "{err}"
    );
    let (_, help, _) = acld(&["sweep", "--help"]);
    assert!(help.contains("when the steps land on it"), "{help}");
    let tenth = freqs(&["--from", "1", "--to", "2", "--step", "0.1"]);
    let want: Vec<String> = (10..=20).map(|i| format!("{}", i as f64 / 10.0)).collect();
    assert_eq!(tenth, want);
    let pts = freqs(&["--from", "1", "--to", "2", "--points", "11"]);
    assert_eq!(pts, want);
    assert_clean_error(
        &[
            "sweep",
            "paper-ss",
            "--from",
            "100",
            "--to",
            "100",
            "--points",
            "5",
            "--out",
            "/dev/null",
        ],
        &["--points", "--to > --from"],
    );
    // At 1 MHz the passive loss factor is about 1e-10 (beyond the basis, but a number).
    let args = [
        "eval",
        "paper-ss",
        "--freq",
        "1e6",
        "--no-sound-power",
        "--patches",
        "0.05-0.25,0.55-0.75",
    ];
    let (code, out, err) = acld(&args);
    assert_eq!(code, 0, "{err}");
    let lines: Vec<&str> = out
        .lines()
        .filter(|l| !l.starts_with("max by"))
        .filter(|l| {
            ["strategy", "passive", "max ", "bare"]
                .iter()
                .any(|k| l.starts_with(k))
        })
        .collect();
    assert_eq!(lines.len(), 4, "{out}");
    let widths: Vec<usize> = lines.iter().map(|l| l.chars().count()).collect();
    assert!(widths.windows(2).all(|w| w[0] == w[1]), "misaligned: {out}");
    let end = lines[0].find("loss factor").unwrap() + "loss factor".len();
    let shown: f64 = lines[1][..end]
        .split_whitespace()
        .last()
        .unwrap()
        .parse()
        .unwrap();
    let mut json_args = args.to_vec();
    json_args.push("--json");
    let (_, json, _) = acld(&json_args);
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    let eta = v["strategies"]["passive"]["loss_factor"].as_f64().unwrap();
    assert!(eta < 1e-3, "{eta}");
    assert!(
        (shown / eta - 1.0).abs() < 1e-4,
        "passive eta {eta} shown as {shown}: {out}"
    );
    assert!(!out.contains(" 0.00000 "), "{out}");
}

/// `acld sensitivity`: JSON keys, the bare-beam-free closed form on pressure (KE ~ p^2),
/// the slide CSV at the two positions, and bad flags.
#[test]
fn sensitivity_command() {
    let out = ACLD
        .command()
        .args(["sensitivity", "paper-ss", "--freq", "100", "--json"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["at"]["freq_hz"], 100.0);
    let keys: Vec<&str> = v["quantities"]
        .as_array()
        .unwrap()
        .iter()
        .map(|q| q["key"].as_str().unwrap())
        .collect();
    assert_eq!(
        keys,
        [
            "f1_hz",
            "f2_hz",
            "f3_hz",
            "eta_passive",
            "eta_max",
            "v_max_abs",
            "ke_passive_db",
            "sound_power_passive_db"
        ]
    );
    let p = v["inputs"]
        .as_array()
        .unwrap()
        .iter()
        .find(|i| i["key"] == "excitation.pressure")
        .unwrap();
    let s = p["effects"]["ke_passive_db"]["elasticity"]
        .as_f64()
        .unwrap();
    assert!((s - 2.0).abs() < 1e-6, "{s}");
    let out = ACLD
        .command()
        .args([
            "sensitivity",
            "validation",
            "--slide",
            "--slide-step",
            "0.1",
        ])
        .output()
        .unwrap();
    assert!(out.status.success());
    let csv = String::from_utf8(out.stdout).unwrap();
    assert!(
        csv.starts_with("start_xi,end_xi,f1_hz,f2_hz\n0,0.4,28.9"),
        "{csv}"
    );
    assert!(csv.contains("\n0.3,0.7,25.3"), "{csv}");
    for bad in [
        vec!["sensitivity", "paper-ss"],
        vec!["sensitivity", "paper-ss", "--freq", "-5"],
        vec!["sensitivity", "paper-ss", "--band", "500-20"],
        vec!["sensitivity", "paper-ss", "--freq", "100", "--of", "nope"],
        vec!["sensitivity", "paper-ss", "--freq", "100", "--step", "0"],
        vec![
            "sensitivity",
            "paper-ss",
            "--freq",
            "100",
            "--range-percent",
            "100",
        ],
    ] {
        let out = ACLD.command().args(&bad).output().unwrap();
        assert!(!out.status.success(), "{bad:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.lines().any(|l| l.starts_with("error:")) && !err.contains("panicked"),
            "{bad:?}: {err}"
        );
    }
}
