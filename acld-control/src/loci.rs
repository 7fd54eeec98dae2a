//! Several loops (one sensor per patch): the loop transfer matrix, its characteristic
//! loci, the generalized Nyquist verdict and the margins of a common gain factor.
//!
//! `L(j omega)_{kj} = C_k(j omega) c_k^T T_j(j omega)`: loop `k`'s controller times its
//! sensor's response to patch `j`'s unit voltage, so the closed loop's return
//! difference is `I + L` (`V = -L V + ...`). With every gain times a common factor `k`
//! the closed loop is singular on the axis where `det(I + k L(j omega)) = 0`, i.e.
//! where an eigenvalue `lambda_i(j omega)` of `L` (a characteristic locus) is
//! `-1/k`: the gain margin is read from the loci's crossings of the negative real
//! axis, the phase margin from their crossings of the unit circle (`180 + arg
//! lambda_i` there), and the verdict from the winding of `det(I + k L)` (the
//! generalized Nyquist criterion; no tracking of the loci is needed for it). With one
//! shared sensor `L` has rank one and its one nonzero locus is the scalar loop
//! ([`ClosedLoop::loop_at`]).

use crate::analysis::{loop_grid, verdict_by, ClosedLoop, Margins, UnresolvedCrossings};
use crate::error::{ControlError, Result};
use acld_core::Workspace;
use faer::Mat;
use num_complex::Complex64 as c64;
use std::f64::consts::PI;

/// The characteristic loci on a frequency grid: `(omega, eigenvalues of L)`, the
/// eigenvalues of each point in the order that continues the previous point's.
pub type Loci = Vec<(f64, Vec<c64>)>;

/// `Z = P - (winding of det(I + g L)) / pi` over `omega > 0` (conjugate symmetry
/// doubles it): `det = prod_i (1 + g lambda_i)`, its angle's change the sum of each
/// tracked factor's (each step's change of a factor in the right half-plane is below
/// pi whichever locus it is paired with, where the product's could wrap).
pub fn loci_nyquist_count(curve: &[(f64, Vec<c64>)], g: f64, open_loop_unstable: usize) -> i64 {
    let one = c64::new(1.0, 0.0);
    let mut total = 0.0;
    for pair in curve.windows(2) {
        for (a, b) in pair[0].1.iter().zip(&pair[1].1) {
            total += ((one + b * g) / (one + a * g)).arg();
        }
    }
    open_loop_unstable as i64 - (total / PI).round() as i64
}

/// `next` reordered so that entry `i` is the one nearest `prev[i]` (greedy, by the
/// distance relative to `|prev[i]|`).
fn continue_order(prev: &[c64], next: &[c64]) -> Vec<c64> {
    let mut free: Vec<Option<c64>> = next.iter().copied().map(Some).collect();
    prev.iter()
        .map(|p| {
            let scale = p.norm().max(1e-300);
            let (j, _) = free
                .iter()
                .enumerate()
                .filter_map(|(j, x)| x.map(|x| (j, (x - p).norm() / scale)))
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .expect("as many eigenvalues as before");
            free[j].take().expect("a free eigenvalue")
        })
        .collect()
}

impl ClosedLoop {
    /// The loop transfer matrix `L(j omega)` (`n_patches` square; module docs), from the
    /// frequency-domain solve of the realized (GHM) model.
    pub fn loop_matrix_at(&self, omega: f64, ws: &mut Workspace) -> Result<Mat<c64>> {
        self.ghm_model.respond(omega, ws)?;
        let t = &ws.response().transfer;
        let rows = self.sensor_rows();
        let np = self.feedback.loops.len();
        let s = c64::new(0.0, omega);
        Ok(Mat::from_fn(np, np, |k, j| {
            let c = &rows[k];
            let p: c64 = (0..c.len()).map(|i| t[(i, j)] * c[i]).sum();
            self.feedback.controller(k, s) * p
        }))
    }

    /// The eigenvalues of [`ClosedLoop::loop_matrix_at`], stepping `1e-7` (relative)
    /// past a frequency where the solve is singular (an undamped open-loop pole, around
    /// which the contour is indented).
    fn loci_near(&self, omega: f64, ws: &mut Workspace) -> Result<Vec<c64>> {
        let eig = |m: Mat<c64>| -> Result<Vec<c64>> {
            m.eigenvalues().map_err(|_| ControlError::Numerical {
                what: format!(
                    "eigenvalues of the loop transfer matrix at {} Hz",
                    omega / (2.0 * PI)
                ),
            })
        };
        match self.loop_matrix_at(omega, ws) {
            Err(ControlError::Core(acld_core::AcldError::SingularDynamicStiffness { .. })) => self
                .loop_matrix_at(omega * (1.0 + 1e-7), ws)
                .or_else(|_| self.loop_matrix_at(omega * (1.0 - 1e-7), ws))
                .and_then(eig),
            r => r.and_then(eig),
        }
    }

    /// The characteristic loci on a grid that resolves them: the grid of
    /// [`ClosedLoop::loop_curve`] (log-spaced over the open-loop poles' range, dense at
    /// each oscillatory pole), bisected wherever a locus's angle or log-magnitude
    /// changes by more than 0.2 between neighbours; then each point's eigenvalues put
    /// in the order that continues its left neighbour's.
    pub fn characteristic_loci(&self) -> Result<Loci> {
        let mut ws = self.ghm_model.workspace();
        let w = loop_grid(self.open_loop_poles());
        let mut pts: Loci = w
            .iter()
            .map(|&x| Ok((x, self.loci_near(x, &mut ws)?)))
            .collect::<Result<_>>()?;
        let coarse = |a: &[c64], b: &[c64]| -> bool {
            let b = continue_order(a, b);
            a.iter().zip(&b).any(|(l0, l1)| {
                if l0.norm() < 1e-4 && l1.norm() < 1e-4 {
                    return false;
                }
                let ratio = l1 / l0;
                ratio.arg().abs() > 0.2 || ratio.norm().ln().abs() > 0.2 || !ratio.re.is_finite()
            })
        };
        for _ in 0..30 {
            let mut next = Vec::with_capacity(pts.len() * 2);
            let mut added = 0;
            for i in 0..pts.len() {
                next.push(pts[i].clone());
                if i + 1 < pts.len() {
                    let (w0, w1) = (pts[i].0, pts[i + 1].0);
                    if coarse(&pts[i].1, &pts[i + 1].1) && (w1 - w0) > 1e-12 * w1 {
                        let wm = 0.5 * (w0 + w1);
                        next.push((wm, self.loci_near(wm, &mut ws)?));
                        added += 1;
                    }
                }
            }
            pts = next;
            if added == 0 {
                break;
            }
        }
        for i in 1..pts.len() {
            let ordered = continue_order(&pts[i - 1].1, &pts[i].1);
            pts[i].1 = ordered;
        }
        Ok(pts)
    }

    /// Margins and the generalized Nyquist verdict of a common gain factor on every
    /// loop, from the characteristic loci (module docs): the gain margin is the factor
    /// `k = -1 / lambda_i` at a locus's crossing of the negative real axis, nearest 1 in
    /// dB, beyond which the winding of `det(I + k L)` changes; the phase margin `180 +
    /// arg lambda_i` at a locus's crossing of `|lambda_i| = 1`, nearest 0. Crossings
    /// above [`ClosedLoop::resolves_to_hz`] are reported apart, as for one loop
    /// ([`ClosedLoop::margins`], whose numbers these equal with one shared sensor).
    pub fn margins_of_loci(&self) -> Result<Margins> {
        let mut curve = self.characteristic_loci()?;
        let p = self.open_loop_unstable();
        let mut ws = self.ghm_model.workspace();
        let mut gains = Vec::new();
        let mut phases = Vec::new();
        let mut extra = Vec::new();
        for pair in curve.windows(2) {
            let ((w0, a), (w1, b)) = (&pair[0], &pair[1]);
            for (i, (l0, l1)) in a.iter().zip(b).enumerate() {
                if l0.im.signum() != l1.im.signum() && (l0.re < 0.0 || l1.re < 0.0) {
                    let (w, ls, l) = self.bisect_locus(*w0, a, *w1, i, |l| l.im, &mut ws)?;
                    if l.re < 0.0 {
                        gains.push((w, -1.0 / l.re));
                        extra.push((w, ls));
                    }
                }
                if (l0.norm() - 1.0).signum() != (l1.norm() - 1.0).signum() {
                    let (w, _, l) =
                        self.bisect_locus(*w0, a, *w1, i, |l| l.norm() - 1.0, &mut ws)?;
                    let mut pm = 180.0 + l.arg().to_degrees();
                    if pm > 180.0 {
                        pm -= 360.0;
                    }
                    phases.push((w, pm));
                }
            }
        }
        // The crossings on the curve, so that the det's chords cut where the loci do.
        curve.extend(extra);
        curve.sort_by(|a, b| a.0.total_cmp(&b.0));
        let nl = curve.first().map_or(0, |c| c.1.len());
        crate::analysis::close_at_infinity(&mut curve, vec![c64::new(0.0, 0.0); nl]);
        let band_to_hz = self.resolves_to_hz()?;
        let top = 2.0 * PI * band_to_hz;
        let below = |v: &[(f64, f64)]| -> Vec<f64> {
            v.iter().filter(|c| c.0 <= top).map(|c| c.1).collect()
        };
        let above = |v: &[(f64, f64)]| -> Vec<f64> {
            v.iter().filter(|c| c.0 > top).map(|c| c.1).collect()
        };
        let z_at = |g: f64| loci_nyquist_count(&curve, g, p);
        let (z1, gain_margin_db, _) = verdict_by(z_at, below(&gains), &[]);
        let phase_margin_deg = below(&phases)
            .into_iter()
            .min_by(|a, b| a.abs().total_cmp(&b.abs()));
        let mut truncated: Loci = curve.iter().filter(|c| c.0 <= top).cloned().collect();
        truncated.push((top, vec![c64::new(0.0, 0.0); nl]));
        let z_resolved = loci_nyquist_count(&truncated, 1.0, p);
        let (_, ugm, upm) = verdict_by(z_at, above(&gains), &above(&phases));
        let unresolved = UnresolvedCrossings {
            crossings: gains.iter().chain(&phases).filter(|c| c.0 > top).count(),
            lowest_hz: gains
                .iter()
                .chain(&phases)
                .map(|c| c.0)
                .filter(|&w| w > top)
                .reduce(f64::min)
                .map(|w| w / (2.0 * PI)),
            gain_margin_db: ugm,
            phase_margin_deg: upm,
        };
        Ok(Margins {
            gain_margin_db,
            phase_margin_deg,
            nyquist_unstable: z1,
            resolved_nyquist_unstable: z_resolved,
            open_loop_unstable: p,
            grid_points: curve.len(),
            band_to_hz,
            unresolved,
        })
    }

    /// Bisects `f(locus i)` between `w0` (loci `a`) and `w1` for its sign change, the
    /// locus continued from the left end of the bracket; the point's loci (in that
    /// order) and the locus there.
    fn bisect_locus(
        &self,
        mut w0: f64,
        a: &[c64],
        mut w1: f64,
        i: usize,
        f: impl Fn(c64) -> f64,
        ws: &mut Workspace,
    ) -> Result<(f64, Vec<c64>, c64)> {
        let mut left = a.to_vec();
        let mut f0 = f(left[i]);
        let mut mid = (w0, left.clone());
        for _ in 0..60 {
            let wm = 0.5 * (w0 + w1);
            let lm = continue_order(&left, &self.loci_near(wm, ws)?);
            let fm = f(lm[i]);
            mid = (wm, lm.clone());
            if fm.signum() == f0.signum() {
                w0 = wm;
                f0 = fm;
                left = lm;
            } else {
                w1 = wm;
            }
            if (w1 - w0) < 1e-13 * w1 {
                break;
            }
        }
        let l = mid.1[i];
        Ok((mid.0, mid.1, l))
    }
}
