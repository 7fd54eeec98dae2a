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
    /// The largest `eta_GHM / eta_24c - 1` on the scan.
    pub max_rel: f64,
    /// Where it is (Hz).
    pub max_rel_hz: f64,
    /// The smallest `eta_GHM / eta_24c - 1` on the scan (positive: the GHM is above
    /// Eq. 24c everywhere on it).
    pub min_rel: f64,
    /// `eta_GHM / eta_24c - 1` at the scan's lowest frequency.
    pub at_from: f64,
    /// The same at its highest.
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
