//! The element answers are continuous where a patch end or a point force crosses
//! a node of the uniform mesh (paper-ss's patch start, xi 0.3, is one at 10
//! elements): at xi0 -+ delta, delta from 1e-3 down to 1e-9, every measure tends to
//! its value at xi0, and at each position it agrees with the mesh refined 4x.

use acld_core::fe::FiniteElements;
use acld_core::layout::{Layout, PointForce, Scenario};
use acld_core::{c64, scenarios};
use acld_testkit::fe::max_loss;
use std::f64::consts::PI;

const FREQ_HZ: f64 = 140.0;

/// Passive loss factor, max loss factor, |V| at the maximum, passive KE (J),
/// passive sound power (W).
fn values(s: &Scenario, elements: usize) -> [f64; 5] {
    let m = FiniteElements::new(&Layout::new(s.clone()).unwrap(), elements).unwrap();
    let w = 2.0 * PI * FREQ_HZ;
    let mut ws = m.workspace();
    m.respond(w, &mut ws).unwrap();
    let p = m.pencil(w, &mut ws);
    let (max, v) = max_loss(&p);
    let q = m.amplitudes(&ws, &[c64::new(0.0, 0.0)]);
    [
        p.loss_factor(&[c64::new(0.0, 0.0)]),
        max,
        v.norm(),
        m.kinetic_energy(w, &q),
        m.sound_power(w, &q),
    ]
}

const NAMES: [&str; 5] = ["eta_passive", "eta_max", "|V|", "KE", "W"];

/// Largest relative difference of `x` from `r`.
fn rel(x: &[f64; 5], r: &[f64; 5]) -> (f64, &'static str) {
    x.iter()
        .zip(r)
        .zip(NAMES)
        .map(|((x, r), n)| ((x - r).abs() / r.abs(), n))
        .fold((0.0, ""), |a, b| if b.0 > a.0 { b } else { a })
}

/// `s` moved by `t` (through `set`) at each `+- delta`: within `slope * delta` of
/// the value at `t = 0` (a Lipschitz bound: no jump), and within `tol` of the
/// mesh refined 4x at the same position.
fn check(s: &Scenario, set: impl Fn(&mut Scenario, f64), slope: f64, tol: f64) {
    let at = |t: f64| {
        let mut u = s.clone();
        set(&mut u, t);
        u
    };
    let on = values(&at(0.0), 10);
    let (e, n) = rel(&on, &values(&at(0.0), 40));
    assert!(
        e < tol,
        "on the node: {n} off the 40-element mesh by {e:.2e}"
    );
    for k in 3..=9 {
        let delta = 10f64.powi(-k);
        for t in [-delta, delta] {
            let x = values(&at(t), 10);
            let (d, n) = rel(&x, &on);
            assert!(
                d <= slope * delta + 1e-11,
                "offset {t:e}: {n} differs from the on-node value by {d:.3e} ({x:?} vs {on:?})"
            );
            if k <= 5 || k == 9 {
                let (e, n) = rel(&x, &values(&at(t), 40));
                assert!(
                    e < tol,
                    "offset {t:e}: {n} off the 40-element mesh by {e:.2e}"
                );
            }
        }
    }
}

#[test]
fn patch_start_crossing_a_node() {
    let s = scenarios::builtin("paper-ss").unwrap();
    assert!((s.patches[0].start - 0.3).abs() < 1e-15);
    check(&s, |u, t| u.patches[0].start = 0.3 + t, 50.0, 1e-7);
}

#[test]
fn patch_end_crossing_a_node_on_the_cantilever() {
    let s = scenarios::builtin("paper-cantilever").unwrap();
    check(&s, |u, t| u.patches[0].end = 0.4 + t, 50.0, 1e-7);
}

/// A point force at a patch end (a sliver element of length delta if it were a
/// node): the load follows it continuously.
#[test]
fn point_force_crossing_the_patch_start() {
    let mut s = scenarios::builtin("paper-ss").unwrap();
    s.excitation.point_forces.push(PointForce {
        at: 0.3,
        force: 0.01,
        phase_deg: 0.0,
    });
    // |V| at the maximum moves by 12% per 1e-3 of xi here (physics, not the mesh).
    check(
        &s,
        |u, t| u.excitation.point_forces[0].at = 0.3 + t,
        300.0,
        2e-5,
    );
}

/// A point force crossing a node of the uniform mesh away from the patch (a node
/// of its own there).
#[test]
fn point_force_crossing_a_mesh_node() {
    let mut s = scenarios::builtin("paper-ss").unwrap();
    s.excitation.point_forces.push(PointForce {
        at: 0.8,
        force: 0.01,
        phase_deg: 30.0,
    });
    check(
        &s,
        |u, t| u.excitation.point_forces[0].at = 0.8 + t,
        300.0,
        1e-6,
    );
}
