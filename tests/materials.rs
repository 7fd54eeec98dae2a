//! `acld material` and the temperature flags, as a user runs them.

use acld_testkit::cli::Cli;
use std::path::{Path, PathBuf};

/// The program; temporary folders `acld-materials-*`.
const ACLD: Cli = Cli::new(env!("CARGO_BIN_EXE_acld"), "acld-materials");

fn acld(args: &[&str]) -> (i32, String, String) {
    ACLD.run(args).parts()
}

fn examples() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/materials")
}

fn tmp(name: &str) -> PathBuf {
    ACLD.temp_file(name)
}

fn path(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// `material show FILE --freq FREQ --json`.
fn show_json(file: &Path, freq: &str) -> (i32, String, String) {
    acld(&["material", "show", path(file), "--freq", freq, "--json"])
}

/// `(storage_pa, loss_factor)` of `material show --json`'s output.
fn modulus(json: &str) -> (f64, f64) {
    let v: serde_json::Value = serde_json::from_str(json).unwrap();
    (
        v["storage_pa"].as_f64().unwrap(),
        v["loss_factor"].as_f64().unwrap(),
    )
}

/// `material fit DATA --model MODEL [EXTRA...] --out OUT`.
fn fit(data: &str, model: &str, extra: &[&str], out: &str) -> (i32, String, String) {
    let mut args = vec!["material", "fit", data, "--model", model];
    args.extend(extra);
    args.extend(["--out", out]);
    acld(&args)
}

/// `sweep SCENARIO --temperature T` over 100-110 Hz in steps of 5, no sound power,
/// to `out`.
fn sweep_100_110(scenario: &Path, temperature: &str, out: &Path) -> (i32, String, String) {
    acld(&[
        "sweep",
        path(scenario),
        "--temperature",
        temperature,
        "--from",
        "100",
        "--to",
        "110",
        "--step",
        "5",
        "--no-sound-power",
        "--out",
        path(out),
    ])
}

/// `material show --json` at a point equals Eq. 24 as printed (independent
/// evaluation, Python double precision, as in acld-core's reference test).
#[test]
fn show_json_at_a_point() {
    let f = examples().join("isd112-eq24.toml");
    let (rc, out, err) = show_json(&f, "150");
    assert_eq!(rc, 0, "{err}");
    let (g1, eta) = modulus(&out);
    assert!((g1 / 1582701.413450916 - 1.0).abs() < 1e-13);
    assert!((eta / (1440321.2414378347 / 1582701.413450916) - 1.0).abs() < 1e-12);
}

/// A fit that cannot run leaves the existing output file untouched; a good one
/// writes [modulus] that `material show` reads back.
#[test]
fn fit_writes_atomically_and_never_on_failure() {
    let out = tmp("fit.toml");
    std::fs::write(&out, "keep me").unwrap();
    let bad = tmp("bad.csv");
    std::fs::write(
        &bad,
        "freq_hz,storage_pa,loss_factor\n1,1e5,0.1\n2,-3,0.1\n",
    )
    .unwrap();
    let (rc, _, err) = fit(path(&bad), "ghm:1", &[], path(&out));
    assert_ne!(rc, 0);
    assert!(err.contains("row 2") && err.contains("storage_pa"), "{err}");
    assert_eq!(std::fs::read_to_string(&out).unwrap(), "keep me");
    let data = examples().join("isd112-eq24-table.csv");
    let (rc, stdout, err) = fit(path(&data), "ghm:2", &[], path(&out));
    assert_eq!(rc, 0, "{err}");
    assert!(stdout.contains("rms log residual"), "{stdout}");
    let (rc, _, err) = show_json(&out, "100");
    assert_eq!(rc, 0, "{err}");
    let (rc, _, err) = fit(path(&data), "ghm:0", &[], path(&out));
    assert_ne!(rc, 0);
    assert!(err.contains("--model"), "{err}");
}

/// The temperature map: long format with `temperature [C]` in front, one block per
/// temperature; at T_ref its rows equal the plain sweep's.
#[test]
fn temperature_map_csv() {
    let s = examples().join("paper-ss-wlf.toml");
    let map = tmp("map.csv");
    let (rc, stdout, err) = sweep_100_110(&s, "10:30:10", &map);
    assert_eq!(rc, 0, "{err}");
    assert!(stdout.contains("max mean"), "{stdout}");
    let text = std::fs::read_to_string(&map).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert!(lines[0].starts_with("temperature [C],freq [Hz],"));
    assert_eq!(lines.len(), 1 + 3 * 3);
    assert!(map.with_extension("svg").exists());
    let plain = tmp("plain.csv");
    let (rc, _, err) = sweep_100_110(&s, "20", &plain);
    assert_eq!(rc, 0, "{err}");
    let plain = std::fs::read_to_string(&plain).unwrap();
    for (a, b) in plain.lines().skip(1).zip(&lines[4..7]) {
        assert_eq!(format!("20,{a}"), *b);
    }
    for bad in ["30:10:5", "0:10:0", "x"] {
        let (rc, _, err) = acld(&[
            "sweep",
            s.to_str().unwrap(),
            "--temperature",
            bad,
            "--out",
            map.to_str().unwrap(),
        ]);
        assert_ne!(rc, 0);
        assert!(err.contains("--temperature"), "{bad}: {err}");
    }
    let (rc, _, err) = acld(&[
        "eval",
        s.to_str().unwrap(),
        "--freq",
        "100",
        "--temperature",
        "0:10:5",
    ]);
    assert_ne!(rc, 0);
    assert!(err.contains("--temperature"), "{err}");
}

/// The cited fractional-derivative set (Van Beeumen, Meerbergen and Michiels 2013, as
/// in NLEVP's `sandwich_beam`: g0 = 350.4 kPa, g_inf = 3.062 GPa, alpha = 0.675,
/// tau = 8.230 ns) as shipped in `examples/materials/`: `material show --json`
/// against an independent complex evaluation of (g0 + g_inf z) / (1 + z),
/// z = (j w tau)^alpha (Python's complex power, double precision), at four
/// frequencies, and the closed-form loss-factor peak (eta 1.7103 at 23.27 kHz).
#[test]
fn cited_fractional_set_reproduces_its_modulus() {
    let f = examples().join("fractional-van-beeumen-2013.toml");
    let text = std::fs::read_to_string(&f).unwrap();
    for key in [
        "g0 = 3.504e5",
        "g_inf = 3.062e9",
        "alpha = 0.675",
        "tau = 8.230e-9",
    ] {
        assert!(text.contains(key), "the example lost the cited `{key}`");
    }
    // (freq_hz, storage_pa, loss_factor)
    let want = [
        (10.0, 435832.0137584682, 0.34997890567620576),
        (100.0, 754714.6906901298, 0.9560657094825592),
        (1000.0, 2265475.801507348, 1.5055073103387926),
        (10000.0, 9457119.49760835, 1.698442927010334),
        (23272.031960598808, f64::NAN, 1.7103391951206286),
    ];
    for (freq, g1, eta) in want {
        let (rc, out, err) = show_json(&f, &format!("{freq}"));
        assert_eq!(rc, 0, "{err}");
        let (got_g1, got_eta) = modulus(&out);
        if g1.is_finite() {
            assert!(
                (got_g1 / g1 - 1.0).abs() < 1e-12,
                "{freq} Hz: G' {got_g1} vs {g1}"
            );
        }
        assert!(
            (got_eta / eta - 1.0).abs() < 1e-9,
            "{freq} Hz: eta {got_eta} vs {eta}"
        );
    }
}

/// `material fit --temperature-column --wlf`: rows at four temperatures of a
/// WLF-shifted fractional law (written here from the closed form) give back the
/// law's reference-temperature parameters to 1e-6 and the shift in `[modulus.wlf]`;
/// without the flag or without the law the fit is refused, naming them.
#[test]
fn fit_temperature_column_cli() {
    let (g0, gi, alpha, tau) = (3e5, 2e8, 0.5, 1e-4);
    let (c1, c2, tr) = (8.86, 101.6, 20.0);
    let mut csv = String::from("freq_hz,storage_pa,loss_factor,temperature_c\n");
    for t in [0.0f64, 20.0, 40.0, 60.0] {
        let a_t = 10f64.powf(-c1 * (t - tr) / (c2 + t - tr));
        for i in 0..12 {
            let f = 10f64.powf(i as f64 * 0.3);
            let x = (2.0 * std::f64::consts::PI * f * a_t * tau).powf(alpha);
            let th = alpha * std::f64::consts::FRAC_PI_2;
            let (zr, zi) = (x * th.cos(), x * th.sin());
            // (g0 + gi z) / (1 + z)
            let (nr, ni) = (g0 + gi * zr, gi * zi);
            let (dr, di) = (1.0 + zr, zi);
            let d2 = dr * dr + di * di;
            let (gr, gim) = ((nr * dr + ni * di) / d2, (ni * dr - nr * di) / d2);
            csv.push_str(&format!("{f},{gr},{},{t}\n", gim / gr));
        }
    }
    let data = tmp("multi.csv");
    std::fs::write(&data, csv).unwrap();
    let out = tmp("multi.toml");
    let d = data.to_str().unwrap();
    let o = out.to_str().unwrap();
    let (rc, _, err) = fit(d, "fractional", &[], o);
    assert_ne!(rc, 0);
    assert!(err.contains("--temperature-column"), "{err}");
    let (rc, _, err) = fit(d, "fractional", &["--temperature-column"], o);
    assert_ne!(rc, 0);
    assert!(err.contains("--wlf"), "{err}");
    assert!(!out.exists());
    let (rc, _, err) = fit(
        d,
        "fractional",
        &["--temperature-column", "--wlf", "8.86,101.6,20"],
        o,
    );
    assert_eq!(rc, 0, "{err}");
    let v: toml::Value = toml::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    let m = &v["modulus"];
    for (k, want) in [("g0", g0), ("g_inf", gi), ("alpha", alpha), ("tau", tau)] {
        let got = m[k].as_float().unwrap();
        assert!((got / want - 1.0).abs() < 1e-6, "{k}: {got} vs {want}");
    }
    assert_eq!(m["wlf"]["c1"].as_float(), Some(c1));
}

/// `sensitivity --temperature`: it moves a WLF-shifted modulus (the nominal f1
/// differs from the one at T_ref), and a temperature at the WLF pole is refused
/// naming the flag.
#[test]
fn sensitivity_temperature_flag() {
    let s = examples().join("paper-ss-wlf.toml");
    let run = |t: &str| {
        let (rc, out, err) = acld(&[
            "--quiet",
            "sensitivity",
            s.to_str().unwrap(),
            "--freq",
            "100",
            "--of",
            "f1_hz",
            "--json",
            "--temperature",
            t,
        ]);
        assert_eq!(rc, 0, "{err}");
        let v: serde_json::Value = serde_json::from_str(&out).unwrap();
        v["quantities"][0]["nominal"].as_f64().unwrap()
    };
    let (at20, at50) = (run("20"), run("50"));
    assert!((at20 / at50 - 1.0).abs() > 1e-4, "{at20} vs {at50}");
    let (rc, _, err) = acld(&[
        "sensitivity",
        s.to_str().unwrap(),
        "--freq",
        "100",
        "--temperature",
        "-90",
    ]);
    assert_ne!(rc, 0);
    assert!(err.contains("--temperature"), "{err}");
}
