//! `--kinematics` and the `[beam]` keys `kinematics` / `axial_ends` end to end.

use acld_testkit::cli::Cli;

/// The program; temporary folders `acld-kin-*`.
const ACLD: Cli = Cli::new(env!("CARGO_BIN_EXE_acld"), "acld-kin");

fn acld(args: &[&str]) -> (i32, String, String) {
    ACLD.run(args).parts()
}

fn eval_json(args: &[&str]) -> serde_json::Value {
    let mut all = vec!["eval"];
    all.extend_from_slice(args);
    all.extend_from_slice(&["--freq", "640", "--no-sound-power", "--json"]);
    let (code, out, err) = acld(&all);
    assert_eq!(code, 0, "{all:?}: {err}");
    serde_json::from_str(&out).unwrap()
}

fn passive(v: &serde_json::Value) -> f64 {
    v["strategies"]["passive"]["loss_factor"].as_f64().unwrap()
}

fn scenario_file(tag: &str, edit: impl Fn(String) -> String) -> std::path::PathBuf {
    let (_, text, _) = acld(&["scenario", "show", "paper-ss"]);
    let path = ACLD.temp_file(&format!("{tag}.toml"));
    std::fs::write(&path, edit(text)).unwrap();
    path
}

/// The flag and the scenario key give the same answer; pinned-pinned raises the
/// passive loss factor by about 4% (docs/model.md section 14), pinned-roller moves it
/// by under 1e-3 at 640 Hz, and the paper's kinematics stays the default.
#[test]
fn flag_and_scenario_key_agree_and_move_the_loss_factor() {
    let paper = passive(&eval_json(&["paper-ss"]));
    let explicit = passive(&eval_json(&["paper-ss", "--kinematics", "paper"]));
    assert_eq!(paper, explicit);
    let flag = passive(&eval_json(&["paper-ss", "--kinematics", "layerwise"]));
    let file = scenario_file("layerwise", |t| {
        t.replacen("[beam]\n", "[beam]\nkinematics = \"layerwise\"\n", 1)
    });
    let key = passive(&eval_json(&[file.to_str().unwrap()]));
    assert_eq!(flag, key);
    assert!((flag / paper - 1.0).abs() < 1e-3, "{flag} vs {paper}");
    let fixed = scenario_file("fixed", |t| {
        t.replacen("[beam]\n", "[beam]\naxial_ends = \"pinned-pinned\"\n", 1)
    });
    let f = fixed.to_str().unwrap();
    // Without the layerwise kinematics the key changes nothing.
    assert_eq!(passive(&eval_json(&[f])), paper);
    let rise = passive(&eval_json(&[f, "--kinematics", "layerwise"])) / paper - 1.0;
    assert!((0.03..0.06).contains(&rise), "pinned-pinned: {rise}");
    for p in [file, fixed] {
        let _ = std::fs::remove_file(p);
    }
}

#[test]
fn modes_and_sweep_take_the_flag() {
    let (code, out, err) = acld(&[
        "modes",
        "paper-clamped",
        "--count",
        "4",
        "--json",
        "--kinematics",
        "layerwise",
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("kinematics: layerwise"), "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["natural_frequencies_hz"].as_array().unwrap().len(), 4);
    let (code, out, err) = acld(&[
        "sweep",
        "paper-cantilever",
        "--from",
        "100",
        "--to",
        "110",
        "--step",
        "5",
        "--no-sound-power",
        "--out",
        "-",
        "--kinematics",
        "layerwise",
    ]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(out.lines().count(), 4, "{out}");
}

#[test]
fn bad_kinematics_is_refused_clearly() {
    let (code, _, err) = acld(&[
        "eval",
        "paper-ss",
        "--freq",
        "100",
        "--kinematics",
        "sandwich",
    ]);
    assert_ne!(code, 0);
    assert!(!err.contains("panicked"), "{err}");
    assert!(
        err.contains("--kinematics") && err.contains("paper or layerwise"),
        "{err}"
    );
    let (_, text, _) = acld(&["scenario", "show", "paper-clamped"]);
    let path = ACLD.temp_file("bad.toml");
    std::fs::write(
        &path,
        text.replacen("[beam]\n", "[beam]\naxial_ends = \"pinned-pinned\"\n", 1),
    )
    .unwrap();
    let (code, _, err) = acld(&["modes", path.to_str().unwrap(), "--kinematics", "layerwise"]);
    let _ = std::fs::remove_file(&path);
    assert_ne!(code, 0);
    assert!(!err.contains("panicked"), "{err}");
    assert!(
        err.contains("beam.axial_ends") && err.contains("simply-supported"),
        "{err}"
    );
}
