//! The embedded scenarios of `docs/model.md` section 15 (Table 1 of the paper).

use crate::error::{AcldError, Result};
use crate::layout::Scenario;

/// `(name, TOML text)` of every embedded scenario.
pub const EMBEDDED: [(&str, &str); 4] = [
    ("validation", include_str!("../scenarios/validation.toml")),
    ("paper-ss", include_str!("../scenarios/paper-ss.toml")),
    (
        "paper-clamped",
        include_str!("../scenarios/paper-clamped.toml"),
    ),
    (
        "paper-cantilever",
        include_str!("../scenarios/paper-cantilever.toml"),
    ),
];

/// Names of the embedded scenarios.
pub fn names() -> impl Iterator<Item = &'static str> {
    EMBEDDED.iter().map(|(n, _)| *n)
}

/// The TOML text of an embedded scenario.
pub fn toml_text(name: &str) -> Result<&'static str> {
    EMBEDDED
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, t)| *t)
        .ok_or_else(|| AcldError::UnknownScenario {
            name: name.to_string(),
            known: names().collect::<Vec<_>>().join(", "),
        })
}

/// An embedded scenario, parsed.
pub fn builtin(name: &str) -> Result<Scenario> {
    Scenario::from_toml_str(toml_text(name)?)
}

/// An embedded paper beam at the element tests' point (10 elements of order 8,
/// pinned): with a second patch at xi 0.7-0.9 (the first ending by 0.65) when
/// `two`, under the layerwise kinematics when `layerwise`.
#[cfg(test)]
pub(crate) fn paper_beam(name: &str, two: bool, layerwise: bool) -> Scenario {
    use crate::layout::{Kinematics, Method};
    let mut s = builtin(name).unwrap();
    s.discretization.method = Method::Elements;
    s.discretization.elements = 10;
    s.discretization.order = 8;
    s.discretization.follow_frequency = false;
    if two {
        let first = &s.patches[0];
        let extents = [(first.start, first.end.min(0.65)), (0.7, 0.9)];
        s = s.with_patch_extents(&extents).unwrap();
    }
    if layerwise {
        s.beam.kinematics = Kinematics::Layerwise;
    }
    s
}
