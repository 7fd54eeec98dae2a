//! Snapshots that guard against *unintended* change: the `eval --json` document of
//! each embedded scenario at a few frequencies, and the summary of a coarse
//! `reproduce` run, with every number rounded to 6 significant digits (4 in the
//! summary, as the summary itself rounds) so that round-off from a reordered
//! floating-point sum does not show, while any change of the model, a backend or a
//! measure does.
//!
//! A failing snapshot is a question, not a verdict: if the change was intended,
//! re-accept with `INSTA_UPDATE=always cargo test --release -p acld-bench` (or
//! `cargo insta accept`) and commit the updated `tests/snapshots/*.snap` files.
//! cargo-insta is not needed to run these tests.

use acld::evaluate::{Evaluator, EvaluatorOptions};
use acld_bench::{layout, round_json};

const FREQS_HZ: [f64; 4] = [20.0, 80.0, 250.0, 700.0];

/// Numbers this small relative to 1 are round-off (e.g. a certificate gap of 1e-17).
fn zero_noise(v: &mut serde_json::Value, key: &str) {
    use serde_json::Value;
    match v {
        Value::Object(o) => {
            for (k, x) in o.iter_mut() {
                if k == key {
                    if let Some(f) = x.as_f64() {
                        if f.abs() < 1e-9 {
                            *x = Value::from(0.0);
                        }
                    }
                } else {
                    zero_noise(x, key);
                }
            }
        }
        Value::Array(a) => a.iter_mut().for_each(|x| zero_noise(x, key)),
        _ => {}
    }
}

#[test]
fn eval_json_of_each_scenario() {
    for name in acld_core::scenarios::names() {
        let mut s = acld_core::scenarios::builtin(name).expect("scenario");
        // The guarded numbers stay on one mesh (10 elements of order 8): the
        // default count follows the frequency (issue 15), whose values
        // tests/converged_defaults.rs checks against a converged reference.
        s.discretization.follow_frequency = false;
        let ev = Evaluator::new(&layout(s), EvaluatorOptions::default()).expect("evaluator");
        for f in FREQS_HZ {
            let point = ev.evaluate(f).expect("point");
            let mut v = serde_json::to_value(&point).expect("json");
            zero_noise(&mut v, "certificate_gap");
            round_json(&mut v, 6);
            let text = serde_json::to_string_pretty(&v).expect("json");
            insta::assert_snapshot!(format!("eval-{name}-{f}hz"), text);
        }
    }
}

#[test]
fn reproduce_summary() {
    let dir = tempfile::tempdir().expect("tempdir");
    let opts = acld::report::ReproduceOptions {
        out_dir: dir.path().to_path_buf(),
        step_hz: 5.0,
        ..Default::default()
    };
    let done = acld::report::reproduce(&opts).expect("reproduce");
    let mut v = serde_json::to_value(&done.summary).expect("json");
    round_json(&mut v, 4);
    insta::assert_snapshot!(
        "reproduce-summary-5hz",
        serde_json::to_string_pretty(&v).expect("json")
    );
}
