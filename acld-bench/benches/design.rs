//! The cost of one layout-design evaluation (group `design`), on paper-ss with one
//! patch (0.3-0.7) and two (0.1-0.3, 0.6-0.8), each in both discretizations, named
//! `DISC/...` with `DISC` = `modes` (the assumed modes pinned, `[modes]` 12/12) or
//! `elements` (the default: finite elements of order 8 whose count follows the
//! frequency, 2, 3 and 4 elements over this band, as a default sweep takes them):
//!
//! * `DISC/cost/TERM/N`: one acld-design cost evaluation of the layout with every
//!   patch limited to 50 V over 100 band points (20-1000 Hz, frequencies in
//!   sequence): the models built (one per mesh level the band needs, host integrals
//!   reused, as in a search), then per point the response and the limited strategy
//!   of the term (min-KE or min-power control; for `loss-factor` acld-multi's `dual`).
//! * `DISC/sweep-band/{no-sound,sound}/N`: a default sweep of the same layout without
//!   limits over the same 100 band points, in sequence on one workspace
//!   (`Evaluator::evaluate_with`: passive, paper, eigen maximum, bare beam; with or
//!   without the sound power), its evaluators built before (a sweep builds each mesh
//!   level once, at its first point). Per point it is the cost's sweep point.
//! * `DISC/sweep-point/{no-sound,sound}/N`: one such sweep point at 500 Hz (3
//!   elements on the default).
//! * `DISC/model-new/N`: the model assembly alone (10 elements on the default: the
//!   top count); `DISC/model-with-host/N` the same with the host beam's integrals
//!   given; `elements/model-band/N` the models of the band's mesh levels (the first
//!   with the host's integrals given, the others `Model::with_element_count` of it:
//!   what the cost builds per layout).
//!
//! The ratio issue 19 asks for (at most 2) is `cost / 100` over `sweep-band / 100` of
//! the same discretization and patch count, measured in one run: `sound` for
//! `sound-power`, `no-sound` for `ke` and `loss-factor`. The model builds are part
//! of the cost (amortized over the 100 points).
//! `cargo bench -p acld-bench --bench design -- --warm-up-time 1 --measurement-time 2 design`

mod common;

use acld::design::{Coverage, Design, Objective, Term};
use acld::evaluate::{Evaluator, EvaluatorOptions};
use acld_bench::{layout, scenario};
use acld_core::assembly::HostIntegrals;
use acld_core::layout::Method;
use acld_core::resolution::elements_at;
use acld_core::Model;
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use std::hint::black_box;

const POINTS: usize = 100;

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("design");
    for (disc, method) in [("modes", Method::Modes), ("elements", Method::Elements)] {
        for extents in [vec![(0.3, 0.7)], vec![(0.1, 0.3), (0.6, 0.8)]] {
            let n = extents.len();
            let mut s = scenario("paper-ss", 12, 12);
            s.discretization.method = method;
            s = s.with_patch_extents(&extents).expect("extents");
            let band: Vec<f64> = (0..POINTS)
                .map(|i| 20.0 + 980.0 * i as f64 / (POINTS - 1) as f64)
                .collect();
            for sound in [false, true] {
                let ev = Evaluator::new(
                    &layout(s.clone()),
                    EvaluatorOptions {
                        solver: None,
                        sound_power: sound,
                    },
                )
                .expect("evaluator");
                let mut ws = ev.workspace();
                let tag = if sound { "sound" } else { "no-sound" };
                g.bench_function(
                    BenchmarkId::new(format!("{disc}/sweep-point/{tag}"), n),
                    |b| b.iter(|| ev.evaluate_with(black_box(500.0), &mut ws).expect("point")),
                );
                g.bench_function(
                    BenchmarkId::new(format!("{disc}/sweep-band/{tag}"), n),
                    |b| {
                        b.iter(|| {
                            for &f in &band {
                                black_box(ev.evaluate_with(black_box(f), &mut ws).expect("point"));
                            }
                        })
                    },
                );
            }
            let lay = layout(s.clone());
            g.bench_function(BenchmarkId::new(format!("{disc}/model-new"), n), |b| {
                b.iter(|| Model::new(black_box(&lay)).expect("model"))
            });
            let host = HostIntegrals::new(&lay);
            g.bench_function(
                BenchmarkId::new(format!("{disc}/model-with-host"), n),
                |b| b.iter(|| Model::with_host(black_box(&lay), &host).expect("model")),
            );
            if method == Method::Elements {
                let mut counts: Vec<usize> = band.iter().map(|&f| elements_at(&s, f)).collect();
                counts.dedup();
                let mut first = s.clone();
                first.discretization.elements = counts[0];
                first.discretization.follow_frequency = false;
                let first = layout(first);
                g.bench_function(BenchmarkId::new(format!("{disc}/model-band"), n), |b| {
                    b.iter(|| {
                        let m = Model::with_host(black_box(&first), &host).expect("model");
                        for &e in &counts[1..] {
                            black_box(m.with_element_count(e).expect("level"));
                        }
                        m
                    })
                });
            }
            for term in [Term::KineticEnergy, Term::SoundPower, Term::LossFactor] {
                let d = Design {
                    scenario: s.clone().with_max_voltage(Some(50.0)),
                    count: n,
                    coverage: Coverage::fixed(0.4),
                    min_length: 0.02,
                    min_gap: 0.02,
                    band_hz: (20.0, 1000.0),
                    points: POINTS,
                    objective: Objective::single(term),
                };
                d.validate().expect("design");
                g.bench_function(
                    BenchmarkId::new(format!("{disc}/cost/{}", term.name()), n),
                    |b| b.iter(|| d.evaluate_sequential(black_box(&extents)).expect("cost")),
                );
            }
        }
    }
    g.finish();
}

criterion_group! {
    name = benches;
    config = common::criterion();
    targets = bench
}
criterion_main!(benches);
