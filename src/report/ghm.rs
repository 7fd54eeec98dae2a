//! The report's statement of the modulus the time-domain realization uses: a
//! patch's `paper-eq24` becomes the one-term GHM of the same parameters
//! (`Ghm::from_eq24`), whose storage modulus is Eq. 24b exactly and whose loss
//! factor is not Eq. 24c as printed (docs/model.md section 6). The numbers are
//! computed here, from the two laws, on the scenario's own modulus.

use acld_core::viscoelastic::{Ghm, ModulusModel, PaperEq24, ShearModulus};
use std::f64::consts::PI;

/// Log-spaced frequencies per decade of the scan.
const PER_DECADE: usize = 20_000;

/// How the one-term GHM's loss factor compares with Eq. 24c over `from_hz..to_hz`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Comparison {
    /// The largest `eta_GHM / eta_24c - 1` on the scan, and where (Hz).
    pub max_rel: f64,
    pub max_rel_hz: f64,
    /// The smallest `eta_GHM / eta_24c - 1` on the scan (positive: the GHM is above
    /// Eq. 24c everywhere on it).
    pub min_rel: f64,
    /// `eta_GHM / eta_24c - 1` at each end of the scan.
    pub at_from: f64,
    pub at_to: f64,
    /// The largest storage-modulus difference `|G'_GHM / G'_24b - 1|` (rounding:
    /// the same Eq. 24b).
    pub storage_rel: f64,
}

fn rel(p: &PaperEq24, g: &Ghm, f: f64) -> (f64, f64) {
    let w = 2.0 * PI * f;
    let (e, h) = (p.modulus(w), g.modulus(w));
    (
        (h.im / h.re) / (e.im / e.re) - 1.0,
        (h.re / e.re - 1.0).abs(),
    )
}

/// The two laws of `p` on a logarithmic grid of `from_hz..to_hz`.
pub fn compare(p: &PaperEq24, from_hz: f64, to_hz: f64) -> Comparison {
    let g = Ghm::from_eq24(p);
    let decades = (to_hz / from_hz).log10();
    let n = ((decades * PER_DECADE as f64).ceil() as usize).max(1);
    let mut c = Comparison {
        max_rel: f64::NEG_INFINITY,
        max_rel_hz: from_hz,
        min_rel: f64::INFINITY,
        at_from: rel(p, &g, from_hz).0,
        at_to: rel(p, &g, to_hz).0,
        storage_rel: 0.0,
    };
    for i in 0..=n {
        let f = from_hz * 10f64.powf(decades * i as f64 / n as f64);
        let (r, s) = rel(p, &g, f);
        if r > c.max_rel {
            c.max_rel = r;
            c.max_rel_hz = f;
        }
        c.min_rel = c.min_rel.min(r);
        c.storage_rel = c.storage_rel.max(s);
    }
    c
}

/// The paragraph for the control section: for the first patch of `modulus` on
/// Eq. 24 (None for other laws, which the realization takes as given or refuses).
pub fn statement(modulus: &ModulusModel, from_hz: f64, to_hz: f64) -> Option<String> {
    let ModulusModel::PaperEq24(p) = modulus.base() else {
        return None;
    };
    let c = compare(p, from_hz, to_hz);
    let pct = |x: f64| format!("{:+.3}%", 100.0 * x);
    Some(format!(
        "The time-domain realization cannot take Eq. 24 as printed: it takes the one-term \
         GHM of the same parameters (kappa = {:.4e} Pa, alpha = {}, zeta = {}, omega-hat = {:.4e} rad/s), \
         whose storage modulus is Eq. 24b (equal to {:.1e} here) and whose loss factor has \
         `4 (1 + alpha) z^2 - 2 - alpha` where Eq. 24c prints `4 (1 + alpha) z^2 - 1` \
         (docs/model.md section 6). Over {from_hz}-{to_hz} Hz ({PER_DECADE} log-spaced points a decade) \
         the GHM's loss factor is above Eq. 24c's everywhere ({} at least), by at most {} \
         (at {:.1} Hz; {} at {from_hz} Hz, {} at {to_hz} Hz). So the poles and margins below are \
         of a core that damps up to that much more than the frequency-domain sweeps' core; \
         the closed-loop kinetic energies are computed with the scenario's modulus.\n\n",
        p.kappa,
        p.alpha,
        p.zeta,
        p.omega_hat,
        c.storage_rel,
        pct(c.min_rel),
        pct(c.max_rel),
        c.max_rel_hz,
        pct(c.at_from),
        pct(c.at_to),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The scan's maximum against the closed form of docs/model.md section 6:
    /// `eta_GHM / eta_24c - 1 = (1 + a) r^2 / ((1 + a) r^4 + (4 (1 + a) z^2 - 2 - a) r^2 + 1)`,
    /// largest at `r = w / W = (1 + a)^(-1/4)`, where it is
    /// `(1 + a) / (2 sqrt(1 + a) + 4 (1 + a) z^2 - 2 - a)`.
    #[test]
    fn scan_maximum_is_the_closed_form() {
        for p in [
            PaperEq24::ISD112,
            PaperEq24::new(1e6, 2.0, 1.5, 3e3).unwrap(),
            PaperEq24::new(2e5, 20.0, 0.7, 5e4).unwrap(),
        ] {
            let (a, z) = (p.alpha, p.zeta);
            let top = (1.0 + a) / (2.0 * (1.0 + a).sqrt() + 4.0 * (1.0 + a) * z * z - 2.0 - a);
            let f_top = (1.0 + a).powf(-0.25) * p.omega_hat / (2.0 * PI);
            let c = compare(&p, f_top / 100.0, f_top * 100.0);
            assert!((c.max_rel / top - 1.0).abs() < 1e-7, "{p:?}: {} vs {top}", c.max_rel);
            assert!((c.max_rel_hz / f_top - 1.0).abs() < 1e-3, "{p:?}: {} vs {f_top}", c.max_rel_hz);
            assert!(c.min_rel > 0.0, "{p:?}: the GHM is above Eq. 24c");
            assert!(c.storage_rel < 1e-12, "{p:?}: storage {}", c.storage_rel);
            let r = 0.01 * f_top * 2.0 * PI / p.omega_hat;
            let closed = (1.0 + a) * r * r
                / ((1.0 + a) * r.powi(4) + (4.0 * (1.0 + a) * z * z - 2.0 - a) * r * r + 1.0);
            assert!((c.at_from / closed - 1.0).abs() < 1e-9, "{p:?}: {} vs {closed}", c.at_from);
        }
    }

    #[test]
    fn other_laws_have_no_statement() {
        let m = ModulusModel::Constant(
            acld_core::viscoelastic::ConstantModulus::new(1e6, 0.3).unwrap(),
        );
        assert!(statement(&m, 1.0, 1e4).is_none());
        let s = statement(&ModulusModel::PaperEq24(PaperEq24::ISD112), 1.0, 1e4).unwrap();
        assert!(s.contains("+1.57"), "{s}");
    }
}
