//! The response-minimizing strategies (min-KE, min-power, min-disp): the list the
//! command line names, and the minimizers, which live in acld-multi
//! (`acld_multi::strategies`, re-exported here with the `multi` feature).

use crate::error::Error;
pub use acld_core::Objective;
#[cfg(feature = "multi")]
pub use acld_multi::strategies::{columns, quadratic, Method, MinimizeError, Minimum, Quadratic};

/// Parses `--strategies`: a comma list of `passive`, `paper`, `max` (always
/// computed) and `min-ke`, `min-power`, `min-disp` (`at` required for the latter).
pub fn parse_list(list: &str, at: Option<f64>) -> Result<Vec<Objective>, Error> {
    if list.split(',').all(|s| s.trim().is_empty()) {
        return Err(Error::EmptyStrategies);
    }
    let mut out = Vec::new();
    for name in list.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        let o = match name {
            "passive" | "paper" | "max" => continue,
            "min-ke" => Objective::KineticEnergy,
            "min-power" => Objective::SoundPower,
            "min-disp" => Objective::Displacement(at.ok_or(Error::MinDispNeedsAt)?),
            other => {
                return Err(Error::UnknownStrategy { name: other.into() });
            }
        };
        if !out.iter().any(|x: &Objective| x.key() == o.key()) {
            out.push(o);
        }
    }
    Ok(out)
}
