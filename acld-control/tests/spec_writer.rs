//! The one `[control]` writer (`ControlTable::with_scenario`): what it writes parses
//! back (by `spec::from_scenario_toml`, the reader of `acld control` and `acld
//! simulate`) to the very table written, and leaves the scenario itself as it was.

use acld_control::spec::{from_scenario_toml, ControlTable, RationalSpec, SensorSpec};
use acld_control::Sensor;
use acld_core::{scenarios, Scenario};
use num_complex::Complex64 as c64;

fn pd() -> ControlTable {
    ControlTable {
        sensor: Some(SensorSpec::of(&Sensor::Point { xi: 0.3 })),
        cutoff_hz: Some(2000.0),
        // Values with long decimal expansions: the round trip must be exact.
        kp: Some(vec![-3.031223456789e6, 1.0 / 3.0]),
        kd: Some(vec![5.474359e0, -2.0e-7]),
        rational: Vec::new(),
    }
}

fn rational() -> ControlTable {
    let p = c64::new(-123.456789, 9876.54321);
    let z = c64::new(17.5, -0.1);
    ControlTable {
        sensor: Some(SensorSpec::of(&Sensor::Extension { patch: 0 })),
        cutoff_hz: None,
        kp: None,
        kd: None,
        rational: vec![
            RationalSpec::of(
                1.234567890123e-4,
                &[z, z.conj(), c64::new(-1.0, 0.0)],
                &[p, p.conj(), c64::new(-1e4, 0.0)],
            ),
            RationalSpec::of(2.5, &[], &[c64::new(-3.0, 0.0)]),
        ],
    }
}

/// The scenario of a document, its `[control]` table set aside (as `acld` reads it).
fn scenario_of(text: &str) -> Scenario {
    let mut t: toml::Table = text.parse().unwrap();
    t.remove("control");
    Scenario::from_toml_str(&toml::to_string(&t).unwrap()).unwrap()
}

fn scenario_text() -> String {
    scenarios::builtin("paper-ss")
        .unwrap()
        .to_toml_string()
        .unwrap()
}

#[test]
fn written_tables_parse_back_equal() {
    let base = scenario_text();
    for table in [pd(), rational()] {
        let full = table.with_scenario(&base).unwrap();
        assert_eq!(from_scenario_toml(&full).unwrap(), Some(table.clone()));
        // The scenario part is unchanged.
        assert_eq!(scenario_of(&full), scenario_of(&base));
        // The table alone through the same text.
        assert_eq!(
            ControlTable::from_toml_str(&table.to_toml_string()).unwrap(),
            table
        );
    }
}

#[test]
fn a_table_already_there_is_replaced_not_doubled() {
    let first = pd().with_scenario(&scenario_text()).unwrap();
    let second = rational().with_scenario(&first).unwrap();
    assert_eq!(from_scenario_toml(&second).unwrap(), Some(rational()));
    assert_eq!(second.matches("[control]").count(), 1);
    assert_eq!(scenario_of(&second), scenario_of(&scenario_text()));
}

#[test]
fn the_written_table_is_the_law_it_came_from() {
    // The parsed table makes the same feedback as the table written.
    let full = rational().with_scenario(&scenario_text()).unwrap();
    let back = from_scenario_toml(&full).unwrap().unwrap();
    let (a, b) = (rational().feedback(2).unwrap(), back.feedback(2).unwrap());
    for k in 0..2 {
        for w in [1.0, 100.0, 1e4] {
            let s = c64::new(0.0, w);
            assert_eq!(a.controller(k, s), b.controller(k, s));
        }
    }
}

#[test]
fn a_scenario_that_does_not_parse_is_an_error() {
    let e = pd().with_scenario("[beam\nlength = 1").unwrap_err();
    assert!(e.to_string().contains("does not parse"), "{e}");
}
