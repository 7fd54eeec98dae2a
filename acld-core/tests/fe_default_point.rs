//! The default element point (order 8 at 10 elements) by the fast path
//! (`FiniteElements::respond`: unpivoted skyline `L D L^T`, dispatched kernels)
//! against the unchanged slow route (`respond_pivoting`: the whole band by Gaussian
//! elimination with partial pivoting): the loss factors (passive, at a fixed
//! voltage, at the one-patch maximum), the voltage of the maximum and the kinetic
//! energy agree to rounding (see [`TOL`]) on the paper's beams, with two patches,
//! and under the layerwise kinematics.

use acld_core::fe::{FeWorkspace, FiniteElements};
use acld_core::layout::{Discretization, Kinematics, Layout};
use acld_core::{c64, scenarios, ControlProblem};
use std::f64::consts::PI;

/// The two routes round differently and `Z` is ill-conditioned near resonances:
/// measured at most 1.5e-12 on the pencil's loss factors, 8e-13 on the voltage of
/// the maximum, 2.7e-12 on the kinetic energy and 1.5e-11 on the loss factor from
/// the forms of `q` (paper-ss, 37 Hz).
const TOL: f64 = 5e-11;

const FREQS: [f64; 6] = [1.0, 37.0, 250.0, 640.0, 1234.5, 10_000.0];

fn default_fe(name: &str, two: bool, layerwise: bool) -> FiniteElements {
    let mut s = scenarios::builtin(name).unwrap();
    s.discretization = Discretization::default();
    if two {
        let first = &s.patches[0];
        let extents = [(first.start, first.end.min(0.65)), (0.7, 0.9)];
        s = s.with_patch_extents(&extents).unwrap();
    }
    if layerwise {
        s.beam.kinematics = Kinematics::Layerwise;
    }
    let layout = Layout::new(s).unwrap();
    let elements = layout.scenario().discretization.elements;
    FiniteElements::new(&layout, elements).unwrap()
}

/// The voltage maximizing the loss factor of a one-patch pencil: the top root of
/// `det(A - lambda B) = 0` (2 x 2, closed form) and its eigenvector scaled to `[V, 1]`.
fn one_patch_maximum(p: &ControlProblem) -> c64 {
    let (a, b) = (&p.dissipation, &p.reference);
    let (a00, a11, a01) = (a[(0, 0)].re, a[(1, 1)].re, a[(0, 1)]);
    let (b00, b11, b01) = (b[(0, 0)].re, b[(1, 1)].re, b[(0, 1)]);
    // (a00 - l b00)(a11 - l b11) - |a01 - l b01|^2 = qa l^2 + qb l + qc.
    let qa = b00 * b11 - b01.norm_sqr();
    let qb = -(a00 * b11 + a11 * b00) + 2.0 * (a01.conj() * b01).re;
    let qc = a00 * a11 - a01.norm_sqr();
    let disc = (qb * qb - 4.0 * qa * qc).max(0.0).sqrt();
    let l = (-qb + disc) / (2.0 * qa);
    // Row 1: (a10 - l b10) V + (a11 - l b11) = 0.
    -(a11 - l * b11) / (a01.conj() - l * b01.conj())
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

fn measures(m: &FiniteElements, w: f64, ws: &mut FeWorkspace) -> (Vec<f64>, Option<c64>) {
    m.pencil_into(w, ws);
    let np = m.n_patches();
    let p = ws.problem().clone();
    let zero = vec![c64::new(0.0, 0.0); np];
    let fixed: Vec<c64> = (0..np)
        .map(|k| c64::new(40.0, -25.0) * (k + 1) as f64)
        .collect();
    let q0 = m.amplitudes(ws, &zero);
    let qv = m.amplitudes(ws, &fixed);
    let mut out = vec![
        p.loss_factor(&zero),
        p.loss_factor(&fixed),
        m.loss_factor(ws, &q0),
        m.loss_factor(ws, &qv),
        m.kinetic_energy(w, &q0),
        m.kinetic_energy(w, &qv),
    ];
    let vmax = (np == 1).then(|| one_patch_maximum(&p));
    if let Some(v) = vmax {
        out.push(p.loss_factor(&[v]));
    }
    (out, vmax)
}

#[test]
fn default_point_equals_pivoting_route() {
    let mut worst = [0.0f64; 8];
    for name in ["paper-ss", "paper-clamped", "paper-cantilever"] {
        for two in [false, true] {
            for layerwise in [false, true] {
                let m = default_fe(name, two, layerwise);
                let (mut fast, mut slow) = (m.workspace(), m.workspace());
                for f in FREQS {
                    let w = 2.0 * PI * f;
                    m.respond(w, &mut fast).unwrap();
                    let used = m.last_factorization(&fast).is_some_and(|x| x.usable());
                    m.respond_pivoting(w, &mut slow).unwrap();
                    let (a, va) = measures(&m, w, &mut fast);
                    let (b, vb) = measures(&m, w, &mut slow);
                    let label = format!("{name} two={two} layerwise={layerwise} {f} Hz");
                    assert!(used, "{label}: the fast path fell back");
                    for (k, (x, y)) in a.iter().zip(&b).enumerate() {
                        let e = rel(*x, *y);
                        worst[k] = worst[k].max(e);
                        assert!(e < TOL, "{label}: measure {k}: {x} vs {y} ({e:e})");
                    }
                    if let (Some(x), Some(y)) = (va, vb) {
                        let e = (x - y).norm() / y.norm();
                        worst[7] = worst[7].max(e);
                        assert!(e < TOL, "{label}: V at the maximum {x} vs {y} ({e:e})");
                    }
                }
            }
        }
    }
    eprintln!("largest relative differences {worst:?}");
}

/// The maximizer above is right: at its voltage the loss factor is not below that
/// at nearby voltages (so the comparison of voltages tests the maximum's).
#[test]
fn one_patch_maximum_is_a_maximum() {
    let m = default_fe("paper-ss", false, false);
    let mut ws = m.workspace();
    let w = 2.0 * PI * 250.0;
    m.respond(w, &mut ws).unwrap();
    m.pencil_into(w, &mut ws);
    let p = ws.problem().clone();
    let v = one_patch_maximum(&p);
    let top = p.loss_factor(&[v]);
    assert!(top > p.loss_factor(&[c64::new(0.0, 0.0)]));
    for d in [
        c64::new(1e-3, 0.0),
        c64::new(0.0, 1e-3),
        c64::new(-1e-3, 1e-3),
    ] {
        assert!(p.loss_factor(&[v * (1.0 + d)]) <= top, "{d}");
    }
}
