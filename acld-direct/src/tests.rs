//! Tests of the direct solvers against independent computations. Numbers measured
//! are printed with `eprintln!` (run with `--nocapture` to see them).

use super::*;
use acld_core::control::hermitian_form;
use acld_testkit::{Problem, Rng, SolveCase};

const ONE: c64 = c64 { re: 1.0, im: 0.0 };

// ---------------------------------------------------------------------------
// Seeded randomness (acld-testkit)
// ---------------------------------------------------------------------------

fn cmat(rows: usize, cols: usize, rng: &mut Rng) -> Vec<Vec<c64>> {
    (0..rows)
        .map(|_| (0..cols).map(|_| rng.cnormal()).collect())
        .collect()
}

/// `G G^H` for an `m x k` G (PSD of rank `k`).
fn gram(g: &[Vec<c64>]) -> Vec<Vec<c64>> {
    let m = g.len();
    (0..m)
        .map(|i| {
            (0..m)
                .map(|j| g[i].iter().zip(&g[j]).map(|(x, y)| x * y.conj()).sum())
                .collect()
        })
        .collect()
}

/// `T^H P T` as a faer matrix.
fn congruence(t: &[Vec<c64>], p: &[Vec<c64>]) -> Mat<c64> {
    let (m, k) = (t.len(), t[0].len());
    Mat::from_fn(k, k, |i, j| {
        let mut s = ZERO;
        for r in 0..m {
            for q in 0..m {
                s += t[r][i].conj() * p[r][q] * t[q][j];
            }
        }
        s
    })
}

fn problem(a: Mat<c64>, b: Mat<c64>) -> Problem {
    Problem::pencil(a, b)
}

/// `A = T^H P T`, `B = T^H Q T` with complex `T` (m x (n+1)), `P` PSD of rank `rank_p`,
/// `Q` PSD of full rank.
fn random_problem(rng: &mut Rng, n: usize, m: usize, rank_p: usize) -> Problem {
    let t = cmat(m, n + 1, rng);
    let p = gram(&cmat(m, rank_p, rng));
    let q = gram(&cmat(m, m, rng));
    problem(congruence(&t, &p), congruence(&t, &q))
}

fn scaled(p: &Problem, sa: f64, sb: f64) -> Problem {
    let m = p.dissipation.nrows();
    problem(
        Mat::from_fn(m, m, |i, j| p.dissipation[(i, j)] * sa),
        Mat::from_fn(m, m, |i, j| p.reference[(i, j)] * sb),
    )
}

fn matvec(m: &Mat<c64>, z: &[c64]) -> Vec<c64> {
    (0..m.nrows())
        .map(|i| (0..m.ncols()).map(|j| m[(i, j)] * z[j]).sum())
        .collect()
}

fn norm(z: &[c64]) -> f64 {
    z.iter().map(|x| x.norm_sqr()).sum::<f64>().sqrt()
}

fn frob(m: &Mat<c64>) -> f64 {
    let mut s = 0.0;
    for i in 0..m.nrows() {
        for j in 0..m.ncols() {
            s += m[(i, j)].norm_sqr();
        }
    }
    s.sqrt()
}

/// `||A z - lambda B z|| / (||A|| ||z||)` with `lambda` the Rayleigh quotient, computed here.
fn eig_residual(p: &Problem, z: &[c64]) -> f64 {
    let lambda = hermitian_form(&p.dissipation, z) / hermitian_form(&p.reference, z);
    let (az, bz) = (matvec(&p.dissipation, z), matvec(&p.reference, z));
    let r: Vec<c64> = az.iter().zip(&bz).map(|(x, y)| x - y * lambda).collect();
    norm(&r) / (frob(&p.dissipation) * norm(z))
}

/// Independent 2x2 generalized eigenvalues (descending) of a Hermitian pencil from
/// `det(A - lambda B) = 0` with the textbook quadratic formula.
fn naive_eigs2(p: &Problem) -> [f64; 2] {
    let (a, b) = (&p.dissipation, &p.reference);
    let pa = b[(0, 0)].re * b[(1, 1)].re - b[(0, 1)].norm_sqr();
    let qa = a[(0, 0)].re * b[(1, 1)].re + a[(1, 1)].re * b[(0, 0)].re
        - 2.0 * (a[(0, 1)] * b[(0, 1)].conj()).re;
    let ra = a[(0, 0)].re * a[(1, 1)].re - a[(0, 1)].norm_sqr();
    let d = (qa * qa - 4.0 * pa * ra).max(0.0).sqrt();
    [(qa + d) / (2.0 * pa), (qa - d) / (2.0 * pa)]
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / a.abs().max(b.abs())
}

fn crel(a: &[c64], b: &[c64]) -> f64 {
    let d: Vec<c64> = a.iter().zip(b).map(|(x, y)| x - y).collect();
    norm(&d) / norm(a).max(norm(b))
}

fn eta_real(p: &Problem, x: &[f64]) -> f64 {
    let n = x.len() / 2;
    let v: Vec<c64> = (0..n).map(|i| c64::new(x[2 * i], x[2 * i + 1])).collect();
    p.loss_factor(&v)
}

fn finite_solution(s: &ControlSolution) -> bool {
    s.loss_factor.is_finite()
        && s.diagnostics.residual.is_finite()
        && s.voltages
            .iter()
            .all(|v| v.re.is_finite() && v.im.is_finite())
}

// ---------------------------------------------------------------------------
// One patch
// ---------------------------------------------------------------------------

#[test]
fn one_patch_roots_are_the_generalized_eigenvectors() {
    let mut rng = Rng::new(1);
    let (mut worst_res, mut worst_eig, mut n_min) = (0.0f64, 0.0f64, 0);
    let trials = 500;
    for trial in 0..trials {
        let rank_p = 1 + trial % 3;
        let p = random_problem(&mut rng, 1, 8, rank_p);
        let roots = paper_roots(&p).unwrap();
        let naive = naive_eigs2(&p);
        let mut etas = Vec::new();
        for r in &roots.roots {
            let PaperRoot::Finite {
                voltage,
                loss_factor,
            } = *r
            else {
                panic!("generic pencil gave a root at infinity");
            };
            // The root satisfies Eq. 23 itself ...
            let [c2, c1, c0] = roots.coefficients;
            let poly = c2 * voltage * voltage + c1 * voltage + c0;
            let size = (c2 * voltage * voltage).norm() + (c1 * voltage).norm() + c0.norm();
            assert!(
                poly.norm() <= 1e-12 * size,
                "Eq. 23 residual {}",
                poly.norm() / size
            );
            // ... and is a generalized eigenvector.
            let z = [voltage, ONE];
            let res = eig_residual(&p, &z);
            worst_res = worst_res.max(res);
            assert!(res <= 1e-10, "eigen residual {res}");
            let scale = naive[0] / (2.0 * PI);
            assert!((loss_factor - p.loss_factor(&[voltage])).abs() <= 1e-14 * scale);
            etas.push(loss_factor);
        }
        etas.sort_by(|a, b| b.partial_cmp(a).unwrap());
        for k in 0..2 {
            // relative to the spectral radius (the smaller value is 0 for rank-1 A)
            let e = (etas[k] - naive[k] / (2.0 * PI)).abs() / etas[0].abs();
            worst_eig = worst_eig.max(e);
            assert!(e <= 1e-10, "critical value {k}: {e}");
        }
        // The note's max/min verdict is right.
        let sol = PaperRule.solve_case(&p).unwrap();
        let is_max = rel(sol.loss_factor, etas[0]) <= 1e-12;
        assert_eq!(is_max, roots.applied_is_maximum());
        let note = sol.diagnostics.note.unwrap();
        assert!(
            note.contains(if is_max { "maximum" } else { "minimum" }),
            "{note}"
        );
        assert!(sol.diagnostics.residual <= 1e-10);
        if !is_max {
            n_min += 1;
        }
        // The applied root is the smaller magnitude.
        assert!(roots.applied_root().magnitude() <= roots.other_root().magnitude());
    }
    eprintln!(
        "one patch, {trials} pencils: max eigen residual of Eq. 23 roots {worst_res:.2e}, \
         max rel. error of critical loss factors vs det(A - lambda B) = 0: {worst_eig:.2e}; \
         paper's root was the minimum in {n_min}/{trials}"
    );
}

#[test]
fn one_patch_closed_form_agrees_with_general_path() {
    let mut rng = Rng::new(2);
    let (mut dv, mut de) = (0.0f64, 0.0f64);
    for trial in 0..500 {
        let p = random_problem(&mut rng, 1, 8, 1 + trial % 3);
        let s1 = EigenMaximizer::new().solve_case(&p).unwrap();
        let s2 = EigenMaximizer::general().solve_case(&p).unwrap();
        dv = dv.max(crel(&s1.voltages, &s2.voltages));
        de = de.max(rel(s1.loss_factor, s2.loss_factor));
        // and the paper's roots contain the maximizer
        let roots = paper_roots(&p).unwrap();
        let best = roots
            .roots
            .iter()
            .map(|r| match *r {
                PaperRoot::Finite { voltage, .. } => (voltage - s1.voltages[0]).norm(),
                PaperRoot::AtInfinity { .. } => f64::INFINITY,
            })
            .fold(f64::INFINITY, f64::min);
        assert!(best <= 1e-10 * s1.voltages[0].norm());
    }
    eprintln!(
        "closed form vs general path (500 pencils): max rel dV {dv:.2e}, max rel d eta {de:.2e}"
    );
    assert!(dv <= 1e-12 && de <= 1e-12);
}

#[test]
fn one_patch_grid_never_beats_eigen_maximum() {
    let mut rng = Rng::new(3);
    let mut worst_excess = f64::NEG_INFINITY;
    let mut worst_gap = 0.0f64;
    for trial in 0..4 {
        let p = random_problem(&mut rng, 1, 8, 1 + trial % 3);
        let sol = EigenMaximizer::new().solve_case(&p).unwrap();
        let (v0, eta0) = (sol.voltages[0], sol.loss_factor);
        let r0 = v0.norm();
        // 400 x 400 polar grid around the origin, |V| over 1e-3..1e3 |V*| ...
        let mut grid_max = f64::NEG_INFINITY;
        for i in 0..400 {
            let r = r0 * 10f64.powf(-3.0 + 6.0 * i as f64 / 399.0);
            for k in 0..400 {
                let th = 2.0 * PI * k as f64 / 400.0;
                let e = p.loss_factor(&[c64::from_polar(r, th)]);
                grid_max = grid_max.max(e);
            }
        }
        // ... and a 400 x 400 Cartesian grid centred on V*, half-widths 1e-4..1e1 |V*|.
        for &hw in &[1e-4, 1e-2, 1.0, 10.0] {
            for i in 0..400 {
                for k in 0..400 {
                    let dx = hw * r0 * (2.0 * i as f64 / 399.0 - 1.0);
                    let dy = hw * r0 * (2.0 * k as f64 / 399.0 - 1.0);
                    let e = p.loss_factor(&[v0 + c64::new(dx, dy)]);
                    grid_max = grid_max.max(e);
                }
            }
        }
        worst_excess = worst_excess.max((grid_max - eta0) / eta0);
        worst_gap = worst_gap.max((eta0 - grid_max) / eta0);
        assert!(
            grid_max <= eta0 * (1.0 + 1e-12),
            "grid beat eigen: {grid_max} > {eta0}"
        );
    }
    eprintln!(
        "one-patch grids (4 pencils, 8 x 400^2 points each): max (grid - eta*)/eta* = {worst_excess:.2e}; \
         the grid gets within {worst_gap:.2e} of eta*"
    );
    assert!(
        worst_gap <= 1e-6,
        "grid too coarse to be a meaningful check"
    );
}

// ---------------------------------------------------------------------------
// Several patches
// ---------------------------------------------------------------------------

#[test]
fn multi_patch_maximizer_is_stationary_and_global() {
    let mut rng = Rng::new(4);
    for n in 2..=4 {
        let (mut worst_grad, mut worst_excess, mut worst_res) = (0.0f64, f64::NEG_INFINITY, 0.0f64);
        for trial in 0..3 {
            let p = random_problem(&mut rng, n, 8 + n, 1 + (trial + n) % 4);
            let sol = EigenMaximizer::new().solve_case(&p).unwrap();
            let (v0, eta0) = (sol.voltages.clone(), sol.loss_factor);
            // gradient (Eq. 22), made dimensionless: |d eta / dV*| |z| / eta
            let g = p.gradient(&v0);
            let gr = norm(&g) * norm(&p.z_of(&v0)) / eta0;
            worst_grad = worst_grad.max(gr);
            assert!(gr <= 1e-10, "gradient {gr}");
            let res = eig_residual(&p, &p.z_of(&v0));
            worst_res = worst_res.max(res);
            assert!(res <= 1e-10);
            assert!(sol.diagnostics.residual <= 1e-12);
            // 10^5 random voltages: half near V* (log-uniform radii), half free.
            let r0 = norm(&v0);
            let mut best = f64::NEG_INFINITY;
            for k in 0..100_000 {
                let v: Vec<c64> = if k % 2 == 0 {
                    let r = r0 * 10f64.powf(-6.0 + 7.0 * rng.uniform_open());
                    v0.iter().map(|x| x + rng.cnormal() * r).collect()
                } else {
                    let r = r0 * 10f64.powf(-3.0 + 6.0 * rng.uniform_open());
                    (0..n).map(|_| rng.cnormal() * r).collect()
                };
                best = best.max(p.loss_factor(&v));
            }
            worst_excess = worst_excess.max((best - eta0) / eta0);
            assert!(
                best <= eta0 * (1.0 + 1e-12),
                "sample beat eigen: {best} > {eta0}"
            );
            // The top critical point is the maximizer, and the list is sorted.
            let cps = critical_points(&p).unwrap();
            assert_eq!(cps.len(), n + 1);
            assert!(cps.windows(2).all(|w| w[0].loss_factor >= w[1].loss_factor));
            assert!(rel(cps[0].loss_factor, eta0) <= 1e-12);
            assert!(crel(cps[0].voltages.as_ref().unwrap(), &v0) <= 1e-12);
            for cp in &cps {
                assert!(eig_residual(&p, &cp.eigenvector) <= 1e-10);
                assert!(rel(hermitian_form(&p.reference, &cp.eigenvector), 1.0) <= 1e-10);
            }
        }
        eprintln!(
            "n = {n}: max |grad| |z| / eta at maximizer {worst_grad:.2e}, eigen residual {worst_res:.2e}, \
             best of 1e5 samples (eta - eta*)/eta* = {worst_excess:.2e}"
        );
    }
}

// ---------------------------------------------------------------------------
// Second variation
// ---------------------------------------------------------------------------

/// Central finite differences of eta in (Re V, Im V): returns the brief's
/// `K_ij = 1/4 [(f_xixj + f_yiyj) + i (f_xiyj - f_yixj)]` (= d^2 f / dV_i dV_j*).
fn fd_hessian(p: &Problem, v: &[c64], h: f64) -> Vec<Vec<c64>> {
    let n = v.len();
    let x0: Vec<f64> = v.iter().flat_map(|z| [z.re, z.im]).collect();
    let f = |x: &[f64]| eta_real(p, x);
    let d2 = |a: usize, b: usize| {
        let mut x = x0.clone();
        let mut at = |sa: f64, sb: f64| {
            x.copy_from_slice(&x0);
            x[a] += sa * h;
            x[b] += sb * h;
            f(&x)
        };
        if a == b {
            (at(2.0, 0.0) / 4.0 - at(0.0, 0.0) * 0.5 + at(-2.0, 0.0) / 4.0) / (h * h)
        } else {
            (at(1.0, 1.0) - at(1.0, -1.0) - at(-1.0, 1.0) + at(-1.0, -1.0)) / (4.0 * h * h)
        }
    };
    (0..n)
        .map(|i| {
            (0..n)
                .map(|j| {
                    let (xi, yi, xj, yj) = (2 * i, 2 * i + 1, 2 * j, 2 * j + 1);
                    c64::new(d2(xi, xj) + d2(yi, yj), d2(xi, yj) - d2(yi, xj)) * 0.25
                })
                .collect()
        })
        .collect()
}

fn hdiff(h1: &[Vec<c64>], h2: &[Vec<c64>]) -> f64 {
    let (mut d, mut s) = (0.0, 0.0);
    for (r1, r2) in h1.iter().zip(h2) {
        for (a, b) in r1.iter().zip(r2) {
            d += (a - b).norm_sqr();
            s += a.norm_sqr().max(b.norm_sqr());
        }
    }
    (d / s).sqrt()
}

fn transpose(h: &[Vec<c64>]) -> Vec<Vec<c64>> {
    let n = h.len();
    (0..n).map(|i| (0..n).map(|j| h[j][i]).collect()).collect()
}

#[test]
fn second_variation_matches_finite_differences() {
    let mut rng = Rng::new(5);
    for n in 1..=3 {
        let (mut worst_t, mut worst_k) = (0.0f64, 0.0f64);
        for trial in 0..3 {
            let p = random_problem(&mut rng, n, 8, 1 + trial % 3);
            let sol = EigenMaximizer::new().solve_case(&p).unwrap();
            let vstar = sol.voltages.clone();
            let generic: Vec<c64> = vstar.iter().map(|x| x + rng.cnormal() * x.norm()).collect();
            for v in [&vstar, &generic] {
                let h = 1e-4 * norm(v).max(1e-3);
                let k = fd_hessian(&p, v, h);
                let core = p.second_variation(v);
                // core's matrix is Hermitian
                assert!(
                    hdiff(
                        &core,
                        &transpose(&core)
                            .iter()
                            .map(|r| r.iter().map(|x| x.conj()).collect())
                            .collect::<Vec<_>>()
                    ) <= 1e-12
                );
                // core's H_ij equals d^2 eta / dV_i* dV_j = K^T (= conj K), not K itself (see report).
                let dt = hdiff(&core, &transpose(&k));
                worst_t = worst_t.max(dt);
                assert!(dt <= 1e-5, "n = {n}: core vs FD^T {dt}");
                if n > 1 {
                    worst_k = worst_k.max(hdiff(&core, &k));
                }
            }
            // negative definite at the maximizer
            assert!(second_variation_top(&p, &vstar) < 0.0);
        }
        eprintln!(
            "n = {n}: rel. Frobenius diff core second_variation vs FD (d^2/dV_i* dV_j): {worst_t:.2e}; \
             vs the literal d^2/dV_i dV_j*: {worst_k:.2e}"
        );
    }
}

#[test]
fn second_variation_sign_at_one_patch_critical_points() {
    let mut rng = Rng::new(6);
    for trial in 0..200 {
        let p = random_problem(&mut rng, 1, 8, 1 + trial % 3);
        let cps = critical_points(&p).unwrap();
        let vmax = cps[0].voltages.clone().unwrap();
        let vmin = cps[1].voltages.clone().unwrap();
        let (hmax, hmin) = (
            second_variation_top(&p, &vmax),
            second_variation_top(&p, &vmin),
        );
        // FD of (f_xx + f_yy)/4 agrees in sign and value
        let fd = fd_hessian(&p, &vmax, 1e-4 * vmax[0].norm())[0][0].re;
        assert!(hmax < 0.0 && hmin > 0.0, "trial {trial}: {hmax} {hmin}");
        assert!(rel(fd, hmax) <= 1e-4, "{fd} {hmax}");
    }
}

// ---------------------------------------------------------------------------
// Degenerate pencils
// ---------------------------------------------------------------------------

fn assert_unbounded(r: Result<impl std::fmt::Debug, SolveError>) {
    match r {
        Err(SolveError::Unbounded { min_eig }) => assert!(min_eig.is_finite() && min_eig >= 0.0),
        other => panic!("expected Unbounded, got {other:?}"),
    }
}

#[test]
fn singular_b_is_unbounded() {
    let mut rng = Rng::new(7);
    for n in 1..=3 {
        // exactly singular: Q of rank n (< n + 1), and numerically singular: + 1e-14 rank-full part
        let t = cmat(8, n + 1, &mut rng);
        let p = gram(&cmat(8, 3, &mut rng));
        let q = gram(&cmat(8, n, &mut rng));
        let a = congruence(&t, &p);
        let b = congruence(&t, &q);
        let tiny = gram(&cmat(8, 8, &mut rng));
        let bt = congruence(&t, &tiny);
        let m = n + 1;
        for eps in [0.0, 1e-15] {
            let bb = Mat::from_fn(m, m, |i, j| b[(i, j)] + bt[(i, j)] * eps);
            let pr = problem(a.clone(), bb);
            assert_unbounded(EigenMaximizer::new().solve_case(&pr));
            assert_unbounded(EigenMaximizer::general().solve_case(&pr));
            assert_unbounded(critical_points(&pr));
            if n == 1 {
                assert_unbounded(PaperRule.solve_case(&pr));
                assert_unbounded(paper_roots(&pr));
            }
        }
        // a zero diagonal entry of B
        let mut bz = b.clone();
        for i in 0..m {
            bz[(0, i)] = ZERO;
            bz[(i, 0)] = ZERO;
        }
        assert_unbounded(EigenMaximizer::new().solve_case(&problem(a.clone(), bz)));
    }
}

/// A pencil whose top generalized eigenvector is `[x, 0]` (z_n = 0), eigenvalues `lams`.
fn at_infinity_problem(rng: &mut Rng, n: usize, lams: &[f64]) -> Problem {
    let m = n + 1;
    let t = cmat(8, m, rng);
    let b = congruence(&t, &gram(&cmat(8, 8, rng)));
    // B-orthonormal basis, first vector with last entry 0.
    let mut basis: Vec<Vec<c64>> = Vec::new();
    for k in 0..m {
        let mut v: Vec<c64> = (0..m).map(|_| rng.cnormal()).collect();
        if k == 0 {
            v[m - 1] = ZERO;
        }
        for u in &basis {
            let c: c64 = (0..m).map(|i| u[i].conj() * matvec(&b, &v)[i]).sum();
            for i in 0..m {
                v[i] -= u[i] * c;
            }
        }
        let nb = hermitian_form(&b, &v).sqrt();
        basis.push(v.iter().map(|x| x / nb).collect());
    }
    // A = B Y diag(lams) Y^H B
    let by: Vec<Vec<c64>> = basis.iter().map(|y| matvec(&b, y)).collect();
    let a = Mat::from_fn(m, m, |i, j| {
        (0..m).map(|k| by[k][i] * by[k][j].conj() * lams[k]).sum()
    });
    problem(a, b)
}

#[test]
fn direction_at_infinity_is_reported() {
    let mut rng = Rng::new(8);
    for n in 1..=3 {
        let lams: Vec<f64> = (0..=n).map(|k| 5.0 / (1.0 + k as f64)).collect();
        let p = at_infinity_problem(&mut rng, n, &lams);
        for solver in [EigenMaximizer::new(), EigenMaximizer::general()] {
            match solver.solve_case(&p) {
                Err(SolveError::AtInfinity {
                    sup_loss_factor,
                    z_n,
                }) => {
                    assert!(rel(sup_loss_factor, 5.0 / (2.0 * PI)) <= 1e-12);
                    assert!(z_n < 1e-12);
                }
                other => panic!("expected AtInfinity, got {other:?}"),
            }
        }
        let cps = critical_points(&p).unwrap();
        assert!(cps[0].voltages.is_none());
        assert!(cps[1..].iter().all(|c| c.voltages.is_some()));
        for (c, l) in cps.iter().zip(&lams) {
            assert!(rel(c.eigenvalue, *l) <= 1e-12);
            assert!(c.loss_factor.is_finite());
        }
        if n == 1 {
            // Eq. 23's leading coefficient vanishes: one finite root (the minimum), one at infinity.
            let roots = paper_roots(&p).unwrap();
            let lead = roots.coefficients[0].norm();
            eprintln!(
                "at-infinity pencil: |c2| = {lead:.2e} (|c1| = {:.2e})",
                roots.coefficients[1].norm()
            );
            assert!(matches!(roots.other_root(), PaperRoot::AtInfinity { .. }));
            let PaperRoot::Finite {
                voltage,
                loss_factor,
            } = *roots.applied_root()
            else {
                panic!()
            };
            assert!(rel(loss_factor, lams[1] / (2.0 * PI)) <= 1e-12);
            assert!(eig_residual(&p, &[voltage, ONE]) <= 1e-12);
            assert!(rel(roots.other_root().loss_factor(), 5.0 / (2.0 * PI)) <= 1e-12);
            assert!(!roots.applied_is_maximum());
            let sol = PaperRule.solve_case(&p).unwrap();
            assert!(finite_solution(&sol));
            assert!(sol.diagnostics.note.unwrap().contains("minimum"));
        }
    }
}

#[test]
fn repeated_top_eigenvalue_is_not_unique() {
    let mut rng = Rng::new(9);
    // A proportional to B (every V critical), n = 1..3
    for n in 1..=3 {
        let p0 = random_problem(&mut rng, n, 8, 3);
        let p = problem(
            Mat::from_fn(n + 1, n + 1, |i, j| p0.reference[(i, j)] * 0.3),
            p0.reference.clone(),
        );
        for solver in [EigenMaximizer::new(), EigenMaximizer::general()] {
            match solver.solve_case(&p) {
                Err(SolveError::NotUnique { loss_factor }) => {
                    assert!(rel(loss_factor, 0.3 / (2.0 * PI)) <= 1e-12)
                }
                other => panic!("expected NotUnique, got {other:?}"),
            }
        }
        if n == 1 {
            assert!(matches!(paper_roots(&p), Err(SolveError::NotUnique { .. })));
        }
    }
    // repeated top, distinct rest (n = 2): lams = 4, 4, 1 with finite top vectors
    let p = at_infinity_problem(&mut rng, 2, &[4.0, 4.0, 1.0]);
    assert!(matches!(
        EigenMaximizer::new().solve_case(&p),
        Err(SolveError::NotUnique { .. })
    ));
    // zero A: every loss factor is 0
    let z = problem(Mat::zeros(3, 3), p.reference.clone());
    assert!(matches!(
        EigenMaximizer::new().solve_case(&z),
        Err(SolveError::NotUnique { loss_factor }) if loss_factor == 0.0
    ));
}

#[test]
fn malformed_and_non_finite_pencils_are_errors() {
    let p = problem(Mat::zeros(2, 2), Mat::zeros(3, 3));
    assert!(matches!(
        EigenMaximizer::new().solve_case(&p),
        Err(SolveError::InvalidProblem { .. })
    ));
    let mut rng = Rng::new(10);
    let mut p = random_problem(&mut rng, 1, 8, 2);
    p.dissipation[(0, 1)] = c64::new(f64::NAN, 0.0);
    assert!(matches!(
        PaperRule.solve_case(&p),
        Err(SolveError::InvalidProblem { .. })
    ));
    assert!(matches!(
        critical_points(&p),
        Err(SolveError::InvalidProblem { .. })
    ));
    let p2 = random_problem(&mut rng, 2, 8, 2);
    assert!(matches!(
        PaperRule.solve_case(&p2),
        Err(SolveError::Unsupported { .. })
    ));
    assert!(matches!(
        paper_roots(&p2),
        Err(SolveError::Unsupported { .. })
    ));
    // limits are refused by both
    let mut p3 = random_problem(&mut rng, 1, 8, 2);
    p3.max_voltage = Some(vec![1.0]);
    assert!(matches!(
        PaperRule.solve_case(&p3),
        Err(SolveError::Unsupported { .. })
    ));
    assert!(matches!(
        EigenMaximizer::new().solve_case(&p3),
        Err(SolveError::Unsupported { .. })
    ));
}

// ---------------------------------------------------------------------------
// Scale invariance
// ---------------------------------------------------------------------------

#[test]
fn scale_invariance() {
    let mut rng = Rng::new(11);
    let (mut dv, mut de) = (0.0f64, 0.0f64);
    for n in 1..=4 {
        for trial in 0..20 {
            let p = random_problem(&mut rng, n, 8, 1 + trial % 3);
            let base = EigenMaximizer::new().solve_case(&p).unwrap();
            let base_paper = (n == 1).then(|| PaperRule.solve_case(&p).unwrap());
            for (sa, sb) in [
                (1e-15, 1e-15),
                (1e5, 1e5),
                (1e-15, 1e5),
                (1e5, 1e-15),
                (1e-12, 1.0),
            ] {
                let q = scaled(&p, sa, sb);
                let ratio = sa / sb;
                let s = EigenMaximizer::new().solve_case(&q).unwrap();
                let g = EigenMaximizer::general().solve_case(&q).unwrap();
                for x in [&s, &g] {
                    dv = dv.max(crel(&x.voltages, &base.voltages));
                    de = de.max(rel(x.loss_factor, base.loss_factor * ratio));
                }
                let cps = critical_points(&q).unwrap();
                de = de.max(rel(cps[0].loss_factor, base.loss_factor * ratio));
                if let Some(bp) = &base_paper {
                    let sp = PaperRule.solve_case(&q).unwrap();
                    dv = dv.max(crel(&sp.voltages, &bp.voltages));
                    // relative to the maximum (the paper's root may be the minimum, 0 for rank-1 A)
                    let scale = base.loss_factor * ratio;
                    de = de.max((sp.loss_factor - bp.loss_factor * ratio).abs() / scale);
                }
            }
            // change of voltage unit: V -> V / u, i.e. A -> D A D, D = diag(u, .., u, 1)
            let u = 1e-6;
            let d = |i: usize| if i < n { u } else { 1.0 };
            let m = n + 1;
            let q = problem(
                Mat::from_fn(m, m, |i, j| p.dissipation[(i, j)] * d(i) * d(j)),
                Mat::from_fn(m, m, |i, j| p.reference[(i, j)] * d(i) * d(j)),
            );
            let s = EigenMaximizer::new().solve_case(&q).unwrap();
            let back: Vec<c64> = s.voltages.iter().map(|x| x * u).collect();
            dv = dv.max(crel(&back, &base.voltages));
            de = de.max(rel(s.loss_factor, base.loss_factor));
        }
    }
    eprintln!("scale invariance (A, B scaled by 1e-15..1e5, voltage unit 1e-6): max rel dV {dv:.2e}, max rel d eta {de:.2e}");
    assert!(dv <= 1e-12 && de <= 1e-12);
}
