//! The per-point estimate of the max loss factor (`estimated_error`, one element
//! order lower on the same mesh) against its true error (40 elements of order 8)
//! on the audit's layouts (`audit_defaults`), both kinematics, over a log grid:
//! the ratio estimate / truth as reported, and of the max loss factor's own
//! order-lower difference alone (`4 |a(8) - a(7)| / a(8)`, before the estimate
//! took the voltages' as its floor), where the truth is known (above 1e-10 and 10
//! times the reference's own error, 40 against 80 elements); the points where
//! the difference alone is below the truth are listed.
//!
//! `cargo run --release --example estimate_crossings [-- POINTS FROM_HZ TO_HZ [FILTER]]`
//! (default 700 points from 3 to 11 kHz; FILTER: a substring of the layout's label).

use acld::core::layout::Kinematics;
use acld::core::resolution;
use acld::evaluate::{Evaluator, PointResult};
use estimate::{evaluator, rel_v, scenario, BEAMS, EXTENTS};
use std::collections::BTreeMap;

#[allow(dead_code)] // the tests' part: estimate_and_truth
#[path = "common/estimate.rs"]
mod estimate;

fn max_lf(p: &PointResult) -> f64 {
    p.max().unwrap().loss_factor
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let arg = |i: usize, d: f64| args.get(i).map(|s| s.parse().unwrap()).unwrap_or(d);
    let (nf, lo, hi) = (arg(1, 700.0) as usize, arg(2, 3000.0), arg(3, 11_000.0));
    let filter = args.get(4).cloned().unwrap_or_default();
    let freqs: Vec<f64> = (0..nf)
        .map(|i| lo * (hi / lo).powf(i as f64 / (nf.max(2) - 1) as f64))
        .collect();
    let (mut known, mut below) = (0, 0);
    let (mut min_reported, mut min_alone) = (f64::INFINITY, f64::INFINITY);
    // The voltages' estimate as reported against their true error.
    let (mut known_v, mut min_v) = (0, f64::INFINITY);
    for beam in BEAMS {
        for ext in EXTENTS {
            for k in Kinematics::ALL {
                let label = format!("{beam} {ext:?} {k}");
                if !label.contains(&filter) {
                    continue;
                }
                let s = scenario(beam, ext, k);
                let d = evaluator(&s, None, true);
                let r = evaluator(&s, Some((40, 8)), false);
                let r80 = evaluator(&s, Some((80, 8)), false);
                // One order lower on each count the default takes.
                let mut lower: BTreeMap<usize, Evaluator> = BTreeMap::new();
                for &f in &freqs {
                    let (Ok(p), Ok(rp), Ok(rp80)) = (d.evaluate(f), r.evaluate(f), r80.evaluate(f))
                    else {
                        continue;
                    };
                    let n = resolution::elements_at(&s, f);
                    let l = lower
                        .entry(n)
                        .or_insert_with(|| evaluator(&s, Some((n, 7)), false));
                    let Ok(pl) = l.evaluate(f) else { continue };
                    let (tv, own_v) = (
                        rel_v(&p.max().unwrap().voltages, &rp.max().unwrap().voltages),
                        rel_v(&rp80.max().unwrap().voltages, &rp.max().unwrap().voltages),
                    );
                    if tv > 1e-8 && tv > 10.0 * own_v {
                        known_v += 1;
                        let e = p.estimate.as_ref().unwrap().max_voltages.unwrap();
                        min_v = min_v.min(e / tv);
                        if e < tv {
                            println!(
                                "{label} {f:.1} Hz: voltages: true {tv:.2e}, reported {e:.2e}"
                            );
                        }
                    }
                    let truth = (max_lf(&p) - max_lf(&rp)).abs() / max_lf(&rp);
                    let own = (max_lf(&rp80) - max_lf(&rp)).abs() / max_lf(&rp);
                    if !(truth > 1e-10 && truth > 10.0 * own) {
                        continue;
                    }
                    known += 1;
                    let reported = p.estimate.as_ref().unwrap().max_loss_factor.unwrap();
                    let alone = 4.0 * (max_lf(&p) - max_lf(&pl)).abs() / max_lf(&p);
                    min_reported = min_reported.min(reported / truth);
                    min_alone = min_alone.min(alone / truth);
                    if alone < truth {
                        below += 1;
                        println!(
                            "{label} {f:.1} Hz ({n} elements): true {truth:.2e}, difference alone {alone:.2e}, reported {reported:.2e}"
                        );
                    }
                }
            }
        }
    }
    println!(
        "max loss factor: {known} points with the truth known: estimate / truth at least {min_reported:.3} as reported, {min_alone:.3} from the difference alone (below the truth at {below})"
    );
    println!("voltages: {known_v} points with the truth above 1e-8 known: estimate / truth at least {min_v:.3} as reported");
}
