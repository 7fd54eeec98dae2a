//! Test helpers shared by the acld crates, as a dev-dependency only: the seeded
//! generator the tests draw from, and a problem that carries its solve options
//! for tests that solve one problem at a time, one runner for the
//! command-line tests ([`cli`]), the scaffolding of the discretization
//! tests ([`fe`]), and the sliver layouts and their answers ([`slivers`]).

#![warn(missing_docs)]

pub mod cli;
pub mod fe;
pub mod slivers;

use acld_core::control::{
    ControlProblem, ControlSolution, SolveError, SolveOptions, VoltageSolver,
};
use faer::Mat;
use num_complex::Complex64 as c64;
use std::f64::consts::PI;

/// SplitMix64: small, seeded, dependency-free.
#[derive(Clone, Debug)]
pub struct Rng(u64);

impl Rng {
    /// The generator with state `seed`.
    pub fn new(seed: u64) -> Self {
        Self(seed)
    }

    /// The generator with a scrambled `seed` (nearby seeds start far apart).
    pub fn scrambled(seed: u64) -> Self {
        Self(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ 0xD1B5_4A32_D192_ED03)
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `[0, 1)`.
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in `(0, 1)` (never 0: safe under a logarithm).
    pub fn uniform_open(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }

    /// Standard normal (Box-Muller).
    pub fn normal(&mut self) -> f64 {
        let (u1, u2) = (self.uniform_open(), self.uniform_open());
        (-2.0 * u1.ln()).sqrt() * (2.0 * PI * u2).cos()
    }

    /// Complex with independent standard normal parts.
    pub fn cnormal(&mut self) -> c64 {
        c64::new(self.normal(), self.normal())
    }

    /// Uniform in `[lo, hi)`.
    pub fn between(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }

    /// Complex with both parts uniform in `[-half, half)`.
    pub fn csquare(&mut self, half: f64) -> c64 {
        c64::new(self.between(-half, half), self.between(-half, half))
    }

    /// Complex uniform (in area) in the disc of radius `r`.
    pub fn disc(&mut self, r: f64) -> c64 {
        let rho = r * self.uniform().sqrt();
        c64::from_polar(rho, 2.0 * PI * self.uniform())
    }

    /// Uniform in `0..k`.
    pub fn below(&mut self, k: usize) -> usize {
        (self.next_u64() % k as u64) as usize
    }
}

/// A pencil with the options a test solves it under: dereferences to the
/// [`ControlProblem`], so `p.dissipation` and `p.loss_factor(v)` read as before.
#[derive(Clone, Debug)]
pub struct Problem {
    /// The pencil.
    pub pencil: ControlProblem,
    /// Per-patch limits, if any.
    pub max_voltage: Option<Vec<f64>>,
    /// A start, if any.
    pub start: Option<Vec<c64>>,
}

impl Problem {
    /// The pencil `(dissipation, reference)` at `omega = 1`, with no limits and
    /// no start.
    pub fn pencil(dissipation: Mat<c64>, reference: Mat<c64>) -> Self {
        ControlProblem {
            omega: 1.0,
            dissipation,
            reference,
        }
        .into()
    }

    /// The options of this problem.
    pub fn options(&self) -> SolveOptions {
        SolveOptions {
            max_voltage: self.max_voltage.clone(),
            start: self.start.clone(),
        }
    }
}

impl From<ControlProblem> for Problem {
    fn from(pencil: ControlProblem) -> Self {
        Self {
            pencil,
            max_voltage: None,
            start: None,
        }
    }
}

impl std::ops::Deref for Problem {
    type Target = ControlProblem;
    fn deref(&self) -> &ControlProblem {
        &self.pencil
    }
}

impl std::ops::DerefMut for Problem {
    fn deref_mut(&mut self) -> &mut ControlProblem {
        &mut self.pencil
    }
}

/// One-off solves of a [`Problem`] by any backend (a fresh workspace each time,
/// through [`VoltageSolver::solve_once`]).
pub trait SolveCase {
    /// Solves `p` under its own options.
    fn solve_case(&self, p: &Problem) -> Result<ControlSolution, SolveError>;
}

impl<T: VoltageSolver + ?Sized> SolveCase for T {
    fn solve_case(&self, p: &Problem) -> Result<ControlSolution, SolveError> {
        self.solve_once(&p.pencil, &p.options())
    }
}
