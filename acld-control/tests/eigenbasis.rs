//! The closed-loop poles as a low-rank update of the open loop's eigenbasis against the
//! dense Hessenberg/QR of the closed-loop matrix: every pole, matched one to one, and
//! the stability verdict, over laws (displacement, rate, low-pass, rational controllers
//! of orders 1 to 6 and fitted ones, two patches with their own sensors), gains through
//! the stability boundary and both discretizations.

use acld_control::{ClosedLoop, Feedback, HostDamping, Rational, Sensor, Stability};
use acld_core::layout::Method;
use acld_core::{scenarios, Layout};
use num_complex::Complex64 as c64;

fn layout(name: &str, modes: bool, patches: Option<&[(f64, f64)]>) -> Layout {
    let mut s = scenarios::builtin(name).unwrap();
    if let Some(p) = patches {
        s = s.with_patch_extents(p).unwrap();
    }
    if modes {
        s.discretization.method = Method::Modes;
        s.modes.flexural = 12;
        s.modes.longitudinal = 12;
    }
    Layout::new(s).unwrap()
}

/// The largest distance of a one-to-one matching of `a` to `b` (each of `a`, largest
/// first, to the nearest unmatched of `b`), relative to `|b| + 1e-12 max |b|`.
fn matched(a: &[c64], b: &[c64]) -> f64 {
    assert_eq!(a.len(), b.len());
    let top = b.iter().fold(0.0f64, |m, l| m.max(l.norm()));
    let mut order: Vec<c64> = a.to_vec();
    order.sort_by(|x, y| y.norm().total_cmp(&x.norm()));
    let mut used = vec![false; b.len()];
    let mut worst = 0.0f64;
    for x in order {
        let (j, d) = b
            .iter()
            .enumerate()
            .filter(|(j, _)| !used[*j])
            .map(|(j, y)| (j, (x - y).norm()))
            .min_by(|p, q| p.1.total_cmp(&q.1))
            .unwrap();
        used[j] = true;
        worst = worst.max(d / (b[j].norm() + 1e-12 * top));
    }
    worst
}

fn check(name: &str, cl: &ClosedLoop, gains: &[f64]) {
    for &g in gains {
        assert!(
            cl.eigenvalues_structured(g),
            "{name} x{g}: the eigenbasis update fell back to the dense QR"
        );
        let fast = cl.eigenvalues(g).unwrap();
        let dense = cl.eigenvalues_dense(g).unwrap();
        let d = matched(&fast, &dense);
        eprintln!("{name} x{g}: {} poles, worst {d:.2e}", fast.len());
        assert!(d <= 1e-9, "{name} x{g}: a pole {d:e} from the dense QR's");
        let (a, b) = (Stability::of(fast), Stability::of(dense));
        assert_eq!(a.stable, b.stable, "{name} x{g}: the verdicts differ");
        assert_eq!(a.unstable, b.unstable, "{name} x{g}");
        let scale = b.rounding / acld_control::analysis::ROUNDING_SHARE;
        assert!(
            (a.max_real_part - b.max_real_part).abs() <= 1e-12 * scale,
            "{name} x{g}: largest real part {:e} against {:e}",
            a.max_real_part,
            b.max_real_part
        );
    }
}

#[test]
fn the_eigenbasis_update_gives_the_dense_poles_on_the_default_elements() {
    let cant = layout("paper-cantilever", false, None);
    // Displacement feedback from the tip: stable from -2.92e5 to +2.16e6 (issue 16).
    let cl = ClosedLoop::new(
        &cant,
        Feedback::common(1, Sensor::Point { xi: 1.0 }, 3e5, 0.0),
        HostDamping::Reject,
    )
    .unwrap();
    check("cantilever KP", &cl, &[0.0, 0.3, 1.0, 6.0, 8.0, -0.9, -1.1]);
    // Rate feedback from a point (unstable at any gain: spillover), with a low-pass.
    let mut fb = Feedback::common(1, Sensor::Point { xi: 1.0 }, 0.0, 40.0);
    check(
        "cantilever KD",
        &ClosedLoop::new(&cant, fb.clone(), HostDamping::Reject).unwrap(),
        &[0.5, 1.0, -1.0, 30.0],
    );
    fb.cutoff_hz = Some(1000.0);
    fb.loops[0].kp = 1e5;
    check(
        "cantilever PD, 1 kHz low-pass",
        &ClosedLoop::new(&cant, fb, HostDamping::Reject).unwrap(),
        &[1.0, 3.0],
    );
    // Collocated rate feedback on the extension (dissipative).
    check(
        "cantilever extension KD",
        &ClosedLoop::new(
            &cant,
            Feedback::common(1, Sensor::Extension { patch: 0 }, 0.0, -1e6),
            HostDamping::Reject,
        )
        .unwrap(),
        &[1.0, 10.0],
    );
}

#[test]
fn the_eigenbasis_update_gives_the_dense_poles_for_rational_and_multi_patch_laws() {
    // A rational controller (its own two states) on the simply supported beam.
    let ss = layout("paper-ss", false, None);
    let mut fb = Feedback::common(1, Sensor::Point { xi: 0.5 }, 0.0, 0.0);
    fb.loops[0].rational = Some(Rational {
        gain: -1e9,
        zeros: vec![c64::new(-100.0, 0.0)],
        poles: vec![
            c64::new(-2000.0, 0.0),
            c64::new(-3000.0, 1000.0),
            c64::new(-3000.0, -1000.0),
        ],
    });
    // Its poles and zeros near the plant's lowest (about 63 Hz and 281 Hz).
    let cl = ClosedLoop::new(&ss, fb, HostDamping::Reject).unwrap();
    check("ss rational", &cl, &[0.1, 1.0]);
    // Two patches, each its own sensor and gains (a rank-2 update), with a low-pass.
    let two = layout("paper-ss", false, Some(&[(0.05, 0.25), (0.55, 0.8)]));
    let mut fb = Feedback::common(2, Sensor::Point { xi: 0.3 }, -1e6, 0.0);
    fb.loops[1].sensor = Sensor::SlopeDifference { patch: 1 };
    fb.loops[1].kp = 3e3;
    fb.loops[1].kd = 0.5;
    check(
        "ss two patches",
        &ClosedLoop::new(&two, fb.clone(), HostDamping::Reject).unwrap(),
        &[0.5, 1.0, 4.0],
    );
    fb.cutoff_hz = Some(5000.0);
    check(
        "ss two patches, low-pass",
        &ClosedLoop::new(&two, fb, HostDamping::Reject).unwrap(),
        &[1.0],
    );
    // The assumed modes 12/12 (the paper's model).
    let modes = layout("paper-cantilever", true, None);
    check(
        "cantilever modes KP",
        &ClosedLoop::new(
            &modes,
            Feedback::common(1, Sensor::Point { xi: 1.0 }, 3e5, 0.0),
            HostDamping::Reject,
        )
        .unwrap(),
        &[1.0, 5.0],
    );
}

/// The classified poles (kinds from the eigenvectors' energy shares) from the
/// eigenbasis update against those from the dense QR's eigenvectors: the same kind for
/// every pole (matched by value) and the flexural share to 1e-6, and so the same
/// closed-loop modes.
#[test]
fn the_eigenbasis_update_classifies_the_poles_as_the_dense_qr() {
    let cant = layout("paper-cantilever", false, None);
    let mut pd = Feedback::common(1, Sensor::Point { xi: 1.0 }, 1e5, 40.0);
    pd.cutoff_hz = Some(1000.0);
    let two = layout("paper-ss", false, Some(&[(0.05, 0.25), (0.55, 0.8)]));
    let mut fb2 = Feedback::common(2, Sensor::Point { xi: 0.3 }, -1e6, 0.0);
    fb2.loops[1].sensor = Sensor::SlopeDifference { patch: 1 };
    fb2.loops[1].kd = 0.5;
    // A rational controller (its poles by the first two modes) behind a low-pass: the
    // loop states' part of each eigenvector from the resolvent of their block.
    let ss = layout("paper-ss", false, None);
    let mut rat = Feedback::common(1, Sensor::Point { xi: 0.5 }, 0.0, 0.0);
    rat.loops[0].rational = Some(rational(
        -5e8,
        &[c64::new(-30.0, 1700.0), c64::new(-200.0, 0.0)],
        &[
            c64::new(-11.0, 1751.0),
            c64::new(-20.0, 402.0),
            c64::new(-8000.0, 0.0),
        ],
    ));
    rat.cutoff_hz = Some(3000.0);
    for (name, cl, g) in [
        (
            "cantilever KP",
            ClosedLoop::new(
                &cant,
                Feedback::common(1, Sensor::Point { xi: 1.0 }, 3e5, 0.0),
                HostDamping::Reject,
            )
            .unwrap(),
            1.0,
        ),
        (
            "cantilever PD, low-pass",
            ClosedLoop::new(&cant, pd, HostDamping::Reject).unwrap(),
            1.0,
        ),
        (
            "ss two patches",
            ClosedLoop::new(&two, fb2, HostDamping::Reject).unwrap(),
            1.0,
        ),
        (
            "ss rational, low-pass",
            ClosedLoop::new(&ss, rat, HostDamping::Reject).unwrap(),
            1.0,
        ),
    ] {
        let fast = cl.poles(g).unwrap();
        let dense = cl.poles_dense(g).unwrap();
        assert_eq!(fast.len(), dense.len());
        let mut used = vec![false; dense.len()];
        let mut worst = 0.0f64;
        for p in &fast {
            let z = c64::new(p.re, p.im);
            let (j, _) = dense
                .iter()
                .enumerate()
                .filter(|(j, _)| !used[*j])
                .map(|(j, q)| (j, (c64::new(q.re, q.im) - z).norm()))
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .unwrap();
            used[j] = true;
            assert_eq!(
                p.kind, dense[j].kind,
                "{name}: pole {z} is {:?} by the dense QR",
                dense[j].kind
            );
            worst = worst.max((p.flexural_share - dense[j].flexural_share).abs());
        }
        eprintln!("{name}: flexural shares within {worst:.1e}");
        assert!(worst <= 1e-6, "{name}: flexural share {worst:e} off");
        let modes = cl.modes(g).unwrap();
        let reference: Vec<f64> = dense
            .iter()
            .filter(|p| p.kind == acld_control::PoleKind::Flexural)
            .map(|p| p.freq_hz())
            .collect();
        assert_eq!(modes.len(), reference.len(), "{name}");
        for (m, f) in modes.iter().zip(&reference) {
            assert!(
                (m.freq_hz - f).abs() <= 1e-9 * f,
                "{name}: {} Hz against {f}",
                m.freq_hz
            );
        }
    }
}

/// The fitted order-2 and order-4 controllers of `H*` (minimum kinetic energy, a point
/// sensor at mid-span of the simply supported beam, vector fitting over 10-1000 Hz; the
/// facade's tests/ideal_control.rs fits them): the order-4 one is the loop whose poles
/// the earlier update (the whole loop system diagonalized, the controller's modes
/// included) missed by up to 6e-4 relative. Against the dense QR of the cascade
/// realization and against the pole-residue block realization of `fit`.
#[test]
fn the_eigenbasis_update_gives_the_fitted_controllers_poles() {
    use acld_control::fit::{closed_loop_eigenvalues, PoleResidue};
    let mut sc = scenarios::builtin("paper-ss").unwrap();
    sc.modes.flexural = 6;
    sc.modes.longitudinal = 6;
    let ss = Layout::new(sc).unwrap();
    let sensor = Sensor::Point { xi: 0.5 };
    let fits = [
        PoleResidue {
            poles: vec![
                c64::new(-625.6286199145059, 0.0),
                c64::new(-1754.3029195768393, 0.0),
            ],
            residues: vec![
                c64::new(-1609258103.715542, 0.0),
                c64::new(1224279541.7724223, 0.0),
            ],
            direct: -20749.48703806946,
        },
        PoleResidue {
            poles: vec![
                c64::new(-225.45011742029394, 0.0),
                c64::new(-1290.400416687998, 0.0),
                c64::new(-315.4590738193761, 9646.110602715304),
            ],
            residues: vec![
                c64::new(22327298599.764168, 0.0),
                c64::new(-5937256635.393585, 0.0),
                c64::new(46164865832.233635, 1181662158781.9138),
            ],
            direct: 262819981.9712603,
        },
    ];
    let cascades = [
        Rational {
            gain: -20749.48703806946,
            zeros: vec![
                c64::new(-13518.3998453273, 0.0),
                c64::new(-7415.1740679149025, 0.0),
            ],
            poles: vec![
                c64::new(-625.6286199145059, 0.0),
                c64::new(-1754.3029195768393, 0.0),
            ],
        },
        Rational {
            gain: 262819981.9712603,
            zeros: vec![
                c64::new(-1237.5805088552902, 529.9263412954676),
                c64::new(-1237.5805088552902, -529.9263412954676),
                c64::new(-42.63698985766594, 2533.1047426713053),
                c64::new(-42.63698985766594, -2533.1047426713053),
            ],
            poles: vec![
                c64::new(-225.45011742029394, 0.0),
                c64::new(-1290.400416687998, 0.0),
                c64::new(-315.4590738193761, 9646.110602715304),
                c64::new(-315.4590738193761, -9646.110602715304),
            ],
        },
    ];
    let zero = ClosedLoop::new(
        &ss,
        Feedback::common(1, sensor, 0.0, 0.0),
        HostDamping::Reject,
    )
    .unwrap();
    for (fit, h) in fits.iter().zip(cascades) {
        let order = h.poles.len();
        let mut fb = Feedback::common(1, sensor, 0.0, 0.0);
        fb.loops[0].rational = Some(h);
        let cl = ClosedLoop::new(&ss, fb, HostDamping::Reject).unwrap();
        assert!(cl.eigenvalues_structured(1.0), "order {order}: fell back");
        let fast = cl.eigenvalues(1.0).unwrap();
        let dense = cl.eigenvalues_dense(1.0).unwrap();
        let other = closed_loop_eigenvalues(&zero, std::slice::from_ref(fit)).unwrap();
        // The two structured computations (this update; the pole-residue block
        // realization by the dense QR) agree to 1e-9 on every pole; the cascade's dense
        // QR agrees with them to 1e-9 except on the viscoelastic cluster near -1270
        // rad/s (poles 0.02 rad/s apart), where it is the one off (by up to 3e-8, as far
        // from both as they are from each other's 1e-10).
        let d_other = matched(&fast, &other);
        eprintln!("order {order}: update against the pole-residue realization {d_other:.2e}");
        assert!(
            d_other <= 1e-9,
            "order {order}: {d_other:e} from the pole-residue QR"
        );
        let mut used = vec![false; fast.len()];
        let mut used_o = vec![false; other.len()];
        let mut worst = 0.0f64;
        for x in &dense {
            let nearest = |v: &[c64], used: &mut [bool]| {
                let (j, d) = v
                    .iter()
                    .enumerate()
                    .filter(|(j, _)| !used[*j])
                    .map(|(j, y)| (j, (x - y).norm()))
                    .min_by(|p, q| p.1.total_cmp(&q.1))
                    .unwrap();
                used[j] = true;
                d / x.norm()
            };
            let (d, o) = (nearest(&fast, &mut used), nearest(&other, &mut used_o));
            if o <= 1e-9 {
                worst = worst.max(d);
                assert!(d <= 1e-9, "order {order}: {x} {d:e} from the dense QR");
            } else {
                // The dense QR off both: the update no farther from it than the other.
                assert!(
                    d <= 1.01 * o + 1e-10,
                    "order {order}: {x} {d:e} against {o:e}"
                );
            }
        }
        eprintln!("order {order}: update against the cascade's dense QR {worst:.2e}");
    }
}

/// `gain` times the product over `zeros` over the product over `poles`, conjugates
/// added for each complex entry.
fn rational(gain: f64, zeros: &[c64], poles: &[c64]) -> Rational {
    let both = |v: &[c64]| {
        v.iter()
            .flat_map(|z| {
                if z.im == 0.0 {
                    vec![*z]
                } else {
                    vec![*z, z.conj()]
                }
            })
            .collect::<Vec<_>>()
    };
    Rational {
        gain,
        zeros: both(zeros),
        poles: both(poles),
    }
}

/// Hand-written rational controllers of orders 1 to 6 whose poles and zeros sit near
/// the simply supported beam's lowest poles (-14.8+398.5i, -11.9+1749.5i,
/// -49.1+4261.0i, -29.2+6971.0i rad/s), a repeated pole, with and without a low-pass,
/// and two patches (a rational and a PD loop, and two rational loops), at gains of both
/// signs through the stability boundary: every pole matched to the dense QR's to 1e-9.
#[test]
fn the_eigenbasis_update_gives_the_dense_poles_for_rational_controllers_of_orders_1_to_6() {
    let ss = layout("paper-ss", false, None);
    let c = c64::new;
    let laws: Vec<(&str, Rational)> = vec![
        ("order 1", rational(-3e8, &[], &[c(-400.0, 0.0)])),
        (
            "order 2, a pair by the first mode",
            rational(-1e6, &[c(-100.0, 0.0)], &[c(-20.0, 402.0)]),
        ),
        (
            "order 2, a repeated pole",
            rational(-1e9, &[c(-500.0, 0.0)], &[c(-2000.0, 0.0), c(-2000.0, 0.0)]),
        ),
        (
            "order 3",
            rational(
                -2e6,
                &[c(-12.0, 1740.0)],
                &[c(-15.0, 1760.0), c(-3000.0, 0.0)],
            ),
        ),
        (
            "order 4",
            rational(
                -1e5,
                &[c(-10.0, 395.0), c(-60.0, 4200.0)],
                &[c(-14.0, 399.0), c(-50.0, 4270.0)],
            ),
        ),
        (
            "order 5",
            rational(
                -5e8,
                &[c(-30.0, 1700.0), c(-200.0, 0.0)],
                &[c(-11.0, 1751.0), c(-40.0, 6900.0), c(-8000.0, 0.0)],
            ),
        ),
        (
            "order 6",
            rational(
                -1e5,
                &[c(-14.0, 398.0), c(-12.0, 1749.0), c(-300.0, 0.0)],
                &[c(-15.0, 398.6), c(-11.5, 1750.0), c(-29.0, 6972.0)],
            ),
        ),
    ];
    for (name, h) in laws {
        let mut fb = Feedback::common(1, Sensor::Point { xi: 0.5 }, 0.0, 0.0);
        fb.loops[0].rational = Some(h);
        check(
            &format!("ss rational {name}"),
            &ClosedLoop::new(&ss, fb.clone(), HostDamping::Reject).unwrap(),
            &[0.01, 0.3, 1.0, 3.0, -0.5],
        );
        fb.cutoff_hz = Some(3000.0);
        check(
            &format!("ss rational {name}, low-pass"),
            &ClosedLoop::new(&ss, fb, HostDamping::Reject).unwrap(),
            &[1.0],
        );
    }
    // Two patches: a rational loop and a PD loop, then two rational loops.
    let two = layout("paper-ss", false, Some(&[(0.05, 0.25), (0.55, 0.8)]));
    let mut fb = Feedback::common(2, Sensor::Point { xi: 0.3 }, -1e6, 0.0);
    fb.loops[0].kp = 0.0;
    fb.loops[0].rational = Some(rational(-3e6, &[c(-100.0, 0.0)], &[c(-20.0, 402.0)]));
    fb.loops[1].sensor = Sensor::SlopeDifference { patch: 1 };
    fb.loops[1].kp = 3e3;
    fb.loops[1].kd = 0.5;
    check(
        "ss two patches, rational and PD",
        &ClosedLoop::new(&two, fb.clone(), HostDamping::Reject).unwrap(),
        &[0.5, 1.0, 4.0],
    );
    fb.loops[1].kp = 0.0;
    fb.loops[1].kd = 0.0;
    fb.loops[1].rational = Some(rational(
        4e6,
        &[c(-12.0, 1740.0)],
        &[c(-15.0, 1760.0), c(-3000.0, 0.0)],
    ));
    fb.cutoff_hz = Some(5000.0);
    check(
        "ss two rational patches, low-pass",
        &ClosedLoop::new(&two, fb, HostDamping::Reject).unwrap(),
        &[0.5, 1.0],
    );
}
