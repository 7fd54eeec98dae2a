//! # acld-design
//!
//! Layout design for active constrained layer damping: where to put `n` patches
//! (1 to [`MAX_PATCHES`]) on the beam, and how long to make them, so that a
//! band-averaged response is smallest (or the smallest loss factor in a band is
//! largest) under each patch's own voltage limit.
//!
//! * [`space`]: the design space. Every point of the unit cube maps to a feasible
//!   layout (lengths at least the minimum, gaps between patches at least the
//!   minimum, total coverage fixed or within bounds), so the search never meets
//!   an infeasible layout.
//! * [`cost`]: one cost evaluation. A layout's models (acld-core `Model`: one per
//!   mesh level the band needs where the element count follows the frequency, as a
//!   default sweep takes them), then at every band frequency `Model::respond` on its
//!   level's model and the control strategy of each term:
//!   the minimum host kinetic energy or sound power under the limits
//!   (acld-multi's `strategies::limited`: closed form for one patch, a Lagrangian
//!   dual with its certificate for several), or the maximum loss factor under the limits
//!   (acld-multi's `dual`). Frequencies in parallel (rayon).
//! * [`search`]: a particle swarm over the cube (population evaluated in
//!   parallel, repeatable from a seed), then a Nelder-Mead polish (argmin) of
//!   the best point, and the best few distinct layouts found.
//!
//! Costs are in dB: the band average of the linear quantity (kinetic energy in J,
//! sound power in W; trapezoid rule over the band's points), then `10 log10`
//! re 1e-12; for the loss factor `-10 log10` of its smallest value in the band
//! (lower is better everywhere). A weighted sum adds terms in dB.
#![warn(missing_docs)]
#![allow(clippy::needless_range_loop)]
// `!(x > y)` on purpose: also true for NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod cost;
pub mod search;
pub mod space;

pub use cost::{Objective, Term};
pub use search::{search, Candidate, Outcome, SearchOptions};
pub use space::{Coverage, Design, DesignError};

/// Largest patch count a design may ask for.
pub const MAX_PATCHES: usize = 8;
