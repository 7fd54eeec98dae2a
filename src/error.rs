//! The facade's configuration errors: what `Evaluator::new`, the strategy list,
//! the backend names, the grids and the frequency response refuse, each naming the
//! field or flag. Errors of the model itself pass through as [`AcldError`].

use acld_core::{AcldError, ErrorKind};
use thiserror::Error;

/// Everything the facade refuses before it computes.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum Error {
    /// The model refused its input (a field out of range, a bad frequency or grid bound).
    #[error(transparent)]
    Model(#[from] AcldError),
    /// The scenario has no patch.
    #[error("the scenario has no [[patch]]: {needs}")]
    NoPatch {
        /// What needs one, in words.
        needs: &'static str,
    },
    /// A `--solver` name this build lacks.
    #[error("unknown solver `{name}` given to `--solver`; this build has: {available} (cargo features `iterative`, `multi` and `sdp` add newton, dual and clarabel)")]
    UnknownSolver {
        /// What was asked for.
        name: String,
        /// The backends of this build, comma separated.
        available: String,
    },
    /// Voltage limits in a build without a backend that honours them.
    #[error("voltage limits need the `dual` or `clarabel` backend: this build lacks the `multi` feature")]
    LimitsNeedMulti,
    /// A backend that does not honour voltage limits, given limits.
    #[error("solver `{name}` does not honour voltage limits; with --max-voltage or max_voltage use one of: {with_limits}")]
    NoVoltageLimits {
        /// The backend.
        name: String,
        /// The backends that honour limits, comma separated.
        with_limits: String,
    },
    /// A backend that handles fewer patches than the layout has.
    #[error("solver `{name}` handles at most {max} patch(es), the layout has {patches}")]
    TooManyPatches {
        /// The backend.
        name: String,
        /// Its largest patch count.
        max: usize,
        /// The layout's.
        patches: usize,
    },
    /// `min-power` without the sound power.
    #[error("strategy `min-power` needs the sound power: drop --no-sound-power")]
    MinPowerNeedsSoundPower,
    /// The response-minimizing strategies in a build without `multi`.
    #[error(
        "strategy `{name}` needs the cargo feature `multi` (its minimizer lives in acld-multi)"
    )]
    StrategyNeedsMulti {
        /// The strategy's command-line name.
        name: &'static str,
    },
    /// A bad `--strategies` item.
    #[error("invalid input: `--strategies` has `{name}`; allowed: passive, paper, max, min-ke, min-power, min-disp")]
    UnknownStrategy {
        /// The item.
        name: String,
    },
    /// `--strategies ""`.
    #[error("invalid input: `--strategies` is empty; allowed: a comma list of passive, paper, max, min-ke, min-power, min-disp (passive, paper and max are always computed)")]
    EmptyStrategies,
    /// The load excites no retained mode (point forces at supports, no pressure).
    #[error("{why}")]
    ExcitesNothing {
        /// Where the forces sit, in words.
        why: String,
    },
    /// `min-disp` without `--at`.
    #[error("invalid input: `--strategies` has min-disp; allowed: with --at XI")]
    MinDispNeedsAt,
}

impl Error {
    /// The kind of this error.
    pub fn kind(&self) -> ErrorKind {
        match self {
            Error::Model(e) => e.kind(),
            Error::NoPatch { .. }
            | Error::UnknownSolver { .. }
            | Error::MinPowerNeedsSoundPower
            | Error::UnknownStrategy { .. }
            | Error::EmptyStrategies
            | Error::ExcitesNothing { .. }
            | Error::MinDispNeedsAt => ErrorKind::InvalidInput,
            Error::LimitsNeedMulti
            | Error::NoVoltageLimits { .. }
            | Error::TooManyPatches { .. }
            | Error::StrategyNeedsMulti { .. } => ErrorKind::Unsupported,
        }
    }
}

/// For callers that print errors (the command line): the message.
impl From<Error> for String {
    fn from(e: Error) -> String {
        e.to_string()
    }
}

/// Shorthand result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;
