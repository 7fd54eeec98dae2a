//! Where the element state space's transfer function and the frequency-domain solve
//! part at 48 elements of order 8 (issue 16): measurements, run by hand with
//! `cargo test --release -p acld-control --test transfer_conditioning -- --ignored
//! --nocapture`. The reference is the frequency-domain solve refined with
//! double-double residuals to the exact solution of the stored element matrices
//! (support/reference.rs). With the realization's factors in double the state space
//! was 2.3e-9 off it at 29 Hz (the Cholesky backward error of the element stiffness);
//! factored in double-double, 3e-11. The element skyline solve in double is 9e-9 off
//! it there, a dense LU refined in double 2e-8: the 6.8e-9 between the state space
//! and the skyline was mostly the frequency-domain solve's own rounding. The first
//! test also moves every entry of `A` by one rounding (the transfer moves by 4e-12:
//! the first-order form is well conditioned).

use acld_control::analysis::ghm_layout;
use acld_control::{HostDamping, Realization};
use acld_core::layout::Method;
use acld_core::{scenarios, Layout, Model};
use faer::linalg::solvers::Solve;
use faer::Mat;
use num_complex::Complex64 as c64;
use std::f64::consts::PI;

#[path = "support/reference.rs"]
mod reference;

use reference::relative_difference as rel;

/// The GHM paper cantilever on `n` elements: its model and realization, and the
/// element `M`, `K_e` and `K_G^k` dense.
#[allow(clippy::type_complexity)]
fn cantilever_on(n: usize) -> (Model, Realization, Mat<f64>, Mat<f64>, Vec<Mat<f64>>) {
    let mut s = scenarios::builtin("paper-cantilever").unwrap();
    s.discretization.method = Method::Elements;
    s.discretization.elements = n;
    let layout = Layout::new(s).unwrap();
    let model = Model::new(&ghm_layout(&layout).unwrap()).unwrap();
    let real = Realization::new(&model, HostDamping::Reject).unwrap();
    let fe = model.elements().unwrap();
    let (mass, stiff) = (fe.mass.to_dense(), fe.stiffness.to_dense());
    let shear: Vec<Mat<f64>> = fe.shear.iter().map(|b| b.to_dense()).collect();
    (model, real, mass, stiff, shear)
}

#[test]
#[ignore = "a measurement, run by hand"]
fn where_the_48_element_residual_comes_from() {
    for n in [24, 48] {
        let (model, real, mass, stiff, shear) = cantilever_on(n);
        let fe = model.elements().unwrap();
        let nd = model.n_dof();
        // K_G on its range as the realization keeps it (eigenvalues above
        // RANK_TOL of the largest, on the nonzero rows), rebuilt: Khat Khat^T.
        let ranged: Vec<Mat<f64>> = shear
            .iter()
            .map(|kg| {
                let rows: Vec<usize> = (0..nd)
                    .filter(|&i| (0..nd).any(|j| kg[(i, j)] != 0.0))
                    .collect();
                let sub = Mat::from_fn(rows.len(), rows.len(), |i, j| kg[(rows[i], rows[j])]);
                let evd = sub.self_adjoint_eigen(faer::Side::Lower).unwrap();
                let (sv, u) = (evd.S().column_vector(), evd.U());
                let max = (0..rows.len()).fold(0.0f64, |a, i| a.max(sv[i].abs()));
                let mut out = Mat::<f64>::zeros(nd, nd);
                for e in
                    (0..rows.len()).filter(|&e| sv[e] > acld_control::realization::RANK_TOL * max)
                {
                    for (a, &ra) in rows.iter().enumerate() {
                        for (b, &rb) in rows.iter().enumerate() {
                            out[(ra, rb)] += u[(a, e)] * sv[e] * u[(b, e)];
                        }
                    }
                }
                out
            })
            .collect();
        // A moved by one rounding per entry (a fixed pseudo-random sign).
        let mut seed = 12345u64;
        let mut perturbed = real.clone();
        for j in 0..real.a.ncols() {
            for i in 0..real.a.nrows() {
                seed = seed
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                let sign = if seed >> 63 == 0 { 1.0 } else { -1.0 };
                perturbed.a[(i, j)] *= 1.0 + sign * f64::EPSILON / 2.0;
            }
        }
        let amax = (0..real.a.ncols())
            .flat_map(|j| (0..real.a.nrows()).map(move |i| (i, j)))
            .fold(0.0f64, |m, (i, j)| m.max(real.a[(i, j)].abs()));
        for hz in [3.0, 29.0, 160.0, 1000.0] {
            let w = 2.0 * PI * hz;
            let sj = c64::new(0.0, w);
            let fd = model.response(w).unwrap().transfer;
            let ss = real.transfer(sj);
            let ssp = perturbed.transfer(sj);
            // Dense LU of K_e + sum G K_G - w^2 M with the same right-hand sides.
            let d = Mat::from_fn(nd, nd, |i, j| {
                let mut v = c64::new(stiff[(i, j)] - w * w * mass[(i, j)], 0.0);
                for (k, g) in real.moduli.iter().enumerate() {
                    v += g.at_laplace(sj) * shear[k][(i, j)];
                }
                v
            });
            let np = model.n_patches();
            let rhs = Mat::from_fn(nd, np + 1, |i, j| {
                if j < np {
                    c64::new(fe.control[j][i], 0.0)
                } else {
                    fe.load[i]
                }
            });
            let dense = d.partial_piv_lu().solve(&rhs);
            let dr = Mat::from_fn(nd, nd, |i, j| {
                let mut v = c64::new(stiff[(i, j)] - w * w * mass[(i, j)], 0.0);
                for (k, g) in real.moduli.iter().enumerate() {
                    v += g.at_laplace(sj) * ranged[k][(i, j)];
                }
                v
            });
            let dense_ranged = dr.partial_piv_lu().solve(&rhs);
            eprintln!(
                "{n} elements ({} dofs, {} states, max |A_ij| {amax:.2e}), {hz} Hz: state space vs skyline {:.2e}; dense LU vs skyline {:.2e}; state space with A moved by one rounding vs state space {:.2e}; dense LU with K_G on its range vs dense LU {:.2e}",
                nd,
                real.n_states(),
                rel(&ss, &fd),
                rel(&dense, &fd),
                rel(&ssp, &ss),
                rel(&dense_ranged, &dense)
            );
        }
    }
}

/// `(s I - A) x = B` by dense LU, then `steps` rounds of fixed-precision iterative
/// refinement (the residual from `A`'s own entries), as `q` by the amplitudes.
fn refined_transfer(real: &Realization, nq: usize, s: c64, steps: usize) -> Mat<c64> {
    let ns = real.n_states();
    let np = real.b_u.ncols();
    let m = Mat::from_fn(ns, ns, |i, j| {
        let d = if i == j { s } else { c64::new(0.0, 0.0) };
        d - real.a[(i, j)]
    });
    let rhs = Mat::from_fn(ns, np + 1, |i, j| {
        if j < np {
            c64::new(real.b_u[(i, j)], 0.0)
        } else {
            real.b_f[i]
        }
    });
    let lu = m.partial_piv_lu();
    let mut x = lu.solve(&rhs);
    for _ in 0..steps {
        let r = &rhs - &m * &x;
        x += lu.solve(&r);
    }
    let cols: Vec<Vec<c64>> = (0..=np)
        .map(|j| real.amplitudes(&(0..ns).map(|r| x[(r, j)]).collect::<Vec<_>>()))
        .collect();
    Mat::from_fn(nq, np + 1, |i, j| cols[j][i])
}

#[test]
#[ignore = "a measurement, run by hand"]
fn which_solve_carries_the_residual() {
    for n in [24, 48] {
        let (model, real, mass, stiff, shear) = cantilever_on(n);
        let fe = model.elements().unwrap();
        let nd = model.n_dof();
        let np = model.n_patches();
        for hz in [3.0, 29.0, 160.0, 1000.0] {
            let w = 2.0 * PI * hz;
            let sj = c64::new(0.0, w);
            let fd = model.response(w).unwrap().transfer;
            let ss = real.transfer(sj);
            let ss2 = refined_transfer(&real, nd, sj, 2);
            let d = Mat::from_fn(nd, nd, |i, j| {
                let mut v = c64::new(stiff[(i, j)] - w * w * mass[(i, j)], 0.0);
                for (k, g) in real.moduli.iter().enumerate() {
                    v += g.at_laplace(sj) * shear[k][(i, j)];
                }
                v
            });
            let rhs = Mat::from_fn(nd, np + 1, |i, j| {
                if j < np {
                    c64::new(fe.control[j][i], 0.0)
                } else {
                    fe.load[i]
                }
            });
            let lu = d.partial_piv_lu();
            let mut dense = lu.solve(&rhs);
            for _ in 0..2 {
                let r = &rhs - &d * &dense;
                dense += lu.solve(&r);
            }
            let g: Vec<c64> = real.moduli.iter().map(|g| g.at_laplace(sj)).collect();
            let exact = reference::exact_element_transfer(&model, &g, w);
            eprintln!(
                "{n} elements, {hz} Hz: against the double-double refined solve: state space {:.2e}, skyline {:.2e}, dense LU refined in double {:.2e}; state space refined in double vs state space {:.2e}",
                rel(&ss, &exact),
                rel(&fd, &exact),
                rel(&dense, &exact),
                rel(&ss2, &ss),
            );
        }
    }
}
