//! Closed-loop poles of the paper's cantilever with displacement feedback from the tip
//! (target 2 ms on the reference machine): the realization is built once, the
//! closed-loop matrix and its eigenvalues per iteration.

use acld_control::{ClosedLoop, Feedback, HostDamping, Sensor};
use acld_core::{scenarios, Layout};
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;

fn control(c: &mut Criterion) {
    let layout = Layout::new(scenarios::builtin("paper-cantilever").unwrap()).unwrap();
    let cl = ClosedLoop::new(
        &layout,
        Feedback::common(1, Sensor::Point { xi: 1.0 }, 3e5, 0.0),
        HostDamping::Reject,
    )
    .unwrap();
    let mut g = c.benchmark_group("control");
    g.bench_function("closed_loop_poles_paper_cantilever", |b| {
        b.iter(|| black_box(cl.eigenvalues(black_box(1.0)).unwrap()))
    });
    g.bench_function("closed_loop_modes_paper_cantilever", |b| {
        b.iter(|| black_box(cl.modes(black_box(1.0)).unwrap()))
    });
    g.bench_function("realization_paper_cantilever", |b| {
        b.iter(|| {
            black_box(
                ClosedLoop::new(
                    &layout,
                    Feedback::common(1, Sensor::Point { xi: 1.0 }, 3e5, 0.0),
                    HostDamping::Reject,
                )
                .unwrap(),
            )
        })
    });
    g.finish();
}

criterion_group!(benches, control);
criterion_main!(benches);
