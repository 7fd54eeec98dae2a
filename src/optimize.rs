//! Patch layout design: positions and lengths of 1 to 4 patches (total coverage
//! fixed, no overlap) that minimize a band-integrated response under a voltage
//! limit, or maximize the band-averaged maximum loss factor.
//!
//! Parametrization (every point feasible): `2n + 1` free reals `theta`; lengths
//! `L = coverage * (eps + (1 - n eps) softmax(theta[0..n]))`, gaps (left end, between
//! patches, right end) `g = (1 - coverage) * (eps + (1 - (n+1) eps) softmax(theta[n..]))`,
//! `eps = 0.02`. Patch k starts at `g_0 + sum_{i<k} (L_i + g_{i+1})`. Nelder-Mead
//! (argmin) searches `theta`; each cost is one model assembly and one response per
//! band frequency, the frequencies in parallel (rayon).

use crate::evaluate::{Evaluator, EvaluatorOptions};
use crate::strategies::Objective;
use acld_core::{Layout, Scenario};
use argmin::core::{CostFunction, Error as ArgminError, Executor, State};
use argmin::solver::neldermead::NelderMead;
use rayon::prelude::*;

/// Share of the coverage (or the free length) every length (or gap) keeps at least.
pub const EPS: f64 = 0.02;

/// What a layout is judged by.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LayoutObjective {
    /// Band-averaged sound power under the minimum-sound-power control (dB, minimized).
    SoundPower,
    /// Band-averaged host KE under the minimum-KE control (dB, minimized).
    KineticEnergy,
    /// Band-averaged maximum loss factor (maximized; the cost is its negative).
    LossFactor,
}

impl LayoutObjective {
    /// Parses `sound-power`, `ke`, `loss-factor`.
    pub fn parse(s: &str) -> Result<LayoutObjective, String> {
        match s {
            "sound-power" => Ok(LayoutObjective::SoundPower),
            "ke" => Ok(LayoutObjective::KineticEnergy),
            "loss-factor" => Ok(LayoutObjective::LossFactor),
            o => Err(format!(
                "invalid input: `--objective` = {o}; allowed: sound-power, ke, loss-factor"
            )),
        }
    }
}

/// The design problem.
#[derive(Clone, Debug)]
pub struct Design {
    /// The scenario (its first patch is the template of every patch).
    pub scenario: Scenario,
    /// Patch count, 1 to 4.
    pub patches: usize,
    /// Total covered share of the beam, in (0, 1).
    pub coverage: f64,
    /// Band (Hz).
    pub band: (f64, f64),
    /// Frequency points in the band (linearly spaced, both ends).
    pub points: usize,
    /// What to optimize.
    pub objective: LayoutObjective,
    /// Per-patch voltage limit (V), or none.
    pub max_voltage: Option<f64>,
}

fn softmax(x: &[f64]) -> Vec<f64> {
    let m = x.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let e: Vec<f64> = x.iter().map(|v| (v - m).exp()).collect();
    let s: f64 = e.iter().sum();
    e.iter().map(|v| v / s).collect()
}

impl Design {
    /// Checks the inputs.
    pub fn validate(&self) -> Result<(), String> {
        if !(1..=4).contains(&self.patches) {
            return Err(format!(
                "invalid input: `--patches` = {}; allowed: 1 to 4",
                self.patches
            ));
        }
        if !(self.coverage > 0.0 && self.coverage < 1.0) {
            return Err(format!(
                "invalid input: `--coverage` = {}; allowed: a share in (0, 1)",
                self.coverage
            ));
        }
        let (a, b) = self.band;
        if !(a.is_finite() && a > 0.0 && b.is_finite() && b >= a) {
            return Err(format!(
                "invalid input: `--band` = {a}-{b}; allowed: 0 < from <= to (Hz)"
            ));
        }
        if self.points < 1 || self.points > 100_000 {
            return Err(format!(
                "invalid input: `--points` = {}; allowed: 1 to 100000",
                self.points
            ));
        }
        if self.scenario.patches.is_empty() {
            return Err("the scenario has no [[patch]] to use as the template".into());
        }
        Ok(())
    }

    /// Number of free parameters, `2n + 1`.
    pub fn dim(&self) -> usize {
        2 * self.patches + 1
    }

    /// Patch extents `(start, end)` in xi of the parameters `theta`.
    pub fn extents(&self, theta: &[f64]) -> Vec<(f64, f64)> {
        let n = self.patches;
        let c = self.coverage;
        let ls: Vec<f64> = softmax(&theta[..n])
            .iter()
            .map(|s| c * (EPS + (1.0 - n as f64 * EPS) * s))
            .collect();
        let gs: Vec<f64> = softmax(&theta[n..2 * n + 1])
            .iter()
            .map(|s| (1.0 - c) * (EPS + (1.0 - (n + 1) as f64 * EPS) * s))
            .collect();
        let mut x = gs[0];
        let mut out = Vec::with_capacity(n);
        for k in 0..n {
            let end = (x + ls[k]).min(1.0);
            out.push((x, end));
            x = end + gs[k + 1];
        }
        out
    }

    /// Parameters of evenly spread, equal patches (equal lengths, equal gaps): a
    /// layout symmetric about mid-span.
    pub fn uniform_start(&self) -> Vec<f64> {
        vec![0.0; self.dim()]
    }

    /// The scenario with the patches at `extents`.
    pub fn scenario_at(&self, extents: &[(f64, f64)]) -> Result<Scenario, String> {
        let mut s = self.scenario.clone();
        s.patches.truncate(1);
        s.with_patch_extents(extents)
            .map(|s| s.with_max_voltage(self.max_voltage))
            .map_err(|e| e.to_string())
    }

    /// The band's frequencies.
    pub fn frequencies(&self) -> Vec<f64> {
        let (a, b) = self.band;
        if self.points == 1 {
            return vec![0.5 * (a + b)];
        }
        (0..self.points)
            .map(|i| a + (b - a) * i as f64 / (self.points - 1) as f64)
            .collect()
    }

    /// Per-frequency objective values (linear: J, W, or the loss factor) of a layout.
    pub fn spectrum(&self, extents: &[(f64, f64)]) -> Result<Vec<(f64, f64)>, String> {
        let layout = Layout::new(self.scenario_at(extents)?).map_err(|e| e.to_string())?;
        let sound = self.objective == LayoutObjective::SoundPower;
        let ev = Evaluator::new(
            &layout,
            EvaluatorOptions {
                solver: None,
                sound_power: sound,
            },
        )?;
        let freqs = self.frequencies();
        let obj = self.objective;
        let vals: Vec<Result<(f64, f64), String>> = freqs
            .par_iter()
            .map_init(
                || ev.workspace(),
                |ws, &f| {
                    ev.respond(f, ws).map_err(|e| e.to_string())?;
                    let v = match obj {
                        LayoutObjective::LossFactor => {
                            let p = ev.evaluate_with(f, ws).map_err(|e| e.to_string())?;
                            p.max().map(|m| m.loss_factor).ok_or("no maximum")?
                        }
                        LayoutObjective::KineticEnergy | LayoutObjective::SoundPower => {
                            let o = if obj == LayoutObjective::SoundPower {
                                Objective::SoundPower
                            } else {
                                Objective::KineticEnergy
                            };
                            let (v, _) = ev.minimizer(ws, o).map_err(|e| e.to_string())?;
                            let r = ev.measure_voltages(ws, &v);
                            let db = if sound {
                                r.sound_power_db.unwrap_or(f64::NAN)
                            } else {
                                r.kinetic_energy_db
                            };
                            10f64.powf(db / 10.0)
                        }
                    };
                    Ok((f, v))
                },
            )
            .collect();
        vals.into_iter().collect()
    }

    /// The cost of a layout: band-averaged dB (KE, power) or minus the band-averaged
    /// loss factor. A layout the model rejects costs +infinity.
    pub fn cost_of(&self, extents: &[(f64, f64)]) -> f64 {
        let Ok(sp) = self.spectrum(extents) else {
            return f64::INFINITY;
        };
        let mean = band_mean(&sp);
        let c = match self.objective {
            LayoutObjective::LossFactor => -mean,
            _ => 10.0 * mean.log10(),
        };
        if c.is_finite() {
            c
        } else {
            f64::INFINITY
        }
    }
}

/// Band average by the trapezoid rule (the value itself for one point).
pub fn band_mean(sp: &[(f64, f64)]) -> f64 {
    if sp.len() == 1 {
        return sp[0].1;
    }
    let mut s = 0.0;
    for w in sp.windows(2) {
        s += 0.5 * (w[0].1 + w[1].1) * (w[1].0 - w[0].0);
    }
    s / (sp[sp.len() - 1].0 - sp[0].0)
}

struct Problem<'a> {
    design: &'a Design,
    tick: &'a (dyn Fn() + Sync),
}

impl CostFunction for Problem<'_> {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, p: &Vec<f64>) -> Result<f64, ArgminError> {
        let c = self.design.cost_of(&self.design.extents(p));
        (self.tick)();
        Ok(c)
    }
}

/// The optimizer's result.
#[derive(Clone, Debug)]
pub struct Optimized {
    /// Starting parameters and extents and cost.
    pub start: (Vec<f64>, Vec<(f64, f64)>, f64),
    /// Best parameters, extents and cost.
    pub best: (Vec<f64>, Vec<(f64, f64)>, f64),
    /// Nelder-Mead iterations.
    pub iterations: u64,
    /// Cost evaluations.
    pub evaluations: u64,
}

/// Nelder-Mead from `start` (default: [`Design::uniform_start`]), at most `max_iters`
/// iterations, `tick` called once per cost evaluation. Never returns a layout worse
/// than the start.
pub fn optimize(
    design: &Design,
    start: Option<Vec<f64>>,
    max_iters: u64,
    tick: &(dyn Fn() + Sync),
) -> Result<Optimized, String> {
    design.validate()?;
    let x0 = start.unwrap_or_else(|| design.uniform_start());
    if x0.len() != design.dim() {
        return Err(format!(
            "start has {} parameters, need {}",
            x0.len(),
            design.dim()
        ));
    }
    let e0 = design.extents(&x0);
    let c0 = design.cost_of(&e0);
    let evals = std::sync::atomic::AtomicU64::new(0);
    let count = || {
        evals.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        tick();
    };
    let mut simplex = vec![x0.clone()];
    for i in 0..x0.len() {
        let mut v = x0.clone();
        v[i] += 0.8;
        simplex.push(v);
    }
    let solver = NelderMead::new(simplex)
        .with_sd_tolerance(1e-6)
        .map_err(|e| e.to_string())?;
    let res = Executor::new(
        Problem {
            design,
            tick: &count,
        },
        solver,
    )
    .configure(|s| s.max_iters(max_iters))
    .run()
    .map_err(|e| e.to_string())?;
    let st = res.state();
    let iterations = st.get_iter();
    let (bp, bc) = match st.get_best_param() {
        Some(p) if st.get_best_cost() < c0 => (p.clone(), st.get_best_cost()),
        _ => (x0.clone(), c0),
    };
    let be = design.extents(&bp);
    Ok(Optimized {
        start: (x0, e0, c0),
        best: (bp, be, bc),
        iterations,
        evaluations: evals.load(std::sync::atomic::Ordering::Relaxed) + 1,
    })
}

/// Mirror of a layout about mid-span (`xi -> 1 - xi`), in ascending order.
pub fn mirror(extents: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let mut m: Vec<(f64, f64)> = extents.iter().map(|&(a, b)| (1.0 - b, 1.0 - a)).collect();
    m.reverse();
    m
}
