//! Finite elements of the same energies (MODEL.md section 3): the second
//! discretization beside the assumed modes of [`crate::assembly`].
//!
//! - `w`: Hermite cubic elements over the whole beam (nodal `w` and `w' = dw/dx`);
//! - `u_c^k`: quadratic Lagrange elements on patch `k` (end nodes shared, one
//!   midpoint node per element), free at the patch ends (the natural condition);
//! - under the layerwise kinematics (`docs/model.md` section 14), `u_b`: quadratic
//!   Lagrange elements over the whole beam, removed where the host is axially fixed;
//! - patch ends and point-force positions are nodes (a point force within a
//!   twentieth of an element, or 1e-3, of another node is not: its load is the shape
//!   functions at its position; patch ends within [`BREAKPOINT_MERGE`] of each
//!   other or of a beam end are one node); the essential conditions of
//!   the boundary (`w = 0` at a support, `w = w' = 0` at a clamp) remove dofs;
//! - integrals by 4-point Gauss-Legendre per element, exact for every product of
//!   these polynomials.
//!
//! Dofs are numbered by position (per node `w`, `w'`, the patch's `u` at the
//! node, then the element's midpoint `u`), so every matrix is banded with a
//! half-bandwidth of 6 or 7; [`Band`] stores them and [`band_solve`] factors the
//! dynamic stiffness with partial pivoting inside the band.
//!
//! The objects are those of Eqs. 12-14: `M`, `K_e`, `K_G^k`, `K_b`, `g_k`, `f_ext`,
//! and the host's mass for the kinetic energy.

use crate::acoustics::Radiator;
use crate::control::ControlProblem;
use crate::error::{AcldError, Result};
use crate::fe_frequency::Skyline;
use crate::layout::{Kinematics, Layout};
use crate::modes::{Boundary, ModeShapes};
use crate::quadrature::GaussLegendre;
use crate::viscoelastic::{ModulusModel, ShearModulus};
use faer::Mat;
use num_complex::Complex64 as c64;

use std::f64::consts::PI;

/// The far-field transforms of `w` (closed form per element).
#[path = "fe_acoustics.rs"]
mod far_field;

/// Gauss points per element for the matrices at order 3 (exact to degree 7);
/// `order + 1` above.
const ELEMENT_ORDER: usize = 4;

/// Largest element order accepted (`[discretization] order`).
pub const MAX_ORDER: usize = 8;

/// Breakpoints closer than this (in xi) are merged into one node.
const NODE_MERGE: f64 = 1e-12;

/// A real banded matrix, `(i, j)` stored when `|i - j| <= half`.
#[derive(Clone, Debug, PartialEq)]
pub struct Band {
    n: usize,
    half: usize,
    data: Vec<f64>,
}

impl Band {
    fn zeros(n: usize, half: usize) -> Band {
        Band {
            n,
            half,
            data: vec![0.0; n * (2 * half + 1)],
        }
    }
    /// Order `n`.
    pub fn n(&self) -> usize {
        self.n
    }
    /// Half-bandwidth.
    pub fn half(&self) -> usize {
        self.half
    }
    /// Entry `(i, j)` (zero outside the band).
    pub fn get(&self, i: usize, j: usize) -> f64 {
        if i.abs_diff(j) > self.half {
            0.0
        } else {
            self.data[i * (2 * self.half + 1) + j + self.half - i]
        }
    }
    fn add(&mut self, i: usize, j: usize, v: f64) {
        debug_assert!(i.abs_diff(j) <= self.half);
        self.data[i * (2 * self.half + 1) + j + self.half - i] += v;
    }
    /// The columns of row `i` stored: `lo..hi`.
    fn row_range(&self, i: usize) -> std::ops::Range<usize> {
        i.saturating_sub(self.half)..(i + self.half + 1).min(self.n)
    }
    /// The dense matrix.
    pub fn to_dense(&self) -> Mat<f64> {
        Mat::from_fn(self.n, self.n, |i, j| self.get(i, j))
    }
    /// `x^H K x` for real symmetric `K`.
    pub fn form(&self, x: &[c64]) -> f64 {
        let mut s = 0.0;
        for (i, xi) in x.iter().enumerate() {
            let mut r = c64::new(0.0, 0.0);
            for j in self.row_range(i) {
                r += self.get(i, j) * x[j];
            }
            s += (xi.conj() * r).re;
        }
        s
    }
    /// `y^H K x`.
    pub fn bilinear(&self, y: &[c64], x: &[c64]) -> c64 {
        let mut s = c64::new(0.0, 0.0);
        for (i, yi) in y.iter().enumerate() {
            let mut r = c64::new(0.0, 0.0);
            for j in self.row_range(i) {
                r += self.get(i, j) * x[j];
            }
            s += yi.conj() * r;
        }
        s
    }
}

/// Solves `Z X = R` in place for a banded `Z` (`n x n`, lower and upper
/// half-bandwidth `half`, stored in `z` by rows of width `3 half + 1`: entry
/// `(i, j)` at `i * w + j + half - i`, with room for the fill-in of row
/// interchanges) and `m` right-hand sides `r` (row-major `n x m`).
/// Gaussian elimination with partial pivoting within the band (LAPACK `gbsv`'s
/// algorithm); the work follows the fill-in actually made (`reach`, scratch of
/// length `n`), so without interchanges it is that of the symmetric band.
/// Returns the smallest and largest pivot magnitudes.
pub fn band_solve(
    z: &mut [c64],
    n: usize,
    half: usize,
    r: &mut [c64],
    m: usize,
    reach: &mut [usize],
) -> (f64, f64) {
    let w = 3 * half + 1;
    let at = |i: usize, j: usize| i * w + j + half - i;
    let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
    // Last column stored non-zero in each row: i + half, until interchanges fill in.
    for (i, x) in reach[..n].iter_mut().enumerate() {
        *x = (i + half).min(n - 1);
    }
    for k in 0..n {
        let last = (k + half).min(n - 1);
        let mut p = k;
        let mut best = z[at(k, k)].norm_sqr();
        for i in k + 1..=last {
            let v = z[at(i, k)].norm_sqr();
            if v > best {
                best = v;
                p = i;
            }
        }
        if p != k {
            let far = reach[k].max(reach[p]);
            for j in k..=far {
                z.swap(at(k, j), at(p, j));
            }
            for c in 0..m {
                r.swap(k * m + c, p * m + c);
            }
            reach.swap(k, p);
            reach[k] = far;
        }
        let piv = z[at(k, k)];
        let mag = piv.norm();
        lo = lo.min(mag);
        hi = hi.max(mag);
        if mag == 0.0 {
            continue;
        }
        let inv = piv.inv();
        let far = reach[k];
        for i in k + 1..=last {
            let l = z[at(i, k)] * inv;
            if l == c64::new(0.0, 0.0) {
                continue;
            }
            // Row i -= l row k over columns k+1..=far, on contiguous slices.
            let (top, bottom) = z.split_at_mut(i * w);
            let row_k = &top[at(k, k + 1)..=at(k, far)];
            let row_i = &mut bottom[k + 1 + half - i..=far + half - i];
            for (a, u) in row_i.iter_mut().zip(row_k) {
                *a -= l * u;
            }
            reach[i] = reach[i].max(far);
            let (rt, rb) = r.split_at_mut(i * m);
            for (a, u) in rb[..m].iter_mut().zip(&rt[k * m..(k + 1) * m]) {
                *a -= l * u;
            }
        }
    }
    if lo == 0.0 {
        return (lo, hi);
    }
    for k in (0..n).rev() {
        let far = reach[k];
        let inv = z[at(k, k)].inv();
        let row = &z[at(k, k)..];
        for c in 0..m {
            let mut s = r[k * m + c];
            for j in k + 1..=far {
                s -= row[j - k] * r[j * m + c];
            }
            r[k * m + c] = s * inv;
        }
    }
    (lo, hi)
}

/// One beam element: its ends (xi) and the dofs of its Hermite `w` (`None` where
/// a boundary condition removes it), and of its patch's `u` if it lies on one.
#[derive(Clone, Debug)]
pub struct Element {
    /// Left end (xi).
    pub xi0: f64,
    /// Right end (xi).
    pub xi1: f64,
    /// `w_0, w'_0, w_1, w'_1`.
    pub w: [Option<usize>; 4],
    /// The interior `w` dofs (the bubbles of orders above 3).
    pub w_bubbles: Vec<usize>,
    /// The patch index and the dofs of `u` at the left end, the interior (the
    /// midpoint at order 3), the right end.
    pub u: Option<(usize, Vec<usize>)>,
    /// The dofs of the host's axial `u_b` in the same order (layerwise kinematics;
    /// `None` where an axial support removes it, and everywhere under the paper's kinematics).
    pub ub: Vec<Option<usize>>,
}

impl Element {
    /// Every `w` dof of the element (nodal, then bubbles).
    pub fn w_dofs(&self) -> impl Iterator<Item = usize> + '_ {
        self.w
            .iter()
            .flatten()
            .copied()
            .chain(self.w_bubbles.iter().copied())
    }
}

/// A point force closer than this fraction of `1 / elements` to a beam end, a patch
/// end or an earlier point force is not made a node (it would leave a sliver
/// element, whose stiffness `~ 1 / h^3` swamps the rest of the matrix); its load
/// is the shape functions at its position instead, which tends to the nodal load
/// as it nears the node, so the answer stays continuous in its position.
const FORCE_NODE_GAP: f64 = 0.05;

/// ... and closer than this (xi) at any element count (a sliver's round-off goes
/// as `eps / gap^3`, see [`BREAKPOINT_MERGE`]: 2e-7 here).
const FORCE_NODE_GAP_MIN: f64 = 1e-3;

/// The point forces' positions that are nodes ([`FORCE_NODE_GAP`]).
fn force_nodes(layout: &Layout, elements: usize) -> Vec<f64> {
    let s = layout.scenario();
    let mut fixed = vec![0.0, 1.0];
    for p in &s.patches {
        fixed.push(p.start);
        fixed.push(p.end);
    }
    let gap = (FORCE_NODE_GAP / elements as f64).max(FORCE_NODE_GAP_MIN);
    let mut out = Vec::new();
    for pf in &s.excitation.point_forces {
        let near = |x: &f64| (x - pf.at).abs() < gap;
        // A force on a node already there (within round-off) is on it.
        let on = |x: &f64| (x - pf.at).abs() < NODE_MERGE;
        let clash = fixed.iter().chain(&out).any(|x| near(x) && !on(x));
        if !clash && !fixed.iter().chain(&out).any(on) {
            out.push(pf.at);
        }
    }
    out
}

/// Breakpoints (beam ends, patch ends) closer than this (in xi) are merged into
/// one node (at the beam end if one is among them, else at their mean): each
/// patch keeps its own axial end dofs there, `w` stays C1.
///
/// A gap of `g` left as an element has bending stiffness `~ 1 / g^3`; the
/// elimination then subtracts terms that much larger than the beam's own
/// stiffness, and the answers lose about `eps / g^3` relative whatever the mesh
/// (measured: 2e-4 at `g = 1e-4`, 7e-2 at `1e-5` with 80 elements; below `1e-6`
/// the pivots look singular). Merging moves the patch ends by at most `g / 2`,
/// which moves the answers by `S g` (`S` up to about 15 per unit of xi for |V|
/// on the paper's beams, 47 at a cantilever's root). The two meet near
/// `g = 5e-5`, at about 1e-3 relative: the answers stay continuous in the gap to
/// that size, and are those of the abutting patches (merged) below it. Half the
/// shortest patch accepted, so that a patch never collapses. (Exact at every gap
/// would need the sliver's far-end dofs relative to its near end's.)
pub const BREAKPOINT_MERGE: f64 = 0.5 * crate::layout::MIN_PATCH_LENGTH;

/// The breakpoints of the mesh (beam ends and patch ends), those closer than
/// [`BREAKPOINT_MERGE`] merged (the same at every element count: the round-off it
/// avoids scales with the gap, not with the mesh).
fn breakpoints(layout: &Layout) -> Vec<f64> {
    let s = layout.scenario();
    let mut brk: Vec<f64> = s.patches.iter().flat_map(|p| [p.start, p.end]).collect();
    brk.sort_by(f64::total_cmp);
    let tol = BREAKPOINT_MERGE;
    let mut out = vec![0.0];
    let mut cluster: Vec<f64> = Vec::new();
    let flush = |cluster: &mut Vec<f64>, out: &mut Vec<f64>| {
        if cluster.is_empty() {
            return;
        }
        let last = *out.last().expect("starts at 0");
        let mean = cluster.iter().sum::<f64>() / cluster.len() as f64;
        if cluster[0] - last >= tol {
            out.push(mean);
        }
        cluster.clear();
    };
    for x in brk {
        if cluster.last().is_some_and(|c| x - c >= tol) {
            flush(&mut cluster, &mut out);
        }
        cluster.push(x);
    }
    flush(&mut cluster, &mut out);
    // The beam end takes every breakpoint within tol of it.
    while out.len() > 1 && 1.0 - out[out.len() - 1] < tol {
        out.pop();
    }
    out.push(1.0);
    out
}

/// The mesh: breakpoints ([`breakpoints`]) and point forces not within
/// [`FORCE_NODE_GAP`] of another are nodes, and each segment between them is
/// split uniformly into elements of at most `1 / elements`.
pub fn mesh_nodes(layout: &Layout, elements: usize) -> Vec<f64> {
    let mut brk = breakpoints(layout);
    brk.extend(force_nodes(layout, elements));
    brk.sort_by(f64::total_cmp);
    brk.dedup_by(|a, b| (*a - *b).abs() < NODE_MERGE);
    let mut nodes = vec![0.0];
    for w in brk.windows(2) {
        let len = w[1] - w[0];
        let count = ((len * elements as f64) - 1e-9).ceil().max(1.0) as usize;
        for i in 1..=count {
            nodes.push(if i == count {
                w[1]
            } else {
                w[0] + len * i as f64 / count as f64
            });
        }
    }
    nodes
}

/// The finite-element model: every frequency-independent object of Eqs. 12-14.
#[derive(Clone, Debug)]
pub struct FiniteElements {
    layout: Layout,
    n_dof: usize,
    elements: Vec<Element>,
    /// The node positions (xi).
    nodes: Vec<f64>,
    moduli: Vec<ModulusModel>,
    /// `a_T` of each patch's modulus at its temperature (1 without a shift law).
    shift: Vec<f64>,
    /// The length `l` of the slope dofs `l w'` (m).
    slope_scale: f64,
    /// The element order (degree of `w`).
    order: usize,
    /// `M`.
    pub mass: Band,
    /// `K_e`.
    pub stiffness: Band,
    /// `K_b` (host bending).
    pub bending: Band,
    /// `K_G^k` per patch.
    pub shear: Vec<Band>,
    /// Host-beam mass `int b rho_b h_b N N^T dx` (kinetic energy).
    pub host_mass: Band,
    /// `f_ext`.
    pub load: Vec<c64>,
    /// `g_k` per volt.
    pub control: Vec<Vec<f64>>,
    radiator: Radiator,
    /// The same matrices in the skyline profile of the per-frequency path.
    skyline: Skyline,
    /// A bare beam's undamped modes ([`BareModes`]), where they diagonalize `Z`.
    bare_modes: Option<BareModes>,
}

/// Largest dof count of a bare beam solved through its modes: their dense
/// eigen-decomposition is `O(n^3)` once and the solve `O(n^2)` per point, against
/// the profile factor's `O(n b^2)` (measured faster at 70 dofs, order 8 at 10
/// elements; the flop counts cross near 160).
const BARE_MODES_MAX_DOF: usize = 160;

/// [`FiniteElements::solve_at`] compiled for the best instruction set found at
/// run time (pulp's dispatcher; the body inlines into `with_simd`, a closure's
/// would not).
struct SolveAt<'a> {
    fe: &'a FiniteElements,
    omega: f64,
    ws: &'a mut FeWorkspace,
}

impl pulp::WithSimd for SolveAt<'_> {
    type Output = Result<()>;
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) -> Result<()> {
        self.fe.solve_at_inline(self.omega, self.ws)
    }
}

/// [`FiniteElements::pencil_into`] compiled for the best instruction set found at run time.
struct PencilInto<'a> {
    fe: &'a FiniteElements,
    omega: f64,
    ws: &'a mut FeWorkspace,
}

impl pulp::WithSimd for PencilInto<'_> {
    type Output = ();
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) {
        self.fe.pencil_inline(self.omega, self.ws)
    }
}

/// `K Phi = M Phi Lambda`, `Phi^T M Phi = I` of a beam without patches, whose
/// dynamic stiffness `Z = (1 + j eta_b) K_b - omega^2 M` (`K_e = K_b`) is then
/// diagonal, `Phi^T Z Phi = (1 + j eta_b) Lambda - omega^2`, at every frequency:
/// `T = Phi D^-1 Phi^T f_ext` is exact (to the rounding of the decomposition),
/// not a modal truncation.
#[derive(Clone, Debug)]
struct BareModes {
    /// `lambda_i` (rad^2/s^2).
    eigenvalues: Vec<f64>,
    /// `Phi`, row-major `n x n`.
    shapes: Vec<f64>,
    /// `Phi^T f_ext`.
    load: Vec<c64>,
}

impl BareModes {
    fn new(stiffness: &Band, mass: &Band, load: &[c64]) -> Option<BareModes> {
        let n = stiffness.n();
        let (eigenvalues, phi) = generalized_eigen(&stiffness.to_dense(), &mass.to_dense()).ok()?;
        let shapes = (0..n)
            .flat_map(|i| (0..n).map(move |j| (i, j)))
            .map(|(i, j)| phi[(i, j)])
            .collect();
        let load = (0..n)
            .map(|j| (0..n).map(|i| load[i] * phi[(i, j)]).sum())
            .collect();
        Some(BareModes {
            eigenvalues,
            shapes,
            load,
        })
    }
}

/// `(sum_k a_k x_k, sum_k a_k y_k)` with four partial sums each (vectorizes).
#[inline(always)]
fn dot_pair(a: &[f64], x: &[f64], y: &[f64]) -> (f64, f64) {
    let n = a.len().min(x.len()).min(y.len());
    let (ac, ar) = a[..n].as_chunks::<4>();
    let (xc, xr) = x[..n].as_chunks::<4>();
    let (yc, yr) = y[..n].as_chunks::<4>();
    let (mut sx, mut sy) = ([0.0; 4], [0.0; 4]);
    for ((a, x), y) in ac.iter().zip(xc).zip(yc) {
        for t in 0..4 {
            sx[t] += a[t] * x[t];
            sy[t] += a[t] * y[t];
        }
    }
    let (mut rx, mut ry) = (
        (sx[0] + sx[1]) + (sx[2] + sx[3]),
        (sy[0] + sy[1]) + (sy[2] + sy[3]),
    );
    for ((a, x), y) in ar.iter().zip(xr).zip(yr) {
        rx += a * x;
        ry += a * y;
    }
    (rx, ry)
}

/// Hermite cubic shape functions on `s in [0, 1]` for an element of length `h`
/// (m): values, `d/dx`, `d2/dx2`. The slope dofs are `l w'` with `l` a
/// reference element length, so that every dof is a displacement and the rows
/// of the dynamic stiffness have comparable scales (partial pivoting compares them).
fn hermite(s: f64, h: f64, l: f64) -> [[f64; 4]; 3] {
    let mut n = hermite_raw(s, h);
    for row in &mut n {
        row[1] /= l;
        row[3] /= l;
    }
    n
}

fn hermite_raw(s: f64, h: f64) -> [[f64; 4]; 3] {
    let (s2, s3) = (s * s, s * s * s);
    [
        [
            1.0 - 3.0 * s2 + 2.0 * s3,
            h * (s - 2.0 * s2 + s3),
            3.0 * s2 - 2.0 * s3,
            h * (s3 - s2),
        ],
        [
            (-6.0 * s + 6.0 * s2) / h,
            1.0 - 4.0 * s + 3.0 * s2,
            (6.0 * s - 6.0 * s2) / h,
            3.0 * s2 - 2.0 * s,
        ],
        [
            (-6.0 + 12.0 * s) / (h * h),
            (-4.0 + 6.0 * s) / h,
            (6.0 - 12.0 * s) / (h * h),
            (6.0 * s - 2.0) / h,
        ],
    ]
}

/// Quadratic Lagrange shape functions at nodes `s = 0, 1/2, 1`: values, `d/dx`.
fn lagrange(s: f64, h: f64) -> [[f64; 3]; 2] {
    [
        [
            2.0 * (s - 0.5) * (s - 1.0),
            -4.0 * s * (s - 1.0),
            2.0 * s * (s - 0.5),
        ],
        [
            (4.0 * s - 3.0) / h,
            (4.0 - 8.0 * s) / h,
            (4.0 * s - 1.0) / h,
        ],
    ]
}

/// Legendre polynomials `P_0 .. P_n` at `x` (three-term recurrence, stable on `[-1, 1]`).
fn legendre(x: f64, n: usize, p: &mut [f64; MAX_ORDER + 1]) {
    p[0] = 1.0;
    if n > 0 {
        p[1] = x;
    }
    for k in 1..n {
        p[k + 1] = ((2 * k + 1) as f64 * x * p[k] - k as f64 * p[k - 1]) / (k + 1) as f64;
    }
}

/// The shape functions of one element of order `p` at `s in [0, 1]`.
///
/// - `w`: the four Hermite cubics (slopes scaled by `l`, see [`hermite`]), then for
///   `p > 3` the C1 bubbles `psi_j`, `j = 4..=p`, twice-integrated Legendre
///   polynomials in `x = 2 s - 1` (`psi_j'' = (2/h)^2 P_{j-2}`, so that the bending
///   stiffness among the bubbles is diagonal and they vanish with their slope at
///   both ends);
/// - `u` (degree `p - 1`, dof order left end, interior, right end): for `p = 3`
///   the quadratic Lagrange functions of [`lagrange`]; above, the linear end
///   functions and the integrated Legendre bubbles `N_j = (P_j - P_{j-2}) / (2j - 1)`,
///   `j = 2..p`.
#[derive(Clone, Copy, Debug)]
struct Shapes {
    /// `w`: values, `d/dx`, `d2/dx2` (the first `p + 1`).
    w: [[f64; MAX_ORDER + 1]; 3],
    /// The axial field: values, `d/dx` (the first `p`).
    u: [[f64; MAX_ORDER]; 2],
}

fn shapes(p: usize, s: f64, h: f64, l: f64) -> Shapes {
    let mut out = Shapes {
        w: [[0.0; MAX_ORDER + 1]; 3],
        u: [[0.0; MAX_ORDER]; 2],
    };
    for (row, cubic) in out.w.iter_mut().zip(hermite(s, h, l)) {
        row[..4].copy_from_slice(&cubic);
    }
    if p == 3 {
        for (row, quad) in out.u.iter_mut().zip(lagrange(s, h)) {
            row[..3].copy_from_slice(&quad);
        }
        return out;
    }
    let x = 2.0 * s - 1.0;
    let mut leg = [0.0; MAX_ORDER + 1];
    legendre(x, p, &mut leg);
    let (d1, d2) = (2.0 / h, 4.0 / (h * h));
    // Integrated Legendre N_j (j >= 2), vanishing at both ends.
    let integ = |j: usize| (leg[j] - leg[j - 2]) / (2 * j - 1) as f64;
    for j in 4..=p {
        let below = if j >= 4 { leg[j - 4] } else { 0.0 };
        out.w[0][j] = ((leg[j] - leg[j - 2]) / (2 * j - 1) as f64
            - (leg[j - 2] - below) / (2 * j - 5) as f64)
            / (2 * j - 3) as f64;
        out.w[1][j] = d1 * integ(j - 1);
        out.w[2][j] = d2 * leg[j - 2];
    }
    out.u[0][0] = 1.0 - s;
    out.u[1][0] = -1.0 / h;
    for j in 2..p {
        out.u[0][j - 1] = integ(j);
        out.u[1][j - 1] = d1 * leg[j - 1];
    }
    out.u[0][p - 1] = s;
    out.u[1][p - 1] = 1.0 / h;
    out
}

impl FiniteElements {
    /// Assembles the finite-element matrices of a validated layout with elements
    /// of at most `1 / elements` of the beam (`elements >= 1`).
    pub fn new(layout: &Layout, elements: usize) -> Result<FiniteElements> {
        if elements == 0 || elements > MAX_ELEMENTS {
            return Err(AcldError::InvalidInput {
                field: "discretization.elements".into(),
                value: elements.to_string(),
                allowed: format!("an integer from 1 to {MAX_ELEMENTS}"),
            });
        }
        let s = layout.scenario();
        let beam = &s.beam;
        let (a, b) = (beam.length, beam.width);
        let d_b = beam.youngs_modulus * beam.thickness.powi(3) / 12.0;
        let a_b = beam.youngs_modulus * beam.thickness;
        let nodes = mesh_nodes(layout, elements);
        let nn = nodes.len();
        let (fix_w0, fix_t0, fix_w1, fix_t1) = match beam.boundary {
            Boundary::SimplySupported => (true, false, true, false),
            Boundary::Clamped => (true, true, true, true),
            Boundary::Cantilever => (true, true, false, false),
        };
        // Layerwise: u_b over the whole beam (none without patches: it would carry
        // no load and no shear), fixed where the host is axially supported.
        let layerwise = beam.kinematics == Kinematics::Layerwise && !s.patches.is_empty();
        let (fix_u0, fix_u1) = beam.axial_fixed_ends();
        // A patch spans the nodes within the merge tolerance of its ends.
        let merge = BREAKPOINT_MERGE.max(NODE_MERGE);
        let on_patch = |k: usize, xi0: f64, xi1: f64| {
            let p = &s.patches[k];
            xi0 >= p.start - merge && xi1 <= p.end + merge
        };
        let order = s.discretization.order;
        if !(3..=MAX_ORDER).contains(&order) {
            return Err(AcldError::InvalidInput {
                field: "discretization.order".into(),
                value: order.to_string(),
                allowed: format!("an integer from 3 to {MAX_ORDER}"),
            });
        }
        // Interior dofs per element: w bubbles, and of each axial field.
        let (w_inner, u_inner) = (order - 3, order - 2);
        // Number the dofs by position: a node's dofs, then its right element's interior ones.
        let mut n_dof = 0;
        let mut next = || {
            n_dof += 1;
            n_dof - 1
        };
        let mut w_dof = vec![[None, None]; nn];
        // u at a node, per patch (two patches may share a node).
        let mut u_node: Vec<Vec<(usize, usize)>> = vec![Vec::new(); nn];
        let mut w_mid = vec![Vec::new(); nn - 1];
        let mut u_mid = vec![None; nn - 1];
        let mut ub_node = vec![None; nn];
        let mut ub_mid = vec![Vec::new(); nn - 1];
        let patch_of =
            |e: usize| (0..s.patches.len()).find(|&k| on_patch(k, nodes[e], nodes[e + 1]));
        for i in 0..nn {
            let (end0, end1) = (i == 0, i == nn - 1);
            if !((end0 && fix_w0) || (end1 && fix_w1)) {
                w_dof[i][0] = Some(next());
            }
            if !((end0 && fix_t0) || (end1 && fix_t1)) {
                w_dof[i][1] = Some(next());
            }
            if layerwise && !((end0 && fix_u0) || (end1 && fix_u1)) {
                ub_node[i] = Some(next());
            }
            for (k, p) in s.patches.iter().enumerate() {
                if nodes[i] >= p.start - merge && nodes[i] <= p.end + merge {
                    u_node[i].push((k, next()));
                }
            }
            if i + 1 < nn {
                w_mid[i] = (0..w_inner).map(|_| next()).collect();
                if layerwise {
                    ub_mid[i] = (0..u_inner).map(|_| next()).collect();
                }
                if let Some(k) = patch_of(i) {
                    u_mid[i] = Some((k, (0..u_inner).map(|_| next()).collect::<Vec<_>>()));
                }
            }
        }
        let u_at = |i: usize, k: usize| u_node[i].iter().find(|(q, _)| *q == k).map(|(_, d)| *d);
        let elems: Vec<Element> = (0..nn - 1)
            .map(|e| Element {
                xi0: nodes[e],
                xi1: nodes[e + 1],
                w: [w_dof[e][0], w_dof[e][1], w_dof[e + 1][0], w_dof[e + 1][1]],
                w_bubbles: w_mid[e].clone(),
                ub: std::iter::once(ub_node[e])
                    .chain(ub_mid[e].iter().map(|d| Some(*d)))
                    .chain(std::iter::once(ub_node[e + 1]))
                    .collect(),
                u: u_mid[e].as_ref().map(|(k, mid)| {
                    let mut u = vec![u_at(e, *k).expect("patch node")];
                    u.extend(mid);
                    u.push(u_at(e + 1, *k).expect("patch node"));
                    (*k, u)
                }),
            })
            .collect();
        let half = elems
            .iter()
            .map(|el| {
                let d: Vec<usize> = el
                    .w_dofs()
                    .chain(el.ub.iter().flatten().copied())
                    .chain(el.u.iter().flat_map(|(_, u)| u.iter().copied()))
                    .collect();
                d.iter().max().unwrap_or(&0) - d.iter().min().unwrap_or(&0)
            })
            .max()
            .unwrap_or(0);
        let np = s.patches.len();
        let mut mass = Band::zeros(n_dof, half);
        let mut stiffness = Band::zeros(n_dof, half);
        let mut bending = Band::zeros(n_dof, half);
        let mut host_mass = Band::zeros(n_dof, half);
        let mut shear: Vec<Band> = (0..np).map(|_| Band::zeros(n_dof, half)).collect();
        let mut load = vec![c64::new(0.0, 0.0); n_dof];
        let mut control = vec![vec![0.0; n_dof]; np];
        // Exact for every product of two shape functions (degree 2 order).
        let gauss = GaussLegendre::new(ELEMENT_ORDER.max(order + 1));
        let h_ref = a / (nn - 1) as f64;
        let mu_b = b * beam.density * beam.thickness;
        let mut wd = Vec::with_capacity(MAX_ORDER + 1);
        for el in &elems {
            let h = a * (el.xi1 - el.xi0);
            let patch = el.u.as_ref().map(|(k, u)| (*k, u, &s.patches[*k]));
            // (dof, shape index) of w.
            wd.clear();
            wd.extend(
                el.w.iter()
                    .enumerate()
                    .filter_map(|(r, d)| d.map(|d| (d, r)))
                    .chain(el.w_bubbles.iter().enumerate().map(|(j, d)| (*d, 4 + j))),
            );
            for (&t, &wt) in gauss.nodes.iter().zip(&gauss.weights) {
                let sg = 0.5 * (t + 1.0);
                let dx = 0.5 * wt * h;
                let sh = shapes(order, sg, h, h_ref);
                let [n, n1, n2] = sh.w;
                for &(dr, r) in &wd {
                    load[dr] += dx * b * s.excitation.pressure * n[r];
                    for &(dc, c) in &wd {
                        bending.add(dr, dc, dx * b * d_b * n2[r] * n2[c]);
                        host_mass.add(dr, dc, dx * mu_b * n[r] * n[c]);
                    }
                }
                // Layerwise host axial: b A_b (u_b')^2 / 2, b rho_b h_b u_b^2 / 2 everywhere.
                let [l, l1] = sh.u;
                for (r, dr) in el.ub.iter().enumerate() {
                    let Some(dr) = *dr else { continue };
                    for (c, dc) in el.ub.iter().enumerate() {
                        let Some(dc) = *dc else { continue };
                        stiffness.add(dr, dc, dx * b * a_b * l1[r] * l1[c]);
                        mass.add(dr, dc, dx * mu_b * l[r] * l[c]);
                    }
                }
                let Some((k, u, p)) = patch else { continue };
                let (pv, pc) = (&p.viscoelastic, &p.piezo);
                let a_c = pc.youngs_modulus * pc.thickness;
                let d_c = pc.youngs_modulus * pc.thickness.powi(3) / 12.0;
                let c1 = a_c / a_b;
                let alpha = 1.0 + (beam.thickness + pc.thickness) / (2.0 * pv.thickness);
                let mu_w = b * (pc.density * pc.thickness + pv.density * pv.thickness);
                // Paper: the host moves as -c1 u_c under the patch; layerwise: its own field.
                let (mu_u, k_u) = if layerwise {
                    (b * pc.density * pc.thickness, b * a_c)
                } else {
                    (
                        b * (beam.density * beam.thickness * c1 * c1 + pc.density * pc.thickness),
                        b * (a_b * c1 * c1 + a_c),
                    )
                };
                for &(dr, r) in &wd {
                    for &(dc, c) in &wd {
                        stiffness.add(dr, dc, dx * b * d_c * n2[r] * n2[c]);
                        mass.add(dr, dc, dx * mu_w * n[r] * n[c]);
                    }
                }
                for (r, &dr) in u.iter().enumerate() {
                    for (c, &dc) in u.iter().enumerate() {
                        stiffness.add(dr, dc, dx * k_u * l1[r] * l1[c]);
                        mass.add(dr, dc, dx * mu_u * l[r] * l[c]);
                    }
                }
                // Paper: gamma = (1 + c1) u_c / h_v + alpha w' = s^T q (Eq. 1 with Eq. 10b);
                // layerwise: gamma = (u_c - u_b) / h_v + alpha w' (alpha = d / h_v).
                let uc_share = if layerwise { 1.0 } else { 1.0 + c1 };
                let mut sv = [(0usize, 0.0f64); 3 * MAX_ORDER + 1];
                let mut len = 0;
                for &(dr, r) in &wd {
                    sv[len] = (dr, alpha * n1[r]);
                    len += 1;
                }
                for (r, &dr) in u.iter().enumerate() {
                    sv[len] = (dr, uc_share * l[r] / pv.thickness);
                    len += 1;
                }
                for (r, dr) in el.ub.iter().enumerate() {
                    if let Some(dr) = *dr {
                        sv[len] = (dr, -l[r] / pv.thickness);
                        len += 1;
                    }
                }
                for &(dr, vr) in &sv[..len] {
                    for &(dc, vc) in &sv[..len] {
                        shear[k].add(dr, dc, dx * b * pv.thickness * vr * vc);
                    }
                }
            }
        }
        // K_e = K_b + the patch terms; M = host + patch terms.
        for (e, (kb, mb)) in stiffness
            .data
            .iter_mut()
            .zip(mass.data.iter_mut())
            .zip(bending.data.iter().zip(&host_mass.data))
        {
            *e.0 += kb;
            *e.1 += mb;
        }
        // g_k = b A_c (d31 / h_c) int u' dx: the nodal values at the patch's ends (Eq. 14).
        for (k, p) in s.patches.iter().enumerate() {
            let fpv =
                b * p.piezo.youngs_modulus * p.piezo.thickness * p.piezo.d31 / p.piezo.thickness;
            let first = (0..nn).find_map(|i| u_at(i, k)).expect("patch has nodes");
            let last = (0..nn)
                .rev()
                .find_map(|i| u_at(i, k))
                .expect("patch has nodes");
            control[k][first] -= fpv;
            control[k][last] += fpv;
        }
        // f_ext of a point force: the w shape functions at its position (on a node,
        // the nodal w alone; inside an element near a node, see FORCE_NODE_GAP).
        for pf in &s.excitation.point_forces {
            let f = c64::from_polar(pf.force, pf.phase_deg.to_radians());
            let e = elems
                .iter()
                .position(|el| pf.at <= el.xi1)
                .unwrap_or(elems.len() - 1);
            let el = &elems[e];
            let sg = ((pf.at - el.xi0) / (el.xi1 - el.xi0)).clamp(0.0, 1.0);
            let n = shapes(order, sg, a * (el.xi1 - el.xi0), h_ref).w[0];
            for (d, v) in el.w.iter().zip(n) {
                if let Some(d) = *d {
                    load[d] += f * v;
                }
            }
            for (d, v) in el.w_bubbles.iter().zip(&n[4..]) {
                load[*d] += f * v;
            }
        }
        let radiator = Radiator::new(a, b, &ModeShapes::new(beam.boundary, 1), s.air);
        let skyline = Skyline::new(&stiffness, &mass, &bending, &shear, &host_mass);
        let bare_modes = (np == 0 && n_dof <= BARE_MODES_MAX_DOF && stiffness == bending)
            .then(|| BareModes::new(&stiffness, &mass, &load))
            .flatten();
        Ok(FiniteElements {
            bare_modes,
            layout: layout.clone(),
            n_dof,
            elements: elems,
            nodes,
            slope_scale: h_ref,
            order,
            moduli: s
                .patches
                .iter()
                .map(|p| p.viscoelastic.modulus.clone())
                .collect(),
            shift: s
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
            bending,
            shear,
            host_mass,
            load,
            control,
            radiator,
            skyline,
        })
    }

    /// The layout.
    pub fn layout(&self) -> &Layout {
        &self.layout
    }
    /// Number of unknowns.
    pub fn n_dof(&self) -> usize {
        self.n_dof
    }
    /// Number of beam elements.
    pub fn n_elements(&self) -> usize {
        self.elements.len()
    }
    /// The elements.
    pub fn elements(&self) -> &[Element] {
        &self.elements
    }
    /// The nodes (xi).
    pub fn nodes(&self) -> &[f64] {
        &self.nodes
    }
    /// Half-bandwidth of every matrix.
    pub fn half_bandwidth(&self) -> usize {
        self.mass.half
    }
    /// Number of patches.
    pub fn n_patches(&self) -> usize {
        self.shear.len()
    }
    /// Shear modulus of each patch at `omega` (Pa).
    pub fn moduli_at(&self, omega: f64) -> Vec<c64> {
        self.moduli
            .iter()
            .zip(&self.shift)
            .map(|(m, a)| m.modulus(omega * a))
            .collect()
    }

    /// A workspace for [`FiniteElements::respond`].
    pub fn workspace(&self) -> FeWorkspace {
        let n = self.n_dof;
        let m = self.n_patches() + 1;
        FeWorkspace {
            z: vec![c64::new(0.0, 0.0); n * (3 * self.mass.half + 1)],
            profile: vec![c64::new(0.0, 0.0); self.skyline.len()],
            inv_pivots: vec![c64::new(0.0, 0.0); n],
            rhs: vec![c64::new(0.0, 0.0); n * m],
            kt: vec![c64::new(0.0, 0.0); n * m],
            reach: vec![0; n],
            moduli: vec![c64::new(0.0, 0.0); m - 1],
            modal: self.bare_modes.as_ref().map(|b| {
                (
                    vec![0.0; b.eigenvalues.len()],
                    vec![0.0; b.eigenvalues.len()],
                )
            }),
            modal_valid: false,
            factored: None,
            problem: ControlProblem {
                omega: 0.0,
                dissipation: Mat::zeros(m, m),
                reference: Mat::zeros(m, m),
            },
        }
    }

    /// The transfer `T = [Fc | Ex]` at `omega` (row-major `n x (patches + 1)` in
    /// `ws.rhs`) from the dynamic stiffness of Eq. 15: the unpivoted skyline
    /// `L D L^T` of [`crate::fe_frequency`], or where its growth or pivots are out
    /// of bounds, the pivoting band LU ([`FiniteElements::respond_pivoting`]).
    /// Allocates nothing.
    pub fn respond(&self, omega: f64, ws: &mut FeWorkspace) -> Result<()> {
        self.moduli_into(omega, ws)?;
        self.solve_at(omega, ws)
    }

    /// [`FiniteElements::respond`] with the shear moduli at `omega` already
    /// evaluated (one per patch, as [`crate::Model::try_moduli_into`] gives them
    /// for a frequency already checked): the element path of [`crate::Model::respond`]
    /// evaluates them once per point.
    pub(crate) fn respond_with_moduli(
        &self,
        omega: f64,
        moduli: &[c64],
        ws: &mut FeWorkspace,
    ) -> Result<()> {
        ws.moduli.copy_from_slice(moduli);
        self.solve_at(omega, ws)
    }

    /// `T` at `omega` with the moduli in `ws.moduli`, compiled for the best
    /// instruction set found at run time (the kernels inline into the dispatch).
    fn solve_at(&self, omega: f64, ws: &mut FeWorkspace) -> Result<()> {
        pulp::Arch::new().dispatch(SolveAt {
            fe: self,
            omega,
            ws,
        })
    }

    /// [`FiniteElements::solve_at`]'s body.
    #[inline(always)]
    fn solve_at_inline(&self, omega: f64, ws: &mut FeWorkspace) -> Result<()> {
        if let Some(modes) = &self.bare_modes {
            return self.solve_modal(modes, omega, ws);
        }
        ws.modal_valid = false;
        let (n, m) = (self.n_dof, self.n_patches() + 1);
        let eta_b = self.layout.beam().loss_factor;
        let z_max = self
            .skyline
            .assemble(omega, eta_b, &ws.moduli, &mut ws.profile);
        let f = self
            .skyline
            .factor(&mut ws.profile, z_max, &mut ws.inv_pivots);
        ws.factored = Some(f);
        if !f.usable() {
            return self.solve_pivoting(omega, ws);
        }
        self.load_rhs(ws);
        self.skyline
            .solve(&ws.profile, &ws.inv_pivots, &mut ws.rhs[..n * m], m);
        Ok(())
    }

    /// `T = Phi D^-1 Phi^T f_ext`, `D = (1 + j eta_b) Lambda - omega^2` (a bare
    /// beam), with the verdicts of the assumed modes' modal path: the modal
    /// stiffnesses are the eigenvalues of `Z` in the M-metric (the pivot test), and
    /// an undamped beam's distance to its eigenvalues.
    #[inline(always)]
    fn solve_modal(&self, modes: &BareModes, omega: f64, ws: &mut FeWorkspace) -> Result<()> {
        let w2 = omega * omega;
        let eta_b = self.layout.beam().loss_factor;
        let d = |l: f64| c64::new(l - w2, eta_b * l);
        let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
        // Squared moduli (no `hypot` per mode), square-rooted once.
        for &l in &modes.eigenvalues {
            let m = d(l).norm_sqr();
            lo = lo.min(m);
            hi = hi.max(m);
        }
        let (lo, hi) = (lo.sqrt(), hi.sqrt());
        ws.factored = None;
        ws.modal_valid = false;
        if lo.is_nan() || lo <= crate::response::SINGULAR_PIVOT * hi {
            return Err(AcldError::SingularDynamicStiffness {
                freq_hz: omega / (2.0 * PI),
                pivot: lo / hi,
            });
        }
        if eta_b == 0.0 {
            crate::response::check_undamped_gap(omega, &modes.eigenvalues)?;
        }
        let (yr, yi) = ws.modal.as_mut().expect("a bare beam's workspace");
        for (j, (&l, f)) in modes.eigenvalues.iter().zip(&modes.load).enumerate() {
            let y = f / d(l);
            (yr[j], yi[j]) = (y.re, y.im);
        }
        let n = self.n_dof;
        for (t, phi) in ws.rhs[..n].iter_mut().zip(modes.shapes.chunks_exact(n)) {
            let (re, im) = dot_pair(phi, yr, yi);
            *t = c64::new(re, im);
        }
        ws.modal_valid = true;
        Ok(())
    }

    /// The moduli at `omega` into `ws.moduli`.
    fn moduli_into(&self, omega: f64, ws: &mut FeWorkspace) -> Result<()> {
        crate::layout::check_frequency("frequency", omega / (2.0 * PI))?;
        for ((g, model), a) in ws.moduli.iter_mut().zip(&self.moduli).zip(&self.shift) {
            *g = model.try_modulus(omega * a)?;
        }
        Ok(())
    }

    /// `[g_1 .. g_np | f_ext]` into `ws.rhs`.
    #[inline(always)]
    fn load_rhs(&self, ws: &mut FeWorkspace) {
        let np = self.n_patches();
        let m = np + 1;
        for i in 0..self.n_dof {
            for k in 0..np {
                ws.rhs[i * m + k] = c64::new(self.control[k][i], 0.0);
            }
            ws.rhs[i * m + np] = self.load[i];
        }
    }

    /// The growth and pivots of the last [`FiniteElements::respond`]'s unpivoted
    /// factorization (`None` before the first; the pivoting LU was used when
    /// [`crate::fe_frequency::Factored::usable`] is false).
    pub fn last_factorization(&self, ws: &FeWorkspace) -> Option<crate::fe_frequency::Factored> {
        ws.factored
    }

    /// [`FiniteElements::respond`] by the straightforward path: the whole band
    /// assembled and factored by [`band_solve`] with partial pivoting.
    pub fn respond_pivoting(&self, omega: f64, ws: &mut FeWorkspace) -> Result<()> {
        self.moduli_into(omega, ws)?;
        self.solve_pivoting(omega, ws)
    }

    /// [`FiniteElements::respond_pivoting`] with the moduli in `ws.moduli`.
    fn solve_pivoting(&self, omega: f64, ws: &mut FeWorkspace) -> Result<()> {
        ws.modal_valid = false;
        let (n, half) = (self.n_dof, self.mass.half);
        let w = 3 * half + 1;
        let eta_b = self.layout.beam().loss_factor;
        let w2 = omega * omega;
        ws.z.fill(c64::new(0.0, 0.0));
        let bw = 2 * half + 1;
        for i in 0..n {
            for j in self.mass.row_range(i) {
                let src = i * bw + j + half - i;
                let mut v = c64::new(
                    self.stiffness.data[src] - w2 * self.mass.data[src],
                    eta_b * self.bending.data[src],
                );
                for (kg, g) in self.shear.iter().zip(&ws.moduli) {
                    v += g * kg.data[src];
                }
                ws.z[i * w + j + half - i] = v;
            }
        }
        self.load_rhs(ws);
        let m = self.n_patches() + 1;
        let (lo, hi) = band_solve(&mut ws.z, n, half, &mut ws.rhs, m, &mut ws.reach);
        if lo.is_nan() || lo <= crate::response::SINGULAR_PIVOT * hi {
            return Err(AcldError::SingularDynamicStiffness {
                freq_hz: omega / (2.0 * PI),
                pivot: lo / hi,
            });
        }
        Ok(())
    }

    /// The transfer column `c` of the last [`FiniteElements::respond`].
    pub fn column(&self, ws: &FeWorkspace, c: usize) -> Vec<c64> {
        let m = self.n_patches() + 1;
        (0..self.n_dof).map(|i| ws.rhs[i * m + c]).collect()
    }

    /// The pencil `A = T^H (sum_k pi G_k'' K_G^k) T`, `B = T^H (K_b / 2) T`
    /// (MODEL.md section 5) of the last [`FiniteElements::respond`], into
    /// `ws.problem` (no allocation).
    pub fn pencil_into(&self, omega: f64, ws: &mut FeWorkspace) {
        pulp::Arch::new().dispatch(PencilInto {
            fe: self,
            omega,
            ws,
        })
    }

    /// [`FiniteElements::pencil_into`]'s body (inlines into the dispatch).
    #[inline(always)]
    fn pencil_inline(&self, omega: f64, ws: &mut FeWorkspace) {
        let m = self.n_patches() + 1;
        let FeWorkspace {
            rhs,
            kt,
            moduli,
            problem,
            modal,
            modal_valid,
            ..
        } = ws;
        problem.omega = omega;
        const MAX_M: usize = crate::layout::MAX_PATCHES + 1;
        let mut acc = [c64::new(0.0, 0.0); MAX_M * MAX_M];
        let acc = &mut acc[..m * m];
        match (&self.bare_modes, modal, *modal_valid) {
            // A bare beam: T^H K_b T = y^H Lambda y (K_b = K_e, Phi^T K_e Phi = Lambda).
            (Some(modes), Some((yr, yi)), true) => {
                let s: f64 = modes
                    .eigenvalues
                    .iter()
                    .zip(yr.iter().zip(yi.iter()))
                    .map(|(l, (a, b))| l * (a * a + b * b))
                    .sum();
                acc[0] = c64::new(s, 0.0);
            }
            _ => self.skyline.bending_form.congruence(rhs, m, kt, acc),
        }
        for r in 0..m {
            for c in 0..m {
                problem.reference[(r, c)] = 0.5 * acc[r * m + c];
            }
        }
        problem.dissipation.fill(c64::new(0.0, 0.0));
        for (form, g) in self.skyline.shear_forms.iter().zip(moduli.iter()) {
            form.congruence(rhs, m, kt, acc);
            for r in 0..m {
                for c in 0..m {
                    problem.dissipation[(r, c)] += PI * g.im * acc[r * m + c];
                }
            }
        }
        // Hermitian to round-off; make it exact, as the assumed-mode path does.
        for mat in [&mut problem.dissipation, &mut problem.reference] {
            for r in 0..m {
                mat[(r, r)] = c64::new(mat[(r, r)].re, 0.0);
                for c in 0..r {
                    let v = 0.5 * (mat[(r, c)] + mat[(c, r)].conj());
                    mat[(r, c)] = v;
                    mat[(c, r)] = v.conj();
                }
            }
        }
    }

    /// [`FiniteElements::pencil_into`], returned by value.
    pub fn pencil(&self, omega: f64, ws: &mut FeWorkspace) -> ControlProblem {
        self.pencil_into(omega, ws);
        ws.problem.clone()
    }

    /// [`FiniteElements::amplitudes`] into `q` (length [`FiniteElements::n_dof`]), no allocation.
    pub fn amplitudes_into(&self, ws: &FeWorkspace, v: &[c64], q: &mut [c64]) {
        let m = self.n_patches() + 1;
        for (qi, row) in q.iter_mut().zip(ws.rhs.chunks_exact(m)) {
            *qi = row[m - 1] + v.iter().zip(row).map(|(vk, t)| vk * t).sum::<c64>();
        }
    }

    /// `q = Fc V + Ex` of the last [`FiniteElements::respond`].
    pub fn amplitudes(&self, ws: &FeWorkspace, v: &[c64]) -> Vec<c64> {
        let m = self.n_patches() + 1;
        (0..self.n_dof)
            .map(|i| {
                let row = &ws.rhs[i * m..(i + 1) * m];
                row[m - 1] + v.iter().zip(row).map(|(vk, t)| vk * t).sum::<c64>()
            })
            .collect()
    }

    /// Loss factor of `q` at the moduli of the last respond (Eq. 20).
    pub fn loss_factor(&self, ws: &FeWorkspace, q: &[c64]) -> f64 {
        let dw: f64 = self
            .skyline
            .shear_forms
            .iter()
            .zip(&ws.moduli)
            .map(|(kg, g)| PI * g.im * kg.quadratic(q))
            .sum();
        dw / (2.0 * PI * 0.5 * self.skyline.bending_form.quadratic(q))
    }

    /// Time-averaged kinetic energy of the host, `1/4 omega^2 int b rho_b h_b |w|^2 dx` (J).
    pub fn kinetic_energy(&self, omega: f64, q: &[c64]) -> f64 {
        0.25 * omega * omega * self.skyline.host_mass_form.quadratic(q)
    }

    /// `1/2 Re(j omega (f_ext + sum V_k g_k)^H q)` (W).
    pub fn input_power(&self, omega: f64, v: &[c64], q: &[c64]) -> f64 {
        let mut s = c64::new(0.0, 0.0);
        for (i, qi) in q.iter().enumerate() {
            let mut f = self.load[i];
            for (k, vk) in v.iter().enumerate() {
                f += vk * self.control[k][i];
            }
            s += f.conj() * qi;
        }
        0.5 * (c64::new(0.0, omega) * s).re
    }

    /// `omega/2 (sum_k G_k'' q^H K_G^k q + eta_b q^H K_b q)` (W).
    pub fn dissipated_power(&self, omega: f64, ws: &FeWorkspace, q: &[c64]) -> f64 {
        let s: f64 = self
            .shear
            .iter()
            .zip(&ws.moduli)
            .map(|(kg, g)| g.im * kg.form(q))
            .sum::<f64>()
            + self.layout.beam().loss_factor * self.bending.form(q);
        0.5 * omega * s
    }

    /// `w` on element `el` from its shape-function values `n` ([`Shapes::w`]'s row 0).
    fn w_at(el: &Element, n: &[f64; MAX_ORDER + 1], q: &[c64]) -> c64 {
        let nodal: c64 =
            el.w.iter()
                .zip(n)
                .filter_map(|(d, v)| d.map(|d| q[d] * v))
                .sum();
        nodal
            + el.w_bubbles
                .iter()
                .zip(&n[4..])
                .map(|(d, v)| q[*d] * v)
                .sum::<c64>()
    }

    /// The element holding `xi` and its shape functions there.
    fn shapes_at(&self, xi: f64) -> (&Element, Shapes) {
        let a = self.layout.beam().length;
        let e = self
            .elements
            .iter()
            .position(|el| xi <= el.xi1)
            .unwrap_or(self.elements.len() - 1);
        let el = &self.elements[e];
        let h = a * (el.xi1 - el.xi0);
        let sh = shapes(
            self.order,
            (xi - el.xi0) / (el.xi1 - el.xi0),
            h,
            self.slope_scale,
        );
        (el, sh)
    }

    /// `w(xi)` (m).
    pub fn displacement(&self, q: &[c64], xi: f64) -> c64 {
        let (el, sh) = self.shapes_at(xi);
        Self::w_at(el, &sh.w[0], q)
    }

    /// The rows `c`, `c'` with `w(xi) = c^T q` (m) and `dw/dx(xi) = c'^T q`: the
    /// element's Hermite functions at `xi` (for sensors and the time-domain realization).
    pub fn transverse_rows(&self, xi: f64) -> (Vec<f64>, Vec<f64>) {
        let (el, sh) = self.shapes_at(xi);
        let (n, n1) = (&sh.w[0], &sh.w[1]);
        let (mut c, mut c1) = (vec![0.0; self.n_dof], vec![0.0; self.n_dof]);
        let dofs =
            el.w.iter()
                .copied()
                .chain(el.w_bubbles.iter().map(|d| Some(*d)));
        for (r, d) in dofs.enumerate() {
            if let Some(d) = d {
                c[d] = n[r];
                c1[d] = n1[r];
            }
        }
        (c, c1)
    }

    /// The first `count` flexural natural frequencies (Hz): fixed points
    /// `omega^2 = lambda_i(K_e + G'(omega) K_G, M)` (MODEL.md section 6) to 1e-10,
    /// skipping modes whose kinetic energy is mostly axial, as
    /// [`crate::Model::natural_frequencies`] does; by inertia bisection on the
    /// banded matrices ([`FiniteElements::natural_modes`]).
    pub fn natural_frequencies(&self, count: usize) -> Result<Vec<f64>> {
        Ok(self
            .natural_modes(count)?
            .into_iter()
            .map(|m| m.freq_hz)
            .collect())
    }

    /// The skyline store of the per-frequency path.
    pub(crate) fn skyline(&self) -> &Skyline {
        &self.skyline
    }

    /// [`FiniteElements::natural_frequencies`] by dense generalized
    /// eigen-decompositions (every eigenpair at every iterate): the check of the
    /// banded path, `O(n^3)` per iterate.
    pub fn natural_frequencies_dense(&self, count: usize) -> Result<Vec<f64>> {
        let n = self.n_dof;
        let m = self.mass.to_dense();
        let ke = self.stiffness.to_dense();
        let kgs: Vec<Mat<f64>> = self.shear.iter().map(Band::to_dense).collect();
        // w mass: the rows that the Hermite elements own.
        let mut is_w = vec![false; n];
        for el in &self.elements {
            for d in el.w_dofs() {
                is_w[d] = true;
            }
        }
        let mut out = Vec::new();
        let mut omega = 2.0 * PI * 10.0;
        for i in 0..n {
            if out.len() == count {
                break;
            }
            let mut phi_i = vec![0.0; n];
            let mut change = f64::INFINITY;
            let mut it = 0;
            while it < 100 && change >= 1e-10 {
                let mut k = ke.clone();
                for ((kg, model), a) in kgs.iter().zip(&self.moduli).zip(&self.shift) {
                    let g = model.modulus(omega * a).re;
                    for c in 0..n {
                        for r in 0..n {
                            k[(r, c)] += g * kg[(r, c)];
                        }
                    }
                }
                let (vals, vecs) = generalized_eigen(&k, &m)?;
                let next = vals[i].max(0.0).sqrt();
                change = (next - omega).abs() / next.max(f64::MIN_POSITIVE);
                omega = next;
                phi_i = (0..n).map(|r| vecs[(r, i)]).collect();
                it += 1;
            }
            if change >= 1e-10 {
                return Err(AcldError::NoConvergence {
                    what: format!(
                        "finite-element natural-frequency fixed point of mode {}",
                        i + 1
                    ),
                    iterations: it,
                    residual: change,
                });
            }
            let quad = |mask: bool| {
                let mut s = 0.0;
                for r in 0..n {
                    for c in 0..n {
                        if !mask || (is_w[r] && is_w[c]) {
                            s += phi_i[r] * m[(r, c)] * phi_i[c];
                        }
                    }
                }
                s
            };
            if quad(true) / quad(false) >= 0.5 {
                out.push(omega / (2.0 * PI));
            }
        }
        Ok(out)
    }
}

/// Largest element count accepted ([`FiniteElements::new`], `discretization.elements`,
/// `--elements`), at every order: beyond it the round-off of the assembled matrices
/// (which grows with the element count, not with the order: orders 3, 5 and 8 give
/// the same f1 to 13 digits at 1000 and at 2000 elements) reaches the answers.
/// Measured on paper-cantilever against 40 elements of order 8 (`acld modes
/// paper-cantilever --count 4 --json --damped --elements N --element-order P`;
/// `acld eval paper-cantilever --freq 100 --no-sound-power --json --elements N
/// --element-order P`): at 500 every order keeps f1 within 2.2e-7, the first
/// damped mode within 5e-6 and the loss factors within 2.5e-6; at 600-750, f1 is
/// 1.4e-5 to 4.6e-5 off; at 2000, 8.8e-4, the damped modes of order 8 do not
/// converge and the loss factors are 1e-4 to 8e-4 off.
pub const MAX_ELEMENTS: usize = 500;

/// Ascending eigenvalues and M-normalized eigenvectors of `K x = lambda M x`,
/// through `L_K^-1 M L_K^-T y = (1 / lambda) y` (`K = L_K L_K^T`): the low modes
/// are the largest eigenvalues of that form, so they keep full relative accuracy
/// although `K`'s condition number grows as `h^-4`.
fn generalized_eigen(k: &Mat<f64>, m: &Mat<f64>) -> Result<(Vec<f64>, Mat<f64>)> {
    use faer::linalg::triangular_solve::{
        solve_lower_triangular_in_place, solve_upper_triangular_in_place,
    };
    use faer::{Par, Side};
    let n = k.nrows();
    let fail = |what: &str| AcldError::NoConvergence {
        what: what.into(),
        iterations: 0,
        residual: f64::NAN,
    };
    let llt = k
        .llt(Side::Lower)
        .map_err(|_| fail("Cholesky factorization of K_e + G' K_G (not positive definite)"))?;
    let l = llt.L();
    let mut c = m.clone();
    solve_lower_triangular_in_place(l, c.as_mut(), Par::Seq);
    let mut c = c.transpose().to_owned();
    solve_lower_triangular_in_place(l, c.as_mut(), Par::Seq);
    for i in 0..n {
        for j in 0..i {
            let v = 0.5 * (c[(i, j)] + c[(j, i)]);
            c[(i, j)] = v;
            c[(j, i)] = v;
        }
    }
    let evd = c
        .self_adjoint_eigen(Side::Lower)
        .map_err(|_| fail("symmetric eigen-decomposition"))?;
    // Ascending mu: descending lambda; reverse.
    let vals = (0..n).rev().map(|i| 1.0 / evd.S()[i]).collect();
    let u = evd.U();
    let mut phi = Mat::<f64>::from_fn(n, n, |r, c| u[(r, n - 1 - c)]);
    solve_upper_triangular_in_place(l.transpose(), phi.as_mut(), Par::Seq);
    // M-normalize.
    for c in 0..n {
        let mut s = 0.0;
        for i in 0..n {
            for j in 0..n {
                s += phi[(i, c)] * m[(i, j)] * phi[(j, c)];
            }
        }
        let inv = 1.0 / s.sqrt();
        for i in 0..n {
            phi[(i, c)] *= inv;
        }
    }
    Ok((vals, phi))
}

/// The per-frequency buffers of [`FiniteElements::respond`].
#[derive(Clone, Debug)]
pub struct FeWorkspace {
    z: Vec<c64>,
    profile: Vec<c64>,
    inv_pivots: Vec<c64>,
    factored: Option<crate::fe_frequency::Factored>,
    rhs: Vec<c64>,
    kt: Vec<c64>,
    reach: Vec<usize>,
    moduli: Vec<c64>,
    /// A bare beam's modal amplitudes `y = D^-1 Phi^T f_ext`, real and imaginary parts.
    modal: Option<(Vec<f64>, Vec<f64>)>,
    /// Whether `modal` holds the last response's (else the profile or band LU gave it).
    modal_valid: bool,
    problem: ControlProblem,
}

impl FeWorkspace {
    /// The transfer `T = [Fc | Ex]` of the last [`FiniteElements::respond`],
    /// row-major `n x (patches + 1)`.
    pub fn transfer(&self) -> &[c64] {
        &self.rhs
    }
    /// The control problem of the last [`FiniteElements::pencil_into`].
    pub fn problem(&self) -> &ControlProblem {
        &self.problem
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::layout::Method;

    /// A bare beam's modal solve equals the profile `L D L^T` (the path it
    /// replaces) and the pivoting band LU to rounding (2e-11 of the largest
    /// entry of `T`), and its `T^H K_b T` the
    /// congruence (2e-11), on the default discretization (order 8, 10 elements) of the
    /// paper's beams, damped (the evaluator's 1e-3) and undamped, 1 Hz - 10 kHz.
    #[test]
    fn bare_modes_equal_profile_factor() {
        for name in ["paper-ss", "paper-clamped", "paper-cantilever"] {
            for eta in [1e-3, 0.0] {
                let mut s = crate::scenarios::builtin(name).unwrap().bare(eta);
                s.discretization.method = Method::Elements;
                s.discretization.order = 8;
                let fast = FiniteElements::new(&Layout::new(s).unwrap(), 10).unwrap();
                assert!(fast.bare_modes.is_some(), "{name}: no modes");
                let mut slow = fast.clone();
                slow.bare_modes = None;
                let (mut a, mut b, mut c) = (fast.workspace(), slow.workspace(), slow.workspace());
                for f in [1.0, 37.0, 250.0, 1234.5, 10_000.0] {
                    let w = 2.0 * PI * f;
                    fast.respond(w, &mut a).unwrap();
                    fast.pencil_into(w, &mut a);
                    slow.respond(w, &mut b).unwrap();
                    slow.pencil_into(w, &mut b);
                    slow.respond_pivoting(w, &mut c).unwrap();
                    let (ta, tb, tc) = (fast.column(&a, 0), slow.column(&b, 0), slow.column(&c, 0));
                    let scale = tb.iter().map(|v| v.norm()).fold(0.0, f64::max);
                    for (other, how) in [(&tb, "profile"), (&tc, "band LU")] {
                        let e = ta
                            .iter()
                            .zip(other)
                            .map(|(x, y)| (x - y).norm())
                            .fold(0.0, f64::max);
                        // Measured at most 6.5e-12 (cantilever, 10 kHz, against
                        // the profile); the profile and the band LU differ by 1e-12.
                        assert!(
                            e <= 2e-11 * scale,
                            "{name} eta {eta} {f} Hz vs {how}: {:e}",
                            e / scale
                        );
                    }
                    let (ra, rb) = (a.problem.reference[(0, 0)], b.problem.reference[(0, 0)]);
                    assert!(
                        // Measured 3.4e-12 (cantilever, 37 Hz).
                        (ra - rb).norm() <= 2e-11 * rb.norm(),
                        "{name} eta {eta} {f} Hz: B {ra} vs {rb}"
                    );
                }
            }
        }
    }

    /// The kernels compiled for the run-time instruction set (`solve_at`,
    /// `pencil_into` and `Form::quadratic` through pulp's dispatcher) give the
    /// same numbers as their bodies compiled for the baseline target (called
    /// directly): no fused multiply-add or reassociation enters, only wider
    /// registers. Paper beams, one and two patches, paper and layerwise
    /// kinematics, the bare beams' modal route, order 8 at 10 elements.
    #[test]
    fn dispatched_kernels_equal_baseline() {
        for name in ["paper-ss", "paper-clamped", "paper-cantilever"] {
            for (two, layerwise, bare) in [
                (false, false, false),
                (true, false, false),
                (false, true, false),
                (true, true, false),
                (false, false, true),
            ] {
                let mut s = crate::scenarios::paper_beam(name, two, layerwise);
                if bare {
                    s = s.bare(1e-3);
                }
                let fe = FiniteElements::new(&Layout::new(s).unwrap(), 10).unwrap();
                assert_eq!(fe.bare_modes.is_some(), bare);
                let (mut a, mut b) = (fe.workspace(), fe.workspace());
                for f in [1.0, 37.0, 250.0, 1234.5, 10_000.0] {
                    let w = 2.0 * PI * f;
                    fe.moduli_into(w, &mut a).unwrap();
                    fe.moduli_into(w, &mut b).unwrap();
                    fe.solve_at(w, &mut a).unwrap();
                    fe.solve_at_inline(w, &mut b).unwrap();
                    fe.pencil_into(w, &mut a);
                    fe.pencil_inline(w, &mut b);
                    let label = format!("{name} two={two} layerwise={layerwise} {f} Hz");
                    let scale = b.rhs.iter().map(|v| v.norm()).fold(0.0, f64::max);
                    let e = a
                        .rhs
                        .iter()
                        .zip(&b.rhs)
                        .map(|(x, y)| (x - y).norm())
                        .fold(0.0, f64::max);
                    assert!(e <= 1e-15 * scale, "{label}: T {:e}", e / scale);
                    for (x, y) in [
                        (&a.problem.dissipation, &b.problem.dissipation),
                        (&a.problem.reference, &b.problem.reference),
                    ] {
                        let scale = (0..y.nrows())
                            .flat_map(|r| (0..y.ncols()).map(move |c| (r, c)))
                            .map(|rc| y[rc].norm())
                            .fold(0.0, f64::max);
                        for r in 0..y.nrows() {
                            for c in 0..y.ncols() {
                                let e = (x[(r, c)] - y[(r, c)]).norm();
                                assert!(e <= 1e-15 * scale, "{label}: pencil {:e}", e / scale);
                            }
                        }
                    }
                    let q = fe.amplitudes(&a, &vec![c64::new(30.0, -20.0); fe.n_patches()]);
                    let (x, y) = (
                        fe.skyline.host_mass_form.quadratic(&q),
                        fe.skyline.host_mass_form.quadratic_inline(&q),
                    );
                    assert!(
                        (x - y).abs() <= 1e-15 * y.abs(),
                        "{label}: KE form {x} vs {y}"
                    );
                }
            }
        }
    }
}
