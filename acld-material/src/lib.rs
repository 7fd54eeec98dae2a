//! # acld-material
//!
//! Least-squares fits of modulus models to a measured complex shear modulus:
//! `fractional` (four parameters) and `ghm:N` (N mini-oscillators). The residuals are
//! `ln G'_model - ln G'_data` and `ln eta_model - ln eta_data` at each data point,
//! so that every decade of the data weighs the same. The parameters are searched in
//! log space (GHM: `ln g0, ln alpha_i, ln zeta_i, ln W_i`; fractional: `ln g0`,
//! `ln (g_inf - g0)`, `logit alpha`, `ln tau`), which keeps them positive: a GHM fit
//! is a passive time-domain model by construction. argmin's trust region (Steihaug
//! subproblem) minimizes half the squared residual norm with the Gauss-Newton
//! Hessian `J^T J` (central-difference Jacobian), from several starts; the best is kept.

#![warn(missing_docs)]

use acld_core::fractional::Fractional;
use acld_core::tabulated::TableRow;
use acld_core::temperature::TemperatureShift;
use acld_core::viscoelastic::{Ghm, GhmTerm, ModulusModel, ShearModulus};
use argmin::core::{CostFunction, Executor, Gradient, Hessian, State};
use argmin::solver::trustregion::{Steihaug, TrustRegion};
use std::f64::consts::PI;
use thiserror::Error;

/// Largest GHM term count a fit accepts.
pub const MAX_GHM_TERMS: usize = 8;

/// What went wrong in a fit.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum FitError {
    /// Bad input, naming it.
    #[error("invalid input: `{field}` = {value}; allowed: {allowed}")]
    InvalidInput {
        /// The flag or column.
        field: String,
        /// What was given.
        value: String,
        /// What is allowed.
        allowed: String,
    },
    /// The data do not make a table (naming the row).
    #[error(transparent)]
    Data(#[from] acld_core::AcldError),
    /// No start converged to finite parameters.
    #[error("no fit: every one of {starts} starts failed ({last})")]
    NoFit {
        /// Starts tried.
        starts: usize,
        /// The last failure.
        last: String,
    },
}

/// The model to fit.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FitModel {
    /// The four-parameter fractional-derivative law.
    Fractional,
    /// GHM with this many terms.
    Ghm(usize),
}

impl FitModel {
    /// `fractional` or `ghm:N`; `flag` names the option in messages.
    pub fn parse(text: &str, flag: &str) -> Result<FitModel, FitError> {
        let bad = || FitError::InvalidInput {
            field: flag.into(),
            value: text.into(),
            allowed: format!("`fractional` or `ghm:N` with N from 1 to {MAX_GHM_TERMS}"),
        };
        match text.trim() {
            "fractional" => Ok(FitModel::Fractional),
            t => {
                let n: usize = t
                    .strip_prefix("ghm:")
                    .and_then(|n| n.parse().ok())
                    .ok_or_else(bad)?;
                if (1..=MAX_GHM_TERMS).contains(&n) {
                    Ok(FitModel::Ghm(n))
                } else {
                    Err(bad())
                }
            }
        }
    }

    fn n_params(&self) -> usize {
        match self {
            FitModel::Fractional => 4,
            FitModel::Ghm(n) => 1 + 3 * n,
        }
    }

    /// The model at log-space parameters `p`.
    pub fn model(&self, p: &[f64]) -> ModulusModel {
        match self {
            FitModel::Fractional => {
                let g0 = p[0].exp();
                ModulusModel::Fractional(Fractional {
                    g0,
                    g_inf: g0 + p[1].exp(),
                    alpha: 1.0 / (1.0 + (-p[2]).exp()),
                    tau: p[3].exp(),
                })
            }
            FitModel::Ghm(n) => ModulusModel::Ghm(Ghm {
                g0: p[0].exp(),
                terms: (0..*n)
                    .map(|i| GhmTerm {
                        alpha: p[1 + 3 * i].exp(),
                        zeta: p[2 + 3 * i].exp(),
                        omega_hat: p[3 + 3 * i].exp(),
                    })
                    .collect(),
            }),
        }
    }
}

/// A fit's outcome.
#[derive(Clone, Debug)]
pub struct Fit {
    /// The fitted model (at the reference temperature; with the data's shift law, if any).
    pub model: ModulusModel,
    /// Root-mean-square of the log residuals (both parts, all points).
    pub rms_residual: f64,
    /// Largest absolute log residual.
    pub max_residual: f64,
    /// Starts tried.
    pub starts: usize,
    /// Trust-region iterations of the best start.
    pub iterations: u64,
}

/// One data point at its reduced angular frequency: `(omega, ln G', ln eta)`.
#[derive(Clone, Copy, Debug)]
struct Point {
    omega: f64,
    lg: f64,
    le: f64,
}

/// The least-squares problem in log-space parameters.
struct Problem<'a> {
    model: FitModel,
    data: &'a [Point],
}

impl Problem<'_> {
    fn residuals(&self, p: &[f64], r: &mut [f64]) -> bool {
        let m = self.model.model(p);
        for (i, d) in self.data.iter().enumerate() {
            let g = m.modulus(d.omega);
            let eta = g.im / g.re;
            r[2 * i] = g.re.ln() - d.lg;
            r[2 * i + 1] = eta.ln() - d.le;
        }
        r.iter().all(|v| v.is_finite())
    }

    /// Residuals and the central-difference Jacobian (row-major, `2 n_data x n_params`).
    fn jacobian(&self, p: &[f64]) -> Option<(Vec<f64>, Vec<f64>)> {
        let (m, k) = (2 * self.data.len(), p.len());
        let mut r = vec![0.0; m];
        if !self.residuals(p, &mut r) {
            return None;
        }
        let mut j = vec![0.0; m * k];
        let (mut rp, mut rm) = (vec![0.0; m], vec![0.0; m]);
        let mut q = p.to_vec();
        for c in 0..k {
            let h = 1e-6 * (1.0 + p[c].abs());
            q[c] = p[c] + h;
            let ok = self.residuals(&q, &mut rp);
            q[c] = p[c] - h;
            let ok = ok && self.residuals(&q, &mut rm);
            q[c] = p[c];
            if !ok {
                return None;
            }
            for i in 0..m {
                j[i * k + c] = (rp[i] - rm[i]) / (2.0 * h);
            }
        }
        Some((r, j))
    }
}

impl CostFunction for Problem<'_> {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, p: &Vec<f64>) -> Result<f64, argmin::core::Error> {
        let mut r = vec![0.0; 2 * self.data.len()];
        Ok(if self.residuals(p, &mut r) {
            0.5 * r.iter().map(|v| v * v).sum::<f64>()
        } else {
            f64::INFINITY
        })
    }
}

impl Gradient for Problem<'_> {
    type Param = Vec<f64>;
    type Gradient = Vec<f64>;
    fn gradient(&self, p: &Vec<f64>) -> Result<Vec<f64>, argmin::core::Error> {
        let (r, j) = self
            .jacobian(p)
            .ok_or_else(|| argmin::core::Error::msg("non-finite residuals"))?;
        let k = p.len();
        Ok((0..k)
            .map(|c| (0..r.len()).map(|i| j[i * k + c] * r[i]).sum())
            .collect())
    }
}

impl Hessian for Problem<'_> {
    type Param = Vec<f64>;
    type Hessian = Vec<Vec<f64>>;
    /// Gauss-Newton: `J^T J`.
    fn hessian(&self, p: &Vec<f64>) -> Result<Vec<Vec<f64>>, argmin::core::Error> {
        let (r, j) = self
            .jacobian(p)
            .ok_or_else(|| argmin::core::Error::msg("non-finite residuals"))?;
        let k = p.len();
        Ok((0..k)
            .map(|a| {
                (0..k)
                    .map(|b| (0..r.len()).map(|i| j[i * k + a] * j[i * k + b]).sum())
                    .collect()
            })
            .collect())
    }
}

/// Start points in log space, spread over the data.
fn starts(model: FitModel, data: &[Point]) -> Vec<Vec<f64>> {
    let lg_min = data.iter().map(|d| d.lg).fold(f64::INFINITY, f64::min);
    let lg_max = data.iter().map(|d| d.lg).fold(f64::NEG_INFINITY, f64::max);
    let (w_lo, w_hi) = (data[0].omega.ln(), data[data.len() - 1].omega.ln());
    let peak = data
        .iter()
        .max_by(|a, b| a.le.total_cmp(&b.le))
        .map_or(0.5 * (w_lo + w_hi), |d| d.omega.ln());
    let ratio = (lg_max - lg_min).exp().max(1.5);
    match model {
        FitModel::Fractional => {
            let mut v = Vec::new();
            for a in [0.3f64, 0.5, 0.7, 0.9] {
                for dw in [-2.0, 0.0, 2.0] {
                    v.push(vec![
                        lg_min,
                        (lg_min.exp() * (ratio - 1.0)).ln(),
                        (a / (1.0 - a)).ln(),
                        -(peak + dw),
                    ]);
                }
            }
            v
        }
        FitModel::Ghm(n) => {
            let mut v = Vec::new();
            for zeta in [0.5, 1.0, 3.0] {
                for shift in [-0.5, 0.0, 0.5] {
                    let mut p = vec![lg_min];
                    for i in 0..n {
                        let u = (i as f64 + 0.5 + shift * 0.5) / n as f64;
                        let w = w_lo + (w_hi - w_lo) * u.clamp(0.0, 1.0);
                        p.push(((ratio - 1.0) / n as f64).ln());
                        p.push(f64::ln(zeta));
                        p.push(w);
                    }
                    v.push(p);
                }
            }
            v
        }
    }
}

/// Fits `model` to `rows` (a temperature column reduced by `shift` first, which is
/// then kept in the fitted model). Rows need not be sorted.
pub fn fit(
    rows: &[TableRow],
    model: FitModel,
    shift: Option<&TemperatureShift>,
) -> Result<Fit, FitError> {
    // The table's own checks (names the row), and the reduced frequencies.
    let table = acld_core::tabulated::TableModulus::from_rows(
        rows.to_vec(),
        acld_core::tabulated::Extrapolation::Error,
        shift,
    )?;
    let mut data: Vec<Point> = rows
        .iter()
        .map(|r| {
            let a = match (r.temperature_c, shift) {
                (Some(t), Some(s)) => s.shift_factor(t, "temperature_c"),
                _ => Ok(1.0),
            };
            a.map(|a| Point {
                omega: 2.0 * PI * r.freq_hz * a,
                lg: r.storage_pa.ln(),
                le: r.loss_factor.ln(),
            })
        })
        .collect::<Result<_, _>>()?;
    drop(table);
    data.sort_by(|a, b| a.omega.total_cmp(&b.omega));
    let k = model.n_params();
    if 2 * data.len() < k {
        return Err(FitError::InvalidInput {
            field: "DATA.csv".into(),
            value: format!("{} rows", data.len()),
            allowed: format!("at least {} rows for {k} parameters", k.div_ceil(2)),
        });
    }
    let starts = starts(model, &data);
    let n_starts = starts.len();
    let mut best: Option<(f64, Vec<f64>, u64)> = None;
    let mut last = String::from("no start");
    for p0 in starts {
        let problem = Problem { model, data: &data };
        let solver = TrustRegion::new(Steihaug::new().with_max_iters(200))
            .with_radius(1.0)
            .and_then(|t| t.with_max_radius(10.0));
        let solver = match solver {
            Ok(s) => s,
            Err(e) => {
                return Err(FitError::NoFit {
                    starts: 0,
                    last: e.to_string(),
                })
            }
        };
        let res = Executor::new(problem, solver)
            .configure(|s| s.param(p0).max_iters(400).target_cost(0.0))
            .run();
        match res {
            Ok(res) => {
                let st = res.state();
                let (Some(p), c) = (st.get_best_param(), st.get_best_cost()) else {
                    continue;
                };
                // Only a model a scenario accepts (a parameter can run out of range,
                // e.g. a GHM frequency above 1e12 rad/s for data still stiffening at
                // its top): the written [modulus] must load.
                if let Err(e) = model.model(p).validate("modulus") {
                    last = format!("the best point of a start leaves the valid range: {e}");
                    continue;
                }
                if c.is_finite() && best.as_ref().is_none_or(|b| c < b.0) {
                    best = Some((c, p.clone(), st.get_iter()));
                }
            }
            Err(e) => last = e.to_string(),
        }
    }
    let (_, p, iterations) = best.ok_or(FitError::NoFit {
        starts: n_starts,
        last,
    })?;
    let problem = Problem { model, data: &data };
    let mut r = vec![0.0; 2 * data.len()];
    problem.residuals(&p, &mut r);
    let rms = (r.iter().map(|v| v * v).sum::<f64>() / r.len() as f64).sqrt();
    let max = r.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let mut m = model.model(&p);
    if let Some(s) = shift {
        m = m.with_shift(*s)?;
    }
    Ok(Fit {
        model: m,
        rms_residual: rms,
        max_residual: max,
        starts: n_starts,
        iterations,
    })
}
