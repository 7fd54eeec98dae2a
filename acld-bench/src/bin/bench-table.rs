//! Turns criterion's results (`target/criterion/**/new/{benchmark,estimates}.json`)
//! into the markdown tables of the README: every figure with its ratio against the
//! plain nalgebra baseline and its target. Usage: `bench-table [CRITERION_DIR]`
//! (default `target/criterion`); the markdown goes to stdout.

use serde_json::Value;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Mean and 95% interval (ns) per full benchmark id.
type Results = BTreeMap<String, (f64, f64, f64)>;

fn collect(dir: &Path, out: &mut Results) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let p = e.path();
        if !p.is_dir() {
            continue;
        }
        if p.file_name().is_some_and(|n| n == "new") {
            if let Some(r) = read(&p) {
                out.insert(r.0, r.1);
            }
        } else if p.file_name().is_some_and(|n| n != "report" && n != "base") {
            collect(&p, out);
        }
    }
}

fn read(new: &Path) -> Option<(String, (f64, f64, f64))> {
    let b: Value =
        serde_json::from_str(&std::fs::read_to_string(new.join("benchmark.json")).ok()?).ok()?;
    let e: Value =
        serde_json::from_str(&std::fs::read_to_string(new.join("estimates.json")).ok()?).ok()?;
    let id = b["full_id"].as_str()?.to_string();
    let m = &e["mean"];
    Some((
        id,
        (
            m["point_estimate"].as_f64()?,
            m["confidence_interval"]["lower_bound"].as_f64()?,
            m["confidence_interval"]["upper_bound"].as_f64()?,
        ),
    ))
}

fn fmt_t(ns: f64) -> String {
    if ns < 1e3 {
        format!("{ns:.0} ns")
    } else if ns < 1e6 {
        format!("{:.2} µs", ns / 1e3)
    } else if ns < 1e9 {
        format!("{:.2} ms", ns / 1e6)
    } else {
        format!("{:.2} s", ns / 1e9)
    }
}

struct Table<'a> {
    r: &'a Results,
}

impl Table<'_> {
    fn t(&self, id: &str) -> Option<f64> {
        self.r.get(id).map(|x| x.0)
    }
    fn cell(&self, id: &str) -> String {
        self.t(id).map(fmt_t).unwrap_or_else(|| "–".into())
    }
    /// `baseline / id` as "N.Nx faster".
    fn ratio(&self, id: &str, base: &str) -> String {
        match (self.t(id), self.t(base)) {
            // Below 1 two decimals, so a slower-than-baseline entry does not read 0.0x.
            (Some(a), Some(b)) if b / a < 1.0 => format!("{:.2}x", b / a),
            (Some(a), Some(b)) => format!("{:.1}x", b / a),
            _ => "–".into(),
        }
    }
}

fn machine() -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|x| x.trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    let cores = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1);
    let load = std::fs::read_to_string("/proc/loadavg")
        .ok()
        .map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_default();
    let rustc = std::process::Command::new("rustc")
        .arg("--version")
        .output()
        .ok()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_default();
    format!("{cpu}, {cores} cores, {rustc}; load average when tabulated: {load}")
}

fn main() {
    let dir = std::env::args()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("target/criterion"));
    let mut r = Results::new();
    collect(&dir, &mut r);
    if r.is_empty() {
        eprintln!(
            "no criterion results under {} (run `cargo bench -p acld-bench` first)",
            dir.display()
        );
        std::process::exit(1);
    }
    let t = Table { r: &r };
    let mut o = String::new();
    let mut line = |s: &str| {
        o.push_str(s);
        o.push('\n');
    };
    line(&format!("Machine: {}. Criterion means; \"vs baseline\" is the plain dense nalgebra implementation of the same math (allocating per point) divided by ours.", machine()));
    line("");
    line(
        "One frequency point (paper-ss, one patch, N5 = N3 = 12, near its first strong resonance):",
    );
    line("");
    line("| benchmark | time | baseline | vs baseline | target |");
    line("| --- | --- | --- | --- | --- |");
    let target = |ns: Option<f64>, limit: f64| match ns {
        Some(x) if x <= limit => format!("≤ {} ✓", fmt_t(limit)),
        Some(_) => format!("≤ {} ✗", fmt_t(limit)),
        None => "–".into(),
    };
    for (id, base, tgt, what) in [
        (
            "point/core/no-sound",
            "baseline/point/no-sound",
            Some(10e3),
            "core point: respond, eigen, passive + max loss factor and KE",
        ),
        (
            "point/core/sound",
            "baseline/point/sound",
            Some(30e3),
            "core point with prepare + 2 sound powers",
        ),
        (
            "point/evaluator/no-sound",
            "baseline/point/no-sound",
            Some(10e3),
            "`Evaluator::evaluate_with` (also paper rule, bare beam, 2 second variations)",
        ),
        (
            "point/evaluator/sound",
            "baseline/point/sound",
            Some(30e3),
            "`Evaluator::evaluate_with` with sound power (4 sound powers)",
        ),
        (
            "point/respond",
            "baseline/respond",
            None,
            "`Model::respond` (sum, LU, Ex/Fc, A and B)",
        ),
        ("point/prepare", "", None, "`Radiator::prepare`"),
        (
            "point/sound_power",
            "baseline/sound_power",
            None,
            "`Radiator::sound_power` (baseline: grid + transforms per call)",
        ),
    ] {
        line(&format!(
            "| {what} (`{id}`) | {} | {} | {} | {} |",
            t.cell(id),
            if base.is_empty() {
                "–".into()
            } else {
                t.cell(base)
            },
            if base.is_empty() {
                "–".into()
            } else {
                t.ratio(id, base)
            },
            tgt.map(|l| target(t.t(id), l))
                .unwrap_or_else(|| "–".into()),
        ));
    }
    line("");
    line("Backends, one patch (time per solve; `active`: limit at half the free optimum, `inactive`: at 10x):");
    line("");
    line("| scenario | paper | eigen | vs 2x2 baseline | newton (x eigen) | dual inactive | dual active (x eigen) | clarabel inactive | clarabel active |");
    line("| --- | --- | --- | --- | --- | --- | --- | --- | --- |");
    for s in ["paper-ss", "paper-clamped", "paper-cantilever"] {
        let e = t.t(&format!("eigen/free/{s}"));
        let x = |id: String| match (t.t(&id), e) {
            (Some(a), Some(b)) => format!("{} ({:.1}x)", fmt_t(a), a / b),
            _ => t.cell(&id),
        };
        line(&format!(
            "| {s} | {} | {} | {} | {} | {} | {} | {} | {} |",
            t.cell(&format!("paper/free/{s}")),
            t.cell(&format!("eigen/free/{s}")),
            t.ratio(
                &format!("eigen/free/{s}"),
                &format!("baseline/eigen2x2/{s}")
            ),
            x(format!("newton/free/{s}")),
            t.cell(&format!("dual/inactive/{s}")),
            x(format!("dual/active/{s}")),
            t.cell(&format!("clarabel/inactive/{s}")),
            t.cell(&format!("clarabel/active/{s}")),
        ));
    }
    line("");
    line("Targets: eigen ≤ 1 µs; newton and dual (active) within 20x of eigen.");
    line("");
    line("2000-point sweep (paper-ss, 1-1000 Hz, `acld::sweep::run`):");
    line("");
    line("| sweep | serial (1 thread) | parallel (2 threads) | speed-up | baseline serial | vs baseline |");
    line("| --- | --- | --- | --- | --- | --- |");
    for tag in ["no-sound", "sound"] {
        let (s, p) = (
            format!("sweep/serial/{tag}"),
            format!("sweep/parallel/{tag}"),
        );
        let base = format!("baseline/sweep/{tag}");
        line(&format!(
            "| {tag} | {} | {} | {} | {} | {} |",
            t.cell(&s),
            t.cell(&p),
            t.ratio(&p, &s),
            t.cell(&base),
            t.ratio(&s, &base),
        ));
    }
    line("");
    line("Target: no-sound serial ≤ 20 ms, near 2x on two threads.");
    line("");
    line("Scaling with the mode count N = N5 = N3 (one core point; baseline without sound power):");
    line("");
    line("| N | no sound | with sound | baseline | vs baseline |");
    line("| --- | --- | --- | --- | --- |");
    for n in [6, 12, 24, 36, 48] {
        let id = format!("scaling/modes/{n}");
        let b = format!("baseline/scaling-modes/{n}");
        line(&format!(
            "| {n} | {} | {} | {} | {} |",
            t.cell(&id),
            t.cell(&format!("scaling/modes-sound/{n}")),
            t.cell(&b),
            t.ratio(&id, &b)
        ));
    }
    line("");
    line("Scaling with the patch count P (N5 = N3 = 12; dual and clarabel with the limit active; clarabel beyond one patch needs the `sdp` feature):");
    line("");
    line("| P | respond | vs baseline | eigen | newton | dual | clarabel |");
    line("| --- | --- | --- | --- | --- | --- | --- |");
    for p in [1, 2, 4, 8] {
        let id = format!("scaling/patches-respond/{p}");
        line(&format!(
            "| {p} | {} | {} | {} | {} | {} | {} |",
            t.cell(&id),
            t.ratio(&id, &format!("baseline/scaling-patches-respond/{p}")),
            t.cell(&format!("scaling/patches-eigen/{p}")),
            t.cell(&format!("scaling/patches-newton/{p}")),
            t.cell(&format!("scaling/patches-dual/{p}")),
            t.cell(&format!("scaling/patches-clarabel/{p}")),
        ));
    }
    line("");
    line("Scaling with the number of frequency points (serial sweep, no sound power):");
    line("");
    line("| points | time | per point |");
    line("| --- | --- | --- |");
    for n in [250, 500, 1000, 2000] {
        let id = format!("scaling/points/{n}");
        line(&format!(
            "| {n} | {} | {} |",
            t.cell(&id),
            t.t(&id)
                .map(|x| fmt_t(x / n as f64))
                .unwrap_or_else(|| "–".into())
        ));
    }
    print!("{o}");
}
