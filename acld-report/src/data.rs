//! The plain data the figures and summaries are made of: one [`Sample`] per
//! frequency of a sweep (each strategy's measures, the bare beam), one
//! [`FrfSample`] per frequency of a frequency response. The facade converts its
//! sweep rows into these; nothing here computes physics.

/// One complex voltage amplitude (V).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Voltage {
    /// Real part (V).
    pub re: f64,
    /// Imaginary part (V).
    pub im: f64,
    /// Magnitude (V).
    pub abs: f64,
}

/// What one strategy does at one frequency.
#[derive(Clone, Debug, PartialEq)]
pub struct Measures {
    /// One voltage per patch.
    pub voltages: Vec<Voltage>,
    /// Electric field `|V| / h_c` per patch (V/m).
    pub electric_field_v_per_m: Vec<f64>,
    /// Loss factor.
    pub loss_factor: f64,
    /// Host flexural kinetic energy, dB re 1e-12 J.
    pub kinetic_energy_db: f64,
    /// Radiated sound power, dB re 1e-12 W (absent when not computed).
    pub sound_power_db: Option<f64>,
    /// Largest eigenvalue of `d^2 eta / dV dV*` at the voltage (paper and max).
    pub second_variation_re: Option<f64>,
}

/// The bare host beam at one frequency.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bare {
    /// dB re 1e-12 J.
    pub kinetic_energy_db: f64,
    /// dB re 1e-12 W (absent when not computed).
    pub sound_power_db: Option<f64>,
}

/// One frequency of a sweep.
#[derive(Clone, Debug, PartialEq)]
pub struct Sample {
    /// Frequency (Hz).
    pub freq_hz: f64,
    /// The strategies that succeeded here, by key (`passive`, `paper`, `max`,
    /// `min_ke`, `min_power`, `min_disp`).
    pub strategies: Vec<(&'static str, Measures)>,
    /// The bare beam; `None` where the model could not be solved.
    pub bare: Option<Bare>,
}

impl Sample {
    /// Strategy `key`, if it succeeded here.
    pub fn strategy(&self, key: &str) -> Option<&Measures> {
        self.strategies
            .iter()
            .find(|(k, _)| *k == key)
            .map(|(_, m)| m)
    }

    /// `V = 0`, if the model could be solved here.
    pub fn passive(&self) -> Option<&Measures> {
        self.strategy("passive")
    }

    /// The paper's rule, if it succeeded here.
    pub fn paper(&self) -> Option<&Measures> {
        self.strategy("paper")
    }

    /// The maximum, if it succeeded here.
    pub fn max(&self) -> Option<&Measures> {
        self.strategy("max")
    }
}

/// One frequency of a frequency response.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrfSample {
    /// Frequency (Hz).
    pub freq_hz: f64,
    /// `|w(xi) / V|` (m/V); `None` where the model could not be solved.
    pub per_volt_abs: Option<f64>,
}
