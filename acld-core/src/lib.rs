//! # acld-core
//!
//! The model of active constrained layer damping (ACLD) on a beam, as stated in
//! the repository's model document, `docs/model.md`: inputs ([`layout`]), assumed modes ([`modes`]), the
//! frequency-independent matrices ([`assembly`]), viscoelastic moduli
//! ([`viscoelastic`]), the response at one frequency ([`response`]), energies and
//! loss factors ([`energy`]), radiated sound power ([`acoustics`]), natural
//! frequencies ([`natural`]), damped modes ([`damped`]), and the control problem
//! with the solver trait ([`control`]) and the linear algebra of its pencil
//! ([`pencil`]). Equation numbers are the paper's.
#![warn(missing_docs)]

pub mod acoustics;
pub mod assembly;
pub mod control;
pub mod damped;
pub mod energy;
pub mod error;
pub mod fe;
pub mod fe_frequency;
pub mod fe_modes;
pub mod fractional;
pub mod layout;
pub mod modes;
pub mod natural;
pub mod objective;
pub mod pencil;
pub mod quadrature;
pub mod resolution;
pub mod response;
pub mod scenarios;
pub mod tabulated;
pub mod temperature;
pub mod viscoelastic;

pub use assembly::Model;
pub use control::{
    Capabilities, ControlProblem, ControlSolution, Diagnostics, SolveError, SolveOptions,
    SolveStatus, SolverWorkspace, VoltageSolver,
};
pub use damped::DampedMode;
pub use error::{AcldError, ErrorKind, Result};
pub use layout::{AxialEnds, Beam, Kinematics, Layout, Patch, Scenario};
pub use modes::Boundary;
pub use num_complex::Complex64 as c64;
pub use objective::Objective;
pub use response::{Response, Workspace};
