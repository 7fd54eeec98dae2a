//! The report's statement of the one-term GHM against Eq. 24c (`acld::report::ghm`):
//! its scan against the closed forms of docs/model.md section 6.
#![cfg(feature = "control")]

use acld::core::viscoelastic::{ConstantModulus, ModulusModel, PaperEq24};
use acld::report::ghm::{compare, statement};
use std::f64::consts::PI;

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
        assert!(
            (c.max_rel / top - 1.0).abs() < 1e-7,
            "{p:?}: {} vs {top}",
            c.max_rel
        );
        assert!(
            (c.max_rel_hz / f_top - 1.0).abs() < 1e-3,
            "{p:?}: {} vs {f_top}",
            c.max_rel_hz
        );
        assert!(c.min_rel > 0.0, "{p:?}: the GHM is above Eq. 24c");
        assert!(c.storage_rel < 1e-12, "{p:?}: storage {}", c.storage_rel);
        let r = 0.01 * f_top * 2.0 * PI / p.omega_hat;
        let closed = (1.0 + a) * r * r
            / ((1.0 + a) * r.powi(4) + (4.0 * (1.0 + a) * z * z - 2.0 - a) * r * r + 1.0);
        assert!(
            (c.at_from / closed - 1.0).abs() < 1e-9,
            "{p:?}: {} vs {closed}",
            c.at_from
        );
    }
}

#[test]
fn other_laws_have_no_statement() {
    let m = ModulusModel::Constant(ConstantModulus::new(1e6, 0.3).unwrap());
    assert!(statement(&m, 1.0, 1e4).is_none());
    let s = statement(&ModulusModel::PaperEq24(PaperEq24::ISD112), 1.0, 1e4).unwrap();
    assert!(s.contains("+1.57"), "{s}");
}
