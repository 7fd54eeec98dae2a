//! The response measures a control voltage can minimize instead of maximizing the
//! loss factor: each is a Hermitian form of `z = [V, 1]` through the response
//! `q = T z` ([`crate::Model::kinetic_energy`],
//! [`crate::acoustics::Radiator::sound_power`], [`crate::Model::displacement`]).
//! The minimizers live in a backend crate (acld-multi's `strategies`).

/// A response objective to minimize.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Objective {
    /// Host flexural kinetic energy (J).
    KineticEnergy,
    /// Radiated sound power (W).
    SoundPower,
    /// `|w(xi)|^2` at `xi = x/a` (m^2).
    Displacement(f64),
}

impl Objective {
    /// Short name, as used on the command line (`min-ke`, `min-power`, `min-disp`).
    pub fn cli_name(&self) -> &'static str {
        match self {
            Objective::KineticEnergy => "min-ke",
            Objective::SoundPower => "min-power",
            Objective::Displacement(_) => "min-disp",
        }
    }

    /// Key under `"strategies"` in JSON and CSV column prefix.
    pub fn key(&self) -> &'static str {
        match self {
            Objective::KineticEnergy => "min_ke",
            Objective::SoundPower => "min_power",
            Objective::Displacement(_) => "min_disp",
        }
    }
}
