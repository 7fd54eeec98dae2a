//! Scaffolding of the discretization tests (acld-core's tests of the finite
//! elements, the orders, the kinematics and the damped modes, and its convergence
//! examples): the paper's beams and frequencies, scenarios with a given method,
//! order and mode count, the one-patch measures (loss factors, the voltage at the
//! maximum, kinetic energy, sound power) by either discretization, their errors,
//! and the closed-form references (the sandwich beam's layers, a fixed point in
//! the frequency).

use acld_core::fe::{FeWorkspace, FiniteElements};
use acld_core::layout::{Method, ModeCounts, PointForce};
use acld_core::viscoelastic::ShearModulus;
use acld_core::{c64, scenarios, ControlProblem, Layout, Model, Scenario};
use std::f64::consts::PI;

/// The paper's three beams (embedded scenarios).
pub const PAPER: [&str; 3] = ["paper-ss", "paper-clamped", "paper-cantilever"];

/// The frequencies (Hz) the element tests check the paper's beams at.
pub const FREQS: [f64; 4] = [60.0, 250.0, 640.0, 2000.0];

/// `|a - b| / |b|` (`b` kept off 0).
pub fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(f64::MIN_POSITIVE)
}

/// `|10 log10(a / b)|`: the difference of two energies in dB.
pub fn db(a: f64, b: f64) -> f64 {
    10.0 * (a / b).log10().abs()
}

/// The embedded scenario `name`.
pub fn scenario(name: &str) -> Scenario {
    scenarios::builtin(name).unwrap()
}

/// `s` as the tests written before issue 15 had it: the assumed modes, and cubic
/// elements where `FiniteElements` is built on it (the defaults before issue 15).
pub fn pre15(mut s: Scenario) -> Scenario {
    s.discretization.method = Method::Modes;
    s.discretization.order = 3;
    s
}

/// `s` with elements of this order.
pub fn with_order(mut s: Scenario, order: usize) -> Scenario {
    s.discretization.order = order;
    s
}

/// `s` on the assumed modes, `flexural` and `longitudinal` of them (the method
/// set too: since issue 15 a scenario without `[modes]` is on the elements, and
/// `Model::new` follows the method).
pub fn with_modes(mut s: Scenario, flexural: usize, longitudinal: usize) -> Scenario {
    s.discretization.method = Method::Modes;
    s.modes = ModeCounts {
        flexural,
        longitudinal,
    };
    s
}

/// The finite elements of `s` at `count` elements.
pub fn elements(s: Scenario, count: usize) -> FiniteElements {
    FiniteElements::new(&Layout::new(s).unwrap(), count).unwrap()
}

/// The assumed-modes model of `s`.
pub fn modes(s: Scenario) -> Model {
    Model::new(&Layout::new(s).unwrap()).unwrap()
}

/// `s` as the energy-balance tests load it: host loss factor 0.02, and a point
/// force of 0.01 N at 30 degrees at xi = 0.83 beside the pressure.
pub fn balance_loads(mut s: Scenario) -> Scenario {
    s.beam.loss_factor = 0.02;
    s.excitation.point_forces.push(PointForce {
        at: 0.83,
        force: 0.01,
        phase_deg: 30.0,
    });
    s
}

/// The `i`-th voltage of the energy-balance tests: `(0.5 + i) exp(0.7 i j)`.
pub fn balance_voltage(i: usize) -> [c64; 1] {
    [c64::from_polar(0.5 + i as f64, 0.7 * i as f64)]
}

/// The power the load and the patches put into the finite elements `m` at `f` Hz
/// under the voltages `v`, and the power the cores and the host dissipate (W).
pub fn power_balance(m: &FiniteElements, ws: &mut FeWorkspace, f: f64, v: &[c64]) -> (f64, f64) {
    let w = 2.0 * PI * f;
    m.respond(w, ws).unwrap();
    let q = m.amplitudes(ws, v);
    (m.input_power(w, v, &q), m.dissipated_power(w, ws, &q))
}

/// The largest critical loss factor of a one-patch pencil and its voltage: the
/// 2 x 2 generalized eigenproblem `A z = l B z` in closed form (`docs/model.md`
/// section 5), independent of the backends' pencil code.
pub fn max_loss(p: &ControlProblem) -> (f64, c64) {
    let (a, b) = (&p.dissipation, &p.reference);
    // det(A - l B) = 0: c2 l^2 + c1 l + c0.
    let (a00, a11, a01) = (a[(0, 0)].re, a[(1, 1)].re, a[(0, 1)]);
    let (b00, b11, b01) = (b[(0, 0)].re, b[(1, 1)].re, b[(0, 1)]);
    let c2 = b00 * b11 - b01.norm_sqr();
    let c1 = -(a00 * b11 + a11 * b00) + 2.0 * (a01.conj() * b01).re;
    let c0 = a00 * a11 - a01.norm_sqr();
    let l = (-c1 + (c1 * c1 - 4.0 * c2 * c0).max(0.0).sqrt()) / (2.0 * c2);
    (l / (2.0 * PI), -(a01 - b01 * l) / (a00 - b00 * l))
}

/// A one-patch model's answers at one frequency: passive loss factor, max loss
/// factor, its voltage, passive host KE (J), and (when asked for) the passive
/// sound power (W).
#[derive(Debug, Clone, Copy)]
pub struct Measures {
    /// Loss factor at `V = 0`.
    pub passive: f64,
    /// The largest critical loss factor.
    pub max: f64,
    /// The voltage there.
    pub v_max: c64,
    /// Host kinetic energy at `V = 0` (J).
    pub ke: f64,
    /// Radiated sound power at `V = 0` (W), when computed.
    pub power: Option<f64>,
}

/// Whether [`Measures`] includes the sound power (a far-field integral: skipped
/// where a test does not compare it).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Power {
    /// Compute it.
    With,
    /// Leave it out.
    Without,
}

const ZERO: [c64; 1] = [c64::new(0.0, 0.0)];

impl Measures {
    /// By the finite elements `m` at `f` Hz.
    pub fn elements(m: &FiniteElements, f: f64, power: Power) -> Measures {
        let w = 2.0 * PI * f;
        let mut ws = m.workspace();
        m.respond(w, &mut ws).unwrap();
        let p = m.pencil(w, &mut ws);
        let (max, v_max) = max_loss(&p);
        let q = m.amplitudes(&ws, &ZERO);
        Measures {
            passive: p.loss_factor(&ZERO),
            max,
            v_max,
            ke: m.kinetic_energy(w, &q),
            power: (power == Power::With).then(|| m.sound_power(w, &q)),
        }
    }

    /// By the assumed modes `m` at `f` Hz.
    pub fn modes(m: &Model, f: f64, power: Power) -> Measures {
        let w = 2.0 * PI * f;
        let p = m.control_problem(w).unwrap();
        let (max, v_max) = max_loss(&p);
        let q = m.response(w).unwrap().amplitudes(&ZERO);
        Measures {
            passive: p.loss_factor(&ZERO),
            max,
            v_max,
            ke: m.kinetic_energy(w, &q),
            power: (power == Power::With)
                .then(|| m.radiator().sound_power_at(w, &q[..m.n_flexural()])),
        }
    }

    /// Relative errors (passive and max loss factors, the complex voltage) and the
    /// dB error of the KE, against `r`.
    pub fn errors(&self, r: &Measures) -> [f64; 4] {
        [
            rel(self.passive, r.passive),
            rel(self.max, r.max),
            (self.v_max - r.v_max).norm() / r.v_max.norm(),
            db(self.ke, r.ke),
        ]
    }

    /// [`Measures::errors`] and the dB error of the sound power (both computed
    /// [`Power::With`]).
    pub fn errors_with_power(&self, r: &Measures) -> [f64; 5] {
        let [a, b, c, d] = self.errors(r);
        let power = |m: &Measures| m.power.expect("measured with the sound power");
        [a, b, c, d, db(power(self), power(r))]
    }

    /// Relative errors of the passive and max loss factors, the complex voltage
    /// and the KE (not in dB), against `r`.
    pub fn relative_errors(&self, r: &Measures) -> [f64; 4] {
        [
            rel(self.passive, r.passive),
            rel(self.max, r.max),
            (self.v_max - r.v_max).norm() / r.v_max.norm(),
            rel(self.ke, r.ke),
        ]
    }
}

/// `omega = sqrt(Re lambda(G(omega)))` by plain iteration (from 10 Hz, to 1e-14),
/// for a closed form `lambda(G)` of a modulus that depends on frequency.
pub fn fixed_point(g: &dyn ShearModulus, f: impl Fn(c64) -> c64) -> c64 {
    let mut w = 2.0 * PI * 10.0;
    for _ in 0..500 {
        let lam = f(g.modulus(w));
        let next = lam.re.sqrt();
        if (next - w).abs() < 1e-14 * next {
            return lam;
        }
        w = next;
    }
    panic!("closed-form fixed point did not converge");
}

/// The layers of a scenario's first patch and its beam, as plain numbers for the
/// closed forms of the sandwich beam.
#[derive(Debug, Clone, Copy)]
pub struct Sandwich {
    /// Beam length (m).
    pub a: f64,
    /// Host thickness (m).
    pub h_b: f64,
    /// Host Young's modulus (Pa).
    pub e_b: f64,
    /// Host density (kg/m^3).
    pub rho_b: f64,
    /// Host loss factor.
    pub eta_b: f64,
    /// Viscoelastic layer thickness (m).
    pub h_v: f64,
    /// Viscoelastic layer density (kg/m^3).
    pub rho_v: f64,
    /// Piezo thickness (m).
    pub h_c: f64,
    /// Piezo Young's modulus (Pa).
    pub e_c: f64,
    /// Piezo density (kg/m^3).
    pub rho_c: f64,
}

impl Sandwich {
    /// The layers of `s` (its first patch).
    pub fn of(s: &Scenario) -> Sandwich {
        let (b, p) = (&s.beam, &s.patches[0]);
        Sandwich {
            a: b.length,
            h_b: b.thickness,
            e_b: b.youngs_modulus,
            rho_b: b.density,
            eta_b: b.loss_factor,
            h_v: p.viscoelastic.thickness,
            rho_v: p.viscoelastic.density,
            h_c: p.piezo.thickness,
            e_c: p.piezo.youngs_modulus,
            rho_c: p.piezo.density,
        }
    }
}
