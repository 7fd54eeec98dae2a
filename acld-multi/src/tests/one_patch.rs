//! The one-patch closed form of the `dual` backend (module `one`) against the
//! general path (projected Newton, `one_patch_closed_form(false)`) and brute force
//! over `|V| = Vmax`: random 2x2 Hermitian pencils, the paper's scenarios, and the
//! edge cases (limit at the unconstrained optimum, 0, tiny, huge, degenerate pencils).

use super::support::*;
use crate::one::{circle_max, geig2, M2};
use crate::{Clarabel, Dual, DualSettings};
use acld_core::control::{ControlSolution, SolveError, SolveStatus};
use acld_core::{Layout, Model};
use faer::Mat;
use num_complex::Complex64 as c64;
use std::f64::consts::PI;

fn general() -> Dual {
    Dual::new(
        DualSettings::builder()
            .one_patch_closed_form(false)
            .build()
            .unwrap(),
    )
}

/// A random 2x2 Hermitian pencil: `A` Hermitian (indefinite when `definite_a` is
/// false), `B` positive definite, voltage row scaled by `sv`, overall ~1e-12.
fn random_pencil(rng: &mut Rng, sv: f64, definite_a: bool) -> Problem {
    let herm = |rng: &mut Rng, definite: bool| -> Mat<c64> {
        if definite {
            let g = Mat::from_fn(3, 2, |_, _| rng.cnormal());
            Mat::from_fn(2, 2, |i, j| {
                (0..3).map(|k| g[(k, i)].conj() * g[(k, j)]).sum::<c64>()
                    + if i == j {
                        c64::new(0.01, 0.0)
                    } else {
                        c64::new(0.0, 0.0)
                    }
            })
        } else {
            let (d0, d1, o) = (rng.normal(), rng.normal(), rng.cnormal());
            Mat::from_fn(2, 2, |i, j| match (i, j) {
                (0, 0) => c64::new(d0, 0.0),
                (1, 1) => c64::new(d1, 0.0),
                (0, 1) => o,
                _ => o.conj(),
            })
        }
    };
    let a = herm(rng, definite_a);
    let b = herm(rng, true);
    let s = [sv, 1.0];
    let scale = |m: &Mat<c64>| Mat::from_fn(2, 2, |i, j| m[(i, j)] * (s[i] * s[j] * 1e-12));
    Problem::pencil(scale(&a), scale(&b))
}

fn limited(p: &Problem, vmax: f64) -> Problem {
    let mut p = p.clone();
    p.max_voltage = Some(vec![vmax]);
    p
}

/// The general-path checks every solution must pass: finite, within the limit,
/// a certificate that is non-negative up to rounding.
fn check(p: &Problem, s: &ControlSolution, what: &str) {
    assert!(s.loss_factor.is_finite(), "{what}");
    if p.max_voltage.is_some() {
        assert!(limit_excess(p, s) <= 1e-12, "{what}: limit broken");
    }
    let gap = s.diagnostics.certificate_gap.unwrap();
    assert!(
        gap >= -1e-12 * s.loss_factor.abs().max(1e-300),
        "{what}: negative gap {gap:e}"
    );
}

/// Closed form against the general path and brute force on one problem with a
/// limit; returns `(rel eta vs general, |dV|/Vmax vs general, rel eta vs brute)`,
/// the first two 0 where the general path does not certify its own answer
/// (projected Newton stalls where `mu` is tiny and falls back to the barrier).
fn compare(p: &Problem, what: &str) -> (f64, f64, f64) {
    let vmax = p.max_voltage.as_ref().unwrap()[0];
    let c = Dual::default().solve_case(p).unwrap();
    check(p, &c, what);
    assert_eq!(c.status, SolveStatus::Solved, "{what}: {:?}", c.diagnostics);
    assert_eq!(c.diagnostics.iterations, 0, "{what}: closed form");
    let scale = c.loss_factor.abs().max(1e-300);
    let gap = c.diagnostics.certificate_gap.unwrap();
    assert!(gap <= 1e-10 * scale, "{what}: gap {gap:e}");
    let (mut e_gen, mut dv) = (0.0, 0.0);
    if let Ok(g) = general().solve_case(p) {
        if limit_excess(p, &g) <= 1e-9 {
            // Whatever the general path found is feasible: the exact answer is no worse.
            assert!(
                c.loss_factor >= g.loss_factor - 1e-12 * scale,
                "{what}: general {} beats closed form {}",
                g.loss_factor,
                c.loss_factor
            );
        }
        // Where projected Newton converged, both are the same maximum. (Its bound
        // is not checked: for tiny limits the whitened C(mu) has a huge negative
        // eigenvalue, and the top one carries an error of eps times it.)
        let g_gap = g.diagnostics.certificate_gap.unwrap();
        let converged = g
            .diagnostics
            .note
            .as_deref()
            .unwrap()
            .contains("simple top eigenvalue");
        if converged && g_gap.abs() <= 1e-10 * scale {
            e_gen = (c.loss_factor - g.loss_factor).abs() / scale;
            assert!(
                e_gen < 1e-11,
                "{what}: closed form {} vs general {}",
                c.loss_factor,
                g.loss_factor
            );
            dv = (c.voltages[0] - g.voltages[0]).norm() / vmax;
            assert!(dv < 1e-5, "{what}: voltages differ by {dv:e} of Vmax");
        }
    }
    // The brute force on the circle; it cannot beat the closed form.
    let (bf, _) = brute_force_one_patch(p, vmax);
    assert!(
        c.loss_factor >= bf - 1e-12 * scale,
        "{what}: brute force {bf} beats {}",
        c.loss_factor
    );
    let active = c.voltages[0].norm() >= vmax * (1.0 - 1e-12);
    let e_bf = if active {
        (c.loss_factor - bf).abs() / scale
    } else {
        0.0
    };
    assert!(
        e_bf < 1e-10,
        "{what}: {} vs brute force {bf}",
        c.loss_factor
    );
    (e_gen, dv, e_bf)
}

#[test]
fn closed_form_eigenpairs_of_random_pencils() {
    let mut rng = Rng::scrambled(1);
    let mut worst: f64 = 0.0;
    for case in 0..500 {
        let sv = 10f64.powf(-4.0 + 8.0 * rng.uniform());
        let p = random_pencil(&mut rng, sv, case % 2 == 0);
        let m = |x: &Mat<c64>| -> M2 { [[x[(0, 0)], x[(0, 1)]], [x[(1, 0)], x[(1, 1)]]] };
        let (a, b) = (m(&p.dissipation), m(&p.reference));
        let e = geig2(&a, &b).unwrap();
        let (lam, x) = (e.lambda, e.x);
        assert!(lam[0] >= lam[1]);
        let mv = |m: &M2, v: &[c64; 2]| {
            [
                m[0][0] * v[0] + m[0][1] * v[1],
                m[1][0] * v[0] + m[1][1] * v[1],
            ]
        };
        let dot = |u: &[c64; 2], v: &[c64; 2]| u[0].conj() * v[0] + u[1].conj() * v[1];
        let scale = lam[0].abs().max(lam[1].abs());
        for k in 0..2 {
            // A x = lambda B x and x^H B x = 1, relative to the B-norm of x.
            let (ax, bx) = (mv(&a, &x[k]), mv(&b, &x[k]));
            let r = ((ax[0] - bx[0] * lam[k]).norm_sqr() + (ax[1] - bx[1] * lam[k]).norm_sqr())
                .sqrt()
                / (bx[0].norm_sqr() + bx[1].norm_sqr()).sqrt();
            worst = worst.max(r / scale);
            assert!(r <= 1e-9 * scale, "case {case}: residual {r:e}");
            assert!((dot(&x[k], &bx).re - 1.0).abs() < 1e-9, "case {case}");
        }
        let bx1 = mv(&b, &x[1]);
        assert!(
            dot(&x[0], &bx1).norm() < 1e-9,
            "case {case}: not B-orthogonal"
        );
    }
    eprintln!("geig2: worst relative eigen-residual {worst:e}");
}

#[test]
fn circle_maximum_of_random_pencils_matches_brute_force() {
    let mut rng = Rng::scrambled(2);
    let mut worst: f64 = 0.0;
    for case in 0..300 {
        let p = random_pencil(&mut rng, 1.0, case % 2 == 0);
        let m = |x: &Mat<c64>| -> M2 { [[x[(0, 0)], x[(0, 1)]], [x[(1, 0)], x[(1, 1)]]] };
        let (a, b) = (m(&p.dissipation), m(&p.reference));
        let (lam, w) = circle_max(&a, &b);
        assert!((w.norm() - 1.0).abs() < 1e-14);
        let (bf, _) = brute_force_one_patch(&p, 1.0);
        let at_w = p.loss_factor(&[w]);
        let scale = bf.abs().max(p.loss_factor(&[c64::new(0.0, 0.0)]).abs());
        assert!(
            (lam / (2.0 * PI) - bf).abs() <= 1e-9 * scale,
            "case {case}: {lam} vs {bf}"
        );
        assert!(
            (at_w - bf).abs() <= 1e-9 * scale,
            "case {case}: eta(w*) {at_w} vs {bf}"
        );
        worst = worst.max((at_w - bf).abs() / scale);
    }
    eprintln!("circle maximum vs brute force: worst relative {worst:e}");
}

/// Limit factors times `|V*|`: active, nearly at the optimum, inactive.
const FACTORS: [f64; 9] = [1e-3, 0.1, 0.5, 0.9, 0.999, 1.0 - 1e-9, 1.0 + 1e-9, 2.0, 1e3];

#[test]
fn closed_form_matches_the_general_path_on_random_pencils() {
    let mut rng = Rng::scrambled(3);
    let (mut we, mut wv, mut wb): (f64, f64, f64) = (0.0, 0.0, 0.0);
    let mut cases = 0;
    for case in 0..60 {
        let sv = 10f64.powf(-3.0 + 6.0 * rng.uniform());
        let free = random_pencil(&mut rng, sv, case % 3 != 0);
        // Unconstrained maximizer, when finite and unique.
        let Ok(u) = Dual::default().solve_case(&free) else {
            continue;
        };
        let g = general().solve_case(&free).unwrap();
        assert!(
            rel(u.loss_factor, g.loss_factor) < 1e-12,
            "case {case}: free"
        );
        assert!((u.voltages[0] - g.voltages[0]).norm() <= 1e-9 * u.voltages[0].norm());
        let v0 = u.voltages[0].norm();
        for f in FACTORS {
            let (e, v, b) = compare(&limited(&free, f * v0), &format!("case {case}, {f}"));
            (we, wv, wb) = (we.max(e), wv.max(v), wb.max(b));
            cases += 1;
        }
    }
    assert!(cases > 300);
    eprintln!(
        "random pencils ({cases} cases): closed form vs general worst rel eta {we:e}, \
         |dV|/Vmax {wv:e}; vs brute force {wb:e}"
    );
}

fn paper_problem(name: &str, freq_hz: f64) -> Problem {
    let s = acld_core::scenarios::builtin(name).unwrap();
    Model::new(&Layout::new(s).unwrap())
        .unwrap()
        .control_problem(2.0 * PI * freq_hz)
        .unwrap()
        .into()
}

#[test]
fn closed_form_matches_the_general_path_on_the_paper_scenarios() {
    let (mut we, mut wv, mut wb): (f64, f64, f64) = (0.0, 0.0, 0.0);
    for name in [
        "paper-ss",
        "paper-clamped",
        "paper-cantilever",
        "validation",
    ] {
        for f in [20.0, 63.0, 80.0, 151.0, 290.0, 420.0, 700.0] {
            let free = paper_problem(name, f);
            let u = Dual::default().solve_case(&free).unwrap();
            let v0 = u.voltages[0].norm();
            for fac in [1e-9, 1e-3, 0.3, 0.5, 0.9, 1.0, 2.0] {
                let what = format!("{name} {f} Hz, {fac} |V*|");
                let (e, v, b) = compare(&limited(&free, fac * v0), &what);
                (we, wv, wb) = (we.max(e), wv.max(v), wb.max(b));
            }
        }
    }
    eprintln!(
        "paper scenarios: closed form vs general worst rel eta {we:e}, |dV|/Vmax {wv:e}; \
         vs brute force {wb:e}"
    );
}

#[test]
fn limit_exactly_at_the_unconstrained_optimum() {
    for seed in 0..20 {
        let free = random_problem(1, 500 + seed);
        let (_, eta_ref) = unconstrained_reference(&free);
        let u = Dual::default().solve_case(&free).unwrap();
        let p = limited(&free, u.voltages[0].norm());
        for s in [
            Dual::default().solve_case(&p).unwrap(),
            general().solve_case(&p).unwrap(),
        ] {
            check(&p, &s, "at the optimum");
            assert!(rel(s.loss_factor, eta_ref) < 1e-12, "seed {seed}");
            assert!(s.diagnostics.certificate_gap.unwrap() <= 1e-12 * eta_ref);
            assert_eq!(s.status, SolveStatus::Solved);
        }
    }
}

#[test]
fn zero_tiny_and_huge_limits() {
    for seed in 0..10 {
        let free = random_problem(1, 600 + seed);
        let passive = free.loss_factor(&[c64::new(0.0, 0.0)]);
        let v0 = Dual::default().solve_case(&free).unwrap().voltages[0].norm();
        // 0: the patch is held at V = 0, the passive loss factor, no certificate needed.
        let p = limited(&free, 0.0);
        let s = Dual::default().solve_case(&p).unwrap();
        assert_eq!(s.voltages[0], c64::new(0.0, 0.0));
        assert!(rel(s.loss_factor, passive) < 1e-14);
        // Tiny: the loss factor tends to the passive one, the limit is active.
        let mut last = f64::INFINITY;
        for fac in [1e-3, 1e-6, 1e-9, 1e-12, 1e-15] {
            let p = limited(&free, fac * v0);
            let s = Dual::default().solve_case(&p).unwrap();
            check(&p, &s, "tiny");
            assert!(s.voltages[0].norm() >= p.max_voltage.as_ref().unwrap()[0] * (1.0 - 1e-12));
            // The certificate stays tight, and the multiplier's stationarity holds.
            assert!(s.diagnostics.certificate_gap.unwrap() <= 1e-12 * s.loss_factor);
            assert!(s.diagnostics.residual <= 1e-12, "{:?}", s.diagnostics);
            let c = Clarabel::default().solve_case(&p).unwrap();
            assert!(
                rel(c.loss_factor, s.loss_factor) < 1e-12,
                "clarabel, tiny {fac}"
            );
            let d = (s.loss_factor - passive).abs() / passive;
            assert!(
                d <= 10.0 * fac.max(1e-15) + 1e-13,
                "seed {seed}, {fac}: {d:e}"
            );
            assert!(d <= last + 1e-15);
            last = d;
            assert!(
                s.loss_factor >= passive * (1.0 - 1e-14),
                "never below passive"
            );
            compare(&p, &format!("seed {seed}, tiny {fac}"));
        }
        // Huge: inactive, the unconstrained maximizer unchanged.
        let p = limited(&free, 1e12 * v0);
        let s = Dual::default().solve_case(&p).unwrap();
        assert!(s.diagnostics.note.as_deref().unwrap().contains("mu = 0"));
        let p = limited(&free, f64::INFINITY);
        let s = Dual::default().solve_case(&p).unwrap();
        assert!(s.diagnostics.note.as_deref().unwrap().contains("no limits"));
    }
}

fn pencil(a: [[f64; 2]; 2], b: [[f64; 2]; 2], vmax: Option<f64>) -> Problem {
    let m = |x: [[f64; 2]; 2]| Mat::from_fn(2, 2, |i, j| c64::new(x[i][j] * 1e-12, 0.0));
    Problem {
        max_voltage: vmax.map(|v| vec![v]),
        ..Problem::pencil(m(a), m(b))
    }
}

#[test]
fn degenerate_pencils_give_the_general_paths_verdicts() {
    // A direction at infinity: unlimited it is an error, limited the maximum is on
    // the circle.
    let p = pencil([[1.0, 0.0], [0.0, 0.0]], [[1.0, 0.0], [0.0, 1.0]], None);
    for d in [Dual::default(), general()] {
        assert!(matches!(
            d.solve_case(&p),
            Err(SolveError::AtInfinity { .. })
        ));
    }
    let p = pencil(
        [[1.0, 0.0], [0.0, 0.0]],
        [[1.0, 0.0], [0.0, 1.0]],
        Some(3.0),
    );
    let s = Dual::default().solve_case(&p).unwrap();
    assert!(rel(s.loss_factor, 9.0 / 10.0 / (2.0 * PI)) < 1e-14);
    assert!(s.diagnostics.certificate_gap.unwrap().abs() < 1e-14);
    // A = 3 B: every voltage is critical; limited, every voltage is optimal.
    let p = pencil([[3.0, 0.3], [0.3, 3.0]], [[1.0, 0.1], [0.1, 1.0]], None);
    for d in [Dual::default(), general()] {
        assert!(matches!(
            d.solve_case(&p),
            Err(SolveError::NotUnique { .. })
        ));
    }
    let p = pencil(
        [[3.0, 0.3], [0.3, 3.0]],
        [[1.0, 0.1], [0.1, 1.0]],
        Some(2.0),
    );
    let s = Dual::default().solve_case(&p).unwrap();
    check(&p, &s, "A = 3 B");
    assert!(rel(s.loss_factor, 3.0 / (2.0 * PI)) < 1e-14);
    // B singular (rank one), with or without a limit.
    for vmax in [None, Some(1.0), Some(1e-9)] {
        let p = pencil([[1.0, 0.2], [0.2, 1.0]], [[1.0, 1.0], [1.0, 1.0]], vmax);
        for d in [Dual::default(), general()] {
            assert!(matches!(
                d.solve_case(&p),
                Err(SolveError::Unbounded { .. })
            ));
        }
    }
    // Non-finite or non-Hermitian input, or a bad limit: typed errors.
    let mut p = pencil(
        [[1.0, 0.2], [0.2, 1.0]],
        [[1.0, 0.1], [0.1, 1.0]],
        Some(1.0),
    );
    p.dissipation[(0, 1)] = c64::new(f64::NAN, 0.0);
    assert!(Dual::default()
        .solve_case(&p)
        .unwrap_err()
        .to_string()
        .contains("non-finite"));
    let mut p = pencil(
        [[1.0, 0.2], [0.2, 1.0]],
        [[1.0, 0.1], [0.1, 1.0]],
        Some(1.0),
    );
    p.reference[(0, 1)] = c64::new(0.5e-12, 0.0);
    assert!(Dual::default()
        .solve_case(&p)
        .unwrap_err()
        .to_string()
        .contains("Hermitian"));
    for bad in [-1.0, f64::NAN] {
        let p = pencil(
            [[1.0, 0.2], [0.2, 1.0]],
            [[1.0, 0.1], [0.1, 1.0]],
            Some(bad),
        );
        assert!(matches!(
            Dual::default().solve_case(&p),
            Err(SolveError::InvalidProblem { .. })
        ));
    }
    let mut p = pencil([[1.0, 0.2], [0.2, 1.0]], [[1.0, 0.1], [0.1, 1.0]], None);
    p.max_voltage = Some(vec![1.0, 2.0]);
    assert!(matches!(
        Dual::default().solve_case(&p),
        Err(SolveError::InvalidProblem { .. })
    ));
}

/// The kept clarabel solver (in the caller's workspace) gives every problem the answer a fresh
/// solver gives, whatever was solved before it.
#[test]
fn clarabel_answers_do_not_depend_on_the_problems_before() {
    let problems: Vec<Problem> = (0..6)
        .map(|seed| {
            let free = random_problem(1, 700 + seed);
            let v0 = Dual::default().solve_case(&free).unwrap().voltages[0].norm();
            match seed % 3 {
                0 => limited(&free, 0.3 * v0),
                1 => limited(&free, 5.0 * v0),
                _ => free,
            }
        })
        .collect();
    let fresh: Vec<ControlSolution> = problems
        .iter()
        .map(|p| {
            // A new thread has no kept solver.
            let p = p.clone();
            std::thread::spawn(move || Clarabel::default().solve_case(&p).unwrap())
                .join()
                .unwrap()
        })
        .collect();
    for order in [[0, 1, 2, 3, 4, 5], [5, 3, 1, 4, 2, 0]] {
        for &i in &order {
            let s = Clarabel::default().solve_case(&problems[i]).unwrap();
            assert_eq!(s, fresh[i], "problem {i}");
        }
    }
    // Other settings build their own solver and leave the kept one intact.
    let loose = Clarabel {
        tolerance: 1e-8,
        ..Clarabel::default()
    };
    loose.solve_case(&problems[0]).unwrap();
    assert_eq!(
        Clarabel::default().solve_case(&problems[3]).unwrap(),
        fresh[3]
    );
}
