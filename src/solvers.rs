//! Control-voltage backends by name, as chosen with `--solver`. Which ones exist
//! depends on the cargo features (`iterative`, `multi`, `sdp`); asking for one
//! that this build lacks is an error that lists what it has.

use crate::error::Error;
use acld_core::control::VoltageSolver;

/// Every backend this build has, by `--solver` name.
pub fn available() -> Vec<&'static str> {
    #[allow(unused_mut)]
    let mut names = vec!["paper", "eigen"];
    #[cfg(feature = "iterative")]
    names.push("newton");
    #[cfg(feature = "multi")]
    names.extend(["dual", "clarabel"]);
    names
}

/// The backend called `name`, or an error listing what this build has.
pub fn by_name(name: &str) -> Result<Box<dyn VoltageSolver>, Error> {
    match name {
        "paper" => Ok(Box::new(acld_direct::PaperRule)),
        "eigen" => Ok(Box::new(acld_direct::EigenMaximizer::new())),
        #[cfg(feature = "iterative")]
        "newton" => Ok(Box::new(acld_iterative::Newton::default())),
        #[cfg(feature = "multi")]
        "dual" => Ok(Box::new(acld_multi::Dual::new(Default::default()))),
        #[cfg(feature = "multi")]
        "clarabel" => Ok(Box::new(acld_multi::Clarabel::default())),
        other => Err(Error::UnknownSolver {
            name: other.into(),
            available: available().join(", "),
        }),
    }
}

/// The default backend of the `max` strategy: `eigen` without limits, `dual` with them.
pub fn default_for(has_limits: bool) -> Result<&'static str, Error> {
    if !has_limits {
        Ok("eigen")
    } else if cfg!(feature = "multi") {
        Ok("dual")
    } else {
        Err(Error::LimitsNeedMulti)
    }
}

/// The backends of this build that honour voltage limits.
pub fn with_limits() -> Vec<&'static str> {
    available()
        .into_iter()
        .filter(|n| {
            by_name(n)
                .map(|s| s.capabilities().voltage_limits)
                .unwrap_or(false)
        })
        .collect()
}
