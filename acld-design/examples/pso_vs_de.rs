//! Which global method reaches the optimum in fewer cost evaluations: this
//! crate's search (its particle swarm; differential evolution before) or argmin's
//! particle swarm, on two paper
//! problems, each over seeds 1-7, with the same population and the same budget of
//! cost evaluations (no polish). The target is the best cost of a default search
//! plus 0.2 dB; a run that misses it within the budget counts as the budget. It
//! prints the evaluations to the target per seed, their median, the hits and the
//! worst best cost reached.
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

const SEEDS: u64 = 7;

/// argmin's particle swarm on `d` with `particles` particles and `seed`, for a
/// budget of `budget` cost evaluations (the first swarm is one iteration's worth),
/// stopping early at `target` (dB) if given: the evaluations made and the best cost.
fn argmin_pso(
    d: &Design,
    particles: usize,
    seed: u64,
    budget: u64,
    target: Option<f64>,
) -> (u64, f64) {
    let dim = d.dim();
    let cost = Cost {
        design: d,
        evals: AtomicU64::new(0),
    };
    let solver = ParticleSwarm::new((vec![0.0; dim], vec![1.0; dim]), particles)
        .with_rng_generator(rand::rngs::StdRng::seed_from_u64(seed));
    let res = Executor::new(cost, solver)
        .configure(|s| {
            let s = s.max_iters(budget / particles as u64 - 1);
            match target {
                Some(t) => s.target_cost(t),
                None => s,
            }
        })
        .run()
        .unwrap();
    let n = res
        .problem
        .problem
        .as_ref()
        .unwrap()
        .evals
        .load(Ordering::Relaxed);
    (n, res.state().get_best_cost())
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
        (
            "paper-ss",
            Term::LossFactor,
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
        let dim = d.dim();
        // The same population for both and the same budget of cost evaluations.
        let particles = (8 * dim).clamp(16, 48);
        let (mut de, mut pso) = (Vec::new(), Vec::new());
        for seed in 1..=SEEDS {
            let o = SearchOptions {
                seed,
                population: particles,
                target_db: Some(target),
                // The first population is one generation of evaluations.
                generations: (budget as usize / particles).saturating_sub(1),
                spread_db: 0.0,
                polish_iterations: 0,
                ..Default::default()
            };
            let r = search(&d, &[], &o, &|| {}).unwrap();
            let hit = r.best.cost_db <= target;
            de.push((if hit { r.evaluations } else { budget }, r.best.cost_db));
            let (n, best_pso) = argmin_pso(&d, particles, seed, budget, Some(target));
            pso.push((if best_pso <= target { n } else { budget }, best_pso));
        }
        // The best cost at a small fixed budget (8 generations), no target.
        let short = (8 * particles) as u64;
        let (mut de_short, mut pso_short) = (Vec::new(), Vec::new());
        for seed in 1..=SEEDS {
            let o = SearchOptions {
                seed,
                population: particles,
                generations: 7,
                spread_db: 0.0,
                polish_iterations: 0,
                ..Default::default()
            };
            de_short.push(search(&d, &[], &o, &|| {}).unwrap().best.cost_db);
            pso_short.push(argmin_pso(&d, particles, seed, short, None).1);
        }
        let summary = |v: &[f64]| {
            let mut v = v.to_vec();
            v.sort_by(f64::total_cmp);
            format!(
                "median {:.4} dB, spread {:.4} dB (min {:.4}, max {:.4})",
                v[v.len() / 2],
                v[v.len() - 1] - v[0],
                v[0],
                v[v.len() - 1]
            )
        };
        println!(
            "  best cost after {short} evaluations, seeds 1-{SEEDS}: acld-design {}; argmin PSO {}",
            summary(&de_short),
            summary(&pso_short)
        );
        let median = |v: &[(u64, f64)]| {
            let mut e: Vec<u64> = v.iter().map(|x| x.0).collect();
            e.sort_unstable();
            e[e.len() / 2]
        };
        let worst = |v: &[(u64, f64)]| v.iter().map(|x| x.1).fold(f64::NEG_INFINITY, f64::max);
        let hits = |v: &[(u64, f64)]| v.iter().filter(|x| x.1 <= target).count();
        println!(
            "{name} {term:?} ({count} patch(es), dim {dim}, population {particles}, budget {budget}): \
             target {target:.4} dB (best long run + 0.2)\n  \
             acld-design: evaluations to the target, seeds 1-{SEEDS}: {:?}, median {}, hit {}/{SEEDS}, worst best cost {:.4} dB\n  \
             argmin PSO : evaluations to the target, seeds 1-{SEEDS}: {:?}, median {}, hit {}/{SEEDS}, worst best cost {:.4} dB",
            de.iter().map(|x| x.0).collect::<Vec<_>>(),
            median(&de),
            hits(&de),
            worst(&de),
            pso.iter().map(|x| x.0).collect::<Vec<_>>(),
            median(&pso),
            hits(&pso),
            worst(&pso),
        );
    }
}
