//! The design space: `n` patches on `[0, 1]` (xi = x/a), lengths `L_k >= L_min`,
//! gaps between neighbours `>= g_min`, end gaps `>= 0`, and the total coverage
//! `sum L_k` fixed or within bounds.
//!
//! A point `u` of the unit cube `[0, 1]^d` maps onto that set one to one
//! (up to the cube's faces): the length shares and the gap shares are uniform
//! stick-breakings of the free length (`share_i = 1 - u_i^(1/k)` of what is left
//! with `k` parts still to come), so that a uniform `u` is a uniform layout.
//! `d = (n - 1) + n` (+1 when the coverage is free).

use crate::cost::Objective;
use crate::MAX_PATCHES;
use acld_core::{Layout, Patch, Scenario};
use thiserror::Error;

/// Tolerance of the feasibility checks (share of the beam).
pub const FEASIBILITY_TOL: f64 = 1e-9;

/// Default minimum patch length and gap between patches (share of the beam).
pub const DEFAULT_MIN_SHARE: f64 = 0.02;

/// Why a design cannot be run, or a layout is outside it. Each names the flag
/// and says how to fix it.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum DesignError {
    /// An input out of range.
    #[error("invalid input: `{flag}` = {value}; allowed: {allowed}")]
    Invalid {
        /// Command-line flag (or field) at fault.
        flag: &'static str,
        /// The value given.
        value: String,
        /// The allowed range, and the fix.
        allowed: String,
    },
    /// The patches cannot fit: the count, coverage and minimum sizes contradict.
    #[error("infeasible layout space: {reason}; {fix}")]
    Infeasible {
        /// What contradicts what.
        reason: String,
        /// How to make room.
        fix: String,
    },
    /// A layout that breaks the design's bounds (a check on a result).
    #[error("layout outside the design space: {0}")]
    Outside(String),
    /// The loss-factor objective without a limit on every patch.
    #[error("`--objective` {objective} needs a voltage limit on every patch (without one the maximum loss factor is unlimited or unbounded): give --max-voltage V, or max_voltage on every [[patch]]")]
    NeedsLimits {
        /// The objective as written.
        objective: String,
    },
    /// The model refused a layout or a frequency.
    #[error("{0}")]
    Model(#[from] acld_core::AcldError),
    /// A control strategy had no answer.
    #[error("{what} at {freq_hz} Hz: {reason}")]
    Strategy {
        /// Which term.
        what: &'static str,
        /// Frequency (Hz).
        freq_hz: f64,
        /// The strategy's error.
        reason: String,
    },
    /// No layout the search tried had a finite cost.
    #[error("no layout has a finite cost ({evaluations} tried); last failure: {last}")]
    NoFiniteCost {
        /// Cost evaluations tried.
        evaluations: u64,
        /// The last failure, in words.
        last: String,
    },
}

/// Total coverage: fixed (`min == max`) or free within `[min, max]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Coverage {
    /// Smallest total coverage (share of the beam).
    pub min: f64,
    /// Largest total coverage.
    pub max: f64,
}

impl Coverage {
    /// A fixed coverage.
    pub fn fixed(c: f64) -> Coverage {
        Coverage { min: c, max: c }
    }
    /// Whether the coverage is a design variable.
    pub fn is_free(&self) -> bool {
        self.max > self.min
    }
}

/// The design problem.
#[derive(Clone, Debug)]
pub struct Design {
    /// The scenario: beam, load, modes, and the templates of the patches (patch `k`
    /// copies the scenario's patch `min(k, last)`: layers and `max_voltage`).
    pub scenario: Scenario,
    /// Patch count.
    pub count: usize,
    /// Total coverage.
    pub coverage: Coverage,
    /// Smallest patch length (share of the beam).
    pub min_length: f64,
    /// Smallest gap between neighbouring patches (share of the beam).
    pub min_gap: f64,
    /// Band `(from, to)` in Hz.
    pub band_hz: (f64, f64),
    /// Frequency points in the band, both ends included, linearly spaced.
    pub points: usize,
    /// What is minimized.
    pub objective: Objective,
}

fn invalid(flag: &'static str, value: impl std::fmt::Display, allowed: &str) -> DesignError {
    DesignError::Invalid {
        flag,
        value: value.to_string(),
        allowed: allowed.to_string(),
    }
}

/// Uniform stick-breaking of `u` (`m - 1` entries) into `m` shares summing to 1.
fn shares(u: &[f64], out: &mut [f64]) {
    let m = out.len();
    let mut rest = 1.0;
    for i in 0..m.saturating_sub(1) {
        let k = (m - 1 - i) as f64;
        let x = rest * (1.0 - u[i].clamp(0.0, 1.0).powf(1.0 / k));
        out[i] = x;
        rest = (rest - x).max(0.0);
    }
    if m > 0 {
        out[m - 1] = rest;
    }
}

/// The inverse of [`shares`].
fn unshares(x: &[f64], u: &mut [f64]) {
    let m = x.len();
    let mut rest = 1.0;
    for i in 0..m.saturating_sub(1) {
        let k = (m - 1 - i) as f64;
        let s = if rest > 0.0 {
            (x[i] / rest).clamp(0.0, 1.0)
        } else {
            0.0
        };
        u[i] = (1.0 - s).powf(k).clamp(0.0, 1.0);
        rest -= x[i];
    }
}

impl Design {
    /// Checks the inputs before any work: count, coverage, minimum sizes, band,
    /// points, templates, and that the patches fit.
    pub fn validate(&self) -> Result<(), DesignError> {
        let n = self.count;
        if !(1..=MAX_PATCHES).contains(&n) {
            return Err(invalid(
                "--count",
                n,
                &format!("an integer from 1 to {MAX_PATCHES}"),
            ));
        }
        if self.scenario.patches.is_empty() {
            return Err(invalid(
                "SCENARIO",
                "no [[patch]]",
                "a scenario with at least one [[patch]] (the template of the layers), or --patches",
            ));
        }
        let c = self.coverage;
        let cov = if c.is_free() {
            format!("{}-{}", c.min, c.max)
        } else {
            format!("{}", c.min)
        };
        if !(c.min > 0.0 && c.max < 1.0 && c.min <= c.max && c.min.is_finite() && c.max.is_finite())
        {
            return Err(invalid(
                "--coverage",
                &cov,
                "a share in (0, 1), or a range MIN-MAX with 0 < MIN < MAX < 1",
            ));
        }
        for (flag, v) in [
            ("--min-length", self.min_length),
            ("--min-gap", self.min_gap),
        ] {
            if !(v.is_finite() && (0.0..0.5).contains(&v)) {
                return Err(invalid(
                    flag,
                    v,
                    "a share of the beam in [0, 0.5), e.g. 0.02",
                ));
            }
        }
        if !(self.min_length > 0.0) {
            return Err(invalid(
                "--min-length",
                self.min_length,
                "a share of the beam above 0 (a patch of zero length is no patch), e.g. 0.02",
            ));
        }
        let (a, b) = self.band_hz;
        acld_core::layout::check_frequency("--band", a)?;
        acld_core::layout::check_frequency("--band", b)?;
        if !(b > a) {
            return Err(invalid(
                "--band",
                format!("{a}-{b}"),
                "FROM-TO with FROM < TO (Hz): a band average needs a band, e.g. 20-1000",
            ));
        }
        if !(2..=100_000).contains(&self.points) {
            return Err(invalid(
                "--points",
                self.points,
                "2 to 100000 (a band average needs both ends of the band)",
            ));
        }
        let nf = n as f64;
        if c.min < nf * self.min_length - FEASIBILITY_TOL {
            return Err(DesignError::Infeasible {
                reason: format!(
                    "{n} patches of at least {} each need a coverage of at least {}, but --coverage is {cov}",
                    self.min_length,
                    nf * self.min_length
                ),
                fix: "raise --coverage, lower --min-length or --count".into(),
            });
        }
        if c.max + (nf - 1.0) * self.min_gap > 1.0 + FEASIBILITY_TOL {
            return Err(DesignError::Infeasible {
                reason: format!(
                    "{n} patches covering {} with gaps of at least {} between them need {} of the beam",
                    c.max,
                    self.min_gap,
                    c.max + (nf - 1.0) * self.min_gap
                ),
                fix: "lower --coverage, --min-gap or --count".into(),
            });
        }
        if self.objective.needs_limits() {
            let limited = (0..n).all(|k| self.template(k).max_voltage.is_some());
            if !limited {
                return Err(DesignError::NeedsLimits {
                    objective: self.objective.to_string(),
                });
            }
        }
        Ok(())
    }

    /// The template of patch `k` (0-based): the scenario's patch `min(k, last)`.
    pub fn template(&self, k: usize) -> &Patch {
        let p = &self.scenario.patches;
        &p[k.min(p.len() - 1)]
    }

    /// Dimension of the cube.
    pub fn dim(&self) -> usize {
        2 * self.count - 1 + usize::from(self.coverage.is_free())
    }

    /// The layout (patch extents in xi, ascending) of a cube point `u`.
    pub fn extents(&self, u: &[f64]) -> Vec<(f64, f64)> {
        let n = self.count;
        assert_eq!(u.len(), self.dim(), "one coordinate per dimension");
        let c = if self.coverage.is_free() {
            let t = u[2 * n - 1].clamp(0.0, 1.0);
            self.coverage.min + (self.coverage.max - self.coverage.min) * t
        } else {
            self.coverage.min
        };
        let mut ls = [0.0; MAX_PATCHES];
        let mut gs = [0.0; MAX_PATCHES + 1];
        shares(&u[..n - 1], &mut ls[..n]);
        shares(&u[n - 1..2 * n - 1], &mut gs[..n + 1]);
        let free_len = (c - n as f64 * self.min_length).max(0.0);
        let free_gap = (1.0 - c - (n as f64 - 1.0) * self.min_gap).max(0.0);
        let mut x = free_gap * gs[0];
        let mut out = Vec::with_capacity(n);
        for k in 0..n {
            let len = self.min_length + free_len * ls[k];
            let end = (x + len).min(1.0);
            out.push((x.max(0.0), end));
            if k + 1 < n {
                x = end + self.min_gap + free_gap * gs[k + 1];
            }
        }
        out
    }

    /// The cube point of a layout, if the layout lies in the design space.
    pub fn point_of(&self, extents: &[(f64, f64)]) -> Option<Vec<f64>> {
        self.check(extents).ok()?;
        let n = self.count;
        let c: f64 = extents.iter().map(|(a, b)| b - a).sum();
        let free_len = c - n as f64 * self.min_length;
        let free_gap = 1.0 - c - (n as f64 - 1.0) * self.min_gap;
        let mut ls = [0.0; MAX_PATCHES];
        let mut gs = [0.0; MAX_PATCHES + 1];
        for k in 0..n {
            let l = extents[k].1 - extents[k].0 - self.min_length;
            ls[k] = if free_len > 0.0 {
                (l / free_len).max(0.0)
            } else {
                1.0 / n as f64
            };
            let g = if k == 0 {
                extents[0].0
            } else {
                extents[k].0 - extents[k - 1].1 - self.min_gap
            };
            gs[k] = if free_gap > 0.0 {
                (g / free_gap).max(0.0)
            } else {
                1.0 / (n + 1) as f64
            };
        }
        gs[n] = if free_gap > 0.0 {
            ((1.0 - extents[n - 1].1) / free_gap).max(0.0)
        } else {
            1.0 / (n + 1) as f64
        };
        let mut u = vec![0.0; self.dim()];
        unshares(&ls[..n], &mut u[..n - 1]);
        unshares(&gs[..n + 1], &mut u[n - 1..2 * n - 1]);
        if self.coverage.is_free() {
            u[2 * n - 1] =
                ((c - self.coverage.min) / (self.coverage.max - self.coverage.min)).clamp(0.0, 1.0);
        }
        Some(u)
    }

    /// Whether a layout lies in the design space (count, order, lengths, gaps,
    /// coverage, inside the beam), within [`FEASIBILITY_TOL`].
    pub fn check(&self, extents: &[(f64, f64)]) -> Result<(), DesignError> {
        let tol = FEASIBILITY_TOL;
        let out = |s: String| Err(DesignError::Outside(s));
        if extents.len() != self.count {
            return out(format!(
                "{} patches, the design has {}",
                extents.len(),
                self.count
            ));
        }
        for (k, &(a, b)) in extents.iter().enumerate() {
            if !(a >= -tol && b <= 1.0 + tol) {
                return out(format!("patch {} at {a}-{b} leaves the beam", k + 1));
            }
            if !(b - a >= self.min_length - tol) {
                return out(format!(
                    "patch {} is {} long, the minimum is {}",
                    k + 1,
                    b - a,
                    self.min_length
                ));
            }
            if k > 0 && !(a - extents[k - 1].1 >= self.min_gap - tol) {
                return out(format!(
                    "the gap between patches {} and {} is {}, the minimum is {}",
                    k,
                    k + 1,
                    a - extents[k - 1].1,
                    self.min_gap
                ));
            }
        }
        let c: f64 = extents.iter().map(|(a, b)| b - a).sum();
        if !(c >= self.coverage.min - tol && c <= self.coverage.max + tol) {
            return out(format!(
                "coverage {c}, the design allows {}-{}",
                self.coverage.min, self.coverage.max
            ));
        }
        Ok(())
    }

    /// The scenario with patches at `extents` (patch `k` from its template, limits kept).
    pub fn scenario_at(&self, extents: &[(f64, f64)]) -> Scenario {
        let mut s = self.scenario.clone();
        s.patches = extents
            .iter()
            .enumerate()
            .map(|(k, &(start, end))| Patch {
                start,
                end,
                ..self.template(k).clone()
            })
            .collect();
        s
    }

    /// The validated layout at `extents`.
    pub fn layout_at(&self, extents: &[(f64, f64)]) -> Result<Layout, DesignError> {
        Ok(Layout::new(self.scenario_at(extents))?)
    }

    /// The band's frequencies (Hz), both ends included.
    pub fn frequencies(&self) -> Vec<f64> {
        let (a, b) = self.band_hz;
        let m = self.points.max(2);
        (0..m)
            .map(|i| {
                if i + 1 == m {
                    b
                } else {
                    a + (b - a) * i as f64 / (m - 1) as f64
                }
            })
            .collect()
    }

    /// The per-patch voltage limits of a layout of this design (V; `+inf` where none),
    /// or `None` when no patch has one.
    pub fn limits(&self) -> Option<Vec<f64>> {
        let v: Vec<Option<f64>> = (0..self.count)
            .map(|k| self.template(k).max_voltage)
            .collect();
        v.iter()
            .any(Option::is_some)
            .then(|| v.iter().map(|x| x.unwrap_or(f64::INFINITY)).collect())
    }
}

/// Mirror of a layout about mid-span (`xi -> 1 - xi`), ascending.
pub fn mirror(extents: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let mut m: Vec<(f64, f64)> = extents.iter().map(|&(a, b)| (1.0 - b, 1.0 - a)).collect();
    m.reverse();
    m
}
