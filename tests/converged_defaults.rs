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
use acld_testkit::cli::Cli;
use estimate::{evaluator, pinned, BEAMS};
use goal::worst_over_target;

#[path = "../examples/common/goal.rs"]
mod goal;

#[allow(dead_code)] // the examples' part: the audit's layouts (EXTENTS)
#[path = "../examples/common/estimate.rs"]
mod estimate;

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
    let v_max = max
        .voltages
        .iter()
        .map(|z| z.abs * z.abs)
        .sum::<f64>()
        .sqrt();
    let mut v = vec![
        ("passive loss factor", passive.loss_factor, false),
        ("passive KE", passive.kinetic_energy_db, true),
        ("max loss factor", max.loss_factor, false),
        ("abs(V) at the max", v_max, false),
        ("max KE", max.kinetic_energy_db, true),
    ];
    // The paper's rule is for one patch.
    if let Some(paper) = p.strategies.result("paper") {
        v.push(("paper-rule abs(V)", paper.voltages[0].abs, false));
    }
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

/// The program; temporary folders `acld-converged-*`.
const ACLD: Cli = Cli::new(env!("CARGO_BIN_EXE_acld"), "acld-converged");

fn acld(args: &[&str]) -> (bool, String, String) {
    ACLD.run(args).success_parts()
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
    // paper-ss at `freq` on the elements, no sound power.
    let eval = |freq: &str, extra: &[&str]| {
        let base = [
            "eval",
            "paper-ss",
            "--freq",
            freq,
            "--no-sound-power",
            "--discretization",
            "elements",
        ];
        acld(&[&base[..], extra].concat())
    };
    let (ok, _, err) = eval(&below, &["--json"]);
    assert!(ok && !err.contains(RESOLVE), "{err}");
    let (ok, _, err) = eval(&above, &["--json"]);
    assert!(ok && err.contains(RESOLVE), "{err}");
    // The mesh the warning asks for does resolve it.
    let (ok, _, err) = eval(
        &above,
        &["--elements", &format!("{}", 2 * DEFAULT_ELEMENTS)],
    );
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
    let dir = ACLD.temp_dir("modes");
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
    // The count at 250 Hz (it follows the frequency: no count given).
    let fe = Scenario::from_toml_str(&both).unwrap();
    assert_eq!(
        doc["discretization"]["elements"],
        acld::core::resolution::elements_at(&fe, 250.0)
    );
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

/// A beam, its patch extents and a frequency (Hz).
type Case = (&'static str, &'static [(f64, f64)], f64);

/// Layouts like the paper's (other positions and lengths, two patches, short
/// patches near an end, a 1 cm patch), both kinematics, held-out frequencies up to
/// 10 kHz: the default against 40 elements of order 8, itself checked against 80.
#[test]
fn layouts_like_the_papers_meet_the_goal_on_both_kinematics() {
    let cases: [Case; 8] = [
        ("paper-ss", &[(0.137, 0.419)], 9973.0),
        ("paper-ss", &[(0.1, 0.3), (0.55, 0.8)], 4344.8),
        ("paper-clamped", &[(0.005, 0.045)], 9973.0),
        ("paper-clamped", &[(0.5, 0.5 + 0.01 / 0.261)], 7531.0),
        ("paper-clamped", &[(0.1, 0.3), (0.55, 0.8)], 9973.0),
        ("paper-cantilever", &[(0.93, 0.99)], 2.5),
        ("paper-cantilever", &[(0.05, 0.25)], 9973.0),
        ("paper-cantilever", &[(0.43, 0.61)], 359.2),
    ];
    for (name, ext, f) in cases {
        for k in acld::core::layout::Kinematics::ALL {
            let s = estimate::scenario(name, ext, k);
            let what = format!("{name} {ext:?} {k} {f} Hz");
            let d = point(s.clone(), f, true);
            let r = point(pinned(&s, 40, 8), f, true);
            let r80 = point(pinned(&s, 80, 8), f, true);
            let (own, q) = worst_over_target(&numbers(&r80), &numbers(&r));
            assert!(own < 0.05, "{what}: the reference's own error {own} ({q})");
            let (e, q) = worst_over_target(&numbers(&d), &numbers(&r));
            assert!(e <= 1.0, "{what}: {e} x the target ({q})");
        }
    }
}

/// Where the default stops resolving: the resolution warning starts at or below
/// the first frequency where the default misses the target on each paper beam
/// (measured first misses: 13.56 kHz paper-cantilever, 15.1 kHz paper-clamped,
/// 15.3 kHz paper-ss; `cargo run --release --example audit_defaults`), and the
/// default meets it just below the warning.
#[test]
fn the_default_meets_the_goal_up_to_where_the_warning_starts() {
    for name in BEAMS {
        let s = default_elements(name);
        let top = acld::evaluate::basis_limit(&Layout::new(s.clone()).unwrap()).freq_hz;
        assert!(top > 10_000.0, "{name}: {top}");
        for f in [0.95 * top, 0.99 * top] {
            let d = point(s.clone(), f, true);
            let r = point(pinned(&s, 40, 8), f, true);
            let (e, q) = worst_over_target(&numbers(&d), &numbers(&r));
            assert!(
                e <= 1.0,
                "{name} {f} Hz: {e} x the target ({q}), no warning"
            );
        }
    }
}

fn estimated(s: Scenario, f: f64) -> PointResult {
    evaluator(&s, None, true).evaluate(f).unwrap()
}

/// (estimate, true error) of the passive and max loss factors and the voltages
/// of `s` at `f` against 40 elements of order 8, where the truth is known (above
/// 1e-8, below which the references of order 8 spread by rounding, and 10 times
/// the reference's own error, 40 against 80 elements).
fn estimate_and_truth(s: &Scenario, f: f64) -> Vec<(&'static str, f64, f64)> {
    let p = estimated(s.clone(), f);
    let r = estimated(pinned(s, 40, 8), f);
    let r80 = estimated(pinned(s, 80, 8), f);
    estimate::estimate_and_truth(&p, &r, &r80)
        .into_iter()
        .filter(|&(_, _, t, own)| t > 1e-8 && t > 10.0 * own)
        .map(|(q, e, t, _)| (q, e, t))
        .collect()
}

/// The per-point estimate (`estimated_error`) is not smaller than the true
/// error where the error is largest (4 to 10 kHz, and up to the warning), on the
/// paper's beams and layouts like them (a 1 cm patch too), both kinematics: from
/// half the elements with the asymptotic ratio 16384 of order 8 it was up to 50
/// times smaller (5 elements are pre-asymptotic there, and a one-element segment
/// changes in neither mesh).
#[test]
fn the_error_estimate_is_not_smaller_than_the_true_error() {
    let mut checked = 0;
    for name in BEAMS {
        for ext in [
            None,
            Some(&[(0.05, 0.25)][..]),
            Some(&[(0.1, 0.3), (0.55, 0.8)][..]),
            Some(&[(0.5, 0.5 + 0.01 / 0.261)][..]),
        ] {
            for k in acld::core::layout::Kinematics::ALL {
                let mut s = scenarios::builtin(name).unwrap();
                if let Some(ext) = ext {
                    s = s.with_patch_extents(ext).unwrap();
                }
                s.beam.kinematics = k;
                // Where the error is largest: high up, and just below each switch
                // of the count that follows the frequency (its smaller count at
                // the top of its range).
                let counts = acld::core::resolution::FOLLOWING_ELEMENTS;
                let switches = counts[..counts.len() - 1]
                    .iter()
                    .map(|&n| {
                        0.999
                            * acld::core::resolution::FOLLOWING_MARGIN
                            * acld::core::resolution::elements_resolve_hz(&s.beam, n, 8)
                    })
                    .filter(|&f| f < 10_000.0);
                for f in [4344.8, 7353.8, 9973.0, 10546.0]
                    .into_iter()
                    .chain(switches)
                {
                    for (q, e, t) in estimate_and_truth(&s, f) {
                        assert!(
                            e >= t,
                            "{name} {ext:?} {k} {f} Hz: {q}: estimate {e:.2e} < true {t:.2e}"
                        );
                        checked += 1;
                    }
                }
            }
        }
    }
    assert!(checked > 60, "{checked}");
}

/// `--elements 1` (the paper's patch ends make 3 elements, as would a half):
/// the estimate is one order lower on the same mesh, not zero, and not smaller
/// than the truth; cubic elements, where halving cannot coarsen this mesh, claim
/// no estimate rather than a zero.
#[test]
fn a_mesh_halving_cannot_coarsen_still_gives_an_honest_estimate() {
    let mut s = default_elements("paper-ss");
    s.discretization.elements = 1;
    let est = estimate_and_truth(&s, 1000.0);
    assert!(!est.is_empty());
    for (q, e, t) in est {
        assert!(e >= t && e > 0.0, "{q}: estimate {e:.2e}, true {t:.2e}");
    }
    let p = estimated(s, 1000.0);
    let e = p.estimate.unwrap();
    assert_eq!((e.method, e.ratio), ("order-lower", 1.25));
    let mut c = default_elements("paper-ss");
    c.discretization.elements = 1;
    c.discretization.order = 3;
    assert!(estimated(c.clone(), 1000.0).estimate.is_none());
    c.discretization.elements = 40;
    assert_eq!(estimated(c, 1000.0).estimate.unwrap().method, "richardson");
}

/// The default count follows the frequency (`resolution::elements_at`): just
/// below and just above each switch between two counts of
/// `FOLLOWING_ELEMENTS`, on the paper's beams and layouts like them, both
/// kinematics, the default meets the goal against 40 elements of order 8 (itself
/// checked against 80), and the count does change there.
#[test]
fn the_count_that_follows_the_frequency_meets_the_goal_at_each_switch() {
    use acld::core::resolution::{elements_resolve_hz, FOLLOWING_ELEMENTS, FOLLOWING_MARGIN};
    let extents: [&[(f64, f64)]; 4] = [
        &[],
        &[(0.1, 0.3), (0.55, 0.8)],
        &[(0.005, 0.045)],
        &[(0.5, 0.5 + 0.01 / 0.261)],
    ];
    let mut checked = 0;
    for name in BEAMS {
        let base = default_elements(name);
        for ext in extents {
            let mut s = base.clone();
            if !ext.is_empty() {
                s = s.with_patch_extents(ext).unwrap();
            }
            for k in acld::core::layout::Kinematics::ALL {
                s.beam.kinematics = k;
                let ev = Evaluator::new(
                    &Layout::new(s.clone()).unwrap(),
                    EvaluatorOptions {
                        solver: None,
                        sound_power: true,
                    },
                )
                .unwrap();
                let r = Evaluator::new(
                    &Layout::new(pinned(&s, 40, 8)).unwrap(),
                    EvaluatorOptions {
                        solver: None,
                        sound_power: true,
                    },
                )
                .unwrap();
                for w in FOLLOWING_ELEMENTS.windows(2) {
                    let switch = FOLLOWING_MARGIN * elements_resolve_hz(&s.beam, w[0], 8);
                    for (f, n) in [(switch * 0.999, w[0]), (switch * 1.001, w[1])] {
                        assert_eq!(ev.elements_at(f), n, "{name} {f} Hz");
                        let what = format!("{name} {ext:?} {k} {f:.1} Hz ({n} elements)");
                        let d = ev.evaluate(f).unwrap();
                        let rf = r.evaluate(f).unwrap();
                        let (e, q) = worst_over_target(&numbers(&d), &numbers(&rf));
                        assert!(e <= 1.0, "{what}: {e} x the target ({q})");
                        checked += 1;
                    }
                }
            }
        }
    }
    assert!(checked >= 3 * 4 * 2 * 2 * (FOLLOWING_ELEMENTS.len() - 1));
}

/// An explicit count is kept exactly, at every frequency (`--elements 10`, and
/// `[discretization] elements = 10`), while the default takes fewer at 100 Hz;
/// eval JSON's `discretization.elements` says the count used, and its error
/// estimate on the smaller count meets the target.
#[test]
fn an_explicit_count_is_kept_and_eval_reports_the_count_used() {
    let s = default_elements("paper-ss");
    let auto = acld::core::resolution::elements_at(&s, 100.0);
    assert!(auto < DEFAULT_ELEMENTS, "{auto}");
    let json = |extra: &[&str]| {
        let (ok, out, err) = acld(
            &[
                &[
                    "eval",
                    "paper-ss",
                    "--freq",
                    "100",
                    "--no-sound-power",
                    "--json",
                ][..],
                extra,
            ]
            .concat(),
        );
        assert!(ok, "{err}");
        serde_json::from_str::<serde_json::Value>(&out).unwrap()
    };
    let doc = json(&[]);
    assert_eq!(doc["discretization"]["elements"], auto);
    assert!(doc["error_estimate"]["meets_target"].as_bool().unwrap());
    let doc = json(&["--elements", "10"]);
    assert_eq!(doc["discretization"]["elements"], 10);
    // In the file: a count given is kept, and reads back the same.
    let text = format!(
        "{}\n[discretization]\nelements = 10\n",
        scenarios::toml_text("paper-ss").unwrap()
    );
    let given = Scenario::from_toml_str(&text).unwrap();
    assert!(!given.discretization.follows_frequency());
    assert_eq!(acld::core::resolution::elements_at(&given, 100.0), 10);
    let back = Scenario::from_toml_str(&given.to_toml_string().unwrap()).unwrap();
    assert!(!back.discretization.follows_frequency());
    assert!(s.discretization.follows_frequency());
    let back = Scenario::from_toml_str(&s.to_toml_string().unwrap()).unwrap();
    assert!(back.discretization.follows_frequency());
    // The element count of another order is kept as it is.
    let mut o = s.clone();
    o.discretization.order = 6;
    assert_eq!(
        acld::core::resolution::elements_at(&o, 100.0),
        DEFAULT_ELEMENTS
    );
}
