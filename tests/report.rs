//! `acld reproduce` through the study pipeline: the sections are additions only,
//! `--temperature` reaches the temperature section and leaves the paper's sweeps
//! alone (their Eq. 24 modulus has no shift law), and a bad temperature writes nothing.

use acld::report::{self, ReproduceOptions, Sections};
use std::path::PathBuf;
use std::process::Command;

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("acld-report-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn coarse(out: PathBuf, sections: Sections, temperature_c: Option<f64>) -> ReproduceOptions {
    ReproduceOptions {
        out_dir: out,
        step_hz: 25.0,
        sections,
        temperature_c,
        ..Default::default()
    }
}

/// The report with the sections begins with the report without them, byte for
/// byte, and every file of the run without them is written identically: the
/// sections only add. `--temperature 35` changes no sweep of the paper's
/// scenarios and adds the 35 C row to each beam's temperature table.
#[test]
fn sections_and_temperature_only_add() {
    let plain = dir("plain");
    let full = dir("full");
    let a = report::reproduce(&coarse(plain.clone(), Sections::NONE, None)).unwrap();
    let b = report::reproduce(&coarse(
        full.clone(),
        Sections {
            materials: true,
            sensitivity: true,
            layouts: false,
            kinematics: false,
            control: false,
            tuning: false,
        },
        Some(35.0),
    ))
    .unwrap();
    for p in &a.files {
        let rel = p.strip_prefix(&plain).unwrap();
        let before = std::fs::read(p).unwrap();
        let after = std::fs::read(full.join(rel)).unwrap();
        if rel.to_str() == Some("report.md") {
            assert!(
                after.starts_with(&before),
                "report.md changed before the sections"
            );
            assert!(after.len() > before.len());
        } else {
            assert_eq!(before, after, "{} changed", rel.display());
        }
    }
    assert!(b.files.len() > a.files.len());
    let md = std::fs::read_to_string(full.join("report.md")).unwrap();
    let plain_md = std::fs::read_to_string(plain.join("report.md")).unwrap();
    let md = &md[plain_md.len()..];
    // One table per paper beam, each with the added temperature.
    assert_eq!(md.matches("| 35 |").count(), 3, "{md}");
    assert_eq!(
        md.matches("### ").count(),
        6,
        "three temperature and three sensitivity tables"
    );
    for (name, _, _) in report::BEAMS {
        let csv = std::fs::read_to_string(full.join(name).join("temperature-map.csv")).unwrap();
        assert!(csv.lines().any(|l| l.starts_with("35,")), "{name}");
    }
    // The summary is the same numbers (the temperature moves no unshifted modulus).
    assert_eq!(
        serde_json::to_value(&a.summary).unwrap(),
        serde_json::to_value(&b.summary).unwrap()
    );
    let _ = std::fs::remove_dir_all(&plain);
    let _ = std::fs::remove_dir_all(&full);
}

/// A temperature at the WLF law's pole (c2 + T - T_ref <= 0: T <= -81.6 C) is
/// refused naming the flag, before anything is written.
#[test]
fn bad_temperature_writes_nothing() {
    let out = dir("bad");
    let o = Command::new(env!("CARGO_BIN_EXE_acld"))
        .args([
            "reproduce",
            "--out",
            out.to_str().unwrap(),
            "--step",
            "50",
            "--temperature",
            "-90",
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(
        err.contains("`--temperature` = -90; allowed: a temperature above"),
        "{err}"
    );
    assert!(!out.exists(), "a refused run created {}", out.display());
}

/// `--no-sections` is the standard report alone: no section heading, no section file.
#[test]
fn no_sections_flag() {
    let out = dir("nosec");
    let o = Command::new(env!("CARGO_BIN_EXE_acld"))
        .args([
            "--quiet",
            "reproduce",
            "--out",
            out.to_str().unwrap(),
            "--step",
            "50",
            "--no-strategies",
            "--no-sections",
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(!md.contains("## Temperature") && !md.contains("## Sensitivity"));
    assert!(!out.join("layouts.json").exists());
    assert!(!out.join("paper-ss/sensitivity.json").exists());
    let _ = std::fs::remove_dir_all(&out);
}
