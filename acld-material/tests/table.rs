//! The table model's extrapolation policies against a power law, whose log-log
//! form is a straight line (so the log-linear continuation is exact).

use acld_core::tabulated::{Extrapolation, TableModulus, TableRow};
use acld_core::viscoelastic::{ModulusModel, ShearModulus};
use acld_core::AcldError;
use std::f64::consts::PI;

/// `G' = 1e5 (f / 1 Hz)^0.3`, `eta = 0.2 (f / 1 Hz)^-0.1` at 1..1000 Hz.
fn power_law_rows() -> Vec<TableRow> {
    (0..7)
        .map(|i| {
            let f = 10f64.powf(0.5 * i as f64);
            TableRow {
                freq_hz: f,
                storage_pa: 1e5 * f.powf(0.3),
                loss_factor: 0.2 * f.powf(-0.1),
                temperature_c: None,
            }
        })
        .collect()
}

#[test]
fn extrapolation_policies() {
    let rows = power_law_rows();
    let err = TableModulus::from_rows(rows.clone(), Extrapolation::Error, None).unwrap();
    let hold = TableModulus::from_rows(rows.clone(), Extrapolation::Constant, None).unwrap();
    let line = TableModulus::from_rows(rows.clone(), Extrapolation::LogLinear, None).unwrap();
    for f in [1e-3, 0.5, 2e3, 1e6] {
        let w = 2.0 * PI * f;
        match err.try_at(w).unwrap_err() {
            AcldError::OutsideTable { lo_hz, hi_hz, .. } => {
                assert!((lo_hz - 1.0).abs() < 1e-12 && (hi_hz / 1e3 - 1.0).abs() < 1e-12)
            }
            e => panic!("{e}"),
        }
        let g = line.try_at(w).unwrap();
        assert!((g.re / (1e5 * f.powf(0.3)) - 1.0).abs() < 1e-12, "{f}: {g}");
        assert!(
            (g.im / g.re / (0.2 * f.powf(-0.1)) - 1.0).abs() < 1e-12,
            "{f}"
        );
        let end = if f < 1.0 { &rows[0] } else { &rows[6] };
        let h = hold.try_at(w).unwrap();
        assert!((h.re / end.storage_pa - 1.0).abs() < 1e-14, "{f}");
        assert!((h.im / h.re / end.loss_factor - 1.0).abs() < 1e-14, "{f}");
    }
    // Inside, all three agree (and the power law is reproduced: a straight line in
    // log-log is its own monotone cubic).
    for f in [1.0, 3.7, 100.0, 999.0] {
        let w = 2.0 * PI * f;
        let a = err.try_at(w).unwrap();
        assert_eq!(a, hold.try_at(w).unwrap());
        assert_eq!(a, line.try_at(w).unwrap());
        assert!((a.re / (1e5 * f.powf(0.3)) - 1.0).abs() < 1e-12, "{f}");
    }
    // The policy as written in TOML; a misspelt one is refused.
    let toml = "model = \"table\"\nextrapolation = \"log-linear\"\nfreq_hz = [1.0, 10.0]\nstorage_pa = [1e5, 2e5]\nloss_factor = [0.5, 0.25]\n";
    let m: ModulusModel = toml::from_str(toml).unwrap();
    let g = m.at(100.0, None).unwrap();
    assert!((g.re / 4e5 - 1.0).abs() < 1e-12 && (g.im / g.re / 0.125 - 1.0).abs() < 1e-12);
    assert!(toml::from_str::<ModulusModel>(&toml.replace("log-linear", "linear")).is_err());
    assert!(m.modulus(2.0 * PI * 100.0).re > 3.9e5);
}
