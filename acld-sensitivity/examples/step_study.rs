//! Step study: d ln y / d ln p against the step h, for the paper's beams.
//! `cargo run --release -p acld-sensitivity --example step_study [SCENARIO] [FREQ_HZ]`

use acld_sensitivity::{default_quantities, sensitivities, At, Options};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let name = args.get(1).map_or("paper-ss", |s| s.as_str());
    let f: f64 = args.get(2).map_or(150.0, |s| s.parse().expect("FREQ_HZ"));
    let s = acld_core::scenarios::builtin(name).expect("scenario");
    let qs = default_quantities(&s);
    let steps = [1e-2, 3e-3, 1e-3, 3e-4, 1e-4, 1e-5, 1e-6];
    let studies: Vec<_> = steps
        .iter()
        .map(|&h| {
            sensitivities(
                &s,
                &At::Freq { freq_hz: f },
                &qs,
                &Options {
                    step: h,
                    ..Options::default()
                },
            )
            .expect("study")
        })
        .collect();
    for (q, quantity) in qs.iter().enumerate() {
        println!("{} at {f} Hz on {name}:", quantity.key());
        print!("{:<42}", "input \\ step");
        for h in steps {
            print!("{h:>14e}");
        }
        println!("   max spread 3e-4..1e-2");
        for (i, row) in studies[0].inputs.iter().enumerate() {
            print!("{:<42}", row.key);
            let v: Vec<Option<f64>> = studies
                .iter()
                .map(|st| st.inputs[i].effects[q].elasticity)
                .collect();
            for x in &v {
                match x {
                    Some(x) => print!("{x:>14.8}"),
                    None => print!("{:>14}", "-"),
                }
            }
            let mid: Vec<f64> = v[..4].iter().flatten().copied().collect();
            let spread = mid.iter().fold(f64::NEG_INFINITY, |a, &b| a.max(b))
                - mid.iter().fold(f64::INFINITY, |a, &b| a.min(b));
            println!("   {spread:.1e}");
        }
        println!();
    }
}
