//! Patch ends within a hair of each other or of a beam end (slivers of the
//! mesh, `acld_core::fe::SliverBasis`): the element answers are exact at every
//! gap, continuous in it, tend to the abutting patches' answer as the gap goes to
//! 0, and agree with the nodal basis where that is well conditioned, with the
//! refined elements and with the assumed modes.

use acld_core::fe::{mesh_nodes, FiniteElements, BREAKPOINT_MERGE, SLIVER_FRACTION};
use acld_core::layout::{Layout, Method, ModeCounts, Scenario};
use acld_core::{c64, scenarios, Model};
use acld_testkit::slivers::{
    cantilever_root, clamped_end, gaps, layerwise, max_loss, rel, split, summary,
};
use std::f64::consts::PI;

const FREQ_HZ: f64 = 140.0;

fn solve(m: &FiniteElements) -> Vec<f64> {
    let w = 2.0 * PI * FREQ_HZ;
    let mut ws = m.workspace();
    m.respond(w, &mut ws).unwrap();
    summary(&m.pencil(w, &mut ws))
}

fn elements(s: &Scenario, n: usize) -> Vec<f64> {
    solve(&FiniteElements::new(&Layout::new(s.clone()).unwrap(), n).unwrap())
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

/// A family of layouts by their gap.
type Layouts = fn(f64) -> Scenario;

/// [`rel`] of the loss factors, and of the voltages in units of the largest.
fn rel_voltages_as_a_vector(x: &[f64], r: &[f64]) -> f64 {
    let largest = r[2..].iter().fold(0.0, |m: f64, v| m.max(v.abs()));
    let v = x[2..]
        .iter()
        .zip(&r[2..])
        .map(|(x, r)| (x - r).abs() / largest)
        .fold(0.0, f64::max);
    rel(&x[..2], &r[..2]).max(v)
}

/// Three patches with gaps `g` around a middle one `len` long: a run of three
/// slivers where `len` is short too. (The short patch's voltage at the maximum
/// is 1e5 times the others', which are then known to `eps` times that ratio:
/// compare them in units of the largest, [`rel_voltages_as_a_vector`].)
fn chain(g: f64, len: f64) -> Scenario {
    let mut s = split(g);
    let mut p3 = s.patches[1].clone();
    s.patches[1].end = 0.5 + g + len;
    p3.start = 0.5 + 2.0 * g + len;
    s.patches.push(p3);
    s
}

/// The same chain ending `g` before the clamped right end.
fn chain_at_clamp(g: f64, len: f64) -> Scenario {
    let mut s = clamped_end(g);
    let mut p2 = s.patches[0].clone();
    s.patches[0].end = 1.0 - 2.0 * g - len;
    p2.start = 1.0 - g - len;
    s.patches.push(p2);
    s
}

/// Lipschitz in the gap: every measure within `slope * g` of the abutting
/// answer (g = 0), for g from 1e-3 to 1e-12. In the nodal basis a gap of 1e-5 put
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

/// At every gap from 0 to 0.1, the default mesh agrees with the mesh refined 4x
/// to 1e-8 (measured at most 4e-10: their discretization errors): two patches,
/// under both kinematics, a patch ending at a clamp, the cantilever's root and
/// runs of slivers. In the nodal basis (and with the former merge below 5e-5)
/// they differed by up to 2.6e-4 (`eps / g^3` round-off; 1e-3 just above the merge).
#[test]
fn every_gap_agrees_with_the_refined_mesh() {
    type Case = (
        &'static str,
        fn(f64) -> Scenario,
        f64,
        fn(&[f64], &[f64]) -> f64,
    );
    let cases: [Case; 5] = [
        ("two patches", split, 0.1, rel),
        ("two patches, layerwise", |g| layerwise(split(g)), 0.1, rel),
        ("clamped end", clamped_end, 0.1, rel),
        ("cantilever root", cantilever_root, 0.1, rel),
        (
            "run of slivers",
            |g| chain(g, 5e-3 + g),
            0.05,
            rel_voltages_as_a_vector,
        ),
    ];
    for (name, at, largest, error) in cases {
        let mut worst = (0.0, 0.0);
        for g in gaps().into_iter().filter(|g| *g <= largest) {
            let (x, f) = (elements(&at(g), 10), elements(&at(g), 40));
            let e = error(&x, &f);
            assert!(e < 1e-8, "{name}, gap {g:e}: {e:.3e} from 40 elements");
            if e > worst.0 {
                worst = (e, g);
            }
        }
        println!("{name}: worst {:.2e} at gap {:e}", worst.0, worst.1);
    }
}

/// The sliver basis spans the nodal basis's space: where the slivers are long
/// enough for the nodal basis to be exact (coarse meshes make every element
/// below `SLIVER_FRACTION / elements` a sliver: gaps of 0.01 to 0.09, nodal
/// round-off `eps / g^3` at most 2e-10), the two give the same loss factors and
/// voltages, kinetic energy, sound power, displacements, sensor rows, far-field
/// transforms and natural frequencies, on slivers anchored inside the beam, at a
/// clamp (left and right), in runs, under both kinematics, at orders 3 and 8.
#[test]
fn sliver_basis_is_the_nodal_basis_where_that_is_exact() {
    let cases: [(&str, Layouts); 6] = [
        ("two patches", split),
        ("two patches, layerwise", |g| layerwise(split(g))),
        ("clamped end", clamped_end),
        ("cantilever root, layerwise", |g| {
            layerwise(cantilever_root(g))
        }),
        ("run of slivers", |g| chain(g, 0.03)),
        ("run at the clamp, layerwise", |g| {
            layerwise(chain_at_clamp(g, 0.03))
        }),
    ];
    let w = 2.0 * PI * FREQ_HZ;
    for (name, at) in cases {
        for (n, gap) in [(1, 0.02), (1, 0.06), (2, 0.012), (2, 0.03)] {
            for order in [3, 8] {
                let mut s = at(gap);
                s.discretization.order = order;
                let layout = Layout::new(s).unwrap();
                let (sb, nb) = (
                    FiniteElements::new(&layout, n).unwrap(),
                    FiniteElements::nodal_basis(&layout, n).unwrap(),
                );
                let label = format!("{name}, {n} elements, order {order}, gap {gap}");
                let slivers = sb.elements().iter().filter(|e| e.basis.is_some()).count();
                assert!(slivers >= 2, "{label}: no sliver basis");
                assert!(nb.elements().iter().all(|e| e.basis.is_none()));
                let (x, r) = (solve(&sb), solve(&nb));
                let e = rel(&x, &r);
                assert!(e < 2e-9, "{label}: {e:.3e} ({x:?} vs {r:?})");
                // The physical fields of one response, at the max-loss voltages.
                let v = max_loss(&{
                    let mut ws = nb.workspace();
                    nb.respond(w, &mut ws).unwrap();
                    nb.pencil(w, &mut ws)
                })
                .1;
                let field = |m: &FiniteElements| {
                    let mut ws = m.workspace();
                    m.respond(w, &mut ws).unwrap();
                    m.amplitudes(&ws, &v)
                };
                let (qs, qn) = (field(&sb), field(&nb));
                let scalar = |a: f64, b: f64, what: &str| {
                    assert!(
                        (a - b).abs() <= 2e-9 * b.abs(),
                        "{label}: {what} {a:e} vs {b:e}"
                    );
                };
                scalar(sb.kinetic_energy(w, &qs), nb.kinetic_energy(w, &qn), "KE");
                scalar(sb.sound_power(w, &qs), nb.sound_power(w, &qn), "power");
                let scale = (0..=20)
                    .map(|i| nb.displacement(&qn, i as f64 / 20.0).norm())
                    .fold(0.0, f64::max);
                let p = &layout.patches()[0];
                for xi in [0.1, p.start, 0.5 + 0.5 * gap, 0.5, 1.0 - 0.3 * gap, 0.97] {
                    let (a, b) = (sb.displacement(&qs, xi), nb.displacement(&qn, xi));
                    assert!(
                        (a - b).norm() <= 2e-9 * scale,
                        "{label}: w({xi}) {a} vs {b}"
                    );
                    let (c, c1) = sb.transverse_rows(xi);
                    let (_, d1) = nb.transverse_rows(xi);
                    let dot =
                        |c: &[f64], q: &[c64]| c.iter().zip(q).map(|(c, q)| c * q).sum::<c64>();
                    assert!(
                        (dot(&c, &qs) - a).norm() <= 1e-12 * scale,
                        "{label}: row at {xi}"
                    );
                    let (s1, n1) = (dot(&c1, &qs), dot(&d1, &qn));
                    assert!(
                        (s1 - n1).norm() <= 2e-8 * n1.norm().max(scale),
                        "{label}: slope row at {xi}: {s1} vs {n1}"
                    );
                }
                for kappa in [0.0, 3.0, 40.0] {
                    let (a, b) = (sb.transform_pair(&qs, kappa), nb.transform_pair(&qn, kappa));
                    let mut row = vec![c64::new(0.0, 0.0); sb.n_dof()];
                    sb.fourier_row(kappa, &mut row);
                    let by_row: c64 = row.iter().zip(&qs).map(|(r, q)| r * q).sum();
                    let gauss = sb.transform(&qs, kappa);
                    for (x, what) in [(a.0, "pair"), (by_row, "row"), (gauss, "Gauss")] {
                        assert!(
                            (x - b.0).norm() <= 2e-9 * scale,
                            "{label}: transform {what} at {kappa}: {x} vs {}",
                            b.0
                        );
                    }
                    assert!((a.1 - b.1).norm() <= 2e-9 * scale, "{label}: F(-kappa)");
                }
                if order == 8 {
                    let (fs, fnod) = (
                        sb.natural_frequencies(3).unwrap(),
                        nb.natural_frequencies(3).unwrap(),
                    );
                    assert!(rel(&fs, &fnod) < 1e-9, "{label}: {fs:?} vs {fnod:?}");
                }
            }
        }
    }
}

/// Against the assumed modes (40/40, an independent smooth basis with no mesh):
/// the same answers at every gap to their own convergence (measured 1e-4 on the
/// abutting patches), and the same change with the gap.
#[test]
fn two_patches_agree_with_the_assumed_modes() {
    for g in [1e-3, 6e-5, 1e-5, 1e-8, 1e-12] {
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
        cantilever_root,
        // |V| moves by 47 per unit of xi of the patch's root (physics).
        60.0,
    );
}

/// The mesh: breakpoints closer than the tolerance are one node, farther ones two;
/// the shortest patch accepted (1e-4) is never collapsed, even at 1 element, and
/// is a sliver there.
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
        let m = FiniteElements::new(&Layout::new(s.clone()).unwrap(), n.min(40)).unwrap();
        let short = m.elements().iter().find(|e| e.xi0 == 0.3).unwrap();
        assert_eq!(
            short.basis.is_some(),
            1.01e-4 < SLIVER_FRACTION / n.min(40) as f64
        );
        let x = solve(&m);
        assert!(x.iter().all(|v| v.is_finite() && *v > 0.0), "{x:?}");
    }
}
