//! Which global method reaches the optimum in fewer cost evaluations: this
//! crate's differential evolution or argmin's particle swarm, on two paper
//! problems, each over 5 seeds. The target is the best cost any long run found
//! plus 0.2 dB; a run that misses it within the budget counts as the budget.
//!
//! `cargo run --release -p acld-design --example pso_vs_de`

use acld_core::scenarios;
use acld_design::{search, Coverage, Design, Objective, SearchOptions, Term};
use argmin::core::{CostFunction, Error, Executor};
use argmin::solver::particleswarm::ParticleSwarm;
use rand::SeedableRng;
use std::sync::atomic::{AtomicU64, Ordering};

struct Cost<'a> {
    design: &'a Design,
    evals: AtomicU64,
}

impl CostFunction for Cost<'_> {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, u: &Vec<f64>) -> Result<f64, Error> {
        self.evals.fetch_add(1, Ordering::Relaxed);
        let u: Vec<f64> = u.iter().map(|x| x.clamp(0.0, 1.0)).collect();
        Ok(self
            .design
            .evaluate_sequential(&self.design.extents(&u))
            .map_or(f64::INFINITY, |e| e.cost_db))
    }
}

fn main() {
    let budget = 1500u64;
    let problems = [
        (
            "paper-ss",
            Term::KineticEnergy,
            1,
            Coverage { min: 0.1, max: 0.5 },
            None,
        ),
        (
            "paper-clamped",
            Term::SoundPower,
            2,
            Coverage::fixed(0.4),
            Some(50.0),
        ),
    ];
    for (name, term, count, coverage, vmax) in problems {
        let d = Design {
            scenario: scenarios::builtin(name).unwrap().with_max_voltage(vmax),
            count,
            coverage,
            min_length: 0.02,
            min_gap: 0.02,
            band_hz: (20.0, 400.0),
            points: 16,
            objective: Objective::single(term),
        };
        let best = search(&d, &[], &SearchOptions::default(), &|| {})
            .unwrap()
            .best
            .cost_db;
        let target = best + 0.2;
        let (mut de, mut pso) = (Vec::new(), Vec::new());
        for seed in 1..=5u64 {
            let o = SearchOptions {
                seed,
                target_db: Some(target),
                generations: 200,
                polish_iterations: 0,
                ..Default::default()
            };
            let r = search(&d, &[], &o, &|| {}).unwrap();
            de.push(if r.best.cost_db <= target {
                r.evaluations
            } else {
                budget
            });
            let dim = d.dim();
            let particles = (8 * dim).clamp(16, 48);
            let cost = Cost {
                design: &d,
                evals: AtomicU64::new(0),
            };
            let solver = ParticleSwarm::new((vec![0.0; dim], vec![1.0; dim]), particles)
                .with_rng_generator(rand::rngs::StdRng::seed_from_u64(seed));
            let res = Executor::new(cost, solver)
                .configure(|s| s.max_iters(budget / particles as u64).target_cost(target))
                .run()
                .unwrap();
            let hit = res.state().get_best_cost() <= target;
            let n = res
                .problem
                .problem
                .as_ref()
                .unwrap()
                .evals
                .load(Ordering::Relaxed);
            pso.push(if hit { n } else { budget });
        }
        let mean = |v: &[u64]| v.iter().sum::<u64>() as f64 / v.len() as f64;
        println!(
            "{name} {term:?} ({count} patch(es), dim {}): target {target:.4} dB; evaluations to reach it, seeds 1-5: DE {de:?} (mean {:.0}), PSO {pso:?} (mean {:.0})",
            d.dim(),
            mean(&de),
            mean(&pso)
        );
    }
}
