//! The assembly's quadrature and its host-integral cache: the fast path
//! (10 Gauss points per panel, host integrals reused across layouts) against the
//! straightforward one (16 and 24 points per panel, everything built afresh).

use acld_core::assembly::HostIntegrals;
use acld_core::layout::ModeCounts;
use acld_core::scenarios::builtin;
use acld_core::{c64, Layout, Model, Scenario};
use faer::Mat;

fn scenario(name: &str, extents: &[(f64, f64)], n5: usize, n3: usize) -> Scenario {
    let mut s = builtin(name).unwrap().with_patch_extents(extents).unwrap();
    // On the assumed modes (the default is the elements since issue 15).
    s.discretization.method = acld_core::layout::Method::Modes;
    s.modes = ModeCounts {
        flexural: n5,
        longitudinal: n3,
    };
    s
}

fn layout(s: Scenario) -> Layout {
    Layout::new(s).expect("layout")
}

/// `max |a - b| / max |b|` over a matrix.
fn mat_gap(a: &Mat<f64>, b: &Mat<f64>) -> f64 {
    assert_eq!((a.nrows(), a.ncols()), (b.nrows(), b.ncols()));
    let (mut d, mut m) = (0.0f64, 0.0f64);
    for j in 0..b.ncols() {
        for i in 0..b.nrows() {
            d = d.max((a[(i, j)] - b[(i, j)]).abs());
            m = m.max(b[(i, j)].abs());
        }
    }
    if m > 0.0 {
        d / m
    } else {
        d
    }
}

fn vec_gap(a: &[c64], b: &[c64]) -> f64 {
    let d = a
        .iter()
        .zip(b)
        .map(|(x, y)| (x - y).norm())
        .fold(0.0, f64::max);
    let m = b.iter().map(|y| y.norm()).fold(0.0, f64::max);
    if m > 0.0 {
        d / m
    } else {
        d
    }
}

/// The largest relative gap over every frequency-independent matrix and vector.
fn gap(a: &Model, b: &Model) -> f64 {
    let mut g = mat_gap(a.mass(), b.mass())
        .max(mat_gap(a.stiffness(), b.stiffness()))
        .max(mat_gap(a.bending(), b.bending()))
        .max(vec_gap(a.load(), b.load()));
    for (x, y) in a.shear().iter().zip(b.shear()) {
        g = g.max(mat_gap(x, y));
    }
    for (x, y) in a.control_forces().iter().zip(b.control_forces()) {
        let d = x
            .iter()
            .zip(y)
            .map(|(p, q)| (p - q).abs())
            .fold(0.0, f64::max);
        let m = y.iter().map(|q| q.abs()).fold(0.0, f64::max);
        g = g.max(d / m);
    }
    g
}

fn cases() -> Vec<Scenario> {
    let mut v = Vec::new();
    for name in ["paper-ss", "paper-clamped", "validation"] {
        for extents in [
            vec![(0.3, 0.7)],
            vec![(0.0, 0.03)],
            vec![(0.1, 0.3), (0.62, 0.98)],
        ] {
            for (n5, n3) in [(12, 12), (40, 24)] {
                v.push(scenario(name, &extents, n5, n3));
            }
        }
    }
    // A point force on top of the pressure.
    let mut s = scenario("paper-ss", &[(0.2, 0.5)], 16, 8);
    s.excitation
        .point_forces
        .push(acld_core::layout::PointForce {
            at: 0.37,
            force: 2.0,
            phase_deg: 30.0,
        });
    v.push(s);
    v
}

/// 10 points per panel (the default) agree with 16 and 24 to 1e-12 of each matrix's
/// largest entry; 5 points do not (so the comparison can fail).
#[test]
fn quadrature_order_is_converged() {
    for s in cases() {
        let l = layout(s.clone());
        let fast = Model::new(&l).unwrap();
        for order in [16, 24] {
            let reference = Model::with_quadrature_order(&l, order).unwrap();
            let g = gap(&fast, &reference);
            assert!(
                g <= 1e-12,
                "{} {:?} N5 {} N3 {}: order 10 vs {order}: {g:e}",
                s.name,
                s.patches
                    .iter()
                    .map(|p| (p.start, p.end))
                    .collect::<Vec<_>>(),
                s.modes.flexural,
                s.modes.longitudinal
            );
        }
        let coarse = Model::with_quadrature_order(&l, 5).unwrap();
        let reference = Model::with_quadrature_order(&l, 16).unwrap();
        assert!(
            gap(&coarse, &reference) > 1e-12,
            "{}: order 5 too close",
            s.name
        );
    }
}

/// Host integrals built for one layout give, for another layout of the same beam,
/// exactly the model built afresh; host integrals of another beam are not used.
#[test]
fn host_integrals_are_reused_exactly() {
    for name in ["paper-ss", "paper-clamped", "validation"] {
        let first = layout(scenario(name, &[(0.3, 0.7)], 12, 12));
        let host = HostIntegrals::new(&first);
        assert!(host.fits(&first));
        for extents in [vec![(0.05, 0.25)], vec![(0.1, 0.3), (0.6, 0.8)]] {
            let l = layout(scenario(name, &extents, 12, 12));
            assert!(host.fits(&l));
            let cached = Model::with_host(&l, &host).unwrap();
            let fresh = Model::new(&l).unwrap();
            assert_eq!(gap(&cached, &fresh), 0.0, "{name} {extents:?}");
        }
        // Another beam thickness, pressure or N5: not this host's integrals.
        let mut thick = scenario(name, &[(0.3, 0.7)], 12, 12);
        thick.beam.thickness *= 1.5;
        let mut loud = scenario(name, &[(0.3, 0.7)], 12, 12);
        loud.excitation.pressure *= 2.0;
        for other in [thick, loud, scenario(name, &[(0.3, 0.7)], 14, 12)] {
            let l = layout(other);
            assert!(!host.fits(&l));
            let cached = Model::with_host(&l, &host).unwrap();
            let fresh = Model::new(&l).unwrap();
            assert_eq!(gap(&cached, &fresh), 0.0, "{name}: another beam");
        }
    }
}
