//! The rounding-aware stability rule ([`Stability`]) that every caller uses: a
//! lossless model's poles lie on the axis and are undamped, not unstable; a pole
//! moved slightly right of the axis is unstable, slightly left stable.

use acld_control::{ClosedLoop, Feedback, HostDamping, Sensor, Stability};
use acld_core::layout::Method;
use acld_core::{scenarios, Layout};
use faer::Mat;
use num_complex::Complex64 as c64;

fn closed_loop(name: &str, method: Method, kp: f64, kd: f64) -> ClosedLoop {
    let mut s = scenarios::builtin(name).unwrap();
    s.discretization.method = method;
    let np = s.patches.len();
    ClosedLoop::new(
        &Layout::new(s).unwrap(),
        Feedback::common(np, Sensor::Point { xi: 1.0 }, kp, kd),
        HostDamping::Reject,
    )
    .unwrap()
}

/// The realization's state matrix with its dissipation removed: `A = [[0, N], [-N^T,
/// 0]]` is skew-symmetric, so every eigenvalue is imaginary (the undamped modes of
/// the GHM model with the mini-oscillators' dampers locked open), plus `sigma I`.
fn lossless_shifted(cl: &ClosedLoop, sigma: f64) -> Mat<f64> {
    let a = &cl.realization.a;
    let n2 = a.nrows() / 2;
    Mat::from_fn(a.nrows(), a.ncols(), |i, j| {
        let v = if i >= n2 && j >= n2 { 0.0 } else { a[(i, j)] };
        v + if i == j { sigma } else { 0.0 }
    })
}

fn eig(a: &Mat<f64>) -> Vec<c64> {
    a.eigenvalues().unwrap()
}

#[test]
fn a_lossless_model_is_undamped_not_unstable() {
    let cl = closed_loop("paper-cantilever", Method::Modes, 0.0, 0.0);
    let a = lossless_shifted(&cl, 0.0);
    let poles = eig(&a);
    let top = poles.iter().fold(0.0f64, |m, l| m.max(l.norm()));
    let v = Stability::of(poles.iter().copied());
    eprintln!(
        "lossless: {} states, largest |lambda| {top:.3e}, largest Re {:.3e}, rounding {:.3e}",
        poles.len(),
        v.max_real_part,
        v.rounding
    );
    // Every pole is on the axis to rounding: half of them (Im >= 0) are listed.
    assert!(v.stable, "{v:?}");
    assert!(v.marginal());
    assert_eq!(v.unstable, 0);
    assert_eq!(v.undamped.len(), poles.len() / 2);
    // The skew-symmetric A's eigenvalues are imaginary to eps |A|: the rule's rounding
    // (1e-13 max |lambda|) covers them with room, and does not cover much more.
    assert!(v.max_real_part.abs() < 1e-2 * v.rounding, "{v:?}");
}

#[test]
fn slightly_unstable_and_slightly_stable_poles() {
    let cl = closed_loop("paper-cantilever", Method::Modes, 0.0, 0.0);
    let top = eig(&lossless_shifted(&cl, 0.0))
        .iter()
        .fold(0.0f64, |m, l| m.max(l.norm()));
    // 1e-11 of the largest |lambda|: 100 times the rounding, far below any physical
    // damping.
    let sigma = 1e-11 * top;
    let up = Stability::of(eig(&lossless_shifted(&cl, sigma)));
    assert!(!up.stable, "{up:?}");
    assert_eq!(up.unstable, cl.realization.n_states());
    assert!(up.undamped.is_empty());
    assert!(up.is_unstable(sigma) && !up.is_unstable(0.0));
    let down = Stability::of(eig(&lossless_shifted(&cl, -sigma)));
    assert!(down.stable && !down.marginal(), "{down:?}");
    assert!(down.undamped.is_empty());
    assert!((down.max_real_part + sigma).abs() < 1e-2 * sigma);
}

#[test]
fn the_damped_realization_has_no_undamped_pole_on_the_modes() {
    // Every mode of the assumed modes shears the core: all damped, stable.
    let cl = closed_loop("paper-cantilever", Method::Modes, 0.0, 0.0);
    let v = cl.stability(0.0).unwrap();
    assert!(
        v.stable && v.undamped.is_empty() && v.max_real_part < 0.0,
        "{v:?}"
    );
    assert_eq!(cl.is_stable(0.0).unwrap(), v.stable);
    assert_eq!(cl.open_loop_unstable(), 0);
}

#[test]
fn the_default_elements_keep_the_issue_verdicts() {
    // Displacement feedback KP = +3e5 V/m from the cantilever tip: stable (the
    // independent FE model: 29.995 Hz, eta 0.0891); the mesh's modes in the bare host
    // (eta_b = 0, no core there) are undamped and do not decide it.
    let cl = closed_loop("paper-cantilever", Method::Elements, 3e5, 0.0);
    let v = cl.stability(1.0).unwrap();
    assert!(v.stable, "{v:?}");
    let first = cl.modes(1.0).unwrap()[0];
    assert!((first.freq_hz - 29.995).abs() < 0.01, "{first:?}");
    assert!((first.loss_factor - 0.0891).abs() < 5e-4, "{first:?}");
    // Rate feedback from the point sensor: unstable at small gains of either sign on
    // the elements; the truncated modes 12/12 call the same gains stable.
    for kd in [1.0, -1.0] {
        let el = closed_loop("paper-cantilever", Method::Elements, 0.0, kd);
        assert!(!el.is_stable(1.0).unwrap(), "elements, KD {kd}");
        let modes = closed_loop("paper-cantilever", Method::Modes, 0.0, kd);
        assert!(modes.is_stable(1.0).unwrap(), "modes, KD {kd}");
    }
}
