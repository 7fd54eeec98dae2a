//! Typed errors: bad input names its field and the allowed range; numerical
//! trouble says what was tried.

use thiserror::Error;

/// Everything that can go wrong in acld-core.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum AcldError {
    /// An input field outside its allowed range.
    #[error("invalid input: `{field}` = {value}; allowed: {allowed}")]
    InvalidInput {
        /// Dotted path of the field, e.g. `patch[0].viscoelastic.thickness`.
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
    value: impl std::fmt::Display,
    allowed: impl Into<String>,
) -> AcldError {
    AcldError::InvalidInput {
        field: field.into(),
        value: value.to_string(),
        allowed: allowed.into(),
    }
}
