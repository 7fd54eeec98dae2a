//! How accurate an answer is: the assumed-mode result at one frequency against
//! an independent second solve of the same energies by finite elements
//! (`acld_core::fe`), whose own error is estimated from two meshes (h and h/2;
//! the elements converge as h^4, so the finer mesh's error is about 1/16 of
//! their difference).

use acld_core::fe::{FiniteElements, MAX_ELEMENTS};
use acld_core::{c64, Layout, VoltageSolver};
use serde::Serialize;
use std::f64::consts::PI;

/// The target of issue 15: loss factors and voltages within 1e-4 relative.
pub const TARGET_RELATIVE: f64 = 1e-4;

/// The discretization an answer was computed with.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Discretization {
    /// `"assumed-modes"`.
    pub method: &'static str,
    /// `N5`.
    pub flexural: usize,
    /// `N3` per patch.
    pub longitudinal: usize,
}

/// Estimated errors of one point's answer.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ErrorEstimate {
    /// How the estimate is made.
    pub method: &'static str,
    /// Elements of the finer reference mesh (the coarser has half).
    pub reference_elements: usize,
    /// `|eta - eta_ref| / eta_ref`, passive.
    pub passive_loss_factor: f64,
    /// The same for the maximum loss factor (eigen maximizer on both).
    pub max_loss_factor: f64,
    /// `|V - V_ref| / |V_ref|` of the voltages at the maximum (complex, all patches).
    pub max_voltages: f64,
    /// `|KE - KE_ref|` of the passive host kinetic energy (dB).
    pub passive_kinetic_energy_db: f64,
    /// The reference's own estimated relative error (largest over the three
    /// relative measures, 1/16 of the two meshes' difference).
    pub reference_error: f64,
    /// Whether the loss factors and voltages meet [`TARGET_RELATIVE`].
    pub meets_target: bool,
}

struct Reference {
    passive: f64,
    max: f64,
    v_max: Vec<c64>,
    ke: f64,
}

fn reference(layout: &Layout, elements: usize, freq_hz: f64) -> Result<Reference, String> {
    let m = FiniteElements::new(layout, elements).map_err(|e| e.to_string())?;
    let w = 2.0 * PI * freq_hz;
    let mut ws = m.workspace();
    m.respond(w, &mut ws).map_err(|e| e.to_string())?;
    m.pencil_into(w, &mut ws);
    let p = ws.problem().clone();
    let zero = vec![c64::new(0.0, 0.0); m.n_patches()];
    let sol = acld_direct::EigenMaximizer::new()
        .solve(
            &p,
            &acld_core::SolveOptions::unlimited(),
            &mut acld_core::control::SolverWorkspace::new(),
        )
        .map_err(|e| e.to_string())?;
    let q = m.amplitudes(&ws, &zero);
    Ok(Reference {
        passive: p.loss_factor(&zero),
        max: sol.loss_factor,
        v_max: sol.voltages,
        ke: m.kinetic_energy(w, &q),
    })
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(f64::MIN_POSITIVE)
}

fn rel_v(a: &[c64], b: &[c64]) -> f64 {
    let d: f64 = a.iter().zip(b).map(|(x, y)| (x - y).norm_sqr()).sum();
    let n: f64 = b.iter().map(|y| y.norm_sqr()).sum();
    (d / n.max(f64::MIN_POSITIVE)).sqrt()
}

/// Elements of the reference mesh at `freq_hz`: 80 to 1 kHz, then growing as
/// `sqrt(f)` (the flexural wavenumber), so that the elements per wavelength stay.
pub fn reference_elements(freq_hz: f64) -> usize {
    ((80.0 * (freq_hz / 1000.0).sqrt().max(1.0)).ceil() as usize).min(MAX_ELEMENTS)
}

/// The error estimate of an assumed-mode answer (`passive`, `max` loss factors,
/// `v_max` voltages, passive KE in dB) at `freq_hz`.
pub fn estimate(
    layout: &Layout,
    freq_hz: f64,
    passive: f64,
    max: f64,
    v_max: &[c64],
    passive_ke_db: f64,
) -> Result<ErrorEstimate, String> {
    let n = reference_elements(freq_hz);
    let fine = reference(layout, n, freq_hz)?;
    let coarse = reference(layout, n.div_ceil(2), freq_hz)?;
    let reference_error = [
        rel(coarse.passive, fine.passive),
        rel(coarse.max, fine.max),
        rel_v(&coarse.v_max, &fine.v_max),
    ]
    .into_iter()
    .fold(0.0, f64::max)
        / 16.0;
    let e = ErrorEstimate {
        method: "second solve by finite elements (Hermite cubic w, quadratic u_c); its own error from h and h/2",
        reference_elements: n,
        passive_loss_factor: rel(passive, fine.passive),
        max_loss_factor: rel(max, fine.max),
        max_voltages: rel_v(v_max, &fine.v_max),
        passive_kinetic_energy_db: (passive_ke_db - acld_core::acoustics::energy_db(fine.ke)).abs(),
        reference_error,
        meets_target: false,
    };
    Ok(ErrorEstimate {
        meets_target: e
            .passive_loss_factor
            .max(e.max_loss_factor)
            .max(e.max_voltages)
            <= TARGET_RELATIVE,
        ..e
    })
}
