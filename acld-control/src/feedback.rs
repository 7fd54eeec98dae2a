//! Sensors and the per-patch feedback law `V_k = -(KP_k y_k + KD_k dy_k/dt)`, or a
//! rational `V_k(s) = -H_k(s) y_k(s)`, with an optional first-order low-pass (sensor
//! and amplifier bandwidth) in the loop: `V_k(s) = -(KP_k + KD_k s) w_c / (s + w_c) y_k(s)`.

use crate::error::{ControlError, Result};
use crate::rational::Rational;
use crate::realization::Realization;
use acld_core::Model;
use faer::Mat;
use num_complex::Complex64 as c64;
use std::f64::consts::PI;

/// What a loop measures: a linear function `c^T q` of the amplitudes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Sensor {
    /// The host's transverse displacement `w(xi)` (m); its rate is the velocity.
    Point {
        /// `xi = x / a`, 0..1.
        xi: f64,
    },
    /// `w'(x2) - w'(x1)` over a patch (rad), what a piezoelectric sensor layer measures.
    SlopeDifference {
        /// Patch (0-based).
        patch: usize,
    },
    /// The patch's own axial extension `u_c(x2) - u_c(x1)` (m), collocated with its
    /// actuation: `g_k = (b A_c d31 / h_c) c`, so rate feedback with
    /// `KD d31 > 0` is dissipative (the embedded scenarios' d31 is negative, so `KD < 0` there).
    Extension {
        /// Patch (0-based).
        patch: usize,
    },
}

impl Sensor {
    /// `c` with `y = c^T q`, checked against the model.
    pub fn row(&self, model: &Model) -> Result<Vec<f64>> {
        let n = model.n_dof();
        let n5 = model.n_flexural();
        let np = model.n_patches();
        let mut c = vec![0.0; n];
        let patch_ok = |k: usize| check_patch(k, np);
        if let Some(fe) = model.elements() {
            return self.element_row(model, fe);
        }
        match *self {
            Sensor::Point { xi } => {
                check_xi(xi)?;
                for (m, cm) in c.iter_mut().enumerate().take(n5) {
                    *cm = model.modes().eval(m, xi)[0];
                }
            }
            Sensor::SlopeDifference { patch } => {
                patch_ok(patch)?;
                let p = &model.layout().patches()[patch];
                let a = model.layout().beam().length;
                for (m, cm) in c.iter_mut().enumerate().take(n5) {
                    *cm = (model.modes().eval(m, p.end)[1] - model.modes().eval(m, p.start)[1]) / a;
                }
            }
            Sensor::Extension { patch } => {
                patch_ok(patch)?;
                for i in 0..model.n_longitudinal() {
                    c[model.axial_index(patch, i)] = ((i + 1) as f64 * PI).cos() - 1.0;
                }
            }
        }
        Ok(c)
    }

    /// [`Sensor::row`] on the finite elements: the Hermite rows at `xi` or at the patch's
    /// ends (which are nodes), and the patch's end nodes' `u_c` for the extension.
    fn element_row(&self, model: &Model, fe: &acld_core::fe::FiniteElements) -> Result<Vec<f64>> {
        let np = model.n_patches();
        let patch_ok = |k: usize| check_patch(k, np);
        match *self {
            Sensor::Point { xi } => {
                check_xi(xi)?;
                Ok(fe.transverse_rows(xi).0)
            }
            Sensor::SlopeDifference { patch } => {
                patch_ok(patch)?;
                let p = &model.layout().patches()[patch];
                let (_, s2) = fe.transverse_rows(p.end);
                let (_, s1) = fe.transverse_rows(p.start);
                Ok(s2.iter().zip(&s1).map(|(a, b)| a - b).collect())
            }
            Sensor::Extension { patch } => {
                patch_ok(patch)?;
                // Each element's u dofs run from its left end to its right end.
                let on: Vec<&Vec<usize>> = fe
                    .elements()
                    .iter()
                    .filter_map(|el| el.u.as_ref().filter(|(k, _)| *k == patch).map(|(_, u)| u))
                    .collect();
                let first = on.first().and_then(|u| u.first().copied());
                let last = on.last().and_then(|u| u.last().copied());
                let mut c = vec![0.0; fe.n_dof()];
                if let (Some(a), Some(b)) = (first, last) {
                    c[b] += 1.0;
                    c[a] -= 1.0;
                }
                Ok(c)
            }
        }
    }

    /// A short name for output.
    pub fn describe(&self) -> String {
        match self {
            Sensor::Point { xi } => format!("w(xi = {xi})"),
            Sensor::SlopeDifference { patch } => {
                format!("slope difference over patch {}", patch + 1)
            }
            Sensor::Extension { patch } => format!("axial extension of patch {}", patch + 1),
        }
    }
}

/// One patch's loop.
#[derive(Clone, Debug, PartialEq)]
pub struct PatchLoop {
    /// What it measures.
    pub sensor: Sensor,
    /// Proportional gain (V per sensor unit).
    pub kp: f64,
    /// Derivative gain (V s per sensor unit).
    pub kd: f64,
    /// A rational controller instead of `kp`/`kd` (which are then 0).
    pub rational: Option<Rational>,
}

/// The feedback law of every patch.
#[derive(Clone, Debug, PartialEq)]
pub struct Feedback {
    /// One loop per patch, in patch order.
    pub loops: Vec<PatchLoop>,
    /// The loop's bandwidth (Hz): a first-order low-pass on each sensor; `None` = ideal.
    pub cutoff_hz: Option<f64>,
}

impl Feedback {
    /// Every patch fed back from the same sensor with the same gains.
    pub fn common(n_patches: usize, sensor: Sensor, kp: f64, kd: f64) -> Feedback {
        Feedback {
            loops: vec![
                PatchLoop {
                    sensor,
                    kp,
                    kd,
                    rational: None,
                };
                n_patches
            ],
            cutoff_hz: None,
        }
    }

    /// The same law with every gain times `g`.
    pub fn scaled(&self, g: f64) -> Feedback {
        Feedback {
            loops: self
                .loops
                .iter()
                .map(|l| PatchLoop {
                    kp: g * l.kp,
                    kd: g * l.kd,
                    rational: l.rational.as_ref().map(|r| Rational {
                        gain: g * r.gain,
                        ..r.clone()
                    }),
                    sensor: l.sensor,
                })
                .collect(),
            cutoff_hz: self.cutoff_hz,
        }
    }

    /// Whether every loop reads the same sensor (then the loop is a single one, SISO).
    pub fn single_sensor(&self) -> bool {
        self.loops.windows(2).all(|w| w[0].sensor == w[1].sensor)
    }

    /// `(KP_k + KD_k s) w_c / (s + w_c)`, or `H_k(s) w_c / (s + w_c)`.
    pub fn controller(&self, k: usize, s: c64) -> c64 {
        let l = &self.loops[k];
        let pd = match &l.rational {
            Some(r) => r.eval(s),
            None => l.kp + s * l.kd,
        };
        match self.cutoff_hz {
            Some(f) => {
                let wc = 2.0 * PI * f;
                pd * wc / (s + wc)
            }
            None => pd,
        }
    }

    /// Checks the law against a model: one loop per patch, finite gains, a positive cutoff.
    pub fn validate(&self, model: &Model) -> Result<()> {
        if self.loops.len() != model.n_patches() {
            return Err(ControlError::Invalid {
                field: "feedback loops".into(),
                value: self.loops.len().to_string(),
                allowed: format!("one loop per patch ({})", model.n_patches()),
            });
        }
        for (k, l) in self.loops.iter().enumerate() {
            for (name, v) in [("kp", l.kp), ("kd", l.kd)] {
                if !(v.is_finite() && v.abs() <= 1e15) {
                    return Err(ControlError::Invalid {
                        field: format!("--{name} (patch {})", k + 1),
                        value: v.to_string(),
                        allowed: "a finite gain of magnitude at most 1e15".into(),
                    });
                }
            }
            if l.rational.is_some() && (l.kp != 0.0 || l.kd != 0.0) {
                return Err(ControlError::Invalid {
                    field: format!("control (patch {})", k + 1),
                    value: "kp/kd and a rational controller".into(),
                    allowed: "either kp/kd or a rational controller".into(),
                });
            }
            l.sensor.row(model)?;
        }
        if let Some(f) = self.cutoff_hz {
            if !(f.is_finite() && f > 0.0 && f <= acld_core::layout::FREQUENCY.1) {
                return Err(ControlError::Invalid {
                    field: "--cutoff".into(),
                    value: f.to_string(),
                    allowed: format!(
                        "a frequency > 0, at most {:e} Hz",
                        acld_core::layout::FREQUENCY.1
                    ),
                });
            }
        }
        Ok(())
    }
}

/// The plant with the loops' own states, before the voltages are fed back:
/// `X' = A X + B_v V + (load)`, `V = -K X` (no saturation), `X = [x; loop states]`.
/// A PD loop without low-pass needs no state (`K = KP c_d + KD c_v`); with one, a
/// filter state `y_f' = w_c (c^T q - y_f)`, `V = -(KP y_f + KD y_f')`; a rational loop
/// the states of [`Rational::state_space`] (its low-pass as one more pole).
#[derive(Clone, Debug)]
pub struct LoopSystem {
    /// `A` of `X`.
    pub a: Mat<f64>,
    /// `B_v`: one column per patch (the plant's `B_u`, zero on the loop states).
    pub b_v: Mat<f64>,
    /// `K`: `V = -K X`, one row per patch.
    pub k: Mat<f64>,
    /// The plant's states (the first rows of `X`).
    pub n_plant: usize,
}

impl LoopSystem {
    /// `A - B_v K`.
    pub fn closed(&self) -> Mat<f64> {
        // On the calling thread: a rank-`np` update, too small for a parallel product.
        let mut c = self.a.clone();
        for k in 0..self.k.nrows() {
            for j in 0..c.ncols() {
                let kj = self.k[(k, j)];
                if kj != 0.0 {
                    for i in 0..c.nrows() {
                        c[(i, j)] -= self.b_v[(i, k)] * kj;
                    }
                }
            }
        }
        c
    }
}

/// The plant and its loops (see [`LoopSystem`]).
pub fn loop_system(real: &Realization, rows: &[Vec<f64>], fb: &Feedback) -> LoopSystem {
    let ns = real.n_states();
    let np = fb.loops.len();
    let wc = fb.cutoff_hz.map(|f| 2.0 * PI * f);
    let yd: Vec<Vec<f64>> = rows.iter().map(|c| real.displacement_row(c)).collect();
    let yv: Vec<Vec<f64>> = rows.iter().map(|c| real.velocity_row(c)).collect();
    // Each loop's realization (none for a plain PD).
    let ss: Vec<Option<crate::rational::StateSpace>> = fb
        .loops
        .iter()
        .map(|l| match (&l.rational, wc) {
            (Some(r), Some(w)) => Some(r.with_lowpass(w).state_space()),
            (Some(r), None) => Some(r.state_space()),
            (None, _) => None,
        })
        .collect();
    let extra: usize = fb
        .loops
        .iter()
        .zip(&ss)
        .map(|(_, s)| match s {
            Some(s) => s.order(),
            None => usize::from(wc.is_some()),
        })
        .sum();
    let n = ns + extra;
    let mut a = Mat::<f64>::zeros(n, n);
    for j in 0..ns {
        for i in 0..ns {
            a[(i, j)] = real.a[(i, j)];
        }
    }
    let mut b_v = Mat::<f64>::zeros(n, np);
    for k in 0..np {
        for i in 0..ns {
            b_v[(i, k)] = real.b_u[(i, k)];
        }
    }
    let mut kmat = Mat::<f64>::zeros(np, n);
    let mut off = ns;
    for (k, l) in fb.loops.iter().enumerate() {
        // Loop states are scaled by sigma_k (y = sigma_k s_k) so that their rows are of
        // the size of the rest.
        let norm = yd[k].iter().map(|v| v * v).sum::<f64>().sqrt();
        let sigma = if norm > 0.0 { 1.0 / norm } else { 1.0 };
        match (&ss[k], wc) {
            (None, None) => {
                for j in 0..ns {
                    kmat[(k, j)] = l.kp * yd[k][j] + l.kd * yv[k][j];
                }
            }
            (None, Some(w)) => {
                for j in 0..ns {
                    a[(off, j)] = w * yd[k][j] / sigma;
                    kmat[(k, j)] = l.kd * w * yd[k][j];
                }
                a[(off, off)] = -w;
                kmat[(k, off)] = (l.kp - l.kd * w) * sigma;
                off += 1;
            }
            (Some(h), _) => {
                let r = h.order();
                for i in 0..r {
                    for j in 0..ns {
                        a[(off + i, j)] = h.b[i] * yd[k][j] / sigma;
                    }
                    for j in 0..r {
                        a[(off + i, off + j)] = h.a[(i, j)];
                    }
                    kmat[(k, off + i)] = h.c[i] * sigma;
                }
                for j in 0..ns {
                    kmat[(k, j)] = h.d * yd[k][j];
                }
                off += r;
            }
        }
    }
    LoopSystem {
        a,
        b_v,
        k: kmat,
        n_plant: ns,
    }
}

/// The closed-loop state matrix `A - B_v K` of [`loop_system`]: `x' = (A - B_u K) x`
/// for PD loops without a low-pass, with the loops' own states otherwise.
pub fn closed_loop_matrix(real: &Realization, rows: &[Vec<f64>], fb: &Feedback) -> Mat<f64> {
    loop_system(real, rows, fb).closed()
}

/// A sensor's patch index `k` (from 0) among `np` patches; errors number from 1.
/// A point sensor's position: finite, in `0..=1`.
fn check_xi(xi: f64) -> Result<()> {
    if xi.is_finite() && (0.0..=1.0).contains(&xi) {
        Ok(())
    } else {
        Err(ControlError::Invalid {
            field: "--sensor".into(),
            value: xi.to_string(),
            allowed: "a position xi = x/a from 0 to 1".into(),
        })
    }
}

fn check_patch(k: usize, np: usize) -> Result<()> {
    if k < np {
        Ok(())
    } else {
        Err(ControlError::Invalid {
            field: "sensor patch".into(),
            value: (k + 1).to_string(),
            allowed: format!("a patch number from 1 to {np}"),
        })
    }
}
