//! The layerwise kinematics (`docs/model.md` section 14) against independent
//! computations: its two discretizations against each other when refined, an energy
//! balance, Ross-Kerwin-Ungar at full coverage with an axially free end, and the
//! paper's kinematics beside it.
//!
//! Run with `--nocapture` to see the agreement numbers.

use acld_core::fe::FiniteElements;
use acld_core::layout::{AxialEnds, Kinematics};
use acld_core::viscoelastic::{ConstantModulus, ModulusModel, PaperEq24};
use acld_core::{c64, scenarios, Boundary, Layout, Model, Patch, Scenario};
use acld_testkit::fe::{
    elements, fixed_point, modes, pre15, rel, scenario as builtin, Measures, Power, Sandwich,
    FREQS, PAPER,
};
use std::f64::consts::PI;

/// A paper scenario with the given kinematics (and, for the simply supported beam,
/// axial ends), `n` flexural and longitudinal modes.
fn scenario(name: &str, kin: Kinematics, both_fixed: bool, n: usize) -> Scenario {
    let mut s = pre15(builtin(name));
    s.beam.kinematics = kin;
    if both_fixed {
        s.beam.axial_ends = Some(AxialEnds::PinnedPinned);
    }
    s.modes.flexural = n;
    s.modes.longitudinal = n;
    s
}

fn fe_measures(m: &FiniteElements, f: f64) -> Measures {
    Measures::elements(m, f, Power::Without)
}

fn am_measures(m: &Model, f: f64) -> Measures {
    Measures::modes(m, f, Power::Without)
}

/// Relative errors (loss factors, voltage) and the dB error (KE) of `x` against `r`.
fn errors(x: &Measures, r: &Measures) -> [f64; 4] {
    x.errors(r)
}

fn fmt(e: &[f64]) -> String {
    e.iter()
        .map(|x| format!("{x:.1e}"))
        .collect::<Vec<_>>()
        .join(" ")
}

/// The cases: each paper beam with its own axial ends, and the simply supported one
/// with both ends fixed too.
fn cases() -> Vec<(&'static str, bool)> {
    PAPER
        .iter()
        .map(|&n| (n, false))
        .chain([("paper-ss", true)])
        .collect()
}

/// (1) The layerwise model's two discretizations, both refined, agree: the assumed
/// modes at 128/128 against 160 finite elements (mesh-converged) on every paper beam
/// (the simply supported one with either axial ends) at four frequencies, within
/// 3e-5 (passive loss factor), 1e-4 (max loss factor), 1e-5 (abs(V) at the
/// maximum), 1e-3 dB (passive KE); and the assumed modes converge onto the elements:
/// the max loss factor's error falls at least 4x from 32/32 to 128/128 (measured
/// 5-50x; 2e-5 to 5.5e-5 at 128/128, as for the paper's kinematics).
#[test]
fn layerwise_fe_and_assumed_modes_agree_when_refined() {
    let mut worst = [0.0f64; 4];
    for (name, both) in cases() {
        let s = scenario(name, Kinematics::Layerwise, both, 128);
        let layout = Layout::new(s.clone()).unwrap();
        let am = Model::new(&layout).unwrap();
        assert_eq!(am.n_host_axial(), 128);
        let coarse = [32, 64].map(|n| modes(scenario(name, Kinematics::Layerwise, both, n)));
        let fe = FiniteElements::new(&layout, 160).unwrap();
        for f in FREQS {
            let (a, e) = (am_measures(&am, f), fe_measures(&fe, f));
            let err = errors(&a, &e);
            let c = coarse.each_ref().map(|m| errors(&am_measures(m, f), &e));
            println!(
                "   32: {}\n   64: {}\n  128: {}",
                fmt(&c[0]),
                fmt(&c[1]),
                fmt(&err)
            );
            println!(
                "{name} both_fixed={both} {f} Hz: AM {a:?}\n    FE {e:?}\n    rel errors passive {:.1e} max {:.1e} |V| {:.1e} KE {:.1e} dB",
                err[0], err[1], err[2], err[3]
            );
            assert!(
                err[0] < 3e-5 && err[1] < 1e-4 && err[2] < 1e-5 && err[3] < 1e-3,
                "{name} both_fixed={both} {f} Hz: {}",
                fmt(&err)
            );
            assert!(
                err[1] < c[0][1] / 4.0,
                "{name} {f} Hz: max eta {} then {}",
                c[0][1],
                err[1]
            );
            for (w, e) in worst.iter_mut().zip(err) {
                *w = w.max(e);
            }
        }
    }
    println!("worst: {worst:?}");
}

/// (2) Energy balance on the layerwise model, both discretizations: the power put in
/// by the load and the patches equals the power the cores and the host dissipate
/// (`docs/model.md` section 11), at any frequency and voltage, on one and two patches.
#[test]
fn layerwise_energy_balance() {
    let mut worst = 0.0f64;
    for (name, both) in cases() {
        let mut s = scenario(name, Kinematics::Layerwise, both, 16);
        s.beam.loss_factor = 0.01;
        let two = s
            .clone()
            .with_patch_extents(&[(0.05, 0.3), (0.55, 0.9)])
            .unwrap();
        for s in [s, two] {
            let layout = Layout::new(s).unwrap();
            let am = Model::new(&layout).unwrap();
            let fe = FiniteElements::new(&layout, 40).unwrap();
            let np = am.n_patches();
            for f in [37.0, 250.0, 1800.0] {
                let w = 2.0 * PI * f;
                let v: Vec<c64> = (0..np)
                    .map(|k| c64::from_polar(3.0 + k as f64, 0.7 + k as f64))
                    .collect();
                let r = am.response(w).unwrap();
                let q = r.amplitudes(&v);
                let (pin, pout) = (am.input_power(&r, &v, &q), am.dissipated_power(&r, &q));
                let mut ws = fe.workspace();
                fe.respond(w, &mut ws).unwrap();
                let qf = fe.amplitudes(&ws, &v);
                let (fin, fout) = (fe.input_power(w, &v, &qf), fe.dissipated_power(w, &ws, &qf));
                let (ea, ef) = (rel(pin, pout), rel(fin, fout));
                println!("{name} both_fixed={both} {np} patches {f} Hz: AM {pin:.6e} W in, {pout:.6e} W out ({ea:.1e}); FE {fin:.6e} in, {fout:.6e} out ({ef:.1e})");
                assert!(pin > 0.0 && fin > 0.0);
                assert!(ea < 1e-9 && ef < 1e-9, "{name} {np} patches {f} Hz");
                worst = worst.max(ea).max(ef);
            }
        }
    }
    println!("worst power imbalance {worst:.1e}");
}

/// RKU (Ross, Kerwin & Ungar 1959; Nashif, Jones & Henderson 1985) for mode `n`
/// of the simply supported beam, `lambda = k^4 EI* / m`, `k = n pi / a`, with
/// the textbook flexural stiffness of a three-layer beam under no net axial
/// force, the core's extensional modulus 0, shear parameter
/// `g = G / (E3 h3 h2 k^2)`, and no axial inertia (the host's loss factor left out).
fn rku(sw: &Sandwich, n: usize, g2: c64) -> c64 {
    let k = n as f64 * PI / sw.a;
    let (h1, h2, h3) = (sw.h_b, sw.h_v, sw.h_c);
    let (e1, e3) = (sw.e_b, sw.e_c);
    let g = g2 / (e3 * h3 * h2 * k * k);
    let h31 = (h1 + h3) / 2.0 + h2;
    let d = g * e3 * h3 * h31 / (e1 * h1 + g * (e1 * h1 + e3 * h3));
    let ei = e1 * h1.powi(3) / 12.0
        + e3 * h3.powi(3) / 12.0
        + e1 * h1 * d * d
        + e3 * h3 * (h31 - d) * (h31 - d)
        - e3 * h3 * (h31 - d) * (h31 - d) / (1.0 + g);
    let m = sw.rho_b * h1 + sw.rho_v * h2 + sw.rho_c * h3;
    ei * k.powi(4) / m
}

fn full_coverage(kin: Kinematics, ends: Option<AxialEnds>, modulus: &ModulusModel) -> Scenario {
    let mut s = pre15(builtin("paper-ss"));
    assert_eq!(s.beam.boundary, Boundary::SimplySupported);
    let mut p = Patch::paper(0.0, 1.0);
    p.viscoelastic.modulus = modulus.clone();
    s.patches = vec![p];
    s.beam.kinematics = kin;
    s.beam.axial_ends = ends;
    s.modes.flexural = 24;
    s.modes.longitudinal = 24;
    s
}

/// Worst relative differences (frequency, loss factor) of the first five damped
/// modes from RKU, and the signed relative loss-factor difference of each mode.
fn against_rku(s: &Scenario, g: &ModulusModel) -> (f64, f64, Vec<f64>) {
    let sw = Sandwich::of(s);
    let m = modes(s.clone());
    let modes = m.damped_modes(5).unwrap();
    assert_eq!(modes.len(), 5);
    let (mut wf, mut we) = (0.0f64, 0.0f64);
    for (r, d) in modes.iter().enumerate() {
        let lam = fixed_point(g, |gk| rku(&sw, r + 1, gk));
        let (f, eta) = (lam.re.sqrt() / (2.0 * PI), lam.im / lam.re);
        println!(
            "  {} {:?} mode {}: f = {:.6} Hz eta = {:.6} | RKU f = {f:.6} eta = {eta:.6} (rel {:.1e}, {:.1e})",
            s.beam.kinematics,
            s.beam.axial_ends,
            r + 1,
            d.freq_hz,
            d.loss_factor,
            rel(d.freq_hz, f),
            rel(d.loss_factor, eta)
        );
        wf = wf.max(rel(d.freq_hz, f));
        we = we.max(rel(d.loss_factor, eta));
    }
    let signed = modes
        .iter()
        .enumerate()
        .map(|(r, d)| {
            let lam = fixed_point(g, |gk| rku(&sw, r + 1, gk));
            d.loss_factor / (lam.im / lam.re) - 1.0
        })
        .collect();
    (wf, we, signed)
}

/// (3) RKU assumes no net axial force. With the host axially free at one end (a
/// roller at xi = 1) the layerwise model carries none either (to axial inertia):
/// its damped modes of the fully covered simply supported beam match RKU as closely
/// as the paper's kinematics do (to 1e-4 in frequency and 1e-3 in loss factor, and
/// within twice the paper's own deviation). With both ends axially fixed the host
/// carries a net axial force in the symmetric (odd) modes, whose end-to-end
/// stretch the supports now resist: their loss factors rise by over 10% for mode 1
/// (measured 16-18%), while the antisymmetric (even) modes, which do not stretch the
/// host end to end, stay with RKU to 1e-3.
#[test]
fn full_coverage_against_ross_kerwin_ungar() {
    for g in [
        ModulusModel::PaperEq24(PaperEq24::ISD112),
        ModulusModel::Constant(ConstantModulus {
            storage: 1e6,
            loss_factor: 0.5,
        }),
    ] {
        let (pf, pe, _) = against_rku(&full_coverage(Kinematics::Paper, None, &g), &g);
        let (lf, le, _) = against_rku(&full_coverage(Kinematics::Layerwise, None, &g), &g);
        let (ff, fe, fixed) = against_rku(
            &full_coverage(Kinematics::Layerwise, Some(AxialEnds::PinnedPinned), &g),
            &g,
        );
        println!("{g:?}: against RKU, worst (f, eta): paper ({pf:.1e}, {pe:.1e}), layerwise pinned-roller ({lf:.1e}, {le:.1e}), pinned-pinned ({ff:.1e}, {fe:.1e})");
        assert!(pf < 1e-4 && pe < 1e-3, "paper: {pf:e}, {pe:e}");
        assert!(lf < 1e-4 && le < 1e-3, "layerwise: {lf:e}, {le:e}");
        assert!(lf <= 2.0 * pf + 1e-7 && le <= 2.0 * pe + 1e-6);
        assert!(ff > 1e-2 && fe > 0.1, "pinned-pinned: {ff:e}, {fe:e}");
        assert!(fixed[0] > 0.1 && fixed[2] > 0.0, "odd modes: {fixed:?}");
        assert!(
            fixed[1].abs() < 1e-3 && fixed[3].abs() < 1e-3,
            "even modes: {fixed:?}"
        );
    }
}

/// Largest changes from the paper's kinematics to the layerwise one over `freqs`:
/// passive loss factor (signed relative, largest magnitude), max loss factor
/// (relative), abs(V) at the maximum (signed relative), passive KE (dB, signed).
fn kinematics_change(name: &str, both: bool, freqs: &[f64]) -> [f64; 4] {
    let fe = |k| elements(scenario(name, k, both, 12), 80);
    let (p, l) = (fe(Kinematics::Paper), fe(Kinematics::Layerwise));
    let mut out = [0.0f64; 4];
    let keep = |o: &mut f64, v: f64| {
        if v.abs() > o.abs() {
            *o = v;
        }
    };
    for &f in freqs {
        let (a, b) = (fe_measures(&p, f), fe_measures(&l, f));
        keep(&mut out[0], b.passive / a.passive - 1.0);
        keep(&mut out[1], b.max / a.max - 1.0);
        keep(&mut out[2], b.v_max.norm() / a.v_max.norm() - 1.0);
        keep(&mut out[3], 10.0 * (b.ke / a.ke).log10());
    }
    out
}

/// (4) The paper's beams under both kinematics, by converged finite elements (80
/// elements), every 1 Hz over the default band 1-1000 Hz. The independent
/// finite elements state: with both host ends axially fixed the passive loss factor
/// rises by up to 4.3% and abs(V) at the maximum falls by up to 2.2%; with one end
/// free the change is under 1e-3; the max loss factor hardly moves. Measured here:
/// with both ends fixed (the clamped beam; the simply supported one pinned-pinned)
/// +4.30% and +4.40% passive, -2.36% and -2.37% abs(V) (the maximum over the band;
/// -2.2% is reached near 500 Hz), the max loss factor within 1.3e-4. With one end
/// free (simply supported pinned-roller, cantilever) the change comes from the
/// host's axial inertia, which the paper keeps only under the patch (as `-c1 u_c`),
/// and grows about as f^2: at most 2.3e-3 over the band (at 1 kHz, and where the
/// cantilever's voltage peaks near 218 Hz), 2e-4 to 100 Hz; the max loss factor
/// within 1e-3 (1.5e-3 asserted).
#[test]
fn paper_beams_kinematics_difference() {
    let band: Vec<f64> = (1..=1000).map(|i| i as f64).collect();
    let low: Vec<f64> = (1..=100).map(|i| i as f64).collect();
    for (name, both) in cases() {
        let c = kinematics_change(name, both, &band);
        println!(
            "{name} both_fixed={both}, 1-1000 Hz: passive {:+.3e}, max {:+.3e}, |V| {:+.3e}, KE {:+.4} dB",
            c[0], c[1], c[2], c[3]
        );
        let fixed = name == "paper-clamped" || both;
        assert!(c[1].abs() < 1.5e-3, "{name}: max loss factor {c:?}");
        if fixed {
            assert!((0.040..=0.046).contains(&c[0]), "{name}: passive {c:?}");
            assert!((-0.028..=-0.020).contains(&c[2]), "{name}: |V| {c:?}");
        } else {
            assert!(c[0].abs() < 2.5e-3 && c[2].abs() < 2.5e-3, "{name}: {c:?}");
            let l = kinematics_change(name, both, &low);
            println!("    to 100 Hz: passive {:+.3e}, |V| {:+.3e}", l[0], l[2]);
            assert!(l[0].abs() < 5e-4 && l[2].abs() < 5e-4, "{name}: {l:?}");
        }
    }
}

/// (5) The scenario keys: read from TOML, written back only when not the default,
/// and refused with the field named where they do not apply.
#[test]
fn scenario_keys() {
    let base = scenarios::toml_text("paper-ss").unwrap();
    let with = |extra: &str| base.replacen("[beam]\n", &format!("[beam]\n{extra}\n"), 1);
    let s = Scenario::from_toml_str(&with(
        "kinematics = \"layerwise\"\naxial_ends = \"pinned-pinned\"",
    ))
    .unwrap();
    assert_eq!(s.beam.kinematics, Kinematics::Layerwise);
    assert_eq!(s.beam.axial_fixed_ends(), (true, true));
    let back = Scenario::from_toml_str(&s.to_toml_string().unwrap()).unwrap();
    assert_eq!(back, s);
    let paper = pre15(builtin("paper-ss"));
    assert_eq!(paper.beam.kinematics, Kinematics::Paper);
    assert_eq!(paper.beam.axial_fixed_ends(), (true, false));
    assert!(!paper.to_toml_string().unwrap().contains("kinematics"));
    let bad = Scenario::from_toml_str(&with("kinematics = \"sandwich\"")).unwrap_err();
    assert!(bad.to_string().contains("kinematics"), "{bad}");
    let mut clamped = pre15(builtin("paper-clamped"));
    clamped.beam.axial_ends = Some(AxialEnds::PinnedRoller);
    let e = Layout::new(clamped).unwrap_err().to_string();
    assert!(
        e.contains("beam.axial_ends") && e.contains("simply-supported"),
        "{e}"
    );
    // The layerwise field is left out without patches (it would carry nothing).
    let mut bare = scenario("paper-ss", Kinematics::Layerwise, false, 12);
    bare.patches.clear();
    let m = modes(bare);
    assert_eq!((m.n_host_axial(), m.n_dof()), (0, 12));
}

/// (6) Natural frequencies of the layerwise model: the assumed modes (64/64) and the
/// finite elements (40 elements) agree to 1e-5, and the host's axial modes are
/// skipped by both (their kinetic energy is mostly axial). The paper's kinematics at
/// 64/64 too: through M's Cholesky its mode 1 came out as 0 Hz (now through K's).
#[test]
fn layerwise_natural_frequencies_agree() {
    for (name, kin, both) in [
        ("paper-ss", Kinematics::Layerwise, true),
        ("paper-cantilever", Kinematics::Layerwise, false),
        ("paper-ss", Kinematics::Paper, false),
    ] {
        let layout = Layout::new(scenario(name, kin, both, 64)).unwrap();
        let am = Model::new(&layout).unwrap().natural_frequencies(4).unwrap();
        let fe = FiniteElements::new(&layout, 40)
            .unwrap()
            .natural_frequencies(4)
            .unwrap();
        for (a, f) in am.iter().zip(&fe) {
            println!(
                "{name} {kin} both_fixed={both}: AM {:.6} Hz, FE {f:.6} Hz ({:.1e})",
                a.freq_hz,
                rel(a.freq_hz, *f)
            );
            assert!(rel(a.freq_hz, *f) < 1e-5, "{name}: {} vs {f}", a.freq_hz);
        }
    }
}
