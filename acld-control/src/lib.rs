//! # acld-control
//!
//! From the ideal voltage to a controller that can be built: the time-domain
//! realization of the ACLD beam with a GHM core ([`realization`]), sensors and the
//! per-patch feedback law `V_k = -(KP_k y + KD_k dy/dt)` with an optional low-pass
//! ([`feedback`]), and the closed-loop analysis ([`analysis`]): poles, closed-loop
//! modes, loop margins by the Nyquist criterion, root locus and the closed-loop
//! frequency response with the scenario's own modulus. Rational controllers
//! ([`rational`]), the scenario's `[control]` table ([`spec`]) and the time response
//! with voltage saturation ([`simulate`]). Controller design: gain tuning under
//! stability, margin and voltage limits ([`tuning`]).
#![warn(missing_docs)]

pub mod analysis;
mod eigen;
mod eigenbasis;
pub mod error;
pub mod feedback;
pub mod fit;
mod matrix_exp;
pub mod rational;
pub mod realization;
pub mod robust;
pub mod simulate;
mod simulate_modal;
pub mod spec;
pub mod tuning;

pub use analysis::{
    phase_margin_text, BandStability, ClosedLoop, ClosedLoopMode, Margins, Pole, PoleKind,
    Stability, UnresolvedCrossings,
};
pub use error::{ControlError, Result};
pub use feedback::{Feedback, PatchLoop, Sensor};
pub use rational::Rational;
pub use realization::{HostDamping, Realization};
pub use simulate::{Input, SimulateOptions, TimeResponse};
pub use spec::ControlTable;
