//! The time response sampled every few steps (`simulate_sampled`) against the response
//! sampled at every step (`simulate`) at the same times, and its own energy balance, on
//! the default elements: with no voltage limit (intervals stepped at once), across a
//! burst's end inside an interval, and with a limit (stepped at `h`).

use acld_control::simulate::{simulate, simulate_sampled};
use acld_control::{
    ClosedLoop, Feedback, HostDamping, Input, Sensor, SimulateOptions, TimeResponse,
};
use acld_core::{scenarios, Layout};

fn series(r: &TimeResponse) -> Vec<(&'static str, Vec<f64>)> {
    vec![
        ("time", r.time_s.clone()),
        ("load", r.load_factor.clone()),
        ("sensor", r.sensor[0].clone()),
        ("voltage", r.voltage[0].clone()),
        ("kinetic", r.kinetic_energy_j.clone()),
        ("stored", r.stored_energy_j.clone()),
        ("load work", r.load_work_j.clone()),
        ("actuator work", r.actuator_work_j.clone()),
        ("dissipated", r.dissipated_j.clone()),
    ]
}

#[test]
fn a_sampled_response_equals_the_full_one_at_its_samples_and_balances() {
    let layout = Layout::new(scenarios::builtin("paper-cantilever").unwrap()).unwrap();
    let mut fb = Feedback::common(1, Sensor::Point { xi: 1.0 }, 3e5, 0.0);
    fb.cutoff_hz = Some(3000.0);
    let cl = ClosedLoop::new(&layout, fb, HostDamping::Reject).unwrap();
    let burst = |cycles| Input::Burst {
        freq_hz: 30.0,
        cycles,
    };
    // 3.1 cycles end at 0.10333 s, inside an interval of 20 steps of 5e-5 s.
    for (input, vmax, every) in [
        (burst(3.1), vec![], 20),
        (burst(10.0), vec![], 7),
        (Input::Impulse, vec![], 20),
        (burst(3.1), vec![0.02], 20),
    ] {
        let o = SimulateOptions {
            input,
            duration_s: 0.2,
            step_s: 5e-5,
            max_voltage: vmax.clone(),
        };
        let full = simulate(&cl, &o).unwrap();
        let part = simulate_sampled(&cl, &o, every).unwrap();
        let n = full.time_s.len() - 1;
        let picks: Vec<usize> = (0..=n).filter(|i| i % every == 0 || *i == n).collect();
        assert_eq!(part.time_s.len(), picks.len(), "{input:?}");
        if !vmax.is_empty() {
            assert!(part.saturated_steps > 0, "{input:?}: the limit never acted");
            assert_eq!(part.saturated_steps, full.saturated_steps);
        }
        for ((name, a), (_, b)) in series(&part).into_iter().zip(series(&full)) {
            let peak = b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            let worst = picks
                .iter()
                .zip(&a)
                .map(|(&i, x)| (x - b[i]).abs())
                .fold(0.0, f64::max);
            // The per-step reference carries n_steps roundings of its propagator (its
            // generator's phase drifts by about 7e-9 over 4000 steps), the sampled one
            // n_steps / every.
            eprintln!(
                "{input:?} every {every}: {name} {:.1e}",
                worst / peak.max(f64::MIN_POSITIVE)
            );
            assert!(
                worst <= 1e-7 * peak,
                "{input:?} every {every}: {name} {worst:e} of {peak:e}"
            );
        }
        let scale = part
            .load_work_j
            .iter()
            .chain(&part.stored_energy_j)
            .fold(0.0f64, |m, v| m.max(v.abs()));
        let balance = (0..part.time_s.len())
            .map(|i| part.balance_j(i).abs())
            .fold(0.0, f64::max);
        assert!(
            balance <= 1e-6 * scale,
            "{input:?}: balance {balance:e} of {scale:e}"
        );
    }
    assert!(simulate_sampled(
        &cl,
        &SimulateOptions {
            input: Input::Step,
            duration_s: 0.01,
            step_s: 1e-4,
            max_voltage: vec![],
        },
        0
    )
    .is_err());
}
