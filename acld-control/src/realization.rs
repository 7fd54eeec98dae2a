//! The time-domain realization of the model with the GHM core.
//!
//! The frequency-domain dynamics (eta_b = 0)
//! `[K_e + sum_k G_k(s) K_G^k + s^2 M] q = f + sum_k V_k g_k`, with the GHM modulus
//! `G(s) = g0 [1 + sum_i alpha_i (s^2 + 2 zeta_i W_i s) / (s^2 + 2 zeta_i W_i s + W_i^2)]`,
//! become a second-order system by one set of dissipation coordinates `z_{k,i}` per
//! patch and GHM term. `K_G^k = R_k Lambda_k R_k^T` is split by its eigenvectors and only
//! its range is kept (`Khat_k = R_k Lambda_k^{1/2}`, rank `r_k`), so each `z_{k,i}` has `r_k`
//! entries and the mass matrix stays definite:
//!
//! ```text
//! M q'' + [K_e + sum_k g0_k (1 + sum_i alpha_ki) K_G^k] q - sum_{k,i} g0_k alpha_ki Khat_k z_ki = f + sum_k V_k g_k
//! (g0 alpha / W^2) z'' + (2 zeta g0 alpha / W) z' + g0 alpha z - g0 alpha Khat^T q = 0
//! ```
//!
//! On either discretization: the assumed modes' matrices, or with `method = "elements"`
//! the finite elements' (the same `M`, `K_e`, `K_G^k`, `g_k`, `f` split, assembled by
//! `acld_core::fe`, dense here), so that `q` is the model's own and the sensors,
//! transfer and frequency-domain checks use the discretization in use.
//!
//! Eliminating `z` gives back `K_e + sum_k G_k(s) K_G^k` exactly. The second-order
//! system `M2 p'' + C2 p' + K2 p = F` is then put in first order in energy
//! coordinates (`M2 = L L^T` by Cholesky, `K2 = R^T R` with `R` from the sum of squares
//! `K2` is, see [`Realization::new`]): `x = [R p; L^T p']`,
//! `A = [[0, N], [-N^T, -L^-1 C2 L^-T]]` with `N = R L^-T`, whose singular values are
//! the undamped natural frequencies. Its entries are frequencies, not their squares,
//! so the lowest poles keep their relative accuracy next to the stiff axial and GHM
//! ones, and no eigen-decomposition (absolute error `eps lambda_max`) enters the
//! transfer function. `|x|^2 / 2` is the stored plus kinetic energy.

use crate::error::{ControlError, Result};
use acld_core::viscoelastic::{Ghm, ModulusModel};
use acld_core::Model;
use faer::linalg::solvers::Solve;
use faer::linalg::triangular_solve::solve_lower_triangular_in_place;
use faer::{Mat, Par, Side};
use num_complex::Complex64 as c64;

/// Eigenvalues of `K_G^k` below this share of its largest are dropped (its null space).
pub const RANK_TOL: f64 = 1e-13;

/// What to do with the host's structural (hysteretic) loss factor `eta_b`, which has no
/// causal time-domain realization.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum HostDamping {
    /// Refuse a model with `eta_b > 0` (the default).
    Reject,
    /// Replace `j eta_b K_b` by the viscous `s (eta_b / omega_ref) K_b`, equal at `omega_ref`
    /// (rad/s): an approximation, exact only at that frequency.
    ViscousAt(f64),
}

/// What a second-order coordinate is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Coordinate {
    /// A flexural amplitude `W_m`.
    Flexural,
    /// An axial amplitude `U_{k,i}` or `C_k` of patch `k` (0-based).
    Axial(usize),
    /// A GHM dissipation coordinate of patch `k` (0-based).
    Dissipation(usize),
}

/// The state space `x' = A x + B_u V + B_f f(t)`, with `q = Q_d x` and `q' = Q_v x`.
#[derive(Clone, Debug)]
pub struct Realization {
    /// `A`, `2 n2 x 2 n2`.
    pub a: Mat<f64>,
    /// `B_u`: one column per patch (per volt).
    pub b_u: Mat<f64>,
    /// `B_f`: the model's load (complex where point forces have phases).
    pub b_f: Vec<c64>,
    /// The GHM modulus realized for each patch.
    pub moduli: Vec<Ghm>,
    /// `r_k`: the kept rank of each `K_G^k`.
    pub ranks: Vec<usize>,
    /// Per second-order coordinate (after `q`, the dissipation coordinates).
    pub coordinates: Vec<Coordinate>,
    /// `L` of `M2 = L L^T` (`x2 = L^T p'`).
    l: dd::Lower,
    /// `R_q^T` of `K_e + sum_k g0_k K_G^k = R_q^T R_q` (`x1 = R p`, whose rows of `q`
    /// are `R_q q`).
    rt: dd::Lower,
    n_q: usize,
    /// The host damping used.
    pub host_damping: HostDamping,
}

/// The GHM modulus of a patch's model: `ghm` as given, `paper-eq24` by
/// [`Ghm::from_eq24`] (same storage modulus); other models have no realization.
pub fn realizable_modulus(patch: usize, m: &ModulusModel) -> Result<Ghm> {
    match m {
        ModulusModel::Ghm(g) => Ok(g.clone()),
        ModulusModel::PaperEq24(p) => Ok(Ghm::from_eq24(p)),
        // Constant, custom and the other frequency-domain models: no realization here.
        other => Err(ControlError::NotRealizable {
            field: format!("patch[{}].viscoelastic.modulus", patch + 1),
            model: format!("{other:?}")
                .split(['(', ' '])
                .next()
                .unwrap_or("given")
                .to_string(),
        }),
    }
}

/// The second-order matrices of the model's discretization: the assumed modes'
/// `M`, `K_e`, `K_b`, `K_G^k`, `g_k`, `f`, or the finite elements' (the same split,
/// assembled by [`acld_core::fe`]), and what each coordinate is.
struct SecondOrder {
    mass: Mat<f64>,
    stiffness: Mat<f64>,
    bending: Mat<f64>,
    shear: Vec<Mat<f64>>,
    control: Vec<Vec<f64>>,
    load: Vec<c64>,
    kinds: Vec<Coordinate>,
}

impl SecondOrder {
    fn of(model: &Model) -> SecondOrder {
        let np = model.n_patches();
        match model.elements() {
            None => {
                let n5 = model.n_flexural();
                SecondOrder {
                    mass: model.mass().clone(),
                    stiffness: model.stiffness().clone(),
                    bending: model.bending().clone(),
                    shear: model.shear().to_vec(),
                    control: model.control_forces().to_vec(),
                    load: model.load().to_vec(),
                    kinds: (0..model.n_dof())
                        .map(|i| {
                            if i < n5 {
                                Coordinate::Flexural
                            } else {
                                Coordinate::Axial((i - n5) / (model.n_longitudinal() + 1))
                            }
                        })
                        .collect(),
                }
            }
            Some(fe) => {
                // Dofs are numbered by position: w, the host's u_b (layerwise, counted
                // as axial of "patch" np) and each patch's u_c interleave.
                let mut kinds = vec![Coordinate::Flexural; fe.n_dof()];
                for el in fe.elements() {
                    for d in el.ub.iter().flatten() {
                        kinds[*d] = Coordinate::Axial(np);
                    }
                    if let Some((k, u)) = &el.u {
                        for &d in u {
                            kinds[d] = Coordinate::Axial(*k);
                        }
                    }
                }
                SecondOrder {
                    mass: fe.mass.to_dense(),
                    stiffness: fe.stiffness.to_dense(),
                    bending: fe.bending.to_dense(),
                    shear: fe.shear.iter().map(|b| b.to_dense()).collect(),
                    control: fe.control.clone(),
                    load: fe.load.clone(),
                    kinds,
                }
            }
        }
    }
}

impl Realization {
    /// Realizes `model` (its patches' moduli by [`realizable_modulus`]).
    pub fn new(model: &Model, host: HostDamping) -> Result<Realization> {
        let n = model.n_dof();
        let np = model.n_patches();
        let so = SecondOrder::of(model);
        let eta_b = model.host_loss_factor();
        let viscous_b = match host {
            _ if eta_b == 0.0 => 0.0,
            HostDamping::Reject => {
                return Err(ControlError::HostDamping { eta_b });
            }
            HostDamping::ViscousAt(w) => {
                if !(w.is_finite() && w > 0.0) {
                    return Err(ControlError::Invalid {
                        field: "host damping reference frequency".into(),
                        value: w.to_string(),
                        allowed: "a finite angular frequency > 0".into(),
                    });
                }
                eta_b / w
            }
        };
        let moduli: Vec<Ghm> = model
            .layout()
            .patches()
            .iter()
            .enumerate()
            .map(|(k, p)| realizable_modulus(k, &p.viscoelastic.modulus))
            .collect::<Result<_>>()?;

        // The range of each K_G^k, on its nonzero rows.
        let mut khat: Vec<Mat<f64>> = Vec::with_capacity(np);
        for (k, kg) in so.shear.iter().enumerate() {
            let rows: Vec<usize> = (0..n)
                .filter(|&i| (0..n).any(|j| kg[(i, j)] != 0.0))
                .collect();
            let sub = Mat::from_fn(rows.len(), rows.len(), |i, j| kg[(rows[i], rows[j])]);
            let evd = sub
                .self_adjoint_eigen(Side::Lower)
                .map_err(|_| ControlError::Numerical {
                    what: format!("eigen-decomposition of K_G of patch {}", k + 1),
                })?;
            let s = evd.S().column_vector();
            let u = evd.U();
            let max = (0..rows.len()).fold(0.0f64, |a, i| a.max(s[i].abs()));
            let keep: Vec<usize> = (0..rows.len()).filter(|&i| s[i] > RANK_TOL * max).collect();
            let mut kh = Mat::<f64>::zeros(n, keep.len());
            for (c, &e) in keep.iter().enumerate() {
                let sq = s[e].sqrt();
                for (i, &r) in rows.iter().enumerate() {
                    kh[(r, c)] = u[(i, e)] * sq;
                }
            }
            khat.push(kh);
        }
        let ranks: Vec<usize> = khat.iter().map(|k| k.ncols()).collect();

        // Second-order matrices.
        let mut coordinates = so.kinds.clone();
        for (k, g) in moduli.iter().enumerate() {
            for t in &g.terms {
                if t.alpha > 0.0 {
                    coordinates.extend(std::iter::repeat_n(Coordinate::Dissipation(k), ranks[k]));
                }
            }
        }
        let n2 = coordinates.len();
        // M2 = diag(M, g0 alpha / W^2 I, ...), C2 = diag(viscous host, 2 zeta g0 alpha / W I, ...);
        // K2 = [[K_e + sum g0 (1 + sum alpha) K_G, -g0 alpha Khat], [-g0 alpha Khat^T, g0 alpha I]]
        // enters only by its factor R below.
        let mut m2 = Mat::<f64>::zeros(n2, n2);
        let mut c2 = Mat::<f64>::zeros(n2, n2);
        for j in 0..n {
            for i in 0..n {
                m2[(i, j)] = so.mass[(i, j)];
                c2[(i, j)] = viscous_b * so.bending[(i, j)];
            }
        }
        let mut off = n;
        for (k, g) in moduli.iter().enumerate() {
            for t in g.terms.iter().filter(|t| t.alpha > 0.0) {
                let ga = g.g0 * t.alpha;
                for c in 0..ranks[k] {
                    let z = off + c;
                    m2[(z, z)] = ga / (t.omega_hat * t.omega_hat);
                    c2[(z, z)] = 2.0 * t.zeta * ga / t.omega_hat;
                }
                off += ranks[k];
            }
        }

        // Energy coordinates: M2 = L L^T, K2 = R^T R, x = [R p; L^T p']. K2 is a sum of
        // squares, q^T (K_e + g0 K_G) q + sum g0 alpha |Khat^T q - z|^2, so
        // R = [[R_q, 0], [S Khat^T, -S]] with R_q^T R_q = K_e + sum_k g0_k K_G^k (banded,
        // a sum of semi-definite matrices) and S = sqrt(g0 alpha): x1 holds the static
        // elastic energy and each mini-oscillator's spring. The factors and the solves
        // with them are in double-double (see `dd`), rounded once into A.
        let not_definite = |what: &str| ControlError::Numerical {
            what: format!(
                "Cholesky factorization of the realization's {what} matrix (not positive definite)"
            ),
        };
        let l = dd::Lower::cholesky(&m2).ok_or_else(|| not_definite("mass"))?;
        let mut k_static = so.stiffness.clone();
        for (k, g) in moduli.iter().enumerate() {
            for j in 0..n {
                for i in 0..n {
                    k_static[(i, j)] += g.g0 * so.shear[k][(i, j)];
                }
            }
        }
        let rt = dd::Lower::cholesky(&k_static).ok_or_else(|| not_definite("static stiffness"))?;
        // N^T = L^-1 R^T, column by column; R^T = [[R_q^T, Khat S], [0, -S]].
        let mut nt = Mat::<f64>::zeros(n2, n2);
        let mut col = vec![dd::Dd::default(); n2];
        let mut put = |col: &mut Vec<dd::Dd>, c: usize| {
            l.solve(col);
            for (i, v) in col.iter().enumerate() {
                nt[(i, c)] = v.f64();
            }
        };
        for c in 0..n {
            col.iter_mut().for_each(|v| *v = dd::Dd::default());
            for (i, v) in col.iter_mut().enumerate().take(n).skip(c) {
                *v = rt.at(i, c);
            }
            put(&mut col, c);
        }
        let mut off = n;
        for (k, g) in moduli.iter().enumerate() {
            let kh = &khat[k];
            for t in g.terms.iter().filter(|t| t.alpha > 0.0) {
                let sq = (g.g0 * t.alpha).sqrt();
                for c in 0..ranks[k] {
                    col.iter_mut().for_each(|v| *v = dd::Dd::default());
                    for i in 0..n {
                        col[i] = dd::Dd::of(sq).mul(dd::Dd::of(kh[(i, c)]));
                    }
                    col[off + c] = dd::Dd::of(-sq);
                    put(&mut col, off + c);
                }
                off += ranks[k];
            }
        }
        // L^-1 C2 L^-T (the GHM's diagonal block and a viscous host's).
        let l_f64 = l.rounded();
        let mut x = c2.clone();
        solve_lower_triangular_in_place(l_f64.as_ref(), x.as_mut(), Par::Seq);
        let mut d = x.transpose().to_owned();
        solve_lower_triangular_in_place(l_f64.as_ref(), d.as_mut(), Par::Seq);
        let mut a = Mat::<f64>::zeros(2 * n2, 2 * n2);
        for i in 0..n2 {
            for j in 0..n2 {
                a[(i, n2 + j)] = nt[(j, i)];
                a[(n2 + i, j)] = -nt[(i, j)];
                a[(n2 + i, n2 + j)] = -0.5 * (d[(i, j)] + d[(j, i)]);
            }
        }
        // Forcing: L^-1 F on the velocity rows.
        let mut b_u = Mat::<f64>::zeros(2 * n2, np);
        for (k, g) in so.control.iter().enumerate() {
            for (i, v) in l.solve_f64(g).into_iter().enumerate() {
                b_u[(n2 + i, k)] = v;
            }
        }
        let fr: Vec<f64> = so.load.iter().map(|f| f.re).collect();
        let fi: Vec<f64> = so.load.iter().map(|f| f.im).collect();
        let (br, bi) = (l.solve_f64(&fr), l.solve_f64(&fi));
        let mut b_f = vec![c64::new(0.0, 0.0); 2 * n2];
        for i in 0..n2 {
            b_f[n2 + i] = c64::new(br[i], bi[i]);
        }
        Ok(Realization {
            a,
            b_u,
            b_f,
            moduli,
            ranks,
            coordinates,
            l,
            rt,
            n_q: n,
            host_damping: host,
        })
    }

    /// `2 n2`, the state dimension.
    pub fn n_states(&self) -> usize {
        self.a.nrows()
    }

    /// `n2`, the second-order coordinates (`q` and the dissipation coordinates).
    pub fn n_second_order(&self) -> usize {
        self.coordinates.len()
    }

    /// The state-space row that gives `c^T q` (a displacement-type output):
    /// `c^T R^-1 x1`, i.e. `R^-T c`, which is `R_q^-T c` on the rows of `q` and zero on
    /// the dissipation coordinates' (`R^T = [[R_q^T, Khat S], [0, -S]]`).
    pub fn displacement_row(&self, c: &[f64]) -> Vec<f64> {
        let (n, n2) = (self.n_q, self.n_second_order());
        let w = self.rt.solve_f64(&c[..n]);
        (0..2 * n2)
            .map(|i| if i < n { w[i] } else { 0.0 })
            .collect()
    }

    /// The state-space row that gives `c^T q'`: `c^T L^-T x2`, i.e. `L^-1 c`.
    pub fn velocity_row(&self, c: &[f64]) -> Vec<f64> {
        let n2 = self.n_second_order();
        let w = self.l.solve_f64(&c[..self.n_q]);
        (0..2 * n2)
            .map(|i| if i < n2 { 0.0 } else { w[i - n2] })
            .collect()
    }

    /// `q` of a (complex) state `x`: the rows of `q` in `R^-1 x1`, `R_q^-1` of its
    /// first `n_q` entries (`R` is block lower triangular).
    pub fn amplitudes(&self, x: &[c64]) -> Vec<c64> {
        let n = self.n_q;
        let solve = |part: fn(c64) -> f64| {
            let mut w: Vec<dd::Dd> = (0..n).map(|i| dd::Dd::of(part(x[i]))).collect();
            self.rt.solve_transposed(&mut w);
            w
        };
        let (re, im) = (solve(|v| v.re), solve(|v| v.im));
        (0..n).map(|i| c64::new(re[i].f64(), im[i].f64())).collect()
    }

    /// Kinetic-energy shares `(flexural, axial, dissipation)` of a state: its velocity
    /// part `x2 = L^T p'` is mass-normalized and, the mass matrix being block diagonal
    /// over these groups, splits the kinetic energy by coordinate.
    pub fn energy_shares(&self, x: &[c64]) -> (f64, f64, f64) {
        let n2 = self.n_second_order();
        let mut s = [0.0; 3];
        for (i, c) in self.coordinates.iter().enumerate() {
            let slot = match c {
                Coordinate::Flexural => 0,
                Coordinate::Axial(_) => 1,
                Coordinate::Dissipation(_) => 2,
            };
            s[slot] += x[n2 + i].norm_sqr();
        }
        let t = s.iter().sum::<f64>().max(f64::MIN_POSITIVE);
        (s[0] / t, s[1] / t, s[2] / t)
    }

    /// The transfer `[q per volt on each patch | q per load]` at a complex `s`, by a
    /// dense solve of `(s I - A) x = B` (a check of the realization; allocates).
    pub fn transfer(&self, s: c64) -> Mat<c64> {
        let ns = self.n_states();
        let np = self.b_u.ncols();
        let m = Mat::from_fn(ns, ns, |i, j| {
            let d = if i == j { s } else { c64::new(0.0, 0.0) };
            d - self.a[(i, j)]
        });
        let rhs = Mat::from_fn(ns, np + 1, |i, j| {
            if j < np {
                c64::new(self.b_u[(i, j)], 0.0)
            } else {
                self.b_f[i]
            }
        });
        let x = m.partial_piv_lu().solve(&rhs);
        let cols: Vec<Vec<c64>> = (0..=np)
            .map(|j| self.amplitudes(&(0..ns).map(|r| x[(r, j)]).collect::<Vec<_>>()))
            .collect();
        Mat::from_fn(self.n_q, np + 1, |i, j| cols[j][i])
    }
}

/// Double-double arithmetic (`hi + lo`, about 32 digits) for the energy coordinates'
/// factors: the Cholesky factors of the banded mass and static stiffness and the
/// triangular solves with them. In double, the Cholesky backward error
/// `eps sqrt(K_ii K_jj)` of the element stiffness (nodal Hermite and bubble dofs: the
/// lowest mode is a sum of large cancelling terms) moved the transfer near the first
/// resonance by 2.3e-9 at 48 elements of order 8 (1.4e-10 at 24: about the mesh's
/// fourth power); factored in double-double and rounded once, `A`'s entries are
/// correct to a rounding and the transfer to 5e-11 there (`tests/elements.rs`).
mod dd {
    use faer::Mat;

    /// `hi + lo`, `|lo| <= ulp(hi) / 2`.
    #[derive(Clone, Copy, Debug, Default, PartialEq)]
    pub struct Dd(pub f64, pub f64);

    #[inline(always)]
    fn two_sum(a: f64, b: f64) -> Dd {
        let s = a + b;
        let bb = s - a;
        Dd(s, (a - (s - bb)) + (b - bb))
    }

    /// `a b - p` exactly (Dekker's splitting): `f64::mul_add` is a library call where
    /// the build does not enable FMA, many times slower than these few products.
    #[inline(always)]
    fn two_prod_error(a: f64, b: f64, p: f64) -> f64 {
        const SPLIT: f64 = 134_217_729.0; // 2^27 + 1
        let split = |x: f64| {
            let t = SPLIT * x;
            let hi = t - (t - x);
            (hi, x - hi)
        };
        let (ah, al) = split(a);
        let (bh, bl) = split(b);
        ((ah * bh - p) + ah * bl + al * bh) + al * bl
    }

    #[inline(always)]
    fn quick(s: f64, e: f64) -> Dd {
        let h = s + e;
        Dd(h, e - (h - s))
    }

    impl Dd {
        pub fn of(a: f64) -> Dd {
            Dd(a, 0.0)
        }
        pub fn add(self, o: Dd) -> Dd {
            let s = two_sum(self.0, o.0);
            let t = two_sum(self.1, o.1);
            let s = quick(s.0, s.1 + t.0);
            quick(s.0, s.1 + t.1)
        }
        pub fn sub(self, o: Dd) -> Dd {
            self.add(Dd(-o.0, -o.1))
        }
        pub fn mul(self, o: Dd) -> Dd {
            let p = self.0 * o.0;
            let e = two_prod_error(self.0, o.0, p);
            quick(p, e + (self.0 * o.1 + self.1 * o.0))
        }
        pub fn div(self, o: Dd) -> Dd {
            let q1 = self.0 / o.0;
            let r = self.sub(o.mul(Dd::of(q1)));
            let q2 = r.0 / o.0;
            let r = r.sub(o.mul(Dd::of(q2)));
            let q3 = r.0 / o.0;
            quick(q1, q2).add(Dd::of(q3))
        }
        pub fn sqrt(self) -> Dd {
            let s = self.0.sqrt();
            let r = self.sub(Dd::of(s).mul(Dd::of(s)));
            quick(s, r.0 / (2.0 * s))
        }
        pub fn f64(self) -> f64 {
            self.0 + self.1
        }
    }

    /// Below this share of a right-hand side's largest entry a solution entry is set
    /// to zero: the inverse of a banded factor decays exponentially away from the band,
    /// and its entries would otherwise reach the subnormal range, where every
    /// operation is two orders of magnitude slower (34 ms instead of 1 ms for `N` on
    /// the default elements). 1e-200 is far below any effect on a double result.
    fn flush_floor(b: &[Dd]) -> f64 {
        1e-200 * b.iter().fold(0.0f64, |m, x| m.max(x.0.abs()))
    }

    /// A lower triangular `n x n` factor, row-major, with each row's first nonzero
    /// column (its envelope: the banded matrices keep it).
    #[derive(Clone, Debug)]
    pub struct Lower {
        pub n: usize,
        pub first: Vec<usize>,
        pub v: Vec<Dd>,
    }

    impl Lower {
        pub fn at(&self, i: usize, j: usize) -> Dd {
            self.v[i * self.n + j]
        }

        /// The Cholesky factor `L` of the symmetric `a` (lower triangle read), over its
        /// envelope; `None` if not positive definite.
        pub fn cholesky(a: &Mat<f64>) -> Option<Lower> {
            let n = a.nrows();
            let first: Vec<usize> = (0..n)
                .map(|i| (0..=i).find(|&j| a[(i, j)] != 0.0).unwrap_or(i))
                .collect();
            let mut v = vec![Dd::default(); n * n];
            for i in 0..n {
                for j in first[i]..=i {
                    let mut s = Dd::of(a[(i, j)]);
                    for k in first[i].max(first[j])..j {
                        s = s.sub(v[i * n + k].mul(v[j * n + k]));
                    }
                    v[i * n + j] = if i == j {
                        // Not positive (or NaN): not definite.
                        if s.0.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
                            return None;
                        }
                        s.sqrt()
                    } else {
                        s.div(v[j * n + j])
                    };
                }
            }
            Some(Lower { n, first, v })
        }

        /// `b <- L^-1 b`.
        pub fn solve(&self, b: &mut [Dd]) {
            let n = self.n;
            let start = b.iter().position(|x| x.0 != 0.0).unwrap_or(n);
            let floor = flush_floor(b);
            for i in start..n {
                let lo = self.first[i].max(start);
                let row = &self.v[i * n + lo..i * n + i];
                let s = row
                    .iter()
                    .zip(&b[lo..i])
                    .fold(b[i], |s, (l, x)| s.sub(l.mul(*x)));
                let x = s.div(self.v[i * n + i]);
                b[i] = if x.0.abs() < floor { Dd::default() } else { x };
            }
        }

        /// `b <- L^-T b`.
        pub fn solve_transposed(&self, b: &mut [Dd]) {
            let n = self.n;
            let floor = flush_floor(b);
            for i in (0..n).rev() {
                let x = b[i].div(self.v[i * n + i]);
                let x = if x.0.abs() < floor { Dd::default() } else { x };
                b[i] = x;
                let lo = self.first[i];
                for (bk, l) in b[lo..i].iter_mut().zip(&self.v[i * n + lo..i * n + i]) {
                    *bk = bk.sub(l.mul(x));
                }
            }
        }

        /// `L^-1 b` of a double `b` (its first `b.len()` rows), rounded.
        pub fn solve_f64(&self, b: &[f64]) -> Vec<f64> {
            let mut x: Vec<Dd> = (0..self.n)
                .map(|i| Dd::of(b.get(i).copied().unwrap_or(0.0)))
                .collect();
            self.solve(&mut x);
            x.iter().map(|v| v.f64()).collect()
        }

        /// `L` rounded to double.
        pub fn rounded(&self) -> Mat<f64> {
            Mat::from_fn(self.n, self.n, |i, j| {
                if j <= i {
                    self.v[i * self.n + j].f64()
                } else {
                    0.0
                }
            })
        }
    }
}
