//! Temperature shift: tables against the shifted analytic model, and the model's
//! moduli at a patch's temperature.

use acld_core::fractional::Fractional;
use acld_core::tabulated::{Extrapolation, TableModulus, TableRow};
use acld_core::temperature::{TemperatureShift, Wlf};
use acld_core::viscoelastic::{ModulusModel, PaperEq24, ShearModulus};
use acld_core::{scenarios, AcldError, Layout, Model};
use std::f64::consts::PI;

const WLF: TemperatureShift = TemperatureShift::Wlf(Wlf {
    c1: 8.86,
    c2: 101.6,
    t_ref_c: 20.0,
});

fn frac() -> Fractional {
    Fractional::new(3e5, 2e8, 0.55, 1e-4).unwrap()
}

fn rows_of(m: &dyn ShearModulus, freqs: &[f64], t: Option<f64>, a: f64) -> Vec<TableRow> {
    freqs
        .iter()
        .map(|&f| {
            let g = m.modulus(2.0 * PI * f * a);
            TableRow {
                freq_hz: f,
                storage_pa: g.re,
                loss_factor: g.im / g.re,
                temperature_c: t,
            }
        })
        .collect()
}

/// A WLF-shifted table sampled from the fractional model at T_ref equals the
/// WLF-shifted fractional model at (f, T) wherever f a_T is a table node.
#[test]
fn wlf_shift_of_table_equals_shifted_model_at_nodes() {
    let freqs: Vec<f64> = (0..25)
        .map(|i| 10f64.powf(-2.0 + 0.35 * i as f64))
        .collect();
    let table = TableModulus::from_rows(
        rows_of(&frac(), &freqs, None, 1.0),
        Extrapolation::Error,
        None,
    )
    .unwrap();
    let t = ModulusModel::Table(table).with_shift(WLF).unwrap();
    let a = ModulusModel::Fractional(frac()).with_shift(WLF).unwrap();
    for temp in [-10.0, 5.0, 20.0, 37.5, 60.0] {
        let a_t = WLF.shift_factor(temp, "t").unwrap();
        for &fr in &freqs {
            let f = fr / a_t;
            let (gt, ga) = (t.at(f, Some(temp)).unwrap(), a.at(f, Some(temp)).unwrap());
            assert!(
                (gt / ga - 1.0).norm() < 1e-12,
                "T = {temp}, f = {f}: {gt} vs {ga}"
            );
        }
    }
}

/// Rows measured at several temperatures (from the shifted model) make one master
/// curve: at each row's own (f, T) the table returns the row.
#[test]
fn multi_temperature_table_reduces_to_master_curve() {
    let freqs: Vec<f64> = (0..8).map(|i| 10f64.powf(0.5 * i as f64)).collect();
    let mut rows = Vec::new();
    for temp in [0.0, 20.0, 40.0] {
        let a_t = WLF.shift_factor(temp, "t").unwrap();
        rows.extend(rows_of(&frac(), &freqs, Some(temp), a_t));
    }
    let table = TableModulus::from_rows(rows.clone(), Extrapolation::Error, Some(&WLF)).unwrap();
    let m = ModulusModel::Table(table).with_shift(WLF).unwrap();
    for r in &rows {
        let g = m.at(r.freq_hz, r.temperature_c).unwrap();
        assert!((g.re / r.storage_pa - 1.0).abs() < 1e-12);
        assert!((g.im / g.re / r.loss_factor - 1.0).abs() < 1e-12);
    }
    // Without a shift law the temperature column is refused, naming it.
    let e = TableModulus::from_rows(rows, Extrapolation::Error, None).unwrap_err();
    assert!(e.to_string().contains("temperature_c"), "{e}");
}

/// The model evaluates each patch's modulus at omega a_T of its own temperature
/// (patch over scenario), and a table outside its range is an error of the response.
#[test]
fn model_moduli_at_patch_temperature() {
    let mut s = scenarios::builtin("paper-ss").unwrap();
    let m = ModulusModel::PaperEq24(PaperEq24::ISD112)
        .with_shift(WLF)
        .unwrap();
    s.patches[0].viscoelastic.modulus = m;
    s.temperature_c = Some(10.0);
    s.patches[0].viscoelastic.temperature_c = Some(45.0);
    let model = Model::new(&Layout::new(s.clone()).unwrap()).unwrap();
    let a = WLF.shift_factor(45.0, "t").unwrap();
    let w = 2.0 * PI * 300.0;
    let g = model.moduli_at(w).next().unwrap();
    let want = PaperEq24::ISD112.modulus(w * a);
    assert!((g / want - 1.0).norm() < 1e-14);
    // Beyond the WLF pole: refused, naming the patch's field.
    s.patches[0].viscoelastic.temperature_c = Some(-90.0);
    let e = Layout::new(s.clone()).unwrap_err().to_string();
    assert!(e.contains("patch[1].viscoelastic.temperature_c"), "{e}");
    // A table from 10 to 1000 Hz, asked at 5 Hz.
    let freqs: Vec<f64> = (0..9).map(|i| 10f64.powf(1.0 + 0.25 * i as f64)).collect();
    let t = TableModulus::from_rows(
        rows_of(&PaperEq24::ISD112, &freqs, None, 1.0),
        Extrapolation::Error,
        None,
    )
    .unwrap();
    s.patches[0].viscoelastic.modulus = ModulusModel::Table(t);
    s.patches[0].viscoelastic.temperature_c = None;
    let model = Model::new(&Layout::new(s).unwrap()).unwrap();
    let mut ws = model.workspace();
    assert!(model.respond(2.0 * PI * 100.0, &mut ws).is_ok());
    let e = model.respond(2.0 * PI * 5.0, &mut ws).unwrap_err();
    assert!(matches!(e, AcldError::OutsideTable { .. }), "{e}");
}

/// A table read from a CSV beside the scenario file (path relative to it).
#[test]
fn table_file_relative_to_scenario() {
    let dir = std::env::temp_dir().join(format!("acld-table-{}", std::process::id()));
    std::fs::create_dir_all(dir.join("data")).unwrap();
    std::fs::write(
        dir.join("data/g.csv"),
        "# comment\nfreq_hz,storage_pa,loss_factor\n1,5e5,0.1\n1000,3e6,0.5\n",
    )
    .unwrap();
    let text = scenarios::toml_text("paper-ss").unwrap().replace(
        "modulus = { model = \"paper-eq24\", kappa = 5.0e5, alpha = 6.0, zeta = 4.0, omega_hat = 1.0e4 }",
        "modulus = { model = \"table\", file = \"data/g.csv\", extrapolation = \"constant\" }",
    );
    std::fs::write(dir.join("s.toml"), &text).unwrap();
    let s = acld_core::Scenario::from_toml_file(&dir.join("s.toml")).unwrap();
    let l = Layout::new(s).unwrap();
    let g = l.scenario().patches[0]
        .viscoelastic
        .modulus
        .at(1.0, None)
        .unwrap();
    assert!((g.re / 5e5 - 1.0).abs() < 1e-14);
    // From a string the file is not read: refused, naming the field.
    let e = Layout::new(acld_core::Scenario::from_toml_str(&text).unwrap()).unwrap_err();
    assert!(
        e.to_string().contains("patch[1].viscoelastic.modulus.file"),
        "{e}"
    );
    std::fs::remove_dir_all(&dir).ok();
}
