//! One full frequency point of the one-patch model at N5 = N3 = 12 assumed modes (group `point`):
//! through `acld::evaluate::Evaluator` (passive, paper rule, eigen maximum, bare beam,
//! second variations, loss factors, KE, optionally sound power), and the core-only
//! path (`Model::respond`, eigen maximizer, passive and maximum loss factors and KE,
//! optionally `Radiator::prepare` + two `sound_power`s), with its parts
//! (`respond`, `prepare`, `sound_power`). Group `baseline`: the same core-only math
//! in dense nalgebra with an allocation per point.

mod common;

use acld::evaluate::{Evaluator, EvaluatorOptions};
use acld_bench::{layout, model, omega, resonance_hz, scenario};
use acld_core::c64;
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use std::hint::black_box;

const SCENARIO: &str = "paper-ss";

/// The assumed modes at 12/12 (the reference every other entry is compared with;
/// the scenarios' default is now the finite elements).
fn modes12() -> acld_core::Scenario {
    let mut s = scenario(SCENARIO, 12, 12);
    s.discretization.method = acld_core::layout::Method::Modes;
    s
}

fn point(c: &mut Criterion) {
    let m = model(modes12());
    let f = resonance_hz(&m);
    let w = omega(f);
    let mut g = c.benchmark_group("point");
    for sound in [false, true] {
        let tag = if sound { "sound" } else { "no-sound" };
        let ev = Evaluator::new(
            &layout(modes12()),
            EvaluatorOptions {
                solver: None,
                sound_power: sound,
            },
        )
        .expect("evaluator");
        let mut ws = ev.workspace();
        g.bench_function(BenchmarkId::new("evaluator", tag), |b| {
            b.iter(|| ev.evaluate_with(black_box(f), &mut ws).expect("point"))
        });

        let mut core = common::CorePoint::new(&m);
        g.bench_function(BenchmarkId::new("core", tag), |b| {
            b.iter(|| core.run(black_box(w), sound))
        });
    }
    // The same evaluator with the per-point estimate (what `acld sweep` runs), and
    // on finite elements (`[discretization] method = "elements"`).
    let ev = Evaluator::new(&layout(modes12()), no_sound())
        .expect("evaluator")
        .with_estimate()
        .expect("estimate");
    let mut ws = ev.workspace();
    g.bench_function(BenchmarkId::new("evaluator-estimate", "no-sound"), |b| {
        b.iter(|| ev.evaluate_with(black_box(f), &mut ws).expect("point"))
    });
    for n in [20, 30, 40] {
        let mut s = modes12();
        s.discretization.method = acld_core::layout::Method::Elements;
        s.discretization.elements = n;
        let ev = Evaluator::new(&layout(s), no_sound()).expect("evaluator");
        let mut ws = ev.workspace();
        g.bench_function(BenchmarkId::new("evaluator-elements", n), |b| {
            b.iter(|| ev.evaluate_with(black_box(f), &mut ws).expect("point"))
        });
    }
    // Higher element orders (`[discretization] order`), `ELEMENTS:ORDER`: 10:8 is
    // the cheapest measured to meet issue 15's goal to 10 kHz on the paper's beams.
    for (n, order) in [(10, 8), (10, 7), (20, 6)] {
        let mut s = modes12();
        s.discretization.method = acld_core::layout::Method::Elements;
        s.discretization.elements = n;
        s.discretization.order = order;
        // Exactly this count at every frequency (10 at order 8 would follow it).
        s.discretization.follow_frequency = false;
        let ev = Evaluator::new(&layout(s), no_sound()).expect("evaluator");
        let mut ws = ev.workspace();
        g.bench_function(
            BenchmarkId::new("evaluator-elements-order", format!("{n}:{order}")),
            |b| b.iter(|| ev.evaluate_with(black_box(f), &mut ws).expect("point")),
        );
    }
    // The default discretization (`acld_core::layout::Discretization::default()`,
    // order 8, the count following the frequency: 2 elements at this point), without
    // and with the per-point estimate.
    let default = || {
        let mut s = scenario(SCENARIO, 12, 12);
        s.discretization = acld_core::layout::Discretization::default();
        layout(s)
    };
    let ev = Evaluator::new(&default(), no_sound()).expect("evaluator");
    let mut ws = ev.workspace();
    g.bench_function(BenchmarkId::new("evaluator-default", "no-sound"), |b| {
        b.iter(|| ev.evaluate_with(black_box(f), &mut ws).expect("point"))
    });
    let ev = Evaluator::new(&default(), no_sound())
        .expect("evaluator")
        .with_estimate()
        .expect("estimate");
    let mut ws = ev.workspace();
    g.bench_function(
        BenchmarkId::new("evaluator-default-estimate", "no-sound"),
        |b| b.iter(|| ev.evaluate_with(black_box(f), &mut ws).expect("point")),
    );
    let mut ws = m.workspace();
    g.bench_function("respond", |b| {
        b.iter(|| m.respond(black_box(w), &mut ws).expect("respond"))
    });
    let rad = m.radiator();
    let mut rws = rad.workspace();
    g.bench_function("prepare", |b| {
        b.iter(|| rad.prepare(black_box(w), &mut rws))
    });
    m.respond(w, &mut ws).expect("respond");
    let q = ws.response().amplitudes(&[c64::new(0.0, 0.0)]);
    rad.prepare(w, &mut rws);
    g.bench_function("sound_power", |b| {
        b.iter(|| rad.sound_power(&rws, black_box(&q[..m.n_flexural()])))
    });
    g.finish();

    let base = common::Baseline::new(&m);
    let mut g = c.benchmark_group("baseline");
    g.bench_function(BenchmarkId::new("point", "no-sound"), |b| {
        b.iter(|| base.point(black_box(w), false))
    });
    g.bench_function(BenchmarkId::new("point", "sound"), |b| {
        b.iter(|| base.point(black_box(w), true))
    });
    g.bench_function("respond", |b| b.iter(|| base.respond(black_box(w))));
    g.bench_function("sound_power", |b| {
        b.iter(|| base.sound_power(black_box(w), &q[..m.n_flexural()]))
    });
    g.finish();
}

fn no_sound() -> EvaluatorOptions {
    EvaluatorOptions {
        solver: None,
        sound_power: false,
    }
}

criterion_group! {
    name = benches;
    config = common::criterion();
    targets = point
}
criterion_main!(benches);
