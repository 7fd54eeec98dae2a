//! The far field of the finite elements (`acld_core::fe`, Eq. 25): the closed-form
//! per-element transforms of `w` and of its shape functions against high-order
//! Gauss sums of `w` itself, the element sound power against the assumed modes'
//! (both refined), and a point far above what the mesh resolves.

use acld_core::fe::{FiniteElements, MAX_ORDER};
use acld_core::quadrature::GaussLegendre;
use acld_core::{c64, Layout, Model};
use acld_testkit::fe::{
    db, elements, modes, scenario, with_modes, with_order, Measures, Power, PAPER,
};
use acld_testkit::Rng;
use std::f64::consts::PI;

/// `(int_0^1 w(a xi) e^{j kappa xi} dxi, int_0^1 |w| dxi)` by 24-point Gauss-Legendre
/// on panels of at most 1 rad of the exponential per element, `w` from
/// [`FiniteElements::displacement`] (the shape functions point by point: the
/// route the far field took before the closed forms).
fn gauss(m: &FiniteElements, q: &[c64], kappa: f64) -> (c64, f64) {
    let g = GaussLegendre::new(24);
    let (mut f, mut size) = (c64::new(0.0, 0.0), 0.0);
    for el in m.elements() {
        let len = el.xi1 - el.xi0;
        let panels = (kappa.abs() * len).ceil().max(1.0) as usize;
        for k in 0..panels {
            let (s0, s1) = (k as f64 / panels as f64, (k + 1) as f64 / panels as f64);
            for (&t, &wt) in g.nodes.iter().zip(&g.weights) {
                let xi = el.xi0 + len * (s0 + (s1 - s0) * 0.5 * (t + 1.0));
                let w = 0.5 * wt * (s1 - s0) * len;
                let v = m.displacement(q, xi);
                f += v * c64::from_polar(w, kappa * xi);
                size += w * v.norm();
            }
        }
    }
    (f, size)
}

/// The closed forms (`transform_pair`, and `fourier_row` summed against `q`) equal
/// the Gauss sums to 1e-12 of `int |w|` (which bounds `|F|`), for `kappa` from 0 to
/// 1e4 per beam length, at every element order 3..=8, on a loaded response and on
/// random dofs (which weight the bubbles fully), on meshes with unequal elements
/// (the patch ends are nodes).
#[test]
fn closed_form_transforms_match_high_order_gauss_sums() {
    let kappas = [
        0.0, 1e-3, 0.3, 1.0, 2.5, 7.0, 19.0, 40.0, 80.0, 160.0, 333.3, 1000.0, 3162.3, 1e4,
    ];
    let mut worst: f64 = 0.0;
    for name in ["paper-ss", "paper-cantilever"] {
        for p in 3..=MAX_ORDER {
            let m = elements(with_order(scenario(name), p), 10);
            let mut ws = m.workspace();
            m.respond(2.0 * PI * 700.0, &mut ws).unwrap();
            let loaded = m.amplitudes(&ws, &[c64::new(3.0, -1.0)]);
            let mut rng = Rng::new(p as u64);
            let random: Vec<c64> = (0..m.n_dof()).map(|_| rng.csquare(1e-6)).collect();
            let mut row = vec![c64::new(0.0, 0.0); m.n_dof()];
            for q in [&loaded, &random] {
                for kappa in kappas {
                    let (plus, minus) = m.transform_pair(q, kappa);
                    m.fourier_row(kappa, &mut row);
                    let rowed: c64 = row.iter().zip(q).map(|(r, q)| r * q).sum();
                    let (gp, size) = gauss(&m, q, kappa);
                    let (gm, _) = gauss(&m, q, -kappa);
                    let e = [(plus - gp), (minus - gm), (rowed - gp)]
                        .iter()
                        .map(|d| d.norm() / size)
                        .fold(0.0, f64::max);
                    worst = worst.max(e);
                    assert!(e < 1e-12, "{name} order {p} kappa {kappa}: {e:e}");
                }
            }
        }
    }
    eprintln!("closed form vs Gauss sums: worst {worst:.1e} of int |w|");
}

/// On a converged pair the elements' sound power, through their closed-form
/// transforms, equals the assumed modes' (through the modal transforms) on the
/// paper's beams: order 8 at 20 elements within 1e-5 dB of 40 elements (the
/// elements converged; measured at most 5e-9 dB), and within 0.002 dB (the issue's
/// goal) of 48/48 modes, a difference no more than twice the modes' own change from
/// 24/24, i.e. the modes' truncation (measured: at most 1.5e-3 dB, paper-clamped
/// 2 kHz, where 24/24 to 48/48 moves 1.2e-3 dB).
#[test]
fn element_sound_power_matches_refined_modes() {
    let power = |m: Measures| m.power.unwrap();
    for name in PAPER {
        let fe = elements(with_order(scenario(name), MAX_ORDER), 20);
        let fine = elements(with_order(scenario(name), MAX_ORDER), 40);
        let am = modes(with_modes(scenario(name), 48, 48));
        let coarse = modes(with_modes(scenario(name), 24, 24));
        for f in [60.0, 250.0, 640.0, 2000.0, 10_000.0] {
            let p = power(Measures::elements(&fe, f, Power::With));
            let pf = power(Measures::elements(&fine, f, Power::With));
            let pm = power(Measures::modes(&am, f, Power::With));
            let pc = power(Measures::modes(&coarse, f, Power::With));
            let (e_fe, e_am, e_modes) = (db(p, pf), db(p, pm), db(pc, pm));
            eprintln!(
                "{name} {f} Hz: 20 vs 40 elements {e_fe:.1e} dB, vs 48/48 modes {e_am:.1e} dB, modes 24 vs 48 {e_modes:.1e} dB"
            );
            assert!(e_fe < 1e-5, "{name} {f} Hz: elements 20 vs 40 {e_fe:e} dB");
            assert!(e_am < 2e-3, "{name} {f} Hz: vs modes {e_am:e} dB");
            assert!(
                e_am <= 2.0 * e_modes.max(1e-4),
                "{name} {f} Hz: {e_am:e} vs the modes' own {e_modes:e} dB"
            );
        }
    }
}

/// A default point at 5 MHz (the mesh resolves nothing there, but the far field's
/// cost no longer grows with the frequency): finite, positive sound power, equal
/// to the radiator's quadrature of the Gauss-sum transform.
#[test]
fn five_megahertz_sound_power_is_finite() {
    for name in PAPER {
        let model = Model::new(&Layout::new(scenario(name)).unwrap()).unwrap();
        let w = 2.0 * PI * 5e6;
        let mut ws = model.workspace();
        model.respond(w, &mut ws).unwrap();
        let mut q = vec![c64::new(0.0, 0.0); model.n_dof()];
        ws.response().amplitudes_into(&[c64::new(1.0, 0.0)], &mut q);
        let mut rws = model.radiation_workspace();
        model.prepare_radiation(w, &mut rws);
        let p = model.sound_power(&rws, &q);
        let fe = model.elements().unwrap();
        let direct = fe.sound_power(w, &q);
        let gauss = fe
            .radiator()
            .sound_power_profile(w, |kappa| gauss(fe, &q, kappa).0);
        eprintln!("{name}: {p:e} {direct:e} {gauss:e}");
        assert!(p.is_finite() && p > 0.0, "{name}: {p}");
        assert!((p / gauss - 1.0).abs() < 1e-9, "{name}: {p:e} vs {gauss:e}");
        assert!(
            (direct / gauss - 1.0).abs() < 1e-9,
            "{name}: {direct:e} vs {gauss:e}"
        );
    }
}
