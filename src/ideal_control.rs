//! From an ideal open-loop strategy to a causal controller: the sensor-to-voltage
//! transfer function `H*(w) = -V*(w) / y(w)` a strategy implies for the reference
//! load (so that `V = -H y`, the `[control]` convention), and the stable proper
//! rational `H(s)` fitted to it per patch, optionally behind a roll-off. Shared by
//! `acld fit-controller` and the report's tuning section.

use crate::evaluate::{Evaluator, EvaluatorOptions};
use acld_control::fit::{fit, Fit, FitMethod, ZerosPolesGain};
use acld_control::{Feedback, PatchLoop, Rational, Sensor};
use acld_core::{Layout, Model, Objective};
use num_complex::Complex64 as c64;
use rayon::prelude::*;
use std::f64::consts::PI;

/// An open-loop strategy whose voltage a controller is to reproduce.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Ideal {
    /// The maximum loss factor (Eq. 20).
    MaxLossFactor,
    /// The minimum host kinetic energy.
    MinKineticEnergy,
    /// The minimum radiated sound power.
    MinSoundPower,
}

impl Ideal {
    /// Every strategy, in the report's order.
    pub const ALL: [Ideal; 3] = [
        Ideal::MaxLossFactor,
        Ideal::MinKineticEnergy,
        Ideal::MinSoundPower,
    ];

    /// The command-line name (`max`, `min-ke`, `min-power`).
    pub fn cli_name(&self) -> &'static str {
        match self {
            Ideal::MaxLossFactor => "max",
            Ideal::MinKineticEnergy => "min-ke",
            Ideal::MinSoundPower => "min-power",
        }
    }

    /// The strategy of a command-line name.
    pub fn from_cli(name: &str) -> Option<Ideal> {
        Ideal::ALL.into_iter().find(|i| i.cli_name() == name)
    }

    /// In words.
    pub fn describe(&self) -> &'static str {
        match self {
            Ideal::MaxLossFactor => "max loss factor",
            Ideal::MinKineticEnergy => "min kinetic energy",
            Ideal::MinSoundPower => "min sound power",
        }
    }

    fn extra(&self) -> Option<Objective> {
        match self {
            Ideal::MaxLossFactor => None,
            Ideal::MinKineticEnergy => Some(Objective::KineticEnergy),
            Ideal::MinSoundPower => Some(Objective::SoundPower),
        }
    }
}

/// One band frequency under an ideal strategy.
#[derive(Clone, Debug, PartialEq)]
pub struct IdealPoint {
    /// Frequency (Hz).
    pub freq_hz: f64,
    /// The strategy's voltage per patch (V).
    pub voltages: Vec<c64>,
    /// The sensor's reading under it (sensor unit).
    pub sensor: c64,
    /// Host kinetic energy (dB re 1e-12 J).
    pub kinetic_energy_db: f64,
    /// Radiated sound power (dB re 1e-12 W).
    pub sound_power_db: Option<f64>,
}

impl IdealPoint {
    /// `H*_k = -V*_k / y`.
    pub fn transfer(&self, k: usize) -> c64 {
        -self.voltages[k] / self.sensor
    }
}

/// Each strategy of `ideals` at each of `freqs_hz` (in parallel), with `sensor`'s
/// reading under it: one list per strategy, in the order asked.
pub fn ideal_points(
    layout: &Layout,
    sensor: Sensor,
    ideals: &[Ideal],
    freqs_hz: &[f64],
) -> Result<Vec<Vec<IdealPoint>>, String> {
    let extras: Vec<Objective> = ideals.iter().filter_map(|i| i.extra()).collect();
    let evaluator = Evaluator::new(
        layout,
        EvaluatorOptions {
            sound_power: true,
            ..Default::default()
        },
    )?
    .with_strategies(&extras)?;
    let model = Model::new(layout).map_err(|e| e.to_string())?;
    let row = sensor.row(&model).map_err(|e| e.to_string())?;
    let per_freq: Vec<Vec<IdealPoint>> = freqs_hz
        .par_iter()
        .map_init(
            || (evaluator.workspace(), model.workspace()),
            |(ews, ws), &f| -> Result<Vec<IdealPoint>, String> {
                let point = evaluator.evaluate_with(f, ews).map_err(|e| e.to_string())?;
                model.respond(2.0 * PI * f, ws).map_err(|e| e.to_string())?;
                ideals
                    .iter()
                    .map(|ideal| {
                        let r = match ideal.extra() {
                            None => point.max(),
                            Some(o) => point.strategies.extra(o).and_then(|x| x.as_ref()),
                        }
                        .ok_or_else(|| {
                            format!(
                                "the `{}` strategy has no answer at {f} Hz (see `acld eval --freq {f}`)",
                                ideal.cli_name()
                            )
                        })?;
                        let v: Vec<c64> =
                            r.voltages.iter().map(|x| c64::new(x.re, x.im)).collect();
                        let q = ws.response().amplitudes(&v);
                        let y: c64 = q.iter().zip(&row).map(|(a, c)| a * c).sum();
                        Ok(IdealPoint {
                            freq_hz: f,
                            voltages: v,
                            sensor: y,
                            kinetic_energy_db: r.kinetic_energy_db,
                            sound_power_db: r.sound_power_db,
                        })
                    })
                    .collect()
            },
        )
        .collect::<Result<_, String>>()?;
    Ok((0..ideals.len())
        .map(|j| per_freq.iter().map(|p| p[j].clone()).collect())
        .collect())
}

/// A roll-off behind the fitted part: `H(s) = G(s) (w_c / (s + w_c))^order`, `G`
/// fitted to `H* (1 + j w / w_c)^order`, so that the fit in the band is the same
/// and `H` falls by `20 order` dB a decade above `w_c`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RollOff {
    /// The corner (Hz).
    pub corner_hz: f64,
    /// Its order (real poles at `-w_c`).
    pub order: u32,
}

impl RollOff {
    /// `(1 + s / w_c)^order`: what the fitted part must be times the roll-off.
    fn inverse(&self, s: c64) -> c64 {
        (c64::new(1.0, 0.0) + s / (2.0 * PI * self.corner_hz)).powu(self.order)
    }
}

/// A fitted controller of one patch.
#[derive(Clone, Debug)]
pub struct FittedController {
    /// The fit kept (the smallest rms relative error) of the fitted part.
    pub fit: Fit,
    /// Every method's fit.
    pub all: Vec<Fit>,
    /// The roll-off behind it, if any.
    pub roll_off: Option<RollOff>,
    /// The whole controller (the fitted part times the roll-off).
    pub zpk: ZerosPolesGain,
}

impl FittedController {
    /// `H(s)`.
    pub fn at(&self, s: c64) -> c64 {
        self.zpk.at(s)
    }
}

/// `H*` of patch `patch` over `points` fitted at order `order` by each of `methods`
/// (the smallest rms relative error kept), behind `roll_off` if given; the result is
/// checked stable and proper.
pub fn fit_controller(
    points: &[IdealPoint],
    patch: usize,
    order: usize,
    methods: &[FitMethod],
    roll_off: Option<RollOff>,
) -> Result<FittedController, String> {
    let samples: Vec<(f64, c64)> = points
        .iter()
        .map(|p| {
            let w = 2.0 * PI * p.freq_hz;
            let r = roll_off.map_or(c64::new(1.0, 0.0), |r| r.inverse(c64::new(0.0, w)));
            (w, p.transfer(patch) * r)
        })
        .collect();
    let all: Vec<Fit> = methods
        .iter()
        .map(|&m| fit(&samples, order, m))
        .collect::<Result<_, _>>()
        .map_err(|e| format!("patch {}: {e}", patch + 1))?;
    let best = all
        .iter()
        .min_by(|a, b| a.rms_relative_error.total_cmp(&b.rms_relative_error))
        .cloned()
        .ok_or("no fit method")?;
    let mut zpk = best
        .model
        .to_zpk(best.omega0)
        .map_err(|e| format!("patch {}: {e}", patch + 1))?;
    if let Some(r) = roll_off {
        let wc = 2.0 * PI * r.corner_hz;
        zpk.poles
            .extend(std::iter::repeat_n(c64::new(-wc, 0.0), r.order as usize));
        zpk.gain *= wc.powi(r.order as i32);
    }
    if !zpk.is_stable_proper() {
        return Err(format!(
            "patch {}: the fitted controller is not stable and proper (poles {:?}, {} zeros)",
            patch + 1,
            zpk.poles,
            zpk.zeros.len()
        ));
    }
    Ok(FittedController {
        fit: best,
        all,
        roll_off,
        zpk,
    })
}

/// The feedback law `V_k = -H_k y` of fitted controllers (one per patch), `sensor`
/// shared (a per-patch sensor is each patch's own).
pub fn feedback(sensor: Sensor, controllers: &[FittedController]) -> Feedback {
    Feedback {
        loops: controllers
            .iter()
            .enumerate()
            .map(|(k, c)| PatchLoop {
                sensor: match sensor {
                    Sensor::Extension { .. } => Sensor::Extension { patch: k },
                    Sensor::SlopeDifference { .. } => Sensor::SlopeDifference { patch: k },
                    s => s,
                },
                kp: 0.0,
                kd: 0.0,
                rational: Some(Rational {
                    gain: c.zpk.gain,
                    zeros: c.zpk.zeros.clone(),
                    poles: c.zpk.poles.clone(),
                }),
            })
            .collect(),
        cutoff_hz: None,
    }
}
