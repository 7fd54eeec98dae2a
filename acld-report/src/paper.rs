//! What the paper states, as data: its scenarios and figure numbers, the
//! validation frequencies, and the statements the claims table sets beside acld's
//! numbers ([`crate::summary::claims`]). Nothing here is computed.

/// The validation scenario (Fig. 5).
pub const VALIDATION: &str = "validation";

/// The three beams of Figs. 6-18, with their figure numbers
/// (voltage, loss factor, kinetic energy, sound power) and a short name.
pub const BEAMS: [(&str, &str, [u32; 4]); 3] = [
    ("paper-ss", "simply supported", [6, 9, 13, 16]),
    ("paper-clamped", "clamped", [7, 10, 14, 17]),
    ("paper-cantilever", "cantilever", [8, 11, 15, 18]),
];

/// The paper's model frequencies of the validation cantilever (Hz).
pub const PAPER_MODEL_HZ: [f64; 2] = [25.25, 151.0];
/// The experiment's frequencies of the validation cantilever (Hz).
pub const EXPERIMENT_HZ: [f64; 2] = [26.5, 148.75];

/// The paper's control voltage over a switched-on band of the simply supported beam.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VoltageBand {
    /// Mode number.
    pub mode: usize,
    /// The paper's words.
    pub statement: &'static str,
    /// The band's width (Hz).
    pub width_hz: f64,
}

/// The paper's statements and numbers that the claims table checks.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PaperClaims {
    /// Simply supported: the control voltage over the switched-on bands of modes 1 and 3.
    pub ss_voltage_bands: [VoltageBand; 2],
    /// Simply supported: the switched-on bandwidths of modes 1 and 3, in words.
    pub ss_bandwidths: &'static str,
    /// Simply supported: kinetic-energy reduction by the ACLD, `(mode, dB)`.
    pub ss_ke_reduction_db: [(usize, f64); 2],
    /// Mode 1: the peak radiated sound power with the active ACLD, in words.
    pub mode1_sound_power: &'static str,
    /// Mode 2 of the simply supported and clamped beams, in words.
    pub mode2_left_alone: &'static str,
    /// The cantilever's switched-on bands, in words.
    pub cantilever_bands: &'static str,
    /// The simply supported beam's treated first mode, in words.
    pub ss_first_mode: &'static str,
}

/// The paper's claims.
pub const PAPER: PaperClaims = PaperClaims {
    ss_voltage_bands: [
        VoltageBand {
            mode: 1,
            statement: "7.19 V at 74 Hz to 6.45 V at 84 Hz (mean 6.82 V)",
            width_hz: 10.0,
        },
        VoltageBand {
            mode: 3,
            statement: "0.16 V at 650 Hz to 0.159 V at 754 Hz (mean 0.1595 V)",
            width_hz: 104.0,
        },
    ],
    ss_bandwidths: "10 Hz and 104 Hz",
    ss_ke_reduction_db: [(1, 61.0), (3, 35.0)],
    mode1_sound_power: "below 0 dB re 1e-12 W for all three beams",
    mode2_left_alone: "no change in the control voltage at the second mode",
    cantilever_bands: "significantly narrower than the other beams",
    ss_first_mode: "first-mode voltage plateau at 74-84 Hz (mode near 79 Hz)",
};
