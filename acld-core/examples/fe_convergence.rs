//! Convergence of the two discretizations on the paper's beams: the measures at
//! a few frequencies for a sequence of mode counts and of element counts.
//!
//! `cargo run --release -p acld-core --example fe_convergence`

use acld_core::fe::FiniteElements;
use acld_core::layout::{Layout, ModeCounts};
use acld_core::{c64, scenarios, ControlProblem, Model};
use std::f64::consts::PI;

/// The largest critical loss factor and its voltage of a one-patch pencil
/// (the 2 x 2 generalized eigenproblem in closed form).
fn max_loss(p: &ControlProblem) -> (f64, c64) {
    let (a, b) = (&p.dissipation, &p.reference);
    // det(A - l B) = 0: c2 l^2 + c1 l + c0.
    let (a00, a11, a01) = (a[(0, 0)].re, a[(1, 1)].re, a[(0, 1)]);
    let (b00, b11, b01) = (b[(0, 0)].re, b[(1, 1)].re, b[(0, 1)]);
    let c2 = b00 * b11 - b01.norm_sqr();
    let c1 = -(a00 * b11 + a11 * b00) + 2.0 * (a01.conj() * b01).re;
    let c0 = a00 * a11 - a01.norm_sqr();
    let disc = (c1 * c1 - 4.0 * c2 * c0).max(0.0).sqrt();
    let l = (-c1 + disc) / (2.0 * c2);
    let v = -(a01 - b01 * l) / (a00 - b00 * l);
    (l / (2.0 * PI), v)
}

struct Measures {
    passive: f64,
    max: f64,
    v_max: c64,
    ke_db: f64,
}

fn am(name: &str, n5: usize, n3: usize, f: f64) -> Measures {
    let mut s = scenarios::builtin(name).unwrap();
    s.modes = ModeCounts {
        flexural: n5,
        longitudinal: n3,
    };
    let m = Model::new(&Layout::new(s).unwrap()).unwrap();
    let w = 2.0 * PI * f;
    let p = m.control_problem(w).unwrap();
    let r = m.response(w).unwrap();
    let (max, v_max) = max_loss(&p);
    let q = r.amplitudes(&[c64::new(0.0, 0.0)]);
    Measures {
        passive: p.loss_factor(&[c64::new(0.0, 0.0)]),
        max,
        v_max,
        ke_db: acld_core::acoustics::energy_db(m.kinetic_energy(w, &q)),
    }
}

fn fe(name: &str, n: usize, f: f64) -> Measures {
    let s = scenarios::builtin(name).unwrap();
    let m = FiniteElements::new(&Layout::new(s).unwrap(), n).unwrap();
    let w = 2.0 * PI * f;
    let mut ws = m.workspace();
    m.respond(w, &mut ws).unwrap();
    let p = m.pencil(w, &mut ws);
    let (max, v_max) = max_loss(&p);
    let q = m.amplitudes(&ws, &[c64::new(0.0, 0.0)]);
    Measures {
        passive: p.loss_factor(&[c64::new(0.0, 0.0)]),
        max,
        v_max,
        ke_db: acld_core::acoustics::energy_db(m.kinetic_energy(w, &q)),
    }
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
        println!("\n{name} {f} Hz; reference FE 160 elements: passive {:.10} max {:.10} |V| {:.8e} KE {:.6} dB", r.passive, r.max, r.v_max.norm(), r.ke_db);
        println!(
            "{:>12} {:>10} {:>10} {:>10} {:>10}",
            "basis", "passive", "max", "V_max", "KE dB"
        );
        let row = |label: String, m: Measures| {
            println!(
                "{label:>12} {:>10.2e} {:>10.2e} {:>10.2e} {:>10.2e}",
                (m.passive / r.passive - 1.0).abs(),
                (m.max / r.max - 1.0).abs(),
                ((m.v_max - r.v_max).norm() / r.v_max.norm()),
                (m.ke_db - r.ke_db).abs()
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
