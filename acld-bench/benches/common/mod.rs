//! The plain baseline: the same math as one frequency point, written the obvious
//! way with dense nalgebra and an allocation per point. Every benchmark figure is
//! also read as a ratio against it (`scripts/bench-table`).
#![allow(dead_code)]

use acld_core::modes::ModeShapes;
use acld_core::quadrature::GaussLegendre;
use acld_core::viscoelastic::ShearModulus;
use acld_core::Model;
use criterion::Criterion;
use nalgebra::DMatrix;
use num_complex::Complex64 as c64;
use std::f64::consts::PI;
use std::time::Duration;

/// Criterion with the settings given on the command line (`--warm-up-time`,
/// `--measurement-time`), defaulting to 1 s warm-up and 3 s measurement.
pub fn criterion() -> Criterion {
    Criterion::default()
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3))
        .configure_from_args()
}

/// The model's frequency-independent matrices as dense nalgebra matrices.
pub struct Baseline {
    n5: usize,
    np: usize,
    eta_b: f64,
    mass: DMatrix<f64>,
    stiffness: DMatrix<f64>,
    bending: DMatrix<f64>,
    shear: Vec<DMatrix<f64>>,
    host_mass: DMatrix<f64>,
    rhs: DMatrix<c64>,
    moduli: Vec<acld_core::viscoelastic::ModulusModel>,
    // Acoustics: the 22 x 22 quarter-sphere grid of the original code.
    modes: ModeShapes,
    length: f64,
    width: f64,
    air: acld_core::acoustics::Air,
    angles: Vec<(f64, f64, f64)>,
}

/// What one baseline point computes.
#[derive(Debug, Clone, Copy)]
pub struct BaselinePoint {
    pub voltage: c64,
    pub eta_passive: f64,
    pub eta_max: f64,
    pub ke_passive: f64,
    pub ke_max: f64,
    pub power_passive: f64,
    pub power_max: f64,
}

fn dense(m: &faer::Mat<f64>) -> DMatrix<f64> {
    DMatrix::from_fn(m.nrows(), m.ncols(), |i, j| m[(i, j)])
}

fn cplx(m: &DMatrix<f64>) -> DMatrix<c64> {
    m.map(|x| c64::new(x, 0.0))
}

impl Baseline {
    pub fn new(model: &Model) -> Self {
        let n = model.n_dof();
        let np = model.n_patches();
        let mut rhs = DMatrix::<c64>::zeros(n, np + 1);
        for k in 0..np {
            for i in 0..n {
                rhs[(i, k)] = c64::new(model.control_forces()[k][i], 0.0);
            }
        }
        for i in 0..n {
            rhs[(i, np)] = model.load()[i];
        }
        let s = model.layout().scenario();
        let (nt, npp) =
            acld_core::acoustics::default_angle_orders(s.beam.length, s.beam.width, s.air);
        let (th, wth) = GaussLegendre::new(nt).mapped(0.0, PI / 2.0);
        let (ph, wph) = GaussLegendre::new(npp).mapped(0.0, PI / 2.0);
        let mut angles = Vec::new();
        for (t, wt) in th.iter().zip(&wth) {
            for (p, wp) in ph.iter().zip(&wph) {
                angles.push((
                    t.sin() * p.cos(),
                    t.sin() * p.sin(),
                    2.0 * wt * wp * t.sin(),
                ));
            }
        }
        let n5 = model.n_flexural();
        let mass = dense(model.mass());
        Baseline {
            n5,
            np,
            eta_b: model.host_loss_factor(),
            host_mass: mass.view((0, 0), (n5, n5)).into_owned(),
            stiffness: dense(model.stiffness()),
            bending: dense(model.bending()),
            shear: model.shear().iter().map(dense).collect(),
            mass: dense(model.mass()),
            rhs,
            moduli: s
                .patches
                .iter()
                .map(|p| p.viscoelastic.modulus.clone())
                .collect(),
            modes: model.modes().clone(),
            length: s.beam.length,
            width: s.beam.width,
            air: s.air,
            angles,
        }
    }

    /// Dynamic stiffness, LU, `T`, and the pencil `(A, B)`.
    pub fn respond(&self, omega: f64) -> (DMatrix<c64>, DMatrix<c64>, DMatrix<c64>) {
        let w2 = omega * omega;
        let mut z = cplx(&(&self.stiffness - &self.mass * w2))
            + cplx(&self.bending) * c64::new(0.0, self.eta_b);
        let g: Vec<c64> = self.moduli.iter().map(|m| m.modulus(omega)).collect();
        for (kg, gk) in self.shear.iter().zip(&g) {
            z += cplx(kg) * *gk;
        }
        let t = z.lu().solve(&self.rhs).expect("nonsingular");
        let mut d = DMatrix::<c64>::zeros(t.nrows(), t.nrows());
        for (kg, gk) in self.shear.iter().zip(&g) {
            d += cplx(kg) * c64::new(PI * gk.im, 0.0);
        }
        let a = t.adjoint() * (d * &t);
        let b = t.adjoint() * (cplx(&self.bending) * c64::new(0.5, 0.0) * &t);
        (t, a, b)
    }

    /// Sound power by the original 22 x 22 angle grid, one closed-form transform per
    /// mode per angle (and per sign of the wavenumber).
    pub fn sound_power(&self, omega: f64, w: &[c64]) -> f64 {
        let k = omega / self.air.sound_speed;
        let (a, b) = (self.length, self.width);
        let pre = omega.powi(4) * self.air.density * a * a * b * b
            / (8.0 * PI * PI * self.air.sound_speed);
        let mut acc = 0.0;
        for &(sx, sy, base) in &self.angles {
            let kappa = k * a * sx;
            let t = 0.5 * k * b * sy;
            let s = if t.abs() < 1e-4 { 1.0 } else { t.sin() / t };
            let fp: Vec<c64> = (0..w.len())
                .map(|m| self.modes.fourier_integral(m, kappa))
                .collect();
            let fm: Vec<c64> = (0..w.len())
                .map(|m| self.modes.fourier_integral(m, -kappa))
                .collect();
            let s1: c64 = w.iter().zip(&fp).map(|(x, f)| x * f).sum();
            let s2: c64 = w.iter().zip(&fm).map(|(x, f)| x * f).sum();
            acc += base * s * s * (s1.norm_sqr() + s2.norm_sqr());
        }
        pre * acc
    }

    /// One point: passive and the 2x2-eigen maximum (one patch), their loss factors
    /// and kinetic energies, and with `sound` their sound powers.
    pub fn point(&self, omega: f64, sound: bool) -> BaselinePoint {
        assert_eq!(
            self.np, 1,
            "the baseline eigen is the 2x2 pencil of one patch"
        );
        let (t, a, b) = self.respond(omega);
        let (_, voltage) = eigen2x2(&a, &b);
        let zp = DMatrix::from_column_slice(2, 1, &[c64::new(0.0, 0.0), c64::new(1.0, 0.0)]);
        let zm = DMatrix::from_column_slice(2, 1, &[voltage, c64::new(1.0, 0.0)]);
        let eta = |z: &DMatrix<c64>| {
            ((z.adjoint() * &a * z)[(0, 0)].re) / ((z.adjoint() * &b * z)[(0, 0)].re) / (2.0 * PI)
        };
        let qp = &t * &zp;
        let qm = &t * &zm;
        let hm = cplx(&self.host_mass);
        let ke = |q: &DMatrix<c64>| {
            let w = q.rows(0, self.n5).into_owned();
            0.25 * omega * omega * (w.adjoint() * &hm * &w)[(0, 0)].re
        };
        let (mut power_passive, mut power_max) = (0.0, 0.0);
        if sound {
            let wp: Vec<c64> = qp.rows(0, self.n5).iter().copied().collect();
            let wm: Vec<c64> = qm.rows(0, self.n5).iter().copied().collect();
            power_passive = self.sound_power(omega, &wp);
            power_max = self.sound_power(omega, &wm);
        }
        BaselinePoint {
            voltage,
            eta_passive: eta(&zp),
            eta_max: eta(&zm),
            ke_passive: ke(&qp),
            ke_max: ke(&qm),
            power_passive,
            power_max,
        }
    }
}

/// The largest root `lambda` of `det(A - lambda B) = 0` of a one-patch (2x2 Hermitian)
/// pencil and its voltage, the textbook way (real coefficients).
pub fn eigen2x2<M: std::ops::Index<(usize, usize), Output = c64>>(a: &M, b: &M) -> (f64, c64) {
    let c2 = (b[(0, 0)] * b[(1, 1)] - b[(0, 1)] * b[(1, 0)]).re;
    let c1 = -(a[(0, 0)] * b[(1, 1)] + a[(1, 1)] * b[(0, 0)]
        - a[(0, 1)] * b[(1, 0)]
        - a[(1, 0)] * b[(0, 1)])
        .re;
    let c0 = (a[(0, 0)] * a[(1, 1)] - a[(0, 1)] * a[(1, 0)]).re;
    let disc = (c1 * c1 - 4.0 * c2 * c0).max(0.0).sqrt();
    let lam = (-c1 + disc.copysign(c2)) / (2.0 * c2);
    let voltage = -(a[(0, 1)] - b[(0, 1)] * lam) / (a[(0, 0)] - b[(0, 0)] * lam);
    (lam, voltage)
}

/// The core-only frequency point (`point/core`, `scaling/modes`): respond, the eigen
/// maximizer, passive and maximum loss factors and KE, and with `sound` the radiator
/// prepared and both sound powers. Owns its buffers, so `run` allocates only the
/// eigen solution.
pub struct CorePoint<'a> {
    model: &'a Model,
    eigen: acld_direct::EigenMaximizer,
    ws: acld_core::Workspace,
    rws: acld_core::acoustics::RadiationWorkspace,
    q0: Vec<c64>,
    q1: Vec<c64>,
}

impl<'a> CorePoint<'a> {
    pub fn new(model: &'a Model) -> Self {
        let q0 = vec![c64::new(0.0, 0.0); model.n_dof()];
        CorePoint {
            model,
            eigen: acld_direct::EigenMaximizer::new(),
            ws: model.workspace(),
            rws: model.radiator().workspace(),
            q1: q0.clone(),
            q0,
        }
    }

    /// `[eta_passive, eta_max, KE_passive, KE_max, P_passive, P_max]` at `omega`.
    pub fn run(&mut self, omega: f64, sound: bool) -> [f64; 6] {
        let m = self.model;
        let zero = [c64::new(0.0, 0.0)];
        m.respond(omega, &mut self.ws).expect("respond");
        let sol = self.ws.solve(&self.eigen).expect("eigen");
        let r = self.ws.response();
        r.amplitudes_into(&zero, &mut self.q0);
        r.amplitudes_into(&sol.voltages, &mut self.q1);
        let p = self.ws.problem();
        let mut out = [
            p.loss_factor(&zero),
            p.loss_factor(&sol.voltages),
            m.kinetic_energy(omega, &self.q0),
            m.kinetic_energy(omega, &self.q1),
            0.0,
            0.0,
        ];
        if sound {
            let (rad, n5) = (m.radiator(), m.n_flexural());
            rad.prepare(omega, &mut self.rws);
            out[4] = rad.sound_power(&self.rws, &self.q0[..n5]);
            out[5] = rad.sound_power(&self.rws, &self.q1[..n5]);
        }
        out
    }
}
