//! The GHM state space on the finite elements: its transfer function against the
//! frequency-domain element solve with the `ghm` modulus, its zero-gain modes against
//! the element damped modes, and its sensors against the element assembly.

use acld_control::analysis::ghm_layout;
use acld_control::{ClosedLoop, Feedback, HostDamping, Realization, Sensor};
use acld_core::layout::Method;
use acld_core::{scenarios, Layout, Model};
use num_complex::Complex64 as c64;
use std::f64::consts::PI;

#[path = "support/reference.rs"]
mod reference;

fn elements(name: &str, n: usize, patches: Option<&[(f64, f64)]>) -> Layout {
    let mut s = scenarios::builtin(name).unwrap();
    if let Some(p) = patches {
        s = s.with_patch_extents(p).unwrap();
    }
    s.discretization.method = Method::Elements;
    s.discretization.elements = n;
    Layout::new(s).unwrap()
}

#[test]
fn element_transfer_equals_the_element_frequency_domain_solve() {
    let mut cases = Vec::new();
    for name in ["paper-ss", "paper-clamped", "paper-cantilever"] {
        cases.push((name.to_string(), elements(name, 24, None)));
    }
    cases.push((
        "paper-ss, two patches".into(),
        elements("paper-ss", 20, Some(&[(0.05, 0.25), (0.55, 0.8)])),
    ));
    cases.push((
        "paper-cantilever, the default mesh".into(),
        Layout::new(scenarios::builtin("paper-cantilever").unwrap()).unwrap(),
    ));
    cases.push((
        "paper-cantilever, 48".into(),
        elements("paper-cantilever", 48, None),
    ));
    for (name, layout) in cases {
        // Against the frequency-domain solve refined to the exact solution of its stored
        // data (support/reference.rs): 1e-9 on every mesh. The element skyline solve in
        // double is itself off by up to 1.5e-8 of that at 48 elements near the first
        // resonance (29 Hz; `--test transfer_conditioning -- --ignored` measures it), so
        // against it the bound is 1e-9 up to 24 elements and 3e-8 at 48.
        let skyline_tol = if name.ends_with("48") { 3e-8 } else { 1e-9 };
        let model = Model::new(&ghm_layout(&layout).unwrap()).unwrap();
        assert!(model.elements().is_some());
        let real = Realization::new(&model, HostDamping::Reject).unwrap();
        let rel = reference::relative_difference;
        let (mut worst, mut skyline) = (0.0f64, 0.0f64);
        for hz in [3.0, 29.0, 160.0, 1000.0, 4000.0, 20000.0] {
            let w = 2.0 * PI * hz;
            let s = c64::new(0.0, w);
            let fd = model.response(w).unwrap().transfer;
            let ss = real.transfer(s);
            assert_eq!(fd.nrows(), ss.nrows());
            let g: Vec<c64> = real.moduli.iter().map(|g| g.at_laplace(s)).collect();
            let exact = reference::exact_element_transfer(&model, &g, w);
            worst = worst.max(rel(&ss, &exact));
            skyline = skyline.max(rel(&ss, &fd));
        }
        eprintln!(
            "{name}: {} dofs, states {}, ranks {:?}, worst relative difference {worst:.2e} (against the skyline {skyline:.2e})",
            model.n_dof(),
            real.n_states(),
            real.ranks
        );
        assert!(worst < 1e-9, "{name}: {worst:e}");
        assert!(
            skyline < skyline_tol,
            "{name}: {skyline:e} against the skyline"
        );
    }
}

#[test]
fn element_zero_gain_modes_agree_with_element_damped_modes_to_second_order() {
    for (name, n) in [
        ("paper-ss", 24),
        ("paper-clamped", 24),
        ("paper-cantilever", 24),
        ("paper-cantilever", 48),
    ] {
        let l = elements(name, n, None);
        let cl = ClosedLoop::new(
            &l,
            Feedback::common(1, Sensor::Point { xi: 0.5 }, 0.0, 0.0),
            HostDamping::Reject,
        )
        .unwrap();
        let ss = cl.modes(0.0).unwrap();
        let fd = cl.ghm_model.damped_modes(4).unwrap();
        assert_eq!(fd.len(), 4);
        for (a, b) in ss.iter().zip(&fd) {
            let eta = b.loss_factor;
            let df = (a.freq_hz / b.freq_hz - 1.0).abs();
            let de = (a.loss_factor - eta).abs();
            eprintln!("{name} ({n} elements): {:.4} Hz eta {:.5} (state space) vs {:.4} Hz eta {:.5} (damped modes): df/f {df:.1e}, d eta {de:.1e}, eta^2 {:.1e}", a.freq_hz, a.loss_factor, b.freq_hz, eta, eta * eta);
            assert!(df < eta * eta && de < eta * eta, "{name}");
        }
    }
}

#[test]
fn element_sensor_rows_against_the_assembly() {
    let l = elements("paper-cantilever", 24, Some(&[(0.1, 0.4), (0.5, 0.9)]));
    let model = Model::new(&l).unwrap();
    let fe = model.elements().unwrap();
    // The extension row times b A_c d31 / h_c is the control force g_k (Eq. 14).
    for k in 0..2 {
        let c = Sensor::Extension { patch: k }.row(&model).unwrap();
        let fpv = model.patch_constants()[k].force_per_volt;
        for (ci, gi) in c.iter().zip(&fe.control[k]) {
            assert!(
                (ci * fpv - gi).abs() <= 1e-12 * fpv.abs(),
                "patch {}",
                k + 1
            );
        }
    }
    // A cubic that the clamped end allows, w = x^2 + x^3 / a, set on the w dofs and
    // the slope dofs (l w', l the mesh's reference length a / (nodes - 1)): the
    // Hermite elements hold it exactly, so the rows give its value and slopes.
    let a = l.beam().length;
    let lref = a / (fe.nodes().len() - 1) as f64;
    let w = |x: f64| x * x + x * x * x / a;
    let dw = |x: f64| 2.0 * x + 3.0 * x * x / a;
    let mut q = vec![0.0; fe.n_dof()];
    for el in fe.elements() {
        for (r, d) in el.w.iter().enumerate() {
            if let Some(d) = *d {
                let x = a * if r < 2 { el.xi0 } else { el.xi1 };
                q[d] = if r % 2 == 0 { w(x) } else { lref * dw(x) };
            }
        }
    }
    let dot = |c: &[f64]| c.iter().zip(&q).map(|(x, y)| x * y).sum::<f64>();
    for xi in [1.0, 0.37, 0.5, fe.nodes()[3]] {
        let c = Sensor::Point { xi }.row(&model).unwrap();
        assert!((dot(&c) - w(a * xi)).abs() <= 1e-12 * w(a), "xi {xi}");
    }
    let p = &l.patches()[1];
    let c = Sensor::SlopeDifference { patch: 1 }.row(&model).unwrap();
    let want = dw(a * p.end) - dw(a * p.start);
    assert!(
        (dot(&c) - want).abs() <= 1e-12 * want.abs(),
        "{} against {want}",
        dot(&c)
    );
}

/// Where the time of the element state space goes (a measurement, run by hand with
/// `cargo test --release -p acld-control --test elements -- --ignored --nocapture`):
/// the sizes, the closed-loop eigenvalues, and a simulation's discretization (one
/// step) against its stepping (20 000 steps at 20 kHz).
#[test]
#[ignore = "a measurement, run by hand"]
fn where_the_element_time_goes() {
    use acld_control::simulate::simulate;
    use acld_control::{Input, SimulateOptions};
    use std::time::Instant;
    for (name, modes) in [("modes 12/12", true), ("default elements", false)] {
        let mut s = scenarios::builtin("paper-cantilever").unwrap();
        if modes {
            s.discretization.method = Method::Modes;
            s.modes.flexural = 12;
            s.modes.longitudinal = 12;
        }
        let l = Layout::new(s).unwrap();
        let cl = ClosedLoop::new(
            &l,
            Feedback::common(1, Sensor::Point { xi: 1.0 }, 3e5, 0.0),
            HostDamping::Reject,
        )
        .unwrap();
        let real = &cl.realization;
        let time = |f: &dyn Fn(), reps: usize| {
            let t = Instant::now();
            for _ in 0..reps {
                f();
            }
            t.elapsed().as_secs_f64() / reps as f64
        };
        let t_real = time(
            &|| drop(Realization::new(&cl.ghm_model, HostDamping::Reject).unwrap()),
            10,
        );
        let t_matrix = time(&|| drop(cl.matrix(1.0)), 20);
        let t_eig = time(&|| drop(cl.eigenvalues(1.0).unwrap()), 10);
        let burst = Input::Burst {
            freq_hz: 30.0,
            cycles: 10.0,
        };
        let opts = |d: f64| SimulateOptions {
            input: burst,
            duration_s: d,
            step_s: 5e-5,
            max_voltage: vec![],
        };
        let t_one = time(&|| drop(simulate(&cl, &opts(5e-5)).unwrap()), 3);
        let t_full = time(&|| drop(simulate(&cl, &opts(1.0)).unwrap()), 1);
        eprintln!(
            "{name}: {} dofs, {} second-order coordinates, ranks {:?}, {} states; realization {:.2} ms, closed-loop matrix {:.2} ms, eigenvalues {:.2} ms; simulate: one step {:.1} ms, 1 s at 20 kHz {:.1} ms",
            cl.ghm_model.n_dof(),
            real.n_second_order(),
            real.ranks,
            real.n_states(),
            1e3 * t_real,
            1e3 * t_matrix,
            1e3 * t_eig,
            1e3 * t_one,
            1e3 * t_full
        );
    }
}
