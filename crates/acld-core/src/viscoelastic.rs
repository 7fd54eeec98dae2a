//! Complex shear moduli of the viscoelastic layer (Eq. 24 and a constant model).
//!
//! A model is anything that implements [`ShearModulus`]; the embedded scenarios use
//! [`PaperEq24`] with the 3M ISD 112 values of Table 1. To add a model (a
//! fractional-derivative law, a measured table), implement the trait and put it
//! in [`ModulusModel::Custom`].

use crate::error::{invalid, Result};
use num_complex::Complex64 as c64;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// A frequency-dependent complex shear modulus `G(omega) = G' + j G''` (Pa).
pub trait ShearModulus: Send + Sync + std::fmt::Debug {
    /// `G` at angular frequency `omega_rad_s` (> 0).
    fn modulus(&self, omega_rad_s: f64) -> c64;
}

/// The paper's Eq. 24 (a one-term GHM-like law), with `w` in rad/s.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PaperEq24 {
    /// `kappa` (Pa): the low-frequency storage modulus.
    pub kappa: f64,
    /// `alpha_G` (-): the high-to-low stiffening; not the shear-strain `alpha` of Eq. 2.
    pub alpha: f64,
    /// `z` (-): damping ratio of the internal oscillator (Table 1's zeta-hat).
    pub zeta: f64,
    /// `W` (rad/s): the internal oscillator's frequency (Table 1's omega-hat).
    pub omega_hat: f64,
}

impl PaperEq24 {
    /// 3M ISD 112, Table 1: `kappa = 5e5 Pa`, `alpha = 6`, `zeta = 4`, `omega_hat = 1e4 rad/s`.
    pub const ISD112: PaperEq24 = PaperEq24 {
        kappa: 5e5,
        alpha: 6.0,
        zeta: 4.0,
        omega_hat: 1e4,
    };

    fn validate(&self, field: &str) -> Result<()> {
        positive(&format!("{field}.kappa"), self.kappa)?;
        non_negative(&format!("{field}.alpha"), self.alpha)?;
        positive(&format!("{field}.zeta"), self.zeta)?;
        positive(&format!("{field}.omega_hat"), self.omega_hat)
    }
}

impl ShearModulus for PaperEq24 {
    /// Eq. 24b-d.
    fn modulus(&self, w: f64) -> c64 {
        let (a, z, wh) = (self.alpha, self.zeta, self.omega_hat);
        let (w2, wh2) = (w * w, wh * wh);
        let g1 = self.kappa
            * (1.0
                + a * (w2 * w2 + (4.0 * z * z - 1.0) * wh2 * w2)
                    / (w2 * w2 + 2.0 * (2.0 * z * z - 1.0) * wh2 * w2 + wh2 * wh2));
        let eta = a * 2.0 * z * wh2 * wh * w
            / ((1.0 + a) * w2 * w2 + (4.0 * (1.0 + a) * z * z - 1.0) * wh2 * w2 + wh2 * wh2);
        c64::new(g1, g1 * eta)
    }
}

/// A frequency-independent modulus `G = storage (1 + j loss_factor)`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConstantModulus {
    /// `G'` (Pa).
    pub storage: f64,
    /// `G''/G'` (-).
    pub loss_factor: f64,
}

impl ShearModulus for ConstantModulus {
    fn modulus(&self, _w: f64) -> c64 {
        c64::new(self.storage, self.storage * self.loss_factor)
    }
}

/// The modulus model of a patch, as written in a scenario (`model = "paper-eq24"`
/// or `model = "constant"`), or a user's own model from Rust.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(tag = "model", rename_all = "kebab-case")]
pub enum ModulusModel {
    /// Eq. 24.
    PaperEq24(PaperEq24),
    /// A constant complex modulus.
    Constant(ConstantModulus),
    /// Any [`ShearModulus`] (Rust API only; not serializable).
    #[serde(skip)]
    Custom(Arc<dyn ShearModulus>),
}

impl PartialEq for ModulusModel {
    fn eq(&self, other: &Self) -> bool {
        match (self, other) {
            (Self::PaperEq24(a), Self::PaperEq24(b)) => a == b,
            (Self::Constant(a), Self::Constant(b)) => a == b,
            (Self::Custom(a), Self::Custom(b)) => Arc::ptr_eq(a, b),
            _ => false,
        }
    }
}

impl ModulusModel {
    /// Checks the parameters; `field` is the dotted path used in messages.
    pub fn validate(&self, field: &str) -> Result<()> {
        match self {
            Self::PaperEq24(p) => p.validate(field),
            Self::Constant(c) => {
                positive(&format!("{field}.storage"), c.storage)?;
                non_negative(&format!("{field}.loss_factor"), c.loss_factor)
            }
            Self::Custom(_) => Ok(()),
        }
    }
}

impl ShearModulus for ModulusModel {
    fn modulus(&self, w: f64) -> c64 {
        match self {
            Self::PaperEq24(p) => p.modulus(w),
            Self::Constant(c) => c.modulus(w),
            Self::Custom(m) => m.modulus(w),
        }
    }
}

pub(crate) fn positive(field: &str, v: f64) -> Result<()> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(invalid(field, v, "a finite number > 0"))
    }
}

pub(crate) fn non_negative(field: &str, v: f64) -> Result<()> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(invalid(field, v, "a finite number >= 0"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Eq. 24 limits: G' -> kappa at w -> 0 and kappa (1 + alpha) at w -> inf; eta -> 0 at both.
    #[test]
    fn eq24_limits() {
        let m = PaperEq24::ISD112;
        let lo = m.modulus(1e-5);
        let hi = m.modulus(1e12);
        assert!((lo.re / 5e5 - 1.0).abs() < 1e-12);
        assert!((hi.re / (5e5 * 7.0) - 1.0).abs() < 1e-9);
        assert!(lo.im / lo.re < 1e-6 && hi.im / hi.re < 1e-6);
    }

    /// Eq. 24 as printed, against an independent evaluation (Python, double precision).
    /// Note: Eq. 24c is not exactly the loss factor of the GHM term whose storage part
    /// is Eq. 24b (that would have `4(1+alpha)z^2 - 2 - alpha` in the middle term); the
    /// paper's formula is implemented as written, per MODEL.md section 4.
    #[test]
    fn eq24_reference_values() {
        let reference = [
            (1.0, 500074.61238348094, 15079.233983481636),
            (30.0, 565705.7300727702, 441688.4040701661),
            (150.0, 1582701.413450916, 1440321.2414378347),
            (1000.0, 3429166.1230166717, 579197.459841089),
            (10000.0, 3528806.9078507447, 37267.1530310095),
        ];
        for (f, g1, g2) in reference {
            let g = PaperEq24::ISD112.modulus(2.0 * std::f64::consts::PI * f);
            assert!(
                (g.re / g1 - 1.0).abs() < 1e-13 && (g.im / g2 - 1.0).abs() < 1e-13,
                "f = {f}: {g}"
            );
        }
    }
}
