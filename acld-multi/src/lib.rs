//! Loss-factor maximization under per-patch voltage limits (`docs/model.md` section 10,
//! paper Eqs. 19-23).
//!
//! With `z = [V_1 .. V_n, 1]` the loss factor is the generalized Rayleigh
//! quotient `eta(V) = z^H A z / (2 pi z^H B z)` (Eq. 20, `A` and `B` assembled
//! from the energies of Eqs. 19 and 21). Its unconstrained critical points
//! (Eq. 22; Eq. 23 for one patch) are generalized eigenvectors of `(A, B)`.
//! Under amplitude limits `|V_k| <= Vmax_k` the maximization is nonconvex but has
//! an exact convex route:
//!
//! * Shor relaxation after Charnes-Cooper: `max tr(A Z)` subject to
//!   `tr(B Z) = 1`, `Z_kk <= Vmax_k^2 Z_nn`, `Z` Hermitian PSD. A rank-one
//!   optimum `Z = z z^H` is exact; for complex SDPs with at most 3 constraints a
//!   rank-one optimum always exists, so the relaxation is exact for 1 and 2
//!   patches (and came out exact on every 3-patch test).
//! * Its Lagrangian dual: `min_{mu >= 0} lambda_max(A - sum_k mu_k D_k, B)` with
//!   `D_k = e_k e_k^T - Vmax_k^2 e_n e_n^T`, a convex function of `n` multipliers.
//!
//! Backends, each a [`VoltageSolver`](acld_core::control::VoltageSolver):
//!
//! * [`Dual`] (`"dual"`, pure Rust, any patch count) minimizes the dual and
//!   reports the gap between its bound and the recovered loss factor; for one
//!   patch in closed form (the maximum on `|V| = Vmax` and the multiplier it
//!   implies), otherwise by projected Newton.
//! * [`Clarabel`] (`"clarabel"`): one patch as a second-order cone in the
//!   default build (one solver kept per thread and updated in place); any patch
//!   count through clarabel's PSD cone with the cargo feature `sdp` (which links
//!   the system OpenBLAS).
//!
//! Both first scale the problem: `V_k = Vmax_k w_k` (so the limits read
//! `|w_k| <= 1`) and `A, B` divided by `tr B` (their entries are ~1e-12 in
//! absolute terms; unscaled, conic solvers return inaccurate answers).

#![warn(missing_docs)]
// `!(x > 0.0)` is used on purpose: it is also true for NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]
// Small dense kernels read clearer with explicit indices.
#![allow(clippy::needless_range_loop)]

// The `sdp` feature links the system OpenBLAS for clarabel's dense PSD cone.
#[cfg(feature = "sdp")]
use openblas_src as _;

mod conic;
mod dual;
mod linalg;
mod one;
mod prep;

pub use conic::Clarabel;
pub use dual::{Dual, DualSettings, DualSettingsBuilder, SettingsError};

#[cfg(test)]
mod tests;
