//! Controller design on the paper beams: one tune of the cantilever's PD gains with a
//! small budget (2 starts of 40 Nelder-Mead iterations over 100 band points, the
//! plant's grid and the band's forms built inside), and the fit of one controller
//! (order 8 to the simply supported beam's min-KE H*, both methods, the ideal
//! computed once outside).

use acld::ideal_control::{fit_controller, ideal_points, Ideal};
use acld_control::fit::FitMethod;
use acld_control::tuning::{Constraints, TuneObjective, TuneOptions, Tuner};
use acld_control::Sensor;
use acld_core::{scenarios, Layout};
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;

fn tune(c: &mut Criterion) {
    let cantilever = Layout::new(scenarios::builtin("paper-cantilever").unwrap()).unwrap();
    let ss = Layout::new(scenarios::builtin("paper-ss").unwrap()).unwrap();
    let mut g = c.benchmark_group("tune");
    g.sample_size(10);
    g.bench_function("tune_ke_paper_cantilever_2x40", |b| {
        b.iter(|| {
            let tuner = Tuner::new(
                &cantilever,
                Sensor::Point { xi: 1.0 },
                None,
                TuneObjective::KineticEnergy,
                Constraints {
                    max_voltage: Some(vec![50.0]),
                    ..Constraints::default()
                },
                (10.0, 1000.0),
                100,
            )
            .unwrap();
            black_box(
                tuner
                    .tune(&TuneOptions {
                        starts: 2,
                        iterations: 40,
                        ..TuneOptions::default()
                    })
                    .unwrap(),
            )
        })
    });
    let freqs: Vec<f64> = (0..400).map(|i| 10.0 + 990.0 * i as f64 / 399.0).collect();
    let ideal = ideal_points(
        &ss,
        Sensor::Point { xi: 0.5 },
        &[Ideal::MinKineticEnergy],
        &freqs,
    )
    .unwrap()
    .remove(0);
    g.bench_function("fit_min_ke_order8_paper_ss", |b| {
        b.iter(|| {
            black_box(
                fit_controller(
                    black_box(&ideal),
                    0,
                    8,
                    &[FitMethod::VectorFitting, FitMethod::FixedPoles],
                    None,
                )
                .unwrap(),
            )
        })
    });
    g.finish();
}

criterion_group!(benches, tune);
criterion_main!(benches);
