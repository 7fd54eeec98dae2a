//! Gain tuning and robustness against independent computations: the constraints of
//! the tuned design checked by the closed-loop poles, the analysis' own margins and the
//! full closed-loop solve; a coarse grid over the same gains; the fast grid margins
//! against the analysis; the robustness sweep at zero range against the nominal.

use acld_control::analysis::closed_loop_response;
use acld_control::robust::{self, RobustRange};
use acld_control::tuning::{Constraints, Gains, TuneObjective, TuneOptions, Tuner};
use acld_control::{ClosedLoop, Feedback, HostDamping, Sensor};
use acld_core::{scenarios, Layout};
use std::cell::RefCell;
use std::f64::consts::PI;

const BAND: (f64, f64) = (10.0, 400.0);
const POINTS: usize = 160;
const VMAX: f64 = 25.0;

fn layout() -> Layout {
    let mut s = scenarios::builtin("paper-cantilever").unwrap();
    // On the assumed modes (closed forms and modal checks; the default is the elements).
    s.discretization.method = acld_core::layout::Method::Modes;
    s.modes.flexural = 8;
    s.modes.longitudinal = 8;
    Layout::new(s).unwrap()
}

fn constraints() -> Constraints {
    Constraints {
        gain_margin_db: 6.0,
        phase_margin_deg: 30.0,
        max_voltage: Some(vec![VMAX]),
    }
}

/// A tuner of the tip sensor (no low-pass) on `l`, or the error message.
fn tip_tuner(
    l: &Layout,
    objective: TuneObjective,
    c: Constraints,
    band: (f64, f64),
    points: usize,
) -> Result<Tuner, String> {
    Tuner::new(
        l,
        Sensor::Point { xi: 1.0 },
        None,
        objective,
        c,
        band,
        points,
    )
    .map_err(|e| e.to_string())
}

fn tuner(objective: TuneObjective) -> Tuner {
    tip_tuner(&layout(), objective, constraints(), BAND, POINTS).unwrap()
}

fn mean_ke_db_by_full_solve(layout: &Layout, g: &Gains, freqs: &[f64]) -> (f64, f64) {
    let fb = Feedback {
        loops: vec![acld_control::PatchLoop {
            sensor: Sensor::Point { xi: 1.0 },
            kp: g.kp[0],
            kd: g.kd[0],
            rational: None,
        }],
        cutoff_hz: None,
    };
    let cl = ClosedLoop::new(layout, fb, HostDamping::Reject).unwrap();
    let mut ws = cl.model.workspace();
    let (mut ke, mut peak) = (0.0, 0.0f64);
    for &f in freqs {
        let w = 2.0 * PI * f;
        let (q, v) =
            closed_loop_response(&cl.model, cl.sensor_rows(), &cl.feedback, w, &mut ws).unwrap();
        ke += cl.model.kinetic_energy(w, &q);
        peak = peak.max(v[0].norm());
    }
    (
        acld_core::acoustics::energy_db(ke / freqs.len() as f64),
        peak,
    )
}

#[test]
fn tuned_gains_meet_every_constraint_and_beat_a_coarse_grid() {
    let t = tuner(TuneObjective::KineticEnergy);
    let r = t.tune(&TuneOptions::default()).unwrap();
    let best = &r.best;
    assert!(best.feasible());
    // Some control: better than passive by a margin.
    assert!(best.objective < r.passive.objective - 1.0, "{best:?}");

    // Every constraint by independent means: the poles, the analysis' margins, the
    // full closed-loop solve over the band.
    let fb = t.feedback(&best.gains);
    let cl = ClosedLoop::new(&layout(), fb, HostDamping::Reject).unwrap();
    assert!(cl.max_real_part(1.0).unwrap() < 0.0);
    let m = cl.margins().unwrap();
    assert_eq!(m.nyquist_unstable, 0);
    if let Some(g) = m.gain_margin_db {
        assert!(g.abs() >= 6.0, "gain margin {g}");
    }
    if let Some(p) = m.phase_margin_deg {
        assert!(p.abs() >= 30.0, "phase margin {p}");
    }
    let (ke_db, peak) = mean_ke_db_by_full_solve(&layout(), &best.gains, &t.band.freqs_hz);
    assert!(peak <= VMAX * (1.0 + 1e-9), "peak voltage {peak}");
    // The Hermitian forms of [V; 1] against the solve.
    assert!(
        (ke_db - best.objective).abs() < 1e-8,
        "{ke_db} {}",
        best.objective
    );

    // A coarse grid over the same gains: no point feasible by the same checks is better.
    let (s_kp, s_kd) = t.scales;
    let around = |x: f64, s: f64| 1.25 * if x != 0.0 { x.abs() } else { s };
    let kp_max = around(best.gains.kp[0], s_kp);
    let kd_max = around(best.gains.kd[0], s_kd);
    let mut feasible = 0;
    for i in 0..=20 {
        for j in 0..=20 {
            let g = Gains {
                kp: vec![kp_max * (i as f64 / 10.0 - 1.0)],
                kd: vec![kd_max * (j as f64 / 10.0 - 1.0)],
            };
            let a = t.assess_fast(&g, None).unwrap();
            if a.feasible() {
                feasible += 1;
                assert!(
                    best.objective <= a.objective + 1e-3,
                    "grid point {g:?}: {} dB beats the tuned {} dB",
                    a.objective,
                    best.objective
                );
            }
        }
    }
    eprintln!("{feasible} of 441 grid points feasible");
    assert!(
        feasible > 5,
        "only {feasible} feasible grid points around {:?}",
        best
    );
}

#[test]
fn grid_margins_agree_with_the_analysis() {
    let t = tuner(TuneObjective::KineticEnergy);
    for (kp, kd) in [(3e5, 0.0), (1.0e6, -10.0), (-2.0e5, 5.0)] {
        let g = Gains {
            kp: vec![kp],
            kd: vec![kd],
        };
        let fast = t.assess_fast(&g, None).unwrap();
        let cl = RefCell::new(t.closed_loop().unwrap());
        let exact = t.assess_exact(&g, &cl).unwrap();
        assert_eq!(fast.unstable, exact.unstable, "KP {kp} KD {kd}");
        match (fast.gain_margin_db, exact.gain_margin_db) {
            (Some(a), Some(b)) => assert!((a - b).abs() < 0.05, "{a} {b}"),
            (a, b) => assert_eq!(a.is_some(), b.is_some()),
        }
        match (fast.phase_margin_deg, exact.phase_margin_deg) {
            (Some(a), Some(b)) => assert!((a - b).abs() < 0.5, "{a} {b}"),
            (a, b) => assert_eq!(a.is_some(), b.is_some()),
        }
    }
}

#[test]
fn robustness_at_zero_range_is_the_nominal_result() {
    let t = tuner(TuneObjective::KineticEnergy);
    let g = Gains {
        kp: vec![4e5],
        kd: vec![-5.0],
    };
    let cl = RefCell::new(t.closed_loop().unwrap());
    let direct = t.assess_exact(&g, &cl).unwrap();
    // The robustness sweep of `g` over +-modulus, +-host_stiffness, 3 points each.
    let robust_over = |modulus: f64, host_stiffness: f64| {
        robust::sweep(
            &layout(),
            Sensor::Point { xi: 1.0 },
            None,
            TuneObjective::KineticEnergy,
            &constraints(),
            BAND,
            POINTS,
            &g,
            RobustRange {
                modulus,
                host_stiffness,
                points: 3,
            },
        )
        .unwrap()
    };
    let zero = robust_over(0.0, 0.0);
    assert_eq!(zero.points.len(), 1);
    assert_eq!(zero.points[0].assessment, direct);
    assert_eq!(zero.nominal.assessment, direct);
    // A range moves the result, and its centre is the nominal again.
    let wide = robust_over(0.3, 0.1);
    assert_eq!(wide.points.len(), 9);
    assert_eq!(wide.points[4].assessment, direct);
    assert!(wide
        .points
        .iter()
        .any(|p| (p.assessment.objective - direct.objective).abs() > 0.01));
    let w = &wide.points[wide.worst].assessment;
    assert!(w.unstable > 0 || w.violation > 0.0 || w.objective >= direct.objective);
}

#[test]
fn bad_inputs_are_named() {
    let l = layout();
    let mk = |band: (f64, f64), c: Constraints| {
        tip_tuner(&l, TuneObjective::KineticEnergy, c, band, 50)
            .err()
            .unwrap_or_default()
    };
    assert!(mk((500.0, 10.0), constraints()).contains("--band"));
    let mut c = constraints();
    c.gain_margin_db = -1.0;
    assert!(mk(BAND, c).contains("--gain-margin"));
    let mut c = constraints();
    c.phase_margin_deg = f64::NAN;
    assert!(mk(BAND, c).contains("--phase-margin"));
    // A band with no flexural mode for the damping objective.
    let e = tip_tuner(&l, TuneObjective::Damping, constraints(), (1.0, 5.0), 20)
        .err()
        .unwrap();
    assert!(e.contains("--band"), "{e}");
}
