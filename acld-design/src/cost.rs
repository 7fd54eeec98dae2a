//! One cost evaluation: a layout's model, then at each band frequency the
//! response and the control of each objective term, under the patches' limits.
//!
//! On the default discretization (finite elements whose count follows the
//! frequency, `Discretization::follows_frequency`) each point is computed on the
//! mesh a default sweep takes there (`acld_core::resolution::elements_at`): one
//! model per count the band needs, built once per layout, each thread's buffers
//! per level made at its first point there, nothing allocated per point. So the
//! values are a default sweep's at the same layout. A given count (or the modes)
//! is one model over the band.
//!
//! Terms (each in dB, lower is better):
//! * [`Term::KineticEnergy`]: the host's flexural kinetic energy under the control
//!   that minimizes it (min-KE), band-averaged as energy (J, trapezoid rule over the
//!   band's points, divided by the band's width), then `10 log10(KE / 1e-12 J)`.
//! * [`Term::SoundPower`]: the same for the radiated sound power under min-power
//!   control, `10 log10(W / 1e-12 W)`.
//! * [`Term::LossFactor`]: the maximum loss factor under the limits (acld-multi's
//!   `dual`, exact with a certificate); the smallest value in the band, as
//!   `-10 log10(eta_min)` (dB re 1).
//!
//! A weighted sum adds the terms' dB with their weights.

use crate::space::{Design, DesignError};
use crate::MAX_PATCHES;
use acld_core::acoustics::{energy_db, power_db, RadiationWorkspace};
use acld_core::assembly::HostIntegrals;
use acld_core::control::{SolverWorkspace, VoltageSolver};
use acld_core::resolution::elements_at;
use acld_core::{c64, Layout, Model, Workspace};
use acld_multi::strategies::limited::Quadratic;
use rayon::prelude::*;
use std::cell::RefCell;
use std::f64::consts::PI;
use std::fmt;

/// One term of the objective.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Term {
    /// Band-averaged host kinetic energy under min-KE control (dB re 1e-12 J).
    KineticEnergy,
    /// Band-averaged radiated sound power under min-power control (dB re 1e-12 W).
    SoundPower,
    /// Smallest maximum loss factor in the band under the limits (`-10 log10 eta`).
    LossFactor,
}

impl Term {
    /// The name on the command line.
    pub fn name(&self) -> &'static str {
        match self {
            Term::KineticEnergy => "ke",
            Term::SoundPower => "sound-power",
            Term::LossFactor => "loss-factor",
        }
    }
    /// What the dB value is of, with its reference.
    pub fn unit(&self) -> &'static str {
        match self {
            Term::KineticEnergy => "dB re 1e-12 J",
            Term::SoundPower => "dB re 1e-12 W",
            Term::LossFactor => "dB re 1 (-10 log10 of the smallest loss factor)",
        }
    }
    fn parse(s: &str) -> Option<Term> {
        match s {
            "ke" | "kinetic-energy" => Some(Term::KineticEnergy),
            "sound-power" | "power" => Some(Term::SoundPower),
            "loss-factor" => Some(Term::LossFactor),
            _ => None,
        }
    }
}

/// The objective: one term, or a weighted sum of terms (weights > 0).
#[derive(Clone, Debug, PartialEq)]
pub struct Objective {
    /// `(term, weight)`, each term at most once.
    pub terms: Vec<(Term, f64)>,
}

impl Objective {
    /// One term with weight 1.
    pub fn single(t: Term) -> Objective {
        Objective {
            terms: vec![(t, 1.0)],
        }
    }

    /// Parses `ke`, `sound-power`, `loss-factor`, or a weighted sum
    /// `ke=1,sound-power=0.5` (dB added with these weights).
    pub fn parse(s: &str) -> Result<Objective, DesignError> {
        let bad = || {
            DesignError::Invalid {
            flag: "--objective",
            value: s.to_string(),
            allowed: "sound-power, ke, loss-factor, or a weighted sum of them such as ke=1,sound-power=0.5 (weights > 0)".into(),
        }
        };
        let mut terms: Vec<(Term, f64)> = Vec::new();
        for item in s.split(',').map(str::trim) {
            let (name, w) = match item.split_once('=') {
                Some((n, w)) => (n.trim(), w.trim().parse::<f64>().map_err(|_| bad())?),
                None => (item, 1.0),
            };
            let t = Term::parse(name).ok_or_else(bad)?;
            if !(w.is_finite() && w > 0.0) || terms.iter().any(|(u, _)| *u == t) {
                return Err(bad());
            }
            terms.push((t, w));
        }
        if terms.is_empty() {
            return Err(bad());
        }
        Ok(Objective { terms })
    }

    /// Whether a term needs a limit on every patch.
    pub fn needs_limits(&self) -> bool {
        self.has(Term::LossFactor)
    }

    /// Whether a term is the sound power.
    pub fn has(&self, t: Term) -> bool {
        self.terms.iter().any(|(u, _)| *u == t)
    }

    /// The cost's unit, in words.
    pub fn unit(&self) -> String {
        match self.terms.as_slice() {
            [(t, _)] => t.unit().to_string(),
            _ => "dB (weighted sum of the terms' levels)".into(),
        }
    }
}

impl fmt::Display for Objective {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.terms.as_slice() {
            [(t, w)] if *w == 1.0 => write!(f, "{}", t.name()),
            terms => {
                let parts: Vec<String> = terms
                    .iter()
                    .map(|(t, w)| format!("{}={w}", t.name()))
                    .collect();
                write!(f, "{}", parts.join(","))
            }
        }
    }
}

/// Per-frequency values of each term (linear: J, W, loss factor).
#[derive(Clone, Debug, PartialEq)]
pub struct Spectrum {
    /// Frequencies (Hz).
    pub freqs_hz: Vec<f64>,
    /// `values[i][t]`: term `t` (in the objective's order) at frequency `i`.
    pub values: Vec<Vec<f64>>,
}

/// A cost: the total and each term's level (dB).
#[derive(Clone, Debug, PartialEq)]
pub struct Evaluation {
    /// The weighted sum (dB).
    pub cost_db: f64,
    /// Each term's level (dB), in the objective's order.
    pub terms_db: Vec<f64>,
}

/// Per-thread buffers of one frequency point.
struct PointWs {
    core: Workspace,
    radiation: RadiationWorkspace,
    buf: Vec<c64>,
    v: [c64; MAX_PATCHES],
    solver: SolverWorkspace,
}

impl PointWs {
    fn new(model: &Model) -> PointWs {
        PointWs {
            core: model.workspace(),
            radiation: model.radiation_workspace(),
            buf: vec![c64::new(0.0, 0.0); model.n_dof()],
            v: [c64::new(0.0, 0.0); MAX_PATCHES],
            solver: SolverWorkspace::new(),
        }
    }
}

thread_local! {
    /// The host integrals of the beam this thread assembled last: a search's
    /// layouts share one beam, so only the patches' integrals are computed per layout.
    static HOST: RefCell<Option<HostIntegrals>> = const { RefCell::new(None) };
}

/// The model of a layout, with the host integrals of its beam reused.
fn model_of(layout: &Layout) -> acld_core::Result<Model> {
    HOST.with(|cell| {
        let mut host = cell.borrow_mut();
        if !host.as_ref().is_some_and(|h| h.fits(layout)) {
            *host = Some(HostIntegrals::new(layout));
        }
        Model::with_host(layout, host.as_ref().expect("set above"))
    })
}

/// A layout's models and what its points share.
struct Prepared {
    /// One model per mesh level the band's frequencies take (a count that follows
    /// the frequency: the smallest of `FOLLOWING_ELEMENTS` that resolves each point,
    /// as a default sweep takes; one model where the count is given or on the modes).
    models: Vec<Model>,
    /// Per band frequency, the index of its model in `models`.
    model_of_point: Vec<usize>,
    limits: Option<Vec<f64>>,
    dual: acld_multi::Dual,
}

impl Design {
    fn prepare(&self, extents: &[(f64, f64)], freqs: &[f64]) -> Result<Prepared, DesignError> {
        self.check(extents)?;
        let layout = self.layout_at(extents)?;
        let s = layout.scenario();
        let mut models: Vec<Model> = Vec::new();
        let mut model_of_point = Vec::with_capacity(freqs.len());
        if s.discretization.follows_frequency() {
            // The same rule as the facade's sweep (`Evaluator::elements_at`): each
            // count the band needs is one model, built once for all its points;
            // the levels share one assembly of the assumed-mode matrices.
            let mut counts: Vec<usize> = Vec::new();
            for &f in freqs {
                let n = elements_at(s, f);
                let k = match counts.iter().position(|&c| c == n) {
                    Some(k) => k,
                    None => {
                        models.push(match models.first() {
                            Some(m) => m.with_element_count(n)?,
                            None => {
                                let mut level = s.clone();
                                level.discretization.elements = n;
                                level.discretization.follow_frequency = false;
                                model_of(&Layout::new(level)?)?
                            }
                        });
                        counts.push(n);
                        counts.len() - 1
                    }
                };
                model_of_point.push(k);
            }
        } else {
            models.push(model_of(&layout)?);
            model_of_point.resize(freqs.len(), 0);
        }
        Ok(Prepared {
            models,
            model_of_point,
            limits: self.limits(),
            dual: acld_multi::Dual::new(Default::default()),
        })
    }

    /// The terms' linear values at `freq_hz` on `model`, into `out`.
    fn point(
        &self,
        p: &Prepared,
        model: &Model,
        ws: &mut PointWs,
        freq_hz: f64,
        out: &mut [f64],
    ) -> Result<(), DesignError> {
        let omega = 2.0 * PI * freq_hz;
        model.respond(omega, &mut ws.core)?;
        if self.objective.has(Term::SoundPower) {
            model.prepare_radiation(omega, &mut ws.radiation);
        }
        let n = model.n_patches();
        for (slot, (term, _)) in out.iter_mut().zip(&self.objective.terms) {
            let PointWs {
                core,
                radiation,
                buf,
                v,
                solver,
            } = ws;
            let t = &core.response().transfer;
            let cols = |k: usize| t.col_as_slice(k);
            let value = match term {
                Term::KineticEnergy | Term::SoundPower => {
                    let q = if *term == Term::KineticEnergy {
                        Quadratic::from_measure(n, cols, buf, |q| model.kinetic_energy(omega, q))
                    } else {
                        Quadratic::from_measure(n, cols, buf, |q| model.sound_power(radiation, q))
                    };
                    let m = q.minimize(p.limits.as_deref(), &mut v[..]).map_err(|e| {
                        DesignError::Strategy {
                            what: if *term == Term::KineticEnergy {
                                "min-KE control"
                            } else {
                                "min-power control"
                            },
                            freq_hz,
                            reason: e.to_string(),
                        }
                    })?;
                    m.value.max(0.0)
                }
                Term::LossFactor => {
                    let sol = p
                        .dual
                        .solve(core.problem(), core.options(), solver)
                        .map_err(|e| DesignError::Strategy {
                            what: "maximum loss factor",
                            freq_hz,
                            reason: e.to_string(),
                        })?;
                    sol.loss_factor
                }
            };
            if !value.is_finite() {
                return Err(DesignError::Strategy {
                    what: term.name(),
                    freq_hz,
                    reason: "non-finite value".into(),
                });
            }
            *slot = value;
        }
        Ok(())
    }

    /// The terms' values at the band's frequencies `freqs`, row-major (`values[i *
    /// terms + t]`): each point on its level's model, with that level's buffers
    /// made once per thread (at its first point there), nothing allocated per point.
    fn values_with(
        &self,
        extents: &[(f64, f64)],
        freqs: &[f64],
        parallel: bool,
    ) -> Result<Vec<f64>, DesignError> {
        let p = self.prepare(extents, freqs)?;
        let nt = self.objective.terms.len();
        let mut values = vec![0.0; freqs.len() * nt];
        let init = || -> Vec<Option<PointWs>> { p.models.iter().map(|_| None).collect() };
        let run = |ws: &mut Vec<Option<PointWs>>, (i, out): (usize, &mut [f64])| {
            let k = p.model_of_point[i];
            let model = &p.models[k];
            let ws = ws[k].get_or_insert_with(|| PointWs::new(model));
            self.point(&p, model, ws, freqs[i], out)
        };
        if parallel {
            values
                .par_chunks_mut(nt)
                .enumerate()
                .try_for_each_init(init, run)?;
        } else {
            let mut ws = init();
            values
                .chunks_mut(nt)
                .enumerate()
                .try_for_each(|io| run(&mut ws, io))?;
        }
        Ok(values)
    }

    /// Per-frequency values of each term of a layout (frequencies in parallel).
    pub fn spectrum(&self, extents: &[(f64, f64)]) -> Result<Spectrum, DesignError> {
        let freqs = self.frequencies();
        let nt = self.objective.terms.len();
        let values = self.values_with(extents, &freqs, true)?;
        Ok(Spectrum {
            values: values.chunks(nt).map(<[f64]>::to_vec).collect(),
            freqs_hz: freqs,
        })
    }

    /// The levels of a spectrum (see the module docs).
    pub fn levels(&self, sp: &Spectrum) -> Evaluation {
        self.levels_of(&sp.freqs_hz, |i, t| sp.values[i][t])
    }

    /// The levels of the values `value(i, t)` of term `t` at frequency `f[i]`.
    fn levels_of(&self, f: &[f64], value: impl Fn(usize, usize) -> f64) -> Evaluation {
        let width = f[f.len() - 1] - f[0];
        let mut terms_db = Vec::with_capacity(self.objective.terms.len());
        let mut cost = 0.0;
        for (t, (term, w)) in self.objective.terms.iter().enumerate() {
            let db = match term {
                Term::KineticEnergy | Term::SoundPower => {
                    let mut s = 0.0;
                    for i in 1..f.len() {
                        s += 0.5 * (value(i - 1, t) + value(i, t)) * (f[i] - f[i - 1]);
                    }
                    let mean = s / width;
                    if *term == Term::KineticEnergy {
                        energy_db(mean)
                    } else {
                        power_db(mean)
                    }
                }
                Term::LossFactor => {
                    let min = (0..f.len())
                        .map(|i| value(i, t))
                        .fold(f64::INFINITY, f64::min);
                    if min > 0.0 {
                        -10.0 * min.log10()
                    } else {
                        f64::INFINITY
                    }
                }
            };
            cost += w * db;
            terms_db.push(db);
        }
        Evaluation {
            cost_db: cost,
            terms_db,
        }
    }

    fn evaluate_with(
        &self,
        extents: &[(f64, f64)],
        parallel: bool,
    ) -> Result<Evaluation, DesignError> {
        let freqs = self.frequencies();
        let nt = self.objective.terms.len();
        let values = self.values_with(extents, &freqs, parallel)?;
        finite(self.levels_of(&freqs, |i, t| values[i * nt + t]))
    }

    /// The cost of a layout; an error where the layout is outside the design,
    /// the model refuses it, or a strategy has no answer at some frequency.
    pub fn evaluate(&self, extents: &[(f64, f64)]) -> Result<Evaluation, DesignError> {
        self.evaluate_with(extents, true)
    }

    /// [`Design::evaluate`] with the frequencies in sequence (for callers that
    /// already run in parallel).
    pub fn evaluate_sequential(&self, extents: &[(f64, f64)]) -> Result<Evaluation, DesignError> {
        self.evaluate_with(extents, false)
    }
}

/// The evaluation, or an error where its cost is not finite.
fn finite(e: Evaluation) -> Result<Evaluation, DesignError> {
    if e.cost_db.is_finite() {
        Ok(e)
    } else {
        Err(DesignError::Strategy {
            what: "cost",
            freq_hz: f64::NAN,
            reason: "non-finite band level".into(),
        })
    }
}
