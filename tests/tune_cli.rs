//! `acld tune` and `acld fit-controller`: the written `[control]` table, the printed
//! constraints, the ideal-as-feedback check, bad flags and files left alone.
#![cfg(feature = "control")]

use acld_testkit::cli::Cli;
use std::path::PathBuf;

/// The program; temporary folders `acld-tune-*`.
const ACLD: Cli = Cli::new(env!("CARGO_BIN_EXE_acld"), "acld-tune");

fn acld(args: &[&str]) -> (bool, String, String) {
    ACLD.run(args).success_parts()
}

fn dir(name: &str) -> PathBuf {
    ACLD.temp_dir(name)
}

/// The written file: a scenario plus `[control]`.
fn split(path: &std::path::Path) -> (acld::core::Scenario, toml::Table) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut doc: toml::Table = text.parse().unwrap();
    let control = doc.remove("control").unwrap();
    let scenario = acld::core::Scenario::from_toml_str(&toml::to_string(&doc).unwrap()).unwrap();
    (scenario, control.as_table().unwrap().clone())
}

#[test]
fn tune_writes_the_control_table_and_meets_its_constraints() {
    let d = dir("tune");
    let out = d.join("tuned.toml");
    let (ok, stdout, err) = acld(&[
        "-q",
        "tune",
        "paper-cantilever",
        "--modes-flexural",
        "8",
        "--modes-longitudinal",
        "8",
        "--sensor",
        "1",
        "--objective",
        "ke",
        "--band",
        "10-400",
        "--points",
        "120",
        "--starts",
        "4",
        "--max-voltage",
        "20",
        "--json",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    let r = &v["result"];
    assert_eq!(r["feasible"], true);
    // The resolved band decides; `stable` is every pole's verdict (issue 16).
    assert_eq!(r["stable_in_resolved_band"], true);
    assert_eq!(
        r["stable"].as_bool().unwrap(),
        r["unresolved_unstable_poles"].as_u64().unwrap() == 0
    );
    assert!(r["gain_margin_db"].is_null() || r["gain_margin_db"].as_f64().unwrap().abs() >= 6.0);
    assert!(
        r["phase_margin_deg"].is_null() || r["phase_margin_deg"].as_f64().unwrap().abs() >= 30.0
    );
    assert!(r["peak_voltage_v"][0].as_f64().unwrap() <= 20.0 + 1e-9);
    assert_eq!(r["objective_unit"], "dB re 1e-12 J");
    assert!(r["objective"].as_f64().unwrap() <= v["passive"]["objective"].as_f64().unwrap());
    let (scenario, control) = split(&out);
    assert_eq!(scenario.modes.flexural, 8);
    assert_eq!(control["sensor"].as_float(), Some(1.0));
    let kp = control["kp"].as_array().unwrap();
    let kd = control["kd"].as_array().unwrap();
    assert_eq!(kp.len(), 1);
    assert_eq!(kd.len(), 1);
    assert_eq!(kp[0].as_float(), r["kp"][0].as_f64());
    assert_eq!(kd[0].as_float(), r["kd"][0].as_f64());
    // The searched low-pass (issue 16) is the written one.
    assert_eq!(v["cutoff_searched"], true);
    assert_eq!(
        control.get("cutoff_hz").and_then(|c| c.as_float()),
        v["cutoff_hz"].as_f64()
    );
    // The printed gains are the written ones, and the text names the objective's unit.
    let (ok, text, err) = acld(&[
        "-q",
        "tune",
        "paper-cantilever",
        "--modes-flexural",
        "6",
        "--modes-longitudinal",
        "6",
        "--sensor",
        "1",
        "--objective",
        "sound-power",
        "--band",
        "20-300",
        "--points",
        "60",
        "--starts",
        "2",
        "--iterations",
        "40",
        "--robust-modulus",
        "0.2",
        "--cutoff",
        "2000",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    assert!(text.contains("dB re 1e-12 W"), "{text}");
    assert!(text.contains("gain margin"), "{text}");
    assert!(text.contains("peak voltage"), "{text}");
    assert!(text.contains("worst"), "{text}");
    assert!(text.contains("low-pass at 2000 Hz"), "{text}");
    assert!(text.contains("every pole of the refined models"), "{text}");
    let (_, control) = split(&out);
    assert_eq!(control["cutoff_hz"].as_float(), Some(2000.0));
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn bad_flags_are_named_and_leave_the_output_alone() {
    let d = dir("bad");
    let out = d.join("keep.toml");
    std::fs::write(&out, "precious").unwrap();
    let o = out.to_str().unwrap();
    let base = ["tune", "paper-cantilever", "--sensor", "1", "--out", o];
    for (extra, flag) in [
        (
            vec!["--objective", "loudness", "--band", "10-100"],
            "--objective",
        ),
        (vec!["--objective", "ke", "--band", "100-10"], "--band"),
        (vec!["--objective", "ke", "--band", "ten-100"], "--band"),
        (
            vec![
                "--objective",
                "ke",
                "--band",
                "10-100",
                "--gain-margin",
                "-3",
            ],
            "--gain-margin",
        ),
        (
            vec![
                "--objective",
                "ke",
                "--band",
                "10-100",
                "--phase-margin",
                "120",
            ],
            "--phase-margin",
        ),
        (vec!["--objective", "damping", "--band", "1-5"], "--band"),
        (
            vec!["--objective", "ke", "--band", "10-100", "--cutoff", "fast"],
            "--cutoff",
        ),
        (
            vec!["--objective", "ke", "--band", "10-100", "--cutoff", "-5"],
            "--cutoff",
        ),
    ] {
        let mut args: Vec<&str> = base.to_vec();
        args.extend(extra);
        let (ok, _, err) = acld(&args);
        assert!(!ok);
        assert!(err.contains(flag), "{flag}: {err}");
        assert!(!err.contains("panicked"), "{err}");
        assert_eq!(std::fs::read_to_string(&out).unwrap(), "precious");
    }
    let (ok, _, err) = acld(&[
        "tune",
        "paper-cantilever",
        "--sensor",
        "1.5",
        "--objective",
        "ke",
        "--band",
        "10-100",
        "--out",
        o,
    ]);
    assert!(!ok && err.contains("--sensor"), "{err}");
    // A directory as --out is refused before the work.
    let (ok, _, err) = acld(&[
        "tune",
        "paper-cantilever",
        "--sensor",
        "1",
        "--objective",
        "ke",
        "--band",
        "10-100",
        "--out",
        d.to_str().unwrap(),
    ]);
    assert!(!ok && err.contains("--out"), "{err}");
    let (ok, _, err) = acld(&[
        "fit-controller",
        "paper-ss",
        "--strategy",
        "min-ke",
        "--sensor",
        "0.5",
        "--order",
        "0",
        "--band",
        "10-100",
        "--out",
        o,
    ]);
    assert!(!ok && err.contains("--order"), "{err}");
    let (ok, _, err) = acld(&[
        "fit-controller",
        "paper-ss",
        "--strategy",
        "best",
        "--sensor",
        "0.5",
        "--order",
        "4",
        "--band",
        "10-100",
        "--out",
        o,
    ]);
    assert!(!ok && err.contains("--strategy"), "{err}");
    assert_eq!(std::fs::read_to_string(&out).unwrap(), "precious");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn fit_controller_writes_stable_proper_rationals_and_its_chain_checks() {
    let d = dir("fit");
    let out = d.join("fitted.toml");
    let (ok, stdout, err) = acld(&[
        "-q",
        "fit-controller",
        "paper-ss",
        "--strategy",
        "min-power",
        "--sensor",
        "0.5",
        "--order",
        "6",
        "--band",
        "20-600",
        "--points",
        "200",
        "--json",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    // H* = -V*/y as feedback is the ideal again: the strategy's own solve against the
    // band's Hermitian forms in closed loop.
    let a = v["ideal"]["kinetic_energy_db"].as_f64().unwrap();
    let b = v["ideal_as_feedback"]["kinetic_energy_db"]
        .as_f64()
        .unwrap();
    assert!((a - b).abs() < 1e-6, "{a} {b}");
    let fit = &v["fits"][0];
    assert!(fit["rms_relative_error"].as_f64().unwrap().is_finite());
    assert_eq!(fit["methods"].as_array().unwrap().len(), 2);
    let (_, control) = split(&out);
    assert_eq!(control["sensor"].as_float(), Some(0.5));
    assert!(control.get("kp").is_none());
    let rational = control["rational"].as_array().unwrap();
    assert_eq!(rational.len(), 1);
    let r = rational[0].as_table().unwrap();
    let poles = r["poles"].as_array().unwrap();
    let zeros = r["zeros"].as_array().unwrap();
    assert_eq!(poles.len(), 6);
    assert!(zeros.len() <= poles.len());
    for p in poles {
        assert!(p.as_array().unwrap()[0].as_float().unwrap() < 0.0);
    }
    assert!(r["gain"].as_float().unwrap().is_finite());
    let _ = std::fs::remove_dir_all(&d);
}

/// On the default elements (issue 16): a design, not the passive beam, whose margins
/// over the resolved band meet the constraints, checked by `acld control` on the
/// written file; what lies above the band is reported, not dropped.
#[test]
fn tune_on_the_default_elements_finds_a_design_that_control_confirms() {
    let d = dir("elements");
    let out = d.join("tuned.toml");
    let (ok, stdout, err) = acld(&[
        "-q",
        "tune",
        "paper-cantilever",
        "--sensor",
        "1",
        "--objective",
        "ke",
        "--band",
        "10-400",
        "--points",
        "80",
        "--starts",
        "3",
        "--max-voltage",
        "20",
        "--json",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    let r = &v["result"];
    assert_eq!(r["feasible"], true);
    assert_eq!(r["stable_in_resolved_band"], true);
    let top = r["margins_to_hz"].as_f64().unwrap();
    assert_eq!(top, v["resolves_to_hz"].as_f64().unwrap());
    assert!(r["unresolved_crossings"]["crossings"].as_u64().is_some());
    assert!(r["unresolved_unstable_poles"].as_u64().is_some());
    // Every pole: `stable` is false exactly when some pole (all above the band here)
    // is in the right half-plane.
    assert_eq!(
        r["stable"].as_bool().unwrap(),
        r["unresolved_unstable_poles"].as_u64().unwrap() == 0
    );
    let gain = r["objective"].as_f64().unwrap();
    assert!(
        gain < v["passive"]["objective"].as_f64().unwrap() - 1.0,
        "{r}"
    );
    // The low-pass searched so that the design holds on every pole of 20 and 40
    // elements (issue 16), and written.
    assert_eq!(v["cutoff_searched"], true);
    assert_eq!(
        v["stable_on_refined_models"], true,
        "{}",
        v["cutoffs_tried"]
    );
    let cutoff = v["cutoff_hz"]
        .as_f64()
        .expect("the tip loop needs a low-pass");
    let refined: Vec<u64> = v["refined_models"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m["elements"].as_u64().unwrap())
        .collect();
    assert_eq!(refined, [20, 40]);
    assert_eq!(split(&out).1["cutoff_hz"].as_float(), Some(cutoff));
    // `acld control` on the written file at 20 elements: every pole stable there
    // (without the low-pass, the tip PD loses the 10.7 kHz mode).
    let (ok, stdout, err) = acld(&[
        "control",
        out.to_str().unwrap(),
        "--elements",
        "20",
        "--json",
    ]);
    assert!(ok, "{err}");
    let c: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(c["stable"], true, "{c}");
    // `acld control` on the written file: the same verdict and margins, recomputed.
    let (ok, stdout, err) = acld(&["control", out.to_str().unwrap(), "--json"]);
    assert!(ok, "{err}");
    let c: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(c["stable_in_resolved_band"], true);
    assert_eq!(c["margins_to_hz"].as_f64().unwrap(), top);
    assert_eq!(c["stable"], r["stable"]);
    for (key, need) in [("gain_margin_db", 6.0), ("phase_margin_deg", 30.0)] {
        match c[key].as_f64() {
            Some(x) => {
                assert!(x.abs() >= need - 1e-9, "{key} {x}");
                let claimed = r[key].as_f64().unwrap();
                assert!(
                    (x - claimed).abs() < 1e-6 * (1.0 + x.abs()),
                    "{key} {x} {claimed}"
                );
            }
            None => assert!(r[key].is_null(), "{key}"),
        }
    }
    let _ = std::fs::remove_dir_all(&d);
}
