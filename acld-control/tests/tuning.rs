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
    // The poles the model resolves (those above are counted apart, issue 16).
    let top = cl.resolves_to_hz().unwrap();
    assert!(max_re_below(&cl, 1.0, top) < 0.0);
    let m = cl.margins().unwrap();
    assert_eq!(m.resolved_nyquist_unstable, 0);
    assert_eq!(
        m.nyquist_unstable,
        cl.band_stability(1.0).unwrap().unresolved_unstable as i64
    );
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

/// The loop from the closed-loop frequency response of the realized (GHM) model:
/// `y_cl = y_ol / (1 + L)`, so `L = y_ol / y_cl - 1`, with `y` the sensor output of
/// the amplitudes the closed-loop solve returns (not the loop transfer function).
fn loop_by_closed_loop_frf(cl: &ClosedLoop, omega: &[f64]) -> Vec<(f64, num_complex::Complex64)> {
    let mut ws = cl.ghm_model.workspace();
    let c = &cl.sensor_rows()[0];
    let open = cl.feedback.scaled(0.0);
    let y = |q: &[num_complex::Complex64]| -> num_complex::Complex64 {
        q.iter().zip(c).map(|(a, b)| a * b).sum()
    };
    omega
        .iter()
        .map(|&w| {
            let (qc, _) =
                closed_loop_response(&cl.ghm_model, cl.sensor_rows(), &cl.feedback, w, &mut ws)
                    .unwrap();
            let (qo, _) =
                closed_loop_response(&cl.ghm_model, cl.sensor_rows(), &open, w, &mut ws).unwrap();
            (w, y(&qo) / y(&qc) - 1.0)
        })
        .collect()
}

/// The largest real part of the poles at or below `top_hz`.
fn max_re_below(cl: &ClosedLoop, g: f64, top_hz: f64) -> f64 {
    cl.eigenvalues(g)
        .unwrap()
        .iter()
        .filter(|l| l.norm() <= 2.0 * PI * top_hz)
        .fold(f64::NEG_INFINITY, |a, l| a.max(l.re))
}

/// Issue 16 on the default discretization (elements of order 8 at 10 per length),
/// whose mesh modes above the resolved band are undamped: the tuner finds a design on
/// each paper beam; its claims are checked by the poles of the realization (the
/// verdict and where the gain margin puts the crossing), by the Nyquist count, and by
/// the loop recomputed from the closed-loop FRF; the same gains on a mesh of twice the
/// elements keep the margins over the same band (the rule ignores only what the
/// coarse mesh does not resolve).
#[test]
fn tuning_on_the_default_elements_finds_designs_that_hold_under_refinement() {
    for (name, xi) in [
        ("paper-cantilever", 1.0),
        ("paper-ss", 0.5),
        ("paper-clamped", 0.5),
    ] {
        let s = scenarios::builtin(name).unwrap();
        assert_eq!(s.discretization.method, acld_core::layout::Method::Elements);
        let l = Layout::new(s.clone()).unwrap();
        let t = Tuner::new(
            &l,
            Sensor::Point { xi },
            None,
            TuneObjective::KineticEnergy,
            Constraints {
                gain_margin_db: 6.0,
                phase_margin_deg: 30.0,
                max_voltage: Some(vec![20.0]),
            },
            BAND,
            120,
        )
        .unwrap();
        let r = t
            .tune(&TuneOptions {
                starts: 4,
                ..TuneOptions::default()
            })
            .unwrap();
        let best = &r.best;
        eprintln!("{name}: {best:?}");
        // A design, not the passive beam: a dB or more below it.
        assert!(best.feasible());
        assert!(
            best.objective < r.passive.objective - 1.0,
            "{name}: {} dB against passive {} dB",
            best.objective,
            r.passive.objective
        );
        let top = best.band_to_hz;
        assert_eq!(top, r.resolves_to_hz);
        assert!(top > 5e3 && top < 1e5, "{name}: {top}");

        // The poles of the realization below the band's top: stable.
        let cl = ClosedLoop::new(&l, t.feedback(&best.gains), HostDamping::Reject).unwrap();
        assert!(max_re_below(&cl, 1.0, top) < 0.0, "{name}");
        // The gain margin is where a resolved pole crosses: inside it stable, beyond
        // it not.
        let m = cl.margins().unwrap();
        assert_eq!(m.gain_margin_db, best.gain_margin_db, "{name}");
        assert_eq!(m.phase_margin_deg, best.phase_margin_deg, "{name}");
        if let Some(gm) = best.gain_margin_db {
            assert!(gm.abs() >= 6.0, "{name}: {gm}");
            let f = |db: f64| 10f64.powf(db / 20.0);
            assert!(max_re_below(&cl, f(0.99 * gm), top) < 0.0, "{name}");
            assert!(max_re_below(&cl, f(1.01 * gm), 1.05 * top) > 0.0, "{name}");
        }
        if let Some(pm) = best.phase_margin_deg {
            assert!(pm.abs() >= 30.0, "{name}: {pm}");
        }
        // The Nyquist count over the whole curve against every pole of the
        // realization (the unresolved ones included: nothing is dropped), and the
        // truncated count against the resolved poles.
        let bs = cl.band_stability(1.0).unwrap();
        eprintln!(
            "{name}: Nyquist {} (resolved {}), poles: {} resolved + {} above {top:.0} Hz unstable; unresolved crossings {:?}",
            m.nyquist_unstable, m.resolved_nyquist_unstable, bs.unstable, bs.unresolved_unstable, m.unresolved
        );
        assert_eq!(bs.unstable, 0);
        assert_eq!(m.resolved_nyquist_unstable, 0, "{name}");
        assert_eq!(bs.all.unstable, bs.unresolved_unstable);

        // The loop from the closed-loop FRF on the analysis' grid: the same curve,
        // hence the same margins over the band.
        let curve = cl.loop_curve().unwrap();
        let omega: Vec<f64> = curve
            .iter()
            .map(|p| p.0)
            .filter(|&w| w <= 2.0 * PI * top)
            .collect();
        let frf = loop_by_closed_loop_frf(&cl, &omega);
        for ((w, a), (_, b)) in curve.iter().zip(&frf) {
            assert!(
                (a - b).norm() <= 1e-6 * (1.0 + a.norm()),
                "{name} at {} Hz: {a} {b}",
                w / (2.0 * PI)
            );
        }
        let by_frf =
            acld_control::tuning::curve_margins_to(&frf, cl.open_loop_unstable(), 2.0 * PI * top);
        // By magnitude: the margin (the sign says lag or lead, and two crossings of
        // nearly equal margin and opposite direction may swap).
        let close = |a: Option<f64>, b: Option<f64>, tol: f64| match (a, b) {
            (Some(a), Some(b)) => (a.abs() - b.abs()).abs() <= tol,
            (a, b) => a.is_none() && b.is_none(),
        };
        assert!(
            close(by_frf.gain_margin_db, m.gain_margin_db, 0.1),
            "{name}: {by_frf:?} {m:?}"
        );
        assert!(
            close(by_frf.phase_margin_deg, m.phase_margin_deg, 1.0),
            "{name}: {by_frf:?} {m:?}"
        );

        // Twice the elements: the same gains keep their margins over the same band
        // (0.1 dB, 1 deg) and the poles below it stay stable.
        let mut fine = s.clone();
        fine.discretization.elements = 2 * acld_core::layout::DEFAULT_ELEMENTS;
        let lf = Layout::new(fine).unwrap();
        let clf = ClosedLoop::new(&lf, t.feedback(&best.gains), HostDamping::Reject).unwrap();
        assert!(clf.resolves_to_hz().unwrap() > top);
        assert!(max_re_below(&clf, 1.0, top) < 0.0, "{name}");
        let mf = acld_control::tuning::curve_margins_to(
            &clf.loop_curve().unwrap(),
            clf.open_loop_unstable(),
            2.0 * PI * top,
        );
        eprintln!("{name}: 2x elements over 0-{top:.0} Hz: {mf:?}; coarse {m:?}");
        assert!(
            close(mf.gain_margin_db, m.gain_margin_db, 0.1),
            "{name}: {mf:?} {m:?}"
        );
        assert!(
            close(mf.phase_margin_deg, m.phase_margin_deg, 1.0),
            "{name}: {mf:?} {m:?}"
        );
    }
}

/// Every pole of `fb`'s closed loop on `elements` elements of order 8 of `s` (the
/// count pinned), built here from the scenario, not by the tuner's own refinement:
/// the largest real part and the rounding level of the eigenvalues
/// (`1e-13 max abs(lambda)`, below which a real part is an undamped mode's).
fn every_pole_on(s: &acld_core::Scenario, elements: usize, fb: &Feedback) -> (f64, f64, f64) {
    let mut fine = s.clone();
    fine.discretization.method = acld_core::layout::Method::Elements;
    fine.discretization.elements = elements;
    fine.discretization.order = 8;
    fine.discretization.follow_frequency = false;
    let cl = ClosedLoop::new(&Layout::new(fine).unwrap(), fb.clone(), HostDamping::Reject).unwrap();
    let poles = cl.eigenvalues(1.0).unwrap();
    let top = poles.iter().fold(0.0f64, |a, l| a.max(l.norm()));
    let (re, at) = poles.iter().map(|l| (l.re, l.norm() / (2.0 * PI))).fold(
        (f64::NEG_INFINITY, 0.0),
        |a, b| if b.0 > a.0 { b } else { a },
    );
    (re, 1e-13 * top, at)
}

/// Issue 16: the tuning model certifies only the band it resolves, and the
/// cantilever's tip PD without roll-off destabilizes its 10.7 kHz mode. With the
/// cutoff searched, the tuned design on each paper beam is stable on every pole of
/// 20 and 40 elements (checked here on meshes built from the scenario), better than
/// the passive beam in the band; on the cantilever the low-pass is what makes it
/// hold: the same gains without it are unstable on 20 elements.
#[test]
fn the_tuned_design_with_its_searched_cutoff_is_stable_on_every_pole_of_refined_meshes() {
    use acld_control::tuning::{tune_rolled_off, Cutoff};
    for (name, xi) in [
        ("paper-cantilever", 1.0),
        ("paper-ss", 0.5),
        ("paper-clamped", 0.5),
    ] {
        let s = scenarios::builtin(name).unwrap();
        let l = Layout::new(s.clone()).unwrap();
        let r = tune_rolled_off(
            &l,
            Sensor::Point { xi },
            Cutoff::Search,
            TuneObjective::KineticEnergy,
            Constraints {
                gain_margin_db: 6.0,
                phase_margin_deg: 30.0,
                max_voltage: Some(vec![20.0]),
            },
            BAND,
            80,
            &TuneOptions {
                starts: 3,
                ..TuneOptions::default()
            },
        )
        .unwrap();
        eprintln!(
            "{name}: cutoff {:?}, objective {} (passive {}), gains {:?}; trials {:?}",
            r.cutoff_hz,
            r.result.best.objective,
            r.result.passive.objective,
            r.result.best.gains,
            r.trials
        );
        assert!(r.holds, "{name}");
        assert!(r.result.best.feasible(), "{name}");
        assert!(
            r.result.best.objective < r.result.passive.objective - 0.5,
            "{name}: {} against passive {}",
            r.result.best.objective,
            r.result.passive.objective
        );
        assert_eq!(r.tuner.cutoff_hz, r.cutoff_hz);
        let fb = r.tuner.feedback(&r.result.best.gains);
        for n in [20, 40] {
            let (re, rounding, at) = every_pole_on(&s, n, &fb);
            eprintln!("{name}: {n} elements: largest Re {re:.3e} rad/s at {at:.0} Hz (rounding {rounding:.1e})");
            assert!(re <= rounding, "{name}, {n} elements: Re {re} at {at} Hz");
            // At the gain margin's ends too: every gain times 10^(+-6/20).
            for g in [10f64.powf(-0.3), 10f64.powf(0.3)] {
                let (re, rounding, at) = every_pole_on(&s, n, &fb.scaled(g));
                assert!(
                    re <= rounding,
                    "{name}, {n} elements, gains x{g}: Re {re} at {at} Hz"
                );
            }
        }
        if name == "paper-cantilever" {
            let c = r
                .cutoff_hz
                .expect("the cantilever's tip loop needs a low-pass");
            assert!(c > BAND.1 / 10.0 && c < 1e4, "{c}");
            let mut bare = fb.clone();
            bare.cutoff_hz = None;
            let (re, rounding, at) = every_pole_on(&s, 20, &bare);
            eprintln!("{name}: without the low-pass on 20 elements: Re {re:.3e} at {at:.0} Hz");
            assert!(re > 1e3 * rounding, "{name}: {re} {rounding}");
        }
    }
}
