//! Issue 15: the finite elements as a discretization of the model behind every
//! command. Each check compares the elements against the assumed modes refined
//! (an independent discretization of the same energies), or the error estimate
//! against the true error (a refined solve), or the energy balance.

use acld::core::layout::Method;
use acld::core::{c64, scenarios, Layout, Model, Scenario};
use acld::evaluate::{Evaluator, EvaluatorOptions, PointResult};
use acld_testkit::cli::Cli;
use std::f64::consts::PI;

/// The program; temporary folders `acld-disc-*`.
const ACLD: Cli = Cli::new(env!("CARGO_BIN_EXE_acld"), "acld-disc");

fn acld(args: &[&str]) -> (i32, String, String) {
    ACLD.run(args).parts()
}

fn modes(name: &str, n: usize) -> Scenario {
    let mut s = scenarios::builtin(name).unwrap();
    s.discretization.method = Method::Modes;
    s.modes.flexural = n;
    s.modes.longitudinal = n;
    s
}

fn elements(name: &str, n: usize) -> Scenario {
    let mut s = scenarios::builtin(name).unwrap();
    s.discretization.method = Method::Elements;
    s.discretization.elements = n;
    // The cubic elements these tests were measured on (the default is order 8).
    s.discretization.order = 3;
    s
}

fn eval(s: Scenario, freq_hz: f64, sound_power: bool) -> PointResult {
    Evaluator::new(
        &Layout::new(s).unwrap(),
        EvaluatorOptions {
            solver: None,
            sound_power,
        },
    )
    .unwrap()
    .evaluate(freq_hz)
    .unwrap()
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// `|V_a - V_b| / |V_b|` over every patch.
fn rel_v(a: &PointResult, b: &PointResult, key: &str) -> f64 {
    let (va, vb) = (
        &a.strategies.result(key).unwrap().voltages,
        &b.strategies.result(key).unwrap().voltages,
    );
    let d: f64 = va
        .iter()
        .zip(vb)
        .map(|(x, y)| (x.re - y.re).powi(2) + (x.im - y.im).powi(2))
        .sum();
    let n: f64 = vb.iter().map(|y| y.abs * y.abs).sum();
    (d / n).sqrt()
}

/// Every measure of the evaluator (passive, paper, max: loss factors, voltages,
/// KE, sound power; the bare beam) on 80 elements against 128/128 assumed modes,
/// on the three paper beams at frequencies between their resonances and on them.
/// Tolerances: the modes' own error at 128/128 (issue 15: 5e-5 on the max loss
/// factor, 3e-4 dB on the cantilever's KE), with a margin.
#[test]
fn evaluator_on_elements_agrees_with_the_modes_refined() {
    for (name, f) in [
        ("paper-ss", 250.0),
        ("paper-ss", 640.0),
        ("paper-clamped", 430.0),
        ("paper-cantilever", 160.0),
        ("paper-cantilever", 2000.0),
    ] {
        let fe = eval(elements(name, 80), f, true);
        let am = eval(modes(name, 128), f, true);
        for key in ["passive", "paper", "max"] {
            let (a, b) = (
                fe.strategies.result(key).unwrap(),
                am.strategies.result(key).unwrap(),
            );
            let e = rel(a.loss_factor, b.loss_factor);
            assert!(e < 2e-4, "{name} {f} Hz {key} loss factor: {e:e}");
            let d = (a.kinetic_energy_db - b.kinetic_energy_db).abs();
            assert!(d < 2e-3, "{name} {f} Hz {key} KE: {d} dB");
            let d = (a.sound_power_db.unwrap() - b.sound_power_db.unwrap()).abs();
            assert!(d < 2e-3, "{name} {f} Hz {key} sound power: {d} dB");
            if key != "passive" {
                let e = rel_v(&fe, &am, key);
                assert!(e < 1e-4, "{name} {f} Hz {key} voltages: {e:e}");
            }
        }
        let d = (fe.bare.kinetic_energy_db - am.bare.kinetic_energy_db).abs();
        assert!(d < 2e-3, "{name} {f} Hz bare KE: {d} dB");
        let d = (fe.bare.sound_power_db.unwrap() - am.bare.sound_power_db.unwrap()).abs();
        assert!(d < 2e-3, "{name} {f} Hz bare sound power: {d} dB");
    }
}

/// Several patches, voltage limits (the dual backend) and the response minimizers
/// on elements against the modes refined.
#[cfg(feature = "multi")]
#[test]
fn several_patches_limits_and_strategies_on_elements() {
    use acld::core::Objective;
    let layout_of = |mut s: Scenario| {
        s = s
            .with_patch_extents(&[(0.05, 0.25), (0.55, 0.8)])
            .unwrap()
            .with_max_voltage(Some(50.0));
        Layout::new(s).unwrap()
    };
    let extras = [Objective::KineticEnergy, Objective::SoundPower];
    let run = |s: Scenario| {
        Evaluator::new(&layout_of(s), EvaluatorOptions::default())
            .unwrap()
            .with_strategies(&extras)
            .unwrap()
            .evaluate(300.0)
            .unwrap()
    };
    let fe = run(elements("paper-clamped", 80));
    let am = run(modes("paper-clamped", 96));
    for key in ["passive", "max", "min_ke", "min_power"] {
        let (a, b) = (
            fe.strategies.result(key).unwrap(),
            am.strategies.result(key).unwrap(),
        );
        assert_eq!(a.voltages.len(), 2);
        let e = rel(a.loss_factor, b.loss_factor);
        assert!(e < 1e-3, "{key} loss factor: {e:e}");
        let d = (a.kinetic_energy_db - b.kinetic_energy_db).abs();
        assert!(d < 5e-3, "{key} KE: {d} dB");
        for v in &a.voltages {
            assert!(v.abs <= 50.0 * (1.0 + 1e-6), "{key}: |V| = {}", v.abs);
        }
    }
}

/// The natural frequencies on elements against 48 assumed modes (the modes'
/// error there: 6e-6, issue 15).
#[test]
fn natural_frequencies_on_elements_agree_with_the_modes() {
    for name in ["paper-ss", "paper-clamped", "paper-cantilever"] {
        let fe = Model::new(&Layout::new(elements(name, 80)).unwrap())
            .unwrap()
            .natural_frequencies(4)
            .unwrap();
        let am = Model::new(&Layout::new(modes(name, 48)).unwrap())
            .unwrap()
            .natural_frequencies(4)
            .unwrap();
        assert_eq!(fe.len(), 4);
        for (a, b) in fe.iter().zip(&am) {
            let e = rel(a.freq_hz, b.freq_hz);
            assert!(
                e < 2e-5,
                "{name}: {} vs {} Hz ({e:e})",
                a.freq_hz,
                b.freq_hz
            );
        }
    }
}

/// Energy balance on the elements through the model's API: the power put in by
/// the load and the patches equals the power dissipated, at the passive and the
/// max voltages, with a host loss factor.
#[test]
fn energy_balance_on_elements() {
    let mut s = elements("paper-cantilever", 40);
    s.beam.loss_factor = 0.01;
    let m = Model::new(&Layout::new(s).unwrap()).unwrap();
    let mut ws = m.workspace();
    for f in [30.0, 160.0, 700.0] {
        m.respond(2.0 * PI * f, &mut ws).unwrap();
        let r = ws.response().clone();
        for v in [c64::new(0.0, 0.0), c64::new(3.0, -1.5)] {
            let q = r.amplitudes(&[v]);
            let (pin, pd) = (m.input_power(&r, &[v], &q), m.dissipated_power(&r, &q));
            assert!(rel(pin, pd) < 1e-8, "{f} Hz, V = {v}: {pin} vs {pd}");
            // And the pencil's loss factor is the energies' (Eq. 20).
            let eta = m.loss_factor(&r, &q);
            let lp = ws.problem().loss_factor(&[v]);
            assert!(rel(lp, eta) < 1e-9, "{f} Hz, V = {v}: {lp} vs {eta}");
        }
    }
}

/// The per-point estimate (Richardson, N against N/2) against the true error (a
/// refined solve: 320 elements) on the paper beams: within a factor 2 for the
/// elements (the h^4 ratio holds there), and not below a third of it for the
/// modes (whose ratio varies; the estimate takes the low end of it).
#[test]
fn estimate_against_the_true_error() {
    let cases = [
        ("paper-ss", 640.0),
        ("paper-clamped", 430.0),
        ("paper-cantilever", 160.0),
        ("paper-cantilever", 430.0),
    ];
    for (name, f) in cases {
        let truth = eval(elements(name, 320), f, false);
        let t = |p: &PointResult| {
            [
                rel(
                    p.strategies.passive().loss_factor,
                    truth.strategies.passive().loss_factor,
                ),
                rel(
                    p.max().unwrap().loss_factor,
                    truth.max().unwrap().loss_factor,
                ),
                rel_v(p, &truth, "max"),
            ]
        };
        for (s, low, high) in [
            (elements(name, 20), 0.5, 2.0),
            (elements(name, 40), 0.5, 2.0),
            (modes(name, 12), 1.0 / 3.0, 10.0),
            (modes(name, 24), 1.0 / 3.0, 10.0),
        ] {
            let label = acld::accuracy::label(&Layout::new(s.clone()).unwrap());
            let p = Evaluator::new(
                &Layout::new(s).unwrap(),
                EvaluatorOptions {
                    solver: None,
                    sound_power: false,
                },
            )
            .unwrap()
            .with_estimate()
            .unwrap()
            .evaluate(f)
            .unwrap();
            let e = p.estimate.clone().expect("an estimate");
            let est = [
                e.passive_loss_factor,
                e.max_loss_factor.unwrap(),
                e.max_voltages.unwrap(),
            ];
            for ((what, x), y) in ["passive", "max", "voltages"].iter().zip(est).zip(t(&p)) {
                // Errors at round-off say nothing about the estimate.
                if y < 1e-8 {
                    continue;
                }
                let ratio = x / y;
                assert!(
                    (low..=high).contains(&ratio),
                    "{name} {f} Hz {label} {what}: estimate {x:.2e}, true {y:.2e}"
                );
            }
        }
    }
}

fn json(args: &[&str]) -> serde_json::Value {
    let (code, out, err) = acld(args);
    assert_eq!(code, 0, "{args:?}: {err}");
    serde_json::from_str(&out).unwrap()
}

/// The same keys, recursively (values aside), but for the documented additions.
fn same_shape(a: &serde_json::Value, b: &serde_json::Value, path: &str) {
    use serde_json::Value::*;
    match (a, b) {
        (Object(x), Object(y)) => {
            let added = |k: &&std::string::String| *k != "elements" && *k != "order";
            let kx: Vec<_> = x.keys().filter(added).collect();
            let ky: Vec<_> = y.keys().filter(added).collect();
            assert_eq!(kx, ky, "keys at {path}");
            for k in kx {
                same_shape(&x[k], &y[k], &format!("{path}.{k}"));
            }
        }
        (Array(x), Array(y)) => {
            assert_eq!(x.len(), y.len(), "length at {path}");
            for (i, (p, q)) in x.iter().zip(y).enumerate() {
                same_shape(p, q, &format!("{path}[{i}]"));
            }
        }
        _ => assert_eq!(
            std::mem::discriminant(a),
            std::mem::discriminant(b),
            "type at {path}"
        ),
    }
}

/// Every model command on `--discretization elements`: the same output shape as on
/// the modes, and numbers that agree with the modes refined (eval and modes above
/// through the library; here the CLI's own path).
#[test]
fn every_command_runs_on_elements_with_the_same_shape() {
    let eval = |extra: &[&str]| {
        let mut args = vec!["eval", "paper-ss", "--freq", "250", "--json"];
        args.extend_from_slice(extra);
        json(&args)
    };
    let fe = eval(&["--discretization", "elements", "--elements", "80"]);
    let am = eval(&["--modes-flexural", "128", "--modes-longitudinal", "128"]);
    same_shape(&fe, &am, "eval");
    assert_eq!(fe["discretization"]["method"], "finite-elements");
    assert_eq!(fe["discretization"]["elements"], 80);
    assert_eq!(fe["estimated_error"]["discretization"], "elements 80");
    let lf = |v: &serde_json::Value| v["strategies"]["max"]["loss_factor"].as_f64().unwrap();
    assert!(rel(lf(&fe), lf(&am)) < 2e-4, "{} vs {}", lf(&fe), lf(&am));

    let natural = |extra: &[&str]| {
        let mut args = vec!["modes", "paper-clamped", "--count", "4", "--json"];
        args.extend_from_slice(extra);
        json(&args)
    };
    let fe = natural(&["--discretization", "elements"]);
    let am = natural(&["--modes-flexural", "48"]);
    same_shape(&fe, &am, "modes");
    for (a, b) in fe["natural_frequencies_hz"]
        .as_array()
        .unwrap()
        .iter()
        .zip(am["natural_frequencies_hz"].as_array().unwrap())
    {
        assert!(
            rel(a.as_f64().unwrap(), b.as_f64().unwrap()) < 2e-5,
            "{a} vs {b}"
        );
    }

    // sweep: the same columns, the discretization and the estimate filled in.
    let sweep = |extra: &[&str]| {
        let mut args = vec![
            "sweep",
            "paper-cantilever",
            "--from",
            "100",
            "--to",
            "400",
            "--step",
            "150",
            "--out",
            "-",
        ];
        args.extend_from_slice(extra);
        let (code, out, err) = acld(&args);
        assert_eq!(code, 0, "{err}");
        out
    };
    let fe = sweep(&["--discretization", "elements"]);
    let am = sweep(&["--modes-flexural", "128", "--modes-longitudinal", "128"]);
    let (hf, ha) = (fe.lines().next().unwrap(), am.lines().next().unwrap());
    assert_eq!(hf, ha);
    let cols: Vec<&str> = hf.split(',').collect();
    let at = |name: &str| cols.iter().position(|c| c.starts_with(name)).unwrap();
    for (lf, la) in fe.lines().skip(1).zip(am.lines().skip(1)) {
        let (f, a): (Vec<&str>, Vec<&str>) = (lf.split(',').collect(), la.split(',').collect());
        assert_eq!(f.len(), cols.len());
        let num = |r: &Vec<&str>, c: &str| r[at(c)].parse::<f64>().unwrap();
        // The count used at the row's frequency (the default count follows it).
        let s = acld::core::scenarios::builtin("paper-cantilever").unwrap();
        assert_eq!(
            f[at("discretization")],
            format!(
                "elements {}",
                acld::core::resolution::elements_at(&s, num(&f, "freq"))
            )
        );
        let e = rel(num(&f, "max_loss_factor"), num(&a, "max_loss_factor"));
        assert!(e < 2e-4, "{lf}: {e:e}");
        assert!(num(&f, "est_rel_err_max_loss_factor") < 1e-4, "{lf}");
    }

    // frf, json: the same keys; per-volt magnitudes agree.
    let frf = |extra: &[&str]| {
        let mut args = vec![
            "frf",
            "paper-cantilever",
            "--at",
            "1",
            "--from",
            "50",
            "--to",
            "250",
            "--step",
            "100",
            "--out",
            "-",
            "--format",
            "json",
        ];
        args.extend_from_slice(extra);
        json(&args)
    };
    let (fe, am) = (
        frf(&["--discretization", "elements"]),
        frf(&["--modes-flexural", "128", "--modes-longitudinal", "128"]),
    );
    same_shape(&fe, &am, "frf");
    for (a, b) in fe.as_array().unwrap().iter().zip(am.as_array().unwrap()) {
        let (x, y) = (
            a["w_per_v_abs"].as_f64().unwrap(),
            b["w_per_v_abs"].as_f64().unwrap(),
        );
        assert!(rel(x, y) < 1e-3, "{x} vs {y}");
    }

    // study: writes its files on elements too.
    let dir = ACLD.temp_file("study");
    let (code, _, err) = acld(&[
        "study",
        "paper-ss",
        "--from",
        "100",
        "--to",
        "200",
        "--step",
        "50",
        "--out",
        dir.to_str().unwrap(),
        "--no-strategies",
        "--discretization",
        "elements",
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(dir.join("sweep.csv").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

/// `--accuracy` picks sizes that meet it (checked against a refined solve), and
/// explicit sizes that miss the target are warned about.
#[test]
fn accuracy_picks_sizes_and_misses_are_warned() {
    let (code, out, err) = acld(&[
        "eval",
        "paper-cantilever",
        "--freq",
        "430",
        "--json",
        "--no-sound-power",
        "--discretization",
        "elements",
        "--accuracy",
        "1e-5",
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("--accuracy 1e-5: elements"), "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let n = v["discretization"]["elements"].as_u64().unwrap() as usize;
    let order = v["discretization"]["order"].as_u64().unwrap() as usize;
    let truth = eval(elements("paper-cantilever", 320), 430.0, false);
    let mut picked = elements("paper-cantilever", n);
    picked.discretization.order = order;
    let got = eval(picked, 430.0, false);
    let e = rel(
        got.max().unwrap().loss_factor,
        truth.max().unwrap().loss_factor,
    );
    assert!(e < 1e-5, "{n} elements: {e:e}");

    // The paper-ss sweep 600-700 Hz on the default sizes of a method.
    let sweep = |method: &str| {
        acld(&[
            "sweep",
            "paper-ss",
            "--from",
            "600",
            "--to",
            "700",
            "--step",
            "50",
            "--out",
            "/dev/null",
            "--no-sound-power",
            "--discretization",
            method,
        ])
    };
    let (code, _, err) = sweep("modes");
    assert_eq!(code, 0);
    assert!(
        err.contains("the assumed modes 12/12 miss the 1e-4 target"),
        "{err}"
    );
    let (code, _, err) = sweep("elements");
    assert_eq!(code, 0);
    assert!(!err.contains("warning"), "{err}");
}

#[test]
fn bad_discretization_input_is_refused_clearly() {
    let bad = |args: &[&str], needles: &[&str]| {
        let (code, out, err) = acld(args);
        assert_ne!(code, 0, "{args:?}: {out}");
        assert!(!err.contains("panicked"), "{err}");
        for n in needles {
            assert!(err.contains(n), "{args:?}: `{n}` not in {err}");
        }
    };
    let e = ["eval", "paper-ss", "--freq", "100"];
    bad(
        &[&e[..], &["--discretization", "elements", "--elements", "0"]].concat(),
        &["`--elements` = 0", "1 to 500"],
    );
    // The cap (acld_core::fe::MAX_ELEMENTS): finer meshes lose the target to round-off.
    bad(
        &[&e[..], &["--elements", "501", "--element-order", "3"]].concat(),
        &["`--elements` = 501", "1 to 500"],
    );
    bad(
        &[&e[..], &["--discretization", "modes", "--elements", "40"]].concat(),
        &["`--elements`", "only with the elements"],
    );
    bad(
        &[&e[..], &["--discretization", "fem"]].concat(),
        &["fem", "modes", "elements"],
    );
    bad(
        &[&e[..], &["--accuracy", "0"]].concat(),
        &["`--accuracy` = 0", "1e-8 to 0.1"],
    );
    bad(
        &[&e[..], &["--accuracy", "1e-4", "--modes-flexural", "24"]].concat(),
        &["`--accuracy` with `--modes-flexural`"],
    );
    for p in ["2", "9"] {
        bad(
            &[&e[..], &["--element-order", p]].concat(),
            &[&format!("`--element-order` = {p}"), "3 to 8"],
        );
    }
    bad(
        &[
            &e[..],
            &["--discretization", "modes", "--element-order", "5"],
        ]
        .concat(),
        &["`--element-order`", "only with the elements"],
    );
    bad(
        &[&e[..], &["--accuracy", "1e-4", "--element-order", "5"]].concat(),
        &["`--accuracy` with `--element-order`"],
    );
    // `acld control` runs explicit elements on the element state space; at a
    // negligible gain the loop is the passive beam, stable up to the undamped
    // poles whose real part is zero to rounding.
    let (code, out, err) = acld(&[
        "control",
        "paper-ss",
        "--sensor",
        "1",
        "--kp",
        "1",
        "--kd",
        "0",
        "--discretization",
        "elements",
        "--elements",
        "24",
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("stable: true"), "{out}");
    // Damped modes on the elements against the refined assumed modes (a second
    // discretization and a second eigen-solver).
    let damped = |extra: &[&str]| {
        let mut a = vec!["modes", "paper-ss", "--count", "2", "--damped", "--json"];
        a.extend_from_slice(extra);
        json(&a)["damped_modes"].as_array().unwrap().clone()
    };
    let fe = damped(&["--discretization", "elements", "--elements", "160"]);
    let am = damped(&["--modes-flexural", "48", "--modes-longitudinal", "48"]);
    assert_eq!(fe.len(), 2);
    for (e, m) in fe.iter().zip(&am) {
        let rel = |k: &str| {
            let (a, b) = (e[k].as_f64().unwrap(), m[k].as_f64().unwrap());
            (a - b).abs() / b.abs()
        };
        assert!(rel("freq_hz") < 2e-5, "{e} vs {m}");
        assert!(rel("loss_factor") < 2e-4, "{e} vs {m}");
    }

    // The TOML table: read back, and its errors name the field.
    let (_, text, _) = acld(&["scenario", "show", "paper-ss"]);
    let dir = std::env::temp_dir();
    let write = |tag: &str, table: &str| {
        let p = dir.join(format!("acld-disc-{}-{tag}.toml", std::process::id()));
        std::fs::write(&p, format!("{text}\n[discretization]\n{table}\n")).unwrap();
        p
    };
    let p = write("zero", "method = \"elements\"\nelements = 0");
    bad(
        &["eval", p.to_str().unwrap(), "--freq", "100"],
        &["discretization.elements", "1 to 500"],
    );
    let p = write("method", "method = \"galerkin\"");
    bad(
        &["eval", p.to_str().unwrap(), "--freq", "100"],
        &["galerkin"],
    );
    let p = write("ok", "method = \"elements\"\nelements = 30");
    let v = json(&[
        "eval",
        p.to_str().unwrap(),
        "--freq",
        "100",
        "--json",
        "--no-sound-power",
    ]);
    assert_eq!(v["discretization"]["elements"], 30);
    let s = Scenario::from_toml_str(&std::fs::read_to_string(&p).unwrap()).unwrap();
    let back = Scenario::from_toml_str(&s.to_toml_string().unwrap()).unwrap();
    assert_eq!(back.discretization, s.discretization);
}
