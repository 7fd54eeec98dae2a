//! Several loops: the characteristic loci of the loop transfer matrix against the
//! scalar loop (one shared sensor) and against the closed-loop poles (a sensor per
//! patch) across a gain sweep.

use acld_control::loci::loci_nyquist_count;
use acld_control::{ClosedLoop, Feedback, HostDamping, PatchLoop, Sensor, Stability};
use acld_core::layout::Method;
use acld_core::{scenarios, Layout};

/// paper-ss with two patches, copies of its first, at 0.1-0.3 and 0.55-0.8.
fn two_patches(method: Method) -> Layout {
    let mut s = scenarios::builtin("paper-ss").unwrap();
    s.discretization.method = method;
    let first = s.patches[0].clone();
    s.patches = [(0.1, 0.3), (0.55, 0.8)]
        .iter()
        .map(|&(a, b)| {
            let mut p = first.clone();
            p.start = a;
            p.end = b;
            p
        })
        .collect();
    Layout::new(s).unwrap()
}

fn law(sensors: [Sensor; 2], kp: f64, kd: f64) -> Feedback {
    Feedback {
        loops: sensors
            .iter()
            .map(|&sensor| PatchLoop {
                sensor,
                kp,
                kd,
                rational: None,
            })
            .collect(),
        cutoff_hz: None,
    }
}

#[test]
fn one_shared_sensor_gives_the_scalar_loops_margins() {
    // Both patches fed from w(0.5): L has rank one, its nonzero locus is the scalar L.
    let layout = two_patches(Method::Modes);
    let s = Sensor::Point { xi: 0.5 };
    for kp in [-1.2e6, 4e5] {
        let cl = ClosedLoop::new(&layout, law([s, s], kp, 0.0), HostDamping::Reject).unwrap();
        let scalar = cl.margins().unwrap();
        let loci = cl.margins_of_loci().unwrap();
        eprintln!("KP {kp:e}: scalar {scalar:?}\n loci {loci:?}");
        assert!(scalar.gain_margin_db.is_some(), "a test with a crossing");
        let close = |a: Option<f64>, b: Option<f64>| match (a, b) {
            (Some(a), Some(b)) => (a - b).abs() < 1e-6 * (1.0 + a.abs()),
            (None, None) => true,
            _ => false,
        };
        assert!(close(scalar.gain_margin_db, loci.gain_margin_db), "KP {kp}");
        assert!(
            close(scalar.phase_margin_deg, loci.phase_margin_deg),
            "KP {kp}"
        );
        assert_eq!(scalar.nyquist_unstable, loci.nyquist_unstable);
        assert_eq!(
            scalar.resolved_nyquist_unstable,
            loci.resolved_nyquist_unstable
        );
    }
}

/// The unstable closed-loop poles of the law times `g` (every pole: the Nyquist count
/// over the whole curve counts them all).
fn unstable(cl: &ClosedLoop, g: f64) -> i64 {
    Stability::of(cl.eigenvalues(g).unwrap()).unstable as i64
}

#[test]
fn a_sensor_per_patch_margins_match_the_poles_across_a_gain_sweep() {
    // Each patch fed from w at its own centre (non-collocated: a finite gain margin).
    let sensors = [Sensor::Point { xi: 0.2 }, Sensor::Point { xi: 0.675 }];
    for method in [Method::Modes, Method::Elements] {
        let layout = two_patches(method);
        for kp in [-1.2e6, 5e5] {
            let cl = ClosedLoop::new(&layout, law(sensors, kp, 0.0), HostDamping::Reject).unwrap();
            let m = cl.margins_of_loci().unwrap();
            eprintln!("{method:?} KP {kp:e}: {m:?}");
            assert_eq!(m.nyquist_unstable, unstable(&cl, 1.0), "{method:?} KP {kp}");
            // The generalized Nyquist count equals the poles' from 1/100 to 3 times the
            // factor of the gain margin, away from the factors where a locus meets -1/g.
            let gm = m
                .gain_margin_db
                .expect("a crossing of the negative real axis");
            let k = 10f64.powf(gm / 20.0);
            let (lo, hi) = ((k.min(1.0) / 100.0).log10(), (3.0 * k.max(1.0)).log10());
            // The elements' mesh modes (undamped, eta_b = 0) sit on the axis to rounding,
            // where the pole rule and the indented contour may count them apart: the
            // sweep on the assumed modes, every pole counted.
            let verdict = |g: f64| match method {
                Method::Modes => unstable(&cl, g),
                _ => cl.band_stability(g).unwrap().unstable as i64,
            };
            if method == Method::Modes {
                let loci = cl.characteristic_loci().unwrap();
                sweep(&cl, &loci, lo, hi, m.open_loop_unstable, kp);
            }
            // The gain margin (resolved crossings): the verdict of the resolved poles
            // changes across the factor it names, and not before.
            let (inside, outside) = if k > 1.0 {
                (k / 1.01, k * 1.01)
            } else {
                (k * 1.01, k / 1.01)
            };
            assert_eq!(verdict(inside), verdict(1.0), "{method:?} KP {kp}");
            assert_ne!(verdict(outside), verdict(1.0), "{method:?} KP {kp}");
        }
    }
}

/// The generalized Nyquist count of `loci` against the poles at 41 factors from
/// `10^lo` to `10^hi`, away from the factors where a locus meets -1/g; the sweep
/// must cross a boundary.
fn sweep(
    cl: &ClosedLoop,
    loci: &[(f64, Vec<num_complex::Complex64>)],
    lo: f64,
    hi: f64,
    p: usize,
    kp: f64,
) {
    let mut changes = 0;
    let mut last = None;
    for i in 0..=40 {
        let g = 10f64.powf(lo + (hi - lo) * i as f64 / 40.0);
        let poles = unstable(cl, g);
        let z = loci_nyquist_count(loci, g, p);
        let near_boundary = loci.iter().any(|(_, ls)| {
            ls.iter()
                .any(|l| l.re < 0.0 && (l.im * g).abs() < 0.02 && ((-l.re * g) - 1.0).abs() < 0.03)
        });
        if !near_boundary {
            assert_eq!(z, poles, "KP {kp} factor {g}");
        }
        if last.is_some_and(|p| p != poles) {
            changes += 1;
        }
        last = Some(poles);
    }
    assert!(changes > 0, "the sweep crosses a stability boundary");
}
