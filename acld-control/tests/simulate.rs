//! Time response, rational controllers and the `[control]` table, against independent
//! computations: the frequency-domain closed loop, an eigen-decomposition closed form,
//! the energy balance, and the PD law written as a rational controller.

use acld_control::analysis::closed_loop_response;
use acld_control::feedback::loop_system;
use acld_control::simulate::simulate;
use acld_control::{
    ClosedLoop, ControlTable, Feedback, HostDamping, Input, Rational, Sensor, SimulateOptions,
};
use acld_core::{scenarios, Layout};
use faer::linalg::solvers::Solve;
use faer::Mat;
use num_complex::Complex64 as c64;
use std::f64::consts::PI;

fn layout(name: &str, modes: Option<(usize, usize)>) -> Layout {
    let mut s = scenarios::builtin(name).unwrap();
    // On the assumed modes (closed forms and modal checks; the default is the elements).
    s.discretization.method = acld_core::layout::Method::Modes;
    if let Some((f, l)) = modes {
        s.modes.flexural = f;
        s.modes.longitudinal = l;
    }
    Layout::new(s).unwrap()
}

fn pd(name: &str, kp: f64, kd: f64, modes: Option<(usize, usize)>) -> ClosedLoop {
    let l = layout(name, modes);
    let np = l.patches().len();
    ClosedLoop::new(
        &l,
        Feedback::common(np, Sensor::Point { xi: 1.0 }, kp, kd),
        HostDamping::Reject,
    )
    .unwrap()
}

fn scale(r: &acld_control::TimeResponse) -> f64 {
    let m = |v: &[f64]| v.iter().fold(0.0f64, |a, x| a.max(x.abs()));
    m(&r.load_work_j) + m(&r.actuator_work_j)
}

#[test]
fn energy_balance_in_time_impulse_step_burst_and_saturation() {
    let cl = pd("paper-cantilever", 3e5, 0.0, None);
    for (input, vmax) in [
        (Input::Impulse, vec![]),
        (Input::Step, vec![]),
        (
            Input::Burst {
                freq_hz: 30.0,
                cycles: 5.5,
            },
            vec![],
        ),
        (
            Input::Burst {
                freq_hz: 30.0,
                cycles: 5.5,
            },
            vec![0.02],
        ),
        (Input::Step, vec![0.01]),
    ] {
        let r = simulate(
            &cl,
            &SimulateOptions {
                input,
                duration_s: 0.3,
                step_s: 2e-4,
                max_voltage: vmax.clone(),
            },
        )
        .unwrap();
        let s = scale(&r);
        assert!(s > 0.0);
        let worst = (0..r.time_s.len())
            .map(|i| r.balance_j(i).abs())
            .fold(0.0, f64::max);
        assert!(
            worst <= 1e-6 * s,
            "{input:?} vmax {vmax:?}: balance {worst:e} of {s:e}"
        );
        // The core only dissipates; the voltage limit holds at every sample.
        assert!(r.dissipated_j.windows(2).all(|w| w[1] >= w[0] - 1e-12 * s));
        if let Some(&vm) = vmax.first() {
            assert!(r.saturated_steps > 0, "{input:?}: the limit never acted");
            assert!(r.voltage[0].iter().all(|v| v.abs() <= vm * (1.0 + 1e-12)));
        }
        assert!(r.voltage[0].iter().all(|v| v.is_finite()));
    }
}

#[test]
fn long_tone_steady_state_equals_the_frequency_domain_closed_loop() {
    let cl = pd("paper-cantilever", 3e5, 0.0, None);
    let f = 40.0;
    let w = 2.0 * PI * f;
    let r = simulate(
        &cl,
        &SimulateOptions {
            input: Input::Burst {
                freq_hz: f,
                cycles: 200.0,
            },
            duration_s: 3.0,
            step_s: 1.0 / (40.0 * f),
            max_voltage: vec![],
        },
    )
    .unwrap();
    let mut ws = cl.ghm_model.workspace();
    let (q, v) =
        closed_loop_response(&cl.ghm_model, cl.sensor_rows(), &cl.feedback, w, &mut ws).unwrap();
    let c = &cl.sensor_rows()[0];
    let yf: c64 = c.iter().zip(&q).map(|(a, b)| b * a).sum();
    // f(t) = Re(F (-j) e^{j w t}), so y(t) = Re(-j Y e^{j w t}).
    let n = r.time_s.len();
    let (mut ey, mut ev) = (0.0f64, 0.0f64);
    for i in n - 41..n {
        let e = c64::new(0.0, -1.0) * c64::from_polar(1.0, w * r.time_s[i]);
        ey = ey.max((r.sensor[0][i] - (yf * e).re).abs());
        ev = ev.max((r.voltage[0][i] - (v[0] * e).re).abs());
    }
    assert!(ey <= 1e-6 * yf.norm(), "y: {ey:e} of {:e}", yf.norm());
    assert!(ev <= 1e-6 * v[0].norm(), "V: {ev:e} of {:e}", v[0].norm());
}

#[test]
fn impulse_response_equals_the_modal_closed_form_of_a_one_mode_model() {
    // One flexural mode, one longitudinal: the closed loop's eigen-decomposition
    // x(t) = U exp(Lambda t) U^-1 x(0+) against the Taylor-and-doubling propagator.
    let cl = pd("paper-cantilever", 3e5, 2.0, Some((1, 1)));
    let r = simulate(
        &cl,
        &SimulateOptions {
            input: Input::Impulse,
            duration_s: 0.1,
            step_s: 1e-4,
            max_voltage: vec![],
        },
    )
    .unwrap();
    let sys = loop_system(&cl.realization, cl.sensor_rows(), &cl.feedback);
    let a = sys.closed();
    let n = a.nrows();
    let evd = a.eigen().unwrap();
    let (lam, u) = (evd.S().column_vector(), evd.U());
    let x0: Vec<f64> = (0..n)
        .map(|i| {
            if i < cl.realization.n_states() {
                cl.realization.b_f[i].re
            } else {
                0.0
            }
        })
        .collect();
    let rhs = Mat::from_fn(n, 1, |i, _| c64::new(x0[i], 0.0));
    let coef = u.partial_piv_lu().solve(&rhs);
    let yd = cl.realization.displacement_row(&cl.sensor_rows()[0]);
    let ymax = r.sensor[0].iter().fold(0.0f64, |m, y| m.max(y.abs()));
    assert!(ymax > 0.0);
    for (i, &t) in r.time_s.iter().enumerate() {
        let y: c64 = (0..n)
            .map(|m| {
                let row: c64 = (0..yd.len()).map(|j| u[(j, m)] * yd[j]).sum();
                row * coef[(m, 0)] * (lam[m] * t).exp()
            })
            .sum();
        assert!(
            (r.sensor[0][i] - y.re).abs() <= 1e-8 * ymax,
            "t = {t}: {} against {}",
            r.sensor[0][i],
            y.re
        );
    }
}

#[test]
fn rational_state_space_equals_its_transfer_function() {
    let h = Rational {
        gain: 3.0e7,
        zeros: vec![
            c64::new(-50.0, 400.0),
            c64::new(-50.0, -400.0),
            c64::new(0.0, 0.0),
        ],
        poles: vec![
            c64::new(-100.0, 2000.0),
            c64::new(-100.0, -2000.0),
            c64::new(-300.0, 0.0),
            c64::new(-5.0e4, 0.0),
            c64::new(-7.0e3, 0.0),
        ],
    };
    let ss = h.state_space();
    assert_eq!(ss.order(), 5);
    for w in [1.0, 100.0, 1999.0, 2000.0, 3.0e4, 1.0e6] {
        let s = c64::new(0.0, w);
        let (a, b) = (ss.eval(s), h.eval(s));
        assert!((a - b).norm() <= 1e-10 * b.norm(), "w {w}: {a} against {b}");
    }
}

#[test]
fn pd_written_as_a_rational_controller_gives_the_pd_results() {
    let l = layout("paper-cantilever", None);
    let (kp, kd, fc) = (3e5, 20.0, 2000.0);
    let mut pd = Feedback::common(1, Sensor::Point { xi: 1.0 }, kp, kd);
    pd.cutoff_hz = Some(fc);
    let mut rat = Feedback::common(1, Sensor::Point { xi: 1.0 }, 0.0, 0.0);
    rat.loops[0].rational = Some(Rational::pd_with_lowpass(kp, kd, 2.0 * PI * fc));
    // The same law from the [control] table (rational: gain kd wc, zero -kp/kd, pole -wc).
    let wc = 2.0 * PI * fc;
    let text = format!(
        "[control]\nsensor = 1.0\n[[control.rational]]\ngain = {}\nzeros = [[{}, 0.0]]\npoles = [[{}, 0.0]]\n",
        kd * wc,
        -kp / kd,
        -wc
    );
    let table = ControlTable::from_toml_str(&text)
        .unwrap()
        .feedback(1)
        .unwrap();
    let cls: Vec<ClosedLoop> = [pd, rat, table]
        .into_iter()
        .map(|f| ClosedLoop::new(&l, f, HostDamping::Reject).unwrap())
        .collect();
    let sorted = |cl: &ClosedLoop| {
        let mut e = cl.eigenvalues(1.0).unwrap();
        e.sort_by(|a, b| a.im.total_cmp(&b.im).then(a.re.total_cmp(&b.re)));
        e
    };
    let e0 = sorted(&cls[0]);
    for cl in &cls[1..] {
        let e = sorted(cl);
        assert_eq!(e.len(), e0.len());
        for (a, b) in e.iter().zip(&e0) {
            assert!(
                (a - b).norm() <= 1e-8 * b.norm().max(1.0),
                "{a} against {b}"
            );
        }
        let mut ws = cl.model.workspace();
        let mut ws0 = cls[0].model.workspace();
        for f in [10.0, 29.99, 160.0, 1500.0] {
            let w = 2.0 * PI * f;
            let (q, v) = cl.frequency_response(w, &mut ws).unwrap();
            let (q0, v0) = cls[0].frequency_response(w, &mut ws0).unwrap();
            assert!((v[0] - v0[0]).norm() <= 1e-10 * v0[0].norm());
            assert!((q[0] - q0[0]).norm() <= 1e-10 * q0[0].norm());
        }
    }
    assert!(cls[0].max_real_part(1.0).unwrap() < 0.0);
    let o = SimulateOptions {
        input: Input::Step,
        duration_s: 0.05,
        step_s: 1e-4,
        max_voltage: vec![],
    };
    let r0 = simulate(&cls[0], &o).unwrap();
    let r1 = simulate(&cls[2], &o).unwrap();
    let m = r0.sensor[0].iter().fold(0.0f64, |a, y| a.max(y.abs()));
    let d = r1.sensor[0]
        .iter()
        .zip(&r0.sensor[0])
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    // Different state coordinates: the two exact discretizations agree to rounding
    // amplified over the doublings (7e-8 of the peak measured).
    assert!(d <= 1e-6 * m, "{d:e} of {m:e}");
}

#[test]
fn control_table_broadcasts_and_names_bad_fields() {
    let ok = ControlTable::from_toml_str(
        "[control]\nsensor = \"extension\"\ncutoff_hz = 2000.0\nkp = [1.0e4]\nkd = [2.0, -3.0]\n",
    )
    .unwrap()
    .feedback(2)
    .unwrap();
    assert_eq!(ok.loops.len(), 2);
    assert_eq!(ok.loops[1].kp, 1.0e4);
    assert_eq!(ok.loops[1].kd, -3.0);
    assert_eq!(ok.loops[1].sensor, Sensor::Extension { patch: 1 });
    assert_eq!(ok.cutoff_hz, Some(2000.0));
    // The brief's example parses, and round-trips through the writer.
    let ex = "[control]\nsensor = 0.3\n[[control.rational]]\ngain = 1.0\nzeros = [[-100.0, 0.0]]\npoles = [[-1000.0, 0.0], [-2000.0, 0.0]]\n";
    let t = ControlTable::from_toml_str(ex).unwrap();
    assert_eq!(ControlTable::from_toml_str(&t.to_toml_string()).unwrap(), t);
    let fb = t.feedback(3).unwrap();
    assert!(fb.loops.iter().all(|l| l.rational.is_some()));

    let err = |text: &str, n: usize| -> String {
        match ControlTable::from_toml_str(text) {
            Ok(t) => t.feedback(n).unwrap_err().to_string(),
            Err(e) => e.to_string(),
        }
    };
    let cases = [
        ("[control]\nsensor = 1\nkp = [1.0, nan]\n", 2, "control.kp[2]"),
        ("[control]\nsensor = 1\nkp = [1.0, 2.0, 3.0]\n", 2, "control.kp"),
        ("[control]\nsensor = 1.5\nkp = [1.0]\n", 1, "control.sensor"),
        ("[control]\nsensor = \"tip\"\nkp = [1.0]\n", 1, "control.sensor"),
        ("[control]\nkp = [1.0]\n", 1, "control.sensor"),
        ("[control]\nsensor = 1\n", 1, "kp and/or kd"),
        ("[control]\nsensor = 1\nkp = [1.0]\ncutoff_hz = -3.0\n", 1, "control.cutoff_hz"),
        ("[control]\nsensor = 1\nkq = [1.0]\n", 1, "unknown field"),
        (
            "[control]\nsensor = 1\n[[control.rational]]\ngain = 1.0\npoles = [[-1.0, 0.0], [2.0, 0.0]]\n",
            1,
            "control.rational[1].poles[2]",
        ),
        (
            "[control]\nsensor = 1\n[[control.rational]]\ngain = 1.0\npoles = [[-1.0, 5.0]]\n",
            1,
            "conjugate pairs",
        ),
        (
            "[control]\nsensor = 1\n[[control.rational]]\ngain = 1.0\nzeros = [[-1.0, 0.0]]\n",
            1,
            "control.rational[1].zeros",
        ),
        (
            "[control]\nsensor = 1\nkp = [1.0]\n[[control.rational]]\ngain = 1.0\n",
            1,
            "not both",
        ),
    ];
    for (text, n, want) in cases {
        let e = err(text, n);
        assert!(e.contains(want), "{text:?}: {e}");
    }
}
