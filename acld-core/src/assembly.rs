//! The frequency-independent matrices of Eqs. 12-14 (`docs/model.md` section 5), built once per layout.
//!
//! Unknowns `q`: the `N5` flexural amplitudes `W_m`, then for each patch its `N3`
//! axial amplitudes `U_{k,i}` and its rigid amplitude `C_k`; under the layerwise
//! kinematics (`docs/model.md` section 14) then the `N5` host axial amplitudes `B_j`
//! of [`AxialShapes`]. Dynamics:
//! `[K_e + sum_k G_k(omega) K_G^k + j eta_b K_b - omega^2 M] q = f_ext + sum_k V_k g_k`.

use crate::acoustics::{RadiationWorkspace, Radiator};
use crate::error::Result;
use crate::fe::FiniteElements;
use crate::layout::{Discretization, Kinematics, Layout, Method, Patch};
use crate::modes::{AxialShapes, ModeShapes};
use crate::quadrature::composite;
use crate::viscoelastic::{ModulusModel, ShearModulus};
use faer::Mat;
use num_complex::Complex64 as c64;
use std::f64::consts::PI;
use std::sync::Arc;

/// Gauss-Legendre order per panel; panels are sized so that each spans at most
/// 2 rad of the fastest mode shape, so that products span at most 4 rad. Ten points
/// integrate `cos` and `exp` over 4 rad to 1e-16 relative (eight: 1e-13); the test
/// `quadrature_order_is_converged` compares against 16 points.
const PANEL_ORDER: usize = 10;

/// The host beam's integrals over `0..1` (Eqs. 5a, 6a, 7): its bending stiffness,
/// mass and load on the flexural block. They do not depend on the patches, so a
/// layout search builds them once per beam and passes them to [`Model::with_host`].
#[derive(Clone, Debug)]
pub struct HostIntegrals {
    /// What they were built from (a layout fits when these are equal).
    beam: crate::layout::Beam,
    excitation: crate::layout::Excitation,
    n5: usize,
    order: usize,
    modes: ModeShapes,
    /// `K_b`, `M` (host share) and `f_ext` on the flexural block, row-major.
    bending: Vec<f64>,
    mass: Vec<f64>,
    load: Vec<c64>,
}

impl HostIntegrals {
    /// The host integrals of `layout`'s beam, load and flexural modes.
    pub fn new(layout: &Layout) -> HostIntegrals {
        HostIntegrals::with_order(layout, PANEL_ORDER)
    }

    fn with_order(layout: &Layout, order: usize) -> HostIntegrals {
        let s = layout.scenario();
        let beam = &s.beam;
        let n5 = s.modes.flexural;
        let modes = ModeShapes::new(beam.boundary, n5);
        let (a, b) = (beam.length, beam.width);
        let d_b = beam.youngs_modulus * beam.thickness.powi(3) / 12.0;
        let beta_max = modes.beta(n5 - 1);
        let mut bending = vec![0.0; n5 * n5];
        let mut mass = vec![0.0; n5 * n5];
        let mut load = vec![c64::new(0.0, 0.0); n5];
        let mut shape = vec![[0.0; 3]; n5];
        let (xs, ws) = composite(0.0, 1.0, panels(1.0, beta_max), order);
        for (&xi, &w) in xs.iter().zip(&ws) {
            fill_shapes(&modes, xi, &mut shape);
            for m in 0..n5 {
                load[m] += w * b * a * s.excitation.pressure * shape[m][0];
                for n in 0..n5 {
                    bending[m * n5 + n] += w * b * d_b / a.powi(3) * shape[m][2] * shape[n][2];
                    mass[m * n5 + n] +=
                        w * b * beam.density * beam.thickness * a * shape[m][0] * shape[n][0];
                }
            }
        }
        for pf in &s.excitation.point_forces {
            fill_shapes(&modes, pf.at, &mut shape);
            let f = c64::from_polar(pf.force, pf.phase_deg.to_radians());
            for m in 0..n5 {
                load[m] += f * shape[m][0];
            }
        }
        HostIntegrals {
            beam: beam.clone(),
            excitation: s.excitation.clone(),
            n5,
            order,
            modes,
            bending,
            mass,
            load,
        }
    }

    /// Whether these are the host integrals of `layout` (same beam, load and `N5`).
    pub fn fits(&self, layout: &Layout) -> bool {
        let s = layout.scenario();
        self.n5 == s.modes.flexural && self.beam == s.beam && self.excitation == s.excitation
    }
}

/// Derived constants of one patch (Eq. 2 and `docs/model.md` section 2).
#[derive(Clone, Debug)]
pub struct PatchConstants {
    /// `x1` (m).
    pub x1: f64,
    /// `x2` (m).
    pub x2: f64,
    /// `c1 = A_c / A_b`.
    pub c1: f64,
    /// `alpha = 1 + (h_b + h_c) / (2 h_v)` (Eq. 2).
    pub alpha: f64,
    /// `b A_c d31 / h_c` (N/V): the control force per volt per unit of `int Q'`.
    pub force_per_volt: f64,
}

/// The assembled model: every matrix that does not change with frequency.
#[derive(Debug, Clone)]
pub struct Model {
    layout: Layout,
    modes: ModeShapes,
    n5: usize,
    n3: usize,
    /// Host axial modes (layerwise kinematics with patches; 0 otherwise).
    nb: usize,
    n_dof: usize,
    patch: Vec<PatchConstants>,
    moduli: Vec<ModulusModel>,
    /// `a_T` of each patch's modulus at its temperature (1 without a shift).
    shift_factors: Vec<f64>,
    /// `M`.
    pub(crate) mass: Mat<f64>,
    /// `K_e` (host bending, patch bending, axial).
    pub(crate) stiffness: Mat<f64>,
    /// `K_G^k`, one per patch, full size.
    pub(crate) shear: Vec<Mat<f64>>,
    /// `K_b` (host bending), full size, flexural block only.
    pub(crate) bending: Mat<f64>,
    /// Host-beam mass, flexural block (`N5 x N5`), for the kinetic energy.
    pub(crate) host_mass: Mat<f64>,
    /// `f_ext`.
    pub(crate) load: Vec<c64>,
    /// `g_k` (per volt), one per patch.
    pub(crate) control: Vec<Vec<f64>>,
    radiator: Radiator,
    /// The same matrices laid out for the per-frequency hot path ([`Model::respond`]).
    pub(crate) hot: HotPath,
    /// With `[discretization] method = "elements"`: the finite elements that
    /// answer every per-frequency measure instead of the assumed modes.
    pub(crate) elements: Option<Arc<FiniteElements>>,
}

/// The matrices that [`Model::respond`] reads, laid out for it: the constant part
/// of `[Z | g_1 .. g_n f_ext]` and `M` as split rows padded to the row stride of
/// [`crate::response`] (so that assembly is one fused pass over whole SIMD lanes),
/// and the nonzero blocks of `K_G^k` (the flexural rows and patch `k`'s rows) and
/// of `K_b` (the flexural block), row-major.
#[derive(Debug, Clone)]
pub(crate) struct HotPath {
    /// Row stride of the split rows (`n + cols` rounded up to whole lanes).
    pub(crate) width: usize,
    /// `Re [K_e | g_1 .. g_n Re f_ext]`, `n x width`, zero padded.
    pub(crate) base_re: Vec<f64>,
    /// `Im [j eta_b K_b | 0 .. 0 Im f_ext]`, `n x width`, zero padded.
    pub(crate) base_im: Vec<f64>,
    /// `M`, `n x width`, zero beyond column `n`.
    pub(crate) mass: Vec<f64>,
    /// `K_b` on the flexural block, `N5 x N5`, row-major.
    pub(crate) bending: Vec<f64>,
    /// `K_G^k` on its rows `[0, N5) ++ [off_k, off_k + N3 + 1)`, `s x s` with
    /// `s = N5 + N3 + 1`, row-major.
    pub(crate) shear: Vec<Vec<f64>>,
    /// Row of `q` for each compact index, per patch.
    pub(crate) shear_rows: Vec<Vec<usize>>,
    /// For a beam without patches whose stiffness is its bending stiffness, the
    /// modal basis that diagonalizes `Z = (1 + j eta_b) K_b - omega^2 M`.
    pub(crate) modal: Option<ModalBasis>,
    /// With patches, the arrow structure of `Z` for the patch-first elimination.
    pub(crate) arrow: Option<Arrow>,
}

/// `Z` is an arrow: the patches couple only to the flexural rows, through
/// `G_k K_G^k`, and each patch's own block is diagonal (orthogonal cosines).
/// [`Model::respond`] eliminates the patch unknowns first, by their diagonal,
/// and factors only the `N5 x N5` flexural Schur complement.
#[derive(Debug, Clone)]
pub(crate) struct Arrow {
    /// Row stride of the flexural rows `[S | rhs]` (`N5 + cols`, whole lanes).
    pub(crate) width: usize,
    /// `Re [K_e | 0 .. 0 Re f_ext]` on the flexural rows, `N5 x width`.
    pub(crate) base_re: Vec<f64>,
    /// `Im [j eta_b K_b | 0 .. 0 Im f_ext]` on the flexural rows.
    pub(crate) base_im: Vec<f64>,
    /// `M` on the flexural rows, `N5 x width`.
    pub(crate) mass: Vec<f64>,
    /// Per patch, `K_G^k` on the flexural block, `N5 x N5`.
    pub(crate) shear_ww: Vec<Vec<f64>>,
    /// Per patch, the diagonals of `K_e`, `M` and `K_G^k` on its rows (`N3 + 1` each).
    pub(crate) diag_stiffness: Vec<Vec<f64>>,
    pub(crate) diag_mass: Vec<Vec<f64>>,
    pub(crate) diag_shear: Vec<Vec<f64>>,
    /// Per patch, the coupling `K_G^k[patch rows, flexural rows]`, `(N3 + 1) x N5`.
    pub(crate) coupling: Vec<Vec<f64>>,
    /// The same by groups of 4 flexural columns: for each group `j`, the rows'
    /// entries `c_i[4j..4j + 4]` for every patch row `i` in turn (whole SIMD lanes
    /// for the Schur update; the columns beyond the last whole group are left out).
    pub(crate) coupling_lanes: Vec<Vec<f64>>,
    /// Per patch, whether `f_ext` has a share on its rows (it has not for loads on the host).
    pub(crate) load_on_patch: Vec<bool>,
    /// Per patch, the largest `|K_G^k|` coupling of each patch row (its column in `Z`).
    pub(crate) coupling_max: Vec<Vec<f64>>,
    /// Per patch, the right-hand sides on its rows: `g_k`, then `f_ext`.
    pub(crate) control: Vec<Vec<f64>>,
    pub(crate) load: Vec<Vec<c64>>,
}

/// `K Phi = M Phi Lambda`, `Phi^T M Phi = I`, and the load in modal coordinates.
#[derive(Debug, Clone)]
pub(crate) struct ModalBasis {
    /// `lambda_i` (rad^2/s^2).
    pub(crate) eigenvalues: Vec<f64>,
    /// `Phi`, row-major.
    pub(crate) shapes: Vec<f64>,
    /// `Phi^T f_ext`.
    pub(crate) load: Vec<c64>,
}

/// The frequency-independent inputs of [`HotPath::new`].
struct HotInputs<'a> {
    n5: usize,
    n3: usize,
    /// One past the last row of each patch's `K_G^k` block (its rows follow the
    /// flexural ones contiguously from the patch's first row).
    shear_end: &'a [usize],
    eta_b: f64,
    mass: &'a Mat<f64>,
    stiffness: &'a Mat<f64>,
    bending: &'a Mat<f64>,
    shear: &'a [Mat<f64>],
    control: &'a [Vec<f64>],
    load: &'a [c64],
}

impl HotPath {
    fn new(m: HotInputs<'_>) -> Self {
        let n = m.mass.nrows();
        let np = m.shear.len();
        let width = crate::response::row_stride(n, np + 1);
        let row_major = |a: &Mat<f64>, rows: &[usize]| {
            let mut v = Vec::with_capacity(rows.len() * rows.len());
            for &i in rows {
                for &j in rows {
                    v.push(a[(i, j)]);
                }
            }
            v
        };
        let flex: Vec<usize> = (0..m.n5).collect();
        let shear_rows: Vec<Vec<usize>> = (0..np)
            .map(|k| {
                let off = m.n5 + k * (m.n3 + 1);
                (0..m.n5).chain(off..m.shear_end[k]).collect()
            })
            .collect();
        let (base_re, base_im, mass) = padded_rows(&m, n, width);
        HotPath {
            width,
            base_re,
            base_im,
            mass,
            bending: row_major(m.bending, &flex),
            shear: m
                .shear
                .iter()
                .zip(&shear_rows)
                .map(|(kg, rows)| row_major(kg, rows))
                .collect(),
            shear_rows,
            modal: None,
            // The layerwise host axial rows couple every patch: no arrow.
            arrow: (np > 0 && n == m.n5 + np * (m.n3 + 1) && Arrow::holds(&m))
                .then(|| Arrow::new(&m)),
        }
    }
}

/// `Re [K_e | g_1 .. g_n f_ext]`, `Im [j eta_b K_b | 0 .. 0 f_ext]` and `[M | 0]` on
/// the leading `rows x rows` block, as split rows of stride `width`, zero padded.
fn padded_rows(m: &HotInputs<'_>, rows: usize, width: usize) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let np = m.shear.len();
    let (mut re, mut im, mut mass) = (
        vec![0.0; rows * width],
        vec![0.0; rows * width],
        vec![0.0; rows * width],
    );
    for i in 0..rows {
        let row = i * width;
        for j in 0..rows {
            re[row + j] = m.stiffness[(i, j)];
            im[row + j] = m.eta_b * m.bending[(i, j)];
            mass[row + j] = m.mass[(i, j)];
        }
        for (k, g) in m.control.iter().enumerate() {
            re[row + rows + k] = g[i];
        }
        re[row + rows + np] = m.load[i].re;
        im[row + rows + np] = m.load[i].im;
    }
    (re, im, mass)
}

impl Arrow {
    /// Whether `Z` has the arrow structure exactly: no mass or elastic coupling
    /// between flexural and patch rows or between patches, diagonal patch blocks,
    /// and `K_G^k` only on the flexural rows and patch `k`'s.
    fn holds(m: &HotInputs<'_>) -> bool {
        let (n5, p) = (m.n5, m.n3 + 1);
        let n = m.mass.nrows();
        let patch = |i: usize| (i >= n5).then(|| (i - n5) / p);
        (0..n).all(|i| {
            (0..n).all(|j| {
                let (pi, pj) = (patch(i), patch(j));
                let constant_zero = match (pi, pj) {
                    (None, None) => false,
                    _ => i != j,
                };
                let constant_ok = !constant_zero
                    || (m.mass[(i, j)] == 0.0
                        && m.stiffness[(i, j)] == 0.0
                        && m.bending[(i, j)] == 0.0);
                let shear_ok = m.shear.iter().enumerate().all(|(k, kg)| {
                    let inside = |q: Option<usize>| q.is_none_or(|q| q == k);
                    let zero =
                        !inside(pi) || !inside(pj) || (pi.is_some() && pj.is_some() && i != j);
                    !zero || kg[(i, j)] == 0.0
                });
                constant_ok && shear_ok
            })
        })
    }

    fn new(m: &HotInputs<'_>) -> Arrow {
        let (n5, p, np) = (m.n5, m.n3 + 1, m.shear.len());
        let width = crate::response::row_stride(n5, np + 1);
        // The flexural rows' share of g (zero: the piezo forces act on the axial rows).
        let (base_re, base_im, mass) = padded_rows(m, n5, width);
        let rows = |k: usize| n5 + k * p..n5 + (k + 1) * p;
        let diag = |a: &Mat<f64>, k: usize| rows(k).map(|i| a[(i, i)]).collect::<Vec<_>>();
        let coupling: Vec<Vec<f64>> = (0..np)
            .map(|k| {
                rows(k)
                    .flat_map(|i| (0..n5).map(move |j| (i, j)))
                    .map(|ij| m.shear[k][ij])
                    .collect()
            })
            .collect();
        let coupling_lanes = coupling
            .iter()
            .map(|c| {
                (0..n5 / 4)
                    .flat_map(|j| (0..p).flat_map(move |i| (0..4).map(move |q| (i, 4 * j + q))))
                    .map(|(i, col)| c[i * n5 + col])
                    .collect()
            })
            .collect();
        let load_on_patch = (0..np)
            .map(|k| rows(k).any(|i| m.load[i] != c64::new(0.0, 0.0)))
            .collect();
        Arrow {
            width,
            coupling_lanes,
            load_on_patch,
            base_re,
            base_im,
            mass,
            shear_ww: m
                .shear
                .iter()
                .map(|kg| {
                    (0..n5)
                        .flat_map(|i| (0..n5).map(move |j| (i, j)))
                        .map(|ij| kg[ij])
                        .collect()
                })
                .collect(),
            diag_stiffness: (0..np).map(|k| diag(m.stiffness, k)).collect(),
            diag_mass: (0..np).map(|k| diag(m.mass, k)).collect(),
            diag_shear: (0..np).map(|k| diag(&m.shear[k], k)).collect(),
            coupling_max: coupling
                .iter()
                .map(|c| {
                    c.chunks(n5)
                        .map(|r| r.iter().fold(0.0f64, |a, x| a.max(x.abs())))
                        .collect()
                })
                .collect(),
            coupling,
            control: (0..np)
                .map(|k| rows(k).map(|i| m.control[k][i]).collect())
                .collect(),
            load: (0..np)
                .map(|k| rows(k).map(|i| m.load[i]).collect())
                .collect(),
        }
    }
}

impl Model {
    /// Assembles the matrices of a validated layout.
    pub fn new(layout: &Layout) -> Result<Model> {
        Model::build(layout, None, PANEL_ORDER)
    }

    /// [`Model::new`] with the host integrals given (built once per beam for many
    /// layouts of its patches); the same model to round-off. Host integrals of
    /// another beam, load or `N5` are not used (they are built afresh).
    pub fn with_host(layout: &Layout, host: &HostIntegrals) -> Result<Model> {
        let host = Some(host).filter(|h| h.fits(layout) && h.order == PANEL_ORDER);
        Model::build(layout, host, PANEL_ORDER)
    }

    /// [`Model::new`] with `order` Gauss-Legendre points per panel (for the
    /// quadrature's convergence test).
    #[doc(hidden)]
    pub fn with_quadrature_order(layout: &Layout, order: usize) -> Result<Model> {
        Model::build(layout, None, order)
    }

    fn build(layout: &Layout, host: Option<&HostIntegrals>, order: usize) -> Result<Model> {
        let s = layout.scenario();
        let beam = &s.beam;
        let (n5, n3) = (s.modes.flexural, s.modes.longitudinal);
        let np = s.patches.len();
        // Layerwise: the host's axial field, N5 shapes over the whole beam, after the
        // patches' rows (none without patches: it would carry no load and no shear).
        let layerwise = beam.kinematics == Kinematics::Layerwise && np > 0;
        let nb = if layerwise { n5 } else { 0 };
        let hb_off = n5 + np * (n3 + 1);
        let n_dof = hb_off + nb;
        let axial = AxialShapes::new(beam.axial_fixed_ends().1, nb);
        let own;
        let host = match host {
            Some(h) => h,
            None => {
                own = HostIntegrals::with_order(layout, order);
                &own
            }
        };
        let modes = host.modes.clone();
        let (a, b) = (beam.length, beam.width);
        let a_b = beam.youngs_modulus * beam.thickness;
        let beta_max = modes.beta(n5 - 1);
        let k_axial = if nb > 0 {
            axial.wavenumber(nb - 1)
        } else {
            0.0
        };

        let mut mass = Mat::<f64>::zeros(n_dof, n_dof);
        let mut stiffness = Mat::<f64>::zeros(n_dof, n_dof);
        let mut bending = Mat::<f64>::zeros(n_dof, n_dof);
        let mut load = vec![c64::new(0.0, 0.0); n_dof];
        let mut shape = vec![[0.0; 3]; n5];

        // Host beam over 0..1 (Eqs. 5a, 6a, 7), from the host integrals.
        for m in 0..n5 {
            load[m] = host.load[m];
            for n in 0..n5 {
                bending[(m, n)] = host.bending[m * n5 + n];
                mass[(m, n)] = host.mass[m * n5 + n];
            }
        }
        let host_mass = Mat::from_fn(n5, n5, |i, j| mass[(i, j)]);
        for i in 0..n_dof {
            for j in 0..n_dof {
                stiffness[(i, j)] = bending[(i, j)];
            }
        }
        // Layerwise host axial: b A_b (u_b')^2 / 2 and b rho_b h_b u_b^2 / 2 over the
        // whole beam; the shapes are orthogonal, so both blocks are diagonal, in closed
        // form: int_0^a S_j^2 dx = a / 2, int_0^a (S_j')^2 dx = k_j^2 / (2 a).
        for j in 0..nb {
            let k = axial.wavenumber(j);
            mass[(hb_off + j, hb_off + j)] = b * beam.density * beam.thickness * a / 2.0;
            stiffness[(hb_off + j, hb_off + j)] = b * a_b * k * k / (2.0 * a);
        }

        let mut shear = Vec::with_capacity(np);
        let mut control = Vec::with_capacity(np);
        let mut patch = Vec::with_capacity(np);
        for (k, p) in s.patches.iter().enumerate() {
            let c = patch_constants(p, a, b, beam.thickness, a_b);
            let off = n5 + k * (n3 + 1);
            let (pv, pc) = (&p.viscoelastic, &p.piezo);
            let a_c = pc.youngs_modulus * pc.thickness;
            let d_c = pc.youngs_modulus * pc.thickness.powi(3) / 12.0;
            let len_xi = p.end - p.start;
            let len = a * len_xi;
            let kmax = beta_max.max(n3 as f64 * PI / len_xi).max(k_axial);
            let (xs, ws) = composite(p.start, p.end, panels(len_xi, kmax), order);
            // The sums over the quadrature points go into contiguous buffers (the
            // same products, added in the same order as entry-wise `Mat` updates)
            // and are scattered once: a layout's model is rebuilt per design cost.
            // Rows of `sv`: the N5 W's, this patch's N3 + 1, the host axial nb.
            let p1 = n5 + n3 + 1;
            let ns = p1 + nb;
            let idx = |r: usize| {
                if r < n5 {
                    r
                } else if r < p1 {
                    off + r - n5
                } else {
                    hb_off + r - p1
                }
            };
            let mut kl = vec![0.0; ns * ns];
            let mut stiff_ww = vec![0.0; n5 * n5];
            let mut mass_ww = vec![0.0; n5 * n5];
            for m in 0..n5 {
                for n in 0..n5 {
                    stiff_ww[m * n5 + n] = stiffness[(m, n)];
                    mass_ww[m * n5 + n] = mass[(m, n)];
                }
            }
            let mut mass_axial: Vec<f64> = (0..=n3).map(|i| mass[(off + i, off + i)]).collect();
            let mut stiff_axial: Vec<f64> =
                (0..=n3).map(|i| stiffness[(off + i, off + i)]).collect();
            // Patch DOFs: U_1..U_N3 then C; phi = axial shape, dphi = d/dx.
            let mut phi = vec![0.0; n3 + 1];
            let mut dphi = vec![0.0; n3 + 1];
            let mut sv = vec![0.0; ns];
            let mut s0 = vec![0.0; n5];
            let mut s2 = vec![0.0; n5];
            // Paper: the host moves as -c1 u_c under the patch; layerwise: its own field.
            let (axial_mass, axial_stiff) = if layerwise {
                (b * pc.density * pc.thickness, b * a_c)
            } else {
                (
                    b * (beam.density * beam.thickness * c.c1 * c.c1 + pc.density * pc.thickness),
                    b * (a_b * c.c1 * c.c1 + a_c),
                )
            };
            let layer_mass = pc.density * pc.thickness + pv.density * pv.thickness;
            for (&xi, &w) in xs.iter().zip(&ws) {
                fill_shapes(&modes, xi, &mut shape);
                let wx = w * a; // dx = a dxi
                for i in 0..n3 {
                    let th = (i + 1) as f64 * PI * (xi - p.start) / len_xi;
                    phi[i] = th.cos();
                    dphi[i] = -((i + 1) as f64 * PI / len) * th.sin();
                }
                phi[n3] = 1.0;
                dphi[n3] = 0.0;
                // Paper: gamma = (1 + c1) u_c / h_v + alpha w' (Eq. 1 with Eq. 10b);
                // layerwise: gamma = (u_c - u_b) / h_v + alpha w' (alpha = d / h_v).
                for m in 0..n5 {
                    sv[m] = c.alpha * shape[m][1] / a;
                    s0[m] = shape[m][0];
                    s2[m] = shape[m][2];
                }
                let uc_share = if layerwise { 1.0 } else { 1.0 + c.c1 };
                for i in 0..=n3 {
                    sv[n5 + i] = uc_share * phi[i] / pv.thickness;
                }
                for j in 0..nb {
                    sv[p1 + j] = -axial.eval(j, xi)[0] / pv.thickness;
                }
                let cs = w * b * d_c / a.powi(3);
                let cm = wx * b * layer_mass;
                for m in 0..n5 {
                    let (ks, km) = (cs * s2[m], cm * s0[m]);
                    let row_s = &mut stiff_ww[m * n5..(m + 1) * n5];
                    for (e, &sn) in row_s.iter_mut().zip(&s2) {
                        *e += ks * sn;
                    }
                    let row_m = &mut mass_ww[m * n5..(m + 1) * n5];
                    for (e, &sn) in row_m.iter_mut().zip(&s0) {
                        *e += km * sn;
                    }
                }
                // The cosines and the constant are orthogonal on the patch: the axial
                // blocks are diagonal, exactly (quadrature would leave 1e-15 noise),
                // which the response's patch-first elimination relies on.
                for i in 0..=n3 {
                    mass_axial[i] += wx * axial_mass * phi[i] * phi[i];
                    stiff_axial[i] += wx * axial_stiff * dphi[i] * dphi[i];
                }
                // K_G^k = int b h_v s s^T dx over the W rows and this patch's rows
                // (diagonal on the patch's rows, by the same orthogonality).
                let ck = wx * b * pv.thickness;
                for r in 0..ns {
                    let kr = ck * sv[r];
                    let row = &mut kl[r * ns..(r + 1) * ns];
                    if (n5..p1).contains(&r) {
                        for (e, &sq) in row[..n5].iter_mut().zip(&sv[..n5]) {
                            *e += kr * sq;
                        }
                        row[r] += kr * sv[r];
                        for (e, &sq) in row[p1..].iter_mut().zip(&sv[p1..]) {
                            *e += kr * sq;
                        }
                    } else {
                        for (e, &sq) in row.iter_mut().zip(&sv) {
                            *e += kr * sq;
                        }
                    }
                }
            }
            for m in 0..n5 {
                for n in 0..n5 {
                    stiffness[(m, n)] = stiff_ww[m * n5 + n];
                    mass[(m, n)] = mass_ww[m * n5 + n];
                }
            }
            for i in 0..=n3 {
                mass[(off + i, off + i)] = mass_axial[i];
                stiffness[(off + i, off + i)] = stiff_axial[i];
            }
            let mut kg = Mat::<f64>::zeros(n_dof, n_dof);
            for r in 0..ns {
                for q in 0..ns {
                    kg[(idx(r), idx(q))] = kl[r * ns + q];
                }
            }
            // g_k: b A_c (d31/h_c) int Q_i' dx = b A_c (d31/h_c) (cos(i pi) - 1) (Eq. 14).
            let mut g = vec![0.0; n_dof];
            for i in 0..n3 {
                g[off + i] = c.force_per_volt * (((i + 1) as f64 * PI).cos() - 1.0);
            }
            shear.push(kg);
            control.push(g);
            patch.push(c);
        }
        symmetrize(&mut mass);
        symmetrize(&mut stiffness);
        symmetrize(&mut bending);
        for kg in &mut shear {
            symmetrize(kg);
        }
        let radiator = Radiator::new(a, b, &modes, s.air);
        let shear_end: Vec<usize> = (0..np)
            .map(|k| {
                if layerwise {
                    n_dof
                } else {
                    n5 + (k + 1) * (n3 + 1)
                }
            })
            .collect();
        let hot = HotPath::new(HotInputs {
            n5,
            n3,
            shear_end: &shear_end,
            eta_b: beam.loss_factor,
            mass: &mass,
            stiffness: &stiffness,
            bending: &bending,
            shear: &shear,
            control: &control,
            load: &load,
        });
        Ok(Model {
            hot,
            layout: layout.clone(),
            modes,
            n5,
            n3,
            nb,
            n_dof,
            patch,
            moduli: s
                .patches
                .iter()
                .map(|p| p.viscoelastic.modulus.clone())
                .collect(),
            shift_factors: s
                .patches
                .iter()
                .enumerate()
                .map(|(k, p)| {
                    p.viscoelastic
                        .modulus
                        .shift_factor(s.patch_temperature_c(k), "temperature_c")
                })
                .collect::<Result<_>>()?,
            mass,
            stiffness,
            shear,
            bending,
            host_mass: symmetrized(host_mass),
            load,
            control,
            radiator,
            elements: match s.discretization.method {
                Method::Modes => None,
                Method::Elements => Some(Arc::new(FiniteElements::new(
                    layout,
                    s.discretization.elements,
                )?)),
            },
        }
        .with_modal_basis())
    }

    /// This model on `elements` finite elements of its order, the count pinned
    /// (`follow_frequency = false`): the same as [`Model::new`] of that layout, with
    /// the assumed-mode matrices (which no element count changes) copied rather
    /// than assembled again, and only the elements built. For the mesh levels of a
    /// count that follows the frequency (one model per level a band needs).
    pub fn with_element_count(&self, elements: usize) -> Result<Model> {
        let mut s = self.layout.scenario().clone();
        s.discretization.method = Method::Elements;
        s.discretization.elements = elements;
        s.discretization.follow_frequency = false;
        let layout = Layout::new(s)?;
        let fe = FiniteElements::new(&layout, elements)?;
        let mut m = self.clone();
        m.layout = layout;
        m.elements = Some(Arc::new(fe));
        Ok(m)
    }

    /// The discretization every per-frequency measure uses (the scenario's
    /// `[discretization]`).
    pub fn discretization(&self) -> Discretization {
        self.layout.scenario().discretization
    }

    /// The finite elements, with `method = "elements"`.
    pub fn elements(&self) -> Option<&FiniteElements> {
        self.elements.as_deref()
    }

    /// A workspace for [`Model::prepare_radiation`] and [`Model::sound_power`].
    pub fn radiation_workspace(&self) -> RadiationWorkspace {
        match &self.elements {
            None => self.radiator.workspace(),
            Some(fe) => fe.radiator().workspace_for(fe.n_dof()),
        }
    }

    /// The far-field tables of the discretization's basis at `omega` (rad/s).
    pub fn prepare_radiation(&self, omega: f64, ws: &mut RadiationWorkspace) {
        match &self.elements {
            None => self.radiator.prepare(omega, ws),
            Some(fe) => fe
                .radiator()
                .prepare_with(omega, ws, |kappa, row| fe.fourier_row(kappa, row)),
        }
    }

    /// Radiated sound power (W, Eq. 25) of the amplitudes `q` (all of them, length
    /// [`Model::n_dof`]) at the frequency of the last [`Model::prepare_radiation`].
    pub fn sound_power(&self, ws: &RadiationWorkspace, q: &[c64]) -> f64 {
        match &self.elements {
            None => self.radiator.sound_power(ws, &q[..self.n5]),
            Some(fe) => fe.radiator().sound_power(ws, q),
        }
    }

    /// Sets the modal basis of a bare beam (no patch, `K_e = K_b`), for which the
    /// dynamic stiffness is diagonal in the undamped modes: then [`Model::respond`]
    /// costs `O(n^2)` instead of an LU.
    fn with_modal_basis(mut self) -> Model {
        if self.n_patches() > 0 || self.stiffness != self.bending {
            return self;
        }
        // Without patches K does not depend on omega; an eigen failure keeps the LU path.
        if let Ok((eigenvalues, phi)) = self.undamped_eigen(0.0) {
            let n = self.n_dof;
            let shapes = (0..n)
                .flat_map(|i| (0..n).map(move |j| (i, j)))
                .map(|(i, j)| phi[(i, j)])
                .collect();
            let load = (0..n)
                .map(|j| (0..n).map(|i| self.load[i] * phi[(i, j)]).sum())
                .collect();
            self.hot.modal = Some(ModalBasis {
                eigenvalues,
                shapes,
                load,
            });
        }
        self
    }

    /// The validated layout this model was built from.
    pub fn layout(&self) -> &Layout {
        &self.layout
    }
    /// The flexural mode shapes.
    pub fn modes(&self) -> &ModeShapes {
        &self.modes
    }
    /// `N5` (of the assumed modes; the finite elements' `w` dofs are not a
    /// leading block of `q`: use [`Model::sound_power`] rather than a slice).
    pub fn n_flexural(&self) -> usize {
        self.n5
    }
    /// `N3`.
    pub fn n_longitudinal(&self) -> usize {
        self.n3
    }
    /// Number of patches.
    pub fn n_patches(&self) -> usize {
        self.patch.len()
    }
    /// The kinematics of the host's axial displacement.
    pub fn kinematics(&self) -> Kinematics {
        self.layout.beam().kinematics
    }
    /// Number of host axial amplitudes `B_j` (layerwise kinematics with patches:
    /// `N5`; otherwise 0).
    pub fn n_host_axial(&self) -> usize {
        self.nb
    }
    /// Index of the host axial amplitude `B_j` (0-based `j`) in `q`.
    pub fn host_axial_index(&self, j: usize) -> usize {
        self.n5 + self.patch.len() * (self.n3 + 1) + j
    }
    /// Length of `q`: `N5 + n (N3 + 1)`, plus `N5` host axial amplitudes under the
    /// layerwise kinematics; or the finite elements' dof count.
    pub fn n_dof(&self) -> usize {
        match &self.elements {
            None => self.n_dof,
            Some(fe) => fe.n_dof(),
        }
    }
    /// Length of the assumed-mode `q` (see [`Model::n_dof`]), whatever the discretization.
    pub(crate) fn n_modal_dof(&self) -> usize {
        self.n_dof
    }
    /// Derived constants per patch.
    pub fn patch_constants(&self) -> &[PatchConstants] {
        &self.patch
    }
    /// Index of `U_{k,i}` (0-based `i`) in `q`.
    pub fn axial_index(&self, patch: usize, i: usize) -> usize {
        self.n5 + patch * (self.n3 + 1) + i
    }
    /// Index of `C_k` in `q`.
    pub fn rigid_index(&self, patch: usize) -> usize {
        self.n5 + patch * (self.n3 + 1) + self.n3
    }
    /// Shear modulus of each patch at `omega` (Pa), each at its temperature (the
    /// reduced frequency `omega a_T`). A table outside its range holds its end values
    /// here; [`Model::try_moduli_into`] refuses instead.
    pub fn moduli_at(&self, omega: f64) -> impl Iterator<Item = c64> + '_ {
        self.moduli
            .iter()
            .zip(&self.shift_factors)
            .map(move |(m, a)| m.modulus(omega * a))
    }

    /// Shear modulus of each patch at `omega` (Pa) into `out`, or why not (a table
    /// outside its range). Allocates nothing.
    pub fn try_moduli_into(&self, omega: f64, out: &mut [c64]) -> Result<()> {
        for ((g, m), a) in out.iter_mut().zip(&self.moduli).zip(&self.shift_factors) {
            *g = m.try_modulus(omega * a)?;
        }
        Ok(())
    }

    /// `a_T` of each patch's modulus at its temperature (1 without a shift law).
    pub fn shift_factors(&self) -> &[f64] {
        &self.shift_factors
    }
    /// The mass matrix `M` (this and the matrix accessors below are the
    /// assumed modes', whatever the discretization).
    pub fn mass(&self) -> &Mat<f64> {
        &self.mass
    }
    /// The elastic stiffness `K_e` (without the viscoelastic shear).
    pub fn stiffness(&self) -> &Mat<f64> {
        &self.stiffness
    }
    /// The shear stiffness per unit modulus `K_G^k` of each patch.
    pub fn shear(&self) -> &[Mat<f64>] {
        &self.shear
    }
    /// Host bending stiffness `K_b` (full size).
    pub fn bending(&self) -> &Mat<f64> {
        &self.bending
    }
    /// External load `f_ext` (of the discretization in use).
    pub fn load(&self) -> &[c64] {
        match &self.elements {
            None => &self.load,
            Some(fe) => &fe.load,
        }
    }
    /// Control force per volt `g_k` of each patch.
    pub fn control_forces(&self) -> &[Vec<f64>] {
        &self.control
    }
    /// The sound-power radiator of this beam.
    pub fn radiator(&self) -> &Radiator {
        &self.radiator
    }
    /// Host structural loss factor `eta_b`.
    pub fn host_loss_factor(&self) -> f64 {
        self.layout.beam().loss_factor
    }
}

fn patch_constants(p: &Patch, a: f64, b: f64, h_b: f64, a_b: f64) -> PatchConstants {
    let (hv, hc) = (p.viscoelastic.thickness, p.piezo.thickness);
    let a_c = p.piezo.youngs_modulus * hc;
    PatchConstants {
        x1: a * p.start,
        x2: a * p.end,
        c1: a_c / a_b,
        alpha: 1.0 + (h_b + hc) / (2.0 * hv),
        force_per_volt: b * a_c * p.piezo.d31 / hc,
    }
}

/// Panels of at most 2 rad of the fastest shape, and one more for margin.
fn panels(len_xi: f64, k_max: f64) -> usize {
    (len_xi * k_max / 2.0).ceil() as usize + 1
}

fn fill_shapes(modes: &ModeShapes, xi: f64, out: &mut [[f64; 3]]) {
    for (m, o) in out.iter_mut().enumerate() {
        *o = modes.eval(m, xi);
    }
}

/// Makes `m` exactly symmetric: each off-diagonal pair becomes its mean.
pub(crate) fn symmetrize(m: &mut Mat<f64>) {
    let n = m.nrows();
    for i in 0..n {
        for j in 0..i {
            let v = 0.5 * (m[(i, j)] + m[(j, i)]);
            m[(i, j)] = v;
            m[(j, i)] = v;
        }
    }
}

fn symmetrized(mut m: Mat<f64>) -> Mat<f64> {
    symmetrize(&mut m);
    m
}
