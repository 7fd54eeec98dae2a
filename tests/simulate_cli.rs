//! `acld simulate` and the scenario's `[control]` table in `acld control`: the table
//! gives the same loop as the flags, flags override it, bad tables name the field, the
//! CSV's columns, `--out -`, and a failed run that leaves the old file.
#![cfg(feature = "control")]

use acld_testkit::cli::Cli;
use std::path::{Path, PathBuf};

/// The program; temporary folders `acld-simulate-*`.
const ACLD: Cli = Cli::new(env!("CARGO_BIN_EXE_acld"), "acld-simulate");

fn acld(args: &[&str]) -> (bool, String, String) {
    ACLD.run(args).success_parts()
}

fn dir(name: &str) -> PathBuf {
    ACLD.temp_dir(name)
}

/// The embedded cantilever with a `[control]` table appended.
fn scenario(d: &Path, control: &str) -> String {
    let s = acld::core::scenarios::builtin("paper-cantilever").unwrap();
    let text = format!("{}\n{control}", toml::to_string(&s).unwrap());
    let p = d.join("cantilever.toml");
    std::fs::write(&p, text).unwrap();
    p.to_str().unwrap().to_string()
}

/// The loop the tests run: the cantilever's tip sensor under a proportional gain.
const LOOP: [&str; 5] = ["paper-cantilever", "--sensor", "1", "--kp", "3e5"];

/// `COMMAND` on [`LOOP`] with `extra` flags.
fn on_loop(command: &str, extra: &[&str]) -> (bool, String, String) {
    let mut args = vec![command];
    args.extend(LOOP);
    args.extend(extra);
    acld(&args)
}

/// `simulate` of [`LOOP`]: a 3-cycle 30 Hz burst for 0.2 s in steps of 1 ms,
/// under 0.05 V, to `out`.
fn simulate_burst(out: &str) -> (bool, String, String) {
    on_loop(
        "simulate",
        &[
            "--input",
            "burst:30,3",
            "--duration",
            "0.2",
            "--step",
            "1e-3",
            "--max-voltage",
            "0.05",
            "--out",
            out,
        ],
    )
}

fn modes(json: &str) -> Vec<(f64, f64)> {
    let v: serde_json::Value = serde_json::from_str(json).unwrap();
    v["closed_loop_modes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| {
            (
                m["freq_hz"].as_f64().unwrap(),
                m["loss_factor"].as_f64().unwrap(),
            )
        })
        .collect()
}

#[test]
fn control_reads_the_table_and_flags_override_it() {
    let d = dir("table");
    let (ok, flags, err) = on_loop("control", &["--json"]);
    assert!(ok, "{err}");
    let f = scenario(&d, "[control]\nsensor = 1.0\nkp = [3.0e5]\n");
    let (ok, table, err) = acld(&["control", &f, "--json"]);
    assert!(ok, "{err}");
    assert_eq!(modes(&table), modes(&flags));
    // --kp replaces the table's gain, --sensor its sensor.
    let f = scenario(&d, "[control]\nsensor = 0.5\nkp = [1.0e5]\nkd = [0.0]\n");
    let (ok, over, err) = acld(&["control", &f, "--sensor", "1", "--kp", "3e5", "--json"]);
    assert!(ok, "{err}");
    assert_eq!(modes(&over), modes(&flags));
    // The same loop as a rational controller: H = 3e5 (no zeros, no poles).
    let f = scenario(
        &d,
        "[control]\nsensor = 1.0\n[[control.rational]]\ngain = 3.0e5\n",
    );
    let (ok, rat, err) = acld(&["control", &f, "--json"]);
    assert!(ok, "{err}");
    let (a, b) = (modes(&rat), modes(&flags));
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(&b) {
        assert!((x.0 - y.0).abs() <= 1e-9 * y.0 && (x.1 - y.1).abs() <= 1e-9);
    }
    // Other commands read the scenario and leave the table alone.
    let (ok, _, err) = acld(&["eval", &f, "--freq", "30"]);
    assert!(ok, "{err}");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn bad_tables_name_the_field() {
    let d = dir("bad");
    for (table, want) in [
        ("[control]\nsensor = 1.0\nkp = [nan]\n", "control.kp[1]"),
        ("[control]\nsensor = 1.0\nkp = [1.0, 2.0]\n", "control.kp"),
        ("[control]\nsensor = 2.0\nkp = [1.0]\n", "control.sensor"),
        (
            "[control]\nsensor = 1.0\nkp = [1.0]\ngains = 3\n",
            "unknown field",
        ),
        (
            "[control]\nsensor = 1.0\n[[control.rational]]\ngain = 1.0\npoles = [[3.0, 0.0]]\n",
            "control.rational[1].poles[1]",
        ),
    ] {
        let f = scenario(&d, table);
        for cmd in ["control", "simulate"] {
            let mut args = vec![cmd, f.as_str()];
            let out = d.join("r.csv");
            let out = out.to_str().unwrap();
            if cmd == "simulate" {
                args.extend(["--input", "step", "--duration", "0.01", "--out", out]);
            }
            let (ok, _, err) = acld(&args);
            assert!(!ok, "{table}");
            assert!(err.contains(want), "{cmd} {table:?}: {err}");
            assert!(!err.contains("panicked"), "{err}");
            assert!(!Path::new(out).exists());
        }
    }
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn simulate_writes_the_documented_columns_and_a_figure() {
    let d = dir("csv");
    let out = d.join("step.csv");
    let (ok, _, err) = simulate_burst(out.to_str().unwrap());
    assert!(ok, "{err}");
    let text = std::fs::read_to_string(&out).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next().unwrap(),
        "time_s,load_factor,y1,v1_v,kinetic_energy_j,stored_energy_j,load_work_j,actuator_work_j,dissipated_j,balance_j"
    );
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 201);
    for r in &rows {
        assert!(r.iter().all(|x| x.is_finite()));
        assert!(r[3].abs() <= 0.05 * (1.0 + 1e-12), "saturation: {}", r[3]);
        let scale = r[6].abs() + r[7].abs();
        assert!(r[9].abs() <= 1e-6 * scale.max(1e-30));
    }
    // The load is off after 3 cycles (0.1 s).
    assert!(rows[150][1] == 0.0);
    assert!(d.join("step.svg").exists());
    // --out - prints the same CSV on standard output and no figure.
    let (ok, stdout, err) = simulate_burst("-");
    assert!(ok, "{err}");
    assert_eq!(stdout, text);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn bad_flags_name_the_flag_and_keep_the_old_file() {
    let d = dir("flags");
    let out = d.join("old.csv");
    std::fs::write(&out, "old\n").unwrap();
    let o = out.to_str().unwrap();
    for (extra, want) in [
        (vec!["--input", "ramp", "--duration", "0.1"], "--input"),
        (vec!["--input", "burst:30", "--duration", "0.1"], "--input"),
        (
            vec!["--input", "burst:-3,2", "--duration", "0.1"],
            "--input",
        ),
        (vec!["--input", "step", "--duration", "-1"], "--duration"),
        (
            vec!["--input", "step", "--duration", "0.1", "--step", "0"],
            "--step",
        ),
        (
            vec!["--input", "step", "--duration", "1e3", "--step", "1e-7"],
            "--step",
        ),
        (
            vec![
                "--input",
                "step",
                "--duration",
                "0.1",
                "--max-voltage",
                "-2",
            ],
            "--max-voltage",
        ),
        (
            vec!["--input", "step", "--duration", "0.1", "--kd", "inf"],
            "--kd",
        ),
        (
            vec!["--input", "step", "--duration", "0.1", "--sensor", "2"],
            "--sensor",
        ),
    ] {
        let mut args = extra.clone();
        args.extend(["--out", o]);
        let (ok, _, err) = on_loop("simulate", &args);
        assert!(!ok, "{extra:?}");
        assert!(err.contains(want), "{extra:?}: {err}");
        assert!(!err.contains("panicked"), "{err}");
        assert_eq!(std::fs::read_to_string(&out).unwrap(), "old\n");
    }
    let _ = std::fs::remove_dir_all(&d);
}
