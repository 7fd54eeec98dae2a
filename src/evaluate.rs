//! The strategies at one frequency: passive (`V = 0`), the paper's root rule
//! (Eq. 23), the maximum loss factor (any backend), and the bare host beam.

use crate::error::Error;
use crate::solvers;
use acld_core::acoustics::{energy_db, power_db, RadiationWorkspace};
use acld_core::control::{ControlProblem, SolveError, SolveOptions, VoltageSolver};
use acld_core::{c64, AcldError, ErrorKind, Layout, Model, Objective, Workspace};
use serde::ser::{SerializeMap, Serializer};
use serde::Serialize;
use std::f64::consts::PI;

/// Loss factor of the bare beam behind the "no damping" curves (`docs/model.md`
/// section 11) when the scenario's `beam.loss_factor` is 0.
pub const BARE_LOSS_FACTOR: f64 = 1e-3;

/// The bare beam's loss factor for `scenario` and where it comes from: its
/// `beam.loss_factor` when above zero (`"beam.loss_factor"`), otherwise
/// [`BARE_LOSS_FACTOR`] (`"default"`), as an undamped bare beam has no finite response
/// at its natural frequencies.
pub fn bare_loss_factor(scenario: &acld_core::Scenario) -> (f64, &'static str) {
    if scenario.beam.loss_factor > 0.0 {
        (scenario.beam.loss_factor, "beam.loss_factor")
    } else {
        (BARE_LOSS_FACTOR, "default")
    }
}

pub use acld_core::resolution::{elements_resolve_hz, BasisLimit};

/// [`acld_core::resolution::basis_limit`] of the layout's scenario.
pub fn basis_limit(layout: &Layout) -> BasisLimit {
    acld_core::resolution::basis_limit(layout.scenario())
}

/// The warning for frequencies up to `top_hz` when they lie beyond the basis, if they do.
pub fn basis_warning(layout: &Layout, top_hz: f64) -> Option<String> {
    let lim = basis_limit(layout);
    (top_hz > lim.freq_hz).then(|| {
        if layout.scenario().discretization.method == acld_core::layout::Method::Elements {
            let b = &layout.scenario().beam;
            let p = layout.scenario().discretization.order;
            let need = (1..=acld_core::fe::MAX_ELEMENTS)
                .find(|&n| elements_resolve_hz(b, n, p) >= top_hz)
                .unwrap_or(acld_core::fe::MAX_ELEMENTS);
            return format!(
                "warning: {} Hz lies above what the elements resolve to the 1e-4 / 0.002 dB target (about {} Hz, {}): raise --elements (about {need} for {} Hz; at most {}) or stay below",
                crate::sweep::fmt_num(top_hz),
                crate::sweep::fmt_num((lim.freq_hz * 10.0).round() / 10.0),
                lim.what,
                crate::sweep::fmt_num(top_hz),
                acld_core::fe::MAX_ELEMENTS
            );
        }
        format!(
            "warning: {} Hz lies beyond what the retained basis resolves (about {} Hz, estimated from {}): the numbers above it are those of a truncated basis; raise --modes-flexural / --modes-longitudinal (at most {}) or stay below",
            crate::sweep::fmt_num(top_hz),
            crate::sweep::fmt_num((lim.freq_hz * 10.0).round() / 10.0),
            lim.what,
            acld_core::layout::MAX_MODES
        )
    })
}

/// How to evaluate.
#[derive(Clone, Debug)]
pub struct EvaluatorOptions {
    /// Backend of the `max` strategy (`None`: `eigen`, or `dual` with voltage limits).
    pub solver: Option<String>,
    /// Compute the radiated sound power (the costliest measure).
    pub sound_power: bool,
}

impl Default for EvaluatorOptions {
    fn default() -> Self {
        EvaluatorOptions {
            solver: None,
            sound_power: true,
        }
    }
}

/// One complex voltage amplitude, as written to JSON.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct VoltageOut {
    /// Real part (V).
    pub re: f64,
    /// Imaginary part (V).
    pub im: f64,
    /// Magnitude (V).
    pub abs: f64,
}

/// What one strategy does at one frequency.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StrategyResult {
    /// One voltage per patch.
    pub voltages: Vec<VoltageOut>,
    /// Electric field `|V| / h_c` per patch (V/m).
    pub electric_field_v_per_m: Vec<f64>,
    /// Loss factor (Eq. 20).
    pub loss_factor: f64,
    /// Host flexural kinetic energy, dB re 1e-12 J.
    pub kinetic_energy_db: f64,
    /// Radiated sound power, dB re 1e-12 W (absent when not computed).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sound_power_db: Option<f64>,
    /// Largest eigenvalue of `d^2 eta / dV dV*` at the voltage (the scalar of Fig. 12 for one patch).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub second_variation_re: Option<f64>,
    /// Backend that produced the voltages.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub solver: Option<&'static str>,
    /// The backend's status.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub status: Option<acld_core::SolveStatus>,
    /// Iterations used by the backend.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub iterations: Option<usize>,
    /// Certificate gap (dual bound minus primal), where the backend has one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub certificate_gap: Option<f64>,
    /// The backend's note.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub note: Option<String>,
}

/// Why a strategy has no result at one frequency.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum StrategyError {
    /// The backend failed (e.g. the paper's rule on two patches, an unbounded loss factor).
    #[error(transparent)]
    Solve(#[from] SolveError),
    /// The response minimizer failed.
    #[cfg(feature = "multi")]
    #[error(transparent)]
    Minimize(#[from] acld_multi::strategies::MinimizeError),
    /// The backend's voltages gave a NaN or infinite measure.
    #[error("`{method}` gave a non-finite {what}")]
    NonFinite {
        /// The backend or method.
        method: &'static str,
        /// The measure.
        what: &'static str,
    },
}

impl StrategyError {
    /// The kind of this error (the CSV status columns and the `"kind"` key).
    pub fn kind(&self) -> ErrorKind {
        match self {
            StrategyError::Solve(e) => e.kind(),
            #[cfg(feature = "multi")]
            StrategyError::Minimize(e) => e.kind(),
            StrategyError::NonFinite { .. } => ErrorKind::NonFinite,
        }
    }
}

/// A strategy's result or the reason it has none. Serialized as the result itself,
/// or as `{"error": message, "kind": kind}`.
#[derive(Clone, Debug, PartialEq)]
pub enum Outcome {
    /// It worked.
    Ok(StrategyResult),
    /// It did not; the error says why.
    Failed(StrategyError),
}

impl Outcome {
    /// The result, if any.
    pub fn as_ref(&self) -> Option<&StrategyResult> {
        match self {
            Outcome::Ok(r) => Some(r),
            Outcome::Failed(_) => None,
        }
    }

    /// The error, if any.
    pub fn error(&self) -> Option<&StrategyError> {
        match self {
            Outcome::Ok(_) => None,
            Outcome::Failed(e) => Some(e),
        }
    }
}

impl Serialize for Outcome {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        match self {
            Outcome::Ok(r) => r.serialize(serializer),
            Outcome::Failed(e) => {
                let mut m = serializer.serialize_map(Some(2))?;
                m.serialize_entry("error", &e.to_string())?;
                m.serialize_entry("kind", &e.kind())?;
                m.end()
            }
        }
    }
}

/// A strategy: the passive one, the paper's rule, the maximum, or a response minimizer.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Strategy {
    /// `V = 0`.
    Passive,
    /// The paper's rule: the smaller root of Eq. 23.
    Paper,
    /// The maximum loss factor, from the chosen backend.
    Max,
    /// The minimizer of a response measure under the same limits as `max`.
    Min(Objective),
}

impl Strategy {
    /// Key under `"strategies"` in JSON and CSV column prefix.
    pub fn key(&self) -> &'static str {
        match self {
            Strategy::Passive => "passive",
            Strategy::Paper => "paper",
            Strategy::Max => "max",
            Strategy::Min(o) => o.key(),
        }
    }

    /// Whether the sweep's CSV has a second-variation column for it (paper and max).
    pub fn has_second_variation(&self) -> bool {
        matches!(self, Strategy::Paper | Strategy::Max)
    }
}

/// The bare host beam's response.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct BareResult {
    /// The bare beam's structural loss factor `eta_b` (-).
    pub loss_factor: f64,
    /// Where `loss_factor` comes from: `"beam.loss_factor"` (the scenario's, above
    /// zero) or `"default"` (1e-3, as the scenario's is 0).
    pub loss_factor_source: &'static str,
    /// dB re 1e-12 J.
    pub kinetic_energy_db: f64,
    /// dB re 1e-12 W (absent when not computed).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sound_power_db: Option<f64>,
}

/// The strategies at one frequency, in order: passive, paper, max, then the
/// response minimizers asked for (`min_ke`, `min_power`, `min_disp`). Written
/// under `"strategies"` as an object with those keys, in that order.
#[derive(Clone, Debug, PartialEq)]
pub struct Strategies {
    passive: StrategyResult,
    entries: Vec<(Strategy, Outcome)>,
}

impl Strategies {
    /// The passive strategy, then each of `rest` (paper, max, then the minimizers).
    pub fn new(passive: StrategyResult, rest: Vec<(Strategy, Outcome)>) -> Strategies {
        let mut entries = Vec::with_capacity(rest.len() + 1);
        entries.push((Strategy::Passive, Outcome::Ok(passive.clone())));
        entries.extend(rest.into_iter().filter(|(s, _)| *s != Strategy::Passive));
        Strategies { passive, entries }
    }

    /// `V = 0`.
    pub fn passive(&self) -> &StrategyResult {
        &self.passive
    }

    /// The paper's rule (always computed).
    pub fn paper(&self) -> Option<&Outcome> {
        self.get(Strategy::Paper)
    }

    /// The maximum (always computed).
    pub fn max(&self) -> Option<&Outcome> {
        self.get(Strategy::Max)
    }

    /// A strategy's outcome, if computed (minimizers compare by key: `min_disp` at any point).
    pub fn get(&self, strategy: Strategy) -> Option<&Outcome> {
        self.by_key(strategy.key())
    }

    /// A strategy's outcome by key (`passive`, `paper`, `max`, `min_ke`, `min_power`, `min_disp`).
    pub fn by_key(&self, key: &str) -> Option<&Outcome> {
        self.entries
            .iter()
            .find(|(s, _)| s.key() == key)
            .map(|(_, o)| o)
    }

    /// A strategy's result by key, if computed and successful.
    pub fn result(&self, key: &str) -> Option<&StrategyResult> {
        self.by_key(key).and_then(Outcome::as_ref)
    }

    /// The response-minimizing strategy for `objective`, if computed.
    pub fn extra(&self, objective: Objective) -> Option<&Outcome> {
        self.get(Strategy::Min(objective))
    }

    /// Every computed strategy with its outcome, passive first, in CSV order.
    pub fn all(&self) -> &[(Strategy, Outcome)] {
        &self.entries
    }
}

impl Serialize for Strategies {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let mut m = serializer.serialize_map(Some(self.entries.len()))?;
        for (s, o) in &self.entries {
            m.serialize_entry(s.key(), o)?;
        }
        m.end()
    }
}

/// Everything at one frequency (the `eval --json` document).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PointResult {
    /// Frequency (Hz).
    pub freq_hz: f64,
    /// The strategies.
    pub strategies: Strategies,
    /// The bare beam (no patch; `eta_b` the scenario's, or 1e-3 when that is 0).
    pub bare: BareResult,
    /// The estimated discretization error of this point's answer, when the
    /// evaluator makes one ([`Evaluator::with_estimate`]; key `estimated_error`).
    #[serde(rename = "estimated_error", skip_serializing_if = "Option::is_none")]
    pub estimate: Option<crate::accuracy::PointEstimate>,
}

impl PointResult {
    /// The `max` strategy's result, if it has one.
    pub fn max(&self) -> Option<&StrategyResult> {
        self.strategies.result("max")
    }
}

/// Per-thread buffers for [`Evaluator::evaluate_with`].
pub struct PointWorkspace {
    treated: Workspace,
    bare: Workspace,
    radiation: RadiationWorkspace,
    /// The bare beam's own tables where its basis is not the treated one's (elements).
    bare_radiation: Option<RadiationWorkspace>,
    q: Vec<c64>,
    /// `V = 0` for the passive strategy.
    zero: Vec<c64>,
    /// The bare beam's amplitudes.
    bare_q: Vec<c64>,
    /// The coarser model's buffers (the error estimate).
    coarse: Option<Workspace>,
    /// The buffers of each smaller mesh of a count that follows the frequency
    /// ([`Evaluator::levels`]), made at its first point.
    levels: Vec<Option<PointWorkspace>>,
}

/// The treated model, the bare baseline and the backends, built once.
pub struct Evaluator {
    model: Model,
    bare: Model,
    paper: Box<dyn VoltageSolver>,
    max: Box<dyn VoltageSolver>,
    sound_power: bool,
    extras: Vec<Objective>,
    bare_loss_factor: (f64, &'static str),
    /// The coarser discretization of the per-point error estimate.
    coarse: Option<crate::accuracy::Coarse>,
    /// With an element count that follows the frequency
    /// ([`acld_core::layout::Discretization::follows_frequency`]): the evaluators of
    /// the smaller counts of [`acld_core::resolution::FOLLOWING_ELEMENTS`], each
    /// built at its first point (the default count is this one).
    levels: Vec<Level>,
    options: EvaluatorOptions,
}

/// One smaller mesh of a count that follows the frequency.
struct Level {
    elements: usize,
    /// `None` where it cannot be built (then the default count answers).
    evaluator: std::sync::OnceLock<Option<Box<Evaluator>>>,
}

impl Evaluator {
    /// Assembles both models and picks the backends; a backend that cannot honour
    /// the layout (limits on `eigen`, several patches on `paper`) is an error here.
    pub fn new(layout: &Layout, options: EvaluatorOptions) -> Result<Evaluator, Error> {
        if layout.patches().is_empty() {
            return Err(Error::NoPatch {
                needs: "the control strategies need at least one",
            });
        }
        let model = Model::new(layout)?;
        if let Some(why) = excites_nothing(&model) {
            return Err(Error::ExcitesNothing { why });
        }
        let bare_loss_factor = bare_loss_factor(layout.scenario());
        let bare_layout = Layout::new(layout.scenario().bare(bare_loss_factor.0))?;
        let bare = Model::new(&bare_layout)?;
        let limits = layout.max_voltages().is_some();
        let name = match options.solver.as_deref() {
            Some(n) => n,
            None => solvers::default_for(limits)?,
        };
        let max = solvers::by_name(name)?;
        let caps = max.capabilities();
        if limits && !caps.voltage_limits {
            return Err(Error::NoVoltageLimits {
                name: name.into(),
                with_limits: solvers::with_limits().join(", "),
            });
        }
        if let Some(n) = caps.max_patches {
            if layout.patches().len() > n {
                return Err(Error::TooManyPatches {
                    name: name.into(),
                    max: n,
                    patches: layout.patches().len(),
                });
            }
        }
        let levels = if layout.scenario().discretization.follows_frequency() {
            acld_core::resolution::FOLLOWING_ELEMENTS
                .iter()
                .filter(|&&n| n != layout.scenario().discretization.elements)
                .map(|&elements| Level {
                    elements,
                    evaluator: std::sync::OnceLock::new(),
                })
                .collect()
        } else {
            Vec::new()
        };
        Ok(Evaluator {
            model,
            bare,
            paper: Box::new(acld_direct::PaperRule),
            max,
            sound_power: options.sound_power,
            extras: Vec::new(),
            bare_loss_factor,
            coarse: None,
            levels,
            options,
        })
    }

    /// The evaluator of the count at `freq_hz` where the count follows the
    /// frequency and is below the default's, with its index; built at first use,
    /// with the same backends, strategies and estimate.
    fn level(&self, freq_hz: f64) -> Option<(usize, &Evaluator)> {
        let n = acld_core::resolution::elements_at(self.model.layout().scenario(), freq_hz);
        let k = self.levels.iter().position(|l| l.elements == n)?;
        let ev = self.levels[k].evaluator.get_or_init(|| {
            let mut s = self.model.layout().scenario().clone();
            s.discretization.elements = n;
            s.discretization.follow_frequency = false;
            let layout = Layout::new(s).ok()?;
            let ev = Evaluator::new(&layout, self.options.clone())
                .ok()?
                .with_strategies(&self.extras)
                .ok()?;
            let ev = if self.coarse.is_some() {
                ev.with_estimate().ok()?
            } else {
                ev
            };
            Some(Box::new(ev))
        });
        ev.as_deref().map(|e| (k, e))
    }

    /// The element count the point at `freq_hz` is computed with (the layout's
    /// `discretization.elements` unless the count follows the frequency).
    pub fn elements_at(&self, freq_hz: f64) -> usize {
        match self.level(freq_hz) {
            Some((k, _)) => self.levels[k].elements,
            None => self.model.layout().scenario().discretization.elements,
        }
    }

    /// Also computes the response-minimizing strategies `extras` (under the
    /// layout's voltage limits, the same as `max`'s). `min-power` needs the sound
    /// power; all of them need the cargo feature `multi`.
    pub fn with_strategies(mut self, extras: &[Objective]) -> Result<Evaluator, Error> {
        for o in extras {
            if !cfg!(feature = "multi") {
                return Err(Error::StrategyNeedsMulti { name: o.cli_name() });
            }
            if matches!(o, Objective::SoundPower) && !self.sound_power {
                return Err(Error::MinPowerNeedsSoundPower);
            }
            if let Objective::Displacement(xi) = o {
                if !(xi.is_finite() && (0.0..=1.0).contains(xi)) {
                    return Err(acld_core::error::invalid(
                        "--at",
                        *xi,
                        "a position xi = x/a from 0 to 1",
                    )
                    .into());
                }
            }
        }
        self.extras = extras.to_vec();
        Ok(self)
    }

    /// Also estimates each point's discretization error, by a second solve on a
    /// coarser discretization (see [`crate::accuracy::Coarse`]).
    pub fn with_estimate(mut self) -> Result<Evaluator, Error> {
        self.coarse = Some(crate::accuracy::Coarse::new(self.model.layout())?);
        Ok(self)
    }

    /// Whether each point carries an error estimate.
    pub fn estimates(&self) -> bool {
        self.coarse.is_some()
    }

    /// The response-minimizing strategies computed besides passive, paper and max.
    pub fn extras(&self) -> &[Objective] {
        &self.extras
    }

    /// Whether the sound power is computed.
    pub fn sound_power(&self) -> bool {
        self.sound_power
    }

    /// The minimizer of `objective` at the last response in `ws` (prepared by
    /// [`Evaluator::respond`]), under the layout's limits, with its method.
    #[cfg(feature = "multi")]
    pub fn minimizer(
        &self,
        ws: &PointWorkspace,
        objective: Objective,
    ) -> Result<(Vec<c64>, acld_multi::strategies::Method), acld_multi::strategies::MinimizeError>
    {
        self.minimum(ws, objective).map(|m| (m.voltages, m.method))
    }

    /// [`Evaluator::minimizer`] with the status of the solve.
    #[cfg(feature = "multi")]
    pub fn minimum(
        &self,
        ws: &PointWorkspace,
        objective: Objective,
    ) -> Result<acld_multi::strategies::Minimum, acld_multi::strategies::MinimizeError> {
        let rad = self.sound_power.then_some(&ws.radiation);
        let q = acld_multi::strategies::quadratic(&self.model, &ws.treated, rad, objective)?;
        q.minimum(ws.treated.options().max_voltage.as_deref())
    }

    /// Solves the treated model at `freq_hz` into `ws` (and prepares the radiator).
    pub fn respond(&self, freq_hz: f64, ws: &mut PointWorkspace) -> Result<(), AcldError> {
        let omega = 2.0 * PI * freq_hz;
        self.model.respond(omega, &mut ws.treated)?;
        if self.sound_power {
            self.model.prepare_radiation(omega, &mut ws.radiation);
        }
        Ok(())
    }

    /// The measures of voltages `v` at the last response in `ws`.
    pub fn measure_voltages(&self, ws: &mut PointWorkspace, v: &[c64]) -> StrategyResult {
        self.measure(ws, v, None)
    }

    /// The treated and bare workspaces' treated part (e.g. for a custom objective).
    pub fn treated_workspace<'a>(&self, ws: &'a PointWorkspace) -> &'a Workspace {
        &ws.treated
    }

    /// The radiation tables of the last response.
    pub fn radiation_workspace<'a>(&self, ws: &'a PointWorkspace) -> &'a RadiationWorkspace {
        &ws.radiation
    }

    #[cfg(feature = "multi")]
    fn extra_strategy(&self, ws: &mut PointWorkspace, objective: Objective) -> Outcome {
        match self.minimum(ws, objective) {
            Ok(m) => {
                let mut r = self.measure(ws, &m.voltages, None);
                if let Some(what) = non_finite(&r) {
                    return Outcome::Failed(StrategyError::NonFinite {
                        method: m.method.name(),
                        what,
                    });
                }
                r.solver = Some(m.method.name());
                r.status = Some(m.status);
                Outcome::Ok(r)
            }
            Err(e) => Outcome::Failed(e.into()),
        }
    }

    /// Without `multi` no minimizer exists; [`Evaluator::with_strategies`] refuses them.
    #[cfg(not(feature = "multi"))]
    fn extra_strategy(&self, _ws: &mut PointWorkspace, _objective: Objective) -> Outcome {
        unreachable!("with_strategies refuses the minimizers without the `multi` feature")
    }

    /// The treated model.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// The `max` backend's name.
    pub fn solver_name(&self) -> &'static str {
        self.max.name()
    }

    /// Buffers for [`Evaluator::evaluate_with`].
    pub fn workspace(&self) -> PointWorkspace {
        PointWorkspace {
            treated: self.model.workspace(),
            bare: self.bare.workspace(),
            radiation: self.model.radiation_workspace(),
            bare_radiation: self
                .bare
                .elements()
                .is_some()
                .then(|| self.bare.radiation_workspace()),
            q: vec![c64::new(0.0, 0.0); self.model.n_dof()],
            zero: vec![c64::new(0.0, 0.0); self.model.n_patches()],
            bare_q: vec![c64::new(0.0, 0.0); self.bare.n_dof()],
            coarse: self.coarse.as_ref().map(|c| c.model.workspace()),
            levels: self.levels.iter().map(|_| None).collect(),
        }
    }

    /// Everything at `freq_hz` (allocates a workspace).
    pub fn evaluate(&self, freq_hz: f64) -> Result<PointResult, AcldError> {
        self.evaluate_with(freq_hz, &mut self.workspace())
    }

    /// Everything at `freq_hz`, reusing `ws`.
    pub fn evaluate_with(
        &self,
        freq_hz: f64,
        ws: &mut PointWorkspace,
    ) -> Result<PointResult, AcldError> {
        acld_core::layout::check_frequency("freq_hz", freq_hz)?;
        if let Some((k, ev)) = self.level(freq_hz) {
            let lws = ws.levels[k].get_or_insert_with(|| ev.workspace());
            return ev.evaluate_with(freq_hz, lws);
        }
        let omega = 2.0 * PI * freq_hz;
        self.model.respond(omega, &mut ws.treated)?;
        if self.sound_power {
            self.model.prepare_radiation(omega, &mut ws.radiation);
        }
        let zero = std::mem::take(&mut ws.zero);
        let passive = self.measure(ws, &zero, None);
        ws.zero = zero;
        if let Some(what) = non_finite(&passive) {
            return Err(AcldError::NonFinite {
                what: format!("passive {what}"),
                freq_hz,
            });
        }
        // The paper's rule knows no voltage limits: apply it unconstrained and say
        // in its note when it breaks them, rather than refuse.
        let mut paper = self.strategy(ws, &*self.paper, Some(&SolveOptions::unlimited()));
        if let (Outcome::Ok(r), Some(lim)) = (&mut paper, &ws.treated.options().max_voltage) {
            if r.voltages.iter().zip(lim).any(|(v, l)| v.abs > *l) {
                let note = r.note.take().unwrap_or_default();
                r.note = Some(format!(
                    "exceeds the voltage limit (the paper's rule is unconstrained); {note}"
                ));
            }
        }
        let max = self.strategy(ws, &*self.max, None);
        let mut rest = Vec::with_capacity(2 + self.extras.len());
        rest.push((Strategy::Paper, paper));
        rest.push((Strategy::Max, max));
        // CSV and JSON order: min_ke, min_power, min_disp, whatever the order asked.
        for o in [
            Objective::KineticEnergy,
            Objective::SoundPower,
            Objective::Displacement(0.0),
        ] {
            if let Some(&o) = self.extras.iter().find(|x| x.key() == o.key()) {
                rest.push((Strategy::Min(o), self.extra_strategy(ws, o)));
            }
        }

        let estimate = match (&self.coarse, &mut ws.coarse) {
            (Some(c), Some(cws)) => {
                let max = rest
                    .iter()
                    .find(|(s, _)| *s == Strategy::Max)
                    .and_then(|(_, o)| o.as_ref());
                c.estimate(omega, cws, &*self.max, &passive, max)
            }
            _ => None,
        };
        // Without sound power a bare beam on elements needs only its modal amplitudes.
        let modal_ke = match self.sound_power {
            false => self.bare.bare_kinetic_energy(omega, &mut ws.bare),
            true => None,
        }
        .transpose()?;
        let bare_ke = match modal_ke {
            Some(ke) => ke,
            None => {
                self.bare.respond(omega, &mut ws.bare)?;
                ws.bare.response().amplitudes_into(&[], &mut ws.bare_q);
                self.bare.kinetic_energy(omega, &ws.bare_q)
            }
        };
        let qb = &ws.bare_q;
        let bare = BareResult {
            loss_factor: self.bare_loss_factor.0,
            loss_factor_source: self.bare_loss_factor.1,
            kinetic_energy_db: energy_db(bare_ke),
            sound_power_db: self.sound_power.then(|| {
                power_db(match &mut ws.bare_radiation {
                    // The modes: the same basis of w as the treated beam's tables.
                    None => self.model.sound_power(&ws.radiation, qb),
                    Some(rad) => {
                        self.bare.prepare_radiation(omega, rad);
                        self.bare.sound_power(rad, qb)
                    }
                })
            }),
        };
        let bare_values = [Some(bare.kinetic_energy_db), bare.sound_power_db];
        if bare_values.iter().flatten().any(|x| !x.is_finite()) {
            return Err(AcldError::NonFinite {
                what: "bare-beam level".into(),
                freq_hz,
            });
        }
        Ok(PointResult {
            freq_hz,
            strategies: Strategies::new(passive, rest),
            bare,
            estimate,
        })
    }

    /// `solver`'s answer under `options` (the layout's limits when `None`).
    fn strategy(
        &self,
        ws: &mut PointWorkspace,
        solver: &dyn VoltageSolver,
        options: Option<&SolveOptions>,
    ) -> Outcome {
        let solved = match options {
            Some(o) => ws.treated.solve_with(solver, o),
            None => ws.treated.solve(solver),
        };
        match solved {
            Ok(sol) => {
                let h = second_variation_top(ws.treated.problem(), &sol.voltages);
                let mut r = self.measure(ws, &sol.voltages, Some(h));
                if let Some(what) = non_finite(&r) {
                    return Outcome::Failed(StrategyError::NonFinite {
                        method: solver.name(),
                        what,
                    });
                }
                r.solver = Some(solver.name());
                r.status = Some(sol.status);
                r.iterations = Some(sol.diagnostics.iterations);
                r.certificate_gap = sol.diagnostics.certificate_gap;
                r.note = sol.diagnostics.note;
                Outcome::Ok(r)
            }
            Err(e) => Outcome::Failed(e.into()),
        }
    }

    fn measure(
        &self,
        ws: &mut PointWorkspace,
        v: &[c64],
        second_variation: Option<f64>,
    ) -> StrategyResult {
        let resp = ws.treated.response();
        resp.amplitudes_into(v, &mut ws.q);
        let q = &ws.q;
        let omega = resp.omega;
        let problem = ws.treated.problem();
        StrategyResult {
            voltages: v
                .iter()
                .map(|z| VoltageOut {
                    re: z.re,
                    im: z.im,
                    abs: z.norm(),
                })
                .collect(),
            electric_field_v_per_m: v
                .iter()
                .zip(self.model.layout().patches())
                .map(|(z, p)| z.norm() / p.piezo.thickness)
                .collect(),
            loss_factor: problem.loss_factor(v),
            kinetic_energy_db: energy_db(self.model.kinetic_energy(omega, q)),
            sound_power_db: self
                .sound_power
                .then(|| power_db(self.model.sound_power(&ws.radiation, q))),
            second_variation_re: second_variation,
            solver: None,
            status: None,
            iterations: None,
            certificate_gap: None,
            note: None,
        }
    }
}

/// Refuses a load that excites nothing (see [`Evaluator::new`]) before a command
/// that does not evaluate through an [`Evaluator`] (`optimize`) starts its work.
pub fn check_load(layout: &Layout) -> Result<(), Error> {
    let model = Model::new(layout)?;
    match excites_nothing(&model) {
        Some(why) => Err(Error::ExcitesNothing { why }),
        None => Ok(()),
    }
}

/// Why the load excites no flexural mode, if it does not: every point force at a
/// node of every retained mode (a support) and no pressure. The passive response
/// would be zero and every loss factor 0/0.
fn excites_nothing(model: &Model) -> Option<String> {
    let s = model.layout().scenario();
    let e = &s.excitation;
    let scale = e.pressure.abs() * s.beam.length * s.beam.width
        + e.point_forces.iter().map(|f| f.force.abs()).sum::<f64>();
    let largest = model.load().iter().map(|z| z.norm()).fold(0.0, f64::max);
    if largest > 1e-10 * scale {
        return None;
    }
    let at: Vec<String> = e
        .point_forces
        .iter()
        .filter(|f| f.force != 0.0)
        .map(|f| format!("xi = {}", f.at))
        .collect();
    Some(format!(
        "the load excites nothing: the point force(s) at {} sit where every retained mode of the {} beam is zero (a support) and excitation.pressure = {}; move the force off the support or give a pressure",
        at.join(", "),
        s.beam.boundary.name(),
        e.pressure
    ))
}

/// Largest eigenvalue of the Hermitian second variation at `v`.
fn second_variation_top(problem: &ControlProblem, v: &[c64]) -> f64 {
    acld_direct::second_variation_top(problem, v)
}

/// The first measure of `r` that is NaN or infinite, by name.
fn non_finite(r: &StrategyResult) -> Option<&'static str> {
    let named = [
        ("loss factor", Some(r.loss_factor)),
        ("kinetic energy", Some(r.kinetic_energy_db)),
        ("sound power", r.sound_power_db),
        ("second variation", r.second_variation_re),
    ];
    let bad_v = r
        .voltages
        .iter()
        .any(|v| !(v.re.is_finite() && v.im.is_finite()));
    if bad_v {
        return Some("voltage");
    }
    named
        .iter()
        .find(|(_, x)| x.is_some_and(|x| !x.is_finite()))
        .map(|(n, _)| *n)
}
