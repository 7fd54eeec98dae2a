//! Closed-loop poles of the paper's cantilever with displacement feedback from the tip
//! (target 2 ms on the reference machine): what each entry measures, per iteration.
//! - `closed_loop_poles_*`: every pole at one gain, `ClosedLoop::eigenvalues(1.0)` on a
//!   `ClosedLoop` built once (a call per gain, as tune and the root locus make them):
//!   the law's feedback rows, `K W` and the Aberth iteration on the open loop's
//!   eigenbasis (`acld_control::eigenbasis`).
//! - `closed_loop_poles_*_dense`: the same poles by the dense Hessenberg/QR of the
//!   closed-loop matrix (`eigenvalues_dense`), the method the update replaces.
//! - `closed_loop_poles_*_rational(_dense)`: the same for an order-4 rational controller
//!   behind a low-pass (five loop states, solved by their resolvent in the update).
//! - `closed_loop_modes_*`: the classified poles and flexural modes (`modes(1.0)`: the
//!   dense QR with eigenvectors, for the energy shares).
//! - `realization_*`: the first call, `ClosedLoop::new`: the model, the GHM state space
//!   and the open loop's eigenbasis (dense QR with eigenvectors and `W^-1 B`, once).
//!
//! The `_elements` entries run the default discretization (finite elements: 256 states
//! on the paper's cantilever), what users get without a `[modes]` choice; the others
//! the assumed modes 12/12 (86 states).

use acld_control::{ClosedLoop, Feedback, HostDamping, Rational, Sensor};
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

/// An order-4 rational controller (poles by the cantilever's first two modes) behind a
/// 3 kHz low-pass: five loop states.
fn rational_loop(layout: &Layout) -> ClosedLoop {
    let c = num_complex::Complex64::new;
    let mut fb = Feedback::common(1, Sensor::Point { xi: 1.0 }, 0.0, 0.0);
    fb.loops[0].rational = Some(Rational {
        gain: 3e5,
        zeros: vec![c(-100.0, 150.0), c(-100.0, -150.0)],
        poles: vec![
            c(-20.0, 190.0),
            c(-20.0, -190.0),
            c(-60.0, 1200.0),
            c(-60.0, -1200.0),
        ],
    });
    fb.cutoff_hz = Some(3000.0);
    ClosedLoop::new(layout, fb, HostDamping::Reject).unwrap()
}

fn control(c: &mut Criterion) {
    let layout = layout(true);
    let cl = closed_loop(&layout);
    let elements = closed_loop(&self::layout(false));
    let mut g = c.benchmark_group("control");
    g.bench_function("closed_loop_poles_paper_cantilever", |b| {
        b.iter(|| black_box(cl.eigenvalues(black_box(1.0)).unwrap()))
    });
    g.bench_function("closed_loop_poles_paper_cantilever_dense", |b| {
        b.iter(|| black_box(cl.eigenvalues_dense(black_box(1.0)).unwrap()))
    });
    g.bench_function("closed_loop_modes_paper_cantilever", |b| {
        b.iter(|| black_box(cl.modes(black_box(1.0)).unwrap()))
    });
    g.bench_function("closed_loop_poles_paper_cantilever_elements", |b| {
        b.iter(|| black_box(elements.eigenvalues(black_box(1.0)).unwrap()))
    });
    g.bench_function("closed_loop_poles_paper_cantilever_elements_dense", |b| {
        b.iter(|| black_box(elements.eigenvalues_dense(black_box(1.0)).unwrap()))
    });
    g.bench_function("closed_loop_modes_paper_cantilever_elements", |b| {
        b.iter(|| black_box(elements.modes(black_box(1.0)).unwrap()))
    });
    let rational = rational_loop(&self::layout(false));
    g.bench_function(
        "closed_loop_poles_paper_cantilever_elements_rational",
        |b| b.iter(|| black_box(rational.eigenvalues(black_box(1.0)).unwrap())),
    );
    g.bench_function(
        "closed_loop_poles_paper_cantilever_elements_rational_dense",
        |b| b.iter(|| black_box(rational.eigenvalues_dense(black_box(1.0)).unwrap())),
    );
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
