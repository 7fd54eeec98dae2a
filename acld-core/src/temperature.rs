//! Temperature shift of a viscoelastic modulus (time-temperature superposition).
//!
//! The modulus at frequency `f` and temperature `T` is the reference-temperature
//! modulus at the reduced frequency `f a_T`: a thermorheologically simple material.
//! `a_T` comes from the Williams-Landel-Ferry law or from an Arrhenius law.

use crate::error::{invalid, Result};
use serde::{Deserialize, Serialize};

/// Temperatures accepted (C): from absolute zero (excluded) to 1000 C.
pub const TEMPERATURE_C: (f64, f64) = (-273.15, 1000.0);

/// Largest `|log10 a_T|` accepted: 60 decades of frequency shift, well past any
/// measured master curve, and far from overflow of `f a_T`.
pub const MAX_LOG10_SHIFT: f64 = 60.0;

/// Universal gas constant (J/(mol K)).
pub const GAS_CONSTANT: f64 = 8.314_462_618;

/// Williams-Landel-Ferry: `log10 a_T = -c1 (T - T_ref) / (c2 + T - T_ref)`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Wlf {
    /// `C1` (-).
    pub c1: f64,
    /// `C2` (K, equivalently C for a difference).
    pub c2: f64,
    /// Reference temperature `T_ref` (C).
    pub t_ref_c: f64,
}

/// Arrhenius: `ln a_T = (E_a / R) (1 / T - 1 / T_ref)`, temperatures in kelvin.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Arrhenius {
    /// Activation energy `E_a` (J/mol).
    pub activation_energy_j_mol: f64,
    /// Reference temperature `T_ref` (C).
    pub t_ref_c: f64,
}

/// A temperature shift law.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TemperatureShift {
    /// WLF.
    Wlf(Wlf),
    /// Arrhenius.
    Arrhenius(Arrhenius),
}

/// Refuses a temperature (C) outside [`TEMPERATURE_C`] (absolute zero excluded).
pub fn check_temperature(field: &str, t_c: f64) -> Result<()> {
    if t_c.is_finite() && t_c > TEMPERATURE_C.0 && t_c <= TEMPERATURE_C.1 {
        Ok(())
    } else {
        Err(invalid(
            field,
            t_c,
            format!(
                "a finite temperature above {} C (absolute zero), at most {} C",
                TEMPERATURE_C.0, TEMPERATURE_C.1
            ),
        ))
    }
}

impl TemperatureShift {
    /// The reference temperature (C), at which `a_T = 1`.
    pub fn t_ref_c(&self) -> f64 {
        match self {
            Self::Wlf(w) => w.t_ref_c,
            Self::Arrhenius(a) => a.t_ref_c,
        }
    }

    /// The TOML key of the law (`wlf` or `arrhenius`).
    pub fn key(&self) -> &'static str {
        match self {
            Self::Wlf(_) => "wlf",
            Self::Arrhenius(_) => "arrhenius",
        }
    }

    /// Checks the constants; `field` is the modulus' dotted path.
    pub fn validate(&self, field: &str) -> Result<()> {
        let f = format!("{field}.{}", self.key());
        check_temperature(&format!("{f}.t_ref_c"), self.t_ref_c())?;
        match self {
            Self::Wlf(w) => {
                for (name, v) in [("c1", w.c1), ("c2", w.c2)] {
                    if !(v.is_finite() && v > 0.0 && v <= 1e4) {
                        return Err(invalid(
                            format!("{f}.{name}"),
                            v,
                            "a finite number > 0, at most 1e4",
                        ));
                    }
                }
                Ok(())
            }
            Self::Arrhenius(a) => {
                let e = a.activation_energy_j_mol;
                if e.is_finite() && e > 0.0 && e <= 1e7 {
                    Ok(())
                } else {
                    Err(invalid(
                        format!("{f}.activation_energy_j_mol"),
                        e,
                        "a finite number > 0, at most 1e7 J/mol",
                    ))
                }
            }
        }
    }

    /// `log10 a_T` at `t_c` (C); `field` names the temperature in messages. WLF is
    /// refused where `c2 + T - T_ref <= 0` (its pole; below it the law has no meaning).
    pub fn log10_shift(&self, t_c: f64, field: &str) -> Result<f64> {
        check_temperature(field, t_c)?;
        let l = match self {
            Self::Wlf(w) => {
                let d = t_c - w.t_ref_c;
                if w.c2 + d <= 0.0 {
                    return Err(invalid(
                        field,
                        t_c,
                        format!(
                            "a temperature above T_ref - c2 = {} C (the WLF law's pole: c2 + T - T_ref must be > 0)",
                            w.t_ref_c - w.c2
                        ),
                    ));
                }
                -w.c1 * d / (w.c2 + d)
            }
            Self::Arrhenius(a) => {
                let (t, t0) = (t_c - TEMPERATURE_C.0, a.t_ref_c - TEMPERATURE_C.0);
                a.activation_energy_j_mol / GAS_CONSTANT * (1.0 / t - 1.0 / t0)
                    / std::f64::consts::LN_10
            }
        };
        if l.is_finite() && l.abs() <= MAX_LOG10_SHIFT {
            Ok(l)
        } else {
            Err(invalid(
                field,
                t_c,
                format!(
                    "a temperature whose shift |log10 a_T| is at most {MAX_LOG10_SHIFT} (here {l:.3e})"
                ),
            ))
        }
    }

    /// `a_T` at `t_c` (C).
    pub fn shift_factor(&self, t_c: f64, field: &str) -> Result<f64> {
        Ok(10f64.powf(self.log10_shift(t_c, field)?))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// WLF by hand, its pole refused; Arrhenius by hand.
    #[test]
    fn shift_laws() {
        let w = TemperatureShift::Wlf(Wlf {
            c1: 8.86,
            c2: 101.6,
            t_ref_c: 20.0,
        });
        assert_eq!(w.log10_shift(20.0, "t").unwrap(), 0.0);
        let l = w.log10_shift(50.0, "t").unwrap();
        assert!((l - (-8.86 * 30.0 / 131.6)).abs() < 1e-14);
        let e = w.log10_shift(20.0 - 101.6, "temperature_c").unwrap_err();
        assert!(e.to_string().contains("temperature_c") && e.to_string().contains("pole"));
        let a = TemperatureShift::Arrhenius(Arrhenius {
            activation_energy_j_mol: 2e5,
            t_ref_c: 20.0,
        });
        let la = a.log10_shift(40.0, "t").unwrap();
        let by_hand = 2e5 / 8.314462618 * (1.0 / 313.15 - 1.0 / 293.15) / 10f64.ln();
        assert!((la - by_hand).abs() < 1e-12);
        assert!(a.log10_shift(-300.0, "t").is_err());
    }
}
