//! How accurate an answer is: the assumed-mode result at one frequency against
//! an independent second solve of the same energies by finite elements
//! (`acld_core::fe`), whose own error is estimated from two meshes (h and h/2;
//! the elements converge as h^4, so the finer mesh's error is about 1/16 of
//! their difference).

use acld_core::fe::{FiniteElements, MAX_ELEMENTS};
use acld_core::layout::Method;
use acld_core::{c64, Layout, VoltageSolver};
use serde::Serialize;
use std::f64::consts::PI;

/// The target of issue 15: loss factors and voltages within 1e-4 relative.
pub const TARGET_RELATIVE: f64 = 1e-4;

/// The discretization an answer was computed with.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Discretization {
    /// `"assumed-modes"` or `"finite-elements"`.
    pub method: &'static str,
    /// `N5`.
    pub flexural: usize,
    /// `N3` per patch.
    pub longitudinal: usize,
    /// Elements per beam length (`"finite-elements"` only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub elements: Option<usize>,
    /// Element order, the degree of `w` (`"finite-elements"` only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub order: Option<usize>,
}

/// Estimated errors of one point's answer.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ErrorEstimate {
    /// How the estimate is made.
    pub method: &'static str,
    /// Elements of the finer reference mesh (the coarser has half).
    pub reference_elements: usize,
    /// `|eta - eta_ref| / eta_ref`, passive.
    pub passive_loss_factor: f64,
    /// The same for the maximum loss factor (under the layout's voltage limits on
    /// both: the eigen maximizer without limits, the default limited backend with).
    pub max_loss_factor: f64,
    /// `|V - V_ref| / |V_ref|` of the voltages at the maximum (complex, all patches).
    pub max_voltages: f64,
    /// `|KE - KE_ref|` of the passive host kinetic energy (dB).
    pub passive_kinetic_energy_db: f64,
    /// The reference's own estimated relative error (largest over the three
    /// relative measures, 1/16 of the two meshes' difference).
    pub reference_error: f64,
    /// Whether the loss factors and voltages meet [`TARGET_RELATIVE`].
    pub meets_target: bool,
}

struct Reference {
    passive: f64,
    max: f64,
    v_max: Vec<c64>,
    ke: f64,
}

fn reference(layout: &Layout, elements: usize, freq_hz: f64) -> Result<Reference, String> {
    let m = FiniteElements::new(layout, elements).map_err(|e| e.to_string())?;
    let w = 2.0 * PI * freq_hz;
    let mut ws = m.workspace();
    m.respond(w, &mut ws).map_err(|e| e.to_string())?;
    m.pencil_into(w, &mut ws);
    let p = ws.problem().clone();
    let zero = vec![c64::new(0.0, 0.0); m.n_patches()];
    // The answer's maximum is under the layout's limits: so is the reference's
    // (against the unlimited maximum a binding limit would read as an error).
    let limits = layout.max_voltages();
    let solver: Box<dyn acld_core::control::VoltageSolver> = match limits {
        None => Box::new(acld_direct::EigenMaximizer::new()),
        Some(_) => {
            crate::solvers::by_name(crate::solvers::default_for(true).map_err(|e| e.to_string())?)
                .map_err(|e| e.to_string())?
        }
    };
    let sol = solver
        .solve(
            &p,
            &acld_core::SolveOptions::with_limits(limits),
            &mut acld_core::control::SolverWorkspace::new(),
        )
        .map_err(|e| e.to_string())?;
    let q = m.amplitudes(&ws, &zero);
    Ok(Reference {
        passive: p.loss_factor(&zero),
        max: sol.loss_factor,
        v_max: sol.voltages,
        ke: m.kinetic_energy(w, &q),
    })
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(f64::MIN_POSITIVE)
}

fn rel_v(a: &[c64], b: &[c64]) -> f64 {
    let d: f64 = a.iter().zip(b).map(|(x, y)| (x - y).norm_sqr()).sum();
    let n: f64 = b.iter().map(|y| y.norm_sqr()).sum();
    (d / n.max(f64::MIN_POSITIVE)).sqrt()
}

/// Elements of the reference mesh at `freq_hz`: 80 to 1 kHz, then growing as
/// `sqrt(f)` (the flexural wavenumber), so that the elements per wavelength stay
/// (at most [`MAX_ELEMENTS`]).
pub fn reference_elements(freq_hz: f64) -> usize {
    ((80.0 * (freq_hz / 1000.0).sqrt().max(1.0)).ceil() as usize).min(MAX_ELEMENTS)
}

/// The error estimate of an answer (assumed modes, or elements against a mesh at
/// least twice as fine) (`passive`, `max` loss factors,
/// `v_max` voltages, passive KE in dB) at `freq_hz`.
pub fn estimate(
    layout: &Layout,
    freq_hz: f64,
    passive: f64,
    max: f64,
    v_max: &[c64],
    passive_ke_db: f64,
) -> Result<ErrorEstimate, String> {
    let d = layout.scenario().discretization;
    let mut n = reference_elements(freq_hz);
    if d.method == Method::Elements {
        // A reference finer than the answer's own mesh.
        n = n.max(2 * d.elements).min(MAX_ELEMENTS);
    }
    let fine = reference(layout, n, freq_hz)?;
    let coarse = reference(layout, n.div_ceil(2), freq_hz)?;
    let reference_error = [
        rel(coarse.passive, fine.passive),
        rel(coarse.max, fine.max),
        rel_v(&coarse.v_max, &fine.v_max),
    ]
    .into_iter()
    .fold(0.0, f64::max)
        / 16.0;
    let e = ErrorEstimate {
        method: "second solve by finite elements of the answer's order (w of degree p, axial fields p - 1; p = 3: Hermite cubic w, quadratic u_c); its own error from h and h/2",
        reference_elements: n,
        passive_loss_factor: rel(passive, fine.passive),
        max_loss_factor: rel(max, fine.max),
        max_voltages: rel_v(v_max, &fine.v_max),
        passive_kinetic_energy_db: (passive_ke_db - acld_core::acoustics::energy_db(fine.ke)).abs(),
        reference_error,
        meets_target: false,
    };
    Ok(ErrorEstimate {
        meets_target: e
            .passive_loss_factor
            .max(e.max_loss_factor)
            .max(e.max_voltages)
            <= TARGET_RELATIVE,
        ..e
    })
}

/// Per-doubling error ratio of the cubic finite elements: `h^4` (measured 15-17 on
/// the paper's beams, `acld-core/examples/fe_convergence.rs`).
pub const ELEMENTS_RATIO: f64 = 16.0;

/// Per-doubling error ratio of elements of `order` p (the degree of `w`): the
/// energy-norm error is `h^(p-1)`, the loss factors' and voltages' (energy
/// quotients) its square, `2^(2(p-1))`; [`ELEMENTS_RATIO`] at p = 3. The per-point
/// estimate uses it at p = 3 only (see [`Coarse::new`]).
pub fn elements_ratio(order: usize) -> f64 {
    2f64.powi(2 * (order.max(3) as i32 - 1))
}

/// The ratio taken for the estimate from one order lower on the same mesh: the
/// answer's error at most 1/1.25 of the lower order's, so the estimate is 4 times
/// the difference (measured: the difference alone is 0.6 to 90 times the true
/// error of the default from 4 to 11 kHz on the paper's beams and layouts like
/// them, the low end on the voltages; `cargo run --release --example
/// audit_defaults`).
pub const ORDER_RATIO: f64 = 1.25;

/// Per-doubling error ratio of the assumed modes (both counts doubled): measured
/// 4-11 on the paper's beams from 12/12 to 48/48 (6-7 on the max loss factor); the
/// low end is taken, so that the estimate errs on the safe side.
pub const MODES_RATIO: f64 = 4.0;

/// The same layout on the assumed modes (its `[modes]` counts) where it is on the
/// elements: the GHM time-domain state space of `acld-control` is built on the
/// assumed modes. The one place of that fallback (the CLI's state-space commands
/// and the report's control section use it).
pub fn on_assumed_modes(layout: &Layout) -> Result<Layout, acld_core::AcldError> {
    if layout.scenario().discretization.method == Method::Modes {
        return Ok(layout.clone());
    }
    let mut s = layout.scenario().clone();
    s.discretization.method = Method::Modes;
    Layout::new(s)
}

/// The layout as a point at `freq_hz` is computed: where the element count
/// follows the frequency, fixed at [`acld_core::resolution::elements_at`]; else
/// the layout itself.
pub fn at_frequency(layout: &Layout, freq_hz: f64) -> Result<Layout, acld_core::AcldError> {
    let s = layout.scenario();
    if !s.discretization.follows_frequency() {
        return Ok(layout.clone());
    }
    let mut s = s.clone();
    s.discretization.elements = acld_core::resolution::elements_at(&s, freq_hz);
    s.discretization.follow_frequency = false;
    Layout::new(s)
}

/// The discretization of `layout`, as written to JSON.
pub fn discretization_of(layout: &Layout) -> Discretization {
    let s = layout.scenario();
    Discretization {
        method: match s.discretization.method {
            Method::Modes => "assumed-modes",
            Method::Elements => "finite-elements",
        },
        flexural: s.modes.flexural,
        longitudinal: s.modes.longitudinal,
        elements: (s.discretization.method == Method::Elements)
            .then_some(s.discretization.elements),
        order: (s.discretization.method == Method::Elements).then_some(s.discretization.order),
    }
}

/// The discretization in one CSV cell: `modes 12/12` or `elements 40`.
pub fn label(layout: &Layout) -> String {
    let s = layout.scenario();
    match s.discretization.method {
        Method::Modes => format!("modes {}/{}", s.modes.flexural, s.modes.longitudinal),
        Method::Elements => format!("elements {}", s.discretization.elements),
    }
}

/// The same layout with the sizes halved (at least 1): the coarse half of the
/// estimate.
pub fn halved(layout: &Layout) -> Result<Layout, acld_core::AcldError> {
    let mut s = layout.scenario().clone();
    match s.discretization.method {
        Method::Modes => {
            s.modes.flexural = s.modes.flexural.div_ceil(2);
            s.modes.longitudinal = s.modes.longitudinal.div_ceil(2);
        }
        Method::Elements => s.discretization.elements = s.discretization.elements.div_ceil(2),
    }
    Layout::new(s)
}

/// The estimated relative discretization error of one point's answer.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PointEstimate {
    /// The discretization, as in the CSV cell (`modes 12/12`, `elements 40`).
    pub discretization: String,
    /// How: `richardson`: `|a(N) - a(N/2)| / (r - 1)` relative to `|a(N)|`, with
    /// `r` the per-doubling ratio of the method (modes, cubic elements);
    /// `order-lower`: `|a(p) - a(p-1)| / (r - 1)` on the same mesh (elements of
    /// order above 3).
    pub method: &'static str,
    /// `r`: [`ORDER_RATIO`] (elements of order above 3, against one order
    /// lower), [`elements_ratio`] (cubic elements, against half the elements) or
    /// [`MODES_RATIO`].
    pub ratio: f64,
    /// Of the passive loss factor.
    pub passive_loss_factor: f64,
    /// Of the max loss factor (absent when `max` has no answer).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_loss_factor: Option<f64>,
    /// Of the voltages at the maximum, `|V - V'| / |V|` over all patches.
    /// `order-lower`: the three estimates are one number, the largest of the
    /// three (see [`Coarse::estimate`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_voltages: Option<f64>,
}

impl PointEstimate {
    /// The largest of the relative errors estimated.
    pub fn worst(&self) -> f64 {
        self.passive_loss_factor
            .max(self.max_loss_factor.unwrap_or(0.0))
            .max(self.max_voltages.unwrap_or(0.0))
    }
}

/// The coarse model of the per-point estimate: half the modes, one element order
/// lower, or half the cubic elements ([`Coarse::new`]), solved at the same
/// frequency with the same backend.
pub struct Coarse {
    /// The coarse model.
    pub model: acld_core::Model,
    label: String,
    ratio: f64,
    /// No coarser model differs from the answer's: no estimate.
    none: bool,
}

impl Coarse {
    /// The coarse model of `layout`: half the modes; for elements of order p > 3
    /// the same mesh at order p - 1 (ratio [`ORDER_RATIO`]); for cubic elements
    /// half the elements (ratio [`ELEMENTS_RATIO`]), and no estimate where halving
    /// leaves the mesh as it is (segments between patch ends already single
    /// elements: [`Coarse::estimate`] says `None`).
    ///
    /// Why not half the elements at order 8 with the asymptotic `2^14`: 5 elements
    /// are pre-asymptotic above a few kHz (measured ratio from 5 to 10 elements
    /// down to 250 at 7.4 kHz, so the estimate was up to 50 times below the true
    /// error), and a segment that is one element in both meshes (a 1 cm patch)
    /// changes in neither, so its error was invisible; one order lower changes
    /// every element (`cargo run --release --example audit_defaults`).
    pub fn new(layout: &Layout) -> Result<Coarse, crate::Error> {
        let s = layout.scenario();
        let (coarse, ratio, none) = match s.discretization.method {
            Method::Modes => (halved(layout)?, MODES_RATIO, false),
            Method::Elements if s.discretization.order > 3 => {
                let mut c = s.clone();
                c.discretization.order -= 1;
                (Layout::new(c)?, ORDER_RATIO, false)
            }
            Method::Elements => {
                let coarse = halved(layout)?;
                let same =
                    acld_core::fe::mesh_nodes(&coarse, coarse.scenario().discretization.elements)
                        == acld_core::fe::mesh_nodes(layout, s.discretization.elements);
                (coarse, elements_ratio(s.discretization.order), same)
            }
        };
        Ok(Coarse {
            model: acld_core::Model::new(&coarse)?,
            label: label(layout),
            ratio,
            none,
        })
    }

    /// The estimate of the answer `passive` and `max` at `omega`; `None` when the
    /// coarse solve has no answer (then no estimate is claimed).
    pub fn estimate(
        &self,
        omega: f64,
        ws: &mut acld_core::Workspace,
        max_solver: &dyn VoltageSolver,
        passive: &crate::evaluate::StrategyResult,
        max: Option<&crate::evaluate::StrategyResult>,
    ) -> Option<PointEstimate> {
        if self.none {
            return None;
        }
        self.model.respond(omega, ws).ok()?;
        let zero = [c64::new(0.0, 0.0); acld_core::layout::MAX_PATCHES];
        let np = self.model.n_patches();
        let scale = 1.0 / (self.ratio - 1.0);
        let passive_c = ws.problem().loss_factor(&zero[..np]);
        let (mut max_lf, mut max_v) = (None, None);
        if let Some(m) = max {
            if let Ok(sol) = ws.solve(max_solver) {
                let v: Vec<c64> = m.voltages.iter().map(|v| c64::new(v.re, v.im)).collect();
                max_lf = Some(rel(sol.loss_factor, m.loss_factor) * scale);
                max_v = Some(rel_v(&sol.voltages, &v) * scale);
            }
        }
        let mut passive_lf = rel(passive_c, passive.loss_factor) * scale;
        if self.ratio == ORDER_RATIO {
            // One order lower on the same mesh, each difference can vanish where
            // the lower order's error crosses the answer's as the frequency moves
            // (the max loss factor's on paper-clamped, patch 0.05-0.25, 9.10-9.26
            // kHz, both kinematics, down to 0.012 of the true error, a steady
            // 1.3e-7 there from the two patch elements, whose order 8 is not yet
            // better than order 7; the voltages' at 9.11 kHz, both the maximum's
            // at 8.45 kHz on paper-ss). The three never vanished together: each
            // estimate is the largest (`tests/estimate_honesty.rs`,
            // `examples/estimate_crossings.rs`).
            let worst = [max_lf, max_v]
                .into_iter()
                .flatten()
                .fold(passive_lf, f64::max);
            passive_lf = worst;
            max_lf = max_lf.map(|_| worst);
            max_v = max_v.map(|_| worst);
        }
        let e = PointEstimate {
            discretization: self.label.clone(),
            method: if self.ratio == ORDER_RATIO {
                "order-lower"
            } else {
                "richardson"
            },
            ratio: self.ratio,
            passive_loss_factor: passive_lf,
            max_loss_factor: max_lf,
            max_voltages: max_v,
        };
        let finite = e.worst().is_finite();
        finite.then_some(e)
    }
}

/// The sizes `--accuracy` tries, smallest first: mode counts (both) or elements
/// (up to [`MAX_ELEMENTS`]).
pub fn ladder(method: Method) -> &'static [usize] {
    match method {
        Method::Modes => &[12, 16, 24, 32, 48, 64, 96, 128],
        Method::Elements => &[10, 15, 20, 30, 40, 60, 80, 120, 160, 240, 320, 480],
    }
}

/// What [`pick_sizes`] chose.
#[derive(Clone, Debug)]
pub struct Sizing {
    /// The layout with the sizes chosen.
    pub layout: Layout,
    /// The largest estimated relative error over the check frequencies
    /// ([`worst_estimate`]).
    pub worst: f64,
    /// Where it is (Hz).
    pub worst_hz: f64,
    /// Whether it meets the tolerance (else the largest size of the ladder).
    pub meets: bool,
}

/// The check frequencies of a band without a grid of its own (the commands
/// that take a scenario's `[sweep]` range, or one frequency): 65 log-spaced from
/// `from_hz` to `to_hz`, both ends included. A sweep passes its grid instead.
pub fn check_frequencies(from_hz: f64, to_hz: f64) -> Vec<f64> {
    const N: usize = 65;
    if to_hz <= from_hz {
        return vec![from_hz];
    }
    (0..N)
        .map(|i| from_hz * (to_hz / from_hz).powf(i as f64 / (N - 1) as f64))
        .collect()
}

/// The per-point estimate of [`Coarse`] (eigen maximizer without limits) of
/// `layout` at each of `freqs`: the largest below `tol` and where, and the points
/// above it, to be checked ([`check_flagged`]).
fn screen(
    layout: &Layout,
    freqs: &[f64],
    tol: f64,
) -> Result<(f64, f64, Vec<Flagged>), crate::Error> {
    let model = acld_core::Model::new(layout)?;
    let coarse = Coarse::new(layout)?;
    let (mut ws, mut cws) = (model.workspace(), coarse.model.workspace());
    // Both solves without the layout's limits.
    *cws.options_mut() = acld_core::SolveOptions::unlimited();
    let eigen = acld_direct::EigenMaximizer::new();
    let unlimited = acld_core::SolveOptions::unlimited();
    let zero = [c64::new(0.0, 0.0); acld_core::layout::MAX_PATCHES];
    let np = model.n_patches();
    let (mut worst, mut at) = (0.0f64, freqs.first().copied().unwrap_or(0.0));
    let mut flagged = Vec::new();
    for &f in freqs {
        let w = 2.0 * PI * f;
        // A frequency the model cannot solve says nothing about the sizes.
        if model.respond(w, &mut ws).is_err() {
            continue;
        }
        let passive = ws.problem().loss_factor(&zero[..np]);
        let max = ws.solve_with(&eigen, &unlimited).ok();
        let measured = |lf: f64, v: &[c64]| crate::evaluate::StrategyResult {
            voltages: v
                .iter()
                .map(|z| crate::evaluate::VoltageOut {
                    re: z.re,
                    im: z.im,
                    abs: z.norm(),
                })
                .collect(),
            electric_field_v_per_m: Vec::new(),
            loss_factor: lf,
            kinetic_energy_db: 0.0,
            sound_power_db: None,
            second_variation_re: None,
            solver: None,
            status: None,
            iterations: None,
            certificate_gap: None,
            note: None,
        };
        let p = measured(passive, &zero[..np]);
        let m = max.as_ref().map(|s| measured(s.loss_factor, &s.voltages));
        if let Some(e) = coarse.estimate(w, &mut cws, &eigen, &p, m.as_ref()) {
            match &max {
                Some(sol) if e.worst() > tol => flagged.push(Flagged {
                    freq_hz: f,
                    per_point: e.worst(),
                    passive,
                    max: sol.loss_factor,
                    v_max: sol.voltages.clone(),
                    // Not part of the verdict (loss factors and voltages).
                    passive_ke_db: 0.0,
                }),
                _ if e.worst() > worst => {
                    worst = e.worst();
                    at = f;
                }
                _ => {}
            }
        }
    }
    Ok((worst, at, flagged))
}

/// The largest estimated relative error of `layout` over `freqs`, and where, by
/// the rule of the warnings ([`miss_warning`], [`check_flagged`]): the per-point
/// estimate of [`Coarse`], and where it is above `tol` the second solve of
/// [`estimate`]. The flag says whether it meets `tol` (no point misses, none
/// left unchecked).
pub fn worst_estimate(
    layout: &Layout,
    freqs: &[f64],
    tol: f64,
) -> Result<(f64, f64, bool), crate::Error> {
    let (mut worst, mut at, flagged) = screen(layout, freqs, tol)?;
    let v = check_flagged(layout, flagged, tol);
    if let Some((f, _, e)) = &v.miss {
        return Ok((e.worst(), *f, false));
    }
    if let Some((f, w)) = v.unchecked {
        return Ok((w, f, false));
    }
    if let Some((f, w)) = v.worst_checked.filter(|(_, w)| *w > worst) {
        (worst, at) = (w, f);
    }
    Ok((worst, at, true))
}

/// The smallest sizes of [`ladder`] (for the layout's method) whose estimated
/// relative error of the loss factors and voltages is at most `tol` at every one
/// of `freqs` (the grid the answer serves: a sweep's own, else
/// [`check_frequencies`]), by the rule of the warnings ([`worst_estimate`]); the
/// largest size if none is.
pub fn pick_sizes(layout: &Layout, tol: f64, freqs: &[f64]) -> Result<Sizing, crate::Error> {
    let method = layout.scenario().discretization.method;
    let mut last = None;
    for &n in ladder(method) {
        let mut s = layout.scenario().clone();
        match method {
            Method::Modes => {
                s.modes.flexural = n;
                s.modes.longitudinal = n;
            }
            Method::Elements => {
                // Exactly the count checked, at every frequency.
                s.discretization.elements = n;
                s.discretization.follow_frequency = false;
            }
        }
        let candidate = Layout::new(s)?;
        let (worst, worst_hz, meets) = worst_estimate(&candidate, freqs, tol)?;
        let sizing = Sizing {
            layout: candidate,
            worst,
            worst_hz,
            meets,
        };
        if meets {
            return Ok(sizing);
        }
        last = Some(sizing);
    }
    Ok(last.expect("a non-empty ladder"))
}

impl ErrorEstimate {
    /// The largest of the three relative errors (loss factors, voltages).
    pub fn worst(&self) -> f64 {
        self.passive_loss_factor
            .max(self.max_loss_factor)
            .max(self.max_voltages)
    }
}

/// The mesh a point was computed on, for a warning: `2 elements of order 8` or
/// `assumed modes 12/12` (`layout` as at the point: [`at_frequency`]).
pub fn mesh_of(layout: &Layout) -> String {
    let s = layout.scenario();
    match s.discretization.method {
        Method::Modes => format!(
            "assumed modes {}/{}",
            s.modes.flexural, s.modes.longitudinal
        ),
        Method::Elements => format!(
            "{} elements of order {}",
            s.discretization.elements, s.discretization.order
        ),
    }
}

/// The one warning `eval` and `sweep` give where an answer misses `tol`: the
/// rule is the second solve of [`estimate`] (a finer mesh of the answer's order),
/// whose worst relative error exceeds `tol`. `layout` as at the point
/// ([`at_frequency`]); `hint` says what fixes it.
pub fn miss_warning(
    layout: &Layout,
    freq_hz: f64,
    e: &ErrorEstimate,
    tol: f64,
    hint: &str,
) -> String {
    format!(
        "warning: at {} Hz the {} miss the {tol:e} target: estimated relative error {:.1e} (passive loss factor), {:.1e} (max loss factor), {:.1e} (voltages), against {} elements; {hint}",
        crate::sweep::fmt_num((freq_hz * 10.0).round() / 10.0),
        mesh_of(layout),
        e.passive_loss_factor,
        e.max_loss_factor,
        e.max_voltages,
        e.reference_elements,
    )
}

/// What fixes a miss of `layout`'s discretization (`accuracy`: the sizes were
/// picked by `--accuracy`).
pub fn raise_hint(layout: &Layout, accuracy: bool) -> String {
    match (accuracy, layout.scenario().discretization.method) {
        (true, _) => "tighten --accuracy or use the other --discretization".to_string(),
        (false, Method::Modes) => format!(
            "raise --modes-flexural / --modes-longitudinal (up to {}), use --discretization elements or --accuracy",
            acld_core::layout::MAX_MODES
        ),
        (false, Method::Elements) => {
            format!("raise --elements (up to {MAX_ELEMENTS}) or use --accuracy")
        }
    }
}

/// One sweep point whose per-point estimate ([`Coarse`]) exceeds the tolerance,
/// with the answer [`estimate`] checks.
#[derive(Clone, Debug)]
pub struct Flagged {
    /// Frequency (Hz).
    pub freq_hz: f64,
    /// The per-point estimate ([`PointEstimate::worst`]).
    pub per_point: f64,
    /// Passive loss factor.
    pub passive: f64,
    /// Max loss factor.
    pub max: f64,
    /// Voltages at the maximum.
    pub v_max: Vec<c64>,
    /// Passive host kinetic energy (dB).
    pub passive_ke_db: f64,
}

impl Flagged {
    /// The point of `row` when its per-point estimate exceeds `tol` (and it has
    /// a maximum to check).
    pub fn of(row: &crate::sweep::Row, tol: f64) -> Option<Flagged> {
        let p = row.point()?;
        let e = p.estimate.as_ref()?;
        if e.worst() <= tol {
            return None;
        }
        let max = p.max()?;
        let passive = p.strategies.passive();
        Some(Flagged {
            freq_hz: row.freq_hz,
            per_point: e.worst(),
            passive: passive.loss_factor,
            max: max.loss_factor,
            v_max: max.voltages.iter().map(|v| c64::new(v.re, v.im)).collect(),
            passive_ke_db: passive.kinetic_energy_db,
        })
    }
}

/// One flagged point's second solve: the layout as at the point and its
/// estimate (`None`: the solve failed).
type Checked = Option<(Layout, ErrorEstimate)>;

/// What the second solve found at the flagged points of a sweep.
#[derive(Clone, Debug)]
pub struct SweepVerdict {
    /// Points the per-point estimate flagged.
    pub flagged: usize,
    /// Of them, checked by the second solve.
    pub checked: usize,
    /// The worst confirmed miss: its frequency, the layout as at that point and
    /// the estimate.
    pub miss: Option<(f64, Layout, ErrorEstimate)>,
    /// A flagged point the second solve could not check (its per-point estimate
    /// stands): the worst such, frequency and estimate.
    pub unchecked: Option<(f64, f64)>,
    /// The largest second-solve estimate of the points checked and found within
    /// the tolerance: frequency and estimate.
    pub worst_checked: Option<(f64, f64)>,
}

/// The sweep's side of the rule of [`miss_warning`]. The per-point estimate is
/// an upper bound (`tests/estimate_honesty.rs`), often a loose one: one order
/// lower on a mesh that resolves the wavelength well is hundreds of times less
/// accurate, not the [`ORDER_RATIO`] taken (paper-clamped, 2 elements at 273.5
/// Hz: the voltages' error is 1.3e-4 at order 7 and 9.8e-8 at order 8, so the
/// estimate 5.1e-4 was 5000 times the truth). So it only screens: each flagged
/// point is checked by [`estimate`], worst per-point first, in blocks, stopping
/// after the first block that confirms a miss (every point is checked when none
/// does). `layout` is the sweep's (its count may follow the frequency).
pub fn check_flagged(layout: &Layout, mut flagged: Vec<Flagged>, tol: f64) -> SweepVerdict {
    use rayon::prelude::*;
    const BLOCK: usize = 16;
    flagged.sort_by(|a, b| b.per_point.total_cmp(&a.per_point));
    let mut v = SweepVerdict {
        flagged: flagged.len(),
        checked: 0,
        miss: None,
        unchecked: None,
        worst_checked: None,
    };
    for block in flagged.chunks(BLOCK) {
        let found: Vec<(f64, f64, Checked)> = block
            .par_iter()
            .map(|p| {
                let checked = at_frequency(layout, p.freq_hz).ok().and_then(|l| {
                    estimate(&l, p.freq_hz, p.passive, p.max, &p.v_max, p.passive_ke_db)
                        .ok()
                        .map(|e| (l, e))
                });
                (p.freq_hz, p.per_point, checked)
            })
            .collect();
        v.checked += found.len();
        for (f, per_point, c) in found {
            match c {
                Some((l, e)) if e.worst() > tol => {
                    if v.miss
                        .as_ref()
                        .is_none_or(|(_, _, m)| e.worst() > m.worst())
                    {
                        v.miss = Some((f, l, e));
                    }
                }
                Some((_, e)) => {
                    if v.worst_checked.is_none_or(|(_, w)| e.worst() > w) {
                        v.worst_checked = Some((f, e.worst()));
                    }
                }
                None => {
                    if v.unchecked.is_none_or(|(_, w)| per_point > w) {
                        v.unchecked = Some((f, per_point));
                    }
                }
            }
        }
        if v.miss.is_some() {
            break;
        }
    }
    v
}

/// Where a `modes` listing misses the target: the natural frequencies against
/// the same on a finer mesh of the same order ([`check_modes`]).
#[derive(Clone, Debug, PartialEq)]
pub struct ModesMiss {
    /// The first mode (from 1) whose relative error is above the target.
    pub first: usize,
    /// Its frequency (Hz).
    pub first_hz: f64,
    /// How many of the modes listed are above it.
    pub count: usize,
    /// The largest relative error.
    pub worst: f64,
    /// The reference mesh (elements of the answer's order).
    pub reference_elements: usize,
}

/// The natural frequencies `freqs_hz` (the first ones of `layout`, as `acld
/// modes` lists them) checked against a finer mesh: twice the elements (at least
/// 20; the eigenvalues of order-p elements converge as `h^(2(p-1))`, so the
/// reference's own error is about `2^-14` of the difference at order 8), or for
/// the assumed modes 60 elements of order 8 (at least twice the count listed;
/// 1e-13 against 120 to paper-ss's 30th mode, 61 kHz). `None` when every mode
/// meets `tol`, or no finer mesh is allowed, or the reference finds a different
/// number of modes.
pub fn check_modes(
    layout: &Layout,
    freqs_hz: &[f64],
    tol: f64,
) -> Result<Option<ModesMiss>, crate::Error> {
    let mut s = layout.scenario().clone();
    let n = match s.discretization.method {
        Method::Elements => (2 * s.discretization.elements).max(20),
        Method::Modes => {
            s.discretization.method = Method::Elements;
            s.discretization.order = 8;
            (2 * freqs_hz.len()).max(60)
        }
    }
    .min(MAX_ELEMENTS);
    if layout.scenario().discretization.method == Method::Elements && n <= s.discretization.elements
    {
        return Ok(None);
    }
    s.discretization.elements = n;
    s.discretization.follow_frequency = false;
    let reference = acld_core::Model::new(&Layout::new(s)?)?.natural_frequencies(freqs_hz.len())?;
    if reference.len() != freqs_hz.len() {
        return Ok(None);
    }
    let errors: Vec<f64> = freqs_hz
        .iter()
        .zip(&reference)
        .map(|(f, r)| rel(*f, r.freq_hz))
        .collect();
    let Some(first) = errors.iter().position(|e| *e > tol) else {
        return Ok(None);
    };
    Ok(Some(ModesMiss {
        first: first + 1,
        first_hz: freqs_hz[first],
        count: errors.iter().filter(|e| **e > tol).count(),
        worst: errors.iter().copied().fold(0.0, f64::max),
        reference_elements: n,
    }))
}

/// The warning of [`check_modes`]'s miss, naming the first mode beyond the
/// target and what fixes it (`accuracy`: the sizes were picked by `--accuracy`).
pub fn modes_warning(layout: &Layout, miss: &ModesMiss, tol: f64, accuracy: bool) -> String {
    let fix = match (accuracy, layout.scenario().discretization.method) {
        (false, Method::Elements) => format!("raise --elements (up to {MAX_ELEMENTS})"),
        (false, Method::Modes) => format!(
            "raise --modes-flexural (up to {}) or use --discretization elements",
            acld_core::layout::MAX_MODES
        ),
        (true, _) => raise_hint(layout, true),
    };
    format!(
        "warning: from mode {} ({} Hz) the {} miss the {tol:e} target: {} of the modes listed off {} elements by up to {:.1e} (relative); {fix}{}",
        miss.first,
        crate::sweep::fmt_num((miss.first_hz * 10.0).round() / 10.0),
        mesh_of(layout),
        miss.count,
        miss.reference_elements,
        miss.worst,
        if miss.first > 1 {
            format!(" or list fewer (--count {})", miss.first - 1)
        } else {
            String::new()
        },
    )
}

/// The `modes` command's check: the warning for `freqs_hz` of `layout` against
/// `accuracy` (else [`TARGET_RELATIVE`]), `None` when they meet it (or cannot be
/// checked: no finer mesh, the reference fails).
pub fn modes_resolution(
    layout: &Layout,
    freqs_hz: &[f64],
    accuracy: Option<f64>,
) -> Option<String> {
    let tol = accuracy.unwrap_or(TARGET_RELATIVE);
    check_modes(layout, freqs_hz, tol)
        .ok()
        .flatten()
        .map(|m| modes_warning(layout, &m, tol, accuracy.is_some()))
}
