//! Patch ends within a hair of each other or of a beam end (slivers of the
//! mesh, `acld_core::fe::BREAKPOINT_MERGE`): the element answers are continuous
//! in the gap, tend to the abutting patches' answer as the gap goes to 0, and
//! agree with the refined elements and the assumed modes.

use acld_core::fe::{mesh_nodes, FiniteElements, BREAKPOINT_MERGE};
use acld_core::layout::{Layout, Method, ModeCounts, Scenario};
use acld_core::{c64, scenarios, ControlProblem, Model};
use nalgebra::{Complex, DMatrix, SymmetricEigen};
use std::f64::consts::PI;

const FREQ_HZ: f64 = 140.0;

/// The maximum over `z = [1, V]` of `z^H A z / (2 pi z^H B z)` (the generalized
/// eigenproblem, independent of the crate's maximizers) and its voltages.
fn max_loss(p: &ControlProblem) -> (f64, Vec<c64>) {
    let m = p.dissipation.nrows();
    let cx = |v: c64| Complex::new(v.re, v.im);
    let a = DMatrix::from_fn(m, m, |i, j| cx(p.dissipation[(i, j)]));
    let b = DMatrix::from_fn(m, m, |i, j| cx(p.reference[(i, j)]));
    let l = b.cholesky().expect("B > 0").l();
    let li = l.try_inverse().expect("L invertible");
    let c = &li * a * li.adjoint();
    let c = (&c + c.adjoint()) * Complex::new(0.5, 0.0);
    let e = SymmetricEigen::new(c);
    let k = (0..m)
        .max_by(|&i, &j| e.eigenvalues[i].total_cmp(&e.eigenvalues[j]))
        .unwrap();
    let z = li.adjoint() * e.eigenvectors.column(k);
    let v = (1..m)
        .map(|i| {
            let r = z[i] / z[0];
            c64::new(r.re, r.im)
        })
        .collect();
    (e.eigenvalues[k] / (2.0 * PI), v)
}

/// Passive loss factor, max loss factor, then |V_k| at the maximum.
fn summary(p: &ControlProblem) -> Vec<f64> {
    let (max, v) = max_loss(p);
    let mut out = vec![p.loss_factor(&vec![c64::new(0.0, 0.0); v.len()]), max];
    out.extend(v.iter().map(|x| x.norm()));
    out
}

fn elements(s: &Scenario, n: usize) -> Vec<f64> {
    let m = FiniteElements::new(&Layout::new(s.clone()).unwrap(), n).unwrap();
    let w = 2.0 * PI * FREQ_HZ;
    let mut ws = m.workspace();
    m.respond(w, &mut ws).unwrap();
    summary(&m.pencil(w, &mut ws))
}

fn assumed_modes(s: &Scenario, n: usize) -> Vec<f64> {
    let mut s = s.clone();
    s.discretization.method = Method::Modes;
    s.modes = ModeCounts {
        flexural: n,
        longitudinal: n,
    };
    let m = Model::new(&Layout::new(s).unwrap()).unwrap();
    summary(&m.control_problem(2.0 * PI * FREQ_HZ).unwrap())
}

fn rel(x: &[f64], r: &[f64]) -> f64 {
    x.iter()
        .zip(r)
        .map(|(x, r)| (x - r).abs() / r.abs())
        .fold(0.0, f64::max)
}

/// paper-ss's patch split at xi 0.5 with a gap `g` (two patches).
fn split(g: f64) -> Scenario {
    let mut s = scenarios::builtin("paper-ss").unwrap();
    let mut p2 = s.patches[0].clone();
    s.patches[0].end = 0.5;
    p2.start = 0.5 + g;
    s.patches.push(p2);
    s
}

/// Lipschitz in the gap: every measure within `slope * g` of the abutting
/// answer (g = 0), for g from 1e-3 to 1e-12. Before the merge, a gap of 1e-5 put
/// the passive loss factor 1.5e-2 off and 1e-6 was "singular".
fn continuous(at: impl Fn(f64) -> Scenario, slope: f64) {
    let zero = elements(&at(0.0), 10);
    for k in 3..=12 {
        let g = 10f64.powi(-k);
        let x = elements(&at(g), 10);
        let d = rel(&x, &zero);
        assert!(
            d <= slope * g + 1e-9,
            "gap {g:e}: {d:.3e} from the abutting answer ({x:?} vs {zero:?})"
        );
    }
}

#[test]
fn two_patches_continuous_as_the_gap_closes() {
    // |V| of each patch moves by 15.7 per unit of gap at 1e-3 (physics).
    continuous(split, 25.0);
}

/// At each gap, the default mesh agrees with the mesh refined 4x (both merge
/// below 5e-5): to 1e-7 at gaps of 1e-3 and more, to 5e-4 in the window above
/// the merge tolerance (each mesh's sliver round-off `~ eps / g^3`, 2e-4 at 1e-4:
/// the trade documented at BREAKPOINT_MERGE).
#[test]
fn two_patches_agree_with_the_refined_mesh_at_every_gap() {
    for k in 2..=12 {
        let g = 10f64.powi(-k);
        let (x, f) = (elements(&split(g), 10), elements(&split(g), 40));
        let tol = if g >= 1e-3 { 1e-7 } else { 5e-4 };
        let e = rel(&x, &f);
        assert!(e < tol, "gap {g:e}: {e:.3e} from 40 elements");
    }
}

/// Against the assumed modes (40/40, an independent smooth basis with no mesh):
/// the same answers at every gap to their own convergence (measured 1e-4 on the
/// abutting patches), and the same change with the gap.
#[test]
fn two_patches_agree_with_the_assumed_modes() {
    for g in [1e-3, 1e-5, 1e-8, 1e-12] {
        let (x, a) = (elements(&split(g), 20), assumed_modes(&split(g), 40));
        let e = rel(&x, &a);
        assert!(
            e < 2e-3,
            "gap {g:e}: {e:.3e} from the assumed modes ({x:?} vs {a:?})"
        );
    }
}

/// A patch ending within `g` of the beam end: continuous onto the patch reaching it.
#[test]
fn patch_end_near_the_beam_end() {
    for name in ["paper-ss", "paper-clamped"] {
        continuous(
            |g| {
                let mut s = scenarios::builtin(name).unwrap();
                s.patches[0].end = 1.0 - g;
                s
            },
            25.0,
        );
    }
    continuous(
        |g| {
            let mut s = scenarios::builtin("paper-cantilever").unwrap();
            s.patches[0].start = g;
            s
        },
        // |V| moves by 47 per unit of xi of the patch's root (physics).
        60.0,
    );
}

/// The mesh: breakpoints closer than the tolerance are one node, farther ones two;
/// the shortest patch accepted (1e-4) is never collapsed, even at 1 element.
#[test]
fn merged_breakpoints_are_one_node() {
    for n in [1, 10, 2000] {
        let tol = BREAKPOINT_MERGE;
        for (g, nodes_at_half) in [(0.5 * tol, 1), (2.0 * tol, 2)] {
            let mesh = mesh_nodes(&Layout::new(split(g)).unwrap(), n);
            let near = mesh
                .iter()
                .filter(|x| (*x - 0.5).abs() <= 3.0 * tol)
                .count();
            assert_eq!(near, nodes_at_half, "{n} elements, gap {g:e}: {mesh:?}");
            assert!(mesh.windows(2).all(|w| w[1] - w[0] >= tol));
        }
        let mut s = scenarios::builtin("paper-ss").unwrap();
        s.patches[0].end = 0.3 + 1.01e-4;
        let mesh = mesh_nodes(&Layout::new(s.clone()).unwrap(), n);
        assert!(mesh.iter().any(|x| (x - 0.3).abs() < 1e-12), "{mesh:?}");
        assert!(
            mesh.iter().any(|x| (x - 0.300101).abs() < 1e-12),
            "{mesh:?}"
        );
        let x = elements(&s, n.min(40));
        assert!(x.iter().all(|v| v.is_finite() && *v > 0.0), "{x:?}");
    }
}
