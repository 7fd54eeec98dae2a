//! Every backend on the model's own pencils: the paper's scenarios and random
//! layouts of 2 to 4 patches. The exact eigen maximizer is the reference; it is
//! itself checked against a dense grid and Eq. 23.

use acld::core::{c64, scenarios, Layout, Model, Patch};
use acld::direct::{paper_roots, EigenMaximizer};
use acld_testkit::{Problem, Rng, SolveCase};
use std::f64::consts::PI;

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
fn random_layout(rng: &mut Rng, n: usize) -> Vec<Patch> {
    let mut cuts: Vec<f64> = (0..2 * n).map(|_| rng.uniform()).collect();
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
    let mut rng = Rng::new(11);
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

/// The verdict of one backend: the loss factor, or the kind of error.
#[derive(Debug)]
enum Verdict {
    Ok(f64),
    Unbounded,
    AtInfinity,
    NotUnique,
    Other(#[allow(dead_code)] String),
}

fn verdict(r: Result<acld::core::ControlSolution, acld::core::SolveError>) -> Verdict {
    use acld::core::SolveError as E;
    match r {
        Ok(s) => Verdict::Ok(s.loss_factor),
        Err(E::Unbounded { .. }) => Verdict::Unbounded,
        Err(E::AtInfinity { .. }) => Verdict::AtInfinity,
        Err(E::NotUnique { .. }) => Verdict::NotUnique,
        Err(e) => Verdict::Other(e.to_string()),
    }
}

/// A random one-to-four-patch pencil `A = T^H P T`, `B = T^H Q T` whose `B` has the
/// condition `10^decades` (a rank-deficient `Q` plus `10^-decades` of a full one),
/// in SI-like magnitudes.
fn random_pencil(rng: &mut Rng, n: usize, decades: f64) -> Problem {
    use acld::core::ControlProblem;
    let m = n + 1;
    let rows = m + 3;
    let mat = |rng: &mut Rng, r: usize, c: usize| -> Vec<Vec<c64>> {
        (0..r)
            .map(|_| (0..c).map(|_| rng.cnormal()).collect())
            .collect()
    };
    let t = mat(rng, rows, m);
    let p = mat(rng, rows, rows);
    let q_low = mat(rng, n, rows);
    let q_full = mat(rng, rows, rows);
    let eps = 10f64.powf(-decades);
    // (X^H Y)_{ij} over the rows of X, Y.
    let gram = |x: &[Vec<c64>], w: f64| -> Vec<Vec<c64>> {
        let k = x[0].len();
        (0..k)
            .map(|i| {
                (0..k)
                    .map(|j| x.iter().map(|r| r[i].conj() * r[j]).sum::<c64>() * w)
                    .collect()
            })
            .collect()
    };
    let (pp, ql, qf) = (gram(&p, 1.0), gram(&q_low, 1.0), gram(&q_full, eps));
    let form = |mid: &dyn Fn(usize, usize) -> c64| {
        faer::Mat::from_fn(m, m, |i, j| {
            let mut s = c64::new(0.0, 0.0);
            for a in 0..rows {
                for b in 0..rows {
                    s += t[a][i].conj() * mid(a, b) * t[b][j];
                }
            }
            s * 1e-12
        })
    };
    let mut problem: Problem = ControlProblem {
        omega: 1.0,
        dissipation: form(&|a, b| pp[a][b]),
        reference: form(&|a, b| ql[a][b] + qf[a][b]),
    }
    .into();
    problem.max_voltage = None;
    problem
}

/// `eigen`, `newton` and an unlimited `dual` give the same verdict on every pencil
/// (one pencil module, one set of tolerances): the same loss factor, or the same
/// kind of error. Random pencils with `B` from well conditioned to singular
/// (condition 1e0 to 1e18), and the model's own pencils (the paper's scenarios and
/// 1-4 patch layouts, resonant and not; one flexural mode makes `B` rank one).
#[cfg(all(feature = "iterative", feature = "multi"))]
#[test]
fn eigen_newton_and_unlimited_dual_agree_on_the_verdict() {
    use acld::iterative::Newton;
    use acld::multi::Dual;
    let (eigen, newton, dual) = (EigenMaximizer::new(), Newton::default(), Dual::default());
    // (label, pencil, relative tolerance on the loss factor: the accuracy the
    // whitening allows, about eps times the condition of B).
    let mut cases: Vec<(String, Problem, f64)> = Vec::new();
    let mut rng = Rng::new(2024);
    for k in 0..120 {
        let n = 1 + k % 4;
        let decades = (k / 4) as f64 * 0.6;
        let tol = 1e-8f64.max(100.0 * f64::EPSILON * 10f64.powf(decades));
        cases.push((
            format!("random n {n} cond 1e{decades:.1}"),
            random_pencil(&mut rng, n, decades),
            tol,
        ));
    }
    for name in ["paper-ss", "paper-clamped", "paper-cantilever"] {
        for f in [20.0, 63.0, 80.0, 410.0, 1000.0] {
            cases.push((format!("{name} {f} Hz"), problem(name, None, f), 1e-8));
        }
        let mut s = scenarios::builtin(name).unwrap();
        s.modes.flexural = 1;
        let one = Model::new(&Layout::new(s).unwrap()).unwrap();
        cases.push((
            format!("{name} one mode"),
            one.control_problem(2.0 * PI * 80.0).unwrap().into(),
            1e-8,
        ));
    }
    let mut lcg = Rng::new(5);
    for count in 2..=4 {
        for f in [37.0, 150.0, 700.0] {
            let patches = random_layout(&mut lcg, count);
            cases.push((
                format!("{count} patches {f} Hz"),
                problem("paper-ss", Some(patches), f),
                1e-8,
            ));
        }
    }
    let mut kinds = std::collections::BTreeMap::new();
    for (label, p, tol) in &cases {
        let v = [
            verdict(eigen.solve_case(p)),
            verdict(newton.solve_case(p)),
            verdict(dual.solve_case(p)),
        ];
        *kinds
            .entry(format!("{:?}", std::mem::discriminant(&v[0])))
            .or_insert(0) += 1;
        match &v {
            [Verdict::Ok(e), Verdict::Ok(nw), Verdict::Ok(d)] => {
                assert!(
                    (nw / e - 1.0).abs() <= *tol,
                    "{label}: newton {nw} vs eigen {e}"
                );
                assert!(
                    (d / e - 1.0).abs() <= 1e-12,
                    "{label}: dual {d} vs eigen {e}"
                );
            }
            [Verdict::Unbounded, Verdict::Unbounded, Verdict::Unbounded]
            | [Verdict::AtInfinity, Verdict::AtInfinity, Verdict::AtInfinity]
            | [Verdict::NotUnique, Verdict::NotUnique, Verdict::NotUnique] => {}
            other => panic!("{label}: verdicts differ: {other:?}"),
        }
    }
    eprintln!("verdicts of eigen: {kinds:?}");
    // Both verdicts occur: the singular cases are exercised.
    assert!(kinds.len() >= 2, "{kinds:?}");
}
