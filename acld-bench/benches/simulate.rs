//! A 1 s time response of the paper's cantilever at 20 kHz sampling (20 000 steps, a
//! tone burst, tip displacement feedback; target 100 ms on the reference machine):
//! the realization is built once, each iteration discretizes (matrix exponential and
//! the step's energy integrals) and steps. The target is for the paper's model
//! (assumed modes 12/12); the `_elements` entry runs the default discretization.

use acld_control::simulate::simulate;
use acld_control::{ClosedLoop, Feedback, HostDamping, Input, Sensor, SimulateOptions};
use acld_core::layout::Method;
use acld_core::{scenarios, Layout};
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;

fn closed_loop(modes: bool) -> ClosedLoop {
    let mut s = scenarios::builtin("paper-cantilever").unwrap();
    if modes {
        s.discretization.method = Method::Modes;
        s.modes.flexural = 12;
        s.modes.longitudinal = 12;
    }
    ClosedLoop::new(
        &Layout::new(s).unwrap(),
        Feedback::common(1, Sensor::Point { xi: 1.0 }, 3e5, 0.0),
        HostDamping::Reject,
    )
    .unwrap()
}

fn bench(c: &mut Criterion) {
    let cl = closed_loop(true);
    let elements = closed_loop(false);
    let opts = SimulateOptions {
        input: Input::Burst {
            freq_hz: 30.0,
            cycles: 10.0,
        },
        duration_s: 1.0,
        step_s: 5e-5,
        max_voltage: vec![],
    };
    let mut g = c.benchmark_group("simulate");
    g.sample_size(10);
    g.bench_function("time_response_1s_20khz_paper_cantilever", |b| {
        b.iter(|| black_box(simulate(&cl, black_box(&opts)).unwrap()))
    });
    g.bench_function("time_response_1s_20khz_paper_cantilever_elements", |b| {
        b.iter(|| black_box(simulate(&elements, black_box(&opts)).unwrap()))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
