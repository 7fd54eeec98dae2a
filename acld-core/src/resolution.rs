//! The frequency up to which a discretization resolves the beam (the 1e-4 / 0.002 dB
//! target of the defaults), one estimate shared by the frequency-domain warning
//! (`acld::evaluate::basis_warning`) and the state space's `resolves_to_hz`
//! (acld-control).

use crate::layout::Scenario;
use std::f64::consts::PI;

/// The highest frequency the retained modes resolve, estimated, and from what.
#[derive(Clone, Debug, PartialEq)]
pub struct BasisLimit {
    /// The estimate (Hz).
    pub freq_hz: f64,
    /// What sets it, in words (e.g. "the 12th flexural mode of the host beam").
    pub what: String,
}

/// Estimates the highest frequency the layout's basis resolves: the natural
/// frequency of the highest retained flexural mode of the host beam (Euler-Bernoulli,
/// `f = beta^2 / (2 pi a^2) sqrt(E h^2 / 12 rho)`; the patches shift it by their mass
/// and stiffness) or of the highest retained axial mode of a constraining layer
/// (`f = N3 c / 2 L`, `c = sqrt(E_c / rho_c)`, free-free on the patch), whichever is
/// lower. Beyond it the response and the loss factors are those of a truncated basis.
pub fn basis_limit(s: &Scenario) -> BasisLimit {
    let b = &s.beam;
    if s.discretization.method == crate::layout::Method::Elements {
        return elements_limit(s);
    }
    let n5 = s.modes.flexural;
    let shapes = crate::modes::ModeShapes::new(b.boundary, n5);
    let beta = shapes.beta(n5 - 1);
    let flexural = beta * beta / (2.0 * PI * b.length * b.length)
        * (b.youngs_modulus * b.thickness * b.thickness / (12.0 * b.density)).sqrt();
    let mut limit = BasisLimit {
        freq_hz: flexural,
        what: format!(
            "the natural frequency of the {} flexural mode (modes.flexural = {n5}) of the host beam",
            ordinal(n5)
        ),
    };
    let n3 = s.modes.longitudinal;
    for (k, p) in s.patches.iter().enumerate() {
        let c = (p.piezo.youngs_modulus / p.piezo.density).sqrt();
        let f = n3 as f64 * c / (2.0 * (p.end - p.start) * b.length);
        if f < limit.freq_hz {
            limit = BasisLimit {
                freq_hz: f,
                what: format!(
                    "the {} axial mode (modes.longitudinal = {n3}) of patch {}'s constraining layer",
                    ordinal(n3),
                    k + 1
                ),
            };
        }
    }
    limit
}

/// The highest frequency `elements` per beam length resolve to the target (1e-4,
/// 0.002 dB): where the host's bending wavelength `2 pi / k`,
/// `k^4 = omega^2 12 rho / (E h^2)`, spans
/// [`crate::layout::min_elements_per_wavelength`] elements of `a / elements` at
/// element `order`.
pub fn elements_resolve_hz(beam: &crate::layout::Beam, elements: usize, order: usize) -> f64 {
    let k = 2.0 * PI * elements as f64
        / (crate::layout::min_elements_per_wavelength(order) * beam.length);
    k * k * (beam.youngs_modulus * beam.thickness * beam.thickness / (12.0 * beam.density)).sqrt()
        / (2.0 * PI)
}

/// The element counts of order 8 a count that follows the frequency chooses
/// from, smallest first, the default count last: a few meshes, each built once
/// per scenario (at its first point). Measured over the audited layouts (the
/// paper's three beams, 8 layouts, both kinematics, 240 held-out frequencies from
/// 1 Hz to 11 kHz, against 40 elements of order 8): every count from 1 to 10
/// meets the target up to what [`elements_resolve_hz`] says it resolves, worst
/// 0.14 of the target (0.40 at 10 near 10 kHz), and first misses it at 1.2 to 2.5
/// times that (`cargo run --release --example audit_defaults -- --counts`). 1 and
/// 5 are left out (the same mesh as 2 and 4 on the paper's layout); 8 costs about
/// what 10 does there.
pub const FOLLOWING_ELEMENTS: [usize; 5] = [2, 3, 4, 6, crate::layout::DEFAULT_ELEMENTS];

/// The fraction of what [`elements_resolve_hz`] says a count resolves up to
/// which a count that follows the frequency uses it (the measured first miss is
/// at 1.2 times it or more).
pub const FOLLOWING_MARGIN: f64 = 0.9;

/// The element count of `s` at `freq_hz`: `discretization.elements`, or where it
/// follows the frequency ([`crate::layout::Discretization::follows_frequency`]) the
/// smallest of [`FOLLOWING_ELEMENTS`] that resolves `freq_hz` with the margin
/// [`FOLLOWING_MARGIN`] (the default count above).
pub fn elements_at(s: &Scenario, freq_hz: f64) -> usize {
    let d = s.discretization;
    if !d.follows_frequency() {
        return d.elements;
    }
    FOLLOWING_ELEMENTS
        .iter()
        .copied()
        .find(|&n| FOLLOWING_MARGIN * elements_resolve_hz(&s.beam, n, d.order) >= freq_hz)
        .unwrap_or(d.elements)
}

fn elements_limit(s: &Scenario) -> BasisLimit {
    let n = s.discretization.elements;
    let p = s.discretization.order;
    BasisLimit {
        freq_hz: elements_resolve_hz(&s.beam, n, p),
        what: format!(
            "{} elements of order {p} per bending wavelength of the host beam with discretization.elements = {n}",
            crate::layout::min_elements_per_wavelength(p)
        ),
    }
}

/// `1st`, `2nd`, `3rd`, `4th`, ...
pub fn ordinal(n: usize) -> String {
    let suffix = match (n % 10, n % 100) {
        (_, 11..=13) => "th",
        (1, _) => "st",
        (2, _) => "nd",
        (3, _) => "rd",
        _ => "th",
    };
    format!("{n}{suffix}")
}
