//! A study as a table, as JSON, and the slide study as CSV.

use crate::{InputKind, SlideRow, Study};
use acld_core::error::readable;
use serde_json::{json, Map, Value};
use std::fmt::Write as _;

/// One table per quantity: inputs sorted by the largest change over their range.
pub fn table(study: &Study) -> String {
    let mut out = String::new();
    let where_ = match study.at {
        crate::At::Freq { freq_hz } => format!("at {} Hz", readable(freq_hz)),
        crate::At::Band {
            from_hz,
            to_hz,
            points,
        } => format!(
            "mean over {}-{} Hz ({points} points)",
            readable(from_hz),
            readable(to_hz)
        ),
    };
    for (i, q) in study.quantities.iter().enumerate() {
        let db = q.quantity.is_db();
        let _ = writeln!(
            out,
            "{} = {:.6} {} ({where_}); range +-{}% (positions +-{} mm)",
            q.key,
            q.nominal,
            q.unit,
            readable(study.range_fraction * 100.0),
            readable(study.range_mm)
        );
        let (lo, hi) = if db {
            ("low (dB)", "high (dB)")
        } else {
            ("low (%)", "high (%)")
        };
        let _ = writeln!(
            out,
            "  {:<40} {:>14} {:>10} {:>10}  note",
            "input", "dlny/dlnp", lo, hi
        );
        for r in study.ranked(i) {
            let row = &study.inputs[r];
            let e = &row.effects[i];
            let s = match (e.elasticity, row.kind) {
                (Some(x), InputKind::Relative) => format!("{x:.6}"),
                (Some(x), InputKind::Position) => format!("{x:.6}/mm"),
                (None, _) => "-".into(),
            };
            let c =
                |v: Option<f64>| v.map_or("-".into(), |v| format!("{:+.4}", study.change(i, v)));
            let note = if row.notes.is_empty() {
                String::new()
            } else if row.one_sided {
                "one-sided; see JSON notes".into()
            } else {
                "see JSON notes".into()
            };
            let _ = writeln!(
                out,
                "  {:<40} {:>14} {:>10} {:>10}  {note}",
                row.key,
                s,
                c(e.low),
                c(e.high)
            );
        }
        out.push('\n');
    }
    out
}

/// The study as JSON (keys documented in README, section "Sensitivity").
pub fn json(study: &Study) -> Value {
    let quantities: Vec<Value> = study
        .quantities
        .iter()
        .map(|q| json!({"key": q.key, "unit": q.unit, "nominal": q.nominal}))
        .collect();
    let inputs: Vec<Value> = study
        .inputs
        .iter()
        .map(|row| {
            let mut effects = Map::new();
            for (q, e) in study.quantities.iter().zip(&row.effects) {
                effects.insert(
                    q.key.clone(),
                    json!({"elasticity": e.elasticity, "low": e.low, "high": e.high}),
                );
            }
            json!({
                "key": row.key,
                "kind": row.kind,
                "nominal": row.nominal,
                "range": row.range,
                "one_sided": row.one_sided,
                "notes": row.notes,
                "effects": effects,
            })
        })
        .collect();
    let at = match study.at {
        crate::At::Freq { freq_hz } => json!({"freq_hz": freq_hz}),
        crate::At::Band {
            from_hz,
            to_hz,
            points,
        } => json!({"from_hz": from_hz, "to_hz": to_hz, "points": points}),
    };
    json!({
        "at": at,
        "step": study.step,
        "range_fraction": study.range_fraction,
        "range_mm": study.range_mm,
        "quantities": quantities,
        "inputs": inputs,
    })
}

/// The slide study as CSV: `start_xi,end_xi,f1_hz,f2_hz`, numbers as every acld
/// CSV writes them (shortest round trip, exponent form outside 1e-4..1e6, an empty
/// cell for a value that is not finite).
pub fn slide_csv(rows: &[SlideRow]) -> String {
    let cell = |x: f64| {
        if x.is_finite() {
            readable(x)
        } else {
            String::new()
        }
    };
    let mut out = String::from("start_xi,end_xi,f1_hz,f2_hz\n");
    for r in rows {
        let _ = writeln!(
            out,
            "{},{},{},{}",
            cell(r.start_xi),
            cell(r.end_xi),
            cell(r.f1_hz),
            cell(r.f2_hz)
        );
    }
    out
}
