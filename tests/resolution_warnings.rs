//! Issue 15, item 2: an answer warns only where it misses the target, by one rule
//! in `eval` and `sweep` (the second solve on a finer mesh). Each verdict is
//! checked against the true error: the answer against an independent solve on a
//! mesh several times finer (40-80 elements of order 8).

use acld::core::layout::Method;
use acld::core::{scenarios, Layout, Scenario};
use acld::evaluate::{Evaluator, EvaluatorOptions, PointResult};
use acld_testkit::cli::Cli;

const ACLD: Cli = Cli::new(env!("CARGO_BIN_EXE_acld"), "acld-warn");

fn pinned(name: &str, elements: usize) -> Scenario {
    let mut s = scenarios::builtin(name).unwrap();
    s.discretization.method = Method::Elements;
    s.discretization.elements = elements;
    s.discretization.order = 8;
    s.discretization.follow_frequency = false;
    s
}

fn truth(name: &str, freq_hz: f64, n: usize) -> PointResult {
    Evaluator::new(
        &Layout::new(pinned(name, n)).unwrap(),
        EvaluatorOptions {
            solver: None,
            sound_power: false,
        },
    )
    .unwrap()
    .evaluate(freq_hz)
    .unwrap()
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// One CSV row's answer: frequency, passive and max loss factors, the max
/// voltages (complex) and the largest per-point estimate.
struct Answer {
    freq_hz: f64,
    passive: f64,
    max: f64,
    v: Vec<(f64, f64)>,
    per_point: f64,
}

fn read_csv(path: &std::path::Path) -> Vec<Answer> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| h.starts_with(name)).unwrap();
    let (f, p, m) = (
        col("freq [Hz]"),
        col("passive_loss_factor"),
        col("max_loss_factor"),
    );
    let est: Vec<usize> = (0..header.len())
        .filter(|&i| header[i].starts_with("est_rel_err"))
        .collect();
    let volts: Vec<(usize, usize)> = (1..)
        .map_while(|k| {
            let a = header
                .iter()
                .position(|h| h.starts_with(&format!("max_V{k}_abs")))?;
            Some((a, a + 1))
        })
        .collect();
    lines
        .map(|l| {
            let c: Vec<&str> = l.split(',').collect();
            let x = |i: usize| c[i].parse::<f64>().unwrap_or(0.0);
            Answer {
                freq_hz: x(f),
                passive: x(p),
                max: x(m),
                v: volts
                    .iter()
                    .map(|&(a, ph)| {
                        let (r, t) = (x(a), x(ph).to_radians());
                        (r * t.cos(), r * t.sin())
                    })
                    .collect(),
                per_point: est.iter().map(|&i| x(i)).fold(0.0, f64::max),
            }
        })
        .collect()
}

/// The true relative error of an answer (the largest of the loss factors' and
/// the voltages').
fn true_error(name: &str, a: &Answer) -> f64 {
    true_error_on(name, a, if a.freq_hz <= 2000.0 { 40 } else { 80 })
}

/// The same against `n` elements of order 8.
fn true_error_on(name: &str, a: &Answer, n: usize) -> f64 {
    let t = truth(name, a.freq_hz, n);
    let tv = &t.max().unwrap().voltages;
    let (mut d, mut n) = (0.0, 0.0);
    for (x, y) in a.v.iter().zip(tv) {
        d += (x.0 - y.re).powi(2) + (x.1 - y.im).powi(2);
        n += y.re * y.re + y.im * y.im;
    }
    rel(a.passive, t.strategies.passive().loss_factor)
        .max(rel(a.max, t.max().unwrap().loss_factor))
        .max((d / n).sqrt())
}

/// A default sweep of each paper beam, over its default band and from 1 Hz to
/// 10 kHz, says no warning; and that silence is right: where the per-point
/// estimate (an upper bound) goes above 1e-4, the true error stays below it.
/// Before the one rule, paper-clamped's default band warned 5.1e-4 at 273.5 Hz
/// (true 1e-7) and the 10 kHz sweeps of paper-ss and paper-cantilever warned.
#[test]
fn default_sweeps_of_the_paper_beams_do_not_warn_and_meet_the_target() {
    let dir = ACLD.temp_dir("defaults");
    for name in ["paper-ss", "paper-clamped", "paper-cantilever"] {
        for band in [
            &[][..],
            &["--from", "1", "--to", "10000", "--points", "400", "--log"],
        ] {
            let out = dir.join(format!("{name}.csv"));
            let mut args = vec![
                "sweep",
                name,
                "--no-sound-power",
                "--out",
                out.to_str().unwrap(),
            ];
            args.extend_from_slice(band);
            let (code, _, err) = ACLD.run(&args).parts();
            assert_eq!(code, 0, "{args:?}: {err}");
            assert!(!err.contains("warning"), "{args:?}: {err}");
            let rows = read_csv(&out);
            assert!(rows.len() >= 100, "{}", rows.len());
            for a in rows.iter().filter(|a| a.per_point > 1e-4) {
                let e = true_error(name, a);
                assert!(e < 1e-4, "{name} {} Hz: true error {e:e}", a.freq_hz);
            }
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// The first number of `text` after `key`.
fn number_after(text: &str, key: &str) -> f64 {
    let rest = &text[text.find(key).unwrap_or_else(|| panic!("{key}: {text}")) + key.len()..];
    let end = rest
        .find(|c: char| !(c.is_ascii_digit() || c == '.' || c == 'e' || c == '-'))
        .unwrap_or(rest.len());
    rest[..end].parse().unwrap()
}

/// A sweep on an explicit coarse mesh (3 elements to 10 kHz) does miss, and says
/// so: the warning names the mesh, its frequency's true error is above the target
/// and `eval` at that frequency warns by the same rule; `eval` is silent where the
/// default sweep is (paper-clamped at 273.5 Hz).
#[test]
fn a_coarse_mesh_that_misses_is_warned_about_by_sweep_and_eval() {
    let dir = ACLD.temp_dir("coarse");
    let out = dir.join("coarse.csv");
    let (code, _, err) = ACLD
        .run(&[
            "sweep",
            "paper-ss",
            "--elements",
            "3",
            "--from",
            "1",
            "--to",
            "10000",
            "--points",
            "400",
            "--log",
            "--no-sound-power",
            "--out",
            out.to_str().unwrap(),
        ])
        .parts();
    assert_eq!(code, 0, "{err}");
    assert!(
        err.contains("the 3 elements of order 8 miss the 1e-4 target"),
        "{err}"
    );
    let at = number_after(&err, "warning: at ");
    let rows = read_csv(&out);
    let row = rows
        .iter()
        .min_by(|a, b| (a.freq_hz - at).abs().total_cmp(&(b.freq_hz - at).abs()))
        .unwrap();
    assert!((row.freq_hz - at).abs() < 0.1, "{} vs {at}", row.freq_hz);
    let e = true_error("paper-ss", row);
    assert!(e > 1e-4, "{at} Hz: true error {e:e}");
    let f = format!("{}", row.freq_hz);
    let (code, _, err) = ACLD
        .run(&[
            "eval",
            "paper-ss",
            "--elements",
            "3",
            "--freq",
            &f,
            "--no-sound-power",
        ])
        .parts();
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("miss the 1e-4 target"), "{err}");
    let (code, _, err) = ACLD
        .run(&[
            "eval",
            "paper-clamped",
            "--freq",
            "273.5",
            "--no-sound-power",
        ])
        .parts();
    assert_eq!(code, 0, "{err}");
    assert!(!err.contains("warning"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// `--accuracy 1e-6` on a 10 Hz-10 kHz sweep checks the band it serves (every
/// grid point), by the warnings' rule: no warning follows its choice, and every
/// row of the sweep meets 1e-6 against 80 elements (before, it checked 9
/// frequencies, picked 15 elements on paper-cantilever and then warned at 7371
/// Hz).
#[test]
fn accuracy_picks_sizes_that_meet_it_at_every_grid_point() {
    let dir = ACLD.temp_dir("accuracy");
    for name in ["paper-ss", "paper-cantilever"] {
        let out = dir.join(format!("{name}.csv"));
        let (code, _, err) = ACLD
            .run(&[
                "sweep",
                name,
                "--from",
                "10",
                "--to",
                "10000",
                "--points",
                "200",
                "--log",
                "--accuracy",
                "1e-6",
                "--no-sound-power",
                "--out",
                out.to_str().unwrap(),
            ])
            .parts();
        assert_eq!(code, 0, "{err}");
        assert!(err.contains("--accuracy 1e-6: elements"), "{err}");
        assert!(!err.contains("warning"), "{name}: {err}");
        let rows = read_csv(&out);
        assert_eq!(rows.len(), 200);
        let worst = rows
            .iter()
            .map(|a| (true_error_on(name, a, 80), a.freq_hz))
            .fold((0.0, 0.0), |w, x| if x.0 > w.0 { x } else { w });
        assert!(
            worst.0 < 1e-6,
            "{name}: true error {:e} at {} Hz",
            worst.0,
            worst.1
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

fn modes_json(args: &[&str]) -> (serde_json::Value, String) {
    let mut all = vec!["modes", "--json"];
    all.extend_from_slice(args);
    let (code, out, err) = ACLD.run(&all).parts();
    assert_eq!(code, 0, "{all:?}: {err}");
    (serde_json::from_str(&out).unwrap(), err)
}

fn freqs(v: &serde_json::Value) -> Vec<f64> {
    v["natural_frequencies_hz"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

/// `modes` warns from the first mode beyond the target, naming it and the flag
/// that fixes it, and only then: against 60 elements (three times the check's
/// reference), every mode before the one named meets 1e-4 and the one named does
/// not; 20 modes, or 30 on 20 elements, say nothing. `--json` carries the
/// discretization.
#[test]
fn modes_warn_from_the_first_mode_beyond_the_target() {
    for name in ["paper-ss", "paper-cantilever"] {
        let (v, err) = modes_json(&[name, "--count", "30"]);
        let first = number_after(&err, "warning: from mode ") as usize;
        assert!(err.contains("--elements"), "{err}");
        assert!(err.contains("10 elements of order 8"), "{err}");
        assert_eq!(v["discretization"]["method"], "finite-elements");
        assert_eq!(v["discretization"]["elements"], 10);
        assert_eq!(v["discretization"]["order"], 8);
        let (t, _) = modes_json(&[name, "--count", "30", "--elements", "60"]);
        let (f, t) = (freqs(&v), freqs(&t));
        for i in 0..first - 1 {
            assert!(
                rel(f[i], t[i]) <= 1e-4,
                "{name} mode {}: {:e}",
                i + 1,
                rel(f[i], t[i])
            );
        }
        assert!(
            rel(f[first - 1], t[first - 1]) > 1e-4,
            "{name} mode {first}"
        );

        let (_, err) = modes_json(&[name, "--count", "20"]);
        assert!(!err.contains("warning"), "{err}");
        let (_, err) = modes_json(&[name, "--count", "30", "--elements", "20"]);
        assert!(!err.contains("warning"), "{err}");
    }
    let (v, err) = modes_json(&["paper-ss", "--count", "30", "--modes-flexural", "30"]);
    assert_eq!(v["discretization"]["method"], "assumed-modes");
    assert!(
        err.contains("assumed modes 30/12 miss") && err.contains("--modes-flexural"),
        "{err}"
    );
}
