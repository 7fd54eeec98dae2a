//! Gain tuning: the feedback gains (KP, KD per patch) that minimize the band-averaged
//! kinetic energy or sound power, or maximize the smallest closed-loop modal loss factor
//! in a band, subject to a stable closed loop with gain and phase margins and
//! `|V_k| <= Vmax_k` over the band under the scenario's reference load.
//!
//! Two precomputations make a cost evaluation cheap, so that Nelder-Mead (argmin) can
//! run from several starts in parallel:
//! - [`LoopPlant`]: the plant of the loop, `P_k(j omega) = c^T T_k(j omega)` (sensor
//!   output per volt on patch `k`, the realized GHM model), on a grid that resolves it;
//!   any controller's loop `L = sum_k C_k P_k` follows without a solve, and with it the
//!   Nyquist verdict and the margins.
//! - [`BandResponse`]: per band frequency (the scenario's own modulus), the sensor
//!   outputs per volt and per load, and the kinetic energy and sound power as
//!   Hermitian forms of `z = [V; 1]`.
//!
//! The penalty formulation ends with a feasibility check: the result is pulled back
//! towards zero gain until the fast check passes, then checked by the closed-loop
//! poles and the analysis' own margins ([`ClosedLoop::margins`]); only a result that
//! passes is returned.

use crate::analysis::{BandStability, ClosedLoop, Margins, UnresolvedCrossings};
use crate::error::{ControlError, Result};
use crate::feedback::{Feedback, PatchLoop, Sensor};
use crate::realization::HostDamping;
use acld_core::{Layout, Model};
use argmin::core::{CostFunction, Error as ArgminError, Executor};
use argmin::solver::neldermead::NelderMead;
use num_complex::Complex64 as c64;
use rayon::prelude::*;
use serde::Serialize;
use std::cell::RefCell;
use std::f64::consts::PI;

/// What the tuning optimizes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum TuneObjective {
    /// Minimize the band-averaged host kinetic energy (dB re 1e-12 J).
    KineticEnergy,
    /// Minimize the band-averaged radiated sound power (dB re 1e-12 W).
    SoundPower,
    /// Maximize the smallest closed-loop flexural modal loss factor in the band (-).
    Damping,
}

impl TuneObjective {
    /// The command-line name (`ke`, `sound-power`, `damping`).
    pub fn cli_name(&self) -> &'static str {
        match self {
            TuneObjective::KineticEnergy => "ke",
            TuneObjective::SoundPower => "sound-power",
            TuneObjective::Damping => "damping",
        }
    }
    /// The unit of the objective's value.
    pub fn unit(&self) -> &'static str {
        match self {
            TuneObjective::KineticEnergy => "dB re 1e-12 J",
            TuneObjective::SoundPower => "dB re 1e-12 W",
            TuneObjective::Damping => "-",
        }
    }
    /// What the value is, in words.
    pub fn describe(&self) -> &'static str {
        match self {
            TuneObjective::KineticEnergy => "band-averaged kinetic energy",
            TuneObjective::SoundPower => "band-averaged sound power",
            TuneObjective::Damping => "smallest closed-loop modal loss factor in the band",
        }
    }
    /// Whether larger is better.
    pub fn maximize(&self) -> bool {
        matches!(self, TuneObjective::Damping)
    }
}

/// The constraints of a design.
#[derive(Clone, Debug, PartialEq)]
pub struct Constraints {
    /// Least gain margin (dB): no change of the stability verdict for any common
    /// factor on the gains within `+-` this.
    pub gain_margin_db: f64,
    /// Least phase margin (deg).
    pub phase_margin_deg: f64,
    /// `|V_k| <= max_voltage[k]` over the band (V), if any.
    pub max_voltage: Option<Vec<f64>>,
}

impl Default for Constraints {
    fn default() -> Self {
        Constraints {
            gain_margin_db: 6.0,
            phase_margin_deg: 30.0,
            max_voltage: None,
        }
    }
}

// ---------------------------------------------------------------------------
// The loop's plant on a grid
// ---------------------------------------------------------------------------

/// `P_k(j omega)` of a single-sensor loop on a grid that resolves it.
#[derive(Clone, Debug)]
pub struct LoopPlant {
    /// Angular frequencies (rad/s), increasing.
    pub omega: Vec<f64>,
    /// `P_k(j omega_i)` at `[i * n_patches + k]` (sensor unit per volt).
    pub p: Vec<c64>,
    /// Patches.
    pub n_patches: usize,
    /// Right-half-plane poles of the plant (and the loop's filter).
    pub open_loop_unstable: usize,
    /// The margins are read up to this frequency (rad/s): the band the model
    /// resolves ([`ClosedLoop::resolves_to_hz`]).
    pub band_to_omega: f64,
}

/// Margins and the Nyquist verdict of a loop on a [`LoopPlant`]'s grid (crossings by
/// linear interpolation between grid points).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct GridMargins {
    /// Closed-loop right-half-plane poles by the Nyquist criterion, over the whole
    /// curve.
    pub unstable: i64,
    /// As [`Margins::resolved_nyquist_unstable`].
    pub resolved_unstable: i64,
    /// As [`Margins::gain_margin_db`] (crossings in the resolved band).
    pub gain_margin_db: Option<f64>,
    /// As [`Margins::phase_margin_deg`] (crossings in the resolved band).
    pub phase_margin_deg: Option<f64>,
    /// The crossings above the band.
    pub unresolved: UnresolvedCrossings,
}

impl LoopPlant {
    /// The plant of the loop of `sensor` (shared by every patch) for `layout`'s
    /// realized model, on the grid of [`ClosedLoop::loop_curve`] for unit proportional
    /// gains, with `extra` frequencies (rad/s) added (a controller's own resonances).
    pub fn new(layout: &Layout, sensor: Sensor, extra: &[f64]) -> Result<LoopPlant> {
        let np = layout.patches().len();
        let unit = ClosedLoop::new(
            layout,
            Feedback::common(np, sensor, 1.0, 0.0),
            HostDamping::Reject,
        )?;
        let mut omega: Vec<f64> = unit.loop_curve()?.iter().map(|p| p.0).collect();
        omega.extend(extra.iter().filter(|w| w.is_finite() && **w > 0.0));
        omega.sort_by(f64::total_cmp);
        omega.dedup();
        let c = unit.sensor_rows()[0].clone();
        let model = &unit.ghm_model;
        let solve = |omega: &[f64]| -> Result<Vec<Vec<c64>>> {
            omega
                .par_iter()
                .map_init(
                    || model.workspace(),
                    |ws, &w| -> Result<Vec<c64>> {
                        // Past an undamped open-loop pole on the axis, as the
                        // analysis' own curve steps (ClosedLoop::loop_curve).
                        let singular = |r: &std::result::Result<(), acld_core::AcldError>| {
                            matches!(
                                r,
                                Err(acld_core::AcldError::SingularDynamicStiffness { .. })
                            )
                        };
                        let mut r = model.respond(w, ws);
                        for f in [1.0 + 1e-7, 1.0 - 1e-7] {
                            if singular(&r) {
                                r = model.respond(w * f, ws);
                            }
                        }
                        r?;
                        let t = &ws.response().transfer;
                        Ok((0..np)
                            .map(|k| (0..c.len()).map(|i| t[(i, k)] * c[i]).sum())
                            .collect())
                    },
                )
                .collect()
        };
        let mut p = solve(&omega)?;
        // Finer than the analysis' curve (0.2 in ln L between neighbours): 0.05, so
        // that crossings interpolated in ln L are within a few hundredths of a dB.
        for _ in 0..4 {
            let mut mids = Vec::new();
            for i in 0..omega.len().saturating_sub(1) {
                let coarse = (0..np).any(|k| {
                    let (a, b) = (p[i][k], p[i + 1][k]);
                    a.norm() > 0.0 && b.norm() > 0.0 && (b / a).ln().norm() > 0.05
                });
                if coarse && omega[i + 1] - omega[i] > 1e-12 * omega[i + 1] {
                    mids.push(0.5 * (omega[i] + omega[i + 1]));
                }
            }
            if mids.is_empty() {
                break;
            }
            let pm = solve(&mids)?;
            let mut all: Vec<(f64, Vec<c64>)> = omega
                .into_iter()
                .zip(p)
                .chain(mids.into_iter().zip(pm))
                .collect();
            all.sort_by(|a, b| a.0.total_cmp(&b.0));
            (omega, p) = all.into_iter().unzip();
        }
        Ok(LoopPlant {
            omega,
            p: p.into_iter().flatten().collect(),
            n_patches: np,
            open_loop_unstable: unit.open_loop_unstable(),
            band_to_omega: 2.0 * PI * unit.resolves_to_hz()?,
        })
    }

    /// `L(j omega_i) = sum_k C_k(j omega_i) P_k(j omega_i)` for `V_k = -C_k y`.
    pub fn loop_curve(&self, controller: &dyn Fn(usize, c64) -> c64) -> Vec<(f64, c64)> {
        let np = self.n_patches;
        self.omega
            .iter()
            .enumerate()
            .map(|(i, &w)| {
                let s = c64::new(0.0, w);
                let l = (0..np)
                    .map(|k| controller(k, s) * self.p[i * np + k])
                    .sum::<c64>();
                (w, l)
            })
            .collect()
    }

    /// The Nyquist verdict and the margins of `controller`, whose own poles must be in
    /// the open left half-plane.
    pub fn margins(&self, controller: &dyn Fn(usize, c64) -> c64) -> GridMargins {
        curve_margins_to(
            &self.loop_curve(controller),
            self.open_loop_unstable,
            self.band_to_omega,
        )
    }
}

/// Margins of a sampled loop curve (see [`ClosedLoop::margins`] for the conventions),
/// every crossing counted.
pub fn curve_margins(raw: &[(f64, c64)], open_loop_unstable: usize) -> GridMargins {
    curve_margins_to(raw, open_loop_unstable, f64::INFINITY)
}

/// [`curve_margins`] with the margins read over crossings at or below `top` (rad/s),
/// those above reported apart ([`UnresolvedCrossings`]).
pub fn curve_margins_to(raw: &[(f64, c64)], open_loop_unstable: usize, top: f64) -> GridMargins {
    let mut curve = Vec::with_capacity(raw.len() + 16);
    let mut gains = Vec::new();
    let mut phases = Vec::new();
    for (i, &(w0, l0)) in raw.iter().enumerate() {
        curve.push((w0, l0));
        let Some(&(w1, l1)) = raw.get(i + 1) else {
            break;
        };
        // Interpolated in ln L (log-magnitude and unwrapped phase), in which the
        // resolved curve is nearly straight between neighbours.
        let (m0, m1) = (l0.norm().ln(), l1.norm().ln());
        let a0 = l0.arg();
        let a1 = a0 + (l1 / l0).arg();
        if !(m0.is_finite() && m1.is_finite() && a1.is_finite()) {
            continue;
        }
        // The negative real axis: arg L = pi + 2 pi k between a0 and a1.
        let (amin, amax) = (a0.min(a1), a0.max(a1));
        let mut k = ((amin - PI) / (2.0 * PI)).ceil();
        while PI + 2.0 * PI * k <= amax {
            let target = PI + 2.0 * PI * k;
            let t = if a1 != a0 {
                (target - a0) / (a1 - a0)
            } else {
                0.0
            };
            if (0.0..1.0).contains(&t) {
                let mag = (m0 + t * (m1 - m0)).exp();
                let w = w0 + t * (w1 - w0);
                gains.push((w, 1.0 / mag));
                // On the curve, so that the chords cut the real axis where the loop does.
                curve.push((w, c64::new(-mag, 0.0)));
            }
            k += 1.0;
        }
        if m0.signum() != m1.signum() {
            let t = m0 / (m0 - m1);
            let mut pm = 180.0 + (a0 + t * (a1 - a0)).to_degrees();
            pm = (pm + 180.0).rem_euclid(360.0) - 180.0;
            phases.push((w0 + t * (w1 - w0), pm));
        }
    }
    let (z1, z_resolved, gain_margin_db, phase_margin_deg, unresolved) =
        crate::analysis::split_margins(&curve, &gains, &phases, open_loop_unstable, top);
    GridMargins {
        unstable: z1,
        resolved_unstable: z_resolved,
        gain_margin_db,
        phase_margin_deg,
        unresolved,
    }
}

// ---------------------------------------------------------------------------
// The band's responses
// ---------------------------------------------------------------------------

/// Per band frequency: the sensor outputs and the response measures as forms of
/// `z = [V; 1]`, for the scenario's own modulus.
#[derive(Clone, Debug)]
pub struct BandResponse {
    /// The band's frequencies (Hz).
    pub freqs_hz: Vec<f64>,
    np: usize,
    /// `c_k^T T_j` at `[i * np * (np + 1) + k * (np + 1) + j]` (`j = np`: the load).
    s: Vec<c64>,
    /// Kinetic energy form `Q` at `[i * (np + 1)^2 + a * (np + 1) + b]` (J).
    ke: Vec<c64>,
    /// Sound power form (W), if computed.
    power: Option<Vec<c64>>,
}

/// The band's response of one controller.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BandOutcome {
    /// Mean kinetic energy over the band's frequencies (J).
    pub mean_kinetic_energy: f64,
    /// Mean sound power (W), if computed.
    pub mean_sound_power: Option<f64>,
    /// `max |V_k|` over the band, per patch (V).
    pub peak_voltage: Vec<f64>,
    /// Where each peak is (Hz).
    pub peak_voltage_freq_hz: Vec<f64>,
}

impl BandOutcome {
    /// `10 log10(KE / 1e-12 J)`.
    pub fn kinetic_energy_db(&self) -> f64 {
        acld_core::acoustics::energy_db(self.mean_kinetic_energy)
    }
    /// `10 log10(W / 1e-12 W)`.
    pub fn sound_power_db(&self) -> Option<f64> {
        self.mean_sound_power.map(acld_core::acoustics::power_db)
    }
}

/// `a^H A b` of the Hermitian form `E(q) = q^H A q`, by polarization of `E`.
fn polarize(e: &mut dyn FnMut(&[c64]) -> f64, a: &[c64], b: &[c64], buf: &mut Vec<c64>) -> c64 {
    let ea = e(a);
    let eb = e(b);
    buf.clear();
    buf.extend(a.iter().zip(b).map(|(x, y)| x + y));
    let s = e(buf);
    buf.clear();
    buf.extend(a.iter().zip(b).map(|(x, y)| x + c64::new(0.0, 1.0) * y));
    let t = e(buf);
    c64::new(0.5 * (s - ea - eb), -0.5 * (t - ea - eb))
}

impl BandResponse {
    /// Solves `model` (the scenario's own modulus) at each of `freqs_hz` (in parallel),
    /// with the sensor rows `rows` (one per patch); the sound power only if asked.
    pub fn new(
        model: &Model,
        rows: &[Vec<f64>],
        freqs_hz: &[f64],
        sound_power: bool,
    ) -> Result<BandResponse> {
        let np = model.n_patches();
        let m = np + 1;
        let parts: Vec<(Vec<c64>, Vec<c64>, Vec<c64>)> = freqs_hz
            .par_iter()
            .map_init(
                || (model.workspace(), model.radiation_workspace()),
                |(ws, rws), &f| -> Result<_> {
                    let w = 2.0 * PI * f;
                    model.respond(w, ws)?;
                    let t = &ws.response().transfer;
                    let n = t.nrows();
                    let cols: Vec<Vec<c64>> = (0..m)
                        .map(|j| (0..n).map(|i| t[(i, j)]).collect())
                        .collect();
                    let mut s = Vec::with_capacity(np * m);
                    for row in rows.iter().take(np) {
                        for col in &cols {
                            s.push(col.iter().zip(row).map(|(x, c)| x * c).sum());
                        }
                    }
                    let mut buf = Vec::with_capacity(n);
                    let mut form = |e: &mut dyn FnMut(&[c64]) -> f64| {
                        let mut q = vec![c64::new(0.0, 0.0); m * m];
                        for a in 0..m {
                            for b in a..m {
                                let v = polarize(e, &cols[a], &cols[b], &mut buf);
                                q[a * m + b] = v;
                                q[b * m + a] = v.conj();
                            }
                        }
                        q
                    };
                    let ke = form(&mut |q: &[c64]| model.kinetic_energy(w, q));
                    let power = if sound_power {
                        model.prepare_radiation(w, rws);
                        let rws = &*rws;
                        form(&mut |q: &[c64]| model.sound_power(rws, q))
                    } else {
                        Vec::new()
                    };
                    Ok((s, ke, power))
                },
            )
            .collect::<Result<_>>()?;
        let mut s = Vec::with_capacity(parts.len() * np * m);
        let mut ke = Vec::with_capacity(parts.len() * m * m);
        let mut power = Vec::new();
        for (a, b, c) in parts {
            s.extend(a);
            ke.extend(b);
            power.extend(c);
        }
        Ok(BandResponse {
            freqs_hz: freqs_hz.to_vec(),
            np,
            s,
            ke,
            power: sound_power.then_some(power),
        })
    }

    /// The closed loop's voltages at band point `i` for `V_k = -C_k(j omega) y_k`:
    /// `(I + diag(C) S_u) y = s_f`, into `v` (`scratch`: `np * (np + 1)` entries).
    fn voltages(
        &self,
        i: usize,
        controller: &dyn Fn(usize, c64) -> c64,
        kappa: &mut [c64],
        scratch: &mut [c64],
        v: &mut [c64],
    ) -> bool {
        let np = self.np;
        let m = np + 1;
        let s = c64::new(0.0, 2.0 * PI * self.freqs_hz[i]);
        let base = i * np * m;
        for (k, x) in kappa.iter_mut().enumerate().take(np) {
            *x = controller(k, s);
        }
        // Augmented matrix [I + diag(kappa) S_u | s_f].
        for k in 0..np {
            for j in 0..m {
                let sk = self.s[base + k * m + j];
                scratch[k * m + j] = if j < np {
                    kappa[k] * sk + if j == k { 1.0 } else { 0.0 }
                } else {
                    sk
                };
            }
        }
        if !solve_augmented(scratch, np) {
            return false;
        }
        for k in 0..np {
            v[k] = -kappa[k] * scratch[k * m + np];
        }
        v.iter().all(|x| x.re.is_finite() && x.im.is_finite())
    }

    /// The band's means and voltage peaks of a controller.
    pub fn evaluate(&self, controller: &dyn Fn(usize, c64) -> c64) -> Result<BandOutcome> {
        let np = self.np;
        let m = np + 1;
        let mut kappa = vec![c64::new(0.0, 0.0); np];
        let mut scratch = vec![c64::new(0.0, 0.0); np * m];
        let mut v = vec![c64::new(0.0, 0.0); np];
        let mut z = vec![c64::new(0.0, 0.0); m];
        let mut ke = 0.0;
        let mut power = 0.0;
        let mut peak = vec![0.0f64; np];
        let mut peak_f = vec![self.freqs_hz.first().copied().unwrap_or(0.0); np];
        let form = |q: &[c64], z: &[c64]| -> f64 {
            let mut acc = c64::new(0.0, 0.0);
            for a in 0..m {
                for b in 0..m {
                    acc += z[a].conj() * q[a * m + b] * z[b];
                }
            }
            acc.re
        };
        for i in 0..self.freqs_hz.len() {
            if !self.voltages(i, controller, &mut kappa, &mut scratch, &mut v) {
                return Err(ControlError::Numerical {
                    what: format!(
                        "closed-loop response at {} Hz: the loop's return difference is singular",
                        self.freqs_hz[i]
                    ),
                });
            }
            z[..np].copy_from_slice(&v);
            z[np] = c64::new(1.0, 0.0);
            ke += form(&self.ke[i * m * m..(i + 1) * m * m], &z);
            if let Some(p) = &self.power {
                power += form(&p[i * m * m..(i + 1) * m * m], &z);
            }
            for k in 0..np {
                if v[k].norm() > peak[k] {
                    peak[k] = v[k].norm();
                    peak_f[k] = self.freqs_hz[i];
                }
            }
        }
        let n = self.freqs_hz.len().max(1) as f64;
        Ok(BandOutcome {
            mean_kinetic_energy: ke / n,
            mean_sound_power: self.power.as_ref().map(|_| power / n),
            peak_voltage: peak,
            peak_voltage_freq_hz: peak_f,
        })
    }
}

/// Gaussian elimination with partial pivoting of `[A | b]` (`n x (n + 1)`, row-major)
/// in place; the solution ends in the last column. False if singular.
fn solve_augmented(a: &mut [c64], n: usize) -> bool {
    let m = n + 1;
    for col in 0..n {
        let piv = (col..n)
            .max_by(|&x, &y| a[x * m + col].norm().total_cmp(&a[y * m + col].norm()))
            .unwrap_or(col);
        if a[piv * m + col].norm() == 0.0 {
            return false;
        }
        if piv != col {
            for j in 0..m {
                a.swap(piv * m + j, col * m + j);
            }
        }
        let d = a[col * m + col];
        for r in 0..n {
            if r != col {
                let f = a[r * m + col] / d;
                if f != c64::new(0.0, 0.0) {
                    for j in col..m {
                        let x = a[col * m + j];
                        a[r * m + j] -= f * x;
                    }
                }
            }
        }
    }
    for r in 0..n {
        let d = a[r * m + r];
        a[r * m + n] /= d;
    }
    true
}

// ---------------------------------------------------------------------------
// The tuner
// ---------------------------------------------------------------------------

/// The gains of every patch.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Gains {
    /// Proportional gains (V per sensor unit), one per patch.
    pub kp: Vec<f64>,
    /// Derivative gains (V s per sensor unit), one per patch.
    pub kd: Vec<f64>,
}

/// Options of [`Tuner::tune`].
#[derive(Clone, Debug, PartialEq)]
pub struct TuneOptions {
    /// Nelder-Mead starts (at least 1), run in parallel.
    pub starts: usize,
    /// Nelder-Mead iterations per start.
    pub iterations: u64,
    /// The search box, `|KP_k| <= box * kp_scale`, `|KD_k| <= box * kd_scale`.
    pub search_box: f64,
}

impl Default for TuneOptions {
    fn default() -> Self {
        TuneOptions {
            starts: 8,
            iterations: 150,
            search_box: 100.0,
        }
    }
}

/// A design assessed, fast (grid margins) or exact (poles and analysis margins).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Assessment {
    /// The gains.
    pub gains: Gains,
    /// The objective's value in its unit.
    pub objective: f64,
    /// The band's response.
    pub band: BandOutcome,
    /// The smallest closed-loop flexural loss factor in the band (damping only).
    pub min_loss_factor: Option<f64>,
    /// Closed-loop right-half-plane poles in the band the model resolves (fast: the
    /// Nyquist count of the curve up to it; exact: the resolved poles,
    /// [`BandStability`]). This decides feasibility.
    pub unstable: i64,
    /// Largest real part of the resolved closed-loop poles (rad/s), exact only.
    pub max_real_part: Option<f64>,
    /// The verdict of every pole, the unresolved ones included (exact only).
    pub band_stability: Option<BandStability>,
    /// Gain margin (dB) from the crossings in the resolved band, `None` when the loop
    /// never crosses the negative real axis there.
    pub gain_margin_db: Option<f64>,
    /// Phase margin (deg) from the crossings in the resolved band, `None` when `|L|`
    /// never crosses 1 there.
    pub phase_margin_deg: Option<f64>,
    /// The margins cover `0..band_to_hz` (Hz).
    pub band_to_hz: f64,
    /// The crossings above the band, reported apart (not constraints).
    pub unresolved: UnresolvedCrossings,
    /// Sum of the normalized constraint violations (0: feasible).
    pub violation: f64,
}

impl Assessment {
    /// Every constraint met.
    pub fn feasible(&self) -> bool {
        self.violation == 0.0
    }
}

/// One start's outcome.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StartOutcome {
    /// The start (gains).
    pub start: Gains,
    /// The verified design of this start (after the pull-back), if one passed.
    pub result: Option<Assessment>,
    /// Cost evaluations.
    pub evaluations: usize,
}

/// The tuning's result.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TuneResult {
    /// The best verified design.
    pub best: Assessment,
    /// The passive treatment (zero gains) by the same measures.
    pub passive: Assessment,
    /// Every start.
    pub starts: Vec<StartOutcome>,
    /// The gain scales of the search (`kp_scale`, `kd_scale`).
    pub scales: (f64, f64),
    /// The highest flexural mode the model resolves (Hz).
    pub resolves_to_hz: f64,
}

/// A tuning problem: a layout, a sensor, a band, an objective and constraints.
pub struct Tuner {
    layout: Layout,
    /// The sensor shared by every patch.
    pub sensor: Sensor,
    /// The loop's low-pass (Hz), if any.
    pub cutoff_hz: Option<f64>,
    /// The objective.
    pub objective: TuneObjective,
    /// The constraints.
    pub constraints: Constraints,
    /// The band (Hz).
    pub band_hz: (f64, f64),
    /// The plant on its grid.
    pub plant: LoopPlant,
    /// The band's responses.
    pub band: BandResponse,
    /// `kp_scale = 1 / max |sum_k P_k|` (V per sensor unit) and `kd_scale = 1 / max
    /// omega |sum_k P_k|` (V s per sensor unit) over the plant's grid in the resolved
    /// band: the gains of a loop gain of 1 at the plant's peak there.
    pub scales: (f64, f64),
    /// Derivative gains searched (true, the default); false: `KD = 0` (proportional
    /// feedback only, which needs no roll-off: a real gain moves an undamped mode
    /// along the axis, to first order, instead of across it).
    pub derivative: bool,
    resolves_to_hz: f64,
}

/// Small safety on the fast check so that the exact one, whose crossings are
/// bisected rather than interpolated, passes too.
const FAST_SAFETY_DB: f64 = 0.05;
const FAST_SAFETY_DEG: f64 = 0.25;

impl Tuner {
    /// Sets up the problem: the plant's grid, the band's responses (`points`
    /// frequencies, evenly spaced over `band_hz`, both ends included).
    pub fn new(
        layout: &Layout,
        sensor: Sensor,
        cutoff_hz: Option<f64>,
        objective: TuneObjective,
        constraints: Constraints,
        band_hz: (f64, f64),
        points: usize,
    ) -> Result<Tuner> {
        let np = layout.patches().len();
        if np == 0 {
            return Err(ControlError::Invalid {
                field: "patch".into(),
                value: "none".into(),
                allowed: "at least one [[patch]]: feedback needs an actuator".into(),
            });
        }
        let (lo, hi) = band_hz;
        if !(lo.is_finite() && hi.is_finite() && lo > 0.0 && hi > lo) {
            return Err(ControlError::Invalid {
                field: "--band".into(),
                value: format!("{lo}-{hi}"),
                allowed: "FROM-TO in Hz with 0 < FROM < TO".into(),
            });
        }
        if !(2..=100_000).contains(&points) {
            return Err(ControlError::Invalid {
                field: "--points".into(),
                value: points.to_string(),
                allowed: "2 to 100000 band frequencies".into(),
            });
        }
        for (name, v) in [
            ("--gain-margin", constraints.gain_margin_db),
            ("--phase-margin", constraints.phase_margin_deg),
        ] {
            let max = if name == "--gain-margin" { 60.0 } else { 90.0 };
            if !(v.is_finite() && (0.0..=max).contains(&v)) {
                return Err(ControlError::Invalid {
                    field: name.into(),
                    value: v.to_string(),
                    allowed: format!("from 0 to {max}"),
                });
            }
        }
        if let Some(v) = &constraints.max_voltage {
            if v.len() != np || v.iter().any(|x| x.is_nan() || *x < 0.0) {
                return Err(ControlError::Invalid {
                    field: "--max-voltage".into(),
                    value: format!("{v:?}"),
                    allowed: format!("one limit >= 0 V per patch ({np})"),
                });
            }
        }
        let fb = Feedback {
            loops: vec![
                PatchLoop {
                    sensor,
                    kp: 0.0,
                    kd: 0.0,
                    rational: None,
                };
                np
            ],
            cutoff_hz,
        };
        let cl = ClosedLoop::new(layout, fb, HostDamping::Reject)?;
        let plant = LoopPlant::new(layout, sensor, &[])?;
        let freqs: Vec<f64> = (0..points)
            .map(|i| lo + (hi - lo) * i as f64 / (points - 1) as f64)
            .collect();
        let band = BandResponse::new(
            &cl.model,
            cl.sensor_rows(),
            &freqs,
            objective == TuneObjective::SoundPower,
        )?;
        let resolves_to_hz = cl.resolves_to_hz()?;
        if objective == TuneObjective::Damping {
            let any = cl
                .modes(0.0)?
                .iter()
                .any(|m| m.freq_hz >= lo && m.freq_hz <= hi);
            if !any {
                return Err(ControlError::Invalid {
                    field: "--band".into(),
                    value: format!("{lo}-{hi}"),
                    allowed: "a band with at least one flexural mode of the open loop for --objective damping".into(),
                });
            }
        }
        // Gains of loop gain 1 at the plant's peak in the resolved band: |KP P| and
        // |KD omega P| (above it the peaks are the discretization's undamped modes,
        // unbounded with eta_b = 0, which would shrink the search box to nothing).
        let (mut pmax, mut vmax) = (0.0f64, 0.0f64);
        for (i, w) in plant.omega.iter().enumerate() {
            if *w > plant.band_to_omega {
                break;
            }
            let p: c64 = plant.p[i * np..(i + 1) * np].iter().sum();
            pmax = pmax.max(p.norm());
            vmax = vmax.max(w * p.norm());
        }
        let scale = |x: f64| {
            if x > 0.0 && x.is_finite() {
                1.0 / x
            } else {
                1.0
            }
        };
        Ok(Tuner {
            layout: layout.clone(),
            sensor,
            cutoff_hz,
            objective,
            constraints,
            band_hz,
            plant,
            band,
            scales: (scale(pmax), scale(vmax)),
            derivative: true,
            resolves_to_hz,
        })
    }

    /// The feedback law of some gains.
    pub fn feedback(&self, g: &Gains) -> Feedback {
        Feedback {
            loops: g
                .kp
                .iter()
                .zip(&g.kd)
                .map(|(&kp, &kd)| PatchLoop {
                    sensor: self.sensor,
                    kp,
                    kd,
                    rational: None,
                })
                .collect(),
            cutoff_hz: self.cutoff_hz,
        }
    }

    /// A closed loop of this problem (for the poles), zero gains.
    pub fn closed_loop(&self) -> Result<ClosedLoop> {
        ClosedLoop::new(
            &self.layout,
            self.feedback(&self.gains(&vec![0.0; 2 * self.layout.patches().len()])),
            HostDamping::Reject,
        )
    }

    fn gains(&self, x: &[f64]) -> Gains {
        let np = x.len() / 2;
        Gains {
            kp: x[..np].iter().map(|v| v * self.scales.0).collect(),
            kd: x[np..]
                .iter()
                .map(|v| {
                    if self.derivative {
                        v * self.scales.1
                    } else {
                        0.0
                    }
                })
                .collect(),
        }
    }

    /// The normalized violations: `(gain, phase, voltage)`.
    fn violations(
        &self,
        unstable: i64,
        gm: Option<f64>,
        pm: Option<f64>,
        band: &BandOutcome,
        safety: (f64, f64),
    ) -> f64 {
        let c = &self.constraints;
        let g_need = c.gain_margin_db + safety.0;
        let p_need = c.phase_margin_deg + safety.1;
        let (g, p) = if unstable != 0 {
            // Distance to the verdict's change as the measure of how unstable.
            (1.0 + gm.map_or(1.0, |g| g.abs() / g_need.max(1.0)), 1.0)
        } else {
            (
                gm.map_or(0.0, |g| (g_need - g.abs()).max(0.0) / g_need.max(1.0)),
                pm.map_or(0.0, |p| (p_need - p.abs()).max(0.0) / p_need.max(1.0)),
            )
        };
        let v = match &c.max_voltage {
            Some(lim) => band
                .peak_voltage
                .iter()
                .zip(lim)
                .map(|(&v, &l)| {
                    if v <= l {
                        0.0
                    } else if l > 0.0 {
                        v / l - 1.0
                    } else {
                        v
                    }
                })
                .sum(),
            None => 0.0,
        };
        g + p + v
    }

    fn objective_value(
        &self,
        band: &BandOutcome,
        cl: Option<&RefCell<ClosedLoop>>,
        fb: &Feedback,
    ) -> Result<(f64, Option<f64>)> {
        Ok(match self.objective {
            TuneObjective::KineticEnergy => (band.kinetic_energy_db(), None),
            TuneObjective::SoundPower => (band.sound_power_db().unwrap_or(f64::NAN), None),
            TuneObjective::Damping => {
                let cl = cl.ok_or_else(|| ControlError::Numerical {
                    what: "the damping objective needs the closed loop's poles".into(),
                })?;
                let mut c = cl.borrow_mut();
                c.feedback = fb.clone();
                let (lo, hi) = self.band_hz;
                let eta = c
                    .modes(1.0)?
                    .iter()
                    .filter(|m| m.freq_hz >= lo && m.freq_hz <= hi)
                    .map(|m| m.loss_factor)
                    .fold(f64::INFINITY, f64::min);
                (eta, Some(eta))
            }
        })
    }

    /// The fast assessment: grid margins, the band's response, the objective.
    pub fn assess_fast(&self, g: &Gains, cl: Option<&RefCell<ClosedLoop>>) -> Result<Assessment> {
        let fb = self.feedback(g);
        let ctl = |k: usize, s: c64| fb.controller(k, s);
        let m = self.plant.margins(&ctl);
        let band = self.band.evaluate(&ctl)?;
        let (objective, eta) = self.objective_value(&band, cl, &fb)?;
        let violation = self.violations(
            m.resolved_unstable,
            m.gain_margin_db,
            m.phase_margin_deg,
            &band,
            (FAST_SAFETY_DB, FAST_SAFETY_DEG),
        );
        Ok(Assessment {
            gains: g.clone(),
            objective,
            band,
            min_loss_factor: eta,
            unstable: m.resolved_unstable,
            max_real_part: None,
            band_stability: None,
            gain_margin_db: m.gain_margin_db,
            phase_margin_deg: m.phase_margin_deg,
            band_to_hz: self.resolves_to_hz,
            unresolved: m.unresolved,
            violation,
        })
    }

    /// The exact assessment: the closed-loop poles in the resolved band (the
    /// stability verdict, [`BandStability`]) and the analysis' margins over that band
    /// ([`ClosedLoop::margins`], crossings bisected).
    pub fn assess_exact(&self, g: &Gains, cl: &RefCell<ClosedLoop>) -> Result<Assessment> {
        let fb = self.feedback(g);
        let (verdict, margins): (BandStability, Margins) = {
            let mut c = cl.borrow_mut();
            c.feedback = fb.clone();
            (c.band_stability(1.0)?, c.margins()?)
        };
        let max_re = verdict.max_real_part;
        let ctl = |k: usize, s: c64| fb.controller(k, s);
        let band = self.band.evaluate(&ctl)?;
        let (objective, eta) = self.objective_value(&band, Some(cl), &fb)?;
        // The resolved poles decide (the Nyquist count over the whole curve counts
        // the unresolved ones too; the truncated count assumes the loop above the band
        // negligible).
        let unstable = verdict.unstable as i64;
        let violation = self.violations(
            unstable,
            margins.gain_margin_db,
            margins.phase_margin_deg,
            &band,
            (0.0, 0.0),
        );
        Ok(Assessment {
            gains: g.clone(),
            objective,
            band,
            min_loss_factor: eta,
            unstable,
            max_real_part: Some(max_re),
            band_stability: Some(verdict),
            gain_margin_db: margins.gain_margin_db,
            phase_margin_deg: margins.phase_margin_deg,
            band_to_hz: margins.band_to_hz,
            unresolved: margins.unresolved,
            violation,
        })
    }

    /// The penalized cost (minimized): the objective (negated when maximized; the
    /// loss factor in hundredths) plus `100 v + 1000 v^2` for the violation `v`, plus
    /// a wall at the search box.
    fn cost(&self, x: &[f64], cl: Option<&RefCell<ClosedLoop>>, bx: f64) -> f64 {
        let out: f64 = x.iter().map(|v| (v.abs() - bx).max(0.0)).sum();
        let inside: Vec<f64> = x.iter().map(|v| v.clamp(-bx, bx)).collect();
        match self.assess_fast(&self.gains(&inside), cl) {
            Ok(a) if a.objective.is_finite() => {
                let f = if self.objective.maximize() {
                    -100.0 * a.objective
                } else {
                    a.objective
                };
                f + 100.0 * a.violation + 1000.0 * a.violation * a.violation + 1e3 * out
            }
            _ => 1e9 + 1e3 * out,
        }
    }

    /// The starts (in scaled gains): zero, then along each axis and the diagonals.
    fn starts(&self, n: usize) -> Vec<Vec<f64>> {
        let np = self.layout.patches().len();
        let d = 2 * np;
        let mut out = vec![vec![0.0; d]];
        let pattern: [(f64, f64); 8] = [
            (0.3, 0.0),
            (-0.3, 0.0),
            (0.0, 0.3),
            (0.0, -0.3),
            (1.0, 1.0),
            (-1.0, -1.0),
            (3.0, 0.0),
            (-3.0, 0.0),
        ];
        let mut r = 1.0;
        while out.len() < n {
            for &(a, b) in &pattern {
                if out.len() >= n {
                    break;
                }
                let mut x = vec![0.0; d];
                for k in 0..np {
                    x[k] = a * r;
                    x[np + k] = b * r;
                }
                out.push(x);
            }
            r *= 0.1;
        }
        out.truncate(n.max(1));
        out
    }

    /// Tunes: Nelder-Mead from each start (in parallel), each result pulled back
    /// towards zero gain until the fast check passes, then checked exactly; the best
    /// verified design. Zero gain (passive, always feasible when the open loop is
    /// stable) is a candidate too.
    pub fn tune(&self, options: &TuneOptions) -> Result<TuneResult> {
        if options.starts == 0
            || options.iterations == 0
            || options.search_box.is_nan()
            || options.search_box <= 0.0
        {
            return Err(ControlError::Invalid {
                field: "--starts".into(),
                value: options.starts.to_string(),
                allowed: "at least one start and one iteration, a positive search box".into(),
            });
        }
        let np = self.layout.patches().len();
        let bx = options.search_box;
        let starts = self.starts(options.starts);
        let outcomes: Vec<Result<StartOutcome>> = starts
            .par_iter()
            .map(|x0| -> Result<StartOutcome> {
                let cl = RefCell::new(self.closed_loop()?);
                let need_cl = self.objective == TuneObjective::Damping;
                let counter = std::cell::Cell::new(0usize);
                let problem = Penalized {
                    tuner: self,
                    cl: need_cl.then_some(&cl),
                    bx,
                    count: &counter,
                };
                let d = x0.len();
                let mut simplex = vec![x0.clone()];
                for i in 0..d {
                    let mut x = x0.clone();
                    x[i] += if x0[i].abs() > 0.1 { 0.3 * x0[i] } else { 0.1 };
                    simplex.push(x);
                }
                let best = match NelderMead::new(simplex).with_sd_tolerance(1e-6) {
                    Ok(solver) => Executor::new(problem, solver)
                        .configure(|s| s.max_iters(options.iterations))
                        .run()
                        .ok()
                        .and_then(|r| r.state().best_param.clone())
                        .unwrap_or_else(|| x0.clone()),
                    Err(_) => x0.clone(),
                };
                let best: Vec<f64> = best.iter().map(|v| v.clamp(-bx, bx)).collect();
                let result = self.pull_back(&best, &cl)?;
                Ok(StartOutcome {
                    start: self.gains(x0),
                    result,
                    evaluations: counter.get(),
                })
            })
            .collect();
        let starts: Vec<StartOutcome> = outcomes.into_iter().collect::<Result<_>>()?;
        let cl = RefCell::new(self.closed_loop()?);
        let passive = self.assess_exact(&self.gains(&vec![0.0; 2 * np]), &cl)?;
        let better = |a: &Assessment, b: &Assessment| {
            if self.objective.maximize() {
                a.objective > b.objective
            } else {
                a.objective < b.objective
            }
        };
        let mut best: Option<Assessment> = passive.feasible().then(|| passive.clone());
        for s in &starts {
            if let Some(a) = &s.result {
                if best.as_ref().is_none_or(|b| better(a, b)) {
                    best = Some(a.clone());
                }
            }
        }
        let best = best.ok_or_else(|| ControlError::Numerical {
            what: format!(
                "no feasible gains: {} Nelder-Mead starts, each pulled back towards zero gain, and zero gain itself (violation {:.3}) fail the constraints",
                starts.len(),
                passive.violation
            ),
        })?;
        Ok(TuneResult {
            best,
            passive,
            starts,
            scales: self.scales,
            resolves_to_hz: self.resolves_to_hz,
        })
    }

    /// The largest `t` in `[0, 1]` with `t x` feasible by the fast check (bisection,
    /// zero gain feasible), then exactly verified (shrinking by 10% up to 10 times).
    fn pull_back(&self, x: &[f64], cl: &RefCell<ClosedLoop>) -> Result<Option<Assessment>> {
        let need_cl = (self.objective == TuneObjective::Damping).then_some(cl);
        let at = |t: f64| -> Vec<f64> { x.iter().map(|v| v * t).collect() };
        let fast_ok = |t: f64| -> Result<bool> {
            Ok(self.assess_fast(&self.gains(&at(t)), need_cl)?.feasible())
        };
        let mut t = 1.0;
        if !fast_ok(1.0)? {
            let (mut lo, mut hi) = (0.0, 1.0);
            for _ in 0..30 {
                let mid = 0.5 * (lo + hi);
                if fast_ok(mid)? {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            t = lo;
        }
        for _ in 0..10 {
            let a = self.assess_exact(&self.gains(&at(t)), cl)?;
            if a.feasible() {
                return Ok(Some(a));
            }
            t *= 0.9;
        }
        Ok(None)
    }
}

struct Penalized<'a> {
    tuner: &'a Tuner,
    cl: Option<&'a RefCell<ClosedLoop>>,
    bx: f64,
    count: &'a std::cell::Cell<usize>,
}

impl CostFunction for Penalized<'_> {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, x: &Vec<f64>) -> std::result::Result<f64, ArgminError> {
        self.count.set(self.count.get() + 1);
        Ok(self.tuner.cost(x, self.cl, self.bx))
    }
}

// ---------------------------------------------------------------------------
// The loop's low-pass, chosen so that the design holds on a refined model
// ---------------------------------------------------------------------------

/// How [`tune_rolled_off`] sets the loop's first-order low-pass.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Cutoff {
    /// As given (`None`: no low-pass); the refined models are checked, not searched.
    Fixed(Option<f64>),
    /// No low-pass, else the highest of [`CUTOFF_FACTORS`] times the band's top whose
    /// design is stable on every pole of the refined models ([`refined_layouts`]).
    Search,
}

/// The cutoffs [`Cutoff::Search`] tries, as factors on the band's top, highest first
/// (an octave apart: the low-pass's lag in the band doubles from one to the next).
pub const CUTOFF_FACTORS: [f64; 7] = [8.0, 4.0, 2.0, 1.0, 0.5, 0.25, 0.125];

/// The refined models' element counts: this times the tuning model's count.
pub const REFINEMENTS: [usize; 2] = [2, 4];

/// A refined model's count is at most this (a dense eigenproblem of about 25 states
/// per element of order 8).
pub const MAX_REFINED_ELEMENTS: usize = 80;

/// A design's verdict on a refined model: every pole, none set apart.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RefinedVerdict {
    /// Elements per beam length (order [`RefinedVerdict::order`]).
    pub elements: usize,
    /// Element order.
    pub order: usize,
    /// The band the refined model resolves (Hz); its poles above are counted too.
    pub resolves_to_hz: f64,
    /// Every pole of the refined closed loop in the left half-plane (rounding-aware,
    /// [`Stability`](crate::analysis::Stability)).
    pub stable: bool,
    /// The largest real part of every pole (rad/s).
    pub max_real_part: f64,
    /// Poles in the right half-plane beyond rounding (conjugates counted).
    pub unstable_poles: usize,
    /// The lowest of them (Hz).
    pub lowest_unstable_hz: Option<f64>,
    /// Every pole stable with every gain times `10^(+-GM/20)` too (GM the gain-margin
    /// constraint); `None` when not checked (unstable at the design's gains, or GM 0).
    pub stable_at_gain_margin: Option<bool>,
}

impl RefinedVerdict {
    /// Stable at the design's gains and at both ends of the gain margin.
    pub fn holds(&self) -> bool {
        self.stable && self.stable_at_gain_margin != Some(false)
    }
}

/// One cutoff tried by [`tune_rolled_off`].
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CutoffTrial {
    /// The low-pass (Hz); `None`: none.
    pub cutoff_hz: Option<f64>,
    /// Proportional feedback only (`KD = 0`, no low-pass): the search's last resort.
    pub proportional_only: bool,
    /// Tuned with it (false: only the previous design's gains screened with it, for
    /// poles above the band the tuning model resolves; the margin not checked, and
    /// `holds` is every pole's verdict at the gains).
    pub tuned: bool,
    /// The tuned design's objective (tuned only).
    pub objective: Option<f64>,
    /// The verdicts on the refined models, coarsest first; stops at the first that
    /// fails.
    pub refined: Vec<RefinedVerdict>,
    /// Every refined verdict holds.
    pub holds: bool,
}

/// The result of [`tune_rolled_off`].
pub struct RolledOff {
    /// The problem of the chosen cutoff.
    pub tuner: Tuner,
    /// Its tuning.
    pub result: TuneResult,
    /// The chosen low-pass (Hz).
    pub cutoff_hz: Option<f64>,
    /// Whether the cutoff was searched ([`Cutoff::Search`]).
    pub searched: bool,
    /// The design is proportional feedback only (`KD = 0`, no low-pass).
    pub proportional_only: bool,
    /// The design's verdicts on the refined models.
    pub refined: Vec<RefinedVerdict>,
    /// Stable on every pole of every refined model, at the gains and at the gain
    /// margin's ends.
    pub holds: bool,
    /// Every cutoff tried, in order.
    pub trials: Vec<CutoffTrial>,
}

/// The refined models of `layout`: finite elements at [`REFINEMENTS`] times its count
/// (the default count where it follows the frequency or uses the assumed modes),
/// of its order (the default order on the modes), the count pinned, at most
/// [`MAX_REFINED_ELEMENTS`].
pub fn refined_layouts(layout: &Layout) -> Result<Vec<Layout>> {
    use acld_core::layout::{Method, DEFAULT_ELEMENTS, DEFAULT_ORDER};
    let d = layout.scenario().discretization;
    let (n, order) = match d.method {
        Method::Elements if !d.follows_frequency() => (d.elements, d.order),
        Method::Elements => (DEFAULT_ELEMENTS, d.order),
        Method::Modes => (DEFAULT_ELEMENTS, DEFAULT_ORDER),
    };
    let mut counts: Vec<usize> = REFINEMENTS
        .iter()
        .map(|f| (f * n).min(MAX_REFINED_ELEMENTS))
        .filter(|&m| m > n || d.method == Method::Modes)
        .collect();
    counts.dedup();
    counts
        .into_iter()
        .map(|m| {
            let mut s = layout.scenario().clone();
            s.discretization.method = Method::Elements;
            s.discretization.elements = m;
            s.discretization.order = order;
            s.discretization.follow_frequency = false;
            Ok(Layout::new(s)?)
        })
        .collect()
}

/// The verdict of every pole of `cl` (a refined model's closed loop) under `fb`, and
/// at the gains times `10^(+-gain_margin_db/20)`.
pub fn refined_verdict(
    cl: &mut ClosedLoop,
    fb: &Feedback,
    gain_margin_db: f64,
) -> Result<RefinedVerdict> {
    cl.feedback = fb.clone();
    let poles = cl.eigenvalues(1.0)?;
    let at = crate::analysis::Stability::of(poles.iter().copied());
    let lowest_unstable_hz = poles
        .iter()
        .filter(|l| at.is_unstable(l.re))
        .map(|l| l.norm() / (2.0 * PI))
        .reduce(f64::min);
    let d = cl.model.layout().scenario().discretization;
    let stable_at_gain_margin = if at.stable && gain_margin_db > 0.0 {
        let f = 10f64.powf(gain_margin_db / 20.0);
        Some(cl.stability(f)?.stable && cl.stability(1.0 / f)?.stable)
    } else {
        None
    };
    Ok(RefinedVerdict {
        elements: d.elements,
        order: d.order,
        resolves_to_hz: cl.resolves_to_hz()?,
        stable: at.stable,
        max_real_part: at.max_real_part,
        unstable_poles: at.unstable,
        lowest_unstable_hz,
        stable_at_gain_margin,
    })
}

/// The closed loops of the refined models of `layout` ([`refined_layouts`]), built
/// once: their open-loop eigenproblem is the costly part.
pub fn refined_loops(layout: &Layout, fb: &Feedback) -> Result<Vec<ClosedLoop>> {
    refined_layouts(layout)?
        .iter()
        .map(|l| ClosedLoop::new(l, fb.clone(), HostDamping::Reject))
        .collect()
}

/// `fb`'s verdicts on `loops`, coarsest first, up to the first that fails.
fn verdicts(loops: &mut [ClosedLoop], fb: &Feedback, gm_db: f64) -> Result<Vec<RefinedVerdict>> {
    let mut out = Vec::new();
    for cl in loops.iter_mut() {
        let v = refined_verdict(cl, fb, gm_db)?;
        let holds = v.holds();
        out.push(v);
        if !holds {
            break;
        }
    }
    Ok(out)
}

/// Tunes ([`Tuner::tune`]) with the loop's low-pass set by `cutoff`, and checks the
/// design on every pole of the refined models ([`refined_layouts`]): the tuning
/// model certifies only the band it resolves ([`ClosedLoop::resolves_to_hz`]), and a
/// point-sensor loop without roll-off destabilizes the beam's modes just above it.
///
/// With [`Cutoff::Search`]: tuned with no low-pass first; if that design fails on a
/// refined model, each of [`CUTOFF_FACTORS`] times the band's top, highest first, is
/// screened with the last design's gains (no tuning: rejected if a pole above the band
/// the tuning model resolves is unstable), and the first that passes is tuned and
/// checked; a tuned design that fails moves the search one step
/// lower. The first tuned design that holds (nonzero gains) is the result. If none
/// does, proportional feedback alone (`KD = 0`, no low-pass) is tuned and checked;
/// if that fails too, the result is the last tuned design, with [`RolledOff::holds`]
/// false.
#[allow(clippy::too_many_arguments)]
pub fn tune_rolled_off(
    layout: &Layout,
    sensor: Sensor,
    cutoff: Cutoff,
    objective: TuneObjective,
    constraints: Constraints,
    band_hz: (f64, f64),
    points: usize,
    options: &TuneOptions,
) -> Result<RolledOff> {
    let gm = constraints.gain_margin_db;
    let tune_at = |c: Option<f64>| -> Result<(Tuner, TuneResult)> {
        let t = Tuner::new(
            layout,
            sensor,
            c,
            objective,
            constraints.clone(),
            band_hz,
            points,
        )?;
        let r = t.tune(options)?;
        Ok((t, r))
    };
    let first_cutoff = match cutoff {
        Cutoff::Fixed(c) => c,
        Cutoff::Search => None,
    };
    let (tuner, result) = tune_at(first_cutoff)?;
    let fb = tuner.feedback(&result.best.gains);
    let mut loops = refined_loops(layout, &fb)?;
    let refined = verdicts(&mut loops, &fb, gm)?;
    let holds = refined.iter().all(RefinedVerdict::holds);
    let passive = |r: &TuneResult| {
        r.best
            .gains
            .kp
            .iter()
            .chain(&r.best.gains.kd)
            .all(|&g| g == 0.0)
    };
    let mut trials = vec![CutoffTrial {
        cutoff_hz: first_cutoff,
        proportional_only: false,
        tuned: true,
        objective: Some(result.best.objective),
        refined: refined.clone(),
        holds,
    }];
    let mut best = RolledOff {
        tuner,
        result,
        cutoff_hz: first_cutoff,
        searched: cutoff == Cutoff::Search,
        proportional_only: false,
        refined,
        holds,
        trials: Vec::new(),
    };
    if cutoff == Cutoff::Search && (!holds || passive(&best.result)) {
        let mut gains = best.result.best.gains.clone();
        let mut i = 0;
        while i < CUTOFF_FACTORS.len() {
            let c = CUTOFF_FACTORS[i] * band_hz.1;
            // Screen: the last design's gains behind this low-pass.
            let mut fb = best.tuner.feedback(&gains);
            fb.cutoff_hz = Some(c);
            // Only spillover (a pole above the band the tuning model resolves) rejects
            // a cutoff unseen: an unstable pole inside it is the tuning's to fix.
            let top = best.result.resolves_to_hz;
            let spills =
                |v: &RefinedVerdict| !v.stable && v.lowest_unstable_hz.is_none_or(|f| f > top);
            let mut screened = Vec::new();
            for cl in loops.iter_mut() {
                let v = refined_verdict(cl, &fb, 0.0)?;
                let stop = spills(&v);
                screened.push(v);
                if stop {
                    break;
                }
            }
            let ok = !screened.iter().any(spills);
            let holds = screened.iter().all(|v| v.stable);
            trials.push(CutoffTrial {
                cutoff_hz: Some(c),
                proportional_only: false,
                tuned: false,
                objective: None,
                refined: screened,
                holds,
            });
            if !ok {
                i += 1;
                continue;
            }
            let (tuner, result) = tune_at(Some(c))?;
            let fb = tuner.feedback(&result.best.gains);
            let refined = verdicts(&mut loops, &fb, gm)?;
            let holds = refined.iter().all(RefinedVerdict::holds);
            trials.push(CutoffTrial {
                cutoff_hz: Some(c),
                proportional_only: false,
                tuned: true,
                objective: Some(result.best.objective),
                refined: refined.clone(),
                holds,
            });
            gains = result.best.gains.clone();
            let done = holds && !passive(&result);
            // A design that holds replaces one that does not (or the passive one).
            if holds || !best.holds {
                best = RolledOff {
                    tuner,
                    result,
                    cutoff_hz: Some(c),
                    searched: true,
                    proportional_only: false,
                    refined,
                    holds,
                    trials: Vec::new(),
                };
            }
            if done {
                break;
            }
            i += 1;
        }
        // No low-pass made the PD hold (a large KP behind a low-pass lags at the
        // mesh's undamped modes and feeds half of them): proportional feedback alone.
        if !best.holds || passive(&best.result) {
            let mut tuner = Tuner::new(
                layout,
                sensor,
                None,
                objective,
                constraints.clone(),
                band_hz,
                points,
            )?;
            tuner.derivative = false;
            let result = tuner.tune(options)?;
            let fb = tuner.feedback(&result.best.gains);
            let refined = verdicts(&mut loops, &fb, gm)?;
            let holds = refined.iter().all(RefinedVerdict::holds);
            trials.push(CutoffTrial {
                cutoff_hz: None,
                proportional_only: true,
                tuned: true,
                objective: Some(result.best.objective),
                refined: refined.clone(),
                holds,
            });
            if holds || !best.holds {
                best = RolledOff {
                    tuner,
                    result,
                    cutoff_hz: None,
                    searched: true,
                    proportional_only: true,
                    refined,
                    holds,
                    trials: Vec::new(),
                };
            }
        }
    }
    best.trials = trials;
    Ok(best)
}
