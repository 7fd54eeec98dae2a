//! The `acld` program end to end: output formats and every error path.

use std::process::Command;

fn acld(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_acld"))
        .args(args)
        .output()
        .expect("run acld");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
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
    let path = std::env::temp_dir().join(format!("acld-cli-{}-{name}.toml", std::process::id()));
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
    assert_eq!(
        v["discretization"]["method"].as_str(),
        Some("assumed-modes")
    );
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
        &["modes.flexural", "1 to 128"],
    );
    assert_clean_error(
        &["eval", "paper-ss", "--freq", "60", "--patches", "0.5-0.2"],
        &["patch[0].end", "allowed"],
    );
    assert_clean_error(
        &["eval", "paper-ss", "--freq", "60", "--patches", "0.1-1.3"],
        &["patch[0].end", "0 <= xi <= 1"],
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
