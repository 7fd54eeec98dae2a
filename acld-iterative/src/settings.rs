//! Settings for [`Newton`](crate::Newton), with a validating builder (after
//! clarabel's `DefaultSettingsBuilder`).

use thiserror::Error;

/// Tuning of the globalized Newton solve of Eq. 22.
///
/// All tolerances and radii refer to the *normalized* problem (see
/// [`Newton`](crate::Newton), "Scaling"): the pencil whitened by the Cholesky factor
/// of the unit-diagonal `B`, in the chart coordinates `y` (an affine function of the
/// voltages), with the Rayleigh quotient divided by `rho = ||C||_F`. The residual is
/// the Euclidean norm of the real gradient of `r / rho` in `y`, times
/// `1 + ||y||^2`, i.e. twice an eigen-residual of the whitened pencil (see
/// [`Newton`](crate::Newton), "Stopping rule"); it is unchanged when `A` or `B` are
/// multiplied by a constant or the voltages by any invertible linear map (such as a
/// patch's voltage unit).
#[derive(Clone, Debug, PartialEq)]
pub struct NewtonSettings {
    /// Largest number of outer (trust-region or Newton) iterations per attempt.
    pub max_iter: usize,
    /// Converged (`SolveStatus::Solved`) when the normalized gradient norm is at most this.
    pub tolerance: f64,
    /// Reduced accuracy (`SolveStatus::AlmostSolved`) when it is at most this.
    pub reduced_tolerance: f64,
    /// Initial trust-region radius, in chart units of `y`; also the longest plain
    /// Newton step tried outside the trust region (see [`Newton`](crate::Newton)).
    pub initial_radius: f64,
    /// Largest trust-region radius, in chart units of `y`.
    pub max_radius: f64,
    /// How many times a non-maximal critical point (a saddle of Eq. 22, found by
    /// the second-order check) may be escaped along its direction of ascent.
    pub max_restarts: usize,
}

impl Default for NewtonSettings {
    fn default() -> Self {
        Self {
            max_iter: 200,
            tolerance: 1e-12,
            reduced_tolerance: 1e-8,
            initial_radius: 1.0,
            max_radius: 1e3,
            max_restarts: 4,
        }
    }
}

impl NewtonSettings {
    /// A builder starting from the defaults.
    pub fn builder() -> NewtonSettingsBuilder {
        NewtonSettingsBuilder::default()
    }
}

/// An invalid [`NewtonSettings`] field.
#[derive(Clone, Debug, Error, PartialEq)]
pub enum SettingsError {
    /// The field's value is outside its allowed range.
    #[error("invalid Newton setting `{field}` = {value}: {reason}")]
    Invalid {
        /// Field name.
        field: &'static str,
        /// The rejected value, printed.
        value: String,
        /// The allowed range, in words.
        reason: &'static str,
    },
}

/// Builder for [`NewtonSettings`]; [`build`](Self::build) validates.
#[derive(Clone, Debug, Default)]
pub struct NewtonSettingsBuilder {
    settings: NewtonSettings,
}

impl NewtonSettingsBuilder {
    /// Sets [`NewtonSettings::max_iter`] (at least 1).
    pub fn max_iter(mut self, v: usize) -> Self {
        self.settings.max_iter = v;
        self
    }
    /// Sets [`NewtonSettings::tolerance`] (finite, `> 0`).
    pub fn tolerance(mut self, v: f64) -> Self {
        self.settings.tolerance = v;
        self
    }
    /// Sets [`NewtonSettings::reduced_tolerance`] (finite, `>= tolerance`).
    pub fn reduced_tolerance(mut self, v: f64) -> Self {
        self.settings.reduced_tolerance = v;
        self
    }
    /// Sets [`NewtonSettings::initial_radius`] (finite, `> 0`, `<= max_radius`).
    pub fn initial_radius(mut self, v: f64) -> Self {
        self.settings.initial_radius = v;
        self
    }
    /// Sets [`NewtonSettings::max_radius`] (finite, `> 0`).
    pub fn max_radius(mut self, v: f64) -> Self {
        self.settings.max_radius = v;
        self
    }
    /// Sets [`NewtonSettings::max_restarts`].
    pub fn max_restarts(mut self, v: usize) -> Self {
        self.settings.max_restarts = v;
        self
    }

    /// Validates and returns the settings.
    pub fn build(self) -> Result<NewtonSettings, SettingsError> {
        let s = self.settings;
        let bad = |field, value: String, reason| {
            Err(SettingsError::Invalid {
                field,
                value,
                reason,
            })
        };
        let pos = |v: f64| v.is_finite() && v > 0.0;
        if s.max_iter == 0 {
            return bad("max_iter", s.max_iter.to_string(), "must be at least 1");
        }
        if !pos(s.tolerance) {
            return bad(
                "tolerance",
                s.tolerance.to_string(),
                "must be finite and > 0",
            );
        }
        if !pos(s.reduced_tolerance) || s.reduced_tolerance < s.tolerance {
            return bad(
                "reduced_tolerance",
                s.reduced_tolerance.to_string(),
                "must be finite and >= tolerance",
            );
        }
        if !pos(s.max_radius) {
            return bad(
                "max_radius",
                s.max_radius.to_string(),
                "must be finite and > 0",
            );
        }
        if !pos(s.initial_radius) || s.initial_radius > s.max_radius {
            return bad(
                "initial_radius",
                s.initial_radius.to_string(),
                "must be finite, > 0 and <= max_radius",
            );
        }
        Ok(s)
    }
}
