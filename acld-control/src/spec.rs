//! The `[control]` table of a scenario TOML: the sensor, an optional low-pass, and per
//! patch either PD gains or a rational controller (one entry for all patches, or one
//! per patch).
//!
//! ```toml
//! [control]
//! sensor = 0.3            # a position xi in 0..1 of w, or "extension" or "slope"
//! cutoff_hz = 2000.0      # optional: first-order low-pass on the sensor signal
//! kp = [1.0e4]            # V per sensor unit, one per patch or one for all
//! kd = [2.0]              # V s per sensor unit, one per patch or one for all
//! # instead of kp/kd: V_k(s) = -H_k(s) y(s), H_k(s) = gain prod(s - zeros) / prod(s - poles)
//! [[control.rational]]
//! gain = 1.0
//! zeros = [[-100.0, 0.0]]                     # [re, im] in rad/s
//! poles = [[-1000.0, 0.0], [-2000.0, 0.0]]    # open left half-plane, proper H
//! ```
//!
//! Complex zeros and poles come in conjugate pairs, both written out. Errors name the
//! dotted field with entries numbered from 1 (`control.kp[2]` is patch 2's gain).

use crate::error::{ControlError, Result};
use crate::feedback::{Feedback, PatchLoop, Sensor};
use crate::rational::Rational;
use num_complex::Complex64 as c64;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Largest gain magnitude (as `--kp`/`--kd`).
pub const MAX_GAIN: f64 = 1e15;
/// Largest root magnitude (rad/s): 2 pi 1e9.
pub const MAX_ROOT: f64 = 2.0 * PI * 1e9;
/// Most poles of one rational controller.
pub const MAX_ORDER: usize = 20;

/// What `sensor` says: a position or a name.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(untagged)]
pub enum SensorSpec {
    /// `xi` of the point sensor of `w`.
    Position(f64),
    /// `"extension"` or `"slope"` (each patch its own).
    Named(String),
}

impl<'de> Deserialize<'de> for SensorSpec {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        struct V;
        impl serde::de::Visitor<'_> for V {
            type Value = SensorSpec;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a position xi from 0 to 1, \"extension\" or \"slope\"")
            }
            fn visit_f64<E>(self, v: f64) -> std::result::Result<SensorSpec, E> {
                Ok(SensorSpec::Position(v))
            }
            fn visit_i64<E>(self, v: i64) -> std::result::Result<SensorSpec, E> {
                Ok(SensorSpec::Position(v as f64))
            }
            fn visit_u64<E>(self, v: u64) -> std::result::Result<SensorSpec, E> {
                Ok(SensorSpec::Position(v as f64))
            }
            fn visit_str<E>(self, v: &str) -> std::result::Result<SensorSpec, E> {
                Ok(SensorSpec::Named(v.to_string()))
            }
        }
        d.deserialize_any(V)
    }
}

impl SensorSpec {
    /// How the table names `sensor` (a per-patch sensor by its kind).
    pub fn of(sensor: &Sensor) -> SensorSpec {
        match sensor {
            Sensor::Point { xi } => SensorSpec::Position(*xi),
            Sensor::Extension { .. } => SensorSpec::Named("extension".into()),
            Sensor::SlopeDifference { .. } => SensorSpec::Named("slope".into()),
        }
    }
}

/// One `[[control.rational]]` entry.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RationalSpec {
    /// The gain.
    pub gain: f64,
    /// Zeros `[re, im]` (rad/s).
    #[serde(default)]
    pub zeros: Vec<[f64; 2]>,
    /// Poles `[re, im]` (rad/s).
    #[serde(default)]
    pub poles: Vec<[f64; 2]>,
}

/// The `[control]` table as written.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControlTable {
    /// The sensor.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sensor: Option<SensorSpec>,
    /// First-order low-pass on the sensor signal (Hz).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cutoff_hz: Option<f64>,
    /// Proportional gains: one, or one per patch.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kp: Option<Vec<f64>>,
    /// Derivative gains: one, or one per patch.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kd: Option<Vec<f64>>,
    /// Rational controllers: one, or one per patch (instead of kp/kd).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub rational: Vec<RationalSpec>,
}

#[derive(Deserialize)]
struct Document {
    #[serde(default)]
    control: Option<ControlTable>,
}

fn invalid(field: String, value: impl ToString, allowed: impl Into<String>) -> ControlError {
    ControlError::Invalid {
        field,
        value: value.to_string(),
        allowed: allowed.into(),
    }
}

/// The `[control]` table of a whole scenario document (its other tables are not read
/// here); `None` without one. A type error or unknown key is reported with its line.
pub fn from_scenario_toml(text: &str) -> Result<Option<ControlTable>> {
    toml::from_str::<Document>(text)
        .map(|d| d.control)
        .map_err(|e| ControlError::Spec {
            message: e.to_string(),
        })
}

impl ControlTable {
    /// Parses the table on its own (the text of `[control]` and its subtables).
    pub fn from_toml_str(text: &str) -> Result<ControlTable> {
        Ok(from_scenario_toml(text)?.unwrap_or_default())
    }

    /// Writes it as a `[control]` table (what `tune` writes).
    pub fn to_toml_string(&self) -> String {
        #[derive(Serialize)]
        struct Doc<'a> {
            control: &'a ControlTable,
        }
        toml::to_string(&Doc { control: self }).unwrap_or_default()
    }

    /// `scenario_toml` (a whole scenario document) with this table as its `[control]`
    /// (one already there replaced), checked to parse back to this very table: the one
    /// writer of `tune` and `fit-controller`.
    pub fn with_scenario(&self, scenario_toml: &str) -> Result<String> {
        let mut doc: toml::Table = scenario_toml.parse().map_err(|e| ControlError::Spec {
            message: format!("the scenario's TOML does not parse: {e}"),
        })?;
        let body = if doc.remove("control").is_some() {
            toml::to_string(&doc).map_err(|e| ControlError::Spec {
                message: e.to_string(),
            })?
        } else {
            scenario_toml.to_string()
        };
        let full = format!("{}\n\n{}", body.trim_end(), self.to_toml_string());
        match from_scenario_toml(&full)? {
            Some(back) if back == *self => Ok(full),
            other => Err(ControlError::Spec {
                message: format!(
                    "internal error: the written [control] table reads back as {other:?}, not {self:?}"
                ),
            }),
        }
    }

    /// The sensor of patch `k` (0-based), checked.
    fn sensor_of(&self, k: usize) -> Result<Sensor> {
        let allowed = "a position xi from 0 to 1, \"extension\" or \"slope\"";
        match &self.sensor {
            None => Err(invalid(
                "control.sensor".into(),
                "missing",
                format!("{allowed} (or --sensor)"),
            )),
            Some(SensorSpec::Position(xi)) if xi.is_finite() && (0.0..=1.0).contains(xi) => {
                Ok(Sensor::Point { xi: *xi })
            }
            Some(SensorSpec::Named(n)) if n == "extension" => Ok(Sensor::Extension { patch: k }),
            Some(SensorSpec::Named(n)) if n == "slope" => Ok(Sensor::SlopeDifference { patch: k }),
            Some(SensorSpec::Position(xi)) => Err(invalid("control.sensor".into(), xi, allowed)),
            Some(SensorSpec::Named(n)) => Err(invalid(
                "control.sensor".into(),
                format!("\"{n}\""),
                allowed,
            )),
        }
    }

    /// The feedback law for `n_patches` patches, every field checked.
    pub fn feedback(&self, n_patches: usize) -> Result<Feedback> {
        if n_patches == 0 {
            return Err(invalid(
                "control".into(),
                "a table",
                "a scenario with at least one [[patch]]",
            ));
        }
        let count = |name: &str, n: usize| -> Result<()> {
            if n == 1 || n == n_patches {
                Ok(())
            } else {
                Err(invalid(
                    format!("control.{name}"),
                    format!("{n} entries"),
                    format!("one entry (shared by every patch), or one per patch ({n_patches})"),
                ))
            }
        };
        if let Some(f) = self.cutoff_hz {
            let top = acld_core::layout::FREQUENCY.1;
            if !(f.is_finite() && f > 0.0 && f <= top) {
                return Err(invalid(
                    "control.cutoff_hz".into(),
                    f,
                    format!("a frequency > 0, at most {top:e} Hz"),
                ));
            }
        }
        let gains = |name: &str, v: &Option<Vec<f64>>| -> Result<Vec<f64>> {
            let Some(v) = v else {
                return Ok(vec![0.0; n_patches]);
            };
            count(name, v.len())?;
            for (i, g) in v.iter().enumerate() {
                if !(g.is_finite() && g.abs() <= MAX_GAIN) {
                    return Err(invalid(
                        format!("control.{name}[{}]", i + 1),
                        g,
                        format!("a finite gain of magnitude at most {MAX_GAIN:e}"),
                    ));
                }
            }
            Ok((0..n_patches)
                .map(|k| if v.len() == 1 { v[0] } else { v[k] })
                .collect())
        };
        let pd = self.kp.is_some() || self.kd.is_some();
        if pd && !self.rational.is_empty() {
            return Err(invalid(
                "control.rational".into(),
                "given with kp/kd",
                "either kp/kd or [[control.rational]], not both",
            ));
        }
        if !pd && self.rational.is_empty() {
            return Err(invalid(
                "control".into(),
                "no law",
                "kp and/or kd, or [[control.rational]] entries",
            ));
        }
        let rationals: Vec<Option<Rational>> = if pd {
            vec![None; n_patches]
        } else {
            count("rational", self.rational.len())?;
            let parsed = self
                .rational
                .iter()
                .enumerate()
                .map(|(i, r)| r.check(&format!("control.rational[{}]", i + 1)))
                .collect::<Result<Vec<_>>>()?;
            (0..n_patches)
                .map(|k| Some(parsed[if parsed.len() == 1 { 0 } else { k }].clone()))
                .collect()
        };
        let (kp, kd) = (gains("kp", &self.kp)?, gains("kd", &self.kd)?);
        let loops = (0..n_patches)
            .map(|k| {
                Ok(PatchLoop {
                    sensor: self.sensor_of(k)?,
                    kp: kp[k],
                    kd: kd[k],
                    rational: rationals[k].clone(),
                })
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(Feedback {
            loops,
            cutoff_hz: self.cutoff_hz,
        })
    }
}

impl RationalSpec {
    /// The entry of `gain prod(s - zeros) / prod(s - poles)` (rad/s).
    pub fn of(gain: f64, zeros: &[c64], poles: &[c64]) -> RationalSpec {
        let pairs = |v: &[c64]| v.iter().map(|z| [z.re, z.im]).collect();
        RationalSpec {
            gain,
            zeros: pairs(zeros),
            poles: pairs(poles),
        }
    }

    /// Checks the entry (at dotted path `at`) and makes the controller.
    pub fn check(&self, at: &str) -> Result<Rational> {
        if !(self.gain.is_finite() && self.gain.abs() <= 1e300) {
            return Err(invalid(format!("{at}.gain"), self.gain, "a finite gain"));
        }
        let roots = |name: &str, v: &[[f64; 2]], lhp: bool| -> Result<Vec<c64>> {
            let out: Vec<c64> = v.iter().map(|r| c64::new(r[0], r[1])).collect();
            for (j, r) in out.iter().enumerate() {
                let field = format!("{at}.{name}[{}]", j + 1);
                let shown = format!("[{}, {}]", r.re, r.im);
                if !(r.re.is_finite() && r.im.is_finite() && r.norm() <= MAX_ROOT) {
                    return Err(invalid(
                        field,
                        shown,
                        format!("[re, im] finite, of magnitude at most {MAX_ROOT:e} rad/s"),
                    ));
                }
                if lhp && r.re >= 0.0 {
                    return Err(invalid(
                        field,
                        shown,
                        "a pole in the open left half-plane (re < 0)",
                    ));
                }
                // Conjugate pairs, both written: the same count of r and conj(r).
                let n_r = out.iter().filter(|x| **x == *r).count();
                let n_c = out.iter().filter(|x| **x == r.conj()).count();
                if r.im != 0.0 && n_r != n_c {
                    return Err(invalid(
                        field,
                        shown,
                        format!(
                            "complex {name} in conjugate pairs: add [{}, {}]",
                            r.re, -r.im
                        ),
                    ));
                }
            }
            Ok(out)
        };
        let zeros = roots("zeros", &self.zeros, false)?;
        let poles = roots("poles", &self.poles, true)?;
        if poles.len() > MAX_ORDER {
            return Err(invalid(
                format!("{at}.poles"),
                format!("{} poles", poles.len()),
                format!("at most {MAX_ORDER}"),
            ));
        }
        if zeros.len() > poles.len() {
            return Err(invalid(
                format!("{at}.zeros"),
                format!("{} zeros over {} poles", zeros.len(), poles.len()),
                "a proper controller: no more zeros than poles",
            ));
        }
        Ok(Rational {
            gain: self.gain,
            zeros,
            poles,
        })
    }
}
