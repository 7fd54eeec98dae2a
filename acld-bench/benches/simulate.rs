//! A 1 s time response of the paper's cantilever at 20 kHz sampling (20 000 steps, a
//! tone burst, tip displacement feedback; target 100 ms on the reference machine).
//! The `ClosedLoop` (realization) is built once, outside the timing; each iteration is
//! one whole `simulate` call: the eigen-decomposition, the forms and the 20 000
//! samples with every output.
//! - `time_response_1s_20khz_*`: a sample (sensor, voltage, energies, works) at every
//!   one of the 20 000 steps.
//! - `..._elements_1khz_output`: `simulate_sampled(.., 20)`, the same 20 kHz steps
//!   sampled at 1 kHz (1001 samples, equal to the full run's at those times).
//! - `..._stepped`: the same as the full run, by stepping `exp(F h)` (the path a
//!   voltage limit takes; before the eigenbasis, every run's).
//!
//! Without a limit, `simulate` propagates in the closed loop's eigenbasis: `O(nx)` a
//! step, the outputs and energies of 256 samples at a time by matrix products over
//! the modes still alive. Without a suffix, the paper's model (assumed modes 12/12, 86 states); `_elements`
//! the default discretization (finite elements, 256 states plus the load's 2 and the
//! held voltage's 1).

use acld_control::simulate::{simulate, simulate_sampled, simulate_stepped};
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
    g.bench_function(
        "time_response_1s_20khz_paper_cantilever_elements_1khz_output",
        |b| b.iter(|| black_box(simulate_sampled(&elements, black_box(&opts), 20).unwrap())),
    );
    g.bench_function(
        "time_response_1s_20khz_paper_cantilever_elements_stepped",
        |b| b.iter(|| black_box(simulate_stepped(&elements, black_box(&opts), 1).unwrap())),
    );
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
