//! The accuracy goal of the defaults, one definition for the audit
//! (`examples/audit_defaults.rs`) and its test (`tests/converged_defaults.rs`):
//! 1e-4 relative on every number, 0.002 dB on the levels.

/// The relative target of the numbers that are not levels.
pub const TARGET_RELATIVE: f64 = 1e-4;

/// The target of the levels (dB).
pub const TARGET_DB: f64 = 0.002;

/// A loss factor below this is dissipation the beam does not have (the bare
/// beam's is 1e-3): a patch where the curvature vanishes (at a cantilever's free
/// end at low frequency, eta about 1e-10) has its shear from a cancellation
/// (`u_c - u_b + d w'`) whose rounding alone is 1e-5 of it in every
/// discretization (10, 20, ..., 160 elements of order 8 and 320, 640 cubic spread
/// by that much), so its relative error is measured against this floor.
pub const LOSS_FACTOR_FLOOR: f64 = 1e-6;

/// The worst error of the numbers `a` against `b` (name, value, in dB; the same
/// names in the same order), as a multiple of the target, and which. A NaN on
/// either side is an infinite error, never skipped.
pub fn worst_over_target(
    a: &[(&'static str, f64, bool)],
    b: &[(&'static str, f64, bool)],
) -> (f64, &'static str) {
    a.iter()
        .zip(b)
        .map(|(&(q, x, db), &(_, y, _))| {
            let e = if db {
                (x - y).abs() / TARGET_DB
            } else {
                let floor = if q.contains("loss factor") {
                    LOSS_FACTOR_FLOOR
                } else {
                    f64::MIN_POSITIVE
                };
                (x - y).abs() / y.abs().max(floor) / TARGET_RELATIVE
            };
            (if e.is_nan() { f64::INFINITY } else { e }, q)
        })
        .fold((0.0, ""), |w, e| if e.0 > w.0 { e } else { w })
}
