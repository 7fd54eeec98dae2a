//! Typed errors: bad input names its field and the allowed range; numerical
//! trouble says what was tried.

use thiserror::Error;

/// Everything that can go wrong in acld-core.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum AcldError {
    /// An input field outside its allowed range.
    #[error("invalid input: `{field}` = {value}; allowed: {allowed}")]
    InvalidInput {
        /// Dotted path of the field, e.g. `patch[1].viscoelastic.thickness` (patches numbered from 1).
        field: String,
        /// The offending value, as written.
        value: String,
        /// The allowed range or set, in words.
        allowed: String,
    },
    /// A scenario file that does not parse.
    #[error("cannot read scenario: {0}")]
    Parse(String),
    /// An unknown embedded scenario name.
    #[error(
        "unknown scenario `{name}`; embedded scenarios: {known} (or give a path to a TOML file)"
    )]
    UnknownScenario {
        /// What was asked for.
        name: String,
        /// The embedded names, comma separated.
        known: String,
    },
    /// The dynamic stiffness matrix is singular at this frequency.
    #[error("singular dynamic stiffness at {freq_hz} Hz (measure {pivot:e}: the smallest LU pivot relative to the largest, or, for an undamped system, |omega^2 / lambda - 1| to the nearest undamped eigenvalue); the undamped system is at a natural frequency: add damping (eta_b > 0, G'' > 0) or move the frequency")]
    SingularDynamicStiffness {
        /// Frequency of the attempt.
        freq_hz: f64,
        /// The singularity measure (see the message).
        pivot: f64,
    },
    /// An eigen-solver failure or fixed point without convergence.
    #[error(
        "no convergence: {what} after {iterations} iterations (last relative change {residual:e})"
    )]
    NoConvergence {
        /// What did not converge.
        what: String,
        /// Iterations tried.
        iterations: usize,
        /// Last residual or relative change.
        residual: f64,
    },
    /// A measure came out NaN or infinite (an input beyond what double precision holds).
    #[error(
        "non-finite {what} at {freq_hz} Hz: refusing to report it (check the inputs' magnitudes)"
    )]
    NonFinite {
        /// Which measure.
        what: String,
        /// Frequency (Hz).
        freq_hz: f64,
    },
    /// A tabulated modulus evaluated outside its (reduced) frequency range.
    #[error("reduced frequency {reduced_hz:e} Hz is outside the modulus table {table} ({lo_hz:e} to {hi_hz:e} Hz, reduced to the reference temperature); stay in range or set `extrapolation = \"constant\"` or `\"log-linear\"` in the modulus")]
    OutsideTable {
        /// The table's file, or `(inline)`.
        table: String,
        /// The reduced frequency `f a_T` asked for (Hz).
        reduced_hz: f64,
        /// The table's lowest reduced frequency (Hz).
        lo_hz: f64,
        /// The table's highest reduced frequency (Hz).
        hi_hz: f64,
    },
    /// A control-voltage solver failed; see [`crate::control::SolveError`].
    #[error(transparent)]
    Solve(#[from] crate::control::SolveError),
}

/// Shorthand result type.
pub type Result<T, E = AcldError> = std::result::Result<T, E>;

/// Builds an [`AcldError::InvalidInput`].
pub fn invalid(
    field: impl Into<String>,
    value: impl ShownValue,
    allowed: impl Into<String>,
) -> AcldError {
    AcldError::InvalidInput {
        field: field.into(),
        value: value.shown(),
        allowed: allowed.into(),
    }
}

/// A number written for a reader: the shortest form that reads back exactly, in
/// exponent form outside `1e-4 <= |x| < 1e6` (`1e308`, not 309 digits).
pub fn readable(x: f64) -> String {
    if !x.is_finite() || x == 0.0 || (1e-4..1e6).contains(&x.abs()) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

/// A value as an error message shows it ([`readable`] for floats).
pub trait ShownValue {
    /// The text.
    fn shown(&self) -> String;
}

impl ShownValue for f64 {
    fn shown(&self) -> String {
        readable(*self)
    }
}

macro_rules! shown_by_display {
    ($($t:ty),*) => {$(
        impl ShownValue for $t {
            fn shown(&self) -> String {
                self.to_string()
            }
        }
    )*};
}
shown_by_display!(
    usize,
    u64,
    u32,
    i64,
    i32,
    String,
    &str,
    &String,
    std::path::Display<'_>
);

/// What kind of trouble an error is, for programs: the status columns of a
/// sweep's CSV, the `"kind"` key beside a failed strategy's `"error"` and the
/// report's failure counts come from it, never from the message text (which may
/// be reworded freely). Shared by [`AcldError`], [`crate::control::SolveError`]
/// and the strategy errors of the backend crates.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum ErrorKind {
    /// An input outside its allowed range ([`AcldError::InvalidInput`]).
    InvalidInput,
    /// A scenario file that does not parse ([`AcldError::Parse`]).
    Parse,
    /// An unknown embedded scenario ([`AcldError::UnknownScenario`]).
    UnknownScenario,
    /// A singular dynamic stiffness ([`AcldError::SingularDynamicStiffness`]).
    SingularDynamicStiffness,
    /// An eigen-solver, fixed point or iterative backend that did not converge.
    NoConvergence,
    /// A measure that came out NaN or infinite.
    NonFinite,
    /// A reduced frequency outside a tabulated modulus ([`AcldError::OutsideTable`]).
    OutsideTable,
    /// A backend that cannot honour the request.
    Unsupported,
    /// An unbounded loss factor (singular reference-energy form `B`).
    Unbounded,
    /// A supremum approached only at infinite voltage.
    AtInfinity,
    /// A maximizer that is not unique (repeated top eigenvalue).
    NotUnique,
    /// A response-minimizing objective whose minimizer is not unique (singular `Q_VV`).
    NotUniqueMinimizer,
    /// A backend's own failure (infeasible, stalled, numerical error).
    Failed,
}

impl ErrorKind {
    /// The kebab-case name, as serialized.
    pub fn as_str(self) -> &'static str {
        match self {
            ErrorKind::InvalidInput => "invalid-input",
            ErrorKind::Parse => "parse",
            ErrorKind::UnknownScenario => "unknown-scenario",
            ErrorKind::SingularDynamicStiffness => "singular-dynamic-stiffness",
            ErrorKind::NoConvergence => "no-convergence",
            ErrorKind::NonFinite => "non-finite",
            ErrorKind::OutsideTable => "outside-table",
            ErrorKind::Unsupported => "unsupported",
            ErrorKind::Unbounded => "unbounded",
            ErrorKind::AtInfinity => "at-infinity",
            ErrorKind::NotUnique => "not-unique",
            ErrorKind::NotUniqueMinimizer => "not-unique-minimizer",
            ErrorKind::Failed => "failed",
        }
    }

    /// Every kind, in declaration order.
    pub const ALL: [ErrorKind; 13] = [
        ErrorKind::InvalidInput,
        ErrorKind::Parse,
        ErrorKind::UnknownScenario,
        ErrorKind::SingularDynamicStiffness,
        ErrorKind::NoConvergence,
        ErrorKind::NonFinite,
        ErrorKind::OutsideTable,
        ErrorKind::Unsupported,
        ErrorKind::Unbounded,
        ErrorKind::AtInfinity,
        ErrorKind::NotUnique,
        ErrorKind::NotUniqueMinimizer,
        ErrorKind::Failed,
    ];
}

impl std::fmt::Display for ErrorKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl AcldError {
    /// The kind of this error (a solve error passes its own through).
    pub fn kind(&self) -> ErrorKind {
        match self {
            AcldError::InvalidInput { .. } => ErrorKind::InvalidInput,
            AcldError::Parse(_) => ErrorKind::Parse,
            AcldError::UnknownScenario { .. } => ErrorKind::UnknownScenario,
            AcldError::SingularDynamicStiffness { .. } => ErrorKind::SingularDynamicStiffness,
            AcldError::NoConvergence { .. } => ErrorKind::NoConvergence,
            AcldError::NonFinite { .. } => ErrorKind::NonFinite,
            AcldError::OutsideTable { .. } => ErrorKind::OutsideTable,
            AcldError::Solve(e) => e.kind(),
        }
    }
}

impl crate::control::SolveError {
    /// The kind of this error.
    pub fn kind(&self) -> ErrorKind {
        use crate::control::SolveError as E;
        match self {
            E::Unsupported { .. } => ErrorKind::Unsupported,
            E::Unbounded { .. } => ErrorKind::Unbounded,
            E::AtInfinity { .. } => ErrorKind::AtInfinity,
            E::NotUnique { .. } => ErrorKind::NotUnique,
            E::NoConvergence { .. } => ErrorKind::NoConvergence,
            E::Failed { .. } | E::InvalidProblem { .. } => ErrorKind::Failed,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kinds_serialize_as_their_names() {
        for k in ErrorKind::ALL {
            let json = serde_json::to_string(&k).unwrap();
            assert_eq!(json, format!("\"{}\"", k.as_str()));
        }
    }
}
