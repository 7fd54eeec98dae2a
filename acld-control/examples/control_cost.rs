//! CPU time (the process's, from /proc: a loaded machine inflates wall time but not
//! this) of the `simulate` and `control` bench cases, on the assumed modes and on
//! finite elements:
//! `cargo run --release -p acld-control --example control_cost [modes|ELEMENTS]` (no
//! argument: the default discretization).

use acld_control::simulate::{simulate, simulate_sampled};
use acld_control::{ClosedLoop, Feedback, HostDamping, Input, Sensor, SimulateOptions};
use acld_core::layout::Method;
use acld_core::{scenarios, Layout};
use std::time::Instant;

fn cpu_s() -> f64 {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|s| {
            s.split_whitespace()
                .next()
                .and_then(|v| v.parse::<f64>().ok())
        })
        .map_or(f64::NAN, |ns| ns * 1e-9)
}

fn time<T>(what: &str, reps: usize, mut f: impl FnMut() -> T) {
    let (c0, w0) = (cpu_s(), Instant::now());
    for _ in 0..reps {
        std::hint::black_box(f());
    }
    let (c, w) = (cpu_s() - c0, w0.elapsed().as_secs_f64());
    println!(
        "{what}: {:.3} ms CPU, {:.3} ms wall per run ({reps} runs)",
        1e3 * c / reps as f64,
        1e3 * w / reps as f64
    );
}

fn main() {
    let arg = std::env::args().nth(1);
    let elements: Option<usize> = arg.as_deref().and_then(|a| a.parse().ok());
    let mut s = scenarios::builtin("paper-cantilever").unwrap();
    if arg.as_deref() == Some("modes") {
        s.discretization.method = Method::Modes;
    }
    if let Some(n) = elements {
        s.discretization.method = Method::Elements;
        s.discretization.elements = n;
    }
    let layout = Layout::new(s).unwrap();
    let fb = Feedback::common(1, Sensor::Point { xi: 1.0 }, 3e5, 0.0);
    let t = Instant::now();
    let cl = ClosedLoop::new(&layout, fb.clone(), HostDamping::Reject).unwrap();
    println!(
        "{}: {} states, ranks {:?}; realization {:.1} ms wall",
        match (arg.as_deref(), elements) {
            (Some("modes"), _) => "modes 12/12".to_string(),
            (_, Some(n)) => format!("{n} elements"),
            _ => "the default discretization".to_string(),
        },
        cl.realization.n_states(),
        cl.realization.ranks,
        1e3 * t.elapsed().as_secs_f64()
    );
    let small = arg.as_deref() == Some("modes");
    let reps = if small { 100 } else { 5 };
    time("closed-loop poles (eigenvalues)", reps, || {
        cl.eigenvalues(1.0).unwrap()
    });
    time("closed-loop poles (dense QR)", reps, || {
        cl.eigenvalues_dense(1.0).unwrap()
    });
    time("closed-loop modes", reps, || cl.modes(1.0).unwrap());
    time("closed-loop poles with vectors (dense QR)", reps, || {
        cl.poles_dense(1.0).unwrap()
    });
    let m = cl.modes(1.0).unwrap();
    println!(
        "first closed-loop mode {:.4} Hz eta {:.5}; stable {}",
        m[0].freq_hz,
        m[0].loss_factor,
        cl.max_real_part(1.0).unwrap() < 0.0
    );
    let mut poles = cl.poles(1.0).unwrap();
    poles.sort_by(|a, b| b.re.total_cmp(&a.re));
    for p in poles.iter().take(3) {
        println!(
            "  pole re {:.3e} rad/s at {:.1} Hz, {:?}, flexural share {:.2}",
            p.re,
            p.freq_hz(),
            p.kind,
            p.flexural_share
        );
    }
    println!("resolves to {:.0} Hz", cl.resolves_to_hz().unwrap());
    let o = SimulateOptions {
        input: Input::Burst {
            freq_hz: 30.0,
            cycles: 10.0,
        },
        duration_s: 1.0,
        step_s: 5e-5,
        max_voltage: vec![],
    };
    time("simulate 1 s at 20 kHz", if small { 10 } else { 1 }, || {
        simulate(&cl, &o).unwrap()
    });
    time(
        "simulate 1 s at 20 kHz, 1 kHz output",
        if small { 10 } else { 1 },
        || simulate_sampled(&cl, &o, 20).unwrap(),
    );
    time("ClosedLoop::new (the first call)", 1, || {
        ClosedLoop::new(&layout, fb.clone(), HostDamping::Reject).unwrap()
    });
}
