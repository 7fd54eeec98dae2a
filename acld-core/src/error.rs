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
