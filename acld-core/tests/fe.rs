//! The finite-element discretization (acld_core::fe) against closed forms, an
//! energy balance, its own mesh refinement, and the assumed modes refined.

use acld_core::fe::{band_solve, FiniteElements};
use acld_core::layout::PointForce;
use acld_core::{c64, Beam, Boundary, Layout, Model};
use acld_testkit::fe::{
    balance_loads, balance_voltage, elements, modes, power_balance, pre15, rel, scenario,
    with_modes, Measures, Power, FREQS, PAPER,
};
use faer::prelude::Solve;
use faer::Mat;
use std::f64::consts::PI;

/// Cubic elements on the paper scenario `name` (as before issue 15).
fn fe(name: &str, count: usize) -> FiniteElements {
    elements(pre15(scenario(name)), count)
}

/// The assumed modes at `n`/`n` on the paper scenario `name`.
fn am(name: &str, n: usize) -> Model {
    modes(with_modes(pre15(scenario(name)), n, n))
}

fn fe_measures(m: &FiniteElements, f: f64) -> Measures {
    Measures::elements(m, f, Power::With)
}

fn am_measures(m: &Model, f: f64) -> Measures {
    Measures::modes(m, f, Power::With)
}

/// Relative errors (loss factors, voltage) and dB errors (KE, sound power) of `x` against `r`.
fn errors(x: &Measures, r: &Measures) -> [f64; 5] {
    x.errors_with_power(r)
}

/// The bare beam's natural frequencies by finite elements converge onto
/// Euler-Bernoulli's closed form `beta_m^2 / (2 pi a^2) sqrt(EI / rho A)` as h^4:
/// at 80 elements within 3e-9 (beta_m / pi)^4 (or the round-off floor 1e-8), and 16x closer than at 40 elements
/// (observed order 3.7-4.3) wherever the error is above the round-off floor.
#[test]
fn bare_beam_natural_frequencies_are_euler_bernoulli() {
    for boundary in [
        Boundary::SimplySupported,
        Boundary::Clamped,
        Boundary::Cantilever,
    ] {
        let mut s = pre15(scenario("paper-ss"));
        s.beam = Beam::paper(boundary);
        s.patches.clear();
        let layout = Layout::new(s.clone()).unwrap();
        let m = FiniteElements::new(&layout, 80).unwrap();
        let coarse = FiniteElements::new(&layout, 40)
            .unwrap()
            .natural_frequencies(6)
            .unwrap();
        let betas = Model::new(&layout).unwrap();
        let got = m.natural_frequencies(6).unwrap();
        let ei = s.beam.youngs_modulus * s.beam.thickness.powi(3) / 12.0;
        let rho_a = s.beam.density * s.beam.thickness;
        for (i, f) in got.iter().enumerate() {
            let want = betas.modes().beta(i).powi(2) / (2.0 * PI * s.beam.length.powi(2))
                * (ei / rho_a).sqrt();
            let e = rel(*f, want);
            assert!(
                e < (3e-9 * (betas.modes().beta(i) / PI).powi(4)).max(1e-8),
                "{boundary:?} mode {}: {f} vs {want}",
                i + 1
            );
            if e > 1e-8 {
                let order = (rel(coarse[i], want) / e).log2();
                assert!(
                    (3.7..=4.3).contains(&order),
                    "{boundary:?} mode {}: order {order}",
                    i + 1
                );
            }
        }
    }
}

/// Input power (pressure, point force, piezo at any voltage) equals the power
/// dissipated in the viscoelastic layer and the host, to 1e-9.
#[test]
fn energy_balance_any_frequency_and_voltage() {
    for name in PAPER {
        let m = elements(balance_loads(pre15(scenario(name))), 24);
        let mut ws = m.workspace();
        for (i, f) in [3.0, 79.0, 420.0, 999.5, 5000.0].into_iter().enumerate() {
            let (pin, pd) = power_balance(&m, &mut ws, f, &balance_voltage(i));
            assert!(
                pd > 0.0 && rel(pin, pd) < 1e-9,
                "{name} {f} Hz: in {pin} out {pd}"
            );
        }
    }
}

/// The banded LU solves the same system as faer's dense LU, to round-off.
#[test]
fn band_solve_matches_dense_lu() {
    let m = fe("paper-cantilever", 40);
    let (n, half) = (m.n_dof(), m.half_bandwidth());
    let w2 = (2.0 * PI * 300.0f64).powi(2);
    let g = c64::new(7.0e5, 6.0e5);
    let entry = |i: usize, j: usize| {
        c64::new(m.stiffness.get(i, j) - w2 * m.mass.get(i, j), 0.0) + g * m.shear[0].get(i, j)
    };
    let dense = Mat::<c64>::from_fn(n, n, entry);
    let rhs: Vec<c64> = (0..n)
        .map(|i| m.load[i] + c64::new(0.0, m.control[0][i]))
        .collect();
    let mut z = vec![c64::new(0.0, 0.0); n * (3 * half + 1)];
    for i in 0..n {
        for j in i.saturating_sub(half)..(i + half + 1).min(n) {
            z[i * (3 * half + 1) + j + half - i] = entry(i, j);
        }
    }
    let mut x = rhs.clone();
    let (lo, hi) = band_solve(&mut z, n, half, &mut x, 1, &mut vec![0; n]);
    assert!(lo > 0.0 && hi.is_finite());
    let lu = dense.partial_piv_lu();
    let b = Mat::<c64>::from_fn(n, 1, |i, _| rhs[i]);
    let y = lu.solve(&b);
    let scale = (0..n).map(|i| y[(i, 0)].norm()).fold(0.0, f64::max);
    for i in 0..n {
        assert!(
            (x[i] - y[(i, 0)]).norm() < 1e-9 * scale,
            "row {i}: {} vs {}",
            x[i],
            y[(i, 0)]
        );
    }
}

/// With zero diagonals the banded LU must interchange rows (and fill in beyond
/// the band): it still matches faer's dense LU.
#[test]
fn band_solve_pivots() {
    let (n, half) = (23, 3);
    let entry = |i: usize, j: usize| {
        if i.abs_diff(j) > half || (i == j && i.is_multiple_of(2)) {
            c64::new(0.0, 0.0)
        } else {
            c64::new(
                ((3 * i + 7 * j) % 11) as f64 - 5.0,
                ((i * j) % 5) as f64 - 2.0,
            ) + 0.1
        }
    };
    let dense = Mat::<c64>::from_fn(n, n, entry);
    let w = 3 * half + 1;
    let mut z = vec![c64::new(0.0, 0.0); n * w];
    for i in 0..n {
        for j in i.saturating_sub(half)..(i + half + 1).min(n) {
            z[i * w + j + half - i] = entry(i, j);
        }
    }
    let rhs: Vec<c64> = (0..2 * n).map(|i| c64::new(i as f64, 1.0)).collect();
    let mut x = rhs.clone();
    band_solve(&mut z, n, half, &mut x, 2, &mut vec![0; n]);
    let y = dense
        .partial_piv_lu()
        .solve(Mat::<c64>::from_fn(n, 2, |i, c| rhs[2 * i + c]));
    for i in 0..n {
        for c in 0..2 {
            assert!(
                (x[2 * i + c] - y[(i, c)]).norm() < 1e-10 * (1.0 + y[(i, c)].norm()),
                "({i}, {c})"
            );
        }
    }
}

/// Mesh: patch ends and point forces are nodes; the piezo's force is equal and
/// opposite at the patch's two ends (`int u' dx` of each shape function).
#[test]
fn mesh_puts_patch_ends_and_forces_at_nodes() {
    let mut s = pre15(scenario("paper-clamped"));
    s.excitation.point_forces.push(PointForce {
        at: 0.4137,
        force: 1.0,
        phase_deg: 0.0,
    });
    let p = s.patches[0].clone();
    let m = elements(s, 17);
    for x in [p.start, p.end, 0.4137] {
        assert!(
            m.nodes().iter().any(|n| (n - x).abs() < 1e-12),
            "{x} is not a node"
        );
    }
    let g = &m.control[0];
    assert!(g.iter().sum::<f64>().abs() < 1e-12 * g.iter().map(|v| v.abs()).sum::<f64>());
    assert_eq!(g.iter().filter(|v| **v != 0.0).count(), 2);
    let h = m
        .nodes()
        .windows(2)
        .map(|w| w[1] - w[0])
        .fold(0.0, f64::max);
    assert!(h <= 1.0 / 17.0 + 1e-12);
}

/// Element convergence: the errors against 160 elements fall as h^4 (observed
/// order between 3.5 and 4.6 from 10 to 20 to 40 elements) for the loss factors
/// and the voltage, on every paper beam and frequency.
#[test]
#[allow(clippy::needless_range_loop)]
fn element_convergence_is_fourth_order() {
    for name in PAPER {
        let fine: Vec<Measures> = FREQS[..3]
            .iter()
            .map(|&f| fe_measures(&fe(name, 160), f))
            .collect();
        let seq: Vec<Vec<[f64; 5]>> = [10, 20, 40]
            .iter()
            .map(|&n| {
                let m = fe(name, n);
                FREQS[..3]
                    .iter()
                    .zip(&fine)
                    .map(|(&f, r)| errors(&fe_measures(&m, f), r))
                    .collect()
            })
            .collect();
        let mut checked = 0;
        for (fi, f) in FREQS[..3].iter().enumerate() {
            for q in 0..3 {
                let [e10, e20, e40] = [0, 1, 2].map(|n| seq[n][fi][q]);
                let orders = [(e10 / e20).log2(), (e20 / e40).log2()];
                // Only where the error is above the round-off floor (about 1e-6 at 160 elements).
                if e40 > 2e-6 {
                    checked += 1;
                    for o in orders {
                        assert!((3.5..=4.6).contains(&o), "{name} {f} Hz quantity {q}: orders {orders:?} ({e10:e} {e20:e} {e40:e})");
                    }
                }
            }
        }
        assert!(
            checked >= 3,
            "{name}: only {checked} errors above the floor"
        );
    }
}

/// Mesh convergence itself: 80 and 160 elements agree to 1e-5 in every measure
/// (KE and sound power to 1e-3 dB) up to 2 kHz on the paper's beams, and their
/// first three natural frequencies to 1e-6 (the truncation error of mode m grows as beta_m^4).
#[test]
fn meshes_agree_when_refined() {
    for name in PAPER {
        let (m80, m160) = (fe(name, 80), fe(name, 160));
        for f in FREQS {
            let e = errors(&fe_measures(&m80, f), &fe_measures(&m160, f));
            assert!(
                e[..3].iter().all(|e| *e < 1e-5) && e[3..].iter().all(|e| *e < 1e-3),
                "{name} {f} Hz: {e:?}"
            );
        }
        let (f80, f160) = (
            m80.natural_frequencies(3).unwrap(),
            m160.natural_frequencies(3).unwrap(),
        );
        for (a, b) in f80.iter().zip(&f160) {
            assert!(rel(*a, *b) < 1e-6, "{name}: {a} vs {b}");
        }
    }
}

/// Two independent discretizations of the same energies: the assumed modes at
/// 12, 24, 48 converge onto the finite elements (160 elements), 48 closer
/// than 12 and than 24 in the loss factors and the voltage (unless already below 1e-5), and at 48/48 they agree within the stated error of
/// the assumed modes (5e-4 on the max loss factor, 1e-4 on the passive loss
/// factor, 3e-4 on the complex voltage, 2e-3 dB on KE and sound power, 1e-5 on
/// natural frequencies).
#[test]
fn assumed_modes_converge_onto_finite_elements() {
    for name in PAPER {
        let r = fe(name, 160);
        let (m12, m24, m48) = (am(name, 12), am(name, 24), am(name, 48));
        for f in [60.0, 160.0, 250.0, 430.0, 640.0] {
            let rf = fe_measures(&r, f);
            let e: Vec<[f64; 5]> = [&m12, &m24, &m48]
                .iter()
                .map(|m| errors(&am_measures(m, f), &rf))
                .collect();
            // The assumed modes converge unevenly: below these a doubling may not help.
            let floor = [1e-5, 1e-5, 1e-5];
            for q in 0..3 {
                assert!(
                    e[2][q] < floor[q] || (e[2][q] < e[0][q] && e[2][q] < e[1][q]),
                    "{name} {f} Hz quantity {q}: {:?}",
                    e
                );
            }
            let limits = [1e-4, 5e-4, 3e-4, 2e-3, 2e-3];
            for q in 0..5 {
                assert!(
                    e[2][q] < limits[q],
                    "{name} {f} Hz quantity {q}: 48/48 {:e} above {:e}",
                    e[2][q],
                    limits[q]
                );
            }
        }
        let fa = m48.natural_frequencies(4).unwrap();
        let ff = r.natural_frequencies(4).unwrap();
        for (a, b) in fa.iter().zip(&ff) {
            assert!(rel(a.freq_hz, *b) < 1e-5, "{name}: {} vs {b}", a.freq_hz);
        }
    }
}
