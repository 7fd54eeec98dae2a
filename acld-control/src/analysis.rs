//! Closed-loop analysis: poles, closed-loop modes, the loop transfer function, its
//! Nyquist verdict and margins, root locus, and the closed-loop frequency response.

use crate::error::{ControlError, Result};
use crate::feedback::{closed_loop_matrix, Feedback};
use crate::realization::{HostDamping, Realization};
use acld_core::viscoelastic::ModulusModel;
use acld_core::{Layout, Model, Workspace};
use faer::Mat;
use num_complex::Complex64 as c64;
use serde::Serialize;
use std::f64::consts::PI;

/// What a pole belongs to, by the kinetic energy of its eigenvector.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum PoleKind {
    /// Oscillatory (`Im lambda > 0`) with at least half its kinetic energy in the
    /// flexural amplitudes.
    Flexural,
    /// Mostly in the constraining layers' axial amplitudes.
    Axial,
    /// Mostly in the GHM dissipation coordinates (the core's own relaxation).
    Dissipation,
    /// A low-pass filter state of the loop.
    Filter,
    /// The conjugate (`Im lambda < 0`) of a listed pole, or a real flexural pole.
    Other,
}

/// One closed-loop pole.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Pole {
    /// `lambda` (rad/s).
    pub re: f64,
    /// Imaginary part (rad/s).
    pub im: f64,
    /// Its kind.
    pub kind: PoleKind,
    /// Kinetic-energy share of the flexural amplitudes.
    pub flexural_share: f64,
}

impl Pole {
    /// `|lambda| / 2 pi` (Hz).
    pub fn freq_hz(&self) -> f64 {
        self.re.hypot(self.im) / (2.0 * PI)
    }
    /// `-2 Re lambda / |lambda|`.
    pub fn loss_factor(&self) -> f64 {
        -2.0 * self.re / self.re.hypot(self.im)
    }
}

/// A closed-loop mode (a flexural pole).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ClosedLoopMode {
    /// `|lambda| / 2 pi` (Hz).
    pub freq_hz: f64,
    /// `-2 Re lambda / |lambda|`.
    pub loss_factor: f64,
}

/// Gain and phase margins and the Nyquist verdict: of a single loop
/// ([`ClosedLoop::margins`]), or of several loops under a common factor on every gain,
/// from the characteristic loci of the loop transfer matrix
/// ([`ClosedLoop::margins_of_loci`], [`crate::loci`]).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Margins {
    /// The factor on every gain at which the stability verdict changes first (nearest
    /// to 1 in dB), in dB: positive, the gains may grow by it; negative, they must shrink
    /// by it. `None` if the loop never crosses the negative real axis.
    pub gain_margin_db: Option<f64>,
    /// `180 + arg L` at the `|L| = 1` crossing nearest to 0 (deg, in (-180, 180]).
    /// `None` if `|L|` never crosses 1. Its magnitude is the margin: the least phase
    /// error, of either sign, that puts a unit-gain crossing on -1 (a loop with many
    /// crossings, whose verdict is Nyquist's, is as fragile to a lead as to a lag, so
    /// a negative value does not mean unstable). The sign is the direction: positive,
    /// a lag of that much reaches -1; negative, a lead. [`phase_margin_text`] says so;
    /// the tuner's `--phase-margin` bounds the magnitude.
    pub phase_margin_deg: Option<f64>,
    /// Closed-loop poles in the right half plane by the Nyquist criterion, over the
    /// whole curve (unresolved crossings included: it counts what the poles count).
    pub nyquist_unstable: i64,
    /// The Nyquist count of the curve up to `band_to_hz` only, closed straight to
    /// `L = 0`: the count if the loop above the resolved band were negligible.
    pub resolved_nyquist_unstable: i64,
    /// Open-loop poles in the right half plane.
    pub open_loop_unstable: usize,
    /// The frequencies (rad/s) at which the loop was evaluated.
    pub grid_points: usize,
    /// The margins are read over crossings at or below this frequency (Hz): the band
    /// the model resolves ([`ClosedLoop::resolves_to_hz`]).
    pub band_to_hz: f64,
    /// The crossings above `band_to_hz`, reported apart.
    pub unresolved: UnresolvedCrossings,
}

/// Loop crossings above the band the model resolves: the discretization's modes
/// (mesh modes, the highest retained modes), whose frequencies and damping are not the
/// beam's, so a margin read there is not trustworthy either way. Reported, not used.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct UnresolvedCrossings {
    /// Crossings of the negative real axis and of the unit circle above the band.
    pub crossings: usize,
    /// The lowest of them (Hz).
    pub lowest_hz: Option<f64>,
    /// As [`Margins::gain_margin_db`], from these crossings only.
    pub gain_margin_db: Option<f64>,
    /// As [`Margins::phase_margin_deg`], from these crossings only.
    pub phase_margin_deg: Option<f64>,
}

/// The margins of a loop curve from its crossings split at `top` (rad/s):
/// `gains` `(omega, factor)` at the negative real axis, `phases` `(omega, deg)` at the
/// unit circle. `curve` has the crossings on it.
pub(crate) fn split_margins(
    curve: &[(f64, c64)],
    gains: &[(f64, f64)],
    phases: &[(f64, f64)],
    open_loop_unstable: usize,
    top: f64,
) -> (i64, i64, Option<f64>, Option<f64>, UnresolvedCrossings) {
    let below =
        |v: &[(f64, f64)]| -> Vec<f64> { v.iter().filter(|c| c.0 <= top).map(|c| c.1).collect() };
    let above =
        |v: &[(f64, f64)]| -> Vec<f64> { v.iter().filter(|c| c.0 > top).map(|c| c.1).collect() };
    let mut truncated: Vec<(f64, c64)> = curve.iter().copied().filter(|p| p.0 <= top).collect();
    truncated.push((top, c64::new(0.0, 0.0)));
    let (z1, gm, _) = verdict(curve, below(gains), &[], open_loop_unstable);
    let pm = below(phases)
        .into_iter()
        .min_by(|a, b| a.abs().total_cmp(&b.abs()));
    let (z_resolved, _, _) = verdict(&truncated, Vec::new(), &[], open_loop_unstable);
    let (_, ugm, upm) = verdict(curve, above(gains), &above(phases), open_loop_unstable);
    let lowest = gains
        .iter()
        .chain(phases)
        .map(|c| c.0)
        .filter(|&w| w > top)
        .fold(None, |a: Option<f64>, w| Some(a.map_or(w, |a| a.min(w))));
    let unresolved = UnresolvedCrossings {
        crossings: gains.iter().chain(phases).filter(|c| c.0 > top).count(),
        lowest_hz: lowest.map(|w| w / (2.0 * PI)),
        gain_margin_db: ugm,
        phase_margin_deg: upm,
    };
    (z1, z_resolved, gm, pm, unresolved)
}

/// A real part within this share of the largest `|lambda|` is zero to rounding: the
/// eigenvalues of the state matrix carry an absolute error of about `eps |A|`, and
/// `|A|` is about the largest `|lambda|` (its entries are frequencies).
pub const ROUNDING_SHARE: f64 = 1e-13;

/// The stability verdict of a set of poles, rounding-aware: a pole whose real part is
/// zero to rounding (`|Re lambda| <= ROUNDING_SHARE * max |lambda|`: an undamped mode,
/// e.g. a mesh mode the core barely shears with `eta_b = 0`) does not decide it; it is
/// reported as undamped. Stable: no pole with `Re lambda` above the rounding.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Stability {
    /// No pole in the right half-plane beyond rounding.
    pub stable: bool,
    /// The largest real part (rad/s), undamped poles included.
    pub max_real_part: f64,
    /// The rounding level `ROUNDING_SHARE * max |lambda|` (rad/s).
    pub rounding: f64,
    /// Poles beyond the rounding in the right half-plane (conjugates counted).
    pub unstable: usize,
    /// The undamped poles (`|Re| <= rounding`, `Im >= 0`), by `|lambda|`.
    pub undamped: Vec<c64>,
}

impl Stability {
    /// The verdict of `poles`.
    pub fn of(poles: impl IntoIterator<Item = c64>) -> Stability {
        let poles: Vec<c64> = poles.into_iter().collect();
        let rounding = ROUNDING_SHARE * poles.iter().fold(0.0_f64, |a, l| a.max(l.norm()));
        let max_real_part = poles.iter().fold(f64::NEG_INFINITY, |a, l| a.max(l.re));
        let unstable = poles.iter().filter(|l| l.re > rounding).count();
        let mut undamped: Vec<c64> = poles
            .iter()
            .filter(|l| l.re.abs() <= rounding && l.im >= 0.0)
            .copied()
            .collect();
        undamped.sort_by(|a, b| a.norm().total_cmp(&b.norm()));
        Stability {
            stable: unstable == 0,
            max_real_part,
            rounding,
            unstable,
            undamped,
        }
    }

    /// The verdict split at `resolves_to_hz`: the poles the model resolves
    /// (`|lambda| / 2 pi <= resolves_to_hz`) decide [`BandStability::stable`]; those
    /// above are counted apart. The rounding is that of every pole (the eigenvalues'
    /// error follows the largest).
    pub fn split(poles: impl IntoIterator<Item = c64>, resolves_to_hz: f64) -> BandStability {
        let poles: Vec<c64> = poles.into_iter().collect();
        let all = Stability::of(poles.iter().copied());
        let top = 2.0 * PI * resolves_to_hz;
        let (inside, outside): (Vec<c64>, Vec<c64>) = poles.iter().partition(|l| l.norm() <= top);
        let unstable = inside.iter().filter(|l| all.is_unstable(l.re)).count();
        let out_unstable: Vec<&c64> = outside.iter().filter(|l| all.is_unstable(l.re)).collect();
        BandStability {
            resolves_to_hz,
            stable: unstable == 0,
            max_real_part: inside.iter().fold(f64::NEG_INFINITY, |a, l| a.max(l.re)),
            unstable,
            unresolved_unstable: out_unstable.len(),
            unresolved_max_real_part: outside.iter().map(|l| l.re).reduce(f64::max),
            lowest_unresolved_unstable_hz: out_unstable
                .iter()
                .map(|l| l.norm() / (2.0 * PI))
                .reduce(f64::min),
            all,
        }
    }

    /// Whether a pole of real part `re` counts as unstable under this verdict.
    pub fn is_unstable(&self, re: f64) -> bool {
        re > self.rounding
    }

    /// The largest real part is zero to rounding (the least damped pole is undamped).
    pub fn marginal(&self) -> bool {
        self.max_real_part.abs() <= self.rounding
    }
}

/// The stability verdict of the poles the model resolves, with those above apart: a
/// verdict must come from a converged model and say the range it covers. The poles
/// above `resolves_to_hz` are the discretization's (e.g. the elements' mesh modes at
/// hundreds of kHz, undamped with `eta_b = 0`, which any non-collocated rate feedback
/// nudges across the axis): counted, never hidden, and not deciding `stable`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BandStability {
    /// The band the verdict covers, `0..resolves_to_hz` (Hz).
    pub resolves_to_hz: f64,
    /// No resolved pole in the right half-plane beyond rounding.
    pub stable: bool,
    /// The largest real part of the resolved poles (rad/s).
    pub max_real_part: f64,
    /// Resolved poles in the right half-plane (conjugates counted).
    pub unstable: usize,
    /// Poles above the band in the right half-plane (conjugates counted).
    pub unresolved_unstable: usize,
    /// The largest real part above the band (rad/s), if any pole is there.
    pub unresolved_max_real_part: Option<f64>,
    /// The lowest unstable pole above the band (Hz).
    pub lowest_unresolved_unstable_hz: Option<f64>,
    /// The verdict of every pole.
    pub all: Stability,
}

/// A phase margin in words: its magnitude (the margin) and the direction of the
/// phase error that reaches -1 ([`Margins::phase_margin_deg`]).
pub fn phase_margin_text(pm: Option<f64>) -> String {
    match pm {
        None => "none (never crosses)".into(),
        Some(0.0) => "0.0 deg".into(),
        Some(p) => format!(
            "{:.1} deg ({} reaches -1)",
            p.abs(),
            if p > 0.0 { "a lag" } else { "a lead" }
        ),
    }
}

/// A model, its GHM realization and a feedback law.
pub struct ClosedLoop {
    /// The scenario's own model (its modulus as given: the frequency-domain response).
    pub model: Model,
    /// The same model with each modulus replaced by the GHM that is realized.
    pub ghm_model: Model,
    /// The state space of `ghm_model`.
    pub realization: Realization,
    /// The law.
    pub feedback: Feedback,
    /// `c_k` of each loop's sensor.
    rows: Vec<Vec<f64>>,
    open_loop: Vec<c64>,
    /// The open loop's eigenbasis, for the poles at any gain as a low-rank update
    /// ([`crate::eigenbasis`]); `None` where it is not usable (then the dense QR).
    basis: Option<crate::eigenbasis::OpenLoopBasis>,
}

/// The layout with each patch's modulus replaced by its realized GHM. A WLF- or
/// Arrhenius-shifted GHM (or `paper-eq24`) at the layer's temperature is the GHM with
/// every `W_i` divided by `a_T`: `G(s, T) = G_base(s a_T)`, and `(s a_T)^2 + 2 zeta W
/// s a_T + W^2 = a_T^2 (s^2 + 2 zeta (W / a_T) s + (W / a_T)^2)`, exact.
pub fn ghm_layout(layout: &Layout) -> Result<Layout> {
    let mut s = layout.scenario().clone();
    let temps: Vec<Option<f64>> = (0..s.patches.len())
        .map(|k| s.patch_temperature_c(k))
        .collect();
    for (k, p) in s.patches.iter_mut().enumerate() {
        let g = match &p.viscoelastic.modulus {
            ModulusModel::Shifted(m) => {
                let a_t = p
                    .viscoelastic
                    .modulus
                    .shift_factor(temps[k], "temperature_c")?;
                let mut g = crate::realization::realizable_modulus(k, &m.base)?;
                for t in &mut g.terms {
                    t.omega_hat /= a_t;
                }
                g
            }
            m => crate::realization::realizable_modulus(k, m)?,
        };
        p.viscoelastic.modulus = ModulusModel::Ghm(g);
    }
    Ok(Layout::new(s)?)
}

impl ClosedLoop {
    /// Builds the realization of `layout` and checks the law against it.
    pub fn new(layout: &Layout, feedback: Feedback, host: HostDamping) -> Result<ClosedLoop> {
        let model = Model::new(layout)?;
        let ghm_model = Model::new(&ghm_layout(layout)?)?;
        feedback.validate(&model)?;
        let realization = Realization::new(&ghm_model, host)?;
        let rows = feedback
            .loops
            .iter()
            .map(|l| l.sensor.row(&model))
            .collect::<Result<Vec<_>>>()?;
        let open = crate::feedback::loop_system(&realization, &rows, &feedback.scaled(0.0));
        let built = crate::eigenbasis::OpenLoopBasis::new(&open);
        let (basis, open_loop) = match built {
            Some((b, values)) => (Some(b), values),
            None => (None, eigenvalues(&open.closed())?),
        };
        Ok(ClosedLoop {
            model,
            ghm_model,
            realization,
            feedback,
            rows,
            open_loop,
            basis,
        })
    }

    /// The sensor rows `c_k`.
    pub fn sensor_rows(&self) -> &[Vec<f64>] {
        &self.rows
    }

    /// The closed-loop matrix of the law times `g`.
    pub fn matrix(&self, g: f64) -> Mat<f64> {
        closed_loop_matrix(&self.realization, &self.rows, &self.feedback.scaled(g))
    }

    /// The poles of the open loop (zero gain, the filter's pole included).
    pub fn open_loop_poles(&self) -> &[c64] {
        &self.open_loop
    }

    /// Every closed-loop eigenvalue of the law times `g` (no eigenvectors): a low-rank
    /// update of the open loop's eigenbasis ([`crate::eigenbasis`]), or the dense QR of
    /// [`ClosedLoop::matrix`] where that does not converge.
    pub fn eigenvalues(&self, g: f64) -> Result<Vec<c64>> {
        let sys =
            crate::feedback::loop_system(&self.realization, &self.rows, &self.feedback.scaled(g));
        if let Some(v) = self.basis.as_ref().and_then(|b| b.closed_loop(&sys)) {
            return Ok(v);
        }
        eigenvalues(&sys.closed())
    }

    /// [`ClosedLoop::eigenvalues`] by the dense Hessenberg/QR of the closed-loop
    /// matrix, always (the reference the structured method is checked against).
    pub fn eigenvalues_dense(&self, g: f64) -> Result<Vec<c64>> {
        eigenvalues(&self.matrix(g))
    }

    /// Whether [`ClosedLoop::eigenvalues`] at `g` came from the eigenbasis update
    /// (`false`: the dense QR).
    pub fn eigenvalues_structured(&self, g: f64) -> bool {
        let sys =
            crate::feedback::loop_system(&self.realization, &self.rows, &self.feedback.scaled(g));
        self.basis
            .as_ref()
            .and_then(|b| b.closed_loop(&sys))
            .is_some()
    }

    /// The largest real part of the closed loop of the law times `g` (rad/s).
    pub fn max_real_part(&self, g: f64) -> Result<f64> {
        Ok(self
            .eigenvalues(g)?
            .iter()
            .fold(f64::NEG_INFINITY, |a, l| a.max(l.re)))
    }

    /// The stability verdict of the law times `g` ([`Stability`]).
    pub fn stability(&self, g: f64) -> Result<Stability> {
        Ok(Stability::of(self.eigenvalues(g)?))
    }

    /// Whether the closed loop of the law times `g` is stable ([`Stability`]).
    pub fn is_stable(&self, g: f64) -> Result<bool> {
        Ok(self.stability(g)?.stable)
    }

    /// The classified closed-loop poles of the law times `g`, sorted by `|lambda|`.
    pub fn poles(&self, g: f64) -> Result<Vec<Pole>> {
        let (s, u) = self.eigenvectors(g)?;
        Ok(self.classify(&s, &u))
    }

    /// The poles `s` classified by their eigenvectors `u` (columns), sorted by `|lambda|`.
    fn classify(&self, s: &[c64], u: &Mat<c64>) -> Vec<Pole> {
        let ns = self.realization.n_states();
        let n = s.len();
        let mut out: Vec<Pole> = (0..n)
            .map(|j| {
                let lambda = s[j];
                let x: Vec<c64> = (0..n).map(|i| u[(i, j)]).collect();
                let state: f64 = x[..ns].iter().map(|v| v.norm_sqr()).sum();
                let filter: f64 = x[ns..].iter().map(|v| v.norm_sqr()).sum();
                let (fl, ax, di) = self.realization.energy_shares(&x[..ns]);
                let vel: f64 = x[ns / 2..ns].iter().map(|v| v.norm_sqr()).sum();
                let kind = if filter > 1e6 * state || vel == 0.0 {
                    PoleKind::Filter
                } else if lambda.im < 0.0 {
                    PoleKind::Other
                } else if fl >= 0.5 {
                    if lambda.im > 0.0 {
                        PoleKind::Flexural
                    } else {
                        PoleKind::Other
                    }
                } else if di >= ax {
                    PoleKind::Dissipation
                } else {
                    PoleKind::Axial
                };
                Pole {
                    re: lambda.re,
                    im: lambda.im,
                    kind,
                    flexural_share: fl,
                }
            })
            .collect();
        out.sort_by(|a, b| a.freq_hz().total_cmp(&b.freq_hz()));
        out
    }

    /// Every closed-loop eigenvalue and right eigenvector (columns) of the law times
    /// `g`: from the open loop's eigenbasis ([`crate::eigenbasis`]), or the dense QR.
    fn eigenvectors(&self, g: f64) -> Result<(Vec<c64>, Mat<c64>)> {
        let sys =
            crate::feedback::loop_system(&self.realization, &self.rows, &self.feedback.scaled(g));
        if let Some(v) = self
            .basis
            .as_ref()
            .and_then(|b| b.closed_loop_vectors(&sys))
        {
            return Ok(v);
        }
        let (s, u) = crate::eigen::real_eigen(&sys.closed(), true)?;
        Ok((s, u.expect("eigenvectors were asked for")))
    }

    /// [`ClosedLoop::poles`] from the dense QR's eigenvectors, always (the reference
    /// the eigenbasis update is checked against).
    pub fn poles_dense(&self, g: f64) -> Result<Vec<Pole>> {
        let (s, u) = crate::eigen::real_eigen(&self.matrix(g), true)?;
        Ok(self.classify(&s, &u.expect("eigenvectors were asked for")))
    }

    /// The flexural closed-loop modes of the law times `g`, lowest first.
    pub fn modes(&self, g: f64) -> Result<Vec<ClosedLoopMode>> {
        Ok(self
            .poles(g)?
            .iter()
            .filter(|p| p.kind == PoleKind::Flexural)
            .map(|p| ClosedLoopMode {
                freq_hz: p.freq_hz(),
                loss_factor: p.loss_factor(),
            })
            .collect())
    }

    /// The frequency (Hz) below which the model is converged, by the estimate the
    /// frequency-domain warning uses ([`acld_core::resolution::basis_limit`]): with the
    /// elements, where a host bending wavelength spans
    /// [`acld_core::layout::min_elements_per_wavelength`] elements of the order in use
    /// (the 1e-4 / 0.002 dB target); with the assumed modes, the highest retained
    /// flexural (or constraining-layer axial) mode. Poles above it are the
    /// discretization's, not the beam's (the elements' mesh reaches about 1 MHz at 10
    /// elements of order 8): a stability verdict or margin that rests on them is not
    /// to be trusted.
    pub fn resolves_to_hz(&self) -> Result<f64> {
        Ok(acld_core::resolution::basis_limit(self.model.layout().scenario()).freq_hz)
    }

    /// The highest flexural pole of the open loop (Hz): the top of the mesh (or of the
    /// retained modes), not a bound of accuracy ([`ClosedLoop::resolves_to_hz`] is).
    pub fn highest_flexural_pole_hz(&self) -> Result<f64> {
        Ok(self
            .poles(0.0)?
            .iter()
            .filter(|p| p.kind == PoleKind::Flexural)
            .map(|p| p.freq_hz())
            .fold(0.0, f64::max))
    }

    /// The loop transfer function `L(j omega) = sum_k C_k(j omega) c^T T_k(j omega)`
    /// (the loop broken at the one sensor, all patches' amplifiers driven from it),
    /// from the frequency-domain solve of the realized (GHM) model, which equals the
    /// state space's transfer function. Only for a single sensor.
    pub fn loop_at(&self, omega: f64, ws: &mut Workspace) -> Result<c64> {
        if !self.feedback.single_sensor() {
            return Err(ControlError::Invalid {
                field: "feedback sensors".into(),
                value: "one sensor per patch".into(),
                allowed: "one sensor shared by every patch for the loop transfer function".into(),
            });
        }
        self.ghm_model.respond(omega, ws)?;
        let t = &ws.response().transfer;
        let c = &self.rows[0];
        let s = c64::new(0.0, omega);
        let mut l = c64::new(0.0, 0.0);
        for k in 0..self.feedback.loops.len() {
            let p: c64 = (0..c.len()).map(|i| t[(i, k)] * c[i]).sum();
            l += self.feedback.controller(k, s) * p;
        }
        Ok(l)
    }

    /// [`ClosedLoop::loop_at`], stepping `1e-7` (relative) past a frequency where the
    /// solve is singular: an undamped open-loop pole on the axis (the finite elements'
    /// highest flexural modes, which the core barely shears), around which the Nyquist
    /// contour is indented.
    fn loop_near(&self, omega: f64, ws: &mut Workspace) -> Result<c64> {
        match self.loop_at(omega, ws) {
            Err(ControlError::Core(acld_core::AcldError::SingularDynamicStiffness { .. })) => self
                .loop_at(omega * (1.0 + 1e-7), ws)
                .or_else(|_| self.loop_at(omega * (1.0 - 1e-7), ws)),
            r => r,
        }
    }

    /// `L(j omega)` on a grid that resolves its curve: log-spaced over the open-loop
    /// poles' range (from 1/100 of the lowest to 100 times the highest), dense at each
    /// oscillatory pole, then bisected wherever the angle or the log-magnitude of `L`
    /// changes by more than 0.2 between neighbours.
    pub fn loop_curve(&self) -> Result<Vec<(f64, c64)>> {
        let mut ws = self.ghm_model.workspace();
        let w = loop_grid(&self.open_loop);
        let mut pts: Vec<(f64, c64)> = w
            .iter()
            .map(|&x| Ok((x, self.loop_near(x, &mut ws)?)))
            .collect::<Result<_>>()?;
        // Bisection where the curve moves too fast.
        for _ in 0..30 {
            let mut next = Vec::with_capacity(pts.len() * 2);
            let mut added = 0;
            for i in 0..pts.len() {
                next.push(pts[i]);
                if i + 1 < pts.len() {
                    let (w0, l0) = pts[i];
                    let (w1, l1) = pts[i + 1];
                    let small = l0.norm() < 1e-4 && l1.norm() < 1e-4;
                    let ratio = l1 / l0;
                    let coarse = !small
                        && (ratio.arg().abs() > 0.2
                            || ratio.norm().ln().abs() > 0.2
                            || !ratio.re.is_finite());
                    if coarse && (w1 - w0) > 1e-12 * w1 {
                        let wm = 0.5 * (w0 + w1);
                        next.push((wm, self.loop_near(wm, &mut ws)?));
                        added += 1;
                    }
                }
            }
            pts = next;
            if added == 0 {
                break;
            }
        }
        Ok(pts)
    }

    /// Open-loop right-half-plane poles, by the rule of [`Stability`] (an undamped pole,
    /// around which the Nyquist contour is indented, is not one).
    pub fn open_loop_unstable(&self) -> usize {
        Stability::of(self.open_loop.iter().copied()).unstable
    }

    /// Margins and the Nyquist verdict (single sensor only).
    pub fn margins(&self) -> Result<Margins> {
        let mut curve = self.loop_curve()?;
        let p = self.open_loop_unstable();
        let mut ws = self.ghm_model.workspace();
        // Crossings of the negative real axis and of the unit circle, refined.
        let mut gains = Vec::new();
        let mut phases = Vec::new();
        let mut crossings = Vec::new();
        for pair in curve.windows(2) {
            let ((w0, l0), (w1, l1)) = (pair[0], pair[1]);
            if l0.im.signum() != l1.im.signum() && (l0.re < 0.0 || l1.re < 0.0) {
                let (w, l) = self.bisect(w0, w1, |l| l.im, &mut ws)?;
                if l.re < 0.0 {
                    gains.push((w, -1.0 / l.re));
                    crossings.push((w, l));
                }
            }
            if (l0.norm() - 1.0).signum() != (l1.norm() - 1.0).signum() {
                let (w, l) = self.bisect(w0, w1, |l| l.norm() - 1.0, &mut ws)?;
                let mut pm = 180.0 + l.arg().to_degrees();
                if pm > 180.0 {
                    pm -= 360.0;
                }
                phases.push((w, pm));
            }
        }
        // The crossings themselves on the curve, so that its chords cut the real axis
        // where the loop does and the verdict just beyond each is decided right.
        curve.extend(crossings);
        curve.sort_by(|a, b| a.0.total_cmp(&b.0));
        close_at_infinity(&mut curve, c64::new(0.0, 0.0));
        let band_to_hz = self.resolves_to_hz()?;
        let (z1, z_resolved, gain_margin_db, phase_margin_deg, unresolved) =
            split_margins(&curve, &gains, &phases, p, 2.0 * PI * band_to_hz);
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

    /// The stability verdict of the law times `g` over the band the model resolves,
    /// the poles above it apart ([`BandStability`]).
    pub fn band_stability(&self, g: f64) -> Result<BandStability> {
        Ok(Stability::split(
            self.eigenvalues(g)?,
            self.resolves_to_hz()?,
        ))
    }

    fn bisect(
        &self,
        mut w0: f64,
        mut w1: f64,
        f: impl Fn(c64) -> f64,
        ws: &mut Workspace,
    ) -> Result<(f64, c64)> {
        let mut f0 = f(self.loop_near(w0, ws)?);
        let mut mid = (w0, c64::new(0.0, 0.0));
        for _ in 0..60 {
            let wm = 0.5 * (w0 + w1);
            let lm = self.loop_near(wm, ws)?;
            mid = (wm, lm);
            let fm = f(lm);
            if fm.signum() == f0.signum() {
                w0 = wm;
                f0 = fm;
            } else {
                w1 = wm;
            }
            if (w1 - w0) < 1e-13 * w1 {
                break;
            }
        }
        Ok(mid)
    }

    /// The closed-loop response at `omega` with the scenario's own modulus: `q` and
    /// the voltages, from `q = Ex + Fc V`, `V_k = -C_k(j omega) c_k^T q`.
    pub fn frequency_response(
        &self,
        omega: f64,
        ws: &mut Workspace,
    ) -> Result<(Vec<c64>, Vec<c64>)> {
        closed_loop_response(&self.model, &self.rows, &self.feedback, omega, ws)
    }
}

/// `q` and `V` of the closed loop at `omega` for any modulus:
/// `(I + diag(C) S Fc) y = S Ex` for the sensor outputs `y = S q`, `V = -diag(C) y`.
pub fn closed_loop_response(
    model: &Model,
    rows: &[Vec<f64>],
    fb: &Feedback,
    omega: f64,
    ws: &mut Workspace,
) -> Result<(Vec<c64>, Vec<c64>)> {
    model.respond(omega, ws)?;
    let t = &ws.response().transfer;
    let np = fb.loops.len();
    let n = model.n_dof();
    let s = c64::new(0.0, omega);
    let kappa: Vec<c64> = (0..np).map(|k| fb.controller(k, s)).collect();
    let st = |k: usize, j: usize| -> c64 { (0..n).map(|i| t[(i, j)] * rows[k][i]).sum() };
    let m = Mat::from_fn(np, np, |k, j| {
        let d = if k == j {
            c64::new(1.0, 0.0)
        } else {
            c64::new(0.0, 0.0)
        };
        d + kappa[k] * st(k, j)
    });
    let rhs = Mat::from_fn(np, 1, |k, _| st(k, np));
    use faer::linalg::solvers::Solve;
    let y = m.partial_piv_lu().solve(&rhs);
    let v: Vec<c64> = (0..np).map(|k| -kappa[k] * y[(k, 0)]).collect();
    if v.iter().any(|x| !x.re.is_finite() || !x.im.is_finite()) {
        return Err(ControlError::Numerical {
            what: format!(
                "closed-loop response at {} Hz: the loop's return difference is singular",
                omega / (2.0 * PI)
            ),
        });
    }
    let q = ws.response().amplitudes(&v);
    Ok((q, v))
}

/// The Nyquist verdict at gain 1 of a loop `curve` (its crossings of the negative
/// real axis on it), and the margins from the crossings: of the factors `gains` at
/// which `L` meets -1, the one nearest 1 (in dB) beyond which the verdict changes;
/// of the phase margins `phases`, the one nearest 0.
pub(crate) fn verdict(
    curve: &[(f64, c64)],
    gains: Vec<f64>,
    phases: &[f64],
    open_loop_unstable: usize,
) -> (i64, Option<f64>, Option<f64>) {
    verdict_by(
        |g: f64| nyquist_count(curve, g, open_loop_unstable),
        gains,
        phases,
    )
}

/// [`verdict`] with the Nyquist count at a gain factor given (`z_at`): one loop's or
/// several loops' ([`crate::loci`]).
pub(crate) fn verdict_by(
    z_at: impl Fn(f64) -> i64,
    mut gains: Vec<f64>,
    phases: &[f64],
) -> (i64, Option<f64>, Option<f64>) {
    let z1 = z_at(1.0);
    gains.sort_by(|a, b| a.ln().abs().total_cmp(&b.ln().abs()));
    let gain_margin_db = gains
        .iter()
        .find(|&&g| {
            let beyond = if g > 1.0 { g * 1.001 } else { g / 1.001 };
            z_at(beyond) != z1
        })
        .map(|g| 20.0 * g.log10());
    let phase_margin_deg = phases
        .iter()
        .cloned()
        .min_by(|a, b| a.abs().total_cmp(&b.abs()));
    (z1, gain_margin_db, phase_margin_deg)
}

/// The starting grid of a loop curve (rad/s): log-spaced at 40 a decade from 1/100 of
/// the lowest open-loop pole's magnitude to 100 times the highest (within 1e-5 Hz and
/// 10 MHz), plus 41 points across each oscillatory pole's half-power width.
pub(crate) fn loop_grid(open: &[c64]) -> Vec<f64> {
    let mags: Vec<f64> = open.iter().map(|l| l.norm()).filter(|&m| m > 0.0).collect();
    let lo = (mags.iter().cloned().fold(f64::INFINITY, f64::min) / 100.0).max(2.0 * PI * 1e-5);
    let hi = (mags.iter().cloned().fold(0.0, f64::max) * 100.0).min(2.0 * PI * 0.999e7);
    let decades = (hi / lo).log10();
    let nlog = (decades * 40.0).ceil() as usize + 1;
    let mut w: Vec<f64> = (0..nlog)
        .map(|i| lo * 10f64.powf(decades * i as f64 / (nlog - 1) as f64))
        .collect();
    for p in open {
        if p.im > 0.0 {
            let sigma = (-p.re).max(1e-12 * p.im);
            for t in -20..=20 {
                let x = p.im + sigma * t as f64 * 0.5;
                if x > lo && x < hi {
                    w.push(x);
                }
            }
        }
    }
    w.sort_by(f64::total_cmp);
    w.dedup();
    w
}

/// Closes a loop curve with `L = 0` beyond its last frequency: the grid ends at 10 MHz
/// (a few times the elements' highest mesh mode), where a rate loop still has `|L|` of
/// order 1 (`L ~ 1/omega` with no pole above); the straight closing chord to `L = 0`
/// is the tail's own winding, as no pole lies beyond the grid.
pub(crate) fn close_at_infinity<T: Clone>(curve: &mut Vec<(f64, T)>, zero: T) {
    if let Some(&(w, _)) = curve.last() {
        curve.push((10.0 * w, zero));
    }
}

/// Right-half-plane zeros of `1 + g L` by the winding of `1 + g L(j omega)` over
/// `omega > 0` (conjugate symmetry doubles it; `L -> 0` at infinity closes the contour):
/// `Z = P - Delta arg / pi`.
pub fn nyquist_count(curve: &[(f64, c64)], g: f64, open_loop_unstable: usize) -> i64 {
    let mut total = 0.0;
    for pair in curve.windows(2) {
        let a = c64::new(1.0, 0.0) + pair[0].1 * g;
        let b = c64::new(1.0, 0.0) + pair[1].1 * g;
        total += (b / a).arg();
    }
    open_loop_unstable as i64 - (total / PI).round() as i64
}

fn eigenvalues(a: &Mat<f64>) -> Result<Vec<c64>> {
    Ok(crate::eigen::real_eigen(a, false)?.0)
}

/// The root locus: the classified poles at each gain factor.
pub fn root_locus(cl: &ClosedLoop, gains: &[f64]) -> Result<Vec<(f64, Vec<Pole>)>> {
    gains.iter().map(|&g| Ok((g, cl.poles(g)?))).collect()
}
