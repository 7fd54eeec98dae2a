//! Where an element point's time goes (diagnostic): each part timed in a loop,
//! best of 7 batches. `cargo run --release -p acld-bench --example fe_parts -- N...`
use acld::evaluate::{Evaluator, EvaluatorOptions};
use acld_bench::{layout, model, omega, resonance_hz, scenario};
use acld_core::layout::Method;
use acld_core::{c64, Layout, Model};
use std::hint::black_box;
use std::time::Instant;

fn time<F: FnMut()>(mut f: F) -> f64 {
    // Short batches, best of many: on a loaded machine some batch runs uninterrupted.
    let t = Instant::now();
    f();
    let once = t.elapsed().as_secs_f64();
    let reps = ((2e-4 / once.max(1e-9)) as usize).clamp(1, 2000);
    let mut best = f64::INFINITY;
    for _ in 0..400 {
        let t = Instant::now();
        for _ in 0..reps {
            f();
        }
        best = best.min(t.elapsed().as_secs_f64() / reps as f64);
    }
    best * 1e6
}

fn main() {
    let sizes: Vec<(usize, usize)> = std::env::args()
        .skip(1)
        .map(|a| {
            let mut p = a.split(':');
            let n = p.next().unwrap().parse().unwrap();
            (n, p.next().map_or(3, |o| o.parse().unwrap()))
        })
        .collect();
    let base = {
        let mut s = scenario("paper-ss", 12, 12);
        s.discretization.method = Method::Modes;
        s
    };
    let f = resonance_hz(&model(base.clone()));
    let w = omega(f);
    let opts = || EvaluatorOptions {
        solver: None,
        sound_power: false,
    };
    let ev = Evaluator::new(&layout(base.clone()), opts()).unwrap();
    let mut ws = ev.workspace();
    let modes = time(|| {
        black_box(ev.evaluate_with(black_box(f), &mut ws).unwrap());
    });
    let m = model(base.clone());
    let mut mws = m.workspace();
    let modes_respond = time(|| m.respond(black_box(w), &mut mws).unwrap());
    let ev = Evaluator::new(&layout(base.clone()), opts())
        .unwrap()
        .with_estimate()
        .unwrap();
    let mut ws = ev.workspace();
    let modes_est = time(|| {
        black_box(ev.evaluate_with(black_box(f), &mut ws).unwrap());
    });
    println!(
        "modes 12/12: point {modes:.2} us (with estimate {modes_est:.2}), respond {modes_respond:.2} us"
    );
    for (n, order) in sizes {
        let mut s = base.clone();
        s.discretization.method = Method::Elements;
        s.discretization.elements = n;
        s.discretization.order = order;
        // Exactly this count at every frequency (10 at order 8 would follow it).
        s.discretization.follow_frequency = false;
        let ev = Evaluator::new(&layout(s.clone()), opts()).unwrap();
        let mut ws = ev.workspace();
        let point = time(|| {
            black_box(ev.evaluate_with(black_box(f), &mut ws).unwrap());
        });
        let ev = Evaluator::new(&layout(s.clone()), opts())
            .unwrap()
            .with_estimate()
            .unwrap();
        let mut ws = ev.workspace();
        let estimated = time(|| {
            black_box(ev.evaluate_with(black_box(f), &mut ws).unwrap());
        });
        let m = model(s.clone());
        let fe = m.elements().unwrap();
        let mut mws = m.workspace();
        let respond = time(|| m.respond(black_box(w), &mut mws).unwrap());
        let mut few = fe.workspace();
        let fe_respond = time(|| fe.respond(black_box(w), &mut few).unwrap());
        let pencil = time(|| fe.pencil_into(black_box(w), &mut few));
        let mut g = [c64::new(0.0, 0.0)];
        let moduli = time(|| m.try_moduli_into(black_box(w), &mut g).unwrap());
        let bare = Model::new(&Layout::new(s.bare(1e-3)).unwrap()).unwrap();
        let mut bws = bare.workspace();
        let bare_t = time(|| bare.respond(black_box(w), &mut bws).unwrap());
        let q = vec![c64::new(1.0, 0.5); m.n_dof()];
        let ke = time(|| {
            black_box(m.kinetic_energy(w, black_box(&q)));
        });
        println!(
            "elements {n}:{order}: n_dof {} point {point:.2} us = {:.2}x, with estimate {estimated:.2} us = {:.2}x (of the modes' without); Model::respond {respond:.2} (fe.respond {fe_respond:.2}, pencil {pencil:.2}, moduli {moduli:.3}); bare respond {bare_t:.2} (n {}); KE form {ke:.3}",
            fe.n_dof(),
            point / modes,
            estimated / modes,
            bare.n_dof()
        );
    }
}
