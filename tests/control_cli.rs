//! `acld control`: the JSON contract, `at` only with --freq, bad flags, the figures.
#![cfg(feature = "control")]

use acld_testkit::cli::Cli;

/// The program; temporary folders `acld-control-*`.
const ACLD: Cli = Cli::new(env!("CARGO_BIN_EXE_acld"), "acld-control");

fn acld(args: &[&str]) -> (bool, String, String) {
    ACLD.run(args).success_parts()
}

/// `acld control` on the cantilever with its tip sensed, then `extra`.
fn tip(extra: &[&str]) -> (bool, String, String) {
    acld(&[&["control", "paper-cantilever", "--sensor", "1"][..], extra].concat())
}

#[test]
fn json_has_the_issue_keys_and_at_only_with_freq() {
    // Proportional gain 3e5.
    let kp = |extra: &[&str]| tip(&[&["--kp", "3e5", "--json"][..], extra].concat());
    let (ok, out, err) = kp(&[]);
    assert!(ok, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    for key in [
        "stable",
        "max_real_part",
        "gain_margin_db",
        "phase_margin_deg",
        "closed_loop_modes",
        "resolves_to_hz",
    ] {
        assert!(v.get(key).is_some(), "{key}");
    }
    assert!(v.get("at").is_none());
    assert_eq!(v["stable"], true);
    let first = &v["closed_loop_modes"][0];
    // The issue's independent FE model: 29.995 Hz, eta 0.0891.
    assert!((first["freq_hz"].as_f64().unwrap() - 29.995).abs() < 0.01);
    assert!((first["loss_factor"].as_f64().unwrap() - 0.0891).abs() < 0.0005);
    let (ok, out, _) = kp(&["--freq", "29"]);
    assert!(ok);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let at = &v["at"];
    assert_eq!(at["freq_hz"], 29.0);
    assert!(at["kinetic_energy_db"].as_f64().unwrap().is_finite());
    let volt = &at["voltages"][0];
    let (re, im, abs) = (
        volt["re"].as_f64().unwrap(),
        volt["im"].as_f64().unwrap(),
        volt["abs"].as_f64().unwrap(),
    );
    assert!((re.hypot(im) - abs).abs() < 1e-12 * abs);
}

#[test]
fn a_loop_that_never_crosses_has_null_margins() {
    // Zero gain: L = 0 never reaches the unit circle nor the negative real axis.
    let (ok, out, _) = acld(&["control", "paper-ss", "--sensor", "0.5", "--json"]);
    assert!(ok);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert!(v["gain_margin_db"].is_null() && v["phase_margin_deg"].is_null());
}

#[test]
fn bad_input_names_the_flag() {
    for (args, flag) in [
        (vec!["control", "paper-ss", "--sensor", "1.5"], "--sensor"),
        (vec!["control", "paper-ss", "--sensor", "tip"], "--sensor"),
        (
            vec!["control", "paper-ss", "--sensor", "0.5", "--kd", "inf"],
            "--kd",
        ),
        (
            vec!["control", "paper-ss", "--sensor", "0.5", "--cutoff", "-3"],
            "--cutoff",
        ),
        (
            vec!["control", "paper-ss", "--sensor", "0.5", "--freq", "0"],
            "--freq",
        ),
    ] {
        let out = ACLD.refused(&args, &[flag]);
        assert!(out.is_empty(), "{args:?}: {out}");
    }
}

#[test]
fn sweep_writes_csv_and_figures() {
    let dir = ACLD.temp_file("sweep");
    let d = dir.to_str().unwrap();
    // 20-200 Hz into `d`.
    let sweep =
        |extra: &[&str]| tip(&[&["--from", "20", "--to", "200", "--out", d][..], extra].concat());
    let (ok, _, err) = sweep(&["--kp", "3e5", "--points", "12"]);
    assert!(ok, "{err}");
    let csv = std::fs::read_to_string(dir.join("control.csv")).unwrap();
    assert!(csv.starts_with("freq_hz,closed_loop_ke_db,passive_ke_db,max_ke_db,v1_abs_v,closed_loop_power_db,passive_power_db,max_power_db,min_ke_ke_db,min_power_power_db\n"));
    assert_eq!(csv.lines().count(), 13);
    assert!(!csv.contains("NaN") && !csv.contains("inf"));
    for f in [
        "loop.csv",
        "root_locus.csv",
        "control_ke.svg",
        "control_power.svg",
        "loop_bode.svg",
        "loop_phase.svg",
        "nyquist.svg",
        "root_locus.svg",
    ] {
        assert!(dir.join(f).is_file(), "{f}");
    }
    // The ideal strategies bound the loop: min-ke's energy and min-power's sound power
    // are at most the closed loop's at every frequency.
    for row in csv.lines().skip(1) {
        let c: Vec<f64> = row.split(',').map(|x| x.parse().unwrap()).collect();
        assert!(c[8] <= c[1] + 1e-9, "{row}");
        assert!(c[9] <= c[5] + 1e-9, "{row}");
    }
    // At zero gain the loop is the passive beam: two computations of KE and sound power.
    let (ok, _, err) = sweep(&["--points", "5"]);
    assert!(ok, "{err}");
    let csv = std::fs::read_to_string(dir.join("control.csv")).unwrap();
    for row in csv.lines().skip(1) {
        let c: Vec<f64> = row.split(',').map(|x| x.parse().unwrap()).collect();
        assert!((c[1] - c[2]).abs() < 1e-9, "{row}");
        assert!((c[5] - c[6]).abs() < 1e-9, "{row}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
