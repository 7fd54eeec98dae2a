//! The cheapest finite-element mesh for the goal (1e-4 relative in the
//! loss factors and the voltage, 0.002 dB in kinetic energy and sound power):
//! on the three paper beams, the worst error of each uniform mesh against 320
//! elements over 1 Hz - 1 kHz (the default band) and 1 Hz - 10 kHz, and the
//! assumed modes at 12/12 beside them.
//!
//! `cargo run --release -p acld-core --example fe_mesh [ELEMENTS...]`

use acld_testkit::fe::{elements, modes, scenario, with_modes, Measures, Power, PAPER};

fn fe_measures(m: &acld_core::fe::FiniteElements, f: f64) -> Measures {
    Measures::elements(m, f, Power::With)
}

fn am_measures(m: &acld_core::Model, f: f64) -> Measures {
    Measures::modes(m, f, Power::With)
}

fn errors(x: &Measures, r: &Measures) -> [f64; 5] {
    x.errors_with_power(r)
}

fn main() {
    let meshes: Vec<usize> = std::env::args()
        .skip(1)
        .map(|a| a.parse().expect("element count"))
        .collect();
    let meshes = if meshes.is_empty() {
        vec![8, 10, 12, 14, 16, 20, 24, 30, 40]
    } else {
        meshes
    };
    // 1 Hz to 10 kHz, 241 points log-spaced (the first 181 within 1 kHz).
    let freqs: Vec<f64> = (0..241).map(|i| 10f64.powf(i as f64 / 60.0)).collect();
    println!("| beam | mesh | dofs | band | passive eta | max eta | V at max | KE dB | power dB |");
    println!("| --- | --- | --- | --- | --- | --- | --- | --- | --- |");
    for name in PAPER {
        let reference = elements(scenario(name), 320);
        let refs: Vec<Measures> = freqs.iter().map(|&f| fe_measures(&reference, f)).collect();
        let am = modes(with_modes(scenario(name), 12, 12));
        let mut rows: Vec<(String, usize, Vec<[f64; 5]>)> = vec![(
            "modes 12/12".into(),
            am.n_dof(),
            freqs
                .iter()
                .zip(&refs)
                .map(|(&f, r)| errors(&am_measures(&am, f), r))
                .collect(),
        )];
        for &n in &meshes {
            let m = elements(scenario(name), n);
            rows.push((
                format!("{n} elements"),
                m.n_dof(),
                freqs
                    .iter()
                    .zip(&refs)
                    .map(|(&f, r)| errors(&fe_measures(&m, f), r))
                    .collect(),
            ));
        }
        for (label, dofs, e) in &rows {
            for (band, count) in [("1 Hz-1 kHz", 181), ("1 Hz-10 kHz", freqs.len())] {
                let mut worst = [0.0f64; 5];
                let mut at = [0.0f64; 5];
                for (row, f) in e[..count].iter().zip(&freqs) {
                    for q in 0..5 {
                        if row[q] > worst[q] {
                            worst[q] = row[q];
                            at[q] = *f;
                        }
                    }
                }
                if std::env::var_os("FE_MESH_WHERE").is_some() {
                    eprintln!("{name} {label} {band}: worst at {at:?} Hz");
                }
                println!(
                    "| {name} | {label} | {dofs} | {band} | {:.1e} | {:.1e} | {:.1e} | {:.4} | {:.4} |",
                    worst[0], worst[1], worst[2], worst[3], worst[4]
                );
            }
        }
    }
}
