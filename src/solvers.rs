//! Control-voltage backends by name, as chosen with `--solver`.

use acld_core::control::VoltageSolver;

/// Every backend this build has, by `--solver` name.
pub fn available() -> Vec<&'static str> {
    #[allow(unused_mut)]
    let mut names = vec!["paper", "eigen"];
    names
}

/// The backend called `name`, or an error listing what this build has.
pub fn by_name(name: &str) -> Result<Box<dyn VoltageSolver>, String> {
    match name {
        "paper" => Ok(Box::new(acld_direct::PaperRule)),
        "eigen" => Ok(Box::new(acld_direct::EigenMaximizer::new())),
        other => Err(format!(
            "unknown solver `{other}`; this build has: {} (features `iterative`, `multi` and `sdp` add newton, dual and clarabel)",
            available().join(", ")
        )),
    }
}

/// The default backend of the `max` strategy: `eigen` without limits, `dual` with them.
pub fn default_for(has_limits: bool) -> &'static str {
    if has_limits {
        "dual"
    } else {
        "eigen"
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
