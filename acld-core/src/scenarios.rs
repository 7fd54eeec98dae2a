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
