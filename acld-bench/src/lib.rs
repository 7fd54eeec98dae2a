//! # acld-bench
//!
//! Shared set-up of the criterion benchmarks (`benches/*.rs`) and the insta
//! snapshots (`tests/*.rs`) of the acld workspace: the paper's scenarios at a
//! chosen mode count and patch count, a frequency near a resonance, and control
//! problems with the voltage limit active or inactive.
//!
//! Run `cargo bench -p acld-bench` (all groups) or `cargo bench -p acld-bench -- GROUP`
//! (one of `paper`, `eigen`, `newton`, `dual`, `clarabel`, `point`, `sweep`,
//! `scaling`, `baseline`); `scripts/bench-table` turns the results under
//! `target/criterion` into a markdown table.
#![warn(missing_docs)]

use acld_core::control::{ControlProblem, SolveOptions, VoltageSolver};
use acld_core::{c64, Layout, Model, Patch, Scenario};
use std::f64::consts::PI;

/// The scenarios benchmarked and snapshotted.
pub const SCENARIOS: [&str; 3] = ["paper-ss", "paper-clamped", "paper-cantilever"];

/// A built-in scenario on the assumed modes, `N5 = n5` flexural and `N3 = n3` axial
/// (pinned: the default discretization is the elements, and the benchmarks of the
/// modes and their baselines must not silently measure those).
pub fn scenario(name: &str, n5: usize, n3: usize) -> Scenario {
    let mut s = acld_core::scenarios::builtin(name).expect("built-in scenario");
    s.discretization.method = acld_core::layout::Method::Modes;
    s.modes.flexural = n5;
    s.modes.longitudinal = n3;
    s
}

/// `s` with `count` of the paper's patches spread evenly along the beam
/// (each covering 80% of its `1/count` share); `count = 1` keeps the scenario's patch.
pub fn with_patches(mut s: Scenario, count: usize) -> Scenario {
    if count == 1 && s.patches.len() == 1 {
        return s;
    }
    let share = 1.0 / count as f64;
    s.patches = (0..count)
        .map(|k| {
            let start = (k as f64 + 0.1) * share;
            Patch::paper(start, start + 0.8 * share)
        })
        .collect();
    s
}

/// A validated layout.
pub fn layout(s: Scenario) -> Layout {
    Layout::new(s).expect("valid layout")
}

/// The evaluator of one point on `s` (the default solver), with or without the
/// radiated sound power: the pair whose ratio is what the sound power costs.
pub fn evaluator(s: &Scenario, sound_power: bool) -> acld::evaluate::Evaluator {
    let options = acld::evaluate::EvaluatorOptions {
        solver: None,
        sound_power,
    };
    acld::evaluate::Evaluator::new(&layout(s.clone()), options).expect("evaluator")
}

/// An assembled model.
pub fn model(s: Scenario) -> Model {
    Model::new(&layout(s)).expect("model")
}

/// `2 pi f`.
pub fn omega(freq_hz: f64) -> f64 {
    2.0 * PI * freq_hz
}

/// A frequency (Hz) at the largest passive flexural kinetic energy between 20 Hz and
/// 400 Hz (1 Hz grid): near a resonance, where the free optimum is a few volts.
pub fn resonance_hz(model: &Model) -> f64 {
    let mut ws = model.workspace();
    let mut q = vec![c64::new(0.0, 0.0); model.n_dof()];
    let zero = vec![c64::new(0.0, 0.0); model.n_patches()];
    let mut best = (f64::NEG_INFINITY, 20.0);
    for f in 20..=400 {
        let f = f as f64;
        if model.respond(omega(f), &mut ws).is_err() {
            continue;
        }
        ws.response().amplitudes_into(&zero, &mut q);
        let ke = model.kinetic_energy(omega(f), &q);
        if ke > best.0 {
            best = (ke, f);
        }
    }
    best.1
}

/// The free (unlimited) optimum of `problem`: the eigen maximizer's voltages.
pub fn free_optimum(problem: &ControlProblem) -> Vec<c64> {
    acld_direct::EigenMaximizer::new()
        .solve_once(problem, &SolveOptions::unlimited())
        .expect("eigen maximizer")
        .voltages
}

/// The same limit on every patch of `problem`: `factor` times the largest free
/// optimum magnitude (`0.5`: active; `10`: inactive).
pub fn limited(problem: &ControlProblem, factor: f64) -> SolveOptions {
    let v = free_optimum(problem);
    let vmax = v.iter().map(|z| z.norm()).fold(0.0, f64::max);
    SolveOptions::with_limits(Some(vec![factor * vmax; problem.n_patches()]))
}

/// The pencil of a benchmark and its three options: free, limit inactive, limit active.
pub struct Problems {
    /// Frequency (Hz).
    pub freq_hz: f64,
    /// The pencil.
    pub pencil: ControlProblem,
    /// No limit.
    pub free: SolveOptions,
    /// Limit at 10x the free optimum.
    pub inactive: SolveOptions,
    /// Limit at half the free optimum.
    pub active: SolveOptions,
}

/// [`Problems`] of `model` near its first strong resonance.
pub fn problems(model: &Model) -> Problems {
    let freq_hz = resonance_hz(model);
    let pencil = model.control_problem(omega(freq_hz)).expect("problem");
    Problems {
        freq_hz,
        inactive: limited(&pencil, 10.0),
        active: limited(&pencil, 0.5),
        free: SolveOptions::unlimited(),
        pencil,
    }
}

/// `n` frequencies evenly spaced over `[from, to]` Hz.
pub fn frequencies(n: usize, from_hz: f64, to_hz: f64) -> Vec<f64> {
    if n == 1 {
        return vec![from_hz];
    }
    (0..n)
        .map(|i| from_hz + (to_hz - from_hz) * i as f64 / (n - 1) as f64)
        .collect()
}

/// Rounds every number in a JSON value to `digits` significant digits (snapshots).
pub fn round_json(v: &mut serde_json::Value, digits: i32) {
    use serde_json::Value;
    match v {
        Value::Number(n) if n.is_f64() => {
            let x = n.as_f64().unwrap_or(0.0);
            *v = match round_sig(x, digits) {
                Some(r) => serde_json::Number::from_f64(r)
                    .map(Value::Number)
                    .unwrap_or(Value::Null),
                None => Value::Null,
            };
        }
        Value::Array(a) => a.iter_mut().for_each(|x| round_json(x, digits)),
        Value::Object(o) => o.values_mut().for_each(|x| round_json(x, digits)),
        _ => {}
    }
}

/// `x` to `digits` significant digits; values below 1e-300 in magnitude become 0.
pub fn round_sig(x: f64, digits: i32) -> Option<f64> {
    if !x.is_finite() {
        return None;
    }
    if x.abs() < 1e-300 {
        return Some(0.0);
    }
    let s = format!("{:.*e}", (digits - 1).max(0) as usize, x);
    let r: f64 = s.parse().ok()?;
    Some(if r == 0.0 { 0.0 } else { r })
}
