//! The strategies at one frequency: passive (`V = 0`), the paper's root rule
//! (Eq. 23), the maximum loss factor (any backend), and the bare host beam.

use crate::solvers;
use crate::strategies::{self, Objective};
use acld_core::acoustics::{energy_db, power_db, RadiationWorkspace};
use acld_core::control::{ControlProblem, SolveOptions, VoltageSolver};
use acld_core::{c64, AcldError, Layout, Model, Workspace};
use serde::Serialize;
use std::f64::consts::PI;

/// Loss factor of the bare beam behind the "no damping" curves (`docs/model.md` section 11).
pub const BARE_LOSS_FACTOR: f64 = 1e-3;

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

/// A strategy's result or the reason it has none (e.g. the paper's rule on two patches).
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(untagged)]
pub enum Outcome {
    /// It worked.
    Ok(StrategyResult),
    /// It did not; the message says why.
    Failed {
        /// The reason, in words.
        error: String,
    },
}

impl Outcome {
    /// The result, if any.
    pub fn as_ref(&self) -> Option<&StrategyResult> {
        match self {
            Outcome::Ok(r) => Some(r),
            Outcome::Failed { .. } => None,
        }
    }
}

/// The bare host beam's response.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct BareResult {
    /// dB re 1e-12 J.
    pub kinetic_energy_db: f64,
    /// dB re 1e-12 W (absent when not computed).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sound_power_db: Option<f64>,
}

/// The strategies, as written under `"strategies"`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Strategies {
    /// `V = 0`.
    pub passive: StrategyResult,
    /// The paper's rule: the smaller root of Eq. 23.
    pub paper: Outcome,
    /// The maximum loss factor, from the chosen backend.
    pub max: Outcome,
    /// Minimum host kinetic energy under the same limits (when requested).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub min_ke: Option<Outcome>,
    /// Minimum radiated sound power under the same limits (when requested).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub min_power: Option<Outcome>,
    /// Minimum `|w(xi)|` under the same limits (when requested).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub min_disp: Option<Outcome>,
}

impl Strategies {
    /// The response-minimizing strategy for `objective`, if computed.
    pub fn extra(&self, objective: Objective) -> Option<&Outcome> {
        match objective {
            Objective::KineticEnergy => self.min_ke.as_ref(),
            Objective::SoundPower => self.min_power.as_ref(),
            Objective::Displacement(_) => self.min_disp.as_ref(),
        }
    }

    /// Every computed strategy as `(key, outcome)`, passive first, in CSV order.
    pub fn all(&self) -> Vec<(&'static str, Outcome)> {
        let mut v = vec![
            ("passive", Outcome::Ok(self.passive.clone())),
            ("paper", self.paper.clone()),
            ("max", self.max.clone()),
        ];
        for (k, o) in [
            ("min_ke", &self.min_ke),
            ("min_power", &self.min_power),
            ("min_disp", &self.min_disp),
        ] {
            if let Some(o) = o {
                v.push((k, o.clone()));
            }
        }
        v
    }
}

/// Everything at one frequency (the `eval --json` document).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PointResult {
    /// Frequency (Hz).
    pub freq_hz: f64,
    /// The strategies.
    pub strategies: Strategies,
    /// The bare beam (`eta_b = 1e-3`, no patch).
    pub bare: BareResult,
}

impl PointResult {
    /// The `max` strategy's result, if it has one.
    pub fn max(&self) -> Option<&StrategyResult> {
        self.strategies.max.as_ref()
    }
}

/// Per-thread buffers for [`Evaluator::evaluate_with`].
pub struct PointWorkspace {
    treated: Workspace,
    bare: Workspace,
    radiation: RadiationWorkspace,
    q: Vec<c64>,
    /// `V = 0` for the passive strategy.
    zero: Vec<c64>,
    /// The bare beam's amplitudes.
    bare_q: Vec<c64>,
}

/// The treated model, the bare baseline and the backends, built once.
pub struct Evaluator {
    model: Model,
    bare: Model,
    paper: Box<dyn VoltageSolver>,
    max: Box<dyn VoltageSolver>,
    sound_power: bool,
    extras: Vec<Objective>,
}

impl Evaluator {
    /// Assembles both models and picks the backends; a backend that cannot honour
    /// the layout (limits on `eigen`, several patches on `paper`) is an error here.
    pub fn new(layout: &Layout, options: EvaluatorOptions) -> Result<Evaluator, String> {
        if layout.patches().is_empty() {
            return Err(
                "the scenario has no [[patch]]: the control strategies need at least one".into(),
            );
        }
        let model = Model::new(layout).map_err(|e| e.to_string())?;
        let bare_layout =
            Layout::new(layout.scenario().bare(BARE_LOSS_FACTOR)).map_err(|e| e.to_string())?;
        let bare = Model::new(&bare_layout).map_err(|e| e.to_string())?;
        let limits = layout.max_voltages().is_some();
        let name = match options.solver.as_deref() {
            Some(n) => n,
            None => solvers::default_for(limits)?,
        };
        let max = solvers::by_name(name)?;
        let caps = max.capabilities();
        if limits && !caps.voltage_limits {
            return Err(format!(
                "solver `{name}` does not honour voltage limits; with --max-voltage or max_voltage use one of: {}",
                solvers::with_limits().join(", ")
            ));
        }
        if let Some(n) = caps.max_patches {
            if layout.patches().len() > n {
                return Err(format!(
                    "solver `{name}` handles at most {n} patch(es), the layout has {}",
                    layout.patches().len()
                ));
            }
        }
        Ok(Evaluator {
            model,
            bare,
            paper: Box::new(acld_direct::PaperRule),
            max,
            sound_power: options.sound_power,
            extras: Vec::new(),
        })
    }

    /// Also computes the response-minimizing strategies `extras` (under the
    /// layout's voltage limits, the same as `max`'s). `min-power` needs the sound power.
    pub fn with_strategies(mut self, extras: &[Objective]) -> Result<Evaluator, String> {
        for o in extras {
            if matches!(o, Objective::SoundPower) && !self.sound_power {
                return Err(
                    "strategy `min-power` needs the sound power: drop --no-sound-power".into(),
                );
            }
            if let Objective::Displacement(xi) = o {
                if !(xi.is_finite() && (0.0..=1.0).contains(xi)) {
                    return Err(format!(
                        "invalid input: `--at` = {xi}; allowed: a position xi = x/a from 0 to 1"
                    ));
                }
            }
        }
        self.extras = extras.to_vec();
        Ok(self)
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
    pub fn minimizer(
        &self,
        ws: &PointWorkspace,
        objective: Objective,
    ) -> Result<(Vec<c64>, strategies::Method), strategies::StrategyError> {
        let rad = self.sound_power.then_some(&ws.radiation);
        let q = strategies::quadratic(&self.model, &ws.treated, rad, objective)?;
        let lim = ws.treated.options().max_voltage.clone();
        q.minimize(lim.as_deref())
    }

    /// Solves the treated model at `freq_hz` into `ws` (and prepares the radiator).
    pub fn respond(&self, freq_hz: f64, ws: &mut PointWorkspace) -> Result<(), AcldError> {
        let omega = 2.0 * PI * freq_hz;
        self.model.respond(omega, &mut ws.treated)?;
        if self.sound_power {
            self.model.radiator().prepare(omega, &mut ws.radiation);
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

    fn extra_strategy(&self, ws: &mut PointWorkspace, objective: Objective) -> Outcome {
        match self.minimizer(ws, objective) {
            Ok((v, method)) => {
                let mut r = self.measure(ws, &v, None);
                if let Some(what) = non_finite(&r) {
                    return Outcome::Failed {
                        error: format!("`{}` gave a non-finite {what}", method.name()),
                    };
                }
                r.solver = Some(method.name());
                r.status = Some(acld_core::SolveStatus::Solved);
                Outcome::Ok(r)
            }
            Err(e) => Outcome::Failed {
                error: e.to_string(),
            },
        }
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
            radiation: self.model.radiator().workspace(),
            q: vec![c64::new(0.0, 0.0); self.model.n_dof()],
            zero: vec![c64::new(0.0, 0.0); self.model.n_patches()],
            bare_q: vec![c64::new(0.0, 0.0); self.bare.n_dof()],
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
        let omega = 2.0 * PI * freq_hz;
        self.model.respond(omega, &mut ws.treated)?;
        if self.sound_power {
            self.model.radiator().prepare(omega, &mut ws.radiation);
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
        let (mut min_ke, mut min_power, mut min_disp) = (None, None, None);
        for &o in &self.extras {
            let r = Some(self.extra_strategy(ws, o));
            match o {
                Objective::KineticEnergy => min_ke = r,
                Objective::SoundPower => min_power = r,
                Objective::Displacement(_) => min_disp = r,
            }
        }

        self.bare.respond(omega, &mut ws.bare)?;
        ws.bare.response().amplitudes_into(&[], &mut ws.bare_q);
        let qb = &ws.bare_q;
        let bare = BareResult {
            kinetic_energy_db: energy_db(self.bare.kinetic_energy(omega, qb)),
            sound_power_db: self.sound_power.then(|| {
                power_db(
                    self.model
                        .radiator()
                        .sound_power(&ws.radiation, &qb[..self.model.n_flexural()]),
                )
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
            strategies: Strategies {
                passive,
                paper,
                max,
                min_ke,
                min_power,
                min_disp,
            },
            bare,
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
                    return Outcome::Failed {
                        error: format!("`{}` gave a non-finite {what}", solver.name()),
                    };
                }
                r.solver = Some(solver.name());
                r.status = Some(sol.status);
                r.iterations = Some(sol.diagnostics.iterations);
                r.certificate_gap = sol.diagnostics.certificate_gap;
                r.note = sol.diagnostics.note;
                Outcome::Ok(r)
            }
            Err(e) => Outcome::Failed {
                error: e.to_string(),
            },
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
            sound_power_db: self.sound_power.then(|| {
                power_db(
                    self.model
                        .radiator()
                        .sound_power(&ws.radiation, &q[..self.model.n_flexural()]),
                )
            }),
            second_variation_re: second_variation,
            solver: None,
            status: None,
            iterations: None,
            certificate_gap: None,
            note: None,
        }
    }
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
