//! The state space's transfer function against the frequency-domain solve of the same
//! model with the `ghm` modulus (two independent computations of the same thing).

use acld_control::analysis::ghm_layout;
use acld_control::{HostDamping, Realization};
use acld_core::{scenarios, Layout, Model};
use num_complex::Complex64 as c64;
use std::f64::consts::PI;

fn layouts() -> Vec<(String, Layout)> {
    let mut out = Vec::new();
    for name in ["paper-ss", "paper-clamped", "paper-cantilever"] {
        let s = scenarios::builtin(name).unwrap();
        out.push((name.to_string(), Layout::new(s.clone()).unwrap()));
        let two = s.with_patch_extents(&[(0.05, 0.25), (0.55, 0.8)]).unwrap();
        out.push((format!("{name}, two patches"), Layout::new(two).unwrap()));
    }
    let mut three = scenarios::builtin("paper-ss")
        .unwrap()
        .with_patch_extents(&[(0.0, 0.2), (0.3, 0.5), (0.7, 0.95)])
        .unwrap();
    three.modes.flexural = 8;
    three.modes.longitudinal = 5;
    out.push((
        "paper-ss, three patches, 8/5 modes".into(),
        Layout::new(three).unwrap(),
    ));
    out
}

#[test]
fn transfer_equals_frequency_domain_solve() {
    for (name, layout) in layouts() {
        let model = Model::new(&ghm_layout(&layout).unwrap()).unwrap();
        let real = Realization::new(&model, HostDamping::Reject).unwrap();
        let mut worst = 0.0f64;
        for hz in [3.0, 29.0, 160.0, 1000.0, 4000.0, 20000.0] {
            let w = 2.0 * PI * hz;
            let fd = model.response(w).unwrap().transfer;
            let ss = real.transfer(c64::new(0.0, w));
            for j in 0..fd.ncols() {
                let (mut num, mut den) = (0.0, 0.0);
                for i in 0..fd.nrows() {
                    num += (fd[(i, j)] - ss[(i, j)]).norm_sqr();
                    den += fd[(i, j)].norm_sqr();
                }
                worst = worst.max((num / den).sqrt());
            }
        }
        eprintln!(
            "{name}: states {}, ranks {:?}, worst relative difference {worst:.2e}",
            real.n_states(),
            real.ranks
        );
        assert!(worst < 1e-9, "{name}: {worst:e}");
    }
}

#[test]
fn hysteretic_host_damping_is_refused_or_made_viscous() {
    let mut s = scenarios::builtin("paper-cantilever").unwrap();
    s.beam.loss_factor = 0.01;
    let layout = ghm_layout(&Layout::new(s).unwrap()).unwrap();
    let model = Model::new(&layout).unwrap();
    let err = Realization::new(&model, HostDamping::Reject).unwrap_err();
    assert!(err.to_string().contains("beam.loss_factor"));
    // The viscous equivalent equals the hysteretic model at its reference frequency only.
    let w = 2.0 * PI * 160.0;
    let real = Realization::new(&model, HostDamping::ViscousAt(w)).unwrap();
    let fd = model.response(w).unwrap().transfer;
    let ss = real.transfer(c64::new(0.0, w));
    let col = fd.ncols() - 1;
    let (mut num, mut den) = (0.0, 0.0);
    for i in 0..fd.nrows() {
        num += (fd[(i, col)] - ss[(i, col)]).norm_sqr();
        den += fd[(i, col)].norm_sqr();
    }
    assert!((num / den).sqrt() < 1e-9);
}
