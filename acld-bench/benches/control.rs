//! Closed-loop poles of the paper's cantilever with displacement feedback from the tip
//! (target 2 ms on the reference machine, on the paper's model: assumed modes 12/12):
//! the realization is built once, the closed-loop matrix and its eigenvalues per
//! iteration. The `_elements` entries run the default discretization (finite
//! elements), what users get without a `[modes]` choice.

use acld_control::{ClosedLoop, Feedback, HostDamping, Sensor};
use acld_core::layout::Method;
use acld_core::{scenarios, Layout};
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;

/// The paper's cantilever on the assumed modes 12/12 (`modes`) or the default.
fn layout(modes: bool) -> Layout {
    let mut s = scenarios::builtin("paper-cantilever").unwrap();
    if modes {
        s.discretization.method = Method::Modes;
        s.modes.flexural = 12;
        s.modes.longitudinal = 12;
    }
    Layout::new(s).unwrap()
}

fn closed_loop(layout: &Layout) -> ClosedLoop {
    ClosedLoop::new(
        layout,
        Feedback::common(1, Sensor::Point { xi: 1.0 }, 3e5, 0.0),
        HostDamping::Reject,
    )
    .unwrap()
}

fn control(c: &mut Criterion) {
    let layout = layout(true);
    let cl = closed_loop(&layout);
    let elements = closed_loop(&self::layout(false));
    let mut g = c.benchmark_group("control");
    g.bench_function("closed_loop_poles_paper_cantilever", |b| {
        b.iter(|| black_box(cl.eigenvalues(black_box(1.0)).unwrap()))
    });
    g.bench_function("closed_loop_modes_paper_cantilever", |b| {
        b.iter(|| black_box(cl.modes(black_box(1.0)).unwrap()))
    });
    g.bench_function("closed_loop_poles_paper_cantilever_elements", |b| {
        b.iter(|| black_box(elements.eigenvalues(black_box(1.0)).unwrap()))
    });
    g.bench_function("closed_loop_modes_paper_cantilever_elements", |b| {
        b.iter(|| black_box(elements.modes(black_box(1.0)).unwrap()))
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
    let default_layout = self::layout(false);
    g.bench_function("realization_paper_cantilever_elements", |b| {
        b.iter(|| {
            black_box(
                ClosedLoop::new(
                    &default_layout,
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
