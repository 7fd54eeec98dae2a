//! # acld
//!
//! Active constrained layer damping (ACLD) of beams: the control voltage that
//! maximizes the loss factor of ACLD patches, and what it does to vibration and
//! radiated sound. This facade re-exports the workspace's crates and adds what
//! the `acld` program is made of, so that every command is a library call first:
//! [`evaluate`] (the strategies at one frequency) and [`solvers`] (backends by name).
//! The model itself, with the paper's equation numbers, is stated in the
//! repository's model document, `docs/model.md`.
//!
//! ```
//! use acld::core::{Beam, Boundary, Layout, Patch};
//! use acld::evaluate::{Evaluator, EvaluatorOptions};
//!
//! // A simply supported beam with two of the paper's patches.
//! let mut scenario = acld::core::scenarios::builtin("paper-ss").unwrap();
//! scenario.beam = Beam::paper(Boundary::SimplySupported);
//! scenario.patches = vec![Patch::paper(0.1, 0.3), Patch::paper(0.6, 0.8)];
//! let layout = Layout::new(scenario).unwrap();
//! let evaluator = Evaluator::new(&layout, EvaluatorOptions::default()).unwrap();
//! let point = evaluator.evaluate(80.0).unwrap();
//! let max = point.max().expect("the eigen maximizer has an answer at 80 Hz");
//! assert!(max.loss_factor >= point.strategies.passive().loss_factor);
//! assert_eq!(max.voltages.len(), 2);
//! ```
#![warn(missing_docs)]

pub use error::Error;

pub use acld_core as core;
/// Layout design (`acld optimize`): global search over patch positions and lengths.
#[cfg(feature = "design")]
pub use acld_design as design;
pub use acld_direct as direct;
#[cfg(feature = "iterative")]
pub use acld_iterative as iterative;
#[cfg(feature = "material")]
pub use acld_material as material;
#[cfg(feature = "multi")]
pub use acld_multi as multi;
pub use acld_sensitivity as sensitivity;

pub mod accuracy;
pub mod error;
pub mod evaluate;
/// The ideal strategies as sensor-to-voltage transfer functions and the causal
/// controllers fitted to them (`acld fit-controller`, the report's tuning section).
#[cfg(feature = "control")]
pub mod ideal_control;
pub mod material_plot;
pub mod output;
pub use acld_report::plots;
pub mod progress;
pub mod report;
pub mod solvers;
pub mod strategies;
pub mod sweep;
pub mod temperature_map;
