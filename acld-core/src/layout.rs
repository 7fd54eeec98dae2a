//! Inputs: beam, patches, excitation, mode counts and air (`docs/model.md` sections 2 and 15).
//!
//! A [`Scenario`] is what a TOML file or a Rust user writes, in SI units with patch
//! extents in `xi = x / a`. [`Layout::new`] validates it; only a `Layout` can be
//! assembled into a model, so every check runs before any number is computed.

use crate::acoustics::Air;
use crate::error::{invalid, AcldError, Result};
use crate::modes::Boundary;
use crate::viscoelastic::{ModulusModel, PaperEq24};
use limits::{BEAM_SIZE, DENSITY, LOSS_FACTOR_MAX, MODULUS, THICKNESS};
use serde::{Deserialize, Serialize};

/// The largest mode count accepted per field. The clamped and cantilever shapes
/// are evaluated stably to it (orthogonality to 1e-13 to mode 128, beta ~ 400,
/// `modes::tests::orthogonality_mass_and_stiffness_to_mode_128`); the cost of a
/// point grows as the cube of the flexural count.
pub const MAX_MODES: usize = 128;

/// The largest number of patches accepted.
pub const MAX_PATCHES: usize = 16;

/// The shortest patch accepted, `xi2 - xi1` (a fraction of the beam length).
pub const MIN_PATCH_LENGTH: f64 = 1e-4;

/// The largest number of point forces accepted.
pub const MAX_POINT_FORCES: usize = 64;

/// Frequencies accepted anywhere (Hz): a sweep's bounds and step, and every single
/// evaluation frequency ([`check_frequency`]). Beyond 1e7 Hz the response underflows.
pub const FREQUENCY: (f64, f64) = (1e-6, 1e7);

/// Refuses a frequency (Hz) outside [`FREQUENCY`], naming `field`.
pub fn check_frequency(field: &str, hz: f64) -> Result<()> {
    if hz.is_finite() && hz >= FREQUENCY.0 && hz <= FREQUENCY.1 {
        Ok(())
    } else {
        Err(invalid(
            field,
            hz,
            format!(
                "a finite frequency from {:e} to {:e} Hz",
                FREQUENCY.0, FREQUENCY.1
            ),
        ))
    }
}

/// Speeds of sound accepted (m/s): the sound-power quadrature's order grows as `1/c`.
pub const SOUND_SPEED: (f64, f64) = (100.0, 1e4);

/// Largest `|d31|` accepted (m/V); real piezoceramics are below 1e-9.
pub const MAX_D31: f64 = 1e-6;

/// Largest voltage limit accepted (V).
pub const MAX_VOLTAGE: f64 = 1e9;

/// Largest load amplitude accepted: `|pressure|` (Pa) and `|force|` (N).
pub const MAX_LOAD: f64 = 1e9;

/// Smallest non-zero load amplitude accepted: `|pressure|` (Pa) and `|force|` (N).
pub const MIN_LOAD: f64 = 1e-9;

/// The host beam.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Beam {
    /// Boundary conditions: `simply-supported`, `clamped` or `cantilever` (clamped at xi = 0).
    pub boundary: Boundary,
    /// Length `a` (m).
    pub length: f64,
    /// Width `b` (m).
    pub width: f64,
    /// Thickness `h_b` (m).
    pub thickness: f64,
    /// Young's modulus `E_b` (Pa).
    pub youngs_modulus: f64,
    /// Density `rho_b` (kg/m^3).
    pub density: f64,
    /// Structural loss factor `eta_b` (-), default 0.
    #[serde(default)]
    pub loss_factor: f64,
    /// How the host's axial displacement is modelled: `paper` (default, `u_b = -c1 u_c`
    /// on each patch, Eq. 10b) or `layerwise` (its own field over the whole beam).
    #[serde(default, skip_serializing_if = "Kinematics::is_paper")]
    pub kinematics: Kinematics,
    /// The host's axial supports of a simply supported beam under the layerwise
    /// kinematics: `pinned-roller` (default: fixed at xi = 0, free at xi = 1) or
    /// `pinned-pinned` (fixed at both ends). A clamp always fixes, a free end never.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub axial_ends: Option<AxialEnds>,
}

/// The kinematics of the host's axial displacement `u_b` (`docs/model.md` section 14).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Kinematics {
    /// The paper's: `u_b = -c1 u_c` on each patch (static balance of axial forces,
    /// Eq. 8), no host axial motion outside the patches.
    #[default]
    Paper,
    /// `u_b` its own field over the whole beam, with its stiffness and inertia;
    /// the core's shear `gamma = (u_c - u_b + d w') / h_v`, `d = h_v + (h_b + h_c) / 2`.
    Layerwise,
}

impl Kinematics {
    /// Both, the default first.
    pub const ALL: [Kinematics; 2] = [Kinematics::Paper, Kinematics::Layerwise];

    /// The kebab-case name (as in scenario files and `--kinematics`).
    pub fn name(&self) -> &'static str {
        match self {
            Kinematics::Paper => "paper",
            Kinematics::Layerwise => "layerwise",
        }
    }

    /// Whether this is the paper's (the default).
    pub fn is_paper(&self) -> bool {
        *self == Kinematics::Paper
    }
}

impl std::fmt::Display for Kinematics {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Kinematics {
    type Err = AcldError;

    fn from_str(s: &str) -> Result<Self> {
        Kinematics::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| invalid("beam.kinematics", s, "paper or layerwise"))
    }
}

/// The host's axial supports of a simply supported beam (layerwise kinematics).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum AxialEnds {
    /// Axially fixed at xi = 0 (pin), free at xi = 1 (roller).
    #[default]
    PinnedRoller,
    /// Axially fixed at both ends.
    PinnedPinned,
}

impl AxialEnds {
    /// The kebab-case name (as in scenario files).
    pub fn name(&self) -> &'static str {
        match self {
            AxialEnds::PinnedRoller => "pinned-roller",
            AxialEnds::PinnedPinned => "pinned-pinned",
        }
    }
}

/// The viscoelastic layer of a patch.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ViscoLayer {
    /// Thickness `h_v` (m).
    pub thickness: f64,
    /// Density `rho_v` (kg/m^3).
    pub density: f64,
    /// Temperature of this layer (C), overriding the scenario's `temperature_c`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub temperature_c: Option<f64>,
    /// Complex shear modulus model.
    pub modulus: ModulusModel,
}

/// The piezoelectric constraining layer of a patch.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PiezoLayer {
    /// Thickness `h_c` (m).
    pub thickness: f64,
    /// Young's modulus `E_c` (Pa).
    pub youngs_modulus: f64,
    /// Density `rho_c` (kg/m^3).
    pub density: f64,
    /// Strain constant `d31` (m/V); its sign sets the sign convention of V.
    pub d31: f64,
}

/// One ACLD patch.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Patch {
    /// Start `xi1` of the patch (0..1).
    pub start: f64,
    /// End `xi2` of the patch (0..1, > start).
    pub end: f64,
    /// Viscoelastic layer.
    pub viscoelastic: ViscoLayer,
    /// Piezoelectric constraining layer.
    pub piezo: PiezoLayer,
    /// Amplitude limit `|V| <= max_voltage` (V), if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_voltage: Option<f64>,
}

/// A point force (N) at `xi`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PointForce {
    /// Position `xi` (0..1).
    pub at: f64,
    /// Amplitude (N).
    pub force: f64,
    /// Phase (degrees), default 0.
    #[serde(default)]
    pub phase_deg: f64,
}

/// The external load: a uniform pressure and point forces (Eq. 7).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Excitation {
    /// Uniform pressure amplitude (Pa), in phase over the beam; the paper uses 1 Pa (94 dB).
    #[serde(default)]
    pub pressure: f64,
    /// Point forces.
    #[serde(default, rename = "point_force", skip_serializing_if = "Vec::is_empty")]
    pub point_forces: Vec<PointForce>,
}

impl Default for Excitation {
    fn default() -> Self {
        Excitation {
            pressure: 1.0,
            point_forces: Vec::new(),
        }
    }
}

/// Mode counts `N5` (flexural) and `N3` (longitudinal, per patch).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModeCounts {
    /// Flexural modes `N5` over the whole beam.
    pub flexural: usize,
    /// Longitudinal modes `N3` per patch (besides the rigid amplitude).
    pub longitudinal: usize,
}

impl Default for ModeCounts {
    fn default() -> Self {
        ModeCounts {
            flexural: 12,
            longitudinal: 12,
        }
    }
}

/// How the energies are discretized (`[discretization]`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// The paper's assumed modes, with the `[modes]` counts.
    Modes,
    /// Finite elements (`crate::fe`) with at most `1 / elements` of the beam each
    /// ([`DEFAULT_METHOD`]).
    #[default]
    Elements,
}

impl Method {
    /// The name in TOML and on the command line.
    pub fn name(&self) -> &'static str {
        match self {
            Method::Modes => "modes",
            Method::Elements => "elements",
        }
    }
}

/// The default discretization of every scenario that does not say (neither
/// `[discretization]` nor `[modes]`): finite elements of order [`DEFAULT_ORDER`] at
/// [`DEFAULT_ELEMENTS`], which meet 1e-4 relative (loss factors, voltages) and
/// 0.002 dB (kinetic energy, sound power) from 1 Hz to 10 kHz on the paper's beams,
/// where the modes 12/12 are up to 1.7e-2 off (README, "Discretization and its
/// error"; issue 15). Tests about the assumed modes pin `Method::Modes`.
pub const DEFAULT_METHOD: Method = Method::Elements;

/// The default element count (elements per beam length): at order 8, 10 elements
/// meet the target against a refined reference over 1 Hz to 10 kHz on the paper's
/// three beams (worst 3.2e-6 relative, 6.5e-5 dB; `cargo run --release -p
/// acld-bench --example fe_convergence`); 80 cubic elements meet it only to 1 kHz
/// and cost more. Below [`MIN_ELEMENTS_PER_WAVELENGTH`] a warning says so. Where no
/// count is given, a point below about 9 kHz takes fewer
/// ([`crate::resolution::elements_at`]); this is the count at the top and of the
/// frequency-independent commands (natural and damped modes, state spaces).
pub const DEFAULT_ELEMENTS: usize = 10;

/// Cubic elements per host bending wavelength below which the elements miss the
/// target (measured to 10 kHz: `default_convergence --resolved`; 80 elements miss it
/// at 36.8 per wavelength); the order-`p` counts are [`min_elements_per_wavelength`].
/// `acld::evaluate::basis_limit` warns above the frequency where it is reached.
pub const MIN_ELEMENTS_PER_WAVELENGTH: f64 = 40.0;

/// Elements per host bending wavelength below which elements of `order` miss the
/// target (1e-4, 0.002 dB), for orders 3 to 8. Measured as the lowest frequency
/// where any quantity misses it, against 24 elements of order 8 on the paper's
/// three beams (`cargo run --release -p acld-bench --example fe_convergence -- 24:8
/// 3:8 4:8 5:8 6:8 10:8`, and `10:5 16:5 24:5 32:5`): order 5 misses at 3.9 to 4.7
/// per wavelength (5 kept), order 8 at 1.2 to 1.4 on the paper's own layouts; layouts
/// like them miss from 1.7 per wavelength (two patches on the cantilever, layerwise, at
/// 10.5 kHz: `cargo run --release --example audit_defaults`), so 1.75 is kept (10
/// elements resolve about 10.2 kHz on the paper's beams); orders 4, 6 and 7 are interpolated
/// geometrically between the measured ones. Higher orders need far fewer w
/// unknowns per wavelength (40 cubic, about 9 at order 8), so the count is per order.
pub fn min_elements_per_wavelength(order: usize) -> f64 {
    match order {
        0..=3 => MIN_ELEMENTS_PER_WAVELENGTH,
        4 => 14.0,
        5 => 5.0,
        6 => 3.5,
        7 => 2.5,
        _ => 1.75,
    }
}

/// The default element order of `method = "elements"` (`[discretization] order`):
/// the degree of `w` (Hermite, C1); the axial fields are one degree lower.
pub const DEFAULT_ORDER: usize = 8;

/// The discretization of a scenario (`[discretization]`, optional).
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Discretization {
    /// `"modes"` or `"elements"`.
    #[serde(default = "default_method")]
    pub method: Method,
    /// Elements per beam length for `"elements"` (1 to [`crate::fe::MAX_ELEMENTS`]).
    #[serde(default = "default_elements")]
    pub elements: usize,
    /// Element order for `"elements"`: the polynomial degree of `w` (3 to
    /// [`crate::fe::MAX_ORDER`]; 3 is the Hermite cubic with quadratic axial fields).
    #[serde(default = "default_order")]
    pub order: usize,
    /// No element count was given (neither `[discretization] elements` nor
    /// `--elements`): at the default count and order, each frequency takes the
    /// count the resolution rule gives
    /// ([`crate::resolution::elements_at`]); see [`Discretization::follows_frequency`].
    #[serde(skip, default = "default_follow")]
    pub follow_frequency: bool,
}

fn default_follow() -> bool {
    true
}

fn default_order() -> usize {
    DEFAULT_ORDER
}

fn default_method() -> Method {
    DEFAULT_METHOD
}

fn default_elements() -> usize {
    DEFAULT_ELEMENTS
}

impl Default for Discretization {
    fn default() -> Self {
        Discretization {
            method: DEFAULT_METHOD,
            elements: DEFAULT_ELEMENTS,
            order: DEFAULT_ORDER,
            follow_frequency: true,
        }
    }
}

/// Equal where they compute the same: the flag counts only where it acts.
impl PartialEq for Discretization {
    fn eq(&self, o: &Self) -> bool {
        (
            self.method,
            self.elements,
            self.order,
            self.follows_frequency(),
        ) == (o.method, o.elements, o.order, o.follows_frequency())
    }
}

impl Eq for Discretization {}

impl Discretization {
    /// Whether the element count follows the frequency: elements at the default
    /// count and order with no count given. Any other count (or order) is kept
    /// exactly as given.
    pub fn follows_frequency(&self) -> bool {
        self.follow_frequency
            && self.method == Method::Elements
            && self.elements == DEFAULT_ELEMENTS
            && self.order == DEFAULT_ORDER
    }

    /// Whether this is the default (then left out of the TOML written).
    pub fn is_default(&self) -> bool {
        *self == Discretization::default()
    }
}

/// A default frequency sweep of a scenario (Hz).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepRange {
    /// First frequency (Hz).
    pub from_hz: f64,
    /// Last frequency (Hz).
    pub to_hz: f64,
    /// Step (Hz).
    pub step_hz: f64,
    /// Number of frequencies from `from_hz` to `to_hz`, both included, instead of the
    /// step (as `--points`); none by default.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub points: Option<usize>,
    /// Space the `points` logarithmically (as `--log`); false by default.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub log: bool,
}

/// The largest number of frequencies a sweep may hold (`sweep.points`, `--points`,
/// or what `--step` gives).
pub const MAX_POINTS: usize = 10_000_000;

impl Default for SweepRange {
    fn default() -> Self {
        SweepRange {
            from_hz: 1.0,
            to_hz: 1000.0,
            step_hz: 0.5,
            points: None,
            log: false,
        }
    }
}

/// A scenario as written in TOML: every input of the model, in SI units.
///
/// The method is read as: `[discretization] method` when given; else finite
/// elements when `[discretization] elements` is given; else the assumed modes when
/// `[modes]` is given (a file that sizes the modes keeps meaning them); else
/// [`DEFAULT_METHOD`]. It is written so that it reads back the same.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(from = "ScenarioToml", into = "ScenarioToml")]
pub struct Scenario {
    /// Short name.
    pub name: String,
    /// One line on what it is.
    pub description: String,
    /// Temperature of the viscoelastic layers (C) where a patch gives none; without
    /// one, each shifted modulus is at its reference temperature.
    pub temperature_c: Option<f64>,
    /// The host beam.
    pub beam: Beam,
    /// The ACLD patches (`[[patch]]`).
    pub patches: Vec<Patch>,
    /// The external load.
    pub excitation: Excitation,
    /// Mode counts.
    pub modes: ModeCounts,
    /// The surrounding air (sound power).
    pub air: Air,
    /// Default sweep.
    pub sweep: SweepRange,
    /// The discretization (assumed modes or finite elements).
    pub discretization: Discretization,
}

/// [`Scenario`] as its TOML text holds it: what was given and what was not.
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ScenarioToml {
    #[serde(default)]
    name: String,
    #[serde(default)]
    description: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    temperature_c: Option<f64>,
    beam: Beam,
    #[serde(default, rename = "patch")]
    patches: Vec<Patch>,
    #[serde(default)]
    excitation: Excitation,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    modes: Option<ModeCounts>,
    #[serde(default)]
    air: Air,
    #[serde(default)]
    sweep: SweepRange,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    discretization: Option<DiscretizationToml>,
}

/// `[discretization]` as given.
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct DiscretizationToml {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    method: Option<Method>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    elements: Option<usize>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    order: Option<usize>,
}

impl From<ScenarioToml> for Scenario {
    fn from(t: ScenarioToml) -> Scenario {
        let d = t.discretization.unwrap_or(DiscretizationToml {
            method: None,
            elements: None,
            order: None,
        });
        let method = d
            .method
            .unwrap_or(if d.elements.is_some() || d.order.is_some() {
                Method::Elements
            } else if t.modes.is_some() {
                Method::Modes
            } else {
                DEFAULT_METHOD
            });
        Scenario {
            name: t.name,
            description: t.description,
            temperature_c: t.temperature_c,
            beam: t.beam,
            patches: t.patches,
            excitation: t.excitation,
            modes: t.modes.unwrap_or_default(),
            air: t.air,
            sweep: t.sweep,
            discretization: Discretization {
                method,
                elements: d.elements.unwrap_or(DEFAULT_ELEMENTS),
                order: d.order.unwrap_or(DEFAULT_ORDER),
                follow_frequency: d.elements.is_none(),
            },
        }
    }
}

impl From<Scenario> for ScenarioToml {
    fn from(s: Scenario) -> ScenarioToml {
        let d = s.discretization;
        let modes =
            (d.method == Method::Modes || s.modes != ModeCounts::default()).then_some(s.modes);
        // With `[modes]` written, the method must be too (else it would read as modes).
        let discretization = (!d.is_default() || modes.is_some()).then_some(DiscretizationToml {
            method: Some(d.method),
            // A count that follows the frequency is written as none given.
            elements: (d.elements != DEFAULT_ELEMENTS
                || (d.method == Method::Elements && !d.follow_frequency))
                .then_some(d.elements),
            order: (d.order != DEFAULT_ORDER).then_some(d.order),
        });
        ScenarioToml {
            name: s.name,
            description: s.description,
            temperature_c: s.temperature_c,
            beam: s.beam,
            patches: s.patches,
            excitation: s.excitation,
            modes,
            air: s.air,
            sweep: s.sweep,
            discretization,
        }
    }
}

impl Scenario {
    /// Parses TOML; a syntax error is reported with its line and column.
    pub fn from_toml_str(text: &str) -> Result<Scenario> {
        toml::from_str(text).map_err(|e| AcldError::Parse(e.to_string()))
    }

    /// Reads a scenario file, then the CSV files its `table` moduli name (relative to
    /// the scenario file's directory).
    pub fn from_toml_file(path: &std::path::Path) -> Result<Scenario> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| AcldError::Parse(format!("cannot read {}: {e}", path.display())))?;
        let mut s = Scenario::from_toml_str(&text)?;
        s.load_files(path.parent().unwrap_or(std::path::Path::new("")))?;
        Ok(s)
    }

    /// Reads the CSV files of the `table` moduli, relative to `base_dir`.
    pub fn load_files(&mut self, base_dir: &std::path::Path) -> Result<()> {
        for (k, p) in self.patches.iter_mut().enumerate() {
            p.viscoelastic
                .modulus
                .load_files(base_dir, &format!("patch[{}].viscoelastic.modulus", k + 1))?;
        }
        Ok(())
    }

    /// One temperature (C) for every viscoelastic layer: the scenario's, with the
    /// patches' own cleared.
    pub fn with_temperature(mut self, temperature_c: f64) -> Scenario {
        self.temperature_c = Some(temperature_c);
        for p in &mut self.patches {
            p.viscoelastic.temperature_c = None;
        }
        self
    }

    /// The temperature (C) of patch `k`'s viscoelastic layer: its own, else the
    /// scenario's, else none (the reference temperature of a shifted modulus).
    pub fn patch_temperature_c(&self, k: usize) -> Option<f64> {
        self.patches[k]
            .viscoelastic
            .temperature_c
            .or(self.temperature_c)
    }

    /// Writes the scenario as TOML that [`Scenario::from_toml_str`] reads back.
    pub fn to_toml_string(&self) -> Result<String> {
        toml::to_string(self).map_err(|e| AcldError::Parse(e.to_string()))
    }

    /// Replaces the patches by copies of the first patch at the given extents (xi).
    pub fn with_patch_extents(mut self, extents: &[(f64, f64)]) -> Result<Scenario> {
        let first = self.patches.first().cloned().ok_or_else(|| {
            invalid(
                "patch",
                "none",
                "at least one [[patch]] to copy the layers from",
            )
        })?;
        self.patches = extents
            .iter()
            .map(|&(start, end)| Patch {
                start,
                end,
                ..first.clone()
            })
            .collect();
        Ok(self)
    }

    /// Sets one voltage limit on every patch (V).
    pub fn with_max_voltage(mut self, max_voltage: Option<f64>) -> Scenario {
        for p in &mut self.patches {
            p.max_voltage = max_voltage;
        }
        self
    }

    /// The bare host beam (no patch) with loss factor `eta_b`: the "no damping" baseline.
    pub fn bare(&self, loss_factor: f64) -> Scenario {
        let mut s = self.clone();
        s.patches.clear();
        s.beam.loss_factor = loss_factor;
        s
    }

    /// Checks every field; the first problem found is returned, naming the field.
    pub fn validate(&self) -> Result<()> {
        let b = &self.beam;
        positive_in("beam.length", b.length, BEAM_SIZE, "m")?;
        positive_in("beam.width", b.width, BEAM_SIZE, "m")?;
        positive_in("beam.thickness", b.thickness, THICKNESS, "m")?;
        positive_in("beam.youngs_modulus", b.youngs_modulus, MODULUS, "Pa")?;
        positive_in("beam.density", b.density, DENSITY, "kg/m^3")?;
        non_negative_at_most("beam.loss_factor", b.loss_factor, LOSS_FACTOR_MAX, "")?;
        let n = self.discretization.elements;
        if n == 0 || n > crate::fe::MAX_ELEMENTS {
            return Err(invalid(
                "discretization.elements",
                n,
                format!("an integer from 1 to {}", crate::fe::MAX_ELEMENTS),
            ));
        }
        let p = self.discretization.order;
        if !(3..=crate::fe::MAX_ORDER).contains(&p) {
            return Err(invalid(
                "discretization.order",
                p,
                format!("an integer from 3 to {}", crate::fe::MAX_ORDER),
            ));
        }
        if let (Some(e), false) = (b.axial_ends, b.boundary == Boundary::SimplySupported) {
            return Err(invalid(
                "beam.axial_ends",
                format!("{} with boundary = {}", e.name(), b.boundary),
                "only with boundary = simply-supported (a clamp fixes the host's axial displacement, a free end leaves it free)",
            ));
        }
        if self.patches.len() > MAX_PATCHES {
            return Err(invalid(
                "patch",
                self.patches.len(),
                format!("at most {MAX_PATCHES} patches"),
            ));
        }
        for (k, p) in self.patches.iter().enumerate() {
            // Patches are numbered from 1 for users, as in the CSV columns (V1, V2, ...).
            let f = |name: &str| format!("patch[{}].{name}", k + 1);
            in_unit(&f("start"), p.start)?;
            in_unit(&f("end"), p.end)?;
            if p.end - p.start < MIN_PATCH_LENGTH {
                return Err(invalid(
                    f("end"),
                    p.end,
                    format!(
                        "> patch[{}].start = {} (by at least {MIN_PATCH_LENGTH:e} in xi)",
                        k + 1,
                        p.start
                    ),
                ));
            }
            positive_in(
                &f("viscoelastic.thickness"),
                p.viscoelastic.thickness,
                THICKNESS,
                "m",
            )?;
            positive_in(
                &f("viscoelastic.density"),
                p.viscoelastic.density,
                DENSITY,
                "kg/m^3",
            )?;
            p.viscoelastic
                .modulus
                .validate(&f("viscoelastic.modulus"))?;
            let t_field = match p.viscoelastic.temperature_c {
                Some(_) => f("viscoelastic.temperature_c"),
                None => "temperature_c".to_string(),
            };
            p.viscoelastic
                .modulus
                .shift_factor(self.patch_temperature_c(k), &t_field)?;
            positive_in(&f("piezo.thickness"), p.piezo.thickness, THICKNESS, "m")?;
            positive_in(
                &f("piezo.youngs_modulus"),
                p.piezo.youngs_modulus,
                MODULUS,
                "Pa",
            )?;
            positive_in(&f("piezo.density"), p.piezo.density, DENSITY, "kg/m^3")?;
            if !(p.piezo.d31.is_finite() && p.piezo.d31 != 0.0 && p.piezo.d31.abs() <= MAX_D31) {
                return Err(invalid(
                    f("piezo.d31"),
                    p.piezo.d31,
                    format!("a finite non-zero number, |d31| <= {MAX_D31:e} (m/V)"),
                ));
            }
            if let Some(v) = p.max_voltage {
                // 0 is allowed: the patch is held at V = 0 (passive), as acld-multi does.
                if !(v.is_finite() && (0.0..=MAX_VOLTAGE).contains(&v)) {
                    return Err(invalid(
                        f("max_voltage"),
                        v,
                        format!("a finite voltage >= 0 V, at most {MAX_VOLTAGE:e} V (0 holds the patch at V = 0)"),
                    ));
                }
            }
        }
        let mut order: Vec<usize> = (0..self.patches.len()).collect();
        order.sort_by(|&i, &j| self.patches[i].start.total_cmp(&self.patches[j].start));
        for w in order.windows(2) {
            let (i, j) = (w[0], w[1]);
            if self.patches[j].start < self.patches[i].end {
                return Err(invalid(
                    format!("patch[{}].start", j + 1),
                    self.patches[j].start,
                    format!(
                        "patches must not overlap: >= patch[{}].end = {}",
                        i + 1,
                        self.patches[i].end
                    ),
                ));
            }
        }
        let e = &self.excitation;
        bounded("excitation.pressure", e.pressure, MAX_LOAD, "Pa")?;
        if e.point_forces.len() > MAX_POINT_FORCES {
            return Err(invalid(
                "excitation.point_force",
                format!("{} forces", e.point_forces.len()),
                format!("at most {MAX_POINT_FORCES} point forces"),
            ));
        }
        for (q, pf) in e.point_forces.iter().enumerate() {
            in_unit(&format!("excitation.point_force[{q}].at"), pf.at)?;
            bounded(
                &format!("excitation.point_force[{q}].force"),
                pf.force,
                MAX_LOAD,
                "N",
            )?;
            finite(
                &format!("excitation.point_force[{q}].phase_deg"),
                pf.phase_deg,
            )?;
        }
        if e.pressure == 0.0 && e.point_forces.iter().all(|pf| pf.force == 0.0) {
            // Without a load the passive response is zero and its loss factor 0/0.
            return Err(invalid(
                "excitation",
                format!("pressure = {}, no non-zero point force", e.pressure),
                "a non-zero pressure or at least one non-zero point force (the passive loss factor needs a response)",
            ));
        }
        let m = &self.modes;
        for (name, n) in [
            ("modes.flexural", m.flexural),
            ("modes.longitudinal", m.longitudinal),
        ] {
            if n == 0 || n > MAX_MODES {
                return Err(invalid(
                    name,
                    n,
                    format!("an integer from 1 to {MAX_MODES}"),
                ));
            }
        }
        positive_in("air.density", self.air.density, DENSITY, "kg/m^3")?;
        positive_in("air.sound_speed", self.air.sound_speed, SOUND_SPEED, "m/s")?;
        let s = &self.sweep;
        positive_in("sweep.from_hz", s.from_hz, FREQUENCY, "Hz")?;
        positive_in("sweep.to_hz", s.to_hz, FREQUENCY, "Hz")?;
        positive_in("sweep.step_hz", s.step_hz, FREQUENCY, "Hz")?;
        if s.to_hz < s.from_hz {
            return Err(invalid(
                "sweep.to_hz",
                s.to_hz,
                format!(">= sweep.from_hz = {}", s.from_hz),
            ));
        }
        if let Some(n) = s.points {
            if n == 0 || n > MAX_POINTS {
                return Err(invalid(
                    "sweep.points",
                    n,
                    format!("an integer from 1 to {MAX_POINTS}"),
                ));
            }
        } else if s.log {
            return Err(invalid(
                "sweep.log",
                "true",
                "false without sweep.points (logarithmic spacing needs a point count)",
            ));
        }
        Ok(())
    }
}

/// A validated [`Scenario`]: the only input [`crate::assembly::Model::new`] takes.
#[derive(Clone, Debug, PartialEq)]
pub struct Layout {
    scenario: Scenario,
}

impl Layout {
    /// Validates a scenario.
    pub fn new(scenario: Scenario) -> Result<Layout> {
        scenario.validate()?;
        Ok(Layout { scenario })
    }

    /// The validated inputs.
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// The beam.
    pub fn beam(&self) -> &Beam {
        &self.scenario.beam
    }

    /// The patches.
    pub fn patches(&self) -> &[Patch] {
        &self.scenario.patches
    }

    /// Per-patch voltage limits, if any patch has one (patches without a limit get +inf).
    pub fn max_voltages(&self) -> Option<Vec<f64>> {
        let p = self.patches();
        if p.iter().any(|p| p.max_voltage.is_some()) {
            Some(
                p.iter()
                    .map(|p| p.max_voltage.unwrap_or(f64::INFINITY))
                    .collect(),
            )
        } else {
            None
        }
    }
}

impl Patch {
    /// A patch from `start` to `end` (xi) with the paper's layers (Table 1): 0.25 mm
    /// of 3M ISD 112 under 0.762 mm of PZT PKI 502.
    pub fn paper(start: f64, end: f64) -> Patch {
        Patch {
            start,
            end,
            viscoelastic: ViscoLayer {
                temperature_c: None,
                thickness: 0.25e-3,
                density: 1250.0,
                modulus: ModulusModel::PaperEq24(PaperEq24::ISD112),
            },
            piezo: PiezoLayer {
                thickness: 0.762e-3,
                youngs_modulus: 7.4e10,
                density: 7600.0,
                d31: -175e-12,
            },
            max_voltage: None,
        }
    }
}

impl Beam {
    /// The paper's aluminium beam (Table 1) with the given boundary conditions.
    pub fn paper(boundary: Boundary) -> Beam {
        Beam {
            boundary,
            length: 0.261,
            width: 0.0127,
            thickness: 2.286e-3,
            youngs_modulus: 7.1e10,
            density: 2700.0,
            loss_factor: 0.0,
            kinematics: Kinematics::Paper,
            axial_ends: None,
        }
    }

    /// Whether the host's axial displacement is fixed at xi = 0 and at xi = 1 under
    /// the layerwise kinematics: fixed at a clamp, free at a free end; a simply
    /// supported beam is pinned at xi = 0 and on a roller at xi = 1 unless
    /// `axial_ends = "pinned-pinned"`.
    pub fn axial_fixed_ends(&self) -> (bool, bool) {
        match self.boundary {
            Boundary::Clamped => (true, true),
            Boundary::Cantilever => (true, false),
            Boundary::SimplySupported => (
                true,
                self.axial_ends.unwrap_or_default() == AxialEnds::PinnedPinned,
            ),
        }
    }
}

fn in_unit(field: &str, v: f64) -> Result<()> {
    if v.is_finite() && (0.0..=1.0).contains(&v) {
        Ok(())
    } else {
        Err(invalid(
            field,
            v,
            "0 <= xi <= 1 (a fraction of the beam length)",
        ))
    }
}

/// 0, or a finite load with `MIN_LOAD <= |v| <= max` (a smaller one underflows the energies).
fn bounded(field: &str, v: f64, max: f64, unit: &str) -> Result<()> {
    if v == 0.0 || (v.is_finite() && (MIN_LOAD..=max).contains(&v.abs())) {
        Ok(())
    } else {
        Err(invalid(
            field,
            v,
            format!("0 or a finite number with {MIN_LOAD:e} <= |value| <= {max:e} {unit}"),
        ))
    }
}

fn finite(field: &str, v: f64) -> Result<()> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(invalid(field, v, "a finite number"))
    }
}

/// Plausible ranges of the physical inputs. They are wide (many orders of magnitude
/// around any real beam) and exist so that no input can overflow or underflow the
/// model's arithmetic into NaN or infinity.
pub mod limits {
    /// Thicknesses (m).
    pub const THICKNESS: (f64, f64) = (1e-9, 1.0);
    /// The beam's length and width (m): at most 10 m, which keeps the sound-power
    /// quadrature (its order grows with `k a`) small.
    pub const BEAM_SIZE: (f64, f64) = (1e-3, 10.0);
    /// Young's and shear moduli (Pa).
    pub const MODULUS: (f64, f64) = (1.0, 1e13);
    /// Densities (kg/m^3), of solids and of the air.
    pub const DENSITY: (f64, f64) = (1e-6, 1e6);
    /// Loss factors (-): at most this.
    pub const LOSS_FACTOR_MAX: f64 = 100.0;
    /// Eq. 24's dimensionless `alpha` and `zeta`: at most this.
    pub const EQ24_DIMENSIONLESS_MAX: f64 = 1e6;
    /// GHM mini-oscillators per modulus: at most this.
    pub const GHM_TERMS_MAX: usize = 32;
    /// Eq. 24's `omega_hat` (rad/s).
    pub const OMEGA_HAT: (f64, f64) = (1e-6, 1e12);
}

/// `lo <= v <= hi` and finite; the message says `> 0` and the range with its unit.
pub(crate) fn positive_in(field: &str, v: f64, (lo, hi): (f64, f64), unit: &str) -> Result<()> {
    if v.is_finite() && v >= lo && v <= hi {
        Ok(())
    } else {
        Err(invalid(
            field,
            v,
            format!("a finite number > 0, from {lo:e} to {hi:e} {unit}"),
        ))
    }
}

/// `0 <= v <= hi` and finite.
pub(crate) fn non_negative_at_most(field: &str, v: f64, hi: f64, unit: &str) -> Result<()> {
    if v.is_finite() && (0.0..=hi).contains(&v) {
        Ok(())
    } else {
        Err(invalid(
            field,
            v,
            format!("a finite number >= 0, at most {hi:e}{unit}"),
        ))
    }
}
