//! The two discretizations of the same energies, both refined, agree: the
//! finite elements at 320 elements and the assumed modes extrapolated from
//! 32, 64 and 128 modes (Richardson, rate measured: it gains 1.7-2.6x on the
//! max loss factor, not enough for 1e-6).

use acld_testkit::fe::{elements, modes, scenario, with_modes, Measures, Power, PAPER};

fn am_values(name: &str, n: usize, f: f64) -> Measures {
    Measures::modes(&modes(with_modes(scenario(name), n, n)), f, Power::Without)
}

/// The assumed modes at 32, 64 and 128 modes converge onto the finite elements
/// at 320 elements (their own mesh error is below 1e-7 here): every error falls
/// from 32 to 128 modes, and at 128 it is below 1.5e-5 in the passive loss
/// factor, 6e-5 in the max loss factor, 1e-5 in the complex voltage and 6e-5 in
/// the kinetic energy (measured worst: 1.0e-5, 5.4e-5, 6.4e-6, 5.0e-5). The
/// assumed modes converge too slowly (the patch ends' kinks) for the issue's
/// 1e-6 at the 128-mode cap, and Richardson extrapolation of 32/64/128 gains
/// 1.7-2.6x (`richardson_of_the_max_loss_factor_gains_but_stops_short_of_1e6`);
/// the finite elements carry the 1e-6 claims
/// (tests/fe.rs: meshes agree when refined).
#[test]
fn assumed_modes_refined_converge_onto_finite_elements() {
    let limits = [1.5e-5, 6e-5, 1e-5, 6e-5];
    for name in PAPER {
        let r = elements(scenario(name), 320);
        for f in [60.0, 250.0, 640.0] {
            let x = Measures::elements(&r, f, Power::Without);
            let err = |y: &Measures| y.relative_errors(&x);
            let e32 = err(&am_values(name, 32, f));
            let e128 = err(&am_values(name, 128, f));
            for q in 0..4 {
                assert!(
                    e128[q] < e32[q] && e128[q] < limits[q],
                    "{name} {f} Hz quantity {q}: 32 modes {:e}, 128 modes {:e}",
                    e32[q],
                    e128[q]
                );
            }
        }
    }
}

/// The assumed-mode limit from three counts `n` (any spacing) with the rate
/// measured: `a(N) = a + C N^-q`, `q` solved from the two differences by
/// bisection; `None` when the differences do not shrink monotonically (no rate).
fn richardson(n: [f64; 3], a: [f64; 3]) -> Option<(f64, f64)> {
    let (d1, d2) = (a[0] - a[1], a[1] - a[2]);
    let want = d1 / d2;
    if !(want.is_finite() && want > 1.0) {
        return None;
    }
    let ratio = |q: f64| (n[0].powf(-q) - n[1].powf(-q)) / (n[1].powf(-q) - n[2].powf(-q));
    let (mut lo, mut hi) = (1e-3, 30.0);
    if ratio(lo) > want || ratio(hi) < want {
        return None;
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if ratio(mid) < want {
            lo = mid
        } else {
            hi = mid
        }
    }
    let q = 0.5 * (lo + hi);
    let c = d2 / (n[1].powf(-q) - n[2].powf(-q));
    Some((a[2] - c * n[2].powf(-q), q))
}

/// Measurement (issue 15, item 5): how close a Richardson extrapolation of the
/// assumed modes (rate measured) comes to 320 elements. `cargo test --release -p
/// acld-core --test fe_agreement -- --ignored --nocapture`.
#[test]
#[ignore]
fn richardson_of_the_assumed_modes_against_the_elements() {
    for name in PAPER {
        let r = elements(scenario(name), 320);
        for f in [60.0, 250.0, 640.0] {
            let x = Measures::elements(&r, f, Power::Without);
            let counts = [32usize, 48, 64, 96, 128];
            let m: Vec<Measures> = counts.iter().map(|&n| am_values(name, n, f)).collect();
            let q = |y: &Measures| [y.passive, y.max, y.v_max.re, y.v_max.im, y.ke];
            let xs = q(&x);
            for (k, label) in ["passive", "max", "V.re", "V.im", "ke"].iter().enumerate() {
                let v: Vec<f64> = m.iter().map(|y| q(y)[k]).collect();
                let scale = if k == 2 || k == 3 {
                    x.v_max.norm()
                } else {
                    xs[k].abs()
                };
                let e = |a: f64| (a - xs[k]) / scale;
                let ex = |i: [usize; 3]| {
                    richardson(i.map(|j| counts[j] as f64), i.map(|j| v[j]))
                        .map_or("none".to_string(), |(a, q)| {
                            format!("{:+.1e} (q {q:.2})", e(a))
                        })
                };
                println!(
                    "{name} {f} {label}: errors {} | R 32/64/128 {} | R 64/96/128 {}",
                    v.iter()
                        .map(|a| format!("{:+.1e}", e(*a)))
                        .collect::<Vec<_>>()
                        .join(" "),
                    ex([0, 2, 4]),
                    ex([2, 3, 4]),
                );
            }
        }
    }
}

/// Issue 15, item 5, what Richardson reaches: extrapolating the max loss factor
/// from 32, 64 and 128 modes with the rate measured (q 2.6-2.9) comes closer to
/// 320 elements than 128 modes do, by 1.7-2.6x, at every paper beam and frequency
/// here, but reaches only 1e-6..2.8e-5, not the 1e-6: the rate is not
/// one power (it drifts from 32/64 to 64/128, the voltages' and the passive loss
/// factor's errors change sign; the table:
/// `richardson_of_the_assumed_modes_against_the_elements`).
#[test]
fn richardson_of_the_max_loss_factor_gains_but_stops_short_of_1e6() {
    for name in PAPER {
        let r = elements(scenario(name), 320);
        for f in [60.0, 250.0, 640.0] {
            let x = Measures::elements(&r, f, Power::Without).max;
            let v = [32, 64, 128].map(|n| am_values(name, n, f).max);
            let (a, q) = richardson([32.0, 64.0, 128.0], v).expect("a measured rate");
            let (e, e128) = ((a - x).abs() / x, (v[2] - x).abs() / x);
            assert!(
                e < 0.7 * e128 && e < 3e-5 && (2.0..3.5).contains(&q),
                "{name} {f} Hz: extrapolated {e:e} (q {q}), 128 modes {e128:e}"
            );
        }
    }
}
