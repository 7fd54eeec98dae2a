//! Behaviour of the `dual` and `clarabel` backends (`docs/model.md` section 10, Eqs. 20-23).

use super::support::*;
use crate::{Clarabel, Dual, DualSettings, SettingsError};
use acld_core::control::{SolveError, SolveStatus, VoltageSolver};
use faer::Mat;
use num_complex::Complex64 as c64;
use std::f64::consts::PI;

/// Limit factors (times `|V*_k|`) giving a mix of active and inactive limits.
const FACTORS_1: [[f64; 1]; 3] = [[0.2], [0.5], [0.9]];
const FACTORS_2: [[f64; 2]; 4] = [[0.3, 2.0], [0.5, 0.5], [2.0, 0.2], [0.8, 1.5]];
const FACTORS_3: [[f64; 3]; 4] = [
    [0.3, 3.0, 0.6],
    [0.4, 0.4, 0.4],
    [3.0, 0.2, 3.0],
    [0.7, 1.2, 2.0],
];

fn limited_cases(n: usize) -> Vec<Vec<f64>> {
    match n {
        1 => FACTORS_1.iter().map(|f| f.to_vec()).collect(),
        2 => FACTORS_2.iter().map(|f| f.to_vec()).collect(),
        _ => FACTORS_3.iter().map(|f| f.to_vec()).collect(),
    }
}

#[test]
fn unconstrained_maximizer_within_limits_is_returned_unchanged() {
    let mut worst: f64 = 0.0;
    for n in 1..=3 {
        for seed in 0..5 {
            let p = with_limits(random_problem(n, 100 + seed), &vec![1.5; n]);
            let (v_ref, eta_ref) = unconstrained_reference(&p);
            let s = Dual::default().solve_case(&p).unwrap();
            assert_eq!(s.status, SolveStatus::Solved);
            assert_eq!(s.diagnostics.iterations, 0, "mu = 0: no dual iterations");
            assert!(s.diagnostics.note.as_deref().unwrap().contains("mu = 0"));
            let vnorm = v_ref.iter().map(|v| v.norm_sqr()).sum::<f64>().sqrt();
            let dv = v_ref
                .iter()
                .zip(&s.voltages)
                .map(|(a, b)| (a - b).norm_sqr())
                .sum::<f64>()
                .sqrt()
                / vnorm;
            worst = worst.max(dv);
            assert!(dv < 1e-9, "n={n} seed={seed}: |dV|/|V| = {dv:e}");
            assert!(rel(s.loss_factor, eta_ref) < 1e-12);
            assert!(s.diagnostics.certificate_gap.unwrap().abs() < 1e-12);
        }
    }
    eprintln!("unconstrained: worst |dV|/|V| vs Cholesky reference = {worst:e}");
}

#[test]
fn no_limits_gives_the_unconstrained_maximum() {
    let p = random_problem(2, 7);
    let (v_ref, eta_ref) = unconstrained_reference(&p);
    let s = Dual::default().solve_case(&p).unwrap();
    assert!(rel(s.loss_factor, eta_ref) < 1e-12);
    for (a, b) in v_ref.iter().zip(&s.voltages) {
        assert!((a - b).norm() <= 1e-9 * a.norm().max(1.0));
    }
}

#[test]
fn one_patch_active_limit_matches_brute_force() {
    let (mut worst_eta, mut worst_v, mut worst_gap): (f64, f64, f64) = (0.0, 0.0, 0.0);
    for seed in 0..12 {
        for f in limited_cases(1) {
            let p = with_limits(random_problem(1, 200 + seed), &f);
            let vmax = p.max_voltage.as_ref().unwrap()[0];
            let s = Dual::default().solve_case(&p).unwrap();
            assert_eq!(s.status, SolveStatus::Solved);
            let (eta_bf, v_bf) = brute_force_one_patch(&p, vmax);
            let e = rel(s.loss_factor, eta_bf);
            assert!(
                e < 1e-6,
                "seed {seed}: eta {} vs brute force {eta_bf}",
                s.loss_factor
            );
            assert!(
                s.loss_factor >= eta_bf * (1.0 - 1e-12),
                "brute force beats dual"
            );
            let dv = (s.voltages[0] - v_bf).norm() / vmax;
            assert!(dv < 1e-5, "seed {seed}: V {} vs {v_bf}", s.voltages[0]);
            assert!(limit_excess(&p, &s) <= 1e-9);
            assert!(
                (s.voltages[0].norm() / vmax - 1.0).abs() < 1e-9,
                "limit active"
            );
            let gap = s.diagnostics.certificate_gap.unwrap();
            assert!(gap.abs() < 1e-6 * s.loss_factor, "gap {gap:e}");
            worst_eta = worst_eta.max(e);
            worst_v = worst_v.max(dv);
            worst_gap = worst_gap.max(gap.abs() / s.loss_factor);
        }
    }
    eprintln!(
        "one patch vs brute force: worst rel eta {worst_eta:e}, worst |dV|/Vmax {worst_v:e}, worst rel gap {worst_gap:e}"
    );
}

/// Largest eta over `count` random feasible points: each `|V_k|` on the limit
/// with probability 1/3, else uniform in the disk; phases uniform.
fn sample_max(p: &Problem, count: usize, seed: u64) -> f64 {
    let vmax = p.max_voltage.as_ref().unwrap();
    let mut rng = Rng::scrambled(seed);
    let mut best = f64::NEG_INFINITY;
    let mut v = vec![c64::new(0.0, 0.0); vmax.len()];
    for _ in 0..count {
        for (k, m) in vmax.iter().enumerate() {
            let r = if rng.uniform() < 1.0 / 3.0 {
                1.0
            } else {
                rng.uniform().sqrt()
            };
            v[k] = c64::from_polar(m * r, 2.0 * PI * rng.uniform());
        }
        best = best.max(p.loss_factor(&v));
    }
    best
}

#[test]
fn two_and_three_patches_no_sampled_point_beats_the_dual() {
    let (mut closest, mut worst_gap): (f64, f64) = (f64::INFINITY, 0.0);
    let mut actives = [0usize; 4];
    for n in 2..=3 {
        for seed in 0..3 {
            for f in limited_cases(n) {
                let p = with_limits(random_problem(n, 300 + 10 * n as u64 + seed), &f);
                let s = Dual::default().solve_case(&p).unwrap();
                assert_eq!(s.status, SolveStatus::Solved, "{:?}", s.diagnostics);
                assert!(limit_excess(&p, &s) <= 1e-9);
                let vmax = p.max_voltage.as_ref().unwrap();
                let active = s
                    .voltages
                    .iter()
                    .zip(vmax)
                    .filter(|(v, m)| v.norm() / *m > 1.0 - 1e-9)
                    .count();
                actives[active] += 1;
                let best = sample_max(&p, 100_000, seed + 17);
                assert!(
                    best <= s.loss_factor * (1.0 + 1e-12),
                    "n={n}: sample {best} beats dual {}",
                    s.loss_factor
                );
                let gap = s.diagnostics.certificate_gap.unwrap();
                assert!(gap.abs() < 1e-6 * s.loss_factor, "gap {gap:e}");
                closest = closest.min((s.loss_factor - best) / s.loss_factor);
                worst_gap = worst_gap.max(gap.abs() / s.loss_factor);
            }
        }
    }
    eprintln!(
        "2-3 patches: smallest (eta_dual - best sample)/eta_dual = {closest:e}, worst rel gap {worst_gap:e}, \
         cases by number of active limits {actives:?}"
    );
    assert!(actives[1] + actives[2] + actives[3] > 0);
}

fn compare_dual_clarabel(n: usize, seeds: u64) -> (f64, f64) {
    let (mut worst_eta, mut worst_v): (f64, f64) = (0.0, 0.0);
    for seed in 0..seeds {
        for f in limited_cases(n) {
            let p = with_limits(random_problem(n, 400 + 10 * n as u64 + seed), &f);
            let d = Dual::default().solve_case(&p).unwrap();
            let c = Clarabel::default().solve_case(&p).unwrap();
            assert!(limit_excess(&p, &c) <= 1e-9);
            let e = rel(c.loss_factor, d.loss_factor);
            assert!(
                e < 1e-6,
                "n={n}: dual {} clarabel {}",
                d.loss_factor,
                c.loss_factor
            );
            let vmax = p.max_voltage.as_ref().unwrap();
            let dv = d
                .voltages
                .iter()
                .zip(&c.voltages)
                .zip(vmax)
                .map(|((a, b), m)| (a - b).norm() / m)
                .fold(0.0, f64::max);
            // eta is flat at the optimum: clarabel's ~1e-8 accuracy in Z leaves V
            // less determined for 2-3 patches than eta; for one patch the SOC is sharp.
            let vtol = if n == 1 { 1e-6 } else { 1e-2 };
            assert!(dv < vtol, "n={n}: voltages differ by {dv:e} of Vmax");
            let gap = c.diagnostics.certificate_gap.unwrap();
            assert!(gap.abs() < 1e-6 * c.loss_factor, "clarabel gap {gap:e}");
            worst_eta = worst_eta.max(e);
            worst_v = worst_v.max(dv);
        }
    }
    (worst_eta, worst_v)
}

/// An upper bound on eta over the voltage box from the KKT conditions at `v`,
/// independent of the backends: with `z = [V, 1]`, `lambda = 2 pi eta(V)` and
/// `r = (A - lambda B) z`, stationarity `r = sum_k mu_k D_k z`
/// (`D_k = e_k e_k^T - Vmax_k^2 e_n e_n^T`, the limit `z^H D_k z <= 0`) gives
/// `mu_k = Re(r_k / z_k)` on the patches at their limit. Weak duality: for any
/// `mu >= 0`, `max eta <= lambda_max(A - sum mu_k D_k, B) / (2 pi)` (Cholesky route).
/// Returns `(bound, stationarity residual)`, the residual relative to `|A| |z|`.
fn kkt_bound(p: &Problem, v: &[c64]) -> (f64, f64) {
    let (a, b) = (&p.dissipation, &p.reference);
    let n = v.len();
    let vmax = p.max_voltage.as_ref().unwrap();
    let mut z = v.to_vec();
    z.push(c64::new(1.0, 0.0));
    let lambda = 2.0 * PI * p.loss_factor(v);
    let r: Vec<c64> = (0..=n)
        .map(|i| {
            (0..=n)
                .map(|j| (a[(i, j)] - b[(i, j)] * lambda) * z[j])
                .sum()
        })
        .collect();
    let active = |k: usize| v[k].norm() >= vmax[k] * (1.0 - 1e-9);
    let mu: Vec<f64> = (0..n)
        .map(|k| {
            if active(k) {
                (r[k] / z[k]).re.max(0.0)
            } else {
                0.0
            }
        })
        .collect();
    // The residual of (A - lambda B - sum mu_k D_k) z = 0.
    let mut res = r.clone();
    for k in 0..n {
        res[k] -= z[k] * mu[k];
        res[n] += z[n] * (mu[k] * vmax[k] * vmax[k]);
    }
    let anorm = (0..=n)
        .flat_map(|i| (0..=n).map(move |j| (i, j)))
        .map(|(i, j)| a[(i, j)].norm_sqr())
        .sum::<f64>()
        .sqrt();
    let znorm = z.iter().map(|x| x.norm_sqr()).sum::<f64>().sqrt();
    let resid = res.iter().map(|x| x.norm_sqr()).sum::<f64>().sqrt() / (anorm * znorm);
    let shifted = Mat::from_fn(n + 1, n + 1, |i, j| {
        let mut x = a[(i, j)];
        if i == j && i < n {
            x -= c64::new(mu[i], 0.0);
        }
        if i == n && j == n {
            x += c64::new((0..n).map(|k| mu[k] * vmax[k] * vmax[k]).sum::<f64>(), 0.0);
        }
        x
    });
    (top_by_cholesky(&shifted, b).0 / (2.0 * PI), resid)
}

/// The dual's answers on the cases of the clarabel comparison are optimal by the
/// independent certificate of [`kkt_bound`]: feasible, stationary, and equal to
/// the weak-duality bound at their own multipliers. (This is what says which side
/// was wrong when clarabel's PSD path came out 1.8e-5 below the dual.)
#[test]
fn dual_optimum_is_certified_by_its_kkt_multipliers() {
    let mut worst: f64 = 0.0;
    for n in 2..=3usize {
        for seed in 0..3 {
            for f in limited_cases(n) {
                let p = with_limits(random_problem(n, 400 + 10 * n as u64 + seed), &f);
                let d = Dual::default().solve_case(&p).unwrap();
                assert!(limit_excess(&p, &d) <= 1e-9);
                let (bound, resid) = kkt_bound(&p, &d.voltages);
                let gap = (bound - d.loss_factor) / d.loss_factor;
                assert!(
                    resid < 1e-9,
                    "n={n} seed={seed} {f:?}: stationarity {resid:e}"
                );
                assert!(
                    gap.abs() < 1e-9,
                    "n={n} seed={seed} {f:?}: eta {} against the KKT bound {bound}",
                    d.loss_factor
                );
                worst = worst.max(gap.abs());
            }
        }
    }
    eprintln!("dual against its KKT bound, 2-3 patches: worst rel gap {worst:e}");
}

#[test]
fn dual_and_clarabel_agree_one_patch() {
    let (e, v) = compare_dual_clarabel(1, 10);
    eprintln!("dual vs clarabel (SOC), 1 patch: worst rel eta {e:e}, worst |dV|/Vmax {v:e}");
}

#[cfg(feature = "sdp")]
#[test]
fn dual_and_clarabel_agree_two_and_three_patches() {
    for n in 2..=3 {
        let (e, v) = compare_dual_clarabel(n, 3);
        eprintln!(
            "dual vs clarabel (PSD), {n} patches: worst rel eta {e:e}, worst |dV|/Vmax {v:e}"
        );
    }
}

#[cfg(not(feature = "sdp"))]
#[test]
fn clarabel_without_sdp_rejects_two_patches() {
    let p = with_limits(random_problem(2, 1), &[0.5, 0.5]);
    match Clarabel::default().solve_case(&p) {
        Err(SolveError::Unsupported { solver, .. }) => assert_eq!(solver, "clarabel"),
        other => panic!("expected Unsupported, got {other:?}"),
    }
}

/// Diagonal pencils: eta is linear-fractional in `u_k = |w_k|^2`, so the maximum
/// over the limits is at a vertex of the box, attained for every phase. The top
/// eigenvalue of the dual is then repeated at its optimum (the nonsmooth case).
fn diagonal_problem(a: &[f64], b: &[f64], vmax: &[f64]) -> Problem {
    let n1 = a.len();
    let diagonal = |d: &[f64]| {
        Mat::from_fn(n1, n1, |i, j| {
            c64::new(if i == j { d[i] * 1e-12 } else { 0.0 }, 0.0)
        })
    };
    Problem {
        max_voltage: Some(vmax.to_vec()),
        ..Problem::pencil(diagonal(a), diagonal(b))
    }
}

fn vertex_max(a: &[f64], b: &[f64], vmax: &[f64]) -> f64 {
    let n = vmax.len();
    (0..1usize << n)
        .map(|mask| {
            let (mut num, mut den) = (a[n], b[n]);
            for k in 0..n {
                if mask >> k & 1 == 1 {
                    num += a[k] * vmax[k] * vmax[k];
                    den += b[k] * vmax[k] * vmax[k];
                }
            }
            num / den / (2.0 * PI)
        })
        .fold(f64::NEG_INFINITY, f64::max)
}

#[test]
fn repeated_top_eigenvalue_at_the_dual_optimum() {
    let cases: [(&[f64], &[f64], &[f64]); 3] = [
        (&[3e-4, 1.0], &[1e-4, 2.0], &[50.0]),
        (&[3e-4, 2e-4, 1.0], &[1e-4, 1e-4, 2.0], &[50.0, 80.0]),
        (
            &[3e-4, 1e-5, 5e-4, 1.0],
            &[1e-4, 1e-4, 1e-4, 2.0],
            &[50.0, 80.0, 30.0],
        ),
    ];
    for (a, b, vmax) in cases {
        let p = diagonal_problem(a, b, vmax);
        let exact = vertex_max(a, b, vmax);
        let s = Dual::default().solve_case(&p).unwrap();
        assert!(limit_excess(&p, &s) <= 1e-9);
        let e = rel(s.loss_factor, exact);
        let gap = s.diagnostics.certificate_gap.unwrap();
        eprintln!(
            "diagonal n={}: rel eta error {e:e}, gap {gap:e}, note {:?}",
            vmax.len(),
            s.diagnostics.note
        );
        assert!(e < 1e-8, "eta {} vs exact {exact}", s.loss_factor);
        assert!(gap.abs() < 1e-8 * exact);
        assert_eq!(s.status, SolveStatus::Solved);
        if vmax.len() == 1 || Clarabel::has_sdp() {
            let c = Clarabel::default().solve_case(&p).unwrap();
            assert!(limit_excess(&p, &c) <= 1e-9);
            let ec = rel(c.loss_factor, exact);
            eprintln!(
                "  clarabel: rel eta error {ec:e}, note {:?}",
                c.diagnostics.note
            );
            assert!(ec < 1e-6, "clarabel eta {} vs exact {exact}", c.loss_factor);
        }
    }
}

#[test]
fn zero_limit_holds_the_patch_at_zero() {
    let mut p = with_limits(random_problem(3, 9), &[0.5, 1.0, 0.5]);
    p.max_voltage.as_mut().unwrap()[1] = 0.0;
    let s = Dual::default().solve_case(&p).unwrap();
    assert_eq!(s.voltages[1], c64::new(0.0, 0.0));
    assert!(limit_excess(&p, &s) <= 1e-9);
    assert!(s.diagnostics.certificate_gap.unwrap().abs() < 1e-6 * s.loss_factor);
}

#[test]
fn singular_reference_form_is_unbounded() {
    let mut p = with_limits(random_problem(2, 3), &[0.5, 0.5]);
    let n1 = 3;
    // B = b b^H, rank one.
    let v = [c64::new(1.0, 0.5), c64::new(-0.3, 0.2), c64::new(0.7, 0.0)];
    p.reference = Mat::from_fn(n1, n1, |i, j| v[i] * v[j].conj() * 1e-12);
    assert!(matches!(
        Dual::default().solve_case(&p),
        Err(SolveError::Unbounded { .. })
    ));
}

#[test]
fn settings_builder_validates() {
    let s = DualSettings::builder()
        .tolerance(1e-10)
        .max_iterations(20)
        .gap_tolerance(1e-7)
        .build()
        .unwrap();
    assert_eq!(
        (s.tolerance(), s.max_iterations(), s.gap_tolerance()),
        (1e-10, 20, 1e-7)
    );
    assert_eq!(
        DualSettings::builder().tolerance(0.0).build(),
        Err(SettingsError::Tolerance(0.0))
    );
    assert!(matches!(
        DualSettings::builder().tolerance(f64::NAN).build(),
        Err(SettingsError::Tolerance(_))
    ));
    assert_eq!(
        DualSettings::builder().max_iterations(0).build(),
        Err(SettingsError::MaxIterations)
    );
    assert_eq!(
        DualSettings::builder().gap_tolerance(2.0).build(),
        Err(SettingsError::GapTolerance(2.0))
    );
    assert_eq!(
        DualSettings::builder().build().unwrap(),
        DualSettings::default()
    );
    assert!(DualSettings::default().one_patch_closed_form());
    let off = DualSettings::builder()
        .one_patch_closed_form(false)
        .build()
        .unwrap();
    assert!(!off.one_patch_closed_form());
}

#[test]
fn names_and_capabilities() {
    assert_eq!(Dual::default().name(), "dual");
    assert_eq!(Clarabel::default().name(), "clarabel");
    assert!(Dual::default().capabilities().voltage_limits);
    assert_eq!(Dual::default().capabilities().max_patches, None);
    let expect = if cfg!(feature = "sdp") { None } else { Some(1) };
    assert_eq!(Clarabel::default().capabilities().max_patches, expect);
}

/// The rank reduction on a rank-one `Z` whose active limit holds only to ~1e-9 (an
/// interior-point answer): `tr(B Z) = 1` and `tr(D Z) = 0` are two equations for one
/// scalar, a singular Gram system. The least-squares step keeps `Z` on its ray with
/// `tr(B Z) = 1`. A plain solve of the Gram system, where rounding leaves its second
/// pivot tiny and positive, stepped by ~1e18 and returned rank 0, which left
/// clarabel's PSD path with a voltage 1.8e-5 below the optimum. Random directions
/// and perturbations, so that both signs of that pivot occur.
#[test]
fn rank_one_factor_with_an_inexact_active_limit_keeps_its_direction() {
    let n1 = 3;
    let b = Mat::from_fn(n1, n1, |i, j| match (i, j) {
        _ if i == j => c64::new(1.0 + i as f64, 0.0),
        (0, 1) | (1, 2) => c64::new(0.3, 0.2),
        (1, 0) | (2, 1) => c64::new(0.3, -0.2),
        _ => c64::new(0.0, 0.0),
    });
    let mut d = Mat::<c64>::zeros(n1, n1);
    d[(0, 0)] = c64::new(1.0, 0.0);
    d[(2, 2)] = c64::new(-1.0, 0.0);
    let mut rng = Rng::scrambled(77);
    for case in 0..200 {
        // |x_0| = |x_2| (1 + delta): the limit of patch 0 met to delta.
        let delta = 1e-10 * (1.0 + 99.0 * rng.uniform());
        let x = [
            c64::from_polar(1.0 + delta, 2.0 * PI * rng.uniform()),
            rng.cnormal(),
            c64::new(1.0, 0.0),
        ];
        let xn = x.iter().map(|v| v.norm_sqr()).sum::<f64>().sqrt();
        let ub = Mat::from_fn(n1, 1, |i, _| x[i] / xn);
        let f = crate::dual::feasible_factor(&ub, &[2.0], &[b.clone(), d.clone()], &[1.0, 0.0])
            .unwrap();
        assert_eq!(f.ncols(), 1, "case {case}: the factor keeps rank one");
        let col: Vec<c64> = (0..n1).map(|i| f[(i, 0)]).collect();
        let trb = acld_core::pencil::hermitian_form(&b, &col);
        assert!((trb - 1.0).abs() < 1e-12, "case {case}: tr(B Z) = {trb}");
        // Parallel to x: |<x, f>| = |x| |f|.
        let dot: c64 = x.iter().zip(&col).map(|(a, c)| a.conj() * c).sum();
        let fnorm = col.iter().map(|v| v.norm_sqr()).sum::<f64>().sqrt();
        assert!(1.0 - dot.norm() / (xn * fnorm) < 1e-12, "case {case}");
    }
}
