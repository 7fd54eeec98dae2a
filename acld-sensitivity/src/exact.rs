//! Exact derivatives on the assumed modes, against which the shipped differences
//! ([`crate::sensitivities`]) are checked.
//!
//! The model's arithmetic is already complex (`G = G' + j G''`, `j eta_b`, the
//! response `q`, Hermitian energy forms), so the plain complex step in the inputs
//! does not apply. It applies one level down: every frequency-independent matrix of
//! Eqs. 12-14 (`M`, `K_e`, `K_G^k`, `K_b`, `g_k`, and the real and imaginary parts of
//! `f_ext`) and the storage and loss moduli `G'`, `G''` (Eq. 24b-d, and the other
//! models written as real formulas) are real-analytic real functions of the real
//! inputs. Each is evaluated at one input `p + i h` (`h` = [`STEP`] = 1e-20, relative
//! inputs at `p (1 + i h)`), here by a generic-coefficient copy of the assembly
//! ([`assemble`]; mode shapes at a complex position to first order, from their
//! derivatives, which is exact at this `h`), and its derivative is `Im / h` with no
//! subtraction. The derivatives are then carried through the model by the chain
//! rule, exactly: the response `T = Z^-1 [g_1 .. g_n f_ext]` by
//! `T' = Z^-1 ([g' f'] - Z' T)` on the same factorization, the pencil
//! `A = T^H D T`, `B = T^H (K_b/2) T` (Eq. 19) by the product rule, the passive loss
//! factor (Eq. 20) by the quotient rule, the maximum loss factor by the envelope
//! theorem (`eta_max' = z^H (A' - lambda B') z / (2 pi z^H B z)` at the maximizer
//! `z = [V*, 1]`), `V*'` from the derivative of the eigenproblem with `z_n' = 0`, the
//! kinetic energy by the product rule, the sound power (a Hermitian form of `q`) by
//! the exact central difference of a quadratic along `q'`, and the natural
//! frequencies' fixed point `omega^2 = lambda(K_e + sum G'(omega) K_G, M)` by
//! `omega' = lambda_p / (2 omega - lambda_omega)` with the eigenvalue derivatives
//! `phi^T (K' - lambda M') phi` (`phi` M-normalized) and `dG'/domega` by its own
//! complex step. This is the bicomplex step carried in its `a + b j` form (the
//! `j`-part is `h` times the derivative); its idempotent form, solving the model at
//! `p -+ i h`, would lose the derivative to round-off (`q(p + i h) = q + i h q'`
//! with `q` complex: at `h = 1e-20` the `i h q'` is below `q`'s last bit), so it is
//! not used.
//!
//! Reached: the paper kinematics with the assumed modes, every input of
//! [`crate::inputs`] (the patch ends and point-force positions through the shapes'
//! derivatives), every quantity, except the sound power against `beam.length` and
//! `beam.width` (the radiator's geometry, `acld_core::acoustics`, is built for real
//! dimensions only) and anything of a tabulated or user-defined modulus (no real
//! formula to step). Not reached: the layerwise kinematics and the finite elements
//! (this copy of the assembly is of the paper's assumed modes only).

use crate::{At, Field, Input, InputKind, Quantity};
use acld_core::layout::Kinematics;
use acld_core::modes::ModeShapes;
use acld_core::quadrature::composite;
use acld_core::viscoelastic::ModulusModel;
use acld_core::{c64, AcldError, Layout, Model, Scenario, SolveOptions, SolverWorkspace};
use acld_core::{ControlProblem, VoltageSolver};
use acld_direct::EigenMaximizer;
use faer::linalg::solvers::Solve;
use faer::Mat;
use std::f64::consts::{FRAC_PI_2, PI};

/// The complex step `h`: far below round-off of every derivative, and no subtraction.
pub const STEP: f64 = 1e-20;

/// Gauss-Legendre points per panel, as in the model's assembly.
const PANEL_ORDER: usize = 10;

/// Why a derivative is not computed.
#[derive(Clone, Debug, PartialEq)]
pub enum Unreached {
    /// The scenario is outside this copy of the model.
    Scenario(String),
}

#[derive(Clone, Debug)]
enum Modulus {
    Eq24([c64; 4]),
    Constant([c64; 2]),
    Fractional([c64; 4]),
    Ghm(c64, Vec<[c64; 3]>),
    Other,
}

#[derive(Clone, Debug)]
struct PatchParams {
    start: c64,
    end: c64,
    hv: c64,
    rhov: c64,
    hc: c64,
    ec: c64,
    rhoc: c64,
    d31: c64,
    modulus: Modulus,
}

/// Every scalar input of a scenario as a (step-)complex number.
#[derive(Clone, Debug)]
struct Params {
    a: c64,
    b: c64,
    hb: c64,
    eb: c64,
    rhob: c64,
    etab: c64,
    pressure: c64,
    patches: Vec<PatchParams>,
    /// Amplitude, position, phase (rad).
    forces: Vec<(c64, c64, f64)>,
}

fn params(s: &Scenario, pert: Option<(Field, c64)>) -> Params {
    let z = |f: Field, v: f64| match pert {
        Some((g, d)) if g == f => c64::new(v, 0.0) + d,
        _ => c64::new(v, 0.0),
    };
    let b = &s.beam;
    Params {
        a: z(Field::BeamLength, b.length),
        b: z(Field::BeamWidth, b.width),
        hb: z(Field::BeamThickness, b.thickness),
        eb: z(Field::BeamModulus, b.youngs_modulus),
        rhob: z(Field::BeamDensity, b.density),
        etab: z(Field::BeamLossFactor, b.loss_factor),
        pressure: z(Field::Pressure, s.excitation.pressure),
        patches: s
            .patches
            .iter()
            .enumerate()
            .map(|(k, p)| PatchParams {
                start: z(Field::Start(k), p.start),
                end: z(Field::End(k), p.end),
                hv: z(Field::ViscoThickness(k), p.viscoelastic.thickness),
                rhov: z(Field::ViscoDensity(k), p.viscoelastic.density),
                hc: z(Field::PiezoThickness(k), p.piezo.thickness),
                ec: z(Field::PiezoModulus(k), p.piezo.youngs_modulus),
                rhoc: z(Field::PiezoDensity(k), p.piezo.density),
                d31: z(Field::D31(k), p.piezo.d31),
                modulus: match p.viscoelastic.modulus.base() {
                    ModulusModel::PaperEq24(m) => Modulus::Eq24([
                        z(Field::Kappa(k), m.kappa),
                        z(Field::Alpha(k), m.alpha),
                        z(Field::Zeta(k), m.zeta),
                        z(Field::OmegaHat(k), m.omega_hat),
                    ]),
                    ModulusModel::Constant(m) => Modulus::Constant([
                        z(Field::Storage(k), m.storage),
                        z(Field::ConstantLossFactor(k), m.loss_factor),
                    ]),
                    ModulusModel::Fractional(m) => Modulus::Fractional([
                        z(Field::FracG0(k), m.g0),
                        z(Field::FracGInf(k), m.g_inf),
                        z(Field::FracAlpha(k), m.alpha),
                        z(Field::FracTau(k), m.tau),
                    ]),
                    ModulusModel::Ghm(m) => Modulus::Ghm(
                        z(Field::GhmG0(k), m.g0),
                        m.terms
                            .iter()
                            .enumerate()
                            .map(|(i, t)| {
                                [
                                    z(Field::GhmAlpha(k, i), t.alpha),
                                    z(Field::GhmZeta(k, i), t.zeta),
                                    z(Field::GhmOmegaHat(k, i), t.omega_hat),
                                ]
                            })
                            .collect(),
                    ),
                    _ => Modulus::Other,
                },
            })
            .collect(),
        forces: s
            .excitation
            .point_forces
            .iter()
            .enumerate()
            .map(|(i, f)| {
                (
                    z(Field::ForceAmplitude(i), f.force),
                    z(Field::ForceAt(i), f.at),
                    f.phase_deg.to_radians(),
                )
            })
            .collect(),
    }
}

/// `(G', G'')` as real formulas in the parameters and `w` (rad/s), holomorphic in
/// each: Eq. 24b-d, `storage (1, loss_factor)`, the fractional derivative model and
/// the GHM terms with `s = j w` split by hand.
fn storage_loss(m: &Modulus, w: c64) -> Option<(c64, c64)> {
    let one = c64::new(1.0, 0.0);
    match m {
        Modulus::Eq24([kappa, a, z, wh]) => {
            let (w2, wh2) = (w * w, wh * wh);
            let g1 = kappa
                * (one
                    + a * (w2 * w2 + (4.0 * z * z - 1.0) * wh2 * w2)
                        / (w2 * w2 + 2.0 * (2.0 * z * z - 1.0) * wh2 * w2 + wh2 * wh2));
            let eta = a * 2.0 * z * wh2 * wh * w
                / ((one + a) * w2 * w2 + (4.0 * (one + a) * z * z - 1.0) * wh2 * w2 + wh2 * wh2);
            Some((g1, g1 * eta))
        }
        Modulus::Constant([st, l]) => Some((*st, st * l)),
        Modulus::Fractional([g0, gi, al, tau]) => {
            let x = (w * tau).powc(*al);
            let th = al * FRAC_PI_2;
            let (s, c) = (th.sin(), th.cos());
            let d = one + 2.0 * x * c + x * x;
            Some((
                (g0 + (g0 + gi) * x * c + gi * x * x) / d,
                (gi - g0) * x * s / d,
            ))
        }
        Modulus::Ghm(g0, terms) => {
            let (mut re, mut im) = (c64::new(0.0, 0.0), c64::new(0.0, 0.0));
            for [al, z, wh] in terms {
                // n / (n + W^2), n = -w^2 + j B: Re = (B^2 - w^2 A) / |.|^2, Im = B W^2 / |.|^2.
                let aa = wh * wh - w * w;
                let bb = 2.0 * z * wh * w;
                let d = aa * aa + bb * bb;
                re += al * (bb * bb - w * w * aa) / d;
                im += al * bb * wh * wh / d;
            }
            Some((g0 * (one + re), g0 * im))
        }
        Modulus::Other => None,
    }
}

/// A square matrix of step-complex entries, row-major.
#[derive(Clone, Debug)]
struct Sq {
    n: usize,
    v: Vec<c64>,
}

impl Sq {
    fn zeros(n: usize) -> Sq {
        Sq {
            n,
            v: vec![c64::new(0.0, 0.0); n * n],
        }
    }
    fn at(&mut self, i: usize, j: usize) -> &mut c64 {
        &mut self.v[i * self.n + j]
    }
    /// The value (real part).
    fn val(&self, i: usize, j: usize) -> f64 {
        self.v[i * self.n + j].re
    }
    /// The derivative (`Im / h`).
    fn der(&self, i: usize, j: usize) -> f64 {
        self.v[i * self.n + j].im / STEP
    }
}

/// The assumed modes' matrices of Eqs. 12-14 at step-complex inputs.
#[derive(Clone, Debug)]
struct Matrices {
    n5: usize,
    mass: Sq,
    stiffness: Sq,
    bending: Sq,
    host_mass: Sq,
    shear: Vec<Sq>,
    control: Vec<Vec<c64>>,
    load_re: Vec<c64>,
    load_im: Vec<c64>,
}

fn panels(len_xi: f64, k_max: f64) -> usize {
    (len_xi * k_max / 2.0).ceil() as usize + 1
}

/// `[X, X', X'']` at a step-complex `xi`: first order in `Im xi` from `X'''`, exact
/// when `Im xi` is of the order of [`STEP`].
fn shapes_at(modes: &ModeShapes, xi: c64, out: &mut [[c64; 3]]) {
    let e = c64::new(0.0, xi.im);
    for (m, o) in out.iter_mut().enumerate() {
        let [x, d1, d2, d3] = modes.eval_all(m, xi.re);
        *o = [x + e * d1, d1 + e * d2, d2 + e * d3];
    }
}

/// A copy of the assembly of `acld_core::assembly` (paper kinematics) with
/// step-complex coefficients; the same matrices at real inputs (the test
/// `assembly_copy_is_the_model` compares them).
fn assemble(s: &Scenario, p: &Params) -> Matrices {
    let (n5, n3) = (s.modes.flexural, s.modes.longitudinal);
    let np = p.patches.len();
    let n = n5 + np * (n3 + 1);
    let modes = ModeShapes::new(s.beam.boundary, n5);
    let (a, b) = (p.a, p.b);
    let a_b = p.eb * p.hb;
    let d_b = p.eb * p.hb.powi(3) / 12.0;
    let beta_max = modes.beta(n5 - 1);
    let zero = c64::new(0.0, 0.0);
    let mut mass = Sq::zeros(n);
    let mut bending = Sq::zeros(n);
    let mut load_re = vec![zero; n];
    let mut load_im = vec![zero; n];
    let mut shape = vec![[zero; 3]; n5];
    let (xs, ws) = composite(0.0, 1.0, panels(1.0, beta_max), PANEL_ORDER);
    for (&xi, &w) in xs.iter().zip(&ws) {
        shapes_at(&modes, c64::new(xi, 0.0), &mut shape);
        for m in 0..n5 {
            load_re[m] += w * b * a * p.pressure * shape[m][0];
            for k in 0..n5 {
                *bending.at(m, k) += w * b * d_b / a.powi(3) * shape[m][2] * shape[k][2];
                *mass.at(m, k) += w * b * p.rhob * p.hb * a * shape[m][0] * shape[k][0];
            }
        }
    }
    for &(force, at, phase) in &p.forces {
        shapes_at(&modes, at, &mut shape);
        for m in 0..n5 {
            load_re[m] += force * phase.cos() * shape[m][0];
            load_im[m] += force * phase.sin() * shape[m][0];
        }
    }
    let mut host_mass = Sq::zeros(n5);
    for i in 0..n5 {
        for j in 0..n5 {
            *host_mass.at(i, j) = mass.v[i * n + j];
        }
    }
    let mut stiffness = bending.clone();
    let mut shear = Vec::with_capacity(np);
    let mut control = Vec::with_capacity(np);
    let (ts, wts) = (0..np)
        .map(|k| {
            let pp = &s.patches[k];
            let len_xi = pp.end - pp.start;
            let kmax = beta_max.max(n3 as f64 * PI / len_xi);
            composite(0.0, 1.0, panels(len_xi, kmax), PANEL_ORDER)
        })
        .unzip::<_, _, Vec<_>, Vec<_>>();
    for (k, pp) in p.patches.iter().enumerate() {
        let off = n5 + k * (n3 + 1);
        let a_c = pp.ec * pp.hc;
        let d_c = pp.ec * pp.hc.powi(3) / 12.0;
        let c1 = a_c / a_b;
        let alpha = 1.0 + (p.hb + pp.hc) / (2.0 * pp.hv);
        let force_per_volt = b * a_c * pp.d31 / pp.hc;
        let len_xi = pp.end - pp.start;
        let len = a * len_xi;
        let mut kg = Sq::zeros(n);
        let mut phi = vec![zero; n3 + 1];
        let mut dphi = vec![zero; n3 + 1];
        let mut sv = vec![zero; n5 + n3 + 1];
        let axial_mass = b * (p.rhob * p.hb * c1 * c1 + pp.rhoc * pp.hc);
        let axial_stiff = b * (a_b * c1 * c1 + a_c);
        for (&t, &wt) in ts[k].iter().zip(&wts[k]) {
            let xi = pp.start + len_xi * t;
            let w = len_xi * wt;
            shapes_at(&modes, xi, &mut shape);
            let wx = w * a;
            for i in 0..n3 {
                let th = (i + 1) as f64 * PI * (xi - pp.start) / len_xi;
                phi[i] = th.cos();
                dphi[i] = -((i + 1) as f64 * PI / len) * th.sin();
            }
            phi[n3] = c64::new(1.0, 0.0);
            dphi[n3] = zero;
            for m in 0..n5 {
                sv[m] = alpha * shape[m][1] / a;
            }
            for i in 0..=n3 {
                sv[n5 + i] = (1.0 + c1) * phi[i] / pp.hv;
            }
            for m in 0..n5 {
                for j in 0..n5 {
                    *stiffness.at(m, j) += w * b * d_c / a.powi(3) * shape[m][2] * shape[j][2];
                    *mass.at(m, j) +=
                        wx * b * (pp.rhoc * pp.hc + pp.rhov * pp.hv) * shape[m][0] * shape[j][0];
                }
            }
            for i in 0..=n3 {
                *mass.at(off + i, off + i) += wx * axial_mass * phi[i] * phi[i];
                *stiffness.at(off + i, off + i) += wx * axial_stiff * dphi[i] * dphi[i];
            }
            let idx = |r: usize| if r < n5 { r } else { off + r - n5 };
            for r in 0..sv.len() {
                for q in 0..sv.len() {
                    if r >= n5 && q >= n5 && r != q {
                        continue;
                    }
                    *kg.at(idx(r), idx(q)) += wx * b * pp.hv * sv[r] * sv[q];
                }
            }
        }
        let mut g = vec![zero; n];
        for i in 0..n3 {
            g[off + i] = force_per_volt * (((i + 1) as f64 * PI).cos() - 1.0);
        }
        shear.push(kg);
        control.push(g);
    }
    Matrices {
        n5,
        mass,
        stiffness,
        bending,
        host_mass,
        shear,
        control,
        load_re,
        load_im,
    }
}

/// The relative or positional step-complex perturbation of `input` in `s`.
fn perturbation(s: &Scenario, input: &Input) -> (Field, c64) {
    let d = match input.kind {
        InputKind::Relative => input.get(s) * STEP,
        InputKind::Position => STEP,
    };
    (input.field, c64::new(0.0, d))
}

/// The exact sensitivities of one input: one per quantity, in the units of
/// [`crate::Effect::elasticity`] (`d ln y / d ln p`, positions `d ln y / dx` per mm);
/// `None` where not reached (see the module doc).
#[derive(Clone, Debug, PartialEq)]
pub struct ExactRow {
    /// The input's key.
    pub key: String,
    /// One per quantity.
    pub elasticities: Vec<Option<f64>>,
}

/// The nominal values (raw: J, W) of `quantities` from the copy of the assembly, and
/// the exact sensitivities to every input of [`crate::inputs`]. The scenario must use
/// the paper kinematics; its `[modes]` counts are used (as `method = "modes"`).
pub fn exact_sensitivities(
    s: &Scenario,
    at: &At,
    quantities: &[Quantity],
) -> Result<(Vec<f64>, Vec<ExactRow>), Unreached> {
    if s.beam.kinematics != Kinematics::Paper && !s.patches.is_empty() {
        return Err(Unreached::Scenario(
            "layerwise kinematics: the copy of the assembly is the paper's".into(),
        ));
    }
    let mut sm = s.clone();
    sm.discretization.method = acld_core::layout::Method::Modes;
    let layout = Layout::new(sm.clone()).map_err(|e| Unreached::Scenario(e.to_string()))?;
    let model = Model::new(&layout).map_err(|e| Unreached::Scenario(e.to_string()))?;
    let base = Point::new(&sm, &model, at, quantities, None)?;
    let rows = crate::inputs(&sm)
        .iter()
        .map(|input| {
            let (field, d) = perturbation(&sm, input);
            let pt = Point::new(&sm, &model, at, quantities, Some((field, d)));
            let scale = match input.kind {
                InputKind::Relative => 1.0,
                InputKind::Position => 1.0 / (sm.beam.length * 1e3),
            };
            let geometric = matches!(field, Field::BeamLength | Field::BeamWidth);
            ExactRow {
                key: input.key.clone(),
                elasticities: match pt {
                    Ok(pt) => quantities
                        .iter()
                        .enumerate()
                        .map(|(i, q)| {
                            if geometric && *q == Quantity::PassiveSoundPower {
                                return None;
                            }
                            let v = pt.derivative[i] / base.value[i] * scale;
                            v.is_finite().then_some(v)
                        })
                        .collect(),
                    Err(_) => vec![None; quantities.len()],
                },
            }
        })
        .collect();
    Ok((base.value, rows))
}

/// The values and derivatives of the quantities at one perturbation.
struct Point {
    value: Vec<f64>,
    derivative: Vec<f64>,
}

impl Point {
    fn new(
        s: &Scenario,
        model: &Model,
        at: &At,
        qs: &[Quantity],
        pert: Option<(Field, c64)>,
    ) -> Result<Point, Unreached> {
        let p = params(s, pert);
        let mats = assemble(s, &p);
        let real = params(s, None);
        let mut value = vec![0.0; qs.len()];
        let mut derivative = vec![0.0; qs.len()];
        let err = |e: AcldError| Unreached::Scenario(e.to_string());
        // Natural frequencies.
        let n_freq = Quantity::natural_frequencies_needed(qs);
        if n_freq > 0 {
            let modes = model.natural_frequencies(n_freq).map_err(err)?;
            for (i, q) in qs.iter().enumerate() {
                if let Quantity::NaturalFrequency(n) = q {
                    let f = modes[n - 1].freq_hz;
                    value[i] = f;
                    derivative[i] = f * frequency_log_derivative(model, &mats, &p, &real, f)?;
                }
            }
        }
        let needs_response = qs
            .iter()
            .any(|q| !matches!(q, Quantity::NaturalFrequency(_)));
        if needs_response {
            let freqs = at.freqs();
            let mut sums = vec![(0.0, 0.0); qs.len()];
            for &f in &freqs {
                let r = response(model, &mats, &p, 2.0 * PI * f, qs)?;
                for (i, q) in qs.iter().enumerate() {
                    if !matches!(q, Quantity::NaturalFrequency(_)) {
                        sums[i].0 += r[i].0;
                        sums[i].1 += r[i].1;
                    }
                }
            }
            let m = freqs.len() as f64;
            for (i, q) in qs.iter().enumerate() {
                if !matches!(q, Quantity::NaturalFrequency(_)) {
                    value[i] = sums[i].0 / m;
                    derivative[i] = sums[i].1 / m;
                }
            }
        }
        Ok(Point { value, derivative })
    }
}

/// `d ln f / dt` of the natural frequency `f_hz` (a fixed point of `omega^2 =
/// lambda(K_e + sum G'(omega) K_G, M)`), `t` the step direction of `mats`.
fn frequency_log_derivative(
    model: &Model,
    mats: &Matrices,
    p: &Params,
    real: &Params,
    f_hz: f64,
) -> Result<f64, Unreached> {
    let omega = 2.0 * PI * f_hz;
    let (vals, phi) = model
        .undamped_eigen(omega)
        .map_err(|e| Unreached::Scenario(e.to_string()))?;
    let j = (0..vals.len())
        .min_by(|&a, &b| {
            (vals[a] - omega * omega)
                .abs()
                .total_cmp(&(vals[b] - omega * omega).abs())
        })
        .expect("at least one mode");
    let lambda = vals[j];
    let n = mats.mass.n;
    let x: Vec<f64> = (0..n).map(|r| phi[(r, j)]).collect();
    let form = |a: &dyn Fn(usize, usize) -> f64| -> f64 {
        let mut s = 0.0;
        for r in 0..n {
            for c in 0..n {
                s += x[r] * a(r, c) * x[c];
            }
        }
        s
    };
    let shifts = model.shift_factors();
    let mut gp = Vec::new();
    for (k, pp) in p.patches.iter().enumerate() {
        let w = c64::new(omega * shifts[k], 0.0);
        let (g1, _) = storage_loss(&pp.modulus, w)
            .ok_or_else(|| Unreached::Scenario("a modulus without a real formula".into()))?;
        // d G'/d omega by the complex step in omega.
        let wr = c64::new(omega * shifts[k], omega * shifts[k] * STEP);
        let (g1w, _) = storage_loss(&real.patches[k].modulus, wr).expect("checked above");
        gp.push((g1.re, g1.im / STEP, g1w.im / STEP / omega));
    }
    let dk = |r: usize, c: usize| {
        let mut v = mats.stiffness.der(r, c);
        for (kg, (g0, g1, _)) in mats.shear.iter().zip(&gp) {
            v += g1 * kg.val(r, c) + g0 * kg.der(r, c);
        }
        v - lambda * mats.mass.der(r, c)
    };
    let kw = |r: usize, c: usize| {
        mats.shear
            .iter()
            .zip(&gp)
            .map(|(kg, (_, _, gw))| gw * kg.val(r, c))
            .sum::<f64>()
    };
    let mm = form(&|r, c| mats.mass.val(r, c));
    let lambda_p = form(&dk) / mm;
    let lambda_w = form(&kw) / mm;
    Ok((lambda_p / (2.0 * omega - lambda_w)) / omega)
}

fn herm(a: &Mat<c64>, m: &Mat<c64>, b: &Mat<c64>) -> Mat<c64> {
    a.adjoint() * m * b
}

/// `(value, derivative)` of every response quantity at `omega` (natural frequencies
/// left at 0).
fn response(
    model: &Model,
    mats: &Matrices,
    p: &Params,
    omega: f64,
    qs: &[Quantity],
) -> Result<Vec<(f64, f64)>, Unreached> {
    let n = mats.mass.n;
    let np = mats.shear.len();
    let n5 = mats.n5;
    let j = c64::new(0.0, 1.0);
    let shifts = model.shift_factors();
    let g: Vec<(c64, c64)> = p
        .patches
        .iter()
        .zip(shifts)
        .map(|(pp, a)| storage_loss(&pp.modulus, c64::new(omega * a, 0.0)))
        .collect::<Option<_>>()
        .ok_or_else(|| Unreached::Scenario("a modulus without a real formula".into()))?;
    // G and G' = dG/dt as model-complex numbers.
    let g0: Vec<c64> = g.iter().map(|(s, l)| c64::new(s.re, l.re)).collect();
    let g1: Vec<c64> = g.iter().map(|(s, l)| c64::new(s.im, l.im) / STEP).collect();
    let (eta0, eta1) = (p.etab.re, p.etab.im / STEP);
    let z0 = Mat::<c64>::from_fn(n, n, |r, c| {
        let mut v = c64::new(mats.stiffness.val(r, c), 0.0) + j * eta0 * mats.bending.val(r, c)
            - omega * omega * mats.mass.val(r, c);
        for (kg, gk) in mats.shear.iter().zip(&g0) {
            v += gk * kg.val(r, c);
        }
        v
    });
    let z1 = Mat::<c64>::from_fn(n, n, |r, c| {
        let mut v = c64::new(mats.stiffness.der(r, c), 0.0)
            + j * (eta1 * mats.bending.val(r, c) + eta0 * mats.bending.der(r, c))
            - omega * omega * mats.mass.der(r, c);
        for ((kg, a), b) in mats.shear.iter().zip(&g0).zip(&g1) {
            v += b * kg.val(r, c) + a * kg.der(r, c);
        }
        v
    });
    let rhs = |d: bool| {
        Mat::<c64>::from_fn(n, np + 1, |r, c| {
            let pick = |x: c64| if d { x.im / STEP } else { x.re };
            if c < np {
                c64::new(pick(mats.control[c][r]), 0.0)
            } else {
                c64::new(pick(mats.load_re[r]), pick(mats.load_im[r]))
            }
        })
    };
    let lu = z0.partial_piv_lu();
    let t0 = lu.solve(&rhs(false));
    let t1 = lu.solve(&(rhs(true) - &z1 * &t0));
    // Dissipation and reference forms (Eq. 19).
    let dm0 = Mat::<c64>::from_fn(n, n, |r, c| {
        let v: f64 = mats
            .shear
            .iter()
            .zip(&g0)
            .map(|(kg, gk)| PI * gk.im * kg.val(r, c))
            .sum();
        c64::new(v, 0.0)
    });
    let dm1 = Mat::<c64>::from_fn(n, n, |r, c| {
        let v: f64 = mats
            .shear
            .iter()
            .zip(&g0)
            .zip(&g1)
            .map(|((kg, a), b)| PI * (b.im * kg.val(r, c) + a.im * kg.der(r, c)))
            .sum();
        c64::new(v, 0.0)
    });
    let bm0 = Mat::<c64>::from_fn(n, n, |r, c| c64::new(0.5 * mats.bending.val(r, c), 0.0));
    let bm1 = Mat::<c64>::from_fn(n, n, |r, c| c64::new(0.5 * mats.bending.der(r, c), 0.0));
    let a0 = herm(&t0, &dm0, &t0);
    let a1 = herm(&t1, &dm0, &t0) + herm(&t0, &dm0, &t1) + herm(&t0, &dm1, &t0);
    let b0 = herm(&t0, &bm0, &t0);
    let b1 = herm(&t1, &bm0, &t0) + herm(&t0, &bm0, &t1) + herm(&t0, &bm1, &t0);
    let q0: Vec<c64> = (0..n).map(|r| t0[(r, np)]).collect();
    let q1: Vec<c64> = (0..n).map(|r| t1[(r, np)]).collect();
    let needs_max = qs
        .iter()
        .any(|q| matches!(q, Quantity::MaxLossFactor | Quantity::MaxVoltage(_)));
    let max = if needs_max && np > 0 {
        Some(maximum(model, omega, &a0, &a1, &b0, &b1)?)
    } else {
        None
    };
    let mut out = vec![(0.0, 0.0); qs.len()];
    for (i, q) in qs.iter().enumerate() {
        out[i] = match *q {
            Quantity::NaturalFrequency(_) => (0.0, 0.0),
            Quantity::PassiveLossFactor => {
                let (a, da, b, db) = (
                    a0[(np, np)].re,
                    a1[(np, np)].re,
                    b0[(np, np)].re,
                    b1[(np, np)].re,
                );
                (a / (2.0 * PI * b), (da * b - a * db) / (2.0 * PI * b * b))
            }
            Quantity::MaxLossFactor => {
                let m = max.as_ref().expect("computed above");
                (m.lambda / (2.0 * PI), m.dlambda / (2.0 * PI))
            }
            Quantity::MaxVoltage(k) => {
                let m = max.as_ref().expect("computed above");
                let (v, dv) = (m.v[k - 1], m.dv[k - 1]);
                (v.norm(), (v.conj() * dv).re / v.norm())
            }
            Quantity::PassiveKineticEnergy => {
                let (mut e0, mut e1) = (c64::new(0.0, 0.0), c64::new(0.0, 0.0));
                for r in 0..n5 {
                    for c in 0..n5 {
                        e0 += q0[r].conj() * mats.host_mass.val(r, c) * q0[c];
                        e1 += 2.0 * q0[r].conj() * mats.host_mass.val(r, c) * q1[c]
                            + q0[r].conj() * mats.host_mass.der(r, c) * q0[c];
                    }
                }
                let k = 0.25 * omega * omega;
                (k * e0.re, k * e1.re)
            }
            Quantity::PassiveSoundPower => {
                let rad = model.radiator();
                let mut ws = rad.workspace();
                rad.prepare(omega, &mut ws);
                let p0 = rad.sound_power(&ws, &q0[..n5]);
                // Exact for a quadratic form: the central difference along q1, with
                // t q1 as large as q0 (round-off eps relative).
                let norm = |v: &[c64]| v.iter().map(|x| x.norm_sqr()).sum::<f64>().sqrt();
                let (nq0, nq1) = (norm(&q0[..n5]), norm(&q1[..n5]));
                let d = if nq1 == 0.0 {
                    0.0
                } else {
                    let t = nq0 / nq1;
                    let along = |sgn: f64| -> Vec<c64> {
                        (0..n5).map(|r| q0[r] + sgn * t * q1[r]).collect()
                    };
                    (rad.sound_power(&ws, &along(1.0)) - rad.sound_power(&ws, &along(-1.0)))
                        / (2.0 * t)
                };
                (p0, d)
            }
        };
    }
    Ok(out)
}

struct Maximum {
    lambda: f64,
    dlambda: f64,
    v: Vec<c64>,
    dv: Vec<c64>,
}

/// The maximum of `z^H A z / z^H B z` over `z = [V, 1]` and its derivative: the
/// maximizer `V*` from the shipped eigen maximizer, `lambda` and `lambda'` by the
/// envelope theorem, `V*'` from `(A - lambda B) z' = -(A' - lambda' B - lambda B') z`
/// with `z_n' = 0`.
fn maximum(
    model: &Model,
    omega: f64,
    a0: &Mat<c64>,
    a1: &Mat<c64>,
    b0: &Mat<c64>,
    b1: &Mat<c64>,
) -> Result<Maximum, Unreached> {
    let np = a0.nrows() - 1;
    let err = |e: String| Unreached::Scenario(e);
    let mut ws = model.workspace();
    model
        .respond(omega, &mut ws)
        .map_err(|e| err(e.to_string()))?;
    let problem: &ControlProblem = ws.problem();
    let sol = EigenMaximizer::new()
        .solve(
            problem,
            &SolveOptions::unlimited(),
            &mut SolverWorkspace::new(),
        )
        .map_err(|e| err(e.to_string()))?;
    let z = Mat::<c64>::from_fn(np + 1, 1, |r, _| {
        if r < np {
            sol.voltages[r]
        } else {
            c64::new(1.0, 0.0)
        }
    });
    let form = |m: &Mat<c64>| (z.adjoint() * m * &z)[(0, 0)].re;
    let bz = form(b0);
    let lambda = form(a0) / bz;
    let dlambda = (form(a1) - lambda * form(b1)) / bz;
    let c = Mat::<c64>::from_fn(np, np, |r, k| a0[(r, k)] - lambda * b0[(r, k)]);
    let e = Mat::<c64>::from_fn(np + 1, np + 1, |r, k| {
        a1[(r, k)] - dlambda * b0[(r, k)] - lambda * b1[(r, k)]
    });
    let ez = &e * &z;
    let rhs = Mat::<c64>::from_fn(np, 1, |r, _| -ez[(r, 0)]);
    let dv = c.partial_piv_lu().solve(&rhs);
    Ok(Maximum {
        lambda,
        dlambda,
        v: sol.voltages.clone(),
        dv: (0..np).map(|r| dv[(r, 0)]).collect(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use acld_core::scenarios::builtin;

    fn modes(name: &str) -> Scenario {
        let mut s = builtin(name).unwrap();
        s.discretization.method = acld_core::layout::Method::Modes;
        s
    }

    /// The copy of the assembly at real inputs is the model's (so the exact
    /// derivatives are of the shipped model).
    #[test]
    fn assembly_copy_is_the_model() {
        for name in [
            "paper-ss",
            "paper-clamped",
            "paper-cantilever",
            "validation",
        ] {
            let s = modes(name);
            let model = Model::new(&Layout::new(s.clone()).unwrap()).unwrap();
            let m = assemble(&s, &params(&s, None));
            let check = |what: &str, mine: &Sq, theirs: &Mat<f64>| {
                let scale = (0..mine.n)
                    .flat_map(|i| (0..mine.n).map(move |j| (i, j)))
                    .map(|(i, j)| theirs[(i, j)].abs())
                    .fold(0.0, f64::max);
                for i in 0..mine.n {
                    for j in 0..mine.n {
                        let d = (mine.val(i, j) - theirs[(i, j)]).abs();
                        assert!(
                            d <= 1e-12 * scale,
                            "{name} {what}[{i},{j}]: {d:e} of {scale:e}"
                        );
                    }
                }
            };
            check("M", &m.mass, model.mass());
            check("K_e", &m.stiffness, model.stiffness());
            check("K_b", &m.bending, model.bending());
            for (k, kg) in m.shear.iter().enumerate() {
                check("K_G", kg, &model.shear()[k]);
            }
            for (k, g) in m.control.iter().enumerate() {
                for (i, gi) in g.iter().enumerate() {
                    let want = model.control_forces()[k][i];
                    assert!((gi.re - want).abs() <= 1e-12 * want.abs().max(1e-30));
                }
            }
            for (i, f) in model.load().iter().enumerate() {
                let mine = c64::new(m.load_re[i].re, m.load_im[i].re);
                assert!(
                    (mine - f).norm() <= 1e-12 * f.norm().max(1e-30),
                    "{name} load[{i}]"
                );
            }
        }
    }

    /// The storage and loss moduli as real formulas are the model's `G'`, `G''`.
    #[test]
    fn storage_and_loss_formulas_are_the_model() {
        use acld_core::viscoelastic::{ConstantModulus, Ghm, PaperEq24, ShearModulus};
        let w = 2.0 * PI * 300.0;
        let eq = PaperEq24::ISD112;
        let ghm = Ghm::from_eq24(&eq);
        let cases: Vec<(ModulusModel, c64)> = vec![
            (ModulusModel::PaperEq24(eq), eq.modulus(w)),
            (ModulusModel::Ghm(ghm.clone()), ghm.modulus(w)),
            (
                ModulusModel::Constant(ConstantModulus::new(8e5, 0.8).unwrap()),
                c64::new(8e5, 6.4e5),
            ),
        ];
        for (m, want) in cases {
            let mut s = modes("paper-ss");
            s.patches[0].viscoelastic.modulus = m;
            let p = params(&s, None);
            let (g1, g2) = storage_loss(&p.patches[0].modulus, c64::new(w, 0.0)).unwrap();
            assert!((c64::new(g1.re, g2.re) - want).norm() < 1e-12 * want.norm());
        }
    }
}
