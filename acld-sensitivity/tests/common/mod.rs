//! What the sensitivity tests share.

use acld_sensitivity::Study;

/// The elasticity of quantity `q` to the input with dotted key `key` (panics,
/// naming the key, where the study has no such input or no elasticity of it).
pub fn el(study: &Study, key: &str, q: usize) -> f64 {
    study
        .inputs
        .iter()
        .find(|i| i.key == key)
        .unwrap_or_else(|| panic!("no input {key}"))
        .effects[q]
        .elasticity
        .unwrap_or_else(|| panic!("no elasticity of {key}"))
}
