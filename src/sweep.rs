//! Frequency sweeps: every strategy at every frequency of a grid, in parallel, and
//! the frequency response of the treated beam; both written as CSV.
//!
//! The sweep is a library call first ([`run`]); the `acld sweep` and `acld frf`
//! commands only parse arguments, call it and write the file. Each frequency is
//! independent and uses its own per-thread workspace, so the result does not depend
//! on the number of threads (rayon keeps the order of the input).
//!
//! ```
//! use acld::core::Layout;
//! use acld::evaluate::{Evaluator, EvaluatorOptions};
//! use acld::sweep::{self, Grid};
//!
//! let layout = Layout::new(acld::core::scenarios::builtin("paper-ss").unwrap()).unwrap();
//! let ev = Evaluator::new(&layout, EvaluatorOptions { solver: None, sound_power: false }).unwrap();
//! let freqs = Grid::Step { from_hz: 70.0, to_hz: 72.0, step_hz: 1.0 }.frequencies().unwrap();
//! let rows = sweep::run(&ev, &freqs);
//! assert_eq!(rows.len(), 3);
//! let csv = sweep::csv(&rows, 1, false);
//! assert!(csv.starts_with("freq [Hz],"));
//! ```

use crate::error::Error;
use crate::evaluate::{Evaluator, Outcome, PointResult, Strategy, StrategyResult};
use acld_core::error::invalid;
use acld_core::{c64, AcldError, ErrorKind, Model};
use rayon::prelude::*;
use std::f64::consts::PI;
use std::fmt::Write as _;

/// Largest number of frequencies a grid may hold.
pub const MAX_POINTS: usize = acld_core::layout::MAX_POINTS;

/// A frequency grid (Hz).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Grid {
    /// `from, from + step, ...` up to and including `to` (within 1e-9 of a step).
    Step {
        /// First frequency (Hz).
        from_hz: f64,
        /// Last frequency (Hz).
        to_hz: f64,
        /// Step (Hz).
        step_hz: f64,
    },
    /// `points` frequencies from `from` to `to`, both included, evenly spaced in
    /// frequency or (with `log`) in its logarithm.
    Points {
        /// First frequency (Hz).
        from_hz: f64,
        /// Last frequency (Hz).
        to_hz: f64,
        /// How many frequencies.
        points: usize,
        /// Logarithmic spacing.
        log: bool,
    },
}

impl Grid {
    /// The frequencies, ascending; an error names the bad field.
    pub fn frequencies(&self) -> Result<Vec<f64>, Error> {
        let plan = self.plan()?;
        Ok((0..plan.len()).map(|i| plan.at(i)).collect())
    }

    /// The grid checked, its frequencies computed one at a time (no list held).
    pub fn plan(&self) -> Result<GridPlan, Error> {
        let (from, to) = match *self {
            Grid::Step { from_hz, to_hz, .. } | Grid::Points { from_hz, to_hz, .. } => {
                (from_hz, to_hz)
            }
        };
        acld_core::layout::check_frequency("--from", from)?;
        acld_core::layout::check_frequency("--to", to)?;
        if to < from {
            return Err(invalid(
                "--to",
                to,
                format!("a finite frequency >= --from ({from} Hz)"),
            )
            .into());
        }
        match *self {
            Grid::Step { step_hz, .. } => {
                if !(step_hz.is_finite() && step_hz > 0.0) {
                    return Err(invalid("--step", step_hz, "a finite step > 0 Hz").into());
                }
                // Up to --to: the last step at or below it (within 1e-9 of a step).
                let count = ((to - from) / step_hz + 1e-9).floor() + 1.0;
                if count > MAX_POINTS as f64 {
                    return Err(invalid(
                        "--step",
                        step_hz,
                        format!(
                            "a step giving at most {MAX_POINTS} frequencies from --from to --to (this gives {count:.3e}; the smallest step here is {} Hz)",
                            fmt_num((to - from) / (MAX_POINTS - 1) as f64)
                        ),
                    )
                    .into());
                }
                Ok(GridPlan {
                    from,
                    to,
                    step: step_hz,
                    count: count as usize,
                    log: false,
                    points: false,
                    decimals: decimals(&[from, step_hz]),
                })
            }
            Grid::Points { points, log, .. } => {
                if points == 0 || points > MAX_POINTS {
                    return Err(invalid(
                        "--points",
                        points,
                        format!("an integer from 1 to {MAX_POINTS}"),
                    )
                    .into());
                }
                if points > 1 && to == from {
                    return Err(invalid(
                        "--points",
                        points,
                        format!(
                            "1 when --from = --to = {} Hz (else the same frequency {points} times), or --to > --from",
                            fmt_num(from)
                        ),
                    )
                    .into());
                }
                let step = if points > 1 {
                    (to - from) / (points - 1) as f64
                } else {
                    0.0
                };
                Ok(GridPlan {
                    from,
                    to,
                    step,
                    count: points,
                    log,
                    points: true,
                    decimals: if log {
                        None
                    } else {
                        decimals(&[from, to, step])
                    },
                })
            }
        }
    }
}

/// A checked grid: `len()` frequencies, the `i`-th from [`GridPlan::at`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GridPlan {
    from: f64,
    to: f64,
    step: f64,
    count: usize,
    log: bool,
    /// A `--points` grid (its last frequency is `to` exactly).
    points: bool,
    /// Decimal places of the inputs, to round away the float noise of `from + i step`.
    decimals: Option<usize>,
}

impl GridPlan {
    /// How many frequencies.
    pub fn len(&self) -> usize {
        self.count
    }

    /// Whether the grid is empty (never, once checked).
    pub fn is_empty(&self) -> bool {
        self.count == 0
    }

    /// The `i`-th frequency (Hz); the first is `from`, the last `to` for `--points`
    /// and the last step at or below `to` for `--step`.
    pub fn at(&self, i: usize) -> f64 {
        if i == 0 {
            return self.from;
        }
        if i + 1 >= self.count && self.points {
            return self.to;
        }
        let x = if self.log {
            let t = i as f64 / (self.count - 1) as f64;
            self.from * (self.to / self.from).powf(t)
        } else {
            self.from + i as f64 * self.step
        };
        match self.decimals {
            // 1 + 7 * 0.1 = 1.7000000000000002: back to the 1.7 the user meant.
            Some(d) => format!("{x:.d$}").parse().unwrap_or(x),
            None => x,
        }
    }
}

/// The decimal places of the shortest representations of `xs`, when all have at most 12.
fn decimals(xs: &[f64]) -> Option<usize> {
    let mut most = 0;
    for x in xs {
        let s = format!("{x}");
        let d = s.split_once('.').map_or(0, |(_, f)| f.len());
        if d > 12 {
            return None;
        }
        most = most.max(d);
    }
    Some(most)
}

/// One frequency of a sweep: everything the evaluator computed, or why it could not.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    /// Frequency (Hz).
    pub freq_hz: f64,
    /// The point, or the model's error at this frequency (e.g. a singular dynamic stiffness).
    pub result: Result<PointResult, AcldError>,
}

impl Row {
    /// The point, if the model could be solved here.
    pub fn point(&self) -> Option<&PointResult> {
        self.result.as_ref().ok()
    }

    /// The passive strategy, if any.
    pub fn passive(&self) -> Option<&StrategyResult> {
        self.point().map(|p| p.strategies.passive())
    }

    /// The paper's rule, if it succeeded here.
    pub fn paper(&self) -> Option<&StrategyResult> {
        self.strategy("paper")
    }

    /// The maximum, if it succeeded here.
    pub fn max(&self) -> Option<&StrategyResult> {
        self.strategy("max")
    }

    /// A strategy by key (`passive`, `paper`, `max`, `min_ke`, `min_power`,
    /// `min_disp`), if it succeeded here.
    pub fn strategy(&self, key: &str) -> Option<&StrategyResult> {
        self.point()?.strategies.result(key)
    }

    /// The kind of trouble of strategy `key` here: the model's error, the
    /// strategy's, or `None` (it succeeded, or it was not computed).
    pub fn error_kind(&self, key: &str) -> Option<ErrorKind> {
        match &self.result {
            Err(e) => Some(e.kind()),
            Ok(p) => p.strategies.by_key(key)?.error().map(|e| e.kind()),
        }
    }
}

/// Every strategy at every frequency, in parallel over frequencies (rayon's global
/// pool, or the pool this is `install`ed in). The rows are in the order of `freqs`.
pub fn run(evaluator: &Evaluator, freqs: &[f64]) -> Vec<Row> {
    run_observed(evaluator, freqs, &|| {})
}

/// [`run`], calling `tick` once per finished frequency (from any thread), e.g. to
/// advance a progress bar.
pub fn run_observed(evaluator: &Evaluator, freqs: &[f64], tick: &(dyn Fn() + Sync)) -> Vec<Row> {
    freqs
        .par_iter()
        .map_init(
            || evaluator.workspace(),
            |ws, &freq_hz| {
                let result = evaluator.evaluate_with(freq_hz, ws);
                tick();
                Row { freq_hz, result }
            },
        )
        .collect()
}

/// Frequencies evaluated at a time by [`run_chunked`] and [`frf_chunked`]: memory
/// bounded whatever the grid's size, and work enough per chunk for every thread.
pub const CHUNK: usize = 4096;

/// Every strategy at every frequency of `plan`, in parallel within chunks of
/// [`CHUNK`] frequencies; each row goes to `sink` in order of frequency and is then
/// dropped, so that a sweep of any length holds one chunk.
pub fn run_chunked<E>(
    evaluator: &Evaluator,
    plan: &GridPlan,
    tick: &(dyn Fn() + Sync),
    mut sink: impl FnMut(&Row) -> Result<(), E>,
) -> Result<(), E> {
    let mut freqs = Vec::with_capacity(CHUNK.min(plan.len()));
    let mut i = 0;
    while i < plan.len() {
        freqs.clear();
        freqs.extend((i..(i + CHUNK).min(plan.len())).map(|j| plan.at(j)));
        for r in &run_observed(evaluator, &freqs, tick) {
            sink(r)?;
        }
        i += freqs.len();
    }
    Ok(())
}

/// The strategies of the columns of `evaluator`'s rows, in CSV order (what
/// [`strategies_of`] finds in its rows, known before any row).
pub fn strategies_of_evaluator(evaluator: &Evaluator) -> Vec<Strategy> {
    let mut out = BASE.to_vec();
    out.extend(evaluator.extras().iter().map(|&o| Strategy::Min(o)));
    out
}

/// One row as a JSON object: the `eval --json` document, or `freq_hz`, `error`
/// and its short `kind` where the model had no answer.
pub fn json_row(row: &Row) -> serde_json::Value {
    match &row.result {
        Ok(p) => serde_json::to_value(p).unwrap_or(serde_json::Value::Null),
        Err(e) => serde_json::json!({
            "freq_hz": row.freq_hz,
            "error": e.to_string(),
            "kind": e.kind(),
        }),
    }
}

/// The word written in a status column for an error of `kind`. These are the
/// words the columns have always had (`failed` covers the kinds that had no word
/// of their own); a program reading the CSV can rely on them.
pub fn status_word(kind: ErrorKind) -> &'static str {
    match kind {
        ErrorKind::Unsupported => "unsupported",
        ErrorKind::Unbounded => "unbounded",
        ErrorKind::AtInfinity => "at-infinity",
        ErrorKind::NotUnique => "not-unique",
        ErrorKind::NoConvergence => "no-convergence",
        ErrorKind::SingularDynamicStiffness => "singular",
        ErrorKind::InvalidInput => "invalid-input",
        ErrorKind::Parse
        | ErrorKind::UnknownScenario
        | ErrorKind::NonFinite
        | ErrorKind::OutsideTable
        | ErrorKind::NotUniqueMinimizer
        | ErrorKind::Failed => "failed",
    }
}

/// A number as written to CSV: empty when not finite (NaN and infinity never reach
/// a file), otherwise the shortest representation that reads back exactly.
pub fn fmt_num(x: f64) -> String {
    if !x.is_finite() {
        String::new()
    } else if x == 0.0 || (1e-4..1e6).contains(&x.abs()) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

/// Phase of a complex amplitude in degrees, in (-180, 180].
pub fn phase_deg(re: f64, im: f64) -> f64 {
    im.atan2(re).to_degrees()
}

/// The strategies every sweep has, in CSV order.
pub const BASE: [Strategy; 3] = [Strategy::Passive, Strategy::Paper, Strategy::Max];

/// The sweep's CSV header: every column named with its unit in brackets.
pub fn csv_header(n_patches: usize, sound_power: bool) -> Vec<String> {
    csv_header_with(n_patches, sound_power, &BASE)
}

/// The strategies of the rows' columns, in CSV order: passive, paper, max, then
/// the response minimizers present in any row (`min_ke`, `min_power`, `min_disp`).
pub fn strategies_of(rows: &[Row]) -> Vec<Strategy> {
    let mut out = BASE.to_vec();
    for p in rows.iter().filter_map(Row::point) {
        for (s, _) in p.strategies.all() {
            if !out.iter().any(|x| x.key() == s.key()) {
                out.push(*s);
            }
        }
    }
    out
}

fn strategy_columns(h: &mut Vec<String>, s: Strategy, n_patches: usize, sound_power: bool) {
    let s = s.key();
    h.push(format!("{s}_status [ok|error kind]"));
    for k in 1..=n_patches {
        h.push(format!("{s}_V{k}_abs [V]"));
        h.push(format!("{s}_V{k}_phase [deg]"));
        h.push(format!("{s}_E{k} [V/m]"));
    }
    h.push(format!("{s}_loss_factor [-]"));
    h.push(format!("{s}_KE [dB re 1e-12 J]"));
    if sound_power {
        h.push(format!("{s}_SWL [dB re 1e-12 W]"));
    }
}

/// The CSV header of `strategies` (as from [`strategies_of`]): the base three with
/// their second variation (paper, max), the bare beam, then the response
/// minimizers, each like `max`'s without the second variation.
pub fn csv_header_with(
    n_patches: usize,
    sound_power: bool,
    strategies: &[Strategy],
) -> Vec<String> {
    let mut h = vec!["freq [Hz]".to_string()];
    for &s in strategies.iter().filter(|s| !is_minimizer(s)) {
        strategy_columns(&mut h, s, n_patches, sound_power);
        if s.has_second_variation() {
            h.push(format!("{}_d2eta_dVdV* [1/V^2]", s.key()));
        }
    }
    h.push("bare_KE [dB re 1e-12 J]".into());
    if sound_power {
        h.push("bare_SWL [dB re 1e-12 W]".into());
    }
    for &s in strategies.iter().filter(|s| is_minimizer(s)) {
        strategy_columns(&mut h, s, n_patches, sound_power);
    }
    h
}

fn is_minimizer(s: &Strategy) -> bool {
    matches!(s, Strategy::Min(_))
}

fn strategy_cells(
    out: &mut Vec<String>,
    outcome: Result<&StrategyResult, &str>,
    n_patches: usize,
    sound_power: bool,
    second_variation: bool,
) {
    let width = 3 * n_patches + 2 + usize::from(sound_power) + usize::from(second_variation);
    match outcome {
        Err(why) => {
            out.push(why.to_string());
            out.extend(std::iter::repeat_n(String::new(), width));
        }
        Ok(r) => {
            let mut nums = Vec::with_capacity(width);
            for k in 0..n_patches {
                let v = r.voltages.get(k);
                nums.push(v.map_or(f64::NAN, |v| v.abs));
                nums.push(v.map_or(f64::NAN, |v| phase_deg(v.re, v.im)));
                nums.push(r.electric_field_v_per_m.get(k).copied().unwrap_or(f64::NAN));
            }
            nums.push(r.loss_factor);
            nums.push(r.kinetic_energy_db);
            if sound_power {
                nums.push(r.sound_power_db.unwrap_or(f64::NAN));
            }
            if second_variation {
                nums.push(r.second_variation_re.unwrap_or(f64::NAN));
            }
            let status = if nums.iter().all(|x| x.is_finite()) {
                "ok"
            } else {
                "non-finite"
            };
            out.push(status.into());
            out.extend(nums.into_iter().map(fmt_num));
        }
    }
}

/// One CSV record of a row, in the order of [`csv_header`].
pub fn csv_record(row: &Row, n_patches: usize, sound_power: bool) -> Vec<String> {
    csv_record_with(row, n_patches, sound_power, &BASE)
}

/// One CSV record of a row, in the order of [`csv_header_with`].
pub fn csv_record_with(
    row: &Row,
    n_patches: usize,
    sound_power: bool,
    strategies: &[Strategy],
) -> Vec<String> {
    let cells = |out: &mut Vec<String>, s: Strategy| {
        let cell = match &row.result {
            Err(e) => Err(status_word(e.kind())),
            Ok(p) => match p.strategies.get(s) {
                Some(Outcome::Ok(r)) => Ok(r),
                Some(Outcome::Failed(e)) => Err(status_word(e.kind())),
                None => Err("absent"),
            },
        };
        strategy_cells(out, cell, n_patches, sound_power, s.has_second_variation());
    };
    let mut out = vec![fmt_num(row.freq_hz)];
    for &s in strategies.iter().filter(|s| !is_minimizer(s)) {
        cells(&mut out, s);
    }
    match row.point() {
        None => {
            out.push(String::new());
            if sound_power {
                out.push(String::new());
            }
        }
        Some(p) => {
            out.push(fmt_num(p.bare.kinetic_energy_db));
            if sound_power {
                out.push(fmt_num(p.bare.sound_power_db.unwrap_or(f64::NAN)));
            }
        }
    }
    for &s in strategies.iter().filter(|s| is_minimizer(s)) {
        cells(&mut out, s);
    }
    out
}

/// The columns of the per-point error estimate, after every other column (issue
/// 15): the discretization, then the estimated relative errors of the passive and
/// max loss factors and of the voltages at the maximum (see
/// [`crate::accuracy::PointEstimate`]).
pub fn estimate_header() -> Vec<String> {
    [
        "discretization [modes N5/N3|elements N]",
        "est_rel_err_passive_loss_factor [-]",
        "est_rel_err_max_loss_factor [-]",
        "est_rel_err_max_V [-]",
    ]
    .map(String::from)
    .to_vec()
}

/// The cells of [`estimate_header`] for one row (empty where not estimated).
pub fn estimate_cells(row: &Row) -> Vec<String> {
    match row.point().and_then(|p| p.estimate.as_ref()) {
        None => vec![String::new(); 4],
        Some(e) => vec![
            e.discretization.clone(),
            fmt_num(e.passive_loss_factor),
            e.max_loss_factor.map(fmt_num).unwrap_or_default(),
            e.max_voltages.map(fmt_num).unwrap_or_default(),
        ],
    }
}

/// Quotes a CSV field where needed (RFC 4180).
fn field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// Appends one CSV line (fields quoted where needed) to `out`.
pub fn push_line(out: &mut String, cells: &[String]) {
    let line: Vec<String> = cells.iter().map(|c| field(c)).collect();
    out.push_str(&line.join(","));
    out.push('\n');
}

/// The whole sweep as CSV text (header, then one line per row).
pub fn csv(rows: &[Row], n_patches: usize, sound_power: bool) -> String {
    let strategies = strategies_of(rows);
    let estimated = rows
        .iter()
        .any(|r| r.point().is_some_and(|p| p.estimate.is_some()));
    let mut out = String::new();
    let mut header = csv_header_with(n_patches, sound_power, &strategies);
    if estimated {
        header.extend(estimate_header());
    }
    push_line(&mut out, &header);
    for r in rows {
        let mut cells = csv_record_with(r, n_patches, sound_power, &strategies);
        if estimated {
            cells.extend(estimate_cells(r));
        }
        push_line(&mut out, &cells);
    }
    out
}

// ---------------------------------------------------------------------------
// Frequency response (Fig. 5)
// ---------------------------------------------------------------------------

/// The displacement at one point per unit input at one frequency.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrfPoint {
    /// `w(xi)` per volt on patch 1, no external load (m/V).
    pub per_volt: c64,
    /// `w(xi)` per pascal of the scenario's uniform pressure, no voltage (m/Pa);
    /// `None` when the scenario's load is not a pure pressure.
    pub per_pascal: Option<c64>,
}

/// One frequency of a frequency response.
#[derive(Clone, Debug, PartialEq)]
pub struct FrfRow {
    /// Frequency (Hz).
    pub freq_hz: f64,
    /// The point, or the model's error at this frequency.
    pub result: Result<FrfPoint, AcldError>,
}

/// Displacement at `xi` per volt on patch 1 (column 0 of the response's transfer
/// matrix) and per pascal (the last column, the scenario's load alone, divided by
/// its pressure), at every frequency, in parallel.
pub fn frf(model: &Model, xi: f64, freqs: &[f64]) -> Result<Vec<FrfRow>, Error> {
    if !(xi.is_finite() && (0.0..=1.0).contains(&xi)) {
        return Err(invalid("--at", xi, "a position xi = x/a from 0 to 1").into());
    }
    if model.n_patches() == 0 {
        return Err(Error::NoPatch {
            needs: "the response per volt needs one",
        });
    }
    let exc = &model.layout().scenario().excitation;
    let pressure = (exc.point_forces.is_empty() && exc.pressure != 0.0).then_some(exc.pressure);
    let n = model.n_patches();
    let rows = freqs
        .par_iter()
        .map_init(
            || (model.workspace(), vec![c64::new(0.0, 0.0); model.n_dof()]),
            |(ws, q), &freq_hz| {
                let result = model.respond(2.0 * PI * freq_hz, ws).map(|()| {
                    let t = &ws.response().transfer;
                    for (i, qi) in q.iter_mut().enumerate() {
                        *qi = t[(i, 0)];
                    }
                    let per_volt = model.displacement(q, xi);
                    let per_pascal = pressure.map(|p| {
                        for (i, qi) in q.iter_mut().enumerate() {
                            *qi = t[(i, n)];
                        }
                        model.displacement(q, xi) / p
                    });
                    FrfPoint {
                        per_volt,
                        per_pascal,
                    }
                });
                FrfRow { freq_hz, result }
            },
        )
        .collect();
    Ok(rows)
}

/// [`frf`] over `plan` in chunks of [`CHUNK`] frequencies, each row to `sink` in order.
pub fn frf_chunked<E>(
    model: &Model,
    xi: f64,
    plan: &GridPlan,
    tick: &(dyn Fn() + Sync),
    mut sink: impl FnMut(&FrfRow) -> Result<(), E>,
) -> Result<Result<(), E>, String> {
    let mut freqs = Vec::with_capacity(CHUNK.min(plan.len()));
    let mut i = 0;
    while i < plan.len() {
        freqs.clear();
        freqs.extend((i..(i + CHUNK).min(plan.len())).map(|j| plan.at(j)));
        for r in &frf(model, xi, &freqs)? {
            tick();
            if let Err(e) = sink(r) {
                return Ok(Err(e));
            }
        }
        i += freqs.len();
    }
    Ok(Ok(()))
}

/// The header of [`frf_csv`].
pub fn frf_csv_header(xi: f64) -> Vec<String> {
    vec![
        "freq [Hz]".into(),
        "status [ok|error kind]".into(),
        format!("w_per_V_abs at xi={xi} [m/V]"),
        "w_per_V_phase [deg]".into(),
        format!("w_per_Pa_abs at xi={xi} [m/Pa]"),
        "w_per_Pa_phase [deg]".into(),
    ]
}

/// One record of [`frf_csv`].
pub fn frf_csv_record(r: &FrfRow) -> Vec<String> {
    let mut cells = vec![fmt_num(r.freq_hz)];
    match &r.result {
        Err(e) => {
            cells.push(status_word(e.kind()).into());
            cells.extend(std::iter::repeat_n(String::new(), 4));
        }
        Ok(p) => {
            let pa = p.per_pascal;
            let nums = [
                p.per_volt.norm(),
                phase_deg(p.per_volt.re, p.per_volt.im),
                pa.map_or(f64::NAN, |z| z.norm()),
                pa.map_or(f64::NAN, |z| phase_deg(z.re, z.im)),
            ];
            let finite = nums[..2].iter().all(|x| x.is_finite())
                && (pa.is_none() || nums[2..].iter().all(|x| x.is_finite()));
            cells.push(if finite { "ok" } else { "non-finite" }.into());
            cells.extend(nums.into_iter().map(fmt_num));
        }
    }
    cells
}

/// One frequency-response row as a JSON object (magnitudes and phases; `error`
/// and `kind` where the model had no answer; no NaN: absent values are left out).
pub fn frf_json_row(r: &FrfRow) -> serde_json::Value {
    match &r.result {
        Err(e) => {
            serde_json::json!({ "freq_hz": r.freq_hz, "error": e.to_string(), "kind": e.kind() })
        }
        Ok(p) => {
            let mut v = serde_json::json!({
                "freq_hz": r.freq_hz,
                "w_per_v_abs": p.per_volt.norm(),
                "w_per_v_phase_deg": phase_deg(p.per_volt.re, p.per_volt.im),
            });
            if let Some(z) = p.per_pascal {
                v["w_per_pa_abs"] = z.norm().into();
                v["w_per_pa_phase_deg"] = phase_deg(z.re, z.im).into();
            }
            v
        }
    }
}

/// The frequency response as CSV text.
pub fn frf_csv(rows: &[FrfRow], xi: f64) -> String {
    let mut out = String::new();
    push_line(&mut out, &frf_csv_header(xi));
    for r in rows {
        push_line(&mut out, &frf_csv_record(r));
    }
    out
}

/// Writes `contents` to `path` whole: a regular file or a missing path through a
/// temporary file in the same directory and a rename, a device, FIFO or symbolic
/// link's target in place, `-` to standard output (see [`crate::output`]).
pub fn write_atomic(path: &std::path::Path, contents: &[u8]) -> std::io::Result<()> {
    crate::output::write_atomic(path, contents)
}

/// Counts one row's failures into `counts`, by `"what: kind"` (see [`failure_summary`]).
pub fn tally_failures(row: &Row, counts: &mut std::collections::BTreeMap<String, usize>) {
    match &row.result {
        Err(e) => {
            *counts
                .entry(format!("model: {}", status_word(e.kind())))
                .or_default() += 1
        }
        Ok(_) => {
            for name in ["paper", "max"] {
                if let Some(kind) = row.error_kind(name) {
                    *counts
                        .entry(format!("{name}: {}", status_word(kind)))
                        .or_default() += 1;
                }
            }
        }
    }
}

/// The one-line text of failure counts from [`tally_failures`], if any.
pub fn failure_text(counts: &std::collections::BTreeMap<String, usize>) -> Option<String> {
    if counts.is_empty() {
        return None;
    }
    let mut s = String::new();
    for (i, (k, n)) in counts.iter().enumerate() {
        let at = if *n == 1 { "frequency" } else { "frequencies" };
        let _ = write!(s, "{}{k} at {n} {at}", if i > 0 { "; " } else { "" });
    }
    Some(s)
}

/// A one-line description of a sweep's failures, e.g. for the CLI ("paper: 3 unsupported").
pub fn failure_summary(rows: &[Row]) -> Option<String> {
    let mut counts = Default::default();
    for r in rows {
        tally_failures(r, &mut counts);
    }
    failure_text(&counts)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn step_grid_includes_both_ends() {
        let f = Grid::Step {
            from_hz: 1.0,
            to_hz: 1000.0,
            step_hz: 0.5,
        }
        .frequencies()
        .unwrap();
        assert_eq!(f.len(), 1999);
        assert_eq!(f[0], 1.0);
        assert_eq!(*f.last().unwrap(), 1000.0);
    }

    #[test]
    fn log_grid_ends_exactly() {
        let f = Grid::Points {
            from_hz: 10.0,
            to_hz: 1000.0,
            points: 3,
            log: true,
        }
        .frequencies()
        .unwrap();
        assert!((f[1] - 100.0).abs() < 1e-9);
        assert_eq!(f[2], 1000.0);
    }

    #[test]
    fn bad_grids_name_the_flag() {
        let e = Grid::Step {
            from_hz: 0.0,
            to_hz: 1.0,
            step_hz: 0.1,
        }
        .frequencies()
        .unwrap_err()
        .to_string();
        assert!(e.contains("--from"));
        let e = Grid::Points {
            from_hz: 1.0,
            to_hz: 2.0,
            points: 0,
            log: false,
        }
        .frequencies()
        .unwrap_err()
        .to_string();
        assert!(e.contains("--points"));
    }

    #[test]
    fn numbers_never_print_nan_or_inf() {
        assert_eq!(fmt_num(f64::NAN), "");
        assert_eq!(fmt_num(f64::INFINITY), "");
        assert_eq!(fmt_num(0.5), "0.5");
        assert_eq!(fmt_num(1e-12).parse::<f64>().unwrap(), 1e-12);
    }

    /// The classifier the status columns used before errors carried kinds, kept
    /// verbatim as the reference the kinds must reproduce.
    fn legacy_error_kind(message: &str) -> &'static str {
        let m = message;
        if m.contains("cannot solve this problem") || m.contains("handles at most") {
            "unsupported"
        } else if m.starts_with("loss factor unbounded") {
            "unbounded"
        } else if m.starts_with("critical direction at infinity") {
            "at-infinity"
        } else if m.starts_with("maximizer not unique") {
            "not-unique"
        } else if m.contains("did not converge") || m.starts_with("no convergence") {
            "no-convergence"
        } else if m.starts_with("singular dynamic stiffness") {
            "singular"
        } else if m.starts_with("invalid input") {
            "invalid-input"
        } else {
            "failed"
        }
    }

    /// One error of every variant that can reach a status column, with its message
    /// and kind, as the code builds them.
    fn every_error() -> Vec<(String, ErrorKind)> {
        use crate::evaluate::StrategyError;
        use acld_core::control::SolveError;
        let solve = vec![
            SolveError::Unsupported {
                solver: "paper".into(),
                reason: "it handles at most 1 patch(es), the layout has 2".into(),
            },
            SolveError::Unsupported {
                solver: "eigen".into(),
                reason: "it does not honour voltage limits (use `dual` or `clarabel`)".into(),
            },
            SolveError::Unbounded { min_eig: 1e-17 },
            SolveError::AtInfinity {
                sup_loss_factor: 3.0,
                z_n: 1e-18,
            },
            SolveError::NotUnique { loss_factor: 0.2 },
            SolveError::NoConvergence {
                solver: "newton".into(),
                iterations: 200,
                residual: 1e-3,
                tried: "trust-region Newton from the passive start".into(),
            },
            SolveError::Failed {
                solver: "clarabel".into(),
                status: "iteration limit reached".into(),
            },
            SolveError::Failed {
                solver: "dual".into(),
                status: "non-finite loss factor at the recovered voltages".into(),
            },
        ];
        let mut out: Vec<(String, ErrorKind)> = Vec::new();
        for e in &solve {
            out.push((e.to_string(), e.kind()));
            let a = AcldError::from(e.clone());
            out.push((a.to_string(), a.kind()));
            let s = StrategyError::from(e.clone());
            out.push((s.to_string(), s.kind()));
        }
        let model = [
            invalid("freq_hz", -1.0, "a finite frequency > 0 Hz"),
            AcldError::Parse("expected `=`".into()),
            AcldError::UnknownScenario {
                name: "x".into(),
                known: "paper-ss".into(),
            },
            AcldError::SingularDynamicStiffness {
                freq_hz: 10.0,
                pivot: 1e-17,
            },
            AcldError::NoConvergence {
                what: "natural-frequency fixed point of mode 1".into(),
                iterations: 200,
                residual: 1e-3,
            },
            AcldError::NonFinite {
                what: "passive loss factor".into(),
                freq_hz: 10.0,
            },
            AcldError::OutsideTable {
                table: "isd112.csv".into(),
                reduced_hz: 1e9,
                lo_hz: 1.0,
                hi_hz: 1e5,
            },
        ];
        for e in model {
            out.push((e.to_string(), e.kind()));
        }
        let nf = StrategyError::NonFinite {
            method: "eigen",
            what: "kinetic energy",
        };
        out.push((nf.to_string(), nf.kind()));
        #[cfg(feature = "multi")]
        {
            use acld_multi::strategies::MinimizeError;
            for e in [
                MinimizeError::Singular {
                    relative_pivot: 1e-14,
                },
                MinimizeError::Solver(SolveError::Failed {
                    solver: "clarabel-qp".into(),
                    status: "numerical error".into(),
                }),
                MinimizeError::Unavailable(
                    "min-power needs the sound power (drop --no-sound-power)".into(),
                ),
            ] {
                let s = StrategyError::from(e);
                out.push((s.to_string(), s.kind()));
            }
        }
        out
    }

    #[test]
    fn status_words_are_the_words_of_the_messages() {
        let all = every_error();
        assert!(all.len() > 20);
        for (message, kind) in &all {
            assert_eq!(
                status_word(*kind),
                legacy_error_kind(message),
                "{kind:?}: {message}"
            );
        }
        // Every kind that reaches a column is covered.
        for k in ErrorKind::ALL {
            if k == ErrorKind::NotUniqueMinimizer && !cfg!(feature = "multi") {
                continue;
            }
            assert!(all.iter().any(|(_, x)| *x == k), "{k:?} not exercised");
        }
    }

    #[test]
    fn the_one_deliberate_difference() {
        // A backend's own `Failed` whose status text mentions non-convergence was
        // `no-convergence` by substring; by kind it is `failed` (the backend chose
        // `Failed`, not `NoConvergence`).
        let e = acld_core::control::SolveError::Failed {
            solver: "eigen".into(),
            status: "the Hermitian eigen-decomposition of B did not converge".into(),
        };
        assert_eq!(legacy_error_kind(&e.to_string()), "no-convergence");
        assert_eq!(status_word(e.kind()), "failed");
    }
}
