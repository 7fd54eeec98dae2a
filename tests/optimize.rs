//! `acld optimize` end to end: a failed or early-failing run writes nothing and
//! never replaces an earlier result; the scenario's limits, start layout and mode
//! counts are kept; the description and the printed cost say what the result is.
#![cfg(feature = "design")]

use acld::core::Scenario;
use std::path::{Path, PathBuf};
use std::process::Command;

fn acld(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_acld"))
        .args(args)
        .output()
        .expect("run acld");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("acld-optimize-{}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A short run's flags.
const QUICK: [&str; 10] = [
    "--points",
    "8",
    "--band",
    "20-300",
    "--generations",
    "4",
    "--population",
    "8",
    "--iters",
    "10",
];

fn run(scenario: &str, out: &Path, extra: &[&str]) -> (i32, String, String) {
    let out = out.to_str().unwrap();
    let mut args = vec!["optimize", scenario, "--out", out];
    args.extend_from_slice(&QUICK);
    args.extend_from_slice(extra);
    acld(&args)
}

fn read(path: &Path) -> Scenario {
    Scenario::from_toml_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn failed_and_early_failing_runs_write_nothing_and_keep_an_earlier_result() {
    let dir = temp_dir("fail");
    let good = dir.join("good.toml");
    let (code, _, err) = run("paper-ss", &good, &["--objective", "ke"]);
    assert_eq!(code, 0, "{err}");
    let svg = good.with_extension("svg");
    let (toml0, svg0) = (std::fs::read(&good).unwrap(), std::fs::read(&svg).unwrap());
    let cases: [(&[&str], &[&str]); 4] = [
        (&["--objective", "loss-factor"], &["--max-voltage"]),
        (&["--band", "20-20"], &["--band", "FROM < TO"]),
        (&["--points", "1"], &["--points", "2 to"]),
        (
            &["--count", "4", "--coverage", "0.6", "--min-gap", "0.15"],
            &["infeasible", "lower --coverage"],
        ),
    ];
    for (flags, needles) in cases {
        for out in [&good, &dir.join("fresh.toml")] {
            let (code, _, err) = acld(
                &[
                    &["optimize", "paper-ss", "--out", out.to_str().unwrap()],
                    flags,
                ]
                .concat(),
            );
            assert_ne!(code, 0, "{flags:?} should fail");
            assert!(!err.contains("panicked"), "{err}");
            for n in needles {
                assert!(err.contains(n), "{flags:?}: `{n}` not in: {err}");
            }
        }
        assert_eq!(
            std::fs::read(&good).unwrap(),
            toml0,
            "{flags:?} rewrote the result"
        );
        assert_eq!(
            std::fs::read(&svg).unwrap(),
            svg0,
            "{flags:?} rewrote the figure"
        );
        assert!(!dir.join("fresh.toml").exists() && !dir.join("fresh.svg").exists());
    }
    // A run that cannot beat the earlier result (no generations, no polish, other
    // seed) leaves it as it is.
    let (code, _, err) = acld(&[
        "optimize",
        "paper-ss",
        "--out",
        good.to_str().unwrap(),
        "--points",
        "8",
        "--band",
        "20-300",
        "--population",
        "8",
        "--objective",
        "ke",
        "--seed",
        "9",
        "--generations",
        "0",
        "--iters",
        "0",
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("kept"), "{err}");
    assert_eq!(std::fs::read(&good).unwrap(), toml0);
    assert_eq!(std::fs::read(&svg).unwrap(), svg0);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn limits_start_layout_and_modes_are_kept_and_described() {
    let dir = temp_dir("keep");
    let (_, text, _) = acld(&["scenario", "show", "paper-ss"]);
    let mut s = Scenario::from_toml_str(&text).unwrap();
    s.patches[0].max_voltage = Some(5.0);
    let src = dir.join("limited.toml");
    std::fs::write(&src, s.to_toml_string().unwrap()).unwrap();
    let out = dir.join("best.toml");
    let (code, _, err) = run(
        src.to_str().unwrap(),
        &out,
        &[
            "--objective",
            "sound-power",
            "--count",
            "2",
            "--patches",
            "0.1-0.3,0.6-0.8",
            "--modes-flexural",
            "8",
            "--modes-longitudinal",
            "6",
        ],
    );
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("cost evaluations of 8 points"), "{err}");
    assert!(
        err.contains(" -> ") && err.contains("dB re 1e-12 W"),
        "{err}"
    );
    // Every printed cost has its unit (the distinct layouts' list too).
    let costs: Vec<&str> = err
        .lines()
        .filter(|l| l.contains(" cost ") && !l.contains("cost evaluations"))
        .collect();
    assert!(!costs.is_empty(), "{err}");
    for l in costs {
        assert!(l.contains("dB re 1e-12 W"), "no unit: {l}");
    }
    let r = read(&out);
    assert_eq!(r.patches.len(), 2);
    assert_eq!((r.modes.flexural, r.modes.longitudinal), (8, 6));
    for p in &r.patches {
        assert_eq!(p.max_voltage, Some(5.0), "the limit was dropped");
        assert!(p.end - p.start >= 0.02 - 1e-9);
    }
    assert!(r.patches[1].start - r.patches[0].end >= 0.02 - 1e-9);
    let cov: f64 = r.patches.iter().map(|p| p.end - p.start).sum();
    assert!(
        (cov - 0.4).abs() < 1e-9,
        "coverage {cov} (start layout's is 0.4)"
    );
    assert!(!r.description.contains("0.3-0.7"), "{}", r.description);
    let first = format!("{:.4}-{:.4}", r.patches[0].start, r.patches[0].end);
    assert!(r.description.contains(&first), "{}", r.description);
    assert!(r.description.contains("5 V"), "{}", r.description);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_loss_factor_objective_without_a_limit_is_refused_at_once() {
    let dir = temp_dir("lf");
    let out = dir.join("x.toml");
    let (code, _, err) = acld(&[
        "optimize",
        "paper-cantilever",
        "--objective",
        "loss-factor",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_ne!(code, 0);
    assert!(
        err.contains("--max-voltage") && !err.contains("cost evaluations"),
        "{err}"
    );
    assert!(!out.exists());
    // With a limit it runs, and the limit is in the result.
    let (code, _, err) = run(
        "paper-cantilever",
        &out,
        &["--objective", "loss-factor", "--max-voltage", "50"],
    );
    assert_eq!(code, 0, "{err}");
    assert!(read(&out)
        .patches
        .iter()
        .all(|p| p.max_voltage == Some(50.0)));
    let _ = std::fs::remove_dir_all(&dir);
}

/// `--temperature` on optimize: the WLF-shifted example at 0 C and at 40 C has
/// different costs for the same start layout (the modulus moves), the written
/// scenario keeps the temperature, and a range FROM:TO:STEP is refused naming the flag.
#[test]
fn temperature_moves_the_cost_and_is_kept() {
    let ex = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("examples/materials/paper-ss-wlf.toml");
    let dir = std::env::temp_dir().join(format!("acld-opt-temp-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut costs = Vec::new();
    for t in ["0", "40"] {
        let out = dir.join(format!("t{t}.toml"));
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_acld"))
            .args([
                "optimize",
                ex.to_str().unwrap(),
                "--temperature",
                t,
                "--band",
                "20-300",
                "--points",
                "8",
                "--generations",
                "1",
                "--population",
                "4",
                "--iters",
                "1",
                "--out",
                out.to_str().unwrap(),
            ])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr).to_string();
        assert!(o.status.success(), "{err}");
        let line = err
            .lines()
            .find(|l| l.starts_with("cost "))
            .unwrap()
            .to_string();
        let start: f64 = line.split_whitespace().nth(1).unwrap().parse().unwrap();
        costs.push(start);
        let written = std::fs::read_to_string(&out).unwrap();
        let s = acld::core::Scenario::from_toml_str(&written).unwrap();
        assert_eq!(s.temperature_c, Some(t.parse().unwrap()), "{written}");
    }
    assert!(
        (costs[0] - costs[1]).abs() > 1e-3,
        "the temperature changed nothing: {costs:?}"
    );
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_acld"))
        .args([
            "optimize",
            ex.to_str().unwrap(),
            "--temperature",
            "0:40:10",
            "--out",
            dir.join("range.toml").to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--temperature"));
    assert!(!dir.join("range.toml").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

/// Issue 14 item 1: `--out -` writes the scenario to standard output (it reads
/// back) and no figure: before, the figure went to a file named `-.svg`.
#[test]
fn out_dash_is_the_scenario_on_standard_output_alone() {
    let dir = temp_dir("dash");
    let mut args = vec!["optimize", "paper-ss", "--out", "-", "--objective", "ke"];
    args.extend_from_slice(&QUICK);
    let out = Command::new(env!("CARGO_BIN_EXE_acld"))
        .args(&args)
        .current_dir(&dir)
        .output()
        .unwrap();
    let (stdout, stderr) = (
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr),
    );
    assert!(out.status.success(), "{stderr}");
    let s = Scenario::from_toml_str(&stdout).unwrap();
    assert!(s.description.contains("acld optimize"), "{}", s.description);
    assert!(stderr.contains("standard output"), "{stderr}");
    let left: Vec<_> = std::fs::read_dir(&dir).unwrap().collect();
    assert!(left.is_empty(), "files written: {left:?}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Issue 14 item 7: a point force at a support with no pressure excites nothing;
/// optimize (and tune on a response objective) refuse it at once instead of
/// minimizing rounding noise (-250 dB re 1e-12 J), and an earlier file is kept.
#[test]
fn a_load_that_excites_nothing_is_refused_before_the_search() {
    let dir = temp_dir("nothing");
    let (_, text, _) = acld(&["scenario", "show", "paper-ss"]);
    let text = text.replace(
        "[excitation]\npressure = 1.0",
        "[excitation]\npressure = 0.0\n\n[[excitation.point_force]]\nat = 1.0\nforce = 1.0",
    );
    assert!(text.contains("point_force"));
    let src = dir.join("support.toml");
    std::fs::write(&src, &text).unwrap();
    let out = dir.join("earlier.toml");
    std::fs::write(&out, "earlier").unwrap();
    let (code, _, err) = run(src.to_str().unwrap(), &out, &["--objective", "ke"]);
    assert_ne!(code, 0);
    assert!(
        err.contains("excites nothing") && err.contains("nothing written"),
        "{err}"
    );
    assert!(!err.contains("cost evaluations"), "the search ran: {err}");
    assert_eq!(std::fs::read_to_string(&out).unwrap(), "earlier");
    assert!(!out.with_extension("svg").exists());
    let (code, _, err) = acld(&[
        "tune",
        src.to_str().unwrap(),
        "--sensor",
        "0.5",
        "--objective",
        "ke",
        "--band",
        "20-200",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_ne!(code, 0);
    assert!(err.contains("excites nothing"), "{err}");
    assert_eq!(std::fs::read_to_string(&out).unwrap(), "earlier");
    let _ = std::fs::remove_dir_all(&dir);
}
