//! `acld::ideal_control`: the fit of H* behind a roll-off against a known rational
//! function, and the fitted controller's closed loop by two independent realizations
//! (the pole-residue block form of `fit::closed_loop_eigenvalues` and the cascade of
//! `[control.rational]` through `ClosedLoop`).

#![cfg(feature = "control")]

use acld::ideal_control::{self, fit_controller, ideal_points, Ideal, IdealPoint, RollOff};
use acld_control::fit::{closed_loop_eigenvalues, FitMethod, PoleResidue};
use acld_control::{ClosedLoop, Feedback, HostDamping, Sensor};
use num_complex::Complex64 as c64;
use std::f64::consts::PI;

/// A known stable biproper H of order 3.
fn known() -> PoleResidue {
    PoleResidue {
        poles: vec![c64::new(-300.0, 0.0), c64::new(-40.0, 2.0 * PI * 120.0)],
        residues: vec![c64::new(5.0e4, 0.0), c64::new(1.0e3, -4.0e3)],
        direct: 3.0,
    }
}

/// Points whose H* is `h` (a unit sensor reading, V = -H* y).
fn points(h: &PoleResidue) -> Vec<IdealPoint> {
    (0..200)
        .map(|i| {
            let f = 10.0 + 990.0 * i as f64 / 199.0;
            let y = c64::new(0.3, -0.7);
            IdealPoint {
                freq_hz: f,
                voltages: vec![-h.at(c64::new(0.0, 2.0 * PI * f)) * y],
                sensor: y,
                kinetic_energy_db: 0.0,
                sound_power_db: None,
            }
        })
        .collect()
}

#[test]
fn the_roll_off_keeps_the_fit_in_the_band_and_rolls_off_above() {
    let h = known();
    let pts = points(&h);
    let roll = RollOff {
        corner_hz: 1500.0,
        order: 2,
    };
    let plain = fit_controller(&pts, 0, 3, &[FitMethod::VectorFitting], None).unwrap();
    let rolled = fit_controller(&pts, 0, 5, &[FitMethod::VectorFitting], Some(roll)).unwrap();
    // Without a roll-off the known H is found exactly.
    assert!(plain.fit.rms_relative_error < 1e-9, "{:?}", plain.fit);
    assert_eq!(rolled.zpk.poles.len(), 5 + 2);
    let wc = 2.0 * PI * roll.corner_hz;
    let mut sum = 0.0;
    for p in &pts {
        let s = c64::new(0.0, 2.0 * PI * p.freq_hz);
        let want = h.at(s);
        assert!((plain.at(s) / want - 1.0).norm() < 1e-8);
        // The controller is the fitted part times (w_c / (s + w_c))^2, in zeros,
        // poles and gain as written to [control.rational].
        let expect = rolled.fit.model.at(s) * (wc / (s + wc)).powu(2);
        assert!((rolled.at(s) / expect - 1.0).norm() < 1e-8);
        sum += (rolled.at(s) / want - 1.0).norm_sqr();
    }
    // Its error against H* is the fit's own: the roll-off costs nothing in the band.
    let rms = (sum / pts.len() as f64).sqrt();
    assert!(
        (rms - rolled.fit.rms_relative_error).abs() <= 1e-6 * rms + 1e-12,
        "{rms} against {}",
        rolled.fit.rms_relative_error
    );
    let s = c64::new(0.0, 2.0 * PI * 2.0e5);
    let expect = rolled.fit.model.at(s) * (wc / (s + wc)).powu(2);
    assert!((rolled.at(s) / expect - 1.0).norm() < 1e-8);
}

#[test]
fn two_realizations_of_a_fitted_controller_give_the_same_closed_loop() {
    let mut sc = acld_core::scenarios::builtin("paper-ss").unwrap();
    sc.modes.flexural = 6;
    sc.modes.longitudinal = 6;
    let layout = acld_core::Layout::new(sc).unwrap();
    let sensor = Sensor::Point { xi: 0.5 };
    let freqs: Vec<f64> = (0..120).map(|i| 10.0 + 990.0 * i as f64 / 119.0).collect();
    let ideal = ideal_points(&layout, sensor, &[Ideal::MinKineticEnergy], &freqs)
        .unwrap()
        .remove(0);
    for order in [2, 4] {
        let ctl = fit_controller(&ideal, 0, order, &[FitMethod::VectorFitting], None).unwrap();
        let zero = ClosedLoop::new(
            &layout,
            Feedback::common(1, sensor, 0.0, 0.0),
            HostDamping::Reject,
        )
        .unwrap();
        let a: Vec<c64> =
            closed_loop_eigenvalues(&zero, std::slice::from_ref(&ctl.fit.model)).unwrap();
        let cascade = ClosedLoop::new(
            &layout,
            ideal_control::feedback(sensor, std::slice::from_ref(&ctl)),
            HostDamping::Reject,
        )
        .unwrap();
        let mut b = cascade.eigenvalues(1.0).unwrap();
        assert_eq!(a.len(), b.len());
        // Each pole of one matched to the nearest left of the other.
        for x in &a {
            let (j, d) = b
                .iter()
                .enumerate()
                .map(|(j, y)| (j, (x - y).norm()))
                .min_by(|p, q| p.1.total_cmp(&q.1))
                .unwrap();
            assert!(
                d < 1e-6 * x.norm().max(1.0),
                "order {order}: {x} against {}",
                b[j]
            );
            b.swap_remove(j);
        }
    }
}
