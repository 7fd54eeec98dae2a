//! # acld-sensitivity
//!
//! Which inputs move the answers: the relative sensitivity `d ln y / d ln p` of
//! the natural frequencies, the passive and maximum loss factor (Eq. 20 on the
//! pencil of Eqs. 19 and 21; the maximum from the eigen maximizer of Eq. 22), `|V|`
//! at the maximum and the passive kinetic energy and sound power, to every scalar input of a
//! [`Scenario`], by central differences on the model, and the change of each
//! answer over a stated `+-` range of each input.
//!
//! Every perturbed model is built from a perturbed [`Scenario`] through
//! [`Layout::new`], which validates it: a perturbation that leaves the valid range
//! is reported as [`Outcome::OutOfRange`], never a panic, never an invalid model.
//!
//! Relative inputs are perturbed as `p exp(+-h)`, and `d ln y / d ln p` is the
//! fourth-order central difference of `ln y` in `ln p`. Patch ends (`xi`) are
//! positions: their sensitivity is `d ln y / dx` per millimetre, from `xi +- h`; at a
//! bound of `[0, 1]` the one-sided fourth-order formula is used. Where a quantity
//! varies on the scale of the step the step is refined (see `central`); where the
//! model is not smooth in an input the input's notes say so. The differences are
//! checked against exact complex-step derivatives on the assumed modes ([`exact`]).

#![warn(missing_docs)]

pub mod exact;
pub mod figures;
pub mod text;

use acld_core::control::VoltageSolver;
use acld_core::error::readable;
use acld_core::viscoelastic::ModulusModel;
use acld_core::{c64, AcldError, Layout, Model, Scenario};
use acld_direct::EigenMaximizer;
use rayon::prelude::*;
use serde::Serialize;
use std::f64::consts::PI;
use thiserror::Error;

/// The default relative step `h` (see the step study in README: the sensitivities
/// are flat to 1e-6 from 1e-5 to 1e-3 on the paper's beams).
pub const DEFAULT_STEP: f64 = 1e-3;

/// Default `+-` range of a relative input (fraction: 0.1 is +-10%).
pub const DEFAULT_RANGE: f64 = 0.1;

/// Default `+-` range of a position (m): 1 mm.
pub const DEFAULT_RANGE_M: f64 = 1e-3;

/// Errors of a sensitivity study.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum SensitivityError {
    /// The nominal scenario is invalid or its model cannot be evaluated.
    #[error("nominal scenario: {0}")]
    Nominal(AcldError),
    /// A quantity that the scenario does not have (e.g. a loss factor without patches).
    #[error("quantity `{quantity}`: {reason}")]
    Quantity {
        /// The quantity's key.
        quantity: String,
        /// Why.
        reason: String,
    },
    /// A bad option (step, range, band), naming it.
    #[error("`{option}` = {value}; allowed: {allowed}")]
    Option {
        /// The option.
        option: String,
        /// Its value.
        value: String,
        /// The allowed range.
        allowed: String,
    },
}

/// An answer of the model whose sensitivity is computed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Quantity {
    /// Natural frequency of flexural mode `n` (from 1), Hz.
    NaturalFrequency(usize),
    /// Loss factor at `V = 0` (Eq. 20).
    PassiveLossFactor,
    /// The largest loss factor over the voltages (eigen maximizer).
    MaxLossFactor,
    /// `|V_k|` at the maximum, patch `k` (from 1), V.
    MaxVoltage(usize),
    /// Host kinetic energy at `V = 0` (J; reported in dB re 1e-12 J).
    PassiveKineticEnergy,
    /// Radiated sound power at `V = 0` (Eq. 25; W, reported in dB re 1e-12 W).
    PassiveSoundPower,
}

impl Quantity {
    /// The key used in tables and JSON: `f1_hz`, `eta_passive`, `eta_max`,
    /// `v_max_abs` (patch 1) or `v_max_abs_2`, `ke_passive_db`, `sound_power_passive_db`.
    pub fn key(&self) -> String {
        match self {
            Quantity::NaturalFrequency(n) => format!("f{n}_hz"),
            Quantity::PassiveLossFactor => "eta_passive".into(),
            Quantity::MaxLossFactor => "eta_max".into(),
            Quantity::MaxVoltage(1) => "v_max_abs".into(),
            Quantity::MaxVoltage(k) => format!("v_max_abs_{k}"),
            Quantity::PassiveKineticEnergy => "ke_passive_db".into(),
            Quantity::PassiveSoundPower => "sound_power_passive_db".into(),
        }
    }

    /// Parses a key (see [`Quantity::key`]).
    pub fn parse(key: &str) -> Option<Quantity> {
        match key {
            "eta_passive" => Some(Quantity::PassiveLossFactor),
            "eta_max" => Some(Quantity::MaxLossFactor),
            "v_max_abs" => Some(Quantity::MaxVoltage(1)),
            "ke_passive_db" => Some(Quantity::PassiveKineticEnergy),
            "sound_power_passive_db" => Some(Quantity::PassiveSoundPower),
            _ => {
                if let Some(k) = key.strip_prefix("v_max_abs_") {
                    return k.parse().ok().filter(|&k| k >= 1).map(Quantity::MaxVoltage);
                }
                let n = key.strip_prefix('f')?.strip_suffix("_hz")?;
                n.parse()
                    .ok()
                    .filter(|&n| n >= 1)
                    .map(Quantity::NaturalFrequency)
            }
        }
    }

    /// How many natural frequencies `quantities` ask for: the highest mode
    /// number among them (0 for none).
    pub(crate) fn natural_frequencies_needed(quantities: &[Quantity]) -> usize {
        quantities
            .iter()
            .filter_map(|q| match q {
                Quantity::NaturalFrequency(n) => Some(*n),
                _ => None,
            })
            .max()
            .unwrap_or(0)
    }

    /// Whether it is reported in dB (its changes then in dB, not %).
    pub fn is_db(&self) -> bool {
        matches!(
            self,
            Quantity::PassiveKineticEnergy | Quantity::PassiveSoundPower
        )
    }

    /// The unit of its reported value.
    pub fn unit(&self) -> &'static str {
        match self {
            Quantity::NaturalFrequency(_) => "Hz",
            Quantity::PassiveLossFactor | Quantity::MaxLossFactor => "-",
            Quantity::MaxVoltage(_) => "V",
            Quantity::PassiveKineticEnergy => "dB re 1e-12 J",
            Quantity::PassiveSoundPower => "dB re 1e-12 W",
        }
    }

    /// The reported value of a raw model value (J or W to dB re 1e-12 for the energy
    /// and the power).
    pub fn display(&self, raw: f64) -> f64 {
        if self.is_db() {
            10.0 * (raw / 1e-12).log10()
        } else {
            raw
        }
    }

    fn needs_patch(&self) -> bool {
        !matches!(
            self,
            Quantity::NaturalFrequency(_)
                | Quantity::PassiveKineticEnergy
                | Quantity::PassiveSoundPower
        )
    }
}

/// The default quantities: `f1..f3`, both loss factors, `|V|` at the maximum of
/// each patch, the passive kinetic energy and sound power (without patches: the
/// frequencies, the kinetic energy and the sound power).
pub fn default_quantities(scenario: &Scenario) -> Vec<Quantity> {
    let mut q: Vec<Quantity> = (1..=3).map(Quantity::NaturalFrequency).collect();
    if !scenario.patches.is_empty() {
        q.push(Quantity::PassiveLossFactor);
        q.push(Quantity::MaxLossFactor);
        q.extend((1..=scenario.patches.len()).map(Quantity::MaxVoltage));
    }
    q.push(Quantity::PassiveKineticEnergy);
    q.push(Quantity::PassiveSoundPower);
    q
}

/// Where the frequency-dependent quantities are evaluated.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum At {
    /// One frequency (Hz).
    Freq {
        /// Frequency (Hz).
        freq_hz: f64,
    },
    /// The mean over `points` equally spaced frequencies from `from_hz` to `to_hz`
    /// (kinetic energy and sound power: the mean energy or power, then dB).
    Band {
        /// First frequency (Hz).
        from_hz: f64,
        /// Last frequency (Hz).
        to_hz: f64,
        /// Number of frequencies.
        points: usize,
    },
}

impl At {
    fn freqs(&self) -> Vec<f64> {
        match *self {
            At::Freq { freq_hz } => vec![freq_hz],
            At::Band {
                from_hz,
                to_hz,
                points,
            } => (0..points)
                .map(|i| from_hz + (to_hz - from_hz) * i as f64 / (points - 1).max(1) as f64)
                .collect(),
        }
    }

    fn validate(&self) -> Result<(), SensitivityError> {
        let check = |name: &str, hz: f64| {
            acld_core::layout::check_frequency(name, hz).map_err(|_| SensitivityError::Option {
                option: name.into(),
                value: readable(hz),
                allowed: format!(
                    "a finite frequency from {:e} to {:e} Hz",
                    acld_core::layout::FREQUENCY.0,
                    acld_core::layout::FREQUENCY.1
                ),
            })
        };
        match *self {
            At::Freq { freq_hz } => check("--freq", freq_hz),
            At::Band {
                from_hz,
                to_hz,
                points,
            } => {
                check("--band", from_hz)?;
                check("--band", to_hz)?;
                if to_hz <= from_hz {
                    return Err(SensitivityError::Option {
                        option: "--band".into(),
                        value: format!("{}-{}", readable(from_hz), readable(to_hz)),
                        allowed: "FROM-TO with FROM < TO".into(),
                    });
                }
                if !(2..=10_000).contains(&points) {
                    return Err(SensitivityError::Option {
                        option: "band points".into(),
                        value: points.to_string(),
                        allowed: "2 to 10000".into(),
                    });
                }
                Ok(())
            }
        }
    }
}

/// Which field of the layers.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Field {
    BeamLength,
    BeamWidth,
    BeamThickness,
    BeamModulus,
    BeamDensity,
    BeamLossFactor,
    Start(usize),
    End(usize),
    ViscoThickness(usize),
    ViscoDensity(usize),
    Kappa(usize),
    Alpha(usize),
    Zeta(usize),
    OmegaHat(usize),
    Storage(usize),
    ConstantLossFactor(usize),
    PiezoThickness(usize),
    PiezoModulus(usize),
    PiezoDensity(usize),
    D31(usize),
    Pressure,
    /// Fractional: g0, g_inf, alpha, tau of patch k.
    FracG0(usize),
    FracGInf(usize),
    FracAlpha(usize),
    FracTau(usize),
    /// GHM: g0 of patch k; alpha, zeta, omega_hat of its term i.
    GhmG0(usize),
    GhmAlpha(usize, usize),
    GhmZeta(usize, usize),
    GhmOmegaHat(usize, usize),
    /// Point force i: amplitude (relative), position (xi).
    ForceAmplitude(usize),
    ForceAt(usize),
}

/// How an input is perturbed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum InputKind {
    /// Scaled: `d ln y / d ln p`, range `+-` a fraction.
    Relative,
    /// A patch end (xi): `d ln y / dx` per mm, range `+-` metres.
    Position,
}

/// One scalar input of a scenario.
#[derive(Clone, Debug, PartialEq)]
pub struct Input {
    /// Dotted TOML path, patches numbered from 1: `patch[1].viscoelastic.modulus.kappa`.
    pub key: String,
    /// How it is perturbed.
    pub kind: InputKind,
    field: Field,
}

impl Input {
    /// Its value in `s`.
    pub fn get(&self, s: &Scenario) -> f64 {
        let b = &s.beam;
        let p = |k: usize| &s.patches[k];
        match self.field {
            Field::BeamLength => b.length,
            Field::BeamWidth => b.width,
            Field::BeamThickness => b.thickness,
            Field::BeamModulus => b.youngs_modulus,
            Field::BeamDensity => b.density,
            Field::BeamLossFactor => b.loss_factor,
            Field::Start(k) => p(k).start,
            Field::End(k) => p(k).end,
            Field::ViscoThickness(k) => p(k).viscoelastic.thickness,
            Field::ViscoDensity(k) => p(k).viscoelastic.density,
            Field::Kappa(k) | Field::Alpha(k) | Field::Zeta(k) | Field::OmegaHat(k) => {
                match p(k).viscoelastic.modulus.base() {
                    ModulusModel::PaperEq24(m) => match self.field {
                        Field::Kappa(_) => m.kappa,
                        Field::Alpha(_) => m.alpha,
                        Field::Zeta(_) => m.zeta,
                        _ => m.omega_hat,
                    },
                    _ => f64::NAN,
                }
            }
            Field::Storage(k) | Field::ConstantLossFactor(k) => {
                match p(k).viscoelastic.modulus.base() {
                    ModulusModel::Constant(m) => match self.field {
                        Field::Storage(_) => m.storage,
                        _ => m.loss_factor,
                    },
                    _ => f64::NAN,
                }
            }
            Field::PiezoThickness(k) => p(k).piezo.thickness,
            Field::PiezoModulus(k) => p(k).piezo.youngs_modulus,
            Field::PiezoDensity(k) => p(k).piezo.density,
            Field::D31(k) => p(k).piezo.d31,
            Field::Pressure => s.excitation.pressure,
            Field::FracG0(k) | Field::FracGInf(k) | Field::FracAlpha(k) | Field::FracTau(k) => {
                match p(k).viscoelastic.modulus.base() {
                    ModulusModel::Fractional(m) => match self.field {
                        Field::FracG0(_) => m.g0,
                        Field::FracGInf(_) => m.g_inf,
                        Field::FracAlpha(_) => m.alpha,
                        _ => m.tau,
                    },
                    _ => f64::NAN,
                }
            }
            Field::GhmG0(k) => match p(k).viscoelastic.modulus.base() {
                ModulusModel::Ghm(m) => m.g0,
                _ => f64::NAN,
            },
            Field::GhmAlpha(k, i) | Field::GhmZeta(k, i) | Field::GhmOmegaHat(k, i) => {
                match p(k).viscoelastic.modulus.base() {
                    ModulusModel::Ghm(m) => match self.field {
                        Field::GhmAlpha(..) => m.terms[i].alpha,
                        Field::GhmZeta(..) => m.terms[i].zeta,
                        _ => m.terms[i].omega_hat,
                    },
                    _ => f64::NAN,
                }
            }
            Field::ForceAmplitude(i) => s.excitation.point_forces[i].force,
            Field::ForceAt(i) => s.excitation.point_forces[i].at,
        }
    }

    /// `s` with this input set to `v` (not validated: [`Layout::new`] does that).
    pub fn set(&self, s: &Scenario, v: f64) -> Scenario {
        let mut s = s.clone();
        let b = &mut s.beam;
        match self.field {
            Field::BeamLength => b.length = v,
            Field::BeamWidth => b.width = v,
            Field::BeamThickness => b.thickness = v,
            Field::BeamModulus => b.youngs_modulus = v,
            Field::BeamDensity => b.density = v,
            Field::BeamLossFactor => b.loss_factor = v,
            Field::Pressure => s.excitation.pressure = v,
            Field::ForceAmplitude(i) => s.excitation.point_forces[i].force = v,
            Field::ForceAt(i) => s.excitation.point_forces[i].at = v,
            f => {
                let k = match f {
                    Field::Start(k)
                    | Field::End(k)
                    | Field::ViscoThickness(k)
                    | Field::ViscoDensity(k)
                    | Field::Kappa(k)
                    | Field::Alpha(k)
                    | Field::Zeta(k)
                    | Field::OmegaHat(k)
                    | Field::Storage(k)
                    | Field::ConstantLossFactor(k)
                    | Field::PiezoThickness(k)
                    | Field::PiezoModulus(k)
                    | Field::PiezoDensity(k)
                    | Field::D31(k)
                    | Field::FracG0(k)
                    | Field::FracGInf(k)
                    | Field::FracAlpha(k)
                    | Field::FracTau(k)
                    | Field::GhmG0(k)
                    | Field::GhmAlpha(k, _)
                    | Field::GhmZeta(k, _)
                    | Field::GhmOmegaHat(k, _) => k,
                    _ => unreachable!("beam and load fields handled above"),
                };
                let p = &mut s.patches[k];
                // The base model of a shifted modulus (its parameters at T_ref).
                let modulus = match &mut p.viscoelastic.modulus {
                    ModulusModel::Shifted(m) => &mut m.base,
                    m => m,
                };
                match (f, modulus) {
                    (Field::Start(_), _) => p.start = v,
                    (Field::End(_), _) => p.end = v,
                    (Field::ViscoThickness(_), _) => p.viscoelastic.thickness = v,
                    (Field::ViscoDensity(_), _) => p.viscoelastic.density = v,
                    (Field::Kappa(_), ModulusModel::PaperEq24(m)) => m.kappa = v,
                    (Field::Alpha(_), ModulusModel::PaperEq24(m)) => m.alpha = v,
                    (Field::Zeta(_), ModulusModel::PaperEq24(m)) => m.zeta = v,
                    (Field::OmegaHat(_), ModulusModel::PaperEq24(m)) => m.omega_hat = v,
                    (Field::Storage(_), ModulusModel::Constant(m)) => m.storage = v,
                    (Field::ConstantLossFactor(_), ModulusModel::Constant(m)) => m.loss_factor = v,
                    (Field::PiezoThickness(_), _) => p.piezo.thickness = v,
                    (Field::PiezoModulus(_), _) => p.piezo.youngs_modulus = v,
                    (Field::PiezoDensity(_), _) => p.piezo.density = v,
                    (Field::D31(_), _) => p.piezo.d31 = v,
                    (Field::FracG0(_), ModulusModel::Fractional(m)) => m.g0 = v,
                    (Field::FracGInf(_), ModulusModel::Fractional(m)) => m.g_inf = v,
                    (Field::FracAlpha(_), ModulusModel::Fractional(m)) => m.alpha = v,
                    (Field::FracTau(_), ModulusModel::Fractional(m)) => m.tau = v,
                    (Field::GhmG0(_), ModulusModel::Ghm(m)) => m.g0 = v,
                    (Field::GhmAlpha(_, i), ModulusModel::Ghm(m)) => m.terms[i].alpha = v,
                    (Field::GhmZeta(_, i), ModulusModel::Ghm(m)) => m.terms[i].zeta = v,
                    (Field::GhmOmegaHat(_, i), ModulusModel::Ghm(m)) => m.terms[i].omega_hat = v,
                    _ => {}
                }
            }
        }
        s
    }
}

/// Every scalar input of `s`: the beam, each patch's extent, layers and modulus
/// parameters (`paper-eq24`: kappa, alpha, zeta, omega_hat; `constant`: storage,
/// loss factor; `fractional`: g0, g_inf, alpha, tau; `ghm`: g0 and each term's
/// alpha, zeta, omega_hat; of a shifted modulus its base's, at T_ref; a table has
/// none), the pressure and each point force's amplitude and position.
pub fn inputs(s: &Scenario) -> Vec<Input> {
    let rel = |key: &str, field| Input {
        key: key.into(),
        kind: InputKind::Relative,
        field,
    };
    let mut v = vec![
        rel("beam.length", Field::BeamLength),
        rel("beam.width", Field::BeamWidth),
        rel("beam.thickness", Field::BeamThickness),
        rel("beam.youngs_modulus", Field::BeamModulus),
        rel("beam.density", Field::BeamDensity),
        rel("beam.loss_factor", Field::BeamLossFactor),
    ];
    for (k, p) in s.patches.iter().enumerate() {
        let key = |name: &str| format!("patch[{}].{name}", k + 1);
        v.push(Input {
            key: key("start"),
            kind: InputKind::Position,
            field: Field::Start(k),
        });
        v.push(Input {
            key: key("end"),
            kind: InputKind::Position,
            field: Field::End(k),
        });
        v.push(rel(
            &key("viscoelastic.thickness"),
            Field::ViscoThickness(k),
        ));
        v.push(rel(&key("viscoelastic.density"), Field::ViscoDensity(k)));
        match p.viscoelastic.modulus.base() {
            ModulusModel::Fractional(_) => {
                v.push(rel(&key("viscoelastic.modulus.g0"), Field::FracG0(k)));
                v.push(rel(&key("viscoelastic.modulus.g_inf"), Field::FracGInf(k)));
                v.push(rel(&key("viscoelastic.modulus.alpha"), Field::FracAlpha(k)));
                v.push(rel(&key("viscoelastic.modulus.tau"), Field::FracTau(k)));
            }
            ModulusModel::Ghm(g) => {
                v.push(rel(&key("viscoelastic.modulus.g0"), Field::GhmG0(k)));
                for i in 0..g.terms.len() {
                    let t =
                        |name: &str| key(&format!("viscoelastic.modulus.terms[{}].{name}", i + 1));
                    v.push(rel(&t("alpha"), Field::GhmAlpha(k, i)));
                    v.push(rel(&t("zeta"), Field::GhmZeta(k, i)));
                    v.push(rel(&t("omega_hat"), Field::GhmOmegaHat(k, i)));
                }
            }
            ModulusModel::PaperEq24(_) => {
                v.push(rel(&key("viscoelastic.modulus.kappa"), Field::Kappa(k)));
                v.push(rel(&key("viscoelastic.modulus.alpha"), Field::Alpha(k)));
                v.push(rel(&key("viscoelastic.modulus.zeta"), Field::Zeta(k)));
                v.push(rel(
                    &key("viscoelastic.modulus.omega_hat"),
                    Field::OmegaHat(k),
                ));
            }
            ModulusModel::Constant(_) => {
                v.push(rel(&key("viscoelastic.modulus.storage"), Field::Storage(k)));
                v.push(rel(
                    &key("viscoelastic.modulus.loss_factor"),
                    Field::ConstantLossFactor(k),
                ));
            }
            _ => {}
        }
        v.push(rel(&key("piezo.thickness"), Field::PiezoThickness(k)));
        v.push(rel(&key("piezo.youngs_modulus"), Field::PiezoModulus(k)));
        v.push(rel(&key("piezo.density"), Field::PiezoDensity(k)));
        v.push(rel(&key("piezo.d31"), Field::D31(k)));
    }
    v.push(rel("excitation.pressure", Field::Pressure));
    for i in 0..s.excitation.point_forces.len() {
        v.push(rel(
            &format!("excitation.point_force[{}].force", i + 1),
            Field::ForceAmplitude(i),
        ));
        v.push(Input {
            key: format!("excitation.point_force[{}].at", i + 1),
            kind: InputKind::Position,
            field: Field::ForceAt(i),
        });
    }
    v
}

/// The raw values of `quantities` for scenario `s` (kinetic energy in J, sound power
/// in W), or why not.
/// An invalid scenario is an `Err(AcldError::InvalidInput)` from [`Layout::new`].
pub fn evaluate(s: &Scenario, at: &At, quantities: &[Quantity]) -> Result<Vec<f64>, AcldError> {
    let layout = Layout::new(s.clone())?;
    let model = Model::new(&layout)?;
    let n_freq = Quantity::natural_frequencies_needed(quantities);
    let modes = if n_freq > 0 {
        model.natural_frequencies(n_freq)?
    } else {
        Vec::new()
    };
    let needs_response = quantities
        .iter()
        .any(|q| !matches!(q, Quantity::NaturalFrequency(_)));
    let needs_max = quantities
        .iter()
        .any(|q| matches!(q, Quantity::MaxLossFactor | Quantity::MaxVoltage(_)));
    let needs_power = quantities.contains(&Quantity::PassiveSoundPower);
    let n = model.n_patches();
    // Band means: [eta_passive, eta_max, |V_1..V_n|, KE, W].
    let mut sums = vec![0.0; 4 + n];
    let freqs = at.freqs();
    if needs_response {
        let mut ws = model.workspace();
        let zeros = vec![c64::new(0.0, 0.0); n];
        let mut q = vec![c64::new(0.0, 0.0); model.n_dof()];
        // The unconstrained maximum (voltage limits are not part of this study).
        let unlimited = acld_core::SolveOptions::unlimited();
        let mut solver_ws = acld_core::SolverWorkspace::new();
        // The discretization's own far field: the element dofs are not modal amplitudes.
        let mut radiation = model.radiation_workspace();
        for &f in &freqs {
            let omega = 2.0 * PI * f;
            model.respond(omega, &mut ws)?;
            ws.response().amplitudes_into(&zeros, &mut q);
            sums[2 + n] += model.kinetic_energy(omega, &q);
            if needs_power {
                model.prepare_radiation(omega, &mut radiation);
                sums[3 + n] += model.sound_power(&radiation, &q);
            }
            if n > 0 {
                sums[0] += ws.problem().loss_factor(&zeros);
            }
            if needs_max && n > 0 {
                let sol = EigenMaximizer::new().solve(ws.problem(), &unlimited, &mut solver_ws)?;
                sums[1] += sol.loss_factor;
                for (k, v) in sol.voltages.iter().enumerate() {
                    sums[2 + k] += v.norm();
                }
            }
        }
    }
    let m = freqs.len() as f64;
    let out: Vec<f64> = quantities
        .iter()
        .map(|q| match *q {
            Quantity::NaturalFrequency(i) => modes.get(i - 1).map_or(f64::NAN, |m| m.freq_hz),
            Quantity::PassiveLossFactor => sums[0] / m,
            Quantity::MaxLossFactor => sums[1] / m,
            Quantity::MaxVoltage(k) => sums.get(1 + k).map_or(f64::NAN, |s| s / m),
            Quantity::PassiveKineticEnergy => sums[2 + n] / m,
            Quantity::PassiveSoundPower => sums[3 + n] / m,
        })
        .collect();
    if let Some((q, _)) = quantities.iter().zip(&out).find(|(_, v)| !v.is_finite()) {
        return Err(AcldError::NonFinite {
            what: q.key(),
            freq_hz: freqs[0],
        });
    }
    Ok(out)
}

/// Options of [`sensitivities`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Options {
    /// Relative step `h` (positions: `h` in xi).
    pub step: f64,
    /// `+-` range of relative inputs (fraction).
    pub range: f64,
    /// `+-` range of positions (m).
    pub range_m: f64,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            step: DEFAULT_STEP,
            range: DEFAULT_RANGE,
            range_m: DEFAULT_RANGE_M,
        }
    }
}

/// A perturbed evaluation.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// The raw values, one per quantity.
    Ok(Vec<f64>),
    /// The perturbed input leaves its valid range (the validation message).
    OutOfRange(String),
    /// The perturbed model could not be evaluated (the reason).
    Failed(String),
}

fn outcome(s: &Scenario, at: &At, qs: &[Quantity]) -> Outcome {
    match evaluate(s, at, qs) {
        Ok(v) => Outcome::Ok(v),
        Err(e @ AcldError::InvalidInput { .. }) => Outcome::OutOfRange(e.to_string()),
        Err(e) => Outcome::Failed(e.to_string()),
    }
}

/// The effect of one input on one quantity.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Effect {
    /// `d ln y / d ln p` (relative inputs) or `d ln y / dx` per mm (positions);
    /// `None` when not computable (see the input's `note`).
    pub elasticity: Option<f64>,
    /// The reported value (Hz, -, V, dB) at the low end of the range.
    pub low: Option<f64>,
    /// The reported value at the high end of the range.
    pub high: Option<f64>,
}

/// The effects of one input on every quantity.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct InputSensitivity {
    /// Dotted TOML path of the input.
    pub key: String,
    /// How it was perturbed.
    pub kind: InputKind,
    /// Its nominal value (SI; positions in xi).
    pub nominal: f64,
    /// The input's values at the ends of the range.
    pub range: [f64; 2],
    /// Whether the central difference was one-sided (at a bound of the valid range).
    pub one_sided: bool,
    /// Why something is missing: a zero nominal value, a range end out of the
    /// valid range (with the validation message), a failed evaluation.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub notes: Vec<String>,
    /// One per quantity, in the order of [`Study::quantities`].
    pub effects: Vec<Effect>,
}

impl InputSensitivity {
    /// The largest `|change|` over the range of quantity `i`: dB for dB quantities,
    /// percent of the nominal otherwise; 0 when unknown.
    pub fn largest_change(&self, study: &Study, i: usize) -> f64 {
        let e = &self.effects[i];
        [e.low, e.high]
            .iter()
            .flatten()
            .map(|v| study.change(i, *v).abs())
            .fold(0.0, f64::max)
    }
}

/// A nominal quantity.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct NominalQuantity {
    /// Key (see [`Quantity::key`]).
    pub key: String,
    /// Unit of the value.
    pub unit: &'static str,
    /// Nominal value.
    pub nominal: f64,
    #[serde(skip)]
    /// The quantity.
    pub quantity: Quantity,
}

/// A whole study.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Study {
    /// Where the frequency-dependent quantities are evaluated.
    pub at: At,
    /// Relative step used.
    pub step: f64,
    /// `+-` range of relative inputs (fraction).
    pub range_fraction: f64,
    /// `+-` range of positions (mm).
    pub range_mm: f64,
    /// The quantities and their nominal values.
    pub quantities: Vec<NominalQuantity>,
    /// One per input.
    pub inputs: Vec<InputSensitivity>,
}

impl Study {
    /// The change of quantity `i` from its nominal to the reported value `v`: dB for dB
    /// quantities, percent otherwise.
    pub fn change(&self, i: usize, v: f64) -> f64 {
        let q = &self.quantities[i];
        if q.quantity.is_db() {
            v - q.nominal
        } else {
            100.0 * (v / q.nominal - 1.0)
        }
    }

    /// Input indices sorted by the largest change of quantity `i` over the range,
    /// largest first.
    pub fn ranked(&self, i: usize) -> Vec<usize> {
        let mut idx: Vec<usize> = (0..self.inputs.len()).collect();
        idx.sort_by(|&a, &b| {
            self.inputs[b]
                .largest_change(self, i)
                .total_cmp(&self.inputs[a].largest_change(self, i))
        });
        idx
    }
}

/// The sensitivity of `quantities` at `at` to every input of `scenario` (parallel over
/// the inputs).
pub fn sensitivities(
    scenario: &Scenario,
    at: &At,
    quantities: &[Quantity],
    options: &Options,
) -> Result<Study, SensitivityError> {
    at.validate()?;
    if !(options.step > 0.0 && options.step <= 0.1) {
        return Err(SensitivityError::Option {
            option: "step".into(),
            value: readable(options.step),
            allowed: "0 < step <= 0.1".into(),
        });
    }
    if !(options.range > 0.0 && options.range < 1.0) {
        return Err(SensitivityError::Option {
            option: "range".into(),
            value: readable(options.range),
            allowed: "0 < range < 1 (a fraction)".into(),
        });
    }
    if !(options.range_m > 0.0 && options.range_m.is_finite()) {
        return Err(SensitivityError::Option {
            option: "range_mm".into(),
            value: readable(options.range_m * 1e3),
            allowed: "a positive length (mm)".into(),
        });
    }
    for q in quantities {
        let bad = match *q {
            Quantity::MaxVoltage(k) => k == 0 || k > scenario.patches.len(),
            Quantity::NaturalFrequency(n) => n == 0 || n > 48,
            _ => q.needs_patch() && scenario.patches.is_empty(),
        };
        if bad {
            return Err(SensitivityError::Quantity {
                quantity: q.key(),
                reason: format!(
                    "not defined for this scenario ({} {}; frequencies f1_hz to f48_hz)",
                    scenario.patches.len(),
                    if scenario.patches.len() == 1 {
                        "patch"
                    } else {
                        "patches"
                    }
                ),
            });
        }
    }
    let nominal = evaluate(scenario, at, quantities).map_err(SensitivityError::Nominal)?;
    let list = inputs(scenario);
    let h = options.step;
    let rows: Vec<InputSensitivity> = list
        .par_iter()
        .map(|input| one_input(scenario, at, quantities, input, h, options))
        .collect();
    Ok(Study {
        at: *at,
        step: h,
        range_fraction: options.range,
        range_mm: options.range_m * 1e3,
        quantities: quantities
            .iter()
            .zip(&nominal)
            .map(|(q, v)| NominalQuantity {
                key: q.key(),
                unit: q.unit(),
                nominal: q.display(*v),
                quantity: *q,
            })
            .collect(),
        inputs: rows,
    })
}

fn one_input(
    s: &Scenario,
    at: &At,
    qs: &[Quantity],
    input: &Input,
    h: f64,
    options: &Options,
) -> InputSensitivity {
    let p0 = input.get(s);
    let mut notes = Vec::new();
    let mut one_sided = false;
    let eval = |v: f64| outcome(&input.set(s, v), at, qs);
    let keys: Vec<String> = qs.iter().map(|q| q.key()).collect();
    // Derivative of ln y with respect to t, where p = p(t); `scale` turns d/dt into
    // the reported unit.
    let (elasticities, range): (Vec<Option<f64>>, [f64; 2]) = match input.kind {
        InputKind::Relative => {
            let range = [p0 * (1.0 - options.range), p0 * (1.0 + options.range)];
            if p0 == 0.0 {
                notes.push("nominal value 0: no relative sensitivity".into());
                (vec![None; qs.len()], range)
            } else {
                let d = central(
                    &eval,
                    |t| p0 * t.exp(),
                    h,
                    1.0,
                    &keys,
                    &mut one_sided,
                    &mut notes,
                );
                (d, range)
            }
        }
        InputKind::Position => {
            let dxi = options.range_m / s.beam.length;
            let range = [p0 - dxi, p0 + dxi];
            // xi = p0 + t; per mm of x = xi a.
            let per_mm = 1.0 / (s.beam.length * 1e3);
            let d = central(
                &eval,
                |t| p0 + t,
                h,
                per_mm,
                &keys,
                &mut one_sided,
                &mut notes,
            );
            (d, range)
        }
    };
    let ends: Vec<Outcome> = range.iter().map(|&v| eval(v)).collect();
    let label = ["low", "high"];
    for (o, l) in ends.iter().zip(label) {
        match o {
            Outcome::OutOfRange(m) => notes.push(format!("{l} end of the range: {m}")),
            Outcome::Failed(m) => notes.push(format!("{l} end of the range failed: {m}")),
            Outcome::Ok(_) => {}
        }
    }
    let value = |o: &Outcome, i: usize| match o {
        Outcome::Ok(v) => Some(qs[i].display(v[i])),
        _ => None,
    };
    let effects = (0..qs.len())
        .map(|i| Effect {
            elasticity: elasticities[i],
            low: value(&ends[0], i),
            high: value(&ends[1], i),
        })
        .collect();
    InputSensitivity {
        key: input.key.clone(),
        kind: input.kind,
        nominal: p0,
        range,
        one_sided,
        notes,
        effects,
    }
}

/// `d ln y / dt * scale` at `t = 0` for every quantity: the fourth-order central
/// difference `(-l(2h) + 8 l(h) - 8 l(-h) + l(-2h)) / 12h` of `l = ln y`, or, when a
/// point is out of range (a patch at a beam end), the one-sided fourth-order
/// `(-25 l(0) + 48 l(+-h) - 36 l(+-2h) + 16 l(+-3h) - 3 l(+-4h)) / (+-12h)`.
/// Each is checked against the second-order difference of the same points; where
/// they differ by more than [`REFINE_TOLERANCE`] (relative to `max(1, |S|)`: a
/// quantity that varies on the scale of the step, near a resonance or a singular
/// maximizer) that quantity is recomputed at `h / 8`, up to [`REFINEMENTS`] times,
/// while the gap keeps shrinking (below, round-off grows).
/// The complex-step test (`tests/complex_step.rs`) measured why: at `h = 1e-3` alone
/// `d ln |V| / dx` of a patch end was 22% off near 312 Hz, and `d ln KE / d ln a`
/// 6e-5 off at 700 Hz.
fn central(
    eval: &dyn Fn(f64) -> Outcome,
    p: impl Fn(f64) -> f64,
    h: f64,
    scale: f64,
    keys: &[String],
    one_sided: &mut bool,
    notes: &mut Vec<String>,
) -> Vec<Option<f64>> {
    let n = keys.len();
    let mut out: Vec<Option<f64>> = vec![None; n];
    let mut pending: Vec<bool> = vec![true; n];
    // The smallest gap between the two orders so far, per quantity.
    let mut best = vec![f64::INFINITY; n];
    let mut step = h;
    for round in 0..=REFINEMENTS {
        let mut tried = Vec::new();
        let Some((high, low)) = difference(eval, &p, step, n, one_sided, &mut tried) else {
            if round == 0 {
                notes.extend(tried);
            }
            break;
        };
        for i in 0..n {
            if !pending[i] {
                continue;
            }
            let (d, d2) = (high[i] * scale, low[i] * scale);
            let gap = (d - d2).abs();
            if gap.is_nan() || gap >= best[i] {
                // Round-off (e.g. the natural frequencies' fixed-point tolerance) grows
                // as the step shrinks, or the model is not smooth here: keep the last
                // better estimate, and say so where it is not converged.
                pending[i] = false;
                if best[i] > NOT_SMOOTH * 1f64.max(out[i].map_or(0.0, f64::abs)) {
                    notes.push(format!(
                        "`{}`: the differences do not converge as the step shrinks \
                         (to {step:e}); the model is not smooth in this input here",
                        keys[i]
                    ));
                }
                continue;
            }
            best[i] = gap;
            out[i] = d.is_finite().then_some(d);
            pending[i] = !(d.is_finite() && gap <= REFINE_TOLERANCE * 1f64.max(d.abs()));
        }
        if !pending.iter().any(|&p| p) {
            break;
        }
        step /= 8.0;
    }
    out
}

/// How far the fourth- and second-order differences may differ before the step is
/// refined (see [`central`]).
pub const REFINE_TOLERANCE: f64 = 1e-5;

/// How many times the step is divided by 8 at most (to `h / 512`).
pub const REFINEMENTS: usize = 3;

/// A gap between the two orders above this (relative to `max(1, |S|)`) that grows
/// as the step shrinks is reported as a model that is not smooth in the input.
const NOT_SMOOTH: f64 = 1e-3;

/// The fourth-order and the second-order differences of `ln y` in `t` at step `h`,
/// central if every point is in range, else one-sided; `None` if neither is.
fn difference(
    eval: &dyn Fn(f64) -> Outcome,
    p: &impl Fn(f64) -> f64,
    h: f64,
    n: usize,
    one_sided: &mut bool,
    notes: &mut Vec<String>,
) -> Option<(Vec<f64>, Vec<f64>)> {
    let logs = |t: f64, notes: &mut Vec<String>| -> Option<Vec<f64>> {
        match eval(p(t)) {
            Outcome::Ok(v) => Some(v.iter().map(|x| x.ln()).collect()),
            Outcome::OutOfRange(m) | Outcome::Failed(m) => {
                notes.push(format!("difference step {t:+e}: {m}"));
                None
            }
        }
    };
    let combine = |terms: &[(f64, &Vec<f64>)], denom: f64| -> Vec<f64> {
        (0..n)
            .map(|i| terms.iter().map(|(c, l)| c * l[i]).sum::<f64>() / denom)
            .collect()
    };
    let central: Option<Vec<Vec<f64>>> = [2.0, 1.0, -1.0, -2.0]
        .iter()
        .map(|&k| logs(k * h, notes))
        .collect();
    if let Some(l) = central {
        let (p2, p1, m1, m2) = (&l[0], &l[1], &l[2], &l[3]);
        return Some((
            combine(&[(-1.0, p2), (8.0, p1), (-8.0, m1), (1.0, m2)], 12.0 * h),
            combine(&[(1.0, p1), (-1.0, m1)], 2.0 * h),
        ));
    }
    for sign in [1.0, -1.0] {
        let mut side_notes = Vec::new();
        let l: Option<Vec<Vec<f64>>> = [0.0, 1.0, 2.0, 3.0, 4.0]
            .iter()
            .map(|&k| logs(sign * k * h, &mut side_notes))
            .collect();
        if let Some(l) = l {
            *one_sided = true;
            return Some((
                combine(
                    &[
                        (-25.0, &l[0]),
                        (48.0, &l[1]),
                        (-36.0, &l[2]),
                        (16.0, &l[3]),
                        (-3.0, &l[4]),
                    ],
                    sign * 12.0 * h,
                ),
                combine(
                    &[(-3.0, &l[0]), (4.0, &l[1]), (-1.0, &l[2])],
                    sign * 2.0 * h,
                ),
            ));
        }
    }
    None
}

/// One row of the slide study: the first two natural frequencies with the patch at
/// `[start, start + length]`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct SlideRow {
    /// Patch start (xi).
    pub start_xi: f64,
    /// Patch end (xi).
    pub end_xi: f64,
    /// First natural frequency (Hz).
    pub f1_hz: f64,
    /// Second natural frequency (Hz).
    pub f2_hz: f64,
}

/// `f1`, `f2` of `scenario` with its first patch (length kept) slid to each start
/// in `starts` (xi), in parallel.
pub fn slide(scenario: &Scenario, starts: &[f64]) -> Result<Vec<SlideRow>, AcldError> {
    let first = scenario.patches.first().ok_or_else(|| {
        acld_core::error::invalid("patch", "none", "one [[patch]] to slide along the beam")
    })?;
    let length = first.end - first.start;
    starts
        .par_iter()
        .map(|&start| {
            // Rounded to 1e-12: no 0.41000000000000003 in the output.
            let end = ((start + length) * 1e12).round() / 1e12;
            let s = scenario.clone().with_patch_extents(&[(start, end)])?;
            let v = evaluate(
                &s,
                &At::Freq { freq_hz: 1.0 },
                &[Quantity::NaturalFrequency(1), Quantity::NaturalFrequency(2)],
            )?;
            Ok(SlideRow {
                start_xi: start,
                end_xi: end,
                f1_hz: v[0],
                f2_hz: v[1],
            })
        })
        .collect()
}
