//! `acld study` on layouts the paper's figures never had: two patches with limits
//! (the paper's rule has no answer, so its curves are left out and the other
//! strategies shown), and one patch (the paper's rule drawn, as in `reproduce`).

use acld::core::{scenarios, Layout, Model};
use acld::report::{study, StudyOptions};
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
