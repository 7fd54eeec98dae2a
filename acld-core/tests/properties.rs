//! Robustness of acld-core: every validation error path with its message, the
//! library constructors, numerical edge cases (singular dynamic stiffness, singular
//! reference form, extreme frequencies), and proptest properties (energy balance,
//! patch order, Eq. 24 finite everywhere).

use acld_core::layout::{PointForce, MAX_MODES, MAX_PATCHES, MAX_POINT_FORCES};
use acld_core::viscoelastic::{ConstantModulus, ModulusModel, PaperEq24, ShearModulus};
use acld_core::{c64, scenarios, AcldError, Layout, Model, Patch, Scenario};
use proptest::prelude::*;
use std::f64::consts::PI;

/// The scenario as these tests were written for it: the assumed modes, and cubic
/// elements where `FiniteElements` is built on it (the defaults before issue 15).
fn pre15(mut s: acld_core::Scenario) -> acld_core::Scenario {
    s.discretization.method = acld_core::layout::Method::Modes;
    s.discretization.order = 3;
    s
}

fn base() -> Scenario {
    pre15(scenarios::builtin("paper-ss").unwrap())
}

fn small(mut s: Scenario) -> Scenario {
    s.modes.flexural = 6;
    s.modes.longitudinal = 4;
    s
}

/// The message of `Layout::new` on `base()` mutated by `mutate`.
fn message(mutate: impl Fn(&mut Scenario)) -> String {
    let mut s = base();
    mutate(&mut s);
    match Layout::new(s) {
        Ok(_) => panic!("accepted"),
        Err(e) => e.to_string(),
    }
}

/// Each case: the mutation, the field it names, the value shown, a piece of the allowed range.
#[test]
fn every_field_is_checked_with_field_value_and_range() {
    type Case = (
        Box<dyn Fn(&mut Scenario)>,
        &'static str,
        &'static str,
        &'static str,
    );
    let cases: Vec<Case> = vec![
        (
            Box::new(|s| s.beam.length = 0.0),
            "beam.length",
            "= 0;",
            "> 0",
        ),
        (
            Box::new(|s| s.beam.length = 11.0),
            "beam.length",
            "= 11;",
            "1e1 m",
        ),
        (
            Box::new(|s| s.beam.width = f64::NAN),
            "beam.width",
            "NaN",
            "> 0",
        ),
        (
            Box::new(|s| s.beam.width = f64::INFINITY),
            "beam.width",
            "inf",
            "finite",
        ),
        (
            Box::new(|s| s.beam.thickness = -2e-3),
            "beam.thickness",
            "-0.002",
            "> 0",
        ),
        (
            Box::new(|s| s.beam.thickness = 1e-12),
            "beam.thickness",
            "1e-12",
            "1e-9",
        ),
        (
            Box::new(|s| s.beam.youngs_modulus = 0.0),
            "beam.youngs_modulus",
            "0",
            "Pa",
        ),
        (
            Box::new(|s| s.beam.youngs_modulus = 1e20),
            "beam.youngs_modulus",
            "1e20",
            "1e13",
        ),
        (
            Box::new(|s| s.beam.density = -1.0),
            "beam.density",
            "-1",
            "kg/m^3",
        ),
        (
            Box::new(|s| s.beam.loss_factor = -0.1),
            "beam.loss_factor",
            "-0.1",
            ">= 0",
        ),
        (
            Box::new(|s| s.beam.loss_factor = 1e3),
            "beam.loss_factor",
            "1000",
            "at most 1e2",
        ),
        (
            Box::new(|s| s.patches[0].start = -0.1),
            "patch[1].start",
            "-0.1",
            "0 <= xi <= 1",
        ),
        (
            Box::new(|s| s.patches[0].end = 1.5),
            "patch[1].end",
            "1.5",
            "0 <= xi <= 1",
        ),
        (
            Box::new(|s| s.patches[0].end = f64::NAN),
            "patch[1].end",
            "NaN",
            "0 <= xi <= 1",
        ),
        (
            Box::new(|s| s.patches[0].end = 0.3),
            "patch[1].end",
            "0.3",
            "> patch[1].start",
        ),
        (
            Box::new(|s| s.patches[0].end = 0.2),
            "patch[1].end",
            "0.2",
            "> patch[1].start",
        ),
        (
            Box::new(|s| s.patches[0].end = 0.30001),
            "patch[1].end",
            "0.30001",
            "at least 1e-4",
        ),
        (
            Box::new(|s| s.patches[0].viscoelastic.thickness = 0.0),
            "patch[1].viscoelastic.thickness",
            "= 0;",
            "> 0",
        ),
        (
            Box::new(|s| s.patches[0].viscoelastic.density = f64::NAN),
            "patch[1].viscoelastic.density",
            "NaN",
            "> 0",
        ),
        (
            Box::new(|s| {
                s.patches[0].viscoelastic.modulus = ModulusModel::PaperEq24(PaperEq24 {
                    kappa: -5e5,
                    ..PaperEq24::ISD112
                })
            }),
            "patch[1].viscoelastic.modulus.kappa",
            "-500000",
            "> 0",
        ),
        (
            Box::new(|s| {
                s.patches[0].viscoelastic.modulus = ModulusModel::PaperEq24(PaperEq24 {
                    alpha: -1.0,
                    ..PaperEq24::ISD112
                })
            }),
            "patch[1].viscoelastic.modulus.alpha",
            "-1",
            ">= 0",
        ),
        (
            Box::new(|s| {
                s.patches[0].viscoelastic.modulus = ModulusModel::PaperEq24(PaperEq24 {
                    zeta: 0.0,
                    ..PaperEq24::ISD112
                })
            }),
            "patch[1].viscoelastic.modulus.zeta",
            "0",
            "> 0",
        ),
        (
            Box::new(|s| {
                s.patches[0].viscoelastic.modulus = ModulusModel::PaperEq24(PaperEq24 {
                    omega_hat: f64::INFINITY,
                    ..PaperEq24::ISD112
                })
            }),
            "patch[1].viscoelastic.modulus.omega_hat",
            "inf",
            "rad/s",
        ),
        (
            Box::new(|s| {
                s.patches[0].viscoelastic.modulus = ModulusModel::Constant(ConstantModulus {
                    storage: 0.0,
                    loss_factor: 0.5,
                })
            }),
            "patch[1].viscoelastic.modulus.storage",
            "0",
            "> 0",
        ),
        (
            Box::new(|s| {
                s.patches[0].viscoelastic.modulus = ModulusModel::Constant(ConstantModulus {
                    storage: 1e6,
                    loss_factor: -0.5,
                })
            }),
            "patch[1].viscoelastic.modulus.loss_factor",
            "-0.5",
            ">= 0",
        ),
        (
            Box::new(|s| s.patches[0].piezo.thickness = -1.0),
            "patch[1].piezo.thickness",
            "-1",
            "> 0",
        ),
        (
            Box::new(|s| s.patches[0].piezo.youngs_modulus = f64::NAN),
            "patch[1].piezo.youngs_modulus",
            "NaN",
            "> 0",
        ),
        (
            Box::new(|s| s.patches[0].piezo.density = 0.0),
            "patch[1].piezo.density",
            "0",
            "> 0",
        ),
        (
            Box::new(|s| s.patches[0].piezo.d31 = 0.0),
            "patch[1].piezo.d31",
            "0",
            "non-zero",
        ),
        (
            Box::new(|s| s.patches[0].piezo.d31 = 1.0),
            "patch[1].piezo.d31",
            "1",
            "1e-6",
        ),
        (
            Box::new(|s| s.patches[0].max_voltage = Some(-1.0)),
            "patch[1].max_voltage",
            "-1",
            ">= 0 V",
        ),
        (
            Box::new(|s| s.patches[0].max_voltage = Some(f64::NAN)),
            "patch[1].max_voltage",
            "NaN",
            ">= 0 V",
        ),
        (
            Box::new(|s| s.patches[0].max_voltage = Some(1e12)),
            "patch[1].max_voltage",
            "1e12",
            "at most 1e9 V",
        ),
        (
            Box::new(|s| s.patches = vec![Patch::paper(0.1, 0.5), Patch::paper(0.4, 0.9)]),
            "patch[2].start",
            "0.4",
            "must not overlap",
        ),
        (
            // Overlap is found whatever the order the patches are given in.
            Box::new(|s| s.patches = vec![Patch::paper(0.4, 0.9), Patch::paper(0.1, 0.5)]),
            "patch[1].start",
            "0.4",
            "must not overlap",
        ),
        (
            Box::new(|s| {
                s.patches = (0..=MAX_PATCHES)
                    .map(|k| Patch::paper(k as f64 * 0.05, k as f64 * 0.05 + 0.01))
                    .collect()
            }),
            "`patch`",
            "17",
            "at most 16 patches",
        ),
        (
            Box::new(|s| s.excitation.pressure = f64::NAN),
            "excitation.pressure",
            "NaN",
            "finite",
        ),
        (
            Box::new(|s| s.excitation.pressure = 1e12),
            "excitation.pressure",
            "1e12",
            "1e9",
        ),
        (
            Box::new(|s| s.excitation.pressure = 1e-308),
            "excitation.pressure",
            "1e-308",
            "0 or a finite number with 1e-9 <= |value|",
        ),
        (
            Box::new(|s| s.excitation.pressure = 0.0),
            "`excitation`",
            "pressure = 0",
            "non-zero pressure or at least one non-zero point force",
        ),
        (
            Box::new(|s| {
                s.excitation.pressure = 0.0;
                s.excitation.point_forces = vec![PointForce {
                    at: 0.5,
                    force: 0.0,
                    phase_deg: 0.0,
                }];
            }),
            "`excitation`",
            "no non-zero point force",
            "non-zero",
        ),
        (
            Box::new(|s| {
                s.excitation.point_forces = vec![PointForce {
                    at: 1.01,
                    force: 1.0,
                    phase_deg: 0.0,
                }]
            }),
            "excitation.point_force[0].at",
            "1.01",
            "0 <= xi <= 1",
        ),
        (
            Box::new(|s| {
                s.excitation.point_forces = vec![PointForce {
                    at: 0.5,
                    force: f64::INFINITY,
                    phase_deg: 0.0,
                }]
            }),
            "excitation.point_force[0].force",
            "inf",
            "finite",
        ),
        (
            Box::new(|s| {
                s.excitation.point_forces = vec![PointForce {
                    at: 0.5,
                    force: 1.0,
                    phase_deg: f64::NAN,
                }]
            }),
            "excitation.point_force[0].phase_deg",
            "NaN",
            "finite",
        ),
        (
            Box::new(|s| {
                s.excitation.point_forces = vec![
                    PointForce {
                        at: 0.5,
                        force: 1.0,
                        phase_deg: 0.0,
                    };
                    MAX_POINT_FORCES + 1
                ]
            }),
            "excitation.point_force",
            "65 forces",
            "at most 64",
        ),
        (
            Box::new(|s| s.modes.flexural = 0),
            "modes.flexural",
            "0",
            "from 1 to 128",
        ),
        (
            Box::new(|s| s.modes.flexural = MAX_MODES + 1),
            "modes.flexural",
            "129",
            "from 1 to 128",
        ),
        (
            Box::new(|s| s.modes.longitudinal = 0),
            "modes.longitudinal",
            "0",
            "from 1 to 128",
        ),
        (
            Box::new(|s| s.modes.longitudinal = usize::MAX),
            "modes.longitudinal",
            "18446744073709551615",
            "from 1 to 128",
        ),
        (Box::new(|s| s.air.density = 0.0), "air.density", "0", "> 0"),
        (
            Box::new(|s| s.air.sound_speed = 1.0),
            "air.sound_speed",
            "1",
            "1e2",
        ),
        (
            Box::new(|s| s.sweep.from_hz = 0.0),
            "sweep.from_hz",
            "0",
            "> 0",
        ),
        (
            Box::new(|s| s.sweep.from_hz = -5.0),
            "sweep.from_hz",
            "-5",
            "Hz",
        ),
        (
            Box::new(|s| s.sweep.to_hz = f64::NAN),
            "sweep.to_hz",
            "NaN",
            "> 0",
        ),
        (
            Box::new(|s| s.sweep.to_hz = 1e9),
            "sweep.to_hz",
            "1e9",
            "1e7 Hz",
        ),
        (
            Box::new(|s| s.sweep.step_hz = 0.0),
            "sweep.step_hz",
            "0",
            "> 0",
        ),
        (
            Box::new(|s| {
                s.sweep.from_hz = 500.0;
                s.sweep.to_hz = 100.0;
            }),
            "sweep.to_hz",
            "100",
            ">= sweep.from_hz = 500",
        ),
    ];
    for (mutate, field, value, allowed) in &cases {
        let m = message(mutate);
        assert!(
            m.contains(field) && m.contains(value) && m.contains(allowed) && m.contains("allowed:"),
            "expected field `{field}`, value `{value}`, range `{allowed}` in: {m}"
        );
    }
}

/// Edge values that are valid: a voltage limit of exactly 0 (the patch is held at
/// V = 0), patches that touch, a patch over the whole beam, a zero pressure with a
/// point force, the range bounds themselves.
#[test]
fn boundary_values_are_accepted() {
    let ok = |mutate: &dyn Fn(&mut Scenario)| {
        let mut s = base();
        mutate(&mut s);
        Layout::new(s).unwrap_or_else(|e| panic!("{e}"));
    };
    ok(&|s| s.patches[0].max_voltage = Some(0.0));
    ok(&|s| s.patches = vec![Patch::paper(0.0, 0.5), Patch::paper(0.5, 1.0)]);
    ok(&|s| s.patches = vec![Patch::paper(0.0, 1.0)]);
    ok(&|s| {
        s.excitation.pressure = 0.0;
        s.excitation.point_forces = vec![PointForce {
            at: 1.0,
            force: -2.0,
            phase_deg: 90.0,
        }];
    });
    ok(&|s| s.modes.flexural = MAX_MODES);
    ok(&|s| {
        s.sweep.from_hz = 80.0;
        s.sweep.to_hz = 80.0;
    });
    ok(&|s| s.beam.length = 10.0);
    ok(&|s| s.patches.clear());
}

/// Unknown names and malformed TOML: the message says what was written, what is
/// allowed, and where (line and column).
#[test]
fn unknown_names_and_syntax_errors_are_located() {
    let text = scenarios::toml_text("paper-ss").unwrap();
    let parse = |t: String| Scenario::from_toml_str(&t).unwrap_err().to_string();
    let e = parse(text.replace("\"simply-supported\"", "\"hinged\""));
    assert!(
        e.contains("hinged") && e.contains("cantilever") && e.contains("line 6"),
        "{e}"
    );
    let e = parse(text.replace("\"paper-eq24\"", "\"maxwell\""));
    assert!(e.contains("maxwell") && e.contains("constant"), "{e}");
    let e = parse(text.replace("thickness = 0.002286", "thickness = 0.002286.5"));
    assert!(e.contains("line 9") && e.contains("column"), "{e}");
    // The builtin files follow the default (no [modes] since issue 15): add one.
    let with_modes = format!("{text}\n[modes]\nflexural = 12\nlongitudinal = 12\n");
    let e = parse(with_modes.replace("flexural = 12", "flexural = -3"));
    assert!(e.contains("flexural") && e.contains("line"), "{e}");
    let e = parse(with_modes.replace("flexural = 12", "flexural = 2.5"));
    assert!(e.contains("flexural"), "{e}");
    let e = parse(text.replace("[sweep]", "[sweeep]"));
    assert!(e.contains("sweeep"), "{e}");
    let e = parse(text.replace("length = 0.261", "length = \"long\""));
    assert!(e.contains("length") && e.contains("line 7"), "{e}");
    assert!(parse(String::new()).contains("beam"));
    let e = scenarios::builtin("paper_ss").unwrap_err().to_string();
    assert!(e.contains("paper_ss") && e.contains("paper-ss"), "{e}");
}

/// The library constructors validate too.
#[test]
fn constructors_return_errors() {
    assert!(ConstantModulus::new(1e6, 0.3).is_ok());
    let e = ConstantModulus::new(f64::NAN, 0.3).unwrap_err().to_string();
    assert!(e.contains("modulus.storage") && e.contains("NaN"), "{e}");
    let e = ConstantModulus::new(1e6, -1.0).unwrap_err().to_string();
    assert!(e.contains("modulus.loss_factor"), "{e}");
    assert_eq!(
        PaperEq24::new(5e5, 6.0, 4.0, 1e4).unwrap(),
        PaperEq24::ISD112
    );
    let e = PaperEq24::new(5e5, 6.0, 4.0, 0.0).unwrap_err().to_string();
    assert!(e.contains("modulus.omega_hat"), "{e}");
    // A scenario that does not validate never reaches Model::new: only a Layout can.
    let mut s = base();
    s.beam.density = 0.0;
    assert!(matches!(
        Layout::new(s),
        Err(AcldError::InvalidInput { field, .. }) if field == "beam.density"
    ));
    let e = base()
        .with_patch_extents(&[])
        .map(|s| Layout::new(s).is_ok());
    assert_eq!(e, Ok(true), "no patch is a valid (bare) layout");
    let mut bare = base();
    bare.patches.clear();
    let e = bare
        .with_patch_extents(&[(0.1, 0.2)])
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("patch") && e.contains("at least one [[patch]]"),
        "{e}"
    );
}

/// `Model::respond` refuses frequencies <= 0 and non-finite ones, naming the field.
#[test]
fn respond_refuses_bad_frequencies() {
    let model = Model::new(&Layout::new(small(base())).unwrap()).unwrap();
    let mut ws = model.workspace();
    for w in [0.0, -1.0, f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let e = model.respond(w, &mut ws).unwrap_err().to_string();
        assert!(e.contains("frequency") && e.contains("allowed"), "{w}: {e}");
    }
}

/// Eq. 24 is finite, with `G' >= kappa` and `G'' >= 0`, at any angular frequency and
/// for any parameters in range: its printed form overflows (`w^4`) beyond ~1e77 rad/s,
/// where the ratio form takes over, continuously.
#[test]
fn eq24_is_finite_at_any_frequency() {
    let m = PaperEq24::ISD112;
    let mut w = 1e-300;
    while w < 1e300 {
        let g = m.modulus(w);
        assert!(g.re.is_finite() && g.im.is_finite(), "{w}: {g}");
        assert!(g.re >= m.kappa * (1.0 - 1e-12) && g.im >= 0.0, "{w}: {g}");
        w *= 7.3;
    }
    let hi = m.modulus(1e300);
    assert!(
        (hi.re / (m.kappa * (1.0 + m.alpha)) - 1.0).abs() < 1e-12,
        "{hi}"
    );
    let extreme = PaperEq24::new(1e13, 1e6, 1e6, 1e12).unwrap();
    for w in [1e-300, 1.0, 1e12, 1e80, 1e300] {
        let g = extreme.modulus(w);
        assert!(g.re.is_finite() && g.im.is_finite(), "{w}: {g}");
    }
}

/// A constant modulus with zero loss and `eta_b = 0`, evaluated exactly at an undamped
/// natural frequency: the dynamic stiffness is singular in exact arithmetic, and every
/// such frequency must be reported as a typed error; just off them it solves.
#[test]
fn exactly_at_an_undamped_natural_frequency() {
    let mut s = small(base());
    s.beam.loss_factor = 0.0;
    s.patches[0].viscoelastic.modulus = ModulusModel::Constant(ConstantModulus {
        storage: 1e6,
        loss_factor: 0.0,
    });
    let model = Model::new(&Layout::new(s).unwrap()).unwrap();
    // Constant modulus: the eigenproblem does not depend on omega.
    let (vals, _) = model.undamped_eigen(1.0).unwrap();
    let mut ws = model.workspace();
    let mut singular = 0;
    for (i, &lambda) in vals.iter().take(4).enumerate() {
        let omega = lambda.sqrt();
        match model.respond(omega, &mut ws) {
            Err(AcldError::SingularDynamicStiffness { pivot, .. }) => {
                singular += 1;
                assert!(pivot.is_finite() && pivot >= 0.0, "mode {i}: pivot {pivot}");
            }
            Err(e) => panic!("mode {i}: unexpected error {e}"),
            Ok(()) => {
                let t = &ws.response().transfer;
                for c in 0..t.ncols() {
                    for r in 0..t.nrows() {
                        let x = t[(r, c)];
                        assert!(
                            x.re.is_finite() && x.im.is_finite(),
                            "mode {i}: T[{r},{c}] = {x}"
                        );
                    }
                }
                let q = ws.response().amplitudes(&[c64::new(0.0, 0.0)]);
                let ke = model.kinetic_energy(omega, &q);
                eprintln!(
                    "mode {i} at {} Hz: solved (not caught by the pivot test); KE = {ke:e} J",
                    omega / (2.0 * PI)
                );
            }
        }
    }
    assert_eq!(
        singular, 4,
        "every undamped natural frequency is reported singular"
    );
    model
        .respond(vals[0].sqrt() * (1.0 + 1e-6), &mut ws)
        .unwrap();
    // Off resonance the same undamped model solves.
    model.respond(0.5 * vals[0].sqrt(), &mut ws).unwrap();
}

/// One flexural mode and one patch: `B = T^H (K_b / 2) T` is rank one (K_b acts on
/// the single flexural amplitude only), so a control voltage nulls the host's bending.
#[test]
fn one_flexural_mode_makes_the_reference_form_rank_one() {
    let mut s = base();
    s.modes.flexural = 1;
    let model = Model::new(&Layout::new(s).unwrap()).unwrap();
    let p = model.control_problem(2.0 * PI * 80.0).unwrap();
    let b = &p.reference;
    let det = b[(0, 0)] * b[(1, 1)] - b[(0, 1)] * b[(1, 0)];
    let scale = b[(0, 0)].re * b[(1, 1)].re;
    assert!(det.norm() <= 1e-10 * scale, "det {det} vs {scale}");
    // The voltage that nulls the bending amplitude: W = T[0,1] + V T[0,0] = 0.
    let t = &model.response(2.0 * PI * 80.0).unwrap().transfer;
    let v = -t[(0, 1)] / t[(0, 0)];
    let (_, u_ref) = p.energies(&[v]);
    let (_, u_passive) = p.energies(&[c64::new(0.0, 0.0)]);
    assert!(u_ref.abs() <= 1e-10 * u_passive, "{u_ref} vs {u_passive}");
}

fn layout_strategy() -> impl Strategy<Value = Vec<(f64, f64)>> {
    // One to three non-overlapping patches: patch k lies in the slot [k/n, (k+1)/n].
    (
        1usize..=3,
        prop::collection::vec((0.0f64..0.45, 0.55f64..1.0), 3),
    )
        .prop_map(|(n, f)| {
            (0..n)
                .map(|k| {
                    let w = 1.0 / n as f64;
                    (
                        k as f64 * w + f[k].0 * w,
                        (k as f64 * w + f[k].1 * w).min(1.0),
                    )
                })
                .collect::<Vec<_>>()
        })
}

fn voltage() -> impl Strategy<Value = c64> {
    (-200.0f64..200.0, -200.0f64..200.0).prop_map(|(re, im)| c64::new(re, im))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    /// Energy balance: the power put in by the load and the patches equals the power
    /// dissipated in the viscoelastic layers and the host.
    #[test]
    fn input_power_equals_dissipated_power(
        freq in 1.0f64..1000.0,
        eta_b in 0.0f64..0.05,
        extents in layout_strategy(),
        v in prop::collection::vec(voltage(), 3),
        boundary in 0usize..3,
    ) {
        prop_assume!(!extents.is_empty());
        let mut s = small(base()).with_patch_extents(&extents).unwrap();
        s.beam.boundary = acld_core::Boundary::ALL[boundary];
        s.beam.loss_factor = eta_b;
        let model = Model::new(&Layout::new(s).unwrap()).unwrap();
        let omega = 2.0 * PI * freq;
        let resp = model.response(omega).unwrap();
        let v = &v[..extents.len()];
        let q = resp.amplitudes(v);
        let p_in = model.input_power(&resp, v, &q);
        let p_out = model.dissipated_power(&resp, &q);
        prop_assert!(p_out >= 0.0);
        prop_assert!((p_in - p_out).abs() <= 1e-8 * p_out.abs().max(1e-300), "{} vs {}", p_in, p_out);
    }

    /// The results do not depend on the order in which patches are given.
    #[test]
    fn patch_order_does_not_matter(
        freq in 1.0f64..1000.0,
        extents in layout_strategy(),
        v in prop::collection::vec(voltage(), 3),
    ) {
        prop_assume!(extents.len() >= 2);
        let n = extents.len();
        let rev: Vec<(f64, f64)> = extents.iter().rev().copied().collect();
        let build = |e: &[(f64, f64)]| {
            Model::new(&Layout::new(small(base()).with_patch_extents(e).unwrap()).unwrap()).unwrap()
        };
        let (a, b) = (build(&extents), build(&rev));
        let omega = 2.0 * PI * freq;
        let (pa, pb) = (a.control_problem(omega).unwrap(), b.control_problem(omega).unwrap());
        let va = &v[..n];
        let vb: Vec<c64> = va.iter().rev().copied().collect();
        let (ea, eb) = (pa.loss_factor(va), pb.loss_factor(&vb));
        prop_assert!((ea - eb).abs() <= 1e-9 * ea.abs(), "{} vs {}", ea, eb);
        let (ra, rb) = (a.response(omega).unwrap(), b.response(omega).unwrap());
        let (qa, qb) = (ra.amplitudes(va), rb.amplitudes(&vb));
        let (ka, kb) = (a.kinetic_energy(omega, &qa), b.kinetic_energy(omega, &qb));
        prop_assert!((ka - kb).abs() <= 1e-9 * ka, "{} vs {}", ka, kb);
    }
}
