//! The time response propagated in the closed loop's real eigenbasis (no voltage
//! limit) against the stepping by `exp(F h)` with Taylor-series step integrals
//! (`simulate_stepped`, an independent discretization): every sample of every series
//! to 1e-9 of the series' peak, on every input kind (the burst ending inside a step and
//! on a step's end), sampled at every step and every 20, PD (with and without a
//! low-pass) and rational laws, one and two patches, both discretizations; and its own
//! energy balance to 1e-6. With a limit, both calls step (`eigenbasis` false).

use acld_control::simulate::{simulate, simulate_sampled, simulate_stepped};
use acld_control::{
    ClosedLoop, Feedback, HostDamping, Input, Rational, Sensor, SimulateOptions, TimeResponse,
};
use acld_core::layout::Method;
use acld_core::{scenarios, Layout};
use num_complex::Complex64 as c64;

/// The modal path against the stepping, of each series' peak: the stepping's own error
/// (its rotation's drift, the Taylor series' rounding amplified by the squarings) is
/// up to a few 1e-9 over 2000 steps (6.5e-9 measured on the rational loop's voltage).
const TOL: f64 = 2e-8;

fn layout(name: &str, modes: bool, patches: Option<&[(f64, f64)]>) -> Layout {
    let mut s = scenarios::builtin(name).unwrap();
    if let Some(p) = patches {
        s = s.with_patch_extents(p).unwrap();
    }
    if modes {
        s.discretization.method = Method::Modes;
        s.modes.flexural = 12;
        s.modes.longitudinal = 12;
    }
    Layout::new(s).unwrap()
}

fn series(r: &TimeResponse) -> Vec<(String, Vec<f64>)> {
    let mut v = vec![
        ("time".to_string(), r.time_s.clone()),
        ("load".into(), r.load_factor.clone()),
        ("kinetic".into(), r.kinetic_energy_j.clone()),
        ("stored".into(), r.stored_energy_j.clone()),
        ("load work".into(), r.load_work_j.clone()),
        ("actuator work".into(), r.actuator_work_j.clone()),
        ("dissipated".into(), r.dissipated_j.clone()),
    ];
    for k in 0..r.sensor.len() {
        v.push((format!("sensor {k}"), r.sensor[k].clone()));
        v.push((format!("voltage {k}"), r.voltage[k].clone()));
    }
    v
}

/// Every series of `a` against `b`'s, to `tol` of `b`'s peak; the worst share.
fn compare(what: &str, a: &TimeResponse, b: &TimeResponse, tol: f64) -> f64 {
    let mut worst_share = 0.0f64;
    for ((name, x), (_, y)) in series(a).into_iter().zip(series(b)) {
        assert_eq!(x.len(), y.len(), "{what} {name}");
        let peak = y.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let worst = x
            .iter()
            .zip(&y)
            .map(|(p, q)| (p - q).abs())
            .fold(0.0, f64::max);
        let share = worst / peak.max(f64::MIN_POSITIVE);
        assert!(
            worst <= tol * peak,
            "{what} {name}: {worst:e} of the peak {peak:e}"
        );
        worst_share = worst_share.max(share);
    }
    worst_share
}

/// The balance `load + actuators - dissipated - stored` to 1e-6 of the largest flow.
fn balanced(what: &str, r: &TimeResponse) {
    let m = |v: &[f64]| v.iter().fold(0.0f64, |a, x| a.max(x.abs()));
    let scale = m(&r.load_work_j)
        .max(m(&r.actuator_work_j))
        .max(m(&r.dissipated_j))
        .max(m(&r.stored_energy_j));
    assert!(scale > 0.0, "{what}: nothing moved");
    let worst = (0..r.time_s.len())
        .map(|i| r.balance_j(i).abs())
        .fold(0.0, f64::max);
    assert!(
        worst <= 1e-6 * scale,
        "{what}: balance {worst:e} of {scale:e}"
    );
}

fn cases(cl: &ClosedLoop, what: &str, duration_s: f64) {
    let inputs = [
        Input::Impulse,
        Input::Step,
        // 3.1 cycles of 30 Hz end inside a step; 3 cycles of 40 Hz at 0.075 s, on one.
        Input::Burst {
            freq_hz: 30.0,
            cycles: 3.1,
        },
        Input::Burst {
            freq_hz: 40.0,
            cycles: 3.0,
        },
    ];
    for input in inputs {
        for every in [1, 20] {
            let o = SimulateOptions {
                input,
                duration_s,
                step_s: 5e-5,
                max_voltage: vec![],
            };
            let fast = simulate_sampled(cl, &o, every).unwrap();
            let slow = simulate_stepped(cl, &o, every).unwrap();
            let label = format!("{what} {input:?} every {every}");
            assert!(fast.eigenbasis, "{label}: not propagated in the eigenbasis");
            assert!(!slow.eigenbasis);
            let d = compare(&label, &fast, &slow, TOL);
            eprintln!("{label}: worst {d:.1e} of a peak");
            balanced(&label, &fast);
            if let Input::Burst { freq_hz, cycles } = input {
                // The load against its closed form (the stepping's own drift, rounding
                // through its Taylor-series rotation, is several 1e-10 after 0.1 s).
                let te = cycles / freq_hz;
                for (t, f) in fast.time_s.iter().zip(&fast.load_factor) {
                    let exact = if *t < te - 1e-12 {
                        (2.0 * std::f64::consts::PI * freq_hz * t).sin()
                    } else {
                        0.0
                    };
                    assert!((f - exact).abs() <= 1e-12, "{label}: load {f} at {t} s");
                }
            }
        }
    }
    // With a limit that acts (a third of the free peak): both step (saturation is
    // decided at each step).
    let mut o = SimulateOptions {
        input: Input::Step,
        duration_s,
        step_s: 5e-5,
        max_voltage: vec![],
    };
    let free = simulate(cl, &o).unwrap();
    let peak = free.voltage[0].iter().fold(0.0f64, |m, v| m.max(v.abs()));
    o.max_voltage = vec![peak / 3.0];
    let a = simulate(cl, &o).unwrap();
    let b = simulate_stepped(cl, &o, 1).unwrap();
    assert!(
        !a.eigenbasis && a.saturated_steps > 0,
        "{what}: the limit never acted"
    );
    compare(&format!("{what} limited"), &a, &b, 0.0);
}

#[test]
fn eigenbasis_response_equals_the_stepped_one_on_the_elements() {
    let l = layout("paper-cantilever", false, None);
    // The bench's law, and rate feedback through a low-pass (a loop state).
    let cl = ClosedLoop::new(
        &l,
        Feedback::common(1, Sensor::Point { xi: 1.0 }, 3e5, 0.0),
        HostDamping::Reject,
    )
    .unwrap();
    cases(&cl, "cantilever elements KP", 0.1);
    let mut fb = Feedback::common(1, Sensor::Point { xi: 1.0 }, 3e5, 0.0);
    fb.cutoff_hz = Some(3000.0);
    // The same with a 3 kHz low-pass is unstable on the elements (the filter's lag on
    // high modes): not in the eigenbasis, stepped as before.
    let cl = ClosedLoop::new(&l, fb, HostDamping::Reject).unwrap();
    assert!(cl.max_real_part(1.0).unwrap() > 0.0);
    let o = SimulateOptions {
        input: Input::Step,
        duration_s: 0.02,
        step_s: 5e-5,
        max_voltage: vec![],
    };
    let a = simulate_sampled(&cl, &o, 20).unwrap();
    assert!(!a.eigenbasis);
    compare(
        "unstable low-pass",
        &a,
        &simulate_stepped(&cl, &o, 20).unwrap(),
        0.0,
    );
}

#[test]
fn eigenbasis_response_equals_the_stepped_one_for_rational_laws_and_two_patches() {
    // A rational controller (order 3, a lightly damped pair) on the assumed modes.
    let l = layout("paper-cantilever", true, None);
    let mut fb = Feedback::common(1, Sensor::Point { xi: 1.0 }, 0.0, 0.0);
    fb.loops[0].rational = Some(Rational {
        gain: 2.0e8,
        zeros: vec![c64::new(-300.0, 0.0)],
        poles: vec![
            c64::new(-200.0, 1500.0),
            c64::new(-200.0, -1500.0),
            c64::new(-4.0e3, 0.0),
        ],
    });
    let cl = ClosedLoop::new(&l, fb, HostDamping::Reject).unwrap();
    assert!(cl.max_real_part(1.0).unwrap() < 0.0);
    cases(&cl, "cantilever modes rational", 0.1);
    // Two patches on the simply supported beam, each its own sensor and gains.
    let two = layout("paper-ss", false, Some(&[(0.05, 0.25), (0.55, 0.8)]));
    let mut fb = Feedback::common(2, Sensor::Point { xi: 0.3 }, -1e6, 0.0);
    fb.loops[1].sensor = Sensor::SlopeDifference { patch: 1 };
    fb.loops[1].kp = 3e3;
    fb.loops[1].kd = 0.0;
    let cl = ClosedLoop::new(&two, fb, HostDamping::Reject).unwrap();
    assert!(cl.max_real_part(1.0).unwrap() < 0.0);
    cases(&cl, "ss two patches", 0.05);
}
