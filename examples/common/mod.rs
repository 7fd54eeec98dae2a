//! What the accuracy examples (`audit_defaults`, `default_convergence`) share.

use acld::evaluate::PointResult;

/// The numbers `acld eval` prints for one point: (name, value, is_db). The dB
/// ones (kinetic energy, sound power) are compared in absolute dB, the rest
/// relative.
pub fn numbers(p: &PointResult) -> Vec<(&'static str, f64, bool)> {
    let st = &p.strategies;
    let passive = st.passive();
    let mut v = vec![
        ("passive loss factor", passive.loss_factor, false),
        ("passive KE (dB)", passive.kinetic_energy_db, true),
        (
            "passive sound power (dB)",
            passive.sound_power_db.unwrap_or(f64::NAN),
            true,
        ),
        ("bare KE (dB)", p.bare.kinetic_energy_db, true),
    ];
    if let Some(m) = p.max() {
        v.push(("max loss factor", m.loss_factor, false));
        let vn = m.voltages.iter().map(|z| z.abs * z.abs).sum::<f64>().sqrt();
        v.push(("abs(V) at the max", vn, false));
        v.push(("max KE (dB)", m.kinetic_energy_db, true));
        v.push((
            "max sound power (dB)",
            m.sound_power_db.unwrap_or(f64::NAN),
            true,
        ));
    }
    if let Some(r) = st.result("paper") {
        v.push(("paper-rule abs(V)", r.voltages[0].abs, false));
        v.push(("paper-rule loss factor", r.loss_factor, false));
    }
    v
}
