//! Every backend on the model's own pencils: the paper's scenarios and random
//! layouts of 2 to 4 patches. The exact eigen maximizer is the reference; it is
//! itself checked against a dense grid and Eq. 23.

use acld::core::{c64, scenarios, Layout, Model, Patch, VoltageSolver};
use acld::direct::{paper_roots, EigenMaximizer};
use acld_testkit::{Problem, SolveCase};
use std::f64::consts::PI;

struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64) / ((1u64 << 53) as f64)
    }
}

fn problem(name: &str, patches: Option<Vec<Patch>>, freq_hz: f64) -> Problem {
    let mut s = scenarios::builtin(name).unwrap();
    if let Some(p) = patches {
        s.patches = p;
    }
    Model::new(&Layout::new(s).unwrap())
        .unwrap()
        .control_problem(2.0 * PI * freq_hz)
        .unwrap()
        .into()
}

/// Non-overlapping random patches in 0..1.
fn random_layout(rng: &mut Lcg, n: usize) -> Vec<Patch> {
    let mut cuts: Vec<f64> = (0..2 * n).map(|_| rng.next()).collect();
    cuts.sort_by(f64::total_cmp);
    (0..n)
        .filter_map(|k| {
            let (a, b) = (cuts[2 * k], cuts[2 * k + 1]);
            (b - a > 0.02).then(|| Patch::paper(a, b))
        })
        .collect()
}

const FREQS: [f64; 6] = [20.0, 63.0, 80.0, 151.0, 420.0, 700.0];

/// On the real pencils: both roots of Eq. 23 are generalized eigenvectors, the
/// larger critical value is the eigen maximum, and a dense polar grid never beats it.
#[test]
fn paper_roots_are_the_eigenvectors_and_no_grid_point_beats_the_maximum() {
    for name in scenarios::names() {
        for f in FREQS {
            let p = problem(name, None, f);
            let max = EigenMaximizer::new().solve_case(&p).unwrap();
            let roots = paper_roots(&p).unwrap();
            let etas: Vec<f64> = roots.roots.iter().map(|r| r.loss_factor()).collect();
            let top = etas.iter().cloned().fold(f64::MIN, f64::max);
            assert!(
                (top - max.loss_factor).abs() <= 1e-10 * max.loss_factor,
                "{name} {f} Hz"
            );
            for r in &roots.roots {
                if let acld::direct::PaperRoot::Finite { voltage, .. } = r {
                    assert!(
                        p.gradient(&[*voltage])[0].norm() * voltage.norm().max(1.0)
                            < 1e-8 * r.loss_factor()
                    );
                }
            }
            // A global polar grid over six decades of |V| and a local Cartesian grid
            // around the maximizer at four widths.
            let vstar = max.voltages[0];
            let v0 = vstar.norm();
            let mut best = f64::MIN;
            for i in 0..300 {
                let mag = v0 * 10f64.powf(-3.0 + 6.0 * i as f64 / 299.0);
                for j in 0..300 {
                    let v = c64::from_polar(mag, 2.0 * PI * j as f64 / 300.0);
                    best = best.max(p.loss_factor(&[v]));
                }
            }
            let mut best_local = f64::MIN;
            for width in [1e-4, 1e-2, 0.3, 3.0] {
                let h = width * v0;
                for i in 0..101 {
                    for j in 0..101 {
                        let d = c64::new(h * (i as f64 / 50.0 - 1.0), h * (j as f64 / 50.0 - 1.0));
                        best_local = best_local.max(p.loss_factor(&[vstar + d]));
                    }
                }
            }
            best = best.max(best_local);
            assert!(
                best <= max.loss_factor * (1.0 + 1e-12),
                "{name} {f} Hz: grid {best} > {}",
                max.loss_factor
            );
            assert!(
                best_local >= max.loss_factor * (1.0 - 1e-6),
                "local grid too coarse to mean anything"
            );
        }
    }
}

/// Newton agrees with eigen to 1e-8 in the loss factor and 1e-6 in V on the paper's
/// scenarios and on random 2-4 patch layouts.
#[cfg(feature = "iterative")]
#[test]
fn newton_agrees_with_eigen_on_model_pencils() {
    let newton = acld::iterative::Newton::default();
    let mut rng = Lcg(11);
    let mut cases: Vec<(String, Problem)> = Vec::new();
    for name in scenarios::names() {
        for f in FREQS {
            cases.push((format!("{name} {f} Hz"), problem(name, None, f)));
        }
    }
    for n in 2..=4 {
        for (i, name) in ["paper-ss", "paper-clamped", "paper-cantilever"]
            .iter()
            .enumerate()
        {
            let layout = random_layout(&mut rng, n);
            let f = FREQS[(n + i) % FREQS.len()];
            cases.push((
                format!("{name} {} patches at {f} Hz", layout.len()),
                problem(name, Some(layout), f),
            ));
        }
    }
    for (label, p) in cases {
        let e = EigenMaximizer::new().solve_case(&p).unwrap();
        let nw = newton
            .solve_case(&p)
            .unwrap_or_else(|err| panic!("{label}: {err}"));
        assert!(
            (nw.loss_factor - e.loss_factor).abs() <= 1e-8 * e.loss_factor,
            "{label}: eta"
        );
        let dv: f64 = nw
            .voltages
            .iter()
            .zip(&e.voltages)
            .map(|(a, b)| (a - b).norm_sqr())
            .sum::<f64>()
            .sqrt();
        let vn: f64 = e.voltages.iter().map(|v| v.norm_sqr()).sum::<f64>().sqrt();
        assert!(
            dv <= 1e-6 * vn,
            "{label}: V {:?} vs {:?}",
            nw.voltages,
            e.voltages
        );
    }
}

/// Voltage limits on the real pencils: inactive limits return the unconstrained
/// maximizer unchanged; an active one-patch limit equals brute force over |V| = Vmax;
/// dual and clarabel agree; limits hold.
#[cfg(feature = "multi")]
#[test]
fn voltage_limits_on_model_pencils() {
    use acld::multi::{Clarabel, Dual};
    let dual = Dual::new(Default::default());
    for name in ["paper-ss", "paper-clamped", "paper-cantilever"] {
        for f in FREQS {
            let mut p = problem(name, None, f);
            let free = EigenMaximizer::new().solve_case(&p).unwrap();
            let vmax = free.voltages[0].norm();
            // Inactive: a limit above the free optimum.
            p.max_voltage = Some(vec![2.0 * vmax]);
            let d = dual.solve_case(&p).unwrap();
            assert!(
                (d.voltages[0] - free.voltages[0]).norm() <= 1e-9 * vmax,
                "{name} {f}: inactive"
            );
            // Active: half the free optimum; brute force on the circle |V| = Vmax.
            let lim = 0.5 * vmax;
            p.max_voltage = Some(vec![lim]);
            let d = dual.solve_case(&p).unwrap();
            let c = Clarabel::default().solve_case(&p).unwrap();
            assert!(
                d.voltages[0].norm() <= lim * (1.0 + 1e-9)
                    && c.voltages[0].norm() <= lim * (1.0 + 1e-9)
            );
            let mut best = (f64::MIN, 0.0);
            for j in 0..20000 {
                let th = 2.0 * PI * j as f64 / 20000.0;
                let e = p.loss_factor(&[c64::from_polar(lim, th)]);
                if e > best.0 {
                    best = (e, th);
                }
            }
            // Golden-section refinement of the phase.
            let (mut a, mut b) = (best.1 - 2.0 * PI / 20000.0, best.1 + 2.0 * PI / 20000.0);
            let g = |th: f64| -p.loss_factor(&[c64::from_polar(lim, th)]);
            for _ in 0..80 {
                let (m1, m2) = (b - 0.618 * (b - a), a + 0.618 * (b - a));
                if g(m1) < g(m2) {
                    b = m2
                } else {
                    a = m1
                }
            }
            let brute = -g(0.5 * (a + b)).min(-best.0);
            assert!(
                (d.loss_factor - brute).abs() <= 1e-6 * brute,
                "{name} {f}: dual {} vs brute {brute}",
                d.loss_factor
            );
            assert!(
                (c.loss_factor - d.loss_factor).abs() <= 1e-6 * d.loss_factor,
                "{name} {f}: clarabel vs dual"
            );
        }
    }
}
