//! A 2000-point sweep of the one-patch model (paper-ss, N5 = N3 = 12, 1-1000 Hz)
//! through `acld::sweep::run` (group `sweep`), on a rayon pool of one thread
//! (`serial`) and of two (`parallel`), without and with sound power; and the
//! baseline (`baseline/sweep`): the dense nalgebra point, serially, 2000 times.

mod common;

use acld::evaluate::{Evaluator, EvaluatorOptions};
use acld_bench::{frequencies, layout, model, omega, scenario};
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use std::hint::black_box;

pub const POINTS: usize = 2000;

fn sweep(c: &mut Criterion) {
    let freqs = frequencies(POINTS, 1.0, 1000.0);
    let mut g = c.benchmark_group("sweep");
    g.sample_size(10);
    for sound in [false, true] {
        let tag = if sound { "sound" } else { "no-sound" };
        let ev = Evaluator::new(
            &layout(scenario("paper-ss", 12, 12)),
            EvaluatorOptions {
                solver: None,
                sound_power: sound,
            },
        )
        .expect("evaluator");
        for threads in [1usize, 2] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .expect("pool");
            let name = if threads == 1 { "serial" } else { "parallel" };
            g.bench_function(BenchmarkId::new(name, tag), |b| {
                b.iter(|| pool.install(|| acld::sweep::run(&ev, black_box(&freqs))))
            });
        }
    }
    g.finish();

    let base = common::Baseline::new(&model(scenario("paper-ss", 12, 12)));
    let mut g = c.benchmark_group("baseline");
    g.sample_size(10);
    g.bench_function(BenchmarkId::new("sweep", "no-sound"), |b| {
        b.iter(|| {
            freqs
                .iter()
                .map(|&f| base.point(omega(black_box(f)), false))
                .collect::<Vec<_>>()
        })
    });
    g.finish();
}

criterion_group! {
    name = benches;
    config = common::criterion();
    targets = sweep
}
criterion_main!(benches);
