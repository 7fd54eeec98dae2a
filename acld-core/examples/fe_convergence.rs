//! Convergence of the two discretizations on the paper's beams: the measures at
//! a few frequencies for a sequence of mode counts and of element counts.
//!
//! `cargo run --release -p acld-core --example fe_convergence`

use acld_core::acoustics::energy_db;
use acld_testkit::fe::{elements, modes, scenario, with_modes, Measures, Power};

fn am(name: &str, n5: usize, n3: usize, f: f64) -> Measures {
    Measures::modes(
        &modes(with_modes(scenario(name), n5, n3)),
        f,
        Power::Without,
    )
}

fn fe(name: &str, n: usize, f: f64) -> Measures {
    Measures::elements(&elements(scenario(name), n), f, Power::Without)
}

fn main() {
    let cases = [
        ("paper-ss", 250.0),
        ("paper-ss", 640.0),
        ("paper-clamped", 430.0),
        ("paper-cantilever", 160.0),
        ("paper-cantilever", 430.0),
    ];
    for (name, f) in cases {
        let r = fe(name, 160, f);
        println!("\n{name} {f} Hz; reference FE 160 elements: passive {:.10} max {:.10} |V| {:.8e} KE {:.6} dB", r.passive, r.max, r.v_max.norm(), energy_db(r.ke));
        println!(
            "{:>12} {:>10} {:>10} {:>10} {:>10}",
            "basis", "passive", "max", "V_max", "KE dB"
        );
        let row = |label: String, m: Measures| {
            let e = m.errors(&r);
            println!(
                "{label:>12} {:>10.2e} {:>10.2e} {:>10.2e} {:>10.2e}",
                e[0], e[1], e[2], e[3]
            )
        };
        for n in [10, 20, 30, 40, 80, 160] {
            row(format!("FE {n}"), fe(name, n, f));
        }
        for n in [12, 24, 48, 96, 128] {
            row(format!("AM {n}/{n}"), am(name, n, n, f));
        }
    }
}
