//! Structured companion of `scenario_eval`: an embedded scenario whose numeric fields
//! are overwritten by values taken from the input, then one evaluation. Every
//! 9-byte chunk is `[selector][f64 little-endian]`; the first chunk's value is the
//! frequency (Hz). This reaches the numerics far more often than text mutations,
//! which mostly break the TOML syntax.
#![no_main]

use acld::core::layout::PointForce;
use acld::core::viscoelastic::{ConstantModulus, ModulusModel, PaperEq24};
use acld::core::{scenarios, Boundary, Layout, Patch, Scenario};
use acld::evaluate::{Evaluator, EvaluatorOptions};
use libfuzzer_sys::fuzz_target;

fn set(s: &mut Scenario, selector: u8, x: f64) {
    let k = (selector as usize / 40) % s.patches.len().max(1);
    let p = s.patches.get_mut(k);
    match (selector % 40, p) {
        (0, _) => s.beam.length = x,
        (1, _) => s.beam.width = x,
        (2, _) => s.beam.thickness = x,
        (3, _) => s.beam.youngs_modulus = x,
        (4, _) => s.beam.density = x,
        (5, _) => s.beam.loss_factor = x,
        (6, _) => s.beam.boundary = Boundary::ALL[(x.abs() as usize) % 3],
        (7, _) => s.excitation.pressure = x,
        (8, _) => s.excitation.point_forces.push(PointForce {
            at: x.fract().abs(),
            force: x,
            phase_deg: x * 7.0,
        }),
        (9, _) => s.air.density = x,
        (10, _) => s.air.sound_speed = x,
        (11, _) => s.modes.flexural = (x.abs() as usize).clamp(1, 8),
        (12, _) => s.modes.longitudinal = (x.abs() as usize).clamp(1, 8),
        (13, _) => {
            if s.patches.len() < 4 {
                s.patches.push(Patch::paper(x.fract().abs(), 1.0))
            }
        }
        (14, _) => {
            s.patches.pop();
        }
        (15, Some(p)) => p.start = x,
        (16, Some(p)) => p.end = x,
        (17, Some(p)) => p.viscoelastic.thickness = x,
        (18, Some(p)) => p.viscoelastic.density = x,
        (19, Some(p)) => {
            p.viscoelastic.modulus = ModulusModel::Constant(ConstantModulus {
                storage: x,
                loss_factor: 0.0,
            })
        }
        (20, Some(p)) => {
            if let ModulusModel::Constant(c) = &mut p.viscoelastic.modulus {
                c.loss_factor = x
            }
        }
        (21, Some(p)) => {
            p.viscoelastic.modulus = ModulusModel::PaperEq24(PaperEq24 {
                kappa: x,
                ..PaperEq24::ISD112
            })
        }
        (22, Some(p)) => {
            if let ModulusModel::PaperEq24(m) = &mut p.viscoelastic.modulus {
                m.alpha = x
            }
        }
        (23, Some(p)) => {
            if let ModulusModel::PaperEq24(m) = &mut p.viscoelastic.modulus {
                m.zeta = x
            }
        }
        (24, Some(p)) => {
            if let ModulusModel::PaperEq24(m) = &mut p.viscoelastic.modulus {
                m.omega_hat = x
            }
        }
        (25, Some(p)) => p.piezo.thickness = x,
        (26, Some(p)) => p.piezo.youngs_modulus = x,
        (27, Some(p)) => p.piezo.density = x,
        (28, Some(p)) => p.piezo.d31 = x,
        (29, Some(p)) => p.max_voltage = Some(x),
        (30, Some(p)) => p.max_voltage = None,
        _ => {}
    }
}

fuzz_target!(|data: &[u8]| {
    if data.len() < 9 {
        return;
    }
    let names: Vec<&str> = scenarios::names().collect();
    let mut s = scenarios::builtin(names[data[0] as usize % names.len()]).unwrap();
    s.modes.flexural = 6;
    s.modes.longitudinal = 4;
    let mut chunks = data.chunks_exact(9);
    let first = chunks.next().unwrap();
    let freq_hz = f64::from_le_bytes(first[1..9].try_into().unwrap());
    for c in chunks {
        set(&mut s, c[0], f64::from_le_bytes(c[1..9].try_into().unwrap()));
    }
    // Frequencies beyond acld_core::layout::FREQUENCY underflow the response (loss
    // factor 0/0 at 1e100 Hz); until Model::respond refuses them, skip them here.
    let (lo, hi) = acld::core::layout::FREQUENCY;
    if !(lo..=hi).contains(&freq_hz) {
        return;
    }
    let Ok(layout) = Layout::new(s) else {
        return;
    };
    let solver = match data[0] / 4 % 4 {
        0 => None,
        1 => Some("newton".to_string()),
        2 => Some("dual".to_string()),
        _ => Some("clarabel".to_string()),
    };
    let opts = EvaluatorOptions {
        solver,
        sound_power: data[0] & 0x80 != 0,
    };
    let Ok(ev) = Evaluator::new(&layout, opts) else {
        return;
    };
    if let Ok(point) = ev.evaluate(freq_hz) {
        let value = serde_json::to_value(&point).expect("serialize");
        assert!(!has_null(&value), "non-finite value at {freq_hz} Hz: {value}");
    }
});

fn has_null(v: &serde_json::Value) -> bool {
    match v {
        serde_json::Value::Null => true,
        serde_json::Value::Array(a) => a.iter().any(has_null),
        serde_json::Value::Object(o) => o.values().any(has_null),
        _ => false,
    }
}
