//! With the finite elements (the default), `evaluate`'s passive sound power is the
//! elements' own far field (not the assumed-mode radiator applied to element dofs),
//! and it is continuous where the patch start crosses an element node.

use acld_core::c64;
use acld_core::fe::FiniteElements;
use acld_core::layout::{Layout, Method};
use acld_core::scenarios::builtin;
use acld_sensitivity::{evaluate, At, Quantity};
use std::f64::consts::PI;

/// The passive sound power by `FiniteElements::sound_power` (closed-form transforms
/// per element), an independent path from the model's Gauss-point tables.
fn direct(start: f64) -> f64 {
    let mut s = builtin("paper-ss").unwrap();
    s.patches[0].start = start;
    let m = FiniteElements::new(&Layout::new(s).unwrap(), 10).unwrap();
    let w = 2.0 * PI * 140.0;
    let mut ws = m.workspace();
    m.respond(w, &mut ws).unwrap();
    let q = m.amplitudes(&ws, &[c64::new(0.0, 0.0)]);
    m.sound_power(w, &q)
}

#[test]
fn element_sound_power_is_the_elements_far_field_and_continuous() {
    let s = builtin("paper-ss").unwrap();
    assert_eq!(s.discretization.method, Method::Elements);
    let at = At::Freq { freq_hz: 140.0 };
    let w = |t: f64| {
        let mut u = s.clone();
        u.patches[0].start += t;
        evaluate(&u, &at, &[Quantity::PassiveSoundPower]).unwrap()[0]
    };
    let on = w(0.0);
    let r = direct(0.3);
    assert!((on / r - 1.0).abs() < 1e-8, "{on} vs {r}");
    for delta in [1e-3, 1e-5, 1e-7, 1e-9] {
        for t in [-delta, delta] {
            let x = w(t);
            assert!(
                (x / on).ln().abs() < 10.0 * delta + 1e-10,
                "{t:e}: {x} vs {on}"
            );
        }
    }
}
