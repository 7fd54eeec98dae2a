//! `acld control`: the JSON contract, `at` only with --freq, bad flags, the figures.
#![cfg(feature = "control")]

use acld_testkit::cli::Cli;

/// The program; temporary folders `acld-control-*`.
const ACLD: Cli = Cli::new(env!("CARGO_BIN_EXE_acld"), "acld-control");

fn acld(args: &[&str]) -> (bool, String, String) {
    ACLD.run(args).success_parts()
}

/// `acld control` on the cantilever with its tip sensed, then `extra`.
fn tip(extra: &[&str]) -> (bool, String, String) {
    acld(&[&["control", "paper-cantilever", "--sensor", "1"][..], extra].concat())
}

#[test]
fn json_has_the_issue_keys_and_at_only_with_freq() {
    // Proportional gain 3e5.
    let kp = |extra: &[&str]| tip(&[&["--kp", "3e5", "--json"][..], extra].concat());
    let (ok, out, err) = kp(&[]);
    assert!(ok, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    for key in [
        "stable",
        "max_real_part",
        "gain_margin_db",
        "phase_margin_deg",
        "closed_loop_modes",
        "resolves_to_hz",
    ] {
        assert!(v.get(key).is_some(), "{key}");
    }
    assert!(v.get("at").is_none());
    assert_eq!(v["stable"], true);
    let first = &v["closed_loop_modes"][0];
    // The issue's independent FE model: 29.995 Hz, eta 0.0891.
    assert!((first["freq_hz"].as_f64().unwrap() - 29.995).abs() < 0.01);
    assert!((first["loss_factor"].as_f64().unwrap() - 0.0891).abs() < 0.0005);
    let (ok, out, _) = kp(&["--freq", "29"]);
    assert!(ok);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let at = &v["at"];
    assert_eq!(at["freq_hz"], 29.0);
    assert!(at["kinetic_energy_db"].as_f64().unwrap().is_finite());
    let volt = &at["voltages"][0];
    let (re, im, abs) = (
        volt["re"].as_f64().unwrap(),
        volt["im"].as_f64().unwrap(),
        volt["abs"].as_f64().unwrap(),
    );
    assert!((re.hypot(im) - abs).abs() < 1e-12 * abs);
}

#[test]
fn a_loop_that_never_crosses_has_null_margins() {
    // Zero gain: L = 0 never reaches the unit circle nor the negative real axis.
    let (ok, out, _) = acld(&["control", "paper-ss", "--sensor", "0.5", "--json"]);
    assert!(ok);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert!(v["gain_margin_db"].is_null() && v["phase_margin_deg"].is_null());
}

#[test]
fn bad_input_names_the_flag() {
    for (args, flag) in [
        (vec!["control", "paper-ss", "--sensor", "1.5"], "--sensor"),
        (vec!["control", "paper-ss", "--sensor", "tip"], "--sensor"),
        (
            vec!["control", "paper-ss", "--sensor", "0.5", "--kd", "inf"],
            "--kd",
        ),
        (
            vec!["control", "paper-ss", "--sensor", "0.5", "--cutoff", "-3"],
            "--cutoff",
        ),
        (
            vec!["control", "paper-ss", "--sensor", "0.5", "--freq", "0"],
            "--freq",
        ),
    ] {
        let out = ACLD.refused(&args, &[flag]);
        assert!(out.is_empty(), "{args:?}: {out}");
    }
}

#[test]
fn sweep_writes_csv_and_figures() {
    let dir = ACLD.temp_file("sweep");
    let d = dir.to_str().unwrap();
    // 20-200 Hz into `d`.
    let sweep =
        |extra: &[&str]| tip(&[&["--from", "20", "--to", "200", "--out", d][..], extra].concat());
    let (ok, _, err) = sweep(&["--kp", "3e5", "--points", "12"]);
    assert!(ok, "{err}");
    let csv = std::fs::read_to_string(dir.join("control.csv")).unwrap();
    // The first columns, in place (columns are only added after them).
    assert!(csv.starts_with("freq_hz,closed_loop_ke_db,passive_ke_db,max_ke_db,v1_abs_v,closed_loop_power_db,passive_power_db,max_power_db,min_ke_ke_db,min_power_power_db,"));
    assert_eq!(csv.lines().count(), 13);
    assert!(!csv.contains("NaN") && !csv.contains("inf"));
    for f in [
        "loop.csv",
        "root_locus.csv",
        "control_ke.svg",
        "control_power.svg",
        "loop_bode.svg",
        "loop_phase.svg",
        "nyquist.svg",
        "root_locus.svg",
    ] {
        assert!(dir.join(f).is_file(), "{f}");
    }
    // The ideal strategies bound the loop: min-ke's energy and min-power's sound power
    // are at most the closed loop's at every frequency.
    for row in csv.lines().skip(1) {
        let c: Vec<f64> = row.split(',').map(|x| x.parse().unwrap()).collect();
        assert!(c[8] <= c[1] + 1e-9, "{row}");
        assert!(c[9] <= c[5] + 1e-9, "{row}");
    }
    // At zero gain the loop is the passive beam: two computations of KE and sound power.
    let (ok, _, err) = sweep(&["--points", "5"]);
    assert!(ok, "{err}");
    let csv = std::fs::read_to_string(dir.join("control.csv")).unwrap();
    for row in csv.lines().skip(1) {
        let c: Vec<f64> = row.split(',').map(|x| x.parse().unwrap()).collect();
        assert!((c[1] - c[2]).abs() < 1e-9, "{row}");
        assert!((c[5] - c[6]).abs() < 1e-9, "{row}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The columns of a CSV by header name.
fn columns(csv: &str) -> Vec<(String, Vec<f64>)> {
    let mut lines = csv.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    let rows: Vec<Vec<f64>> = lines
        .map(|r| r.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    header
        .into_iter()
        .enumerate()
        .map(|(i, h)| (h, rows.iter().map(|r| r[i]).collect()))
        .collect()
}

fn column<'a>(cols: &'a [(String, Vec<f64>)], name: &str) -> &'a [f64] {
    &cols
        .iter()
        .find(|c| c.0 == name)
        .unwrap_or_else(|| panic!("{name}"))
        .1
}

#[test]
fn control_csv_has_the_loops_loss_factor_and_the_papers_rule() {
    let dir = ACLD.temp_file("eta");
    let d = dir.to_str().unwrap();
    let sweep = |extra: &[&str]| {
        let base = [
            "control",
            "paper-cantilever",
            "--sensor",
            "1",
            "--from",
            "20",
            "--to",
            "400",
            "--points",
            "15",
            "--out",
            d,
        ];
        let (ok, _, err) = acld(&[&base[..], extra].concat());
        assert!(ok, "{err}");
        std::fs::read_to_string(dir.join("control.csv")).unwrap()
    };
    let csv = sweep(&["--kp", "3e5"]);
    // Added after the first columns, which stay where they were.
    assert!(csv.starts_with("freq_hz,closed_loop_ke_db,passive_ke_db,max_ke_db,v1_abs_v,closed_loop_power_db,passive_power_db,max_power_db,min_ke_ke_db,min_power_power_db,closed_loop_loss_factor,passive_loss_factor,paper_loss_factor,max_loss_factor,paper_ke_db,paper_power_db\n"), "{}", csv.lines().next().unwrap());
    let cols = columns(&csv);
    let (closed, max, paper) = (
        column(&cols, "closed_loop_loss_factor"),
        column(&cols, "max_loss_factor"),
        column(&cols, "paper_loss_factor"),
    );
    // The loop's voltage is one voltage among all: the maximum bounds its loss factor
    // (Eq. 20 of the loop's own solve against the eigen maximizer), and the paper's.
    for i in 0..closed.len() {
        assert!(
            closed[i] > 0.0 && closed[i] <= max[i] * (1.0 + 1e-9),
            "row {i}"
        );
        assert!(
            paper[i] > 0.0 && paper[i] <= max[i] * (1.0 + 1e-9),
            "row {i}"
        );
    }
    // The loop adds damping at its first resonance (29.995 Hz, eta 0.0891 against
    // 0.0449 passive): the closed loop beats passive somewhere in the band.
    let passive = column(&cols, "passive_loss_factor");
    assert!(closed.iter().zip(passive).any(|(c, p)| c > p));
    // At zero gain the loop is the passive beam: its Eq. 20 equals the evaluator's.
    let cols = columns(&sweep(&[]));
    let (closed, passive) = (
        column(&cols, "closed_loop_loss_factor"),
        column(&cols, "passive_loss_factor"),
    );
    for (c, p) in closed.iter().zip(passive) {
        // Two computations: the loop's q-forms and the evaluator's pencil (Eq. 20).
        assert!((c - p).abs() <= 1e-7 * p, "{c} vs {p}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The keys of `control --json` present in every case (`at` only with --freq).
const ALWAYS: [&str; 14] = [
    "stable",
    "max_real_part",
    "gain_margin_db",
    "phase_margin_deg",
    "closed_loop_modes",
    "resolves_to_hz",
    "stable_in_resolved_band",
    "max_real_part_in_resolved_band",
    "unresolved_unstable_poles",
    "lowest_unresolved_unstable_hz",
    "margins_to_hz",
    "unresolved_crossings",
    "stability_tolerance",
    "stable_decided_by_unresolved_poles",
];

fn control_json(args: &[&str]) -> serde_json::Value {
    let (ok, out, err) = acld(&[&["control"], args, &["--json"]].concat());
    assert!(ok, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    for key in ALWAYS {
        assert!(v.get(key).is_some(), "{args:?}: {key} missing");
    }
    v
}

#[test]
fn several_loops_have_every_key_and_margins() {
    let two = [
        "paper-ss",
        "--patches",
        "0.1-0.3,0.55-0.8",
        "--sensor",
        "extension",
    ];
    // Collocated rate feedback of the dissipative sign: stable, the loci never reach
    // the negative real axis (no gain margin).
    let v = control_json(&[&two[..], &["--kd", "-1e4"]].concat());
    assert_eq!(v["stable"], true);
    assert!(v["gain_margin_db"].is_null(), "{v}");
    assert!(v["margins_to_hz"].as_f64().unwrap() > 1000.0);
    // The other sign is unstable; a gain margin, where one is found, says the gains
    // must shrink.
    let v = control_json(&[&two[..], &["--kd", "1e4"]].concat());
    assert_eq!(v["stable"], false, "{v}");
    assert!(
        v["gain_margin_db"].as_f64().is_none_or(|gm| gm < 0.0),
        "{v}"
    );
    // One loop keeps its keys too.
    control_json(&["paper-cantilever", "--sensor", "1", "--kp", "3e5"]);
}

#[test]
fn the_verdict_says_its_tolerance_and_what_rests_on_mesh_poles() {
    // The cantilever tip at KP 1.9e6: the largest real part is within the tolerance.
    let v = control_json(&["paper-cantilever", "--sensor", "1", "--kp", "1.9e6"]);
    let tol = v["stability_tolerance"].as_f64().unwrap();
    let max_re = v["max_real_part"].as_f64().unwrap();
    assert!(tol > 0.0 && max_re <= tol, "{max_re} vs {tol}");
    assert_eq!(v["stable"], max_re <= tol);
    // stable_decided_by_unresolved_poles: stable false while the resolved band is stable.
    for kp in ["1.9e6", "2.05e6"] {
        let v = control_json(&["paper-cantilever", "--sensor", "1", "--kp", kp]);
        let decided = v["stable"] == false && v["stable_in_resolved_band"] == true;
        assert_eq!(
            v["stable_decided_by_unresolved_poles"], decided,
            "{kp}: {v}"
        );
        if decided {
            assert!(v["unresolved_unstable_poles"].as_u64().unwrap() > 0);
            let (ok, out, _) = acld(&["control", "paper-cantilever", "--sensor", "1", "--kp", kp]);
            assert!(ok && out.contains("needs a refined mesh"), "{out}");
        }
    }
}

#[test]
fn a_temperature_shifted_modulus_is_accepted() {
    let wlf = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/examples/materials/paper-ss-wlf.toml"
    );
    let cold = control_json(&[
        wlf,
        "--temperature",
        "10",
        "--sensor",
        "0.5",
        "--kp",
        "-1.2e6",
    ]);
    let warm = control_json(&[
        wlf,
        "--temperature",
        "30",
        "--sensor",
        "0.5",
        "--kp",
        "-1.2e6",
    ]);
    // The core softens when warm: the first closed-loop mode is lower.
    let f = |v: &serde_json::Value| v["closed_loop_modes"][0]["freq_hz"].as_f64().unwrap();
    assert!(f(&warm) < f(&cold), "{} {}", f(&warm), f(&cold));
    let out = ACLD.temp_file("wlf.csv");
    let (ok, _, err) = acld(&[
        "simulate",
        wlf,
        "--temperature",
        "30",
        "--sensor",
        "0.5",
        "--kp",
        "-1.2e6",
        "--input",
        "impulse",
        "--duration",
        "0.01",
        "--no-figure",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    assert!(std::fs::read_to_string(&out).unwrap().lines().count() > 100);
    std::fs::remove_file(&out).unwrap();
}
