//! The radiated sound power on the default discretization (finite elements of
//! order 8 at 10 elements, paper-ss): one evaluator point without and with sound
//! power at 200 Hz, 10 kHz and 5 MHz (group `sound`, ids `point/no-sound@F` and
//! `point/sound@F`), and the far-field tables alone (`prepare@F`,
//! `Model::prepare_radiation`). The cost of the sound power is the ratio of the
//! two point entries of one run.

mod common;

use acld_bench::{evaluator, layout, omega};
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use std::hint::black_box;

fn sound(c: &mut Criterion) {
    let s = acld_core::scenarios::builtin("paper-ss").expect("built-in scenario");
    let model = acld_core::Model::new(&layout(s.clone())).expect("model");
    let mut g = c.benchmark_group("sound");
    g.sample_size(10);
    for f in [200.0, 1e4, 5e6] {
        for sound in [false, true] {
            let tag = if sound { "sound" } else { "no-sound" };
            let ev = evaluator(&s, sound);
            let mut ws = ev.workspace();
            g.bench_function(BenchmarkId::new("point", format!("{tag}@{f}")), |b| {
                b.iter(|| ev.evaluate_with(black_box(f), &mut ws).expect("point"))
            });
        }
        let mut rws = model.radiation_workspace();
        g.bench_function(BenchmarkId::new("prepare", f), |b| {
            b.iter(|| model.prepare_radiation(black_box(omega(f)), &mut rws))
        });
    }
    g.finish();
}

criterion_group! {
    name = benches;
    config = common::criterion();
    targets = sound
}
criterion_main!(benches);
