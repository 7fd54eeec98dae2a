//! The elements at their default size (`DEFAULT_ELEMENTS`, what the default
//! discretization switches to) meet issue 15's goal: within 1e-4 relative (loss
//! factors, voltages, natural frequencies) and 0.002 dB (kinetic energy, sound
//! power) of a refined reference on the paper's three beams at held-out
//! frequencies; the reference itself is checked against refined assumed modes (an
//! independent basis); the warning fires above the frequency the default mesh
//! resolves and not below; `[modes]` keeps meaning the assumed modes.

use acld::core::layout::{Layout, Method, ModeCounts, DEFAULT_ELEMENTS, DEFAULT_METHOD};
use acld::core::{scenarios, Model, Scenario};
use acld::evaluate::{Evaluator, EvaluatorOptions, PointResult};
use std::process::Command;

const BEAMS: [&str; 3] = ["paper-ss", "paper-clamped", "paper-cantilever"];

fn point(s: Scenario, f: f64, sound_power: bool) -> PointResult {
    let options = EvaluatorOptions {
        solver: None,
        sound_power,
    };
    Evaluator::new(&Layout::new(s).unwrap(), options)
        .unwrap()
        .evaluate(f)
        .unwrap()
}

fn refined(name: &str, elements: usize) -> Scenario {
    let mut s = scenarios::builtin(name).unwrap();
    s.discretization.method = Method::Elements;
    s.discretization.elements = elements;
    s
}

/// (name, value, in dB) of every number the goal names.
fn numbers(p: &PointResult) -> Vec<(&'static str, f64, bool)> {
    let passive = p.strategies.passive();
    let max = p.max().unwrap();
    let paper = p.strategies.result("paper").unwrap();
    let mut v = vec![
        ("passive loss factor", passive.loss_factor, false),
        ("passive KE", passive.kinetic_energy_db, true),
        ("max loss factor", max.loss_factor, false),
        ("abs(V) at the max", max.voltages[0].abs, false),
        ("max KE", max.kinetic_energy_db, true),
        ("paper-rule abs(V)", paper.voltages[0].abs, false),
    ];
    if let (Some(a), Some(b)) = (passive.sound_power_db, max.sound_power_db) {
        v.push(("passive sound power", a, true));
        v.push(("max sound power", b, true));
    }
    v
}

fn assert_close(what: &str, a: &PointResult, b: &PointResult, rel: f64, db: f64) {
    for ((q, x, is_db), (_, y, _)) in numbers(a).into_iter().zip(numbers(b)) {
        if is_db {
            assert!((x - y).abs() <= db, "{what}: {q} {x} vs {y} dB");
        } else {
            let e = (x - y).abs() / y.abs();
            assert!(e <= rel, "{what}: {q} {x} vs {y}: relative {e:.2e}");
        }
    }
}

/// The embedded scenario on the elements at the default size.
fn default_elements(name: &str) -> Scenario {
    let mut s = scenarios::builtin(name).unwrap();
    s.discretization.method = Method::Elements;
    assert_eq!(s.discretization.elements, DEFAULT_ELEMENTS, "{name}");
    s
}

#[test]
fn the_default_method_is_one_constant() {
    let s = Scenario::from_toml_str(
        &scenarios::toml_text("paper-ss")
            .unwrap()
            .replace("[modes]", "[unused]")
            .replace("flexural = 12", "")
            .replace("longitudinal = 12", "")
            .replace("[unused]", ""),
    )
    .unwrap();
    assert_eq!(s.discretization.method, DEFAULT_METHOD);
}

/// Held-out frequencies (none on a grid the snapshots or the measurement use).
#[test]
fn defaults_meet_the_goal_against_a_refined_mesh() {
    for name in BEAMS {
        for (f, sound) in [(61.7, false), (333.3, true), (787.9, false), (989.1, false)] {
            let default = point(default_elements(name), f, sound);
            let reference = point(refined(name, 320), f, sound);
            assert_close(&format!("{name} {f} Hz"), &default, &reference, 1e-4, 0.002);
        }
    }
}

#[test]
fn the_reference_agrees_with_refined_assumed_modes() {
    // An independent basis (global modes, 6-7x per doubling): 128/128 modes are
    // within about 6e-5 of converged (README), so this checks the reference.
    for (name, f) in [
        ("paper-ss", 333.3),
        ("paper-clamped", 787.9),
        ("paper-cantilever", 61.7),
    ] {
        let mut modes = scenarios::builtin(name).unwrap();
        modes.discretization.method = Method::Modes;
        modes.modes = ModeCounts {
            flexural: 128,
            longitudinal: 128,
        };
        let a = point(modes, f, false);
        let b = point(refined(name, 320), f, false);
        assert_close(
            &format!("{name} {f} Hz, modes 128/128"),
            &a,
            &b,
            3e-4,
            0.003,
        );
    }
}

#[test]
fn default_natural_frequencies_and_damped_modes_meet_the_goal() {
    for name in BEAMS {
        let d = Model::new(&Layout::new(default_elements(name)).unwrap()).unwrap();
        let r = Model::new(&Layout::new(refined(name, 320)).unwrap()).unwrap();
        let (fd, fr) = (
            d.natural_frequencies(4).unwrap(),
            r.natural_frequencies(4).unwrap(),
        );
        for (a, b) in fd.iter().zip(&fr) {
            let e = (a.freq_hz - b.freq_hz).abs() / b.freq_hz;
            assert!(e <= 1e-4, "{name}: f {} vs {}", a.freq_hz, b.freq_hz);
        }
        let (dd, dr) = (d.damped_modes(4).unwrap(), r.damped_modes(4).unwrap());
        for (a, b) in dd.iter().zip(&dr) {
            let ef = (a.freq_hz - b.freq_hz).abs() / b.freq_hz;
            let ee = (a.loss_factor - b.loss_factor).abs() / b.loss_factor;
            assert!(ef <= 1e-4 && ee <= 1e-4, "{name}: {a:?} vs {b:?}");
        }
    }
}

fn acld(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_acld"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

const RESOLVE: &str = "above what the elements resolve";

#[test]
fn the_resolution_warning_fires_above_the_resolved_frequency_only() {
    let s = default_elements("paper-ss");
    let top = acld::evaluate::basis_limit(&Layout::new(s.clone()).unwrap()).freq_hz;
    // The default band is resolved; the limit scales as elements^2.
    assert!(top > s.sweep.to_hz, "{top}");
    let mut twice = s.clone();
    twice.discretization.elements = 2 * DEFAULT_ELEMENTS;
    let top2 = acld::evaluate::basis_limit(&Layout::new(twice).unwrap()).freq_hz;
    assert!((top2 / top - 4.0).abs() < 1e-9);
    let below = format!("{}", (0.9 * top).round());
    let above = format!("{}", (1.2 * top).round());
    let (ok, _, err) = acld(&[
        "eval",
        "paper-ss",
        "--freq",
        &below,
        "--no-sound-power",
        "--json",
        "--discretization",
        "elements",
    ]);
    assert!(ok && !err.contains(RESOLVE), "{err}");
    let (ok, _, err) = acld(&[
        "eval",
        "paper-ss",
        "--freq",
        &above,
        "--no-sound-power",
        "--json",
        "--discretization",
        "elements",
    ]);
    assert!(ok && err.contains(RESOLVE), "{err}");
    // The mesh the warning asks for does resolve it.
    let (ok, _, err) = acld(&[
        "eval",
        "paper-ss",
        "--freq",
        &above,
        "--no-sound-power",
        "--discretization",
        "elements",
        "--elements",
        &format!("{}", 2 * DEFAULT_ELEMENTS),
    ]);
    assert!(ok && !err.contains(RESOLVE), "{err}");
    // Above the resolved frequency a mesh does miss the target somewhere, so the
    // warning is not idle: the default mesh resolves past 10 kHz, so 5 elements of
    // the default order (limit about 3.5 kHz on the paper's beams; measured with
    // `fe_convergence -- 24:8 5:8`: 0.078 dB in the bare KE of paper-cantilever at
    // 8.6 kHz) against 320 elements.
    let mut coarse = s.clone();
    coarse.discretization.elements = 5;
    let top5 = acld::evaluate::basis_limit(&Layout::new(coarse).unwrap()).freq_hz;
    let f = 8577.0;
    assert!(f > top5 && f < top, "{top5} {top}");
    let mut worst = 0.0f64;
    for name in BEAMS {
        let mut c = default_elements(name);
        c.discretization.elements = 5;
        let a = point(c, f, false);
        let b = point(refined(name, 320), f, false);
        for ((_, x, db), (_, y, _)) in numbers(&a).into_iter().zip(numbers(&b)) {
            worst = worst.max(if db {
                (x - y).abs() / 0.002
            } else {
                (x - y).abs() / y.abs() / 1e-4
            });
        }
    }
    assert!(worst > 1.0, "{worst}");
}

#[test]
fn a_modes_table_or_flag_keeps_the_assumed_modes() {
    // A file that sizes the modes keeps meaning them, whatever the default.
    // The builtin scenarios follow the default (no `[modes]` table since issue 15).
    let builtin = scenarios::toml_text("paper-ss").unwrap().to_string();
    assert!(!builtin.contains("[modes]"));
    let s = Scenario::from_toml_str(&builtin).unwrap();
    assert_eq!(s.discretization.method, DEFAULT_METHOD);
    let text = format!("{builtin}\n[modes]\nflexural = 12\nlongitudinal = 12\n");
    let s = Scenario::from_toml_str(&text).unwrap();
    assert_eq!(s.discretization.method, Method::Modes);
    // And it reads back the same after writing, on either method.
    let back = Scenario::from_toml_str(&s.to_toml_string().unwrap()).unwrap();
    assert_eq!(back, s);
    let fe = default_elements("paper-ss");
    let back = Scenario::from_toml_str(&fe.to_toml_string().unwrap()).unwrap();
    assert_eq!(back, fe);
    // `[discretization] method` wins over `[modes]`.
    let both = format!("{text}\n[discretization]\nmethod = \"elements\"\n");
    let s = Scenario::from_toml_str(&both).unwrap();
    assert_eq!(s.discretization.method, Method::Elements);
    // --modes-* means the modes, on a file on the elements too.
    let dir = std::env::temp_dir().join(format!("acld-converged-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("fe.toml");
    std::fs::write(&file, &both).unwrap();
    let f = file.to_str().unwrap();
    let method = |extra: &[&str]| {
        let (ok, out, err) = acld(
            &[
                &["eval", f, "--freq", "250", "--no-sound-power", "--json"][..],
                extra,
            ]
            .concat(),
        );
        assert!(ok, "{err}");
        let doc: serde_json::Value = serde_json::from_str(&out).unwrap();
        (
            doc["discretization"]["method"]
                .as_str()
                .unwrap()
                .to_string(),
            doc,
        )
    };
    let (m, doc) = method(&[]);
    assert_eq!(m, "finite-elements");
    assert_eq!(doc["discretization"]["elements"], DEFAULT_ELEMENTS);
    assert!(doc["error_estimate"]["meets_target"].as_bool().unwrap());
    assert_eq!(method(&["--modes-flexural", "12"]).0, "assumed-modes");
    // The state-space commands take explicit elements as they are (the element
    // GHM state space), without the fallback note.
    let (ok, _, err) = acld(&["control", f, "--kp", "1e4", "--sensor", "0.5", "--json"]);
    assert!(ok && !err.contains("runs on the assumed modes"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_state_space_commands_take_explicit_elements() {
    let (ok, _, err) = acld(&["control", "paper-ss", "--kp", "1e4", "--sensor", "0.5"]);
    assert!(ok, "{err}");
    let (ok, out, err) = acld(&[
        "control",
        "paper-ss",
        "--kp",
        "1e4",
        "--sensor",
        "0.5",
        "--discretization",
        "elements",
        "--json",
    ]);
    assert!(ok, "{err}");
    assert!(!err.contains("runs on the assumed modes"), "{err}");
    let doc: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert!(doc["stable"].is_boolean(), "{out}");
}
