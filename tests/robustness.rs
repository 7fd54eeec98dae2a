//! Robustness end to end: numerical edge cases reported as typed errors or results
//! (singular reference form, directions at infinity, Newton without convergence,
//! conic solvers stalled, a voltage limit of 0), no NaN or infinity in any output,
//! outputs that never appear half-written, proptest properties on the solvers, and
//! the fuzz harness's check run over a generated corpus (mutations of the embedded
//! scenarios).

use acld::core::control::{SolveError, VoltageSolver};
use acld::core::{c64, scenarios, Layout, Model, Scenario};
use acld::direct::EigenMaximizer;
use acld::evaluate::{Evaluator, EvaluatorOptions, Outcome};
use acld_testkit::cli::{Cli, THREE_ROW_SWEEP};
use acld_testkit::{Problem, SolveCase};
use proptest::prelude::*;
use std::f64::consts::PI;

/// The program; temporary folders `acld-robust-*`.
const ACLD: Cli = Cli::new(env!("CARGO_BIN_EXE_acld"), "acld-robust");

fn acld(args: &[&str]) -> (i32, String, String) {
    ACLD.run(args).parts()
}

/// `acld ARGS`, which must not panic: `None` where it succeeds (its JSON checked
/// finite by [`finite_json`]), else its stderr.
fn finite_or_error(args: &[&str]) -> Option<String> {
    let (code, out, err) = acld(args);
    assert!(!err.contains("panicked"), "{args:?}: {err}");
    if code == 0 {
        finite_json(&out);
        None
    } else {
        Some(err)
    }
}

/// Walks a JSON value: no null anywhere (serde_json writes NaN and infinity as null).
fn null_path(v: &serde_json::Value, path: &str) -> Option<String> {
    match v {
        serde_json::Value::Null => Some(path.to_string()),
        serde_json::Value::Array(a) => a
            .iter()
            .enumerate()
            .find_map(|(i, x)| null_path(x, &format!("{path}[{i}]"))),
        serde_json::Value::Object(o) => o
            .iter()
            .find_map(|(k, x)| null_path(x, &format!("{path}.{k}"))),
        _ => None,
    }
}

/// Parses JSON and asserts that it holds no NaN, infinity or null.
fn finite_json(text: &str) -> serde_json::Value {
    let v: serde_json::Value = serde_json::from_str(text).unwrap_or_else(|e| panic!("{e}: {text}"));
    if let Some(p) = null_path(&v, "") {
        panic!("null (NaN or infinity) at {p}: {text}");
    }
    for bad in ["NaN", "inf"] {
        assert!(!text.contains(bad), "`{bad}` in {text}");
    }
    v
}

fn temp_dir(tag: &str) -> std::path::PathBuf {
    ACLD.temp_dir(tag)
}

fn write_scenario(dir: &std::path::Path, name: &str, s: &Scenario) -> String {
    let p = dir.join(format!("{name}.toml"));
    std::fs::write(&p, s.to_toml_string().unwrap()).unwrap();
    p.to_str().unwrap().to_string()
}

fn model(s: Scenario) -> Model {
    Model::new(&Layout::new(s).unwrap()).unwrap()
}

fn problem(name: &str, f: f64) -> Problem {
    model(scenarios::builtin(name).unwrap())
        .control_problem(2.0 * PI * f)
        .unwrap()
        .into()
}

/// A one-patch pencil with the given real entries (built on a real problem, so that
/// this test needs no direct faer dependency).
fn pencil(a: [[f64; 2]; 2], b: [[f64; 2]; 2]) -> Problem {
    let mut p = problem("paper-ss", 80.0);
    for i in 0..2 {
        for j in 0..2 {
            p.dissipation[(i, j)] = c64::new(a[i][j], 0.0);
            p.reference[(i, j)] = c64::new(b[i][j], 0.0);
        }
    }
    p
}

// ---------------------------------------------------------------------------
// A voltage limit of exactly 0
// ---------------------------------------------------------------------------

/// `--max-voltage 0` holds the patch at V = 0: the `max` strategy equals the passive
/// one (dual by default and clarabel), and the paper's rule says that it breaks the limit.
#[test]
fn a_voltage_limit_of_zero_holds_the_patch_passive() {
    for solver in [None, Some("clarabel")] {
        let mut args = vec![
            "eval",
            "paper-ss",
            "--freq",
            "80",
            "--max-voltage",
            "0",
            "--json",
        ];
        if let Some(s) = solver {
            args.extend(["--solver", s]);
        }
        let (code, out, err) = acld(&args);
        assert_eq!(code, 0, "{args:?}: {err}");
        let v = finite_json(&out);
        let max = &v["strategies"]["max"];
        let passive = &v["strategies"]["passive"];
        assert!(max["error"].is_null(), "{args:?}: {max}");
        assert_eq!(max["voltages"][0]["abs"].as_f64(), Some(0.0), "{max}");
        let (em, ep) = (
            max["loss_factor"].as_f64().unwrap(),
            passive["loss_factor"].as_f64().unwrap(),
        );
        assert!((em - ep).abs() <= 1e-12 * ep, "{em} vs {ep}");
        let note = v["strategies"]["paper"]["note"].as_str().unwrap_or("");
        assert!(note.contains("exceeds the voltage limit"), "{note}");
    }
    // The same through a scenario file.
    let dir = temp_dir("vmax0");
    let mut s = scenarios::builtin("paper-ss").unwrap();
    s.patches[0].max_voltage = Some(0.0);
    let path = write_scenario(&dir, "vmax0", &s);
    let (code, out, err) = acld(&["eval", &path, "--freq", "80", "--json", "--no-sound-power"]);
    assert_eq!(code, 0, "{err}");
    finite_json(&out);
}

// ---------------------------------------------------------------------------
// Degenerate pencils: typed errors, printed plainly
// ---------------------------------------------------------------------------

/// One flexural mode: B is rank one and the loss factor unbounded. `eval` succeeds,
/// the passive strategy is a number, and `paper` and `max` carry `{"error": ...}`.
#[test]
fn a_rank_one_reference_form_is_reported_unbounded() {
    let eval = |extra: &[&str]| {
        let base = ["eval", "paper-ss", "--freq", "80", "--modes-flexural", "1"];
        acld(&[&base[..], extra].concat())
    };
    let (code, out, err) = eval(&["--json"]);
    assert_eq!(code, 0, "{err}");
    let v = finite_json(&out);
    assert!(v["strategies"]["passive"]["loss_factor"].as_f64().unwrap() > 0.0);
    for s in ["paper", "max"] {
        let e = v["strategies"][s]["error"]
            .as_str()
            .unwrap_or_else(|| panic!("{s}: {v}"));
        assert!(
            e.contains("unbounded") && e.contains("singular"),
            "{s}: {e}"
        );
    }
    // The table prints the reason too.
    let (code, out, _) = eval(&[]);
    assert_eq!(code, 0);
    assert!(out.contains("max: loss factor unbounded"), "{out}");
    // Newton and dual say the same in their own words, without NaN.
    for solver in ["newton", "dual"] {
        let (code, out, err) = eval(&["--solver", solver, "--json", "--no-sound-power"]);
        assert_eq!(code, 0, "{solver}: {err}");
        let v = finite_json(&out);
        let max = &v["strategies"]["max"];
        if let Some(e) = max["error"].as_str() {
            assert!(
                e.contains("unbounded") || e.contains(solver),
                "{solver}: {e}"
            );
        }
    }
}

/// Synthetic pencils: a direction at infinity, a singular B, A proportional to B.
#[test]
fn degenerate_pencils_are_typed_errors() {
    let eigen = EigenMaximizer::new();
    let general = EigenMaximizer::general();
    // A = diag(1, 0), B = I: the top eigenvector is [1, 0], z_n = 0.
    let p = pencil([[1.0, 0.0], [0.0, 0.0]], [[1.0, 0.0], [0.0, 1.0]]);
    for s in [&eigen, &general] {
        let e = s.solve_case(&p).unwrap_err();
        assert!(matches!(e, SolveError::AtInfinity { .. }), "{e}");
        let m = e.to_string();
        assert!(
            m.contains("at infinity") && m.contains("|V| grows without bound"),
            "{m}"
        );
    }
    // B rank one.
    let p = pencil([[1.0, 0.2], [0.2, 1.0]], [[1.0, 1.0], [1.0, 1.0]]);
    for s in [&eigen, &general] {
        let e = s.solve_case(&p).unwrap_err();
        assert!(matches!(e, SolveError::Unbounded { .. }), "{e}");
    }
    // A = 3 B: every voltage is critical.
    let p = pencil([[3.0, 0.3], [0.3, 3.0]], [[1.0, 0.1], [0.1, 1.0]]);
    let e = eigen.solve_case(&p).unwrap_err();
    assert!(matches!(e, SolveError::NotUnique { .. }), "{e}");
    assert!(acld::direct::PaperRule.solve_case(&p).is_err());
    // Non-finite entries are refused, not propagated.
    let mut p = pencil([[1.0, 0.2], [0.2, 1.0]], [[1.0, 0.1], [0.1, 1.0]]);
    p.dissipation[(0, 1)] = c64::new(f64::NAN, 0.0);
    for s in [&eigen as &dyn VoltageSolver, &acld::direct::PaperRule] {
        let e = s.solve_case(&p).unwrap_err();
        assert!(e.to_string().contains("non-finite"), "{e}");
    }
}

/// Newton capped at one iteration: a typed NoConvergence (or a reduced-accuracy
/// status), never a silent wrong answer; its message says what was tried.
#[cfg(feature = "iterative")]
#[test]
fn newton_without_convergence_is_reported() {
    use acld::core::SolveStatus;
    use acld::iterative::{Newton, NewtonSettings};
    let settings = NewtonSettings::builder()
        .max_iter(1)
        .max_restarts(0)
        .build()
        .unwrap();
    let newton = Newton::new(settings);
    let mut failed = 0;
    for f in [37.0, 80.0, 410.0, 777.0] {
        let p = problem("paper-ss", f);
        let best = EigenMaximizer::new().solve_case(&p).unwrap();
        match newton.solve_case(&p) {
            Err(SolveError::NoConvergence {
                solver,
                iterations,
                residual,
                tried,
            }) => {
                failed += 1;
                assert_eq!(solver, "newton");
                assert!(iterations >= 1 && residual.is_finite() && !tried.is_empty());
            }
            Err(e) => panic!("{f} Hz: unexpected {e}"),
            Ok(sol) => {
                assert!(sol.loss_factor.is_finite());
                if sol.status == SolveStatus::Solved {
                    assert!((sol.loss_factor - best.loss_factor).abs() <= 1e-6 * best.loss_factor);
                }
            }
        }
    }
    assert!(failed > 0, "one iteration should not converge from V = 0");
    assert!(NewtonSettings::builder().max_iter(0).build().is_err());
}

/// Clarabel stalled (one iteration) and dual capped: typed errors or reduced-accuracy
/// results that still honour the limit.
#[cfg(feature = "multi")]
#[test]
fn conic_and_dual_solvers_stalled_are_reported() {
    use acld::multi::{Clarabel, Dual, DualSettings};
    let mut p = problem("paper-ss", 80.0);
    let free = EigenMaximizer::new().solve_case(&p).unwrap();
    let lim = 0.3 * free.voltages[0].norm();
    p.max_voltage = Some(vec![lim]);
    let stalled = Clarabel {
        max_iterations: 1,
        ..Clarabel::default()
    };
    let dual = Dual::new(DualSettings::builder().max_iterations(1).build().unwrap());
    for s in [&stalled as &dyn VoltageSolver, &dual] {
        match s.solve_case(&p) {
            Err(e) => {
                let m = e.to_string();
                assert!(m.contains(s.name()), "{m}");
                assert!(!m.contains("NaN"), "{m}");
            }
            Ok(sol) => {
                assert!(sol.loss_factor.is_finite());
                assert!(sol.voltages[0].norm() <= lim * (1.0 + 1e-6), "{}", s.name());
            }
        }
    }
    // A negative or NaN limit given directly to a backend is refused.
    for bad in [-1.0, f64::NAN] {
        p.max_voltage = Some(vec![bad]);
        for s in [
            &Clarabel::default() as &dyn VoltageSolver,
            &Dual::new(Default::default()),
        ] {
            assert!(s.solve_case(&p).is_err(), "{} accepted {bad}", s.name());
        }
    }
}

// ---------------------------------------------------------------------------
// Singular dynamic stiffness through the CLI
// ---------------------------------------------------------------------------

/// An undamped treatment (constant modulus with zero loss, eta_b = 0) evaluated
/// exactly at a natural frequency: a plain error or a finite result, never a panic or NaN.
#[test]
fn exactly_at_an_undamped_natural_frequency_through_the_cli() {
    let dir = temp_dir("undamped");
    let mut s = scenarios::builtin("paper-ss").unwrap();
    s.modes.flexural = 6;
    s.modes.longitudinal = 4;
    s.patches[0].viscoelastic.modulus = acld::core::viscoelastic::ModulusModel::Constant(
        acld::core::viscoelastic::ConstantModulus {
            storage: 1e6,
            loss_factor: 0.0,
        },
    );
    let path = write_scenario(&dir, "undamped", &s);
    let (vals, _) = model(s).undamped_eigen(1.0).unwrap();
    for lambda in vals.iter().take(3) {
        let f = format!("{}", lambda.sqrt() / (2.0 * PI));
        if let Some(err) = finite_or_error(&["eval", &path, "--freq", &f, "--json"]) {
            assert!(err.contains("singular dynamic stiffness"), "{err}");
        }
    }
}

// ---------------------------------------------------------------------------
// No NaN or infinity in any output
// ---------------------------------------------------------------------------

/// Extreme but valid frequencies, every boundary, several backends: finite JSON.
#[test]
fn eval_json_is_finite_at_extreme_frequencies() {
    for name in [
        "validation",
        "paper-ss",
        "paper-clamped",
        "paper-cantilever",
    ] {
        for f in ["1e-6", "0.01", "1", "999.9", "20000", "1e7"] {
            if let Some(err) = finite_or_error(&[
                "eval",
                name,
                "--freq",
                f,
                "--json",
                "--modes-flexural",
                "6",
                "--modes-longitudinal",
                "4",
            ]) {
                assert!(err.starts_with("error: "), "{name} {f}: {err}");
            }
        }
    }
}

/// Frequencies beyond any meaningful range (the fuzz harness found 4e96 Hz) are refused
/// with a message, not answered with `"loss_factor": null` (the response underflows).
/// Needs `Model::respond` (or `Evaluator::evaluate_with` and `acld eval`) to refuse
/// frequencies above `acld::core::layout::FREQUENCY.1` = 1e7 Hz.
#[test]
fn absurd_frequencies_are_refused() {
    for f in ["1e100", "1e300", "1e9"] {
        if let Some(err) = finite_or_error(&[
            "eval",
            "paper-ss",
            "--freq",
            f,
            "--json",
            "--no-sound-power",
        ]) {
            assert!(err.contains("--freq") || err.contains("freq"), "{f}: {err}");
            assert!(err.contains("allowed"), "{f}: {err}");
        }
    }
}

/// A sweep's CSV holds no NaN or infinity, and a failing strategy leaves empty cells.
#[test]
fn sweep_csv_is_finite() {
    let dir = temp_dir("csv");
    let out = dir.join("s.csv");
    let (code, _, err) = acld(&[
        "sweep",
        "paper-ss",
        "--from",
        "1",
        "--to",
        "1000",
        "--points",
        "25",
        "--log",
        "--modes-flexural",
        "1",
        "--no-sound-power",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let text = std::fs::read_to_string(&out).unwrap();
    for bad in ["NaN", "nan", "inf"] {
        assert!(!text.contains(bad), "`{bad}` in {text}");
    }
    assert_eq!(text.lines().count(), 26);
}

// ---------------------------------------------------------------------------
// Outputs are never half-written
// ---------------------------------------------------------------------------

fn leftovers(dir: &std::path::Path) -> Vec<String> {
    acld_testkit::cli::hidden_temporaries(dir)
}

/// The quick sweep on 4/4 modes into `out`, then `extra`.
fn sweep_into<'a>(out: &'a std::path::Path, extra: &[&'a str]) -> Vec<&'a str> {
    let modes = [
        "--modes-flexural",
        "4",
        "--modes-longitudinal",
        "4",
        "--out",
    ];
    [
        &THREE_ROW_SWEEP[..],
        &modes,
        &[out.to_str().unwrap()],
        extra,
    ]
    .concat()
}

/// A sweep into a missing directory fails cleanly; a failing sweep leaves an existing
/// file untouched and no temporary file; an output path that is a directory fails
/// and leaves no temporary file; a successful one replaces the file whole.
#[test]
fn outputs_are_written_whole_or_not_at_all() {
    let dir = temp_dir("atomic");
    // Missing directory.
    let missing = dir.join("no").join("such").join("dir").join("s.csv");
    ACLD.refused(&sweep_into(&missing, &[]), &["cannot write"]);
    assert!(!missing.exists() && !dir.join("no").exists());
    // A failing sweep (an unknown solver) leaves the old file as it was.
    let out = dir.join("s.csv");
    std::fs::write(&out, "old contents\n").unwrap();
    ACLD.refused(
        &sweep_into(&out, &["--solver", "magic"]),
        &["unknown solver `magic`", "--solver"],
    );
    assert_eq!(std::fs::read_to_string(&out).unwrap(), "old contents\n");
    assert!(leftovers(&dir).is_empty(), "{:?}", leftovers(&dir));
    // An output path that is a directory.
    let as_dir = dir.join("a-directory.csv");
    std::fs::create_dir_all(&as_dir).unwrap();
    ACLD.refused(&sweep_into(&as_dir, &[]), &["cannot write"]);
    assert!(
        as_dir.is_dir() && leftovers(&dir).is_empty(),
        "{:?}",
        leftovers(&dir)
    );
    // A successful one replaces the file whole.
    let (code, _, err) = acld(&sweep_into(&out, &[]));
    assert_eq!(code, 0, "{err}");
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(
        !text.contains("old contents") && text.lines().count() == 4,
        "{text}"
    );
    assert!(leftovers(&dir).is_empty(), "{:?}", leftovers(&dir));
}

// ---------------------------------------------------------------------------
// Solver properties
// ---------------------------------------------------------------------------

fn two_patch_problem(f: f64, boundary: usize) -> Problem {
    let mut s = scenarios::builtin("paper-ss").unwrap();
    s.beam.boundary = acld::core::Boundary::ALL[boundary];
    s.modes.flexural = 6;
    s.modes.longitudinal = 4;
    let s = s.with_patch_extents(&[(0.05, 0.3), (0.55, 0.85)]).unwrap();
    model(s).control_problem(2.0 * PI * f).unwrap().into()
}

fn voltage() -> impl Strategy<Value = c64> {
    (-300.0f64..300.0, -300.0f64..300.0).prop_map(|(re, im)| c64::new(re, im))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 16, ..ProptestConfig::default() })]

    /// No voltage beats the eigen maximum (and the maximum beats passive).
    #[test]
    fn no_voltage_beats_the_eigen_maximum(
        f in 1.0f64..1000.0,
        boundary in 0usize..3,
        vs in prop::collection::vec(prop::collection::vec(voltage(), 2), 8),
    ) {
        let p = two_patch_problem(f, boundary);
        let best = EigenMaximizer::new().solve_case(&p).unwrap();
        let eta0 = p.loss_factor(&[c64::new(0.0, 0.0); 2]);
        prop_assert!(best.loss_factor >= eta0 * (1.0 - 1e-12));
        for v in &vs {
            prop_assert!(p.loss_factor(v) <= best.loss_factor * (1.0 + 1e-9));
            let scaled: Vec<c64> = v.iter().map(|x| x * 1e-3).collect();
            prop_assert!(p.loss_factor(&scaled) <= best.loss_factor * (1.0 + 1e-9));
        }
    }

    /// The dual honours its limits, beats every feasible random voltage (to its
    /// certificate gap) and never beats the unconstrained maximum.
    #[cfg(feature = "multi")]
    #[test]
    fn voltage_limits_hold_with_the_dual(
        f in 1.0f64..1000.0,
        boundary in 0usize..3,
        frac in prop::collection::vec(0.0f64..1.5, 2),
        vs in prop::collection::vec(prop::collection::vec((0.0f64..1.0, 0.0f64..(2.0 * PI)), 2), 6),
    ) {
        let mut p = two_patch_problem(f, boundary);
        let free = EigenMaximizer::new().solve_case(&p).unwrap();
        let lim: Vec<f64> = (0..2).map(|k| frac[k] * free.voltages[k].norm()).collect();
        p.max_voltage = Some(lim.clone());
        let dual = acld::multi::Dual::new(Default::default());
        let sol = dual.solve_case(&p).unwrap();
        for (k, (v, l)) in sol.voltages.iter().zip(&lim).enumerate() {
            prop_assert!(v.norm() <= l * (1.0 + 1e-9) + 1e-300,
                "patch {}: |V| = {} > {}", k, v.norm(), l);
        }
        prop_assert!(sol.loss_factor <= free.loss_factor * (1.0 + 1e-9));
        let gap = sol.diagnostics.certificate_gap.unwrap_or(0.0).max(0.0);
        for v in &vs {
            let v: Vec<c64> = (0..2).map(|k| c64::from_polar(lim[k] * v[k].0, v[k].1)).collect();
            prop_assert!(p.loss_factor(&v) <= sol.loss_factor + gap + 1e-9 * sol.loss_factor);
        }
    }
}

// ---------------------------------------------------------------------------
// The fuzz harness's check over a generated corpus
// ---------------------------------------------------------------------------

/// Values that have broken numerical code before.
const NASTY: [&str; 14] = [
    "0.0", "-0.0", "-1.0", "nan", "inf", "-inf", "1e308", "1e-308", "5e-324", "1e-7", "0.5", "1.0",
    "7", "1e12",
];

/// Everything the fuzz target does with one input (`fuzz/fuzz_targets/scenario_eval.rs`).
fn harness(freq: f64, toml: &str) -> Result<(), String> {
    let Ok(mut s) = Scenario::from_toml_str(toml) else {
        return Ok(());
    };
    s.modes.flexural = s.modes.flexural.min(4);
    s.modes.longitudinal = s.modes.longitudinal.min(3);
    let Ok(layout) = Layout::new(s) else {
        return Ok(());
    };
    // The elements' far-field transforms are closed forms per element, whose cost
    // does not grow with the frequency: the sound power is checked at every frequency.
    let opts = EvaluatorOptions {
        solver: None,
        sound_power: true,
    };
    let Ok(ev) = Evaluator::new(&layout, opts) else {
        return Ok(());
    };
    if let Ok(point) = ev.evaluate(freq) {
        let v = serde_json::to_value(&point).unwrap();
        if let Some(p) = null_path(&v, "") {
            return Err(format!("non-finite at {p}: {v}"));
        }
        for (_, o) in point.strategies.all() {
            if let Outcome::Failed(error) = o {
                if error.to_string().is_empty() {
                    return Err("empty error".into());
                }
            }
        }
    }
    Ok(())
}

/// Every number in each embedded scenario replaced, one at a time, by each nasty
/// value, at a few frequencies: no panic, no NaN in a returned result.
#[test]
fn mutated_scenarios_never_panic_nor_give_nan() {
    let mut failures = Vec::new();
    let mut runs = 0;
    for (name, text) in scenarios::EMBEDDED {
        let lines: Vec<&str> = text.lines().collect();
        for (i, line) in lines.iter().enumerate() {
            let Some((key, rest)) = line.split_once('=') else {
                continue;
            };
            let value = rest.split('#').next().unwrap().trim();
            if value.parse::<f64>().is_err() {
                continue;
            }
            for nasty in NASTY {
                let mut m = lines.clone();
                let new = format!("{key}= {nasty}");
                m[i] = &new;
                let toml = m.join("\n");
                for freq in [80.0, 1e-3, 5e6] {
                    runs += 1;
                    let r = std::panic::catch_unwind(|| harness(freq, &toml));
                    match r {
                        Ok(Ok(())) => {}
                        Ok(Err(e)) => failures.push(format!("{name}: `{new}` at {freq} Hz: {e}")),
                        Err(_) => failures.push(format!("{name}: `{new}` at {freq} Hz: panicked")),
                    }
                }
            }
        }
    }
    assert!(runs > 1000, "{runs}");
    assert!(
        failures.is_empty(),
        "{} of {runs} failed:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

// ---------------------------------------------------------------------------
// Issue 14, items 5 and 6: extreme but valid scenarios through every backend
// ---------------------------------------------------------------------------

/// The scenario that made the dual panic ("strictly feasible start"): three patches
/// on a clamped beam, a stiff (kappa = 1e13) layer under a 39.9 kV limit, a soft,
/// barely coupled patch limited to 1 mV, a heavy layer, 1e9 Pa.
fn issue14_scenario() -> Scenario {
    use acld::core::viscoelastic::{ModulusModel, PaperEq24};
    let mut s = scenarios::builtin("paper-ss").unwrap();
    s.beam.boundary = acld::core::Boundary::Clamped;
    let mut p1 = acld::core::Patch::paper(0.058248, 0.315605);
    p1.max_voltage = Some(39915.1);
    p1.viscoelastic.modulus = ModulusModel::PaperEq24(PaperEq24 {
        kappa: 1e13,
        alpha: 0.00536284,
        zeta: 2348.33,
        omega_hat: 8.10531,
    });
    let mut p2 = acld::core::Patch::paper(0.629191, 0.812271);
    p2.max_voltage = Some(0.001);
    p2.piezo.youngs_modulus = 2.23833e6;
    p2.piezo.density = 1e6;
    p2.piezo.d31 = 5.65224e-14;
    let mut p3 = acld::core::Patch::paper(0.828555, 0.956639);
    p3.viscoelastic.density = 1e6;
    s.patches = vec![p1, p2, p3];
    s.excitation.pressure = 1e9;
    s.modes.flexural = 12;
    s.modes.longitudinal = 1;
    s
}

/// Issue 14 item 5: `eval --freq 1` on the scenario above exits 0 with finite JSON
/// (it panicked in the dual's barrier method), and the maximum honours the limits.
#[test]
fn the_issue_14_scenario_does_not_panic() {
    let dir = temp_dir("issue14");
    let path = write_scenario(&dir, "issue14", &issue14_scenario());
    // The default backend under limits (clarabel takes one patch without `sdp`).
    for solver in ["dual"] {
        let (code, out, err) = acld(&[
            "eval",
            &path,
            "--freq",
            "1",
            "--json",
            "--no-sound-power",
            "--solver",
            solver,
        ]);
        assert_eq!(code, 0, "{solver}: {err}");
        assert!(!err.contains("panicked"), "{solver}: {err}");
        let v = finite_json(&out);
        let max = &v["strategies"]["max"];
        if max["error"].is_null() {
            let volts = max["voltages"].as_array().unwrap();
            for (k, lim) in [(0, 39915.1), (1, 0.001)] {
                let a = volts[k]["abs"].as_f64().unwrap();
                assert!(a <= lim * (1.0 + 1e-9), "{solver}: patch {k}: {a} > {lim}");
            }
        }
    }
}

/// Issue 14 item 6: a limit of 1e-300 V is a tiny voltage, not "loss factor
/// unbounded": |V| at most the limit and the passive loss factor to rounding (the
/// change a 1e-300 V voltage makes is below double precision), as 1e-30 and 0 give.
#[test]
fn a_tiny_voltage_limit_gives_a_tiny_voltage() {
    // paper-ss at 100 Hz under the limit `lim`, with `extra` flags: the JSON and
    // stderr of a run that must succeed.
    let eval = |lim: &str, extra: &[&str]| {
        let mut args = vec![
            "eval",
            "paper-ss",
            "--freq",
            "100",
            "--max-voltage",
            lim,
            "--json",
            "--no-sound-power",
        ];
        args.extend_from_slice(extra);
        let (code, out, err) = acld(&args);
        assert_eq!(code, 0, "{lim} {extra:?}: {err}");
        (finite_json(&out), err)
    };
    for lim in ["1e-300", "1e-30", "0"] {
        for solver in ["dual", "clarabel"] {
            let (v, _) = eval(lim, &["--solver", solver]);
            let max = &v["strategies"]["max"];
            assert!(max["error"].is_null(), "{lim} {solver}: {max}");
            let a = max["voltages"][0]["abs"].as_f64().unwrap();
            assert!(
                a <= lim.parse::<f64>().unwrap(),
                "{lim} {solver}: |V| = {a}"
            );
            let (em, ep) = (
                max["loss_factor"].as_f64().unwrap(),
                v["strategies"]["passive"]["loss_factor"].as_f64().unwrap(),
            );
            assert!(
                (em - ep).abs() <= 1e-12 * ep,
                "{lim} {solver}: {em} vs {ep}"
            );
        }
    }
    // The discretization error estimate of the maximum compares it with a finite
    // element reference under the same limits: a binding limit is no error (against
    // the unlimited maximum it read as 98%). The limited maximum's error is then of
    // the order of the passive one's, and no warning blames it.
    for lim in ["1e-300", "0.5"] {
        let (v, err) = eval(lim, &[]);
        let e = &v["error_estimate"];
        let (max, passive) = (
            e["max_loss_factor"].as_f64().unwrap(),
            e["passive_loss_factor"].as_f64().unwrap(),
        );
        assert!(max < 10.0 * passive.max(1e-4), "{lim}: {e}");
        assert!(!err.contains("9.8e-1"), "{lim}: {err}");
    }
}

/// One of three values of a range: its lower end, its upper end, or `nominal`.
fn pick(which: usize, range: (f64, f64), nominal: f64) -> f64 {
    match which % 3 {
        0 => range.0,
        1 => range.1,
        _ => nominal,
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    /// Extreme but valid scenarios (every range at its limits, 1 to 16 patches,
    /// mixed limits: none, 0, tiny, moderate, the largest) through every backend:
    /// typed errors or finite answers within the limits, never a panic.
    #[test]
    fn extreme_scenarios_give_typed_errors_or_finite_answers(
        count in 1usize..=16,
        boundary in 0usize..3,
        choices in prop::collection::vec(0usize..9, 16),
        limits in prop::collection::vec(0usize..5, 16),
        pressure in prop_oneof![Just(1e-9), Just(1.0), Just(1e9)],
        f_hz in prop_oneof![Just(1e-6), Just(1.0), Just(80.0), Just(3e3), Just(1e6)],
    ) {
        use acld::core::viscoelastic::limits::{DENSITY, MODULUS};
        use acld::core::viscoelastic::{ModulusModel, PaperEq24};
        let mut s = scenarios::builtin("paper-ss").unwrap();
        s.beam.boundary = [
            acld::core::Boundary::SimplySupported,
            acld::core::Boundary::Clamped,
            acld::core::Boundary::Cantilever,
        ][boundary];
        s.modes.flexural = 12;
        s.modes.longitudinal = 1;
        s.excitation.pressure = pressure;
        let share = 1.0 / count as f64;
        s.patches = (0..count)
            .map(|k| {
                let c = choices[k];
                let mut p = acld::core::Patch::paper(k as f64 * share, (k as f64 + 0.9) * share);
                p.viscoelastic.density = pick(c, DENSITY, 1250.0);
                p.piezo.density = pick(c / 3, DENSITY, 7600.0);
                p.piezo.youngs_modulus = pick(c + 1, MODULUS, 7.4e10);
                p.piezo.d31 = pick(c / 3 + 1, (5.65224e-14, acld::core::layout::MAX_D31), -1.75e-10);
                if let ModulusModel::PaperEq24(m) = &mut p.viscoelastic.modulus {
                    *m = PaperEq24 { kappa: pick(c + 2, MODULUS, m.kappa), ..*m };
                }
                p.max_voltage = match limits[k] {
                    0 => None,
                    1 => Some(0.0),
                    2 => Some(1e-300),
                    3 => Some(1.0),
                    _ => Some(acld::core::layout::MAX_VOLTAGE),
                };
                p
            })
            .collect();
        let Ok(layout) = Layout::new(s) else { return Ok(()); };
        let Ok(model) = Model::new(&layout) else { return Ok(()); };
        let Ok(problem) = model.control_problem(2.0 * PI * f_hz) else { return Ok(()); };
        let options = acld::core::SolveOptions::with_limits(layout.max_voltages());
        let unlimited = acld::core::SolveOptions::unlimited();
        let eigen = EigenMaximizer::new();
        let mut solvers: Vec<(&dyn VoltageSolver, &acld::core::SolveOptions)> = vec![
            (&acld::direct::PaperRule, &unlimited),
            (&eigen, &unlimited),
        ];
        #[cfg(feature = "iterative")]
        let newton = acld::iterative::Newton::default();
        #[cfg(feature = "iterative")]
        solvers.push((&newton, &unlimited));
        #[cfg(feature = "multi")]
        let (dual, clarabel) = (acld::multi::Dual::default(), acld::multi::Clarabel::default());
        #[cfg(feature = "multi")]
        solvers.extend([
            (&dual as &dyn VoltageSolver, &options),
            (&dual as &dyn VoltageSolver, &unlimited),
            (&clarabel as &dyn VoltageSolver, &options),
        ]);
        for (solver, opts) in solvers {
            if let Ok(sol) = solver.solve_once(&problem, opts) {
                prop_assert!(sol.loss_factor.is_finite(), "{}: {}", solver.name(), sol.loss_factor);
                for (k, v) in sol.voltages.iter().enumerate() {
                    prop_assert!(v.re.is_finite() && v.im.is_finite(), "{}", solver.name());
                    let lim = opts.limit(k);
                    prop_assert!(v.norm() <= lim * (1.0 + 1e-9), "{}: patch {k}: {} > {lim}", solver.name(), v.norm());
                }
            }
        }
        // Every strategy (passive, paper, max, min-KE, min-power, min-disp) through
        // the evaluator with each backend that takes the layout: the point is a
        // typed error or every strategy's answer is finite and within the limits
        // (a panic fails the case).
        #[cfg(feature = "multi")]
        for name in acld::solvers::available() {
            let opts = EvaluatorOptions { solver: Some(name.to_string()), sound_power: true };
            let Ok(ev) = Evaluator::new(&layout, opts) else { continue };
            let extras = [
                acld::core::Objective::KineticEnergy,
                acld::core::Objective::SoundPower,
                acld::core::Objective::Displacement(0.5),
            ];
            let Ok(ev) = ev.with_strategies(&extras) else { continue };
            let Ok(point) = ev.evaluate(f_hz) else { continue };
            for (strategy, outcome) in point.strategies.all() {
                let Outcome::Ok(r) = outcome else { continue };
                prop_assert!(
                    r.loss_factor.is_finite() && r.kinetic_energy_db.is_finite()
                        && r.sound_power_db.is_none_or(f64::is_finite),
                    "{name} {strategy:?}: {} {} {:?}", r.loss_factor, r.kinetic_energy_db, r.sound_power_db
                );
                for (k, v) in r.voltages.iter().enumerate() {
                    let lim = layout.patches()[k].max_voltage.unwrap_or(f64::INFINITY);
                    prop_assert!(v.re.is_finite() && v.im.is_finite(), "{name} {strategy:?}");
                    // The paper's rule ignores limits (it has none to honour).
                    if !matches!(strategy, acld::evaluate::Strategy::Paper) {
                        prop_assert!(v.abs <= lim * (1.0 + 1e-9), "{name} {strategy:?}: patch {}: {} > {lim}", k + 1, v.abs);
                    }
                }
            }
        }
    }
}

/// A reader that closes the pipe early (`acld ... | head -1`): the run ends as
/// other Unix tools do (SIGPIPE, nothing on stderr), not with a panic message.
#[cfg(unix)]
#[test]
fn a_closed_standard_output_ends_the_run_quietly() {
    use std::io::Read;
    use std::os::unix::process::ExitStatusExt;
    use std::process::Stdio;
    let mut child = ACLD
        .command()
        .args([
            "sweep", "paper-ss", "--points", "20000", "--out", "-", "--quiet",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("acld runs");
    let mut first = [0u8; 16];
    child
        .stdout
        .take()
        .expect("stdout")
        .read_exact(&mut first)
        .expect("some output");
    // The read end is dropped here, so the writer meets a closed pipe.
    let mut err = String::new();
    child
        .stderr
        .take()
        .expect("stderr")
        .read_to_string(&mut err)
        .expect("stderr read");
    let status = child.wait().expect("acld ends");
    assert!(!err.contains("panicked"), "stderr: {err}");
    assert!(
        status.signal() == Some(libc_sigpipe()) || status.success(),
        "status {status:?}, stderr: {err}"
    );
}

#[cfg(unix)]
fn libc_sigpipe() -> i32 {
    13
}
