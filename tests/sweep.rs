//! Sweeps, frequency responses and the reproduce run, through the library.

use acld::core::{c64, scenarios, Layout, Model};
use acld::evaluate::{Evaluator, EvaluatorOptions};
use acld::report::{self, summary, ReproduceOptions};
use acld::sweep::{self, Grid};
use std::f64::consts::PI;
use std::path::PathBuf;

fn layout(name: &str) -> Layout {
    Layout::new(scenarios::builtin(name).unwrap()).unwrap()
}

fn grid(from_hz: f64, to_hz: f64, step_hz: f64) -> Vec<f64> {
    Grid::Step {
        from_hz,
        to_hz,
        step_hz,
    }
    .frequencies()
    .unwrap()
}

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("acld-test-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn one_and_two_threads_give_identical_rows() {
    let ev = Evaluator::new(&layout("paper-ss"), EvaluatorOptions::default()).unwrap();
    let freqs = grid(1.0, 1000.0, 12.5);
    let pool = |n| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .unwrap()
    };
    let one = pool(1).install(|| sweep::run(&ev, &freqs));
    let two = pool(2).install(|| sweep::run(&ev, &freqs));
    assert_eq!(one.len(), freqs.len());
    assert_eq!(one, two);
    assert_eq!(sweep::csv(&one, 1, true), sweep::csv(&two, 1, true));
    for (r, f) in one.iter().zip(&freqs) {
        assert_eq!(r.freq_hz, *f);
    }
}

fn check_csv(text: &str) -> (Vec<String>, Vec<Vec<String>>) {
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    for h in &header {
        assert!(
            h.contains('[') && h.ends_with(']'),
            "column `{h}` names no unit"
        );
    }
    let rows: Vec<Vec<String>> = lines
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    for row in &rows {
        assert_eq!(row.len(), header.len());
        for (h, c) in header.iter().zip(row) {
            let low = c.to_ascii_lowercase();
            assert!(!low.contains("nan") && !low.contains("inf"), "{h} = {c}");
            if !h.contains("status") && !c.is_empty() {
                let x: f64 = c.parse().unwrap_or_else(|_| panic!("{h} = {c}"));
                assert!(x.is_finite());
            }
        }
    }
    (header, rows)
}

#[test]
fn csv_has_units_and_only_finite_numbers() {
    let ev = Evaluator::new(&layout("paper-clamped"), EvaluatorOptions::default()).unwrap();
    let rows = sweep::run(&ev, &grid(1.0, 1000.0, 25.0));
    let (header, data) = check_csv(&sweep::csv(&rows, 1, true));
    assert_eq!(header[0], "freq [Hz]");
    assert!(header.iter().any(|h| h == "max_SWL [dB re 1e-12 W]"));
    assert!(header.iter().any(|h| h == "bare_KE [dB re 1e-12 J]"));
    assert!(header.iter().any(|h| h == "paper_d2eta_dVdV* [1/V^2]"));
    let status = header
        .iter()
        .position(|h| h.starts_with("max_status"))
        .unwrap();
    assert!(data.iter().all(|r| r[status] == "ok"));
}

#[test]
fn a_failing_strategy_leaves_empty_cells_and_says_why() {
    // Two patches: the paper's rule (Eq. 23) is single-patch only.
    let s = scenarios::builtin("paper-ss")
        .unwrap()
        .with_patch_extents(&[(0.1, 0.3), (0.6, 0.8)])
        .unwrap();
    let ev = Evaluator::new(
        &Layout::new(s).unwrap(),
        EvaluatorOptions {
            solver: None,
            sound_power: false,
        },
    )
    .unwrap();
    let rows = sweep::run(&ev, &grid(50.0, 250.0, 50.0));
    let (header, data) = check_csv(&sweep::csv(&rows, 2, false));
    assert!(!header.iter().any(|h| h.contains("SWL")));
    let status = header
        .iter()
        .position(|h| h.starts_with("paper_status"))
        .unwrap();
    let lf = header
        .iter()
        .position(|h| h.starts_with("paper_loss_factor"))
        .unwrap();
    let max_v2 = header
        .iter()
        .position(|h| h.starts_with("max_V2_abs"))
        .unwrap();
    for r in &data {
        assert_eq!(r[status], "unsupported");
        assert!(r[lf].is_empty());
        assert!(!r[max_v2].is_empty());
    }
}

#[test]
fn frf_per_volt_equals_the_model() {
    let model = Model::new(&layout("validation")).unwrap();
    let freqs = grid(5.0, 400.0, 15.0);
    let rows = sweep::frf(&model, 1.0, &freqs).unwrap();
    for r in &rows {
        let resp = model.response(2.0 * PI * r.freq_hz).unwrap();
        // 1 V minus 0 V: the response to the voltage alone.
        let q1 = resp.amplitudes(&[c64::new(1.0, 0.0)]);
        let q0 = resp.amplitudes(&[c64::new(0.0, 0.0)]);
        let dq: Vec<c64> = q1.iter().zip(&q0).map(|(a, b)| a - b).collect();
        let want = model.displacement(&dq, 1.0);
        let got = r.result.as_ref().unwrap();
        assert!(
            (got.per_volt - want).norm() <= 1e-9 * want.norm(),
            "{}",
            r.freq_hz
        );
        // Per pascal: the load alone at 1 Pa.
        let want_pa = model.displacement(&q0, 1.0);
        let got_pa = got.per_pascal.unwrap();
        assert!((got_pa - want_pa).norm() <= 1e-9 * want_pa.norm());
    }
    let text = sweep::frf_csv(&rows, 1.0);
    check_csv(&text);
    assert!(text.lines().next().unwrap().contains("[m/V]"));
}

fn coarse(dir: &std::path::Path) -> ReproduceOptions {
    ReproduceOptions {
        out_dir: dir.to_path_buf(),
        step_hz: 7.0,
        ..Default::default()
    }
}

#[test]
fn reproduce_writes_every_file() {
    let dir = temp_dir("reproduce");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("keep.txt"), "mine").unwrap();
    let done = report::reproduce(&coarse(&dir)).unwrap();
    let mut expected = vec![
        "summary.json".to_string(),
        "report.md".into(),
        "fig12-second-variation.svg".into(),
        "validation/sweep.csv".into(),
        "validation/frf.csv".into(),
        "validation/fig05-frf.svg".into(),
        "validation/slide.csv".into(),
        "validation/slide.svg".into(),
    ];
    for (name, _, figs) in report::BEAMS {
        expected.push(format!("{name}/sweep.csv"));
        expected.push(format!("{name}/fig{:02}-voltage.svg", figs[0]));
        expected.push(format!("{name}/fig{:02}-loss-factor.svg", figs[1]));
        expected.push(format!("{name}/fig{:02}-kinetic-energy.svg", figs[2]));
        expected.push(format!("{name}/fig{:02}-sound-power.svg", figs[3]));
        expected.push(format!("{name}/paper-rule-vs-max.svg"));
    }
    // The sections after the standard report (materials, sensitivity, layouts).
    for (name, _, _) in report::BEAMS {
        expected.push(format!("{name}/temperature-map.csv"));
        expected.push(format!("{name}/temperature-carpet.svg"));
        expected.push(format!("{name}/sensitivity.json"));
    }
    if cfg!(feature = "design") {
        expected.push("layouts.json".into());
    }
    if cfg!(feature = "control") {
        for (name, _, _) in report::BEAMS {
            expected.push(format!("{name}/tuning-ke.svg"));
        }
    }
    for f in &expected {
        let p = dir.join(f);
        let len = std::fs::metadata(&p).map(|m| m.len()).unwrap_or(0);
        assert!(len > 100, "{f} missing or empty");
        assert!(done.files.contains(&p), "{f} not reported");
    }
    assert_eq!(done.files.len(), expected.len());
    // Nothing else was touched, and no temporary file is left.
    assert_eq!(
        std::fs::read_to_string(dir.join("keep.txt")).unwrap(),
        "mine"
    );
    for e in walk(&dir) {
        assert!(!e.contains(".tmp-"), "left over: {e}");
    }
    let json = std::fs::read_to_string(dir.join("summary.json")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!(v["scenarios"].as_array().unwrap().len(), 4);
    assert!(!json.contains("NaN") && !json.contains("inf"));
    let md = std::fs::read_to_string(dir.join("report.md")).unwrap();
    for f in expected.iter().filter(|f| f.ends_with(".svg")) {
        assert!(
            md.contains(&format!("]({f})")),
            "report.md does not embed {f}"
        );
    }
    for f in expected.iter().filter(|f| f.ends_with(".csv")) {
        check_csv(&std::fs::read_to_string(dir.join(f)).unwrap());
    }
    // A second run into the same directory replaces the files.
    report::reproduce(&coarse(&dir)).unwrap();
    assert_eq!(
        std::fs::read_to_string(dir.join("keep.txt")).unwrap(),
        "mine"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

fn walk(dir: &std::path::Path) -> Vec<String> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            out.extend(walk(&p));
        } else {
            out.push(p.to_string_lossy().into_owned());
        }
    }
    out
}

#[test]
fn claims_are_built_from_the_computed_numbers() {
    let dir = temp_dir("claims");
    let done = report::reproduce(&coarse(&dir)).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    let mut s = done.summary;
    // The validation rows carry acld's frequencies and the percentages.
    let v = s.validation.clone().unwrap();
    let c = s
        .claims
        .iter()
        .find(|c| c.topic == "validation cantilever, mode 1")
        .unwrap();
    assert!(c.acld.contains(&v.acld_hz[0].to_string()));
    assert!(c
        .comment
        .contains(&format!("{:+.1}%", v.vs_experiment_pct[0])));
    // Change a computed number: the table follows.
    let ss = s
        .scenarios
        .iter_mut()
        .find(|x| x.name == "paper-ss")
        .unwrap();
    let m1 = ss.modes.iter_mut().find(|m| m.mode == 1).unwrap();
    m1.ke_reduction_db.bare_to_paper = Some(12.345);
    let claims = summary::claims(&s);
    let ke = claims
        .iter()
        .find(|c| {
            c.topic
                .starts_with("simply supported, mode 1: kinetic-energy")
        })
        .unwrap();
    assert!(ke.acld.contains("12.345 dB"), "{}", ke.acld);
    assert!(ke.comment.contains("-48.7 dB"), "{}", ke.comment);
    // The validation percentages themselves.
    let v = summary::Validation::new(&[26.5, 151.0], &[]);
    assert_eq!(v.vs_experiment_pct[0], 0.0);
    assert_eq!(v.vs_paper_model_pct[1], 0.0);
}
