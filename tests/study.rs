//! `acld study` on layouts the paper's figures never had: two patches with limits
//! (the paper's rule has no answer, so its curves are left out and the other
//! strategies shown), and one patch (the paper's rule drawn, as in `reproduce`).

use acld::core::{scenarios, Layout, Model};
use acld::report::{study, Sections, StudyOptions};
use std::path::PathBuf;

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("acld-study-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn opts(out: PathBuf) -> StudyOptions {
    StudyOptions {
        out_dir: out,
        from_hz: 5.0,
        to_hz: 400.0,
        step_hz: 5.0,
        progress: false,
        strategies: true,
        // The sections have their own test (`sections_of_a_shifted_two_patch_study`).
        sections: Sections::NONE,
        ..Default::default()
    }
}

#[test]
fn two_patches_with_limits() {
    let sc = scenarios::builtin("paper-clamped")
        .unwrap()
        .with_patch_extents(&[(0.1, 0.3), (0.6, 0.85)])
        .unwrap()
        .with_max_voltage(Some(50.0));
    let layout = Layout::new(sc).unwrap();
    let out = dir("two");
    let done = study(&layout, &opts(out.clone())).unwrap();
    let read = |f: &str| std::fs::read_to_string(out.join(f)).unwrap();

    // One voltage figure per patch, and no paper-rule figure: the rule has no answer.
    for f in ["voltage-patch1.svg", "voltage-patch2.svg", "report.md"] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    assert!(!out.join("voltage-patch3.svg").exists());
    assert!(!out.join("paper-rule-vs-max.svg").exists());
    let v2 = read("voltage-patch2.svg");
    assert!(v2.contains("maximum loss factor") && v2.contains("minimum sound power"));
    assert!(!v2.contains("paper&apos;s rule") && !v2.contains("paper's rule"));
    assert!(!read("loss-factor.svg").contains("paper's rule"));
    // The strategy figures: the maximum is not labelled the paper's (its rule has
    // no answer here), and the title states the limits in words, not `[50.0, 50.0]`.
    for f in [
        "strategies-kinetic-energy.svg",
        "strategies-sound-power.svg",
        "third-octave-kinetic-energy.svg",
    ] {
        let svg = read(f);
        assert!(!svg.contains("(paper)"), "{f}");
        assert!(svg.contains("maximum loss factor"), "{f}");
    }
    let ke = read("strategies-kinetic-energy.svg");
    assert!(
        ke.contains("voltage limit 50 V on patch 1, 50 V on patch 2") && !ke.contains("[50"),
        "{ke}"
    );

    // The sweep has one row per frequency of the grid (5 to 400 Hz at 5 Hz), and
    // the paper's status column says why it is empty.
    let csv = read("sweep.csv");
    assert_eq!(csv.lines().count(), 1 + 80);
    assert!(csv.lines().skip(1).all(|l| l.contains(",unsupported,")));

    // The damped-modes table is the model's (an independent call).
    let model = Model::new(&layout).unwrap();
    let sc = &done.summary.scenarios[0];
    let damped = model.damped_modes(sc.damped_modes.len()).unwrap();
    assert!(!damped.is_empty());
    let md = read("report.md");
    for (i, m) in damped.iter().enumerate() {
        let row = format!("| {} | {:.2} | {:.4} |", i + 1, m.freq_hz, m.loss_factor);
        assert!(md.contains(&row), "report lacks {row}");
    }
    assert!(md.contains("patch 2: xi 0.6-0.85"));
    assert!(md.contains("Voltage limit here: 50 V"));
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn one_patch_draws_the_paper_rule() {
    let layout = Layout::new(scenarios::builtin("paper-ss").unwrap()).unwrap();
    let out = dir("one");
    study(&layout, &opts(out.clone())).unwrap();
    let vs = std::fs::read_to_string(out.join("paper-rule-vs-max.svg")).unwrap();
    assert!(vs.contains("true maximum"));
    let v1 = std::fs::read_to_string(out.join("voltage-patch1.svg")).unwrap();
    assert!(v1.contains("paper"));
    assert!(!out.join("voltage-patch2.svg").exists());
    let _ = std::fs::remove_dir_all(&out);
}

/// The sections of a study on a user's own scenario: two patches with the
/// WLF-shifted ISD 112 of `examples/materials/paper-ss-wlf.toml`, at 30 C.
/// - temperature: the map at 40 C equals the unshifted Eq. 24 model with
///   `omega_hat / a_T` (Eq. 24 depends on w only through w / omega_hat, so the
///   reduced frequency w a_T is the same modulus; a second code path, no shift law);
///   `--temperature` 30 C is added to the map's temperatures;
/// - sensitivity: d ln f1 / d ln E_b of `sensitivity.json` against a central
///   difference of the natural frequencies computed here;
/// - layouts: every best layout is feasible (patch count, coverage, minimum length
///   and gap) and no worse than the scenario's own layout it was seeded with.
#[test]
fn sections_of_a_shifted_two_patch_study() {
    use acld::evaluate::{Evaluator, EvaluatorOptions};
    let text = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("examples/materials/paper-ss-wlf.toml"),
    )
    .unwrap();
    let sc = acld::core::Scenario::from_toml_str(&text)
        .unwrap()
        .with_patch_extents(&[(0.1, 0.3), (0.6, 0.85)])
        .unwrap();
    let layout = Layout::new(sc.clone()).unwrap();
    let out = dir("sections");
    let o = StudyOptions {
        strategies: false,
        temperature_c: Some(30.0),
        sections: Sections::ALL,
        ..opts(out.clone())
    };
    study(&layout, &o).unwrap();
    let read = |f: &str| std::fs::read_to_string(out.join(f)).unwrap();
    let md = read("report.md");
    for h in [
        "## Temperature",
        "## Sensitivity",
        "## Best layouts",
        "![`paper-ss-wlf`](temperature-carpet.svg)",
    ] {
        assert!(md.contains(h), "report lacks {h}");
    }
    assert!(md.contains("| 30 |"), "the --temperature row is missing");

    // Temperature: the 40 C block of the map against omega_hat / a_T at 20 C.
    let log10_at = -8.86 * (40.0 - 20.0) / (101.6 + 40.0 - 20.0);
    let plain = text.replace(
        "omega_hat = 1.0e4, wlf = { c1 = 8.86, c2 = 101.6, t_ref_c = 20.0 }",
        &format!("omega_hat = {:e}", 1.0e4 / 10f64.powf(log10_at)),
    );
    assert!(
        !plain.contains("wlf ="),
        "the test's scenario still has the shift"
    );
    let sc40 = acld::core::Scenario::from_toml_str(&plain)
        .unwrap()
        .with_patch_extents(&[(0.1, 0.3), (0.6, 0.85)])
        .unwrap();
    let ev = Evaluator::new(&Layout::new(sc40).unwrap(), EvaluatorOptions::default()).unwrap();
    let csv = read("temperature-map.csv");
    let head: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let col = |name: &str| head.iter().position(|h| h.starts_with(name)).unwrap();
    let (t, f, eta) = (col("temperature"), col("freq"), col("passive_loss_factor"));
    let mut checked = 0;
    for line in csv.lines().skip(1) {
        let c: Vec<&str> = line.split(',').collect();
        if c[t] != "40" {
            continue;
        }
        let freq: f64 = c[f].parse().unwrap();
        let got: f64 = c[eta].parse().unwrap();
        let want = ev.evaluate(freq).unwrap().strategies.passive().loss_factor;
        assert!(
            (got / want - 1.0).abs() < 1e-9,
            "{freq} Hz: {got} vs {want}"
        );
        checked += 1;
    }
    assert_eq!(checked, acld::report::materials::POINTS);
    let temps: std::collections::BTreeSet<&str> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap())
        .collect();
    assert!(temps.contains("30") && temps.len() == 7, "{temps:?}");

    // Sensitivity: d ln f1 / d ln E_b by a central difference here (at 30 C).
    let s30 = sc.clone().with_temperature(30.0);
    let f1 = |e: f64| {
        let mut s = s30.clone();
        s.beam.youngs_modulus = e;
        Model::new(&Layout::new(s).unwrap())
            .unwrap()
            .natural_frequencies(1)
            .unwrap()[0]
            .freq_hz
    };
    let (e, h) = (s30.beam.youngs_modulus, 1e-4);
    let want = (f1(e * (1.0 + h)).ln() - f1(e * (1.0 - h)).ln()) / (2.0 * h);
    let v: serde_json::Value = serde_json::from_str(&read("sensitivity.json")).unwrap();
    let row = v["inputs"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["key"] == "beam.youngs_modulus")
        .unwrap();
    let got = row["effects"]["f1_hz"]["elasticity"].as_f64().unwrap();
    assert!(
        (got - want).abs() < 1e-5,
        "d ln f1 / d ln E_b {got} vs {want}"
    );
    assert!(
        got > 0.0 && got < 0.5,
        "a sandwich is stiffer than E_b alone makes it"
    );

    // Layouts: feasible and no worse than the own layout.
    let rows: Vec<serde_json::Value> = serde_json::from_str(&read("layouts.json")).unwrap();
    assert_eq!(rows.len(), 2, "one row per objective");
    for r in &rows {
        let ext: Vec<(f64, f64)> = serde_json::from_value(r["best_extents"].clone()).unwrap();
        assert_eq!(ext.len(), 2);
        let cov: f64 = ext.iter().map(|(a, b)| b - a).sum();
        assert!((cov - 0.45).abs() < 1e-6, "coverage {cov}");
        assert!(ext
            .iter()
            .all(|(a, b)| *a >= -1e-9 && *b <= 1.0 + 1e-9 && b - a >= 0.02 - 1e-9));
        assert!(ext[1].0 - ext[0].1 >= 0.02 - 1e-9, "gap {ext:?}");
        let best = r["best_cost_db"].as_f64().unwrap();
        let own = r["own_cost_db"].as_f64().unwrap();
        assert!(
            best <= own + 1e-9,
            "{best} worse than the own layout's {own}"
        );
    }
    let _ = std::fs::remove_dir_all(&out);
}
