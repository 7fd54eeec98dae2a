//! The per-frequency path of the finite elements ([`crate::fe::FiniteElements::respond`]):
//! the dynamic stiffness `Z = K_e - omega^2 M + sum_k G_k K_G^k + j eta_b K_b`
//! (Eq. 15) is complex symmetric, so it is factored as `Z = L D L^T` without
//! pivoting in a skyline (variable-band) store whose profile is that of the
//! element matrices: rows off the patch span 4 dofs, rows on it 7, where the
//! fixed band of [`crate::fe::band_solve`] spans 15 everywhere. No fill-in leaves
//! the profile, so the work is that of the symmetric profile, about a fifth of
//! the pivoting band LU's.
//!
//! Elimination without interchanges is backward stable when the factors do not
//! grow: [`Skyline::factor`] measures `max_i sum_k |l_ik|^2 |d_k|` (which bounds
//! `|L| |D| |L^T|` entrywise through Cauchy-Schwarz) against `max |Z|`, and the
//! smallest pivot against the largest; past [`GROWTH_LIMIT`] or
//! [`crate::response::SINGULAR_PIVOT`] the caller falls back to the pivoting
//! band LU (a leading block of the beam near its own resonance, undamped).

use crate::fe::Band;
use num_complex::Complex64 as c64;

/// The largest growth `max_i sum_k |l_ik|^2 |d_k| / max |Z|` accepted from the
/// unpivoted factorization (its backward error is at most about `n eps` times this).
pub const GROWTH_LIMIT: f64 = 1e4;

/// The frequency-independent matrices in one skyline profile, and each energy
/// form as a list of lower-triangle entries.
#[derive(Clone, Debug)]
pub struct Skyline {
    n: usize,
    /// First column stored in row `i`.
    first: Vec<usize>,
    /// Row `i` occupies `start[i]..start[i + 1]` (columns `first[i]..=i`).
    start: Vec<usize>,
    stiffness: Vec<f64>,
    mass: Vec<f64>,
    bending: Vec<f64>,
    shear: Vec<Vec<f64>>,
    /// The entries of `shear[k]` outside which it is zero.
    shear_spans: Vec<std::ops::Range<usize>>,
    /// `K_b`, `K_G^k` and the host's mass as lower-triangle forms.
    pub(crate) bending_form: Form,
    pub(crate) shear_forms: Vec<Form>,
    pub(crate) host_mass_form: Form,
}

/// A real symmetric matrix by its nonzero lower-triangle entries: the diagonal
/// `(i, v)` and the strict lower triangle `(i, j, v)`, `i > j` (split so that the
/// loops carry no branch), and the rows `rows` it touches.
#[derive(Clone, Debug, Default)]
pub struct Form {
    diagonal: Vec<(u32, f64)>,
    entries: Vec<(u32, u32, f64)>,
    rows: std::ops::Range<usize>,
}

impl Form {
    fn new(band: &Band) -> Form {
        let n = band.n();
        let (mut diagonal, mut entries) = (Vec::new(), Vec::new());
        let (mut lo, mut hi) = (n, 0);
        for i in 0..n {
            for j in i.saturating_sub(band.half())..=i {
                let v = band.get(i, j);
                if v != 0.0 {
                    if i == j {
                        diagonal.push((i as u32, v));
                    } else {
                        entries.push((i as u32, j as u32, v));
                    }
                    lo = lo.min(j);
                    hi = hi.max(i + 1);
                }
            }
        }
        Form {
            diagonal,
            entries,
            rows: lo.min(hi)..hi,
        }
    }

    /// `x^H K x` for real symmetric `K`, compiled for the best instruction set
    /// found at run time.
    pub fn quadratic(&self, x: &[c64]) -> f64 {
        pulp::Arch::new().dispatch(Quadratic { form: self, x })
    }

    /// [`Form::quadratic`]'s body (inlines into a dispatched caller).
    #[inline(always)]
    pub(crate) fn quadratic_inline(&self, x: &[c64]) -> f64 {
        let (mut d, mut o) = (0.0, 0.0);
        for &(i, v) in &self.diagonal {
            d += v * x[i as usize].norm_sqr();
        }
        for &(i, j, v) in &self.entries {
            let (a, b) = (x[i as usize], x[j as usize]);
            o += v * (a.re * b.re + a.im * b.im);
        }
        d + 2.0 * o
    }

    /// `T^H K T` (`m x m`, row-major into `out`) for `T` row-major `n x m`, with
    /// `y` scratch of `n m`.
    #[inline(always)]
    pub fn congruence(&self, t: &[c64], m: usize, y: &mut [c64], out: &mut [c64]) {
        match m {
            1 => self.congruence_m::<1>(t, y, out),
            2 => self.congruence_m::<2>(t, y, out),
            3 => self.congruence_m::<3>(t, y, out),
            _ => self.congruence_any(t, m, y, out),
        }
    }

    /// [`Form::congruence`] for `M` columns (unrolled).
    #[inline(always)]
    fn congruence_m<const M: usize>(&self, t: &[c64], y: &mut [c64], out: &mut [c64]) {
        let (t, _) = t.as_chunks::<M>();
        let (y, _) = y.as_chunks_mut::<M>();
        let rows = self.rows.clone();
        y[rows.clone()].fill([c64::new(0.0, 0.0); M]);
        for &(i, v) in &self.diagonal {
            let i = i as usize;
            let ti = t[i];
            for c in 0..M {
                y[i][c] += v * ti[c];
            }
        }
        for &(i, j, v) in &self.entries {
            let (i, j) = (i as usize, j as usize);
            let (ti, tj) = (t[i], t[j]);
            for c in 0..M {
                y[i][c] += v * tj[c];
                y[j][c] += v * ti[c];
            }
        }
        let mut acc = [[c64::new(0.0, 0.0); M]; M];
        for (ti, yi) in t[rows.clone()].iter().zip(&y[rows]) {
            for r in 0..M {
                let tc = ti[r].conj();
                for c in 0..M {
                    acc[r][c] += tc * yi[c];
                }
            }
        }
        for r in 0..M {
            out[r * M..(r + 1) * M].copy_from_slice(&acc[r]);
        }
    }

    #[inline(always)]
    fn congruence_any(&self, t: &[c64], m: usize, y: &mut [c64], out: &mut [c64]) {
        let rows = self.rows.clone();
        y[rows.start * m..rows.end * m].fill(c64::new(0.0, 0.0));
        for &(i, v) in &self.diagonal {
            let i = i as usize;
            for c in 0..m {
                y[i * m + c] += v * t[i * m + c];
            }
        }
        for &(i, j, v) in &self.entries {
            let (i, j) = (i as usize, j as usize);
            for c in 0..m {
                y[i * m + c] += v * t[j * m + c];
                y[j * m + c] += v * t[i * m + c];
            }
        }
        out[..m * m].fill(c64::new(0.0, 0.0));
        for i in rows {
            let (ti, yi) = (&t[i * m..(i + 1) * m], &y[i * m..(i + 1) * m]);
            for (r, tr) in ti.iter().enumerate() {
                let tc = tr.conj();
                for (c, yc) in yi.iter().enumerate() {
                    out[r * m + c] += tc * yc;
                }
            }
        }
    }
}

/// [`Form::quadratic`] compiled for the best instruction set found at run time.
struct Quadratic<'a> {
    form: &'a Form,
    x: &'a [c64],
}

impl pulp::WithSimd for Quadratic<'_> {
    type Output = f64;
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) -> f64 {
        self.form.quadratic_inline(self.x)
    }
}

/// `sum_k a_k b_k` with four independent partial sums (the profile's rows are
/// short; one running sum would make each product wait on the last addition).
#[inline(always)]
fn dot(a: &[c64], b: &[c64]) -> c64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let (ac, ar) = a.as_chunks::<4>();
    let (bc, br) = b.as_chunks::<4>();
    let mut acc = [c64::new(0.0, 0.0); 4];
    for (x, y) in ac.iter().zip(bc) {
        for t in 0..4 {
            acc[t] += x[t] * y[t];
        }
    }
    let mut s = (acc[0] + acc[1]) + (acc[2] + acc[3]);
    for (x, y) in ar.iter().zip(br) {
        s += x * y;
    }
    s
}

/// The outcome of [`Skyline::factor`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Factored {
    /// `max_i sum_k |l_ik|^2 |d_k| / max |Z|`.
    pub growth: f64,
    /// Smallest and largest `|d_i|`.
    pub pivots: (f64, f64),
}

impl Factored {
    /// Whether the unpivoted factors may be used (finite, growth and pivot ratio in bounds).
    pub fn usable(&self) -> bool {
        let (lo, hi) = self.pivots;
        self.growth.is_finite()
            && self.growth <= GROWTH_LIMIT
            && lo.is_finite()
            && lo > crate::response::SINGULAR_PIVOT * hi
    }
}

impl Skyline {
    /// The profile of `K_e + M + K_b + sum K_G` and every matrix in it.
    pub fn new(
        stiffness: &Band,
        mass: &Band,
        bending: &Band,
        shear_bands: &[Band],
        host_mass: &Band,
    ) -> Skyline {
        let shear = shear_bands;
        let n = stiffness.n();
        let half = stiffness.half();
        let nonzero = |i: usize, j: usize| {
            stiffness.get(i, j) != 0.0
                || mass.get(i, j) != 0.0
                || bending.get(i, j) != 0.0
                || shear.iter().any(|k| k.get(i, j) != 0.0)
        };
        let first: Vec<usize> = (0..n)
            .map(|i| {
                (i.saturating_sub(half)..i)
                    .find(|&j| nonzero(i, j))
                    .unwrap_or(i)
            })
            .collect();
        let mut start = Vec::with_capacity(n + 1);
        start.push(0);
        for i in 0..n {
            start.push(start[i] + i + 1 - first[i]);
        }
        let pack = |b: &Band| -> Vec<f64> {
            (0..n)
                .flat_map(|i| (first[i]..=i).map(move |j| (i, j)))
                .map(|(i, j)| b.get(i, j))
                .collect()
        };
        let shear: Vec<Vec<f64>> = shear.iter().map(pack).collect();
        let shear_spans = shear
            .iter()
            .map(|k| {
                let lo = k.iter().position(|v| *v != 0.0).unwrap_or(0);
                let hi = k.iter().rposition(|v| *v != 0.0).map_or(0, |i| i + 1);
                lo..hi.max(lo)
            })
            .collect();
        Skyline {
            n,
            shear_spans,
            stiffness: pack(stiffness),
            mass: pack(mass),
            bending: pack(bending),
            bending_form: Form::new(bending),
            shear_forms: shear_bands.iter().map(Form::new).collect(),
            shear,
            host_mass_form: Form::new(host_mass),
            first,
            start,
        }
    }

    /// Entries stored.
    pub fn len(&self) -> usize {
        self.start[self.n]
    }

    /// Whether no entries are stored.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// `Z` at `omega` into `z` (length [`Skyline::len`]); returns `max |Z_ij|`
    /// (as `|re| + |im|`).
    #[inline(always)]
    pub fn assemble(&self, omega: f64, eta_b: f64, moduli: &[c64], z: &mut [c64]) -> f64 {
        let w2 = omega * omega;
        let z = &mut z[..self.len()];
        if eta_b == 0.0 {
            for ((zv, k), m) in z.iter_mut().zip(&self.stiffness).zip(&self.mass) {
                *zv = c64::new(k - w2 * m, 0.0);
            }
        } else {
            for (((zv, k), m), b) in z
                .iter_mut()
                .zip(&self.stiffness)
                .zip(&self.mass)
                .zip(&self.bending)
            {
                *zv = c64::new(k - w2 * m, eta_b * b);
            }
        }
        // Each patch's shear only over the entries where it is nonzero.
        for ((kg, span), g) in self.shear.iter().zip(&self.shear_spans).zip(moduli) {
            for (zv, v) in z[span.clone()].iter_mut().zip(&kg[span.clone()]) {
                *zv += g * v;
            }
        }
        z.iter()
            .map(|v| v.re.abs() + v.im.abs())
            .fold(0.0, f64::max)
    }

    /// `Z = L D L^T` in place (`L` unit lower below the diagonal, `D` on it), no
    /// interchanges, and `1 / d_i` into `inv` (length `n`); `z_max` is
    /// `max |Z_ij|` from [`Skyline::assemble`]. Magnitudes in the growth and
    /// pivot checks are `|re| + |im|` (within `sqrt 2` of the modulus; no `hypot`
    /// in the loop).
    #[inline(always)]
    pub fn factor(&self, z: &mut [c64], z_max: f64, inv: &mut [c64]) -> Factored {
        let l1 = |v: c64| v.re.abs() + v.im.abs();
        let (mut lo, mut hi, mut grow) = (f64::INFINITY, 0.0f64, 0.0f64);
        for i in 0..self.n {
            let (fi, si) = (self.first[i], self.start[i]);
            let (done, row) = z.split_at_mut(si);
            let row = &mut row[..i + 1 - fi];
            // g_ij = z_ij - sum_k g_ik l_jk (g_ik = l_ik d_k, still in the row).
            for j in fi + 1..i {
                let (fj, sj) = (self.first[j], self.start[j]);
                let k0 = fi.max(fj);
                if k0 >= j {
                    continue;
                }
                let lj = &done[sj + k0 - fj..sj + j - fj];
                let (gi, rest) = row.split_at_mut(j - fi);
                rest[0] -= dot(&gi[k0 - fi..], lj);
            }
            // l_ij = g_ij / d_j; d_i = z_ii - sum_j g_ij l_ij.
            let (lrow, diag) = row.split_at_mut(i - fi);
            let mut d = diag[0];
            let mut sum = 0.0;
            for (g, dinv) in lrow.iter_mut().zip(&inv[fi..i]) {
                let l = *g * dinv;
                d -= *g * l;
                sum += l1(*g) * l1(l);
                *g = l;
            }
            diag[0] = d;
            let mag = l1(d);
            inv[i] = if mag > 0.0 {
                d.inv()
            } else {
                c64::new(0.0, 0.0)
            };
            lo = lo.min(mag);
            hi = hi.max(mag);
            grow = grow.max(sum + mag);
        }
        Factored {
            growth: if z_max > 0.0 {
                grow / z_max
            } else {
                f64::INFINITY
            },
            pivots: (if lo.is_nan() { 0.0 } else { lo }, hi),
        }
    }

    /// The pivots `d_i` of the last [`Skyline::factor`] of `z`.
    pub fn diagonal<'a>(&'a self, z: &'a [c64]) -> impl Iterator<Item = c64> + 'a {
        (0..self.n).map(move |i| z[self.start[i] + i - self.first[i]])
    }

    /// Solves `L D L^T X = R` for `R` row-major `n x m`, in place, with the
    /// inverse pivots `inv` of [`Skyline::factor`].
    #[inline(always)]
    pub fn solve(&self, z: &[c64], inv: &[c64], r: &mut [c64], m: usize) {
        match m {
            1 => self.solve_m::<1>(z, inv, r),
            2 => self.solve_m::<2>(z, inv, r),
            3 => self.solve_m::<3>(z, inv, r),
            _ => self.solve_any(z, inv, r, m),
        }
    }

    /// [`Skyline::solve`] for `M` right-hand sides (unrolled).
    #[inline(always)]
    fn solve_m<const M: usize>(&self, z: &[c64], inv: &[c64], r: &mut [c64]) {
        let n = self.n;
        let (rows, _) = r.as_chunks_mut::<M>();
        let rows = &mut rows[..n];
        for i in 0..n {
            let (fi, si) = (self.first[i], self.start[i]);
            let (head, tail) = rows.split_at_mut(i);
            // Two partial sums per column (even and odd k), as in `dot`.
            let zero = [c64::new(0.0, 0.0); M];
            let (mut a0, mut a1) = (zero, zero);
            let (lc, lr) = z[si..si + i - fi].as_chunks::<2>();
            let (bc, br) = head[fi..i].as_chunks::<2>();
            for (l, b) in lc.iter().zip(bc) {
                for c in 0..M {
                    a0[c] += l[0] * b[0][c];
                    a1[c] += l[1] * b[1][c];
                }
            }
            for (l, b) in lr.iter().zip(br) {
                for c in 0..M {
                    a0[c] += l * b[c];
                }
            }
            for c in 0..M {
                tail[0][c] -= a0[c] + a1[c];
            }
        }
        for (row, d) in rows.iter_mut().zip(inv) {
            for v in row.iter_mut() {
                *v *= d;
            }
        }
        for i in (0..n).rev() {
            let (fi, si) = (self.first[i], self.start[i]);
            let (head, tail) = rows.split_at_mut(i);
            let x = tail[0];
            for (l, b) in z[si..si + i - fi].iter().zip(&mut head[fi..i]) {
                for c in 0..M {
                    b[c] -= l * x[c];
                }
            }
        }
    }

    #[inline(always)]
    fn solve_any(&self, z: &[c64], inv: &[c64], r: &mut [c64], m: usize) {
        let n = self.n;
        for i in 0..n {
            let (fi, si) = (self.first[i], self.start[i]);
            let (head, tail) = r.split_at_mut(i * m);
            let ri = &mut tail[..m];
            for (k, l) in (fi..i).zip(&z[si..si + i - fi]) {
                for (a, b) in ri.iter_mut().zip(&head[k * m..(k + 1) * m]) {
                    *a -= l * b;
                }
            }
        }
        for (row, d) in r.chunks_exact_mut(m).zip(inv) {
            for v in row.iter_mut() {
                *v *= d;
            }
        }
        for i in (0..n).rev() {
            let (fi, si) = (self.first[i], self.start[i]);
            let (head, tail) = r.split_at_mut(i * m);
            let ri = &tail[..m];
            for (k, l) in (fi..i).zip(&z[si..si + i - fi]) {
                for (a, b) in head[k * m..(k + 1) * m].iter_mut().zip(ri.iter()) {
                    *a -= l * b;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fe::FiniteElements;
    use crate::layout::Layout;

    /// The kernels before the partial sums (one running sum per entry), kept as
    /// the reference of the faster ones.
    impl Skyline {
        fn factor_sequential(&self, z: &mut [c64], z_max: f64, inv: &mut [c64]) -> Factored {
            let l1 = |v: c64| v.re.abs() + v.im.abs();
            let (mut lo, mut hi, mut grow) = (f64::INFINITY, 0.0f64, 0.0f64);
            for i in 0..self.n {
                let (fi, si) = (self.first[i], self.start[i]);
                let (done, row) = z.split_at_mut(si);
                let row = &mut row[..i + 1 - fi];
                // g_ij = z_ij - sum_k g_ik l_jk (g_ik = l_ik d_k, still in the row).
                for j in fi + 1..i {
                    let (fj, sj) = (self.first[j], self.start[j]);
                    let k0 = fi.max(fj);
                    if k0 >= j {
                        continue;
                    }
                    let lj = &done[sj + k0 - fj..sj + j - fj];
                    let (gi, rest) = row.split_at_mut(j - fi);
                    let mut s = rest[0];
                    for (g, l) in gi[k0 - fi..].iter().zip(lj) {
                        s -= g * l;
                    }
                    rest[0] = s;
                }
                // l_ij = g_ij / d_j; d_i = z_ii - sum_j g_ij l_ij.
                let (lrow, diag) = row.split_at_mut(i - fi);
                let mut d = diag[0];
                let mut sum = 0.0;
                for (g, dinv) in lrow.iter_mut().zip(&inv[fi..i]) {
                    let l = *g * dinv;
                    d -= *g * l;
                    sum += l1(*g) * l1(l);
                    *g = l;
                }
                diag[0] = d;
                let mag = l1(d);
                inv[i] = if mag > 0.0 {
                    d.inv()
                } else {
                    c64::new(0.0, 0.0)
                };
                lo = lo.min(mag);
                hi = hi.max(mag);
                grow = grow.max(sum + mag);
            }
            Factored {
                growth: if z_max > 0.0 {
                    grow / z_max
                } else {
                    f64::INFINITY
                },
                pivots: (if lo.is_nan() { 0.0 } else { lo }, hi),
            }
        }

        fn solve_sequential<const M: usize>(&self, z: &[c64], inv: &[c64], r: &mut [c64]) {
            let n = self.n;
            let (rows, _) = r.as_chunks_mut::<M>();
            let rows = &mut rows[..n];
            for i in 0..n {
                let (fi, si) = (self.first[i], self.start[i]);
                let (head, tail) = rows.split_at_mut(i);
                let mut acc = tail[0];
                for (l, b) in z[si..si + i - fi].iter().zip(&head[fi..i]) {
                    for c in 0..M {
                        acc[c] -= l * b[c];
                    }
                }
                tail[0] = acc;
            }
            for (row, d) in rows.iter_mut().zip(inv) {
                for v in row.iter_mut() {
                    *v *= d;
                }
            }
            for i in (0..n).rev() {
                let (fi, si) = (self.first[i], self.start[i]);
                let (head, tail) = rows.split_at_mut(i);
                let x = tail[0];
                for (l, b) in z[si..si + i - fi].iter().zip(&mut head[fi..i]) {
                    for c in 0..M {
                        b[c] -= l * x[c];
                    }
                }
            }
        }
    }

    /// The factor and solve with partial sums equal the sequential ones to
    /// rounding, on the default discretization (order 8, 10 elements) of the
    /// paper's beams, with one and two patches, over 1 Hz - 10 kHz.
    #[test]
    fn partial_sums_equal_sequential_kernels() {
        for name in ["paper-ss", "paper-clamped", "paper-cantilever"] {
            for two in [false, true] {
                let s = crate::scenarios::paper_beam(name, two, false);
                let layout = Layout::new(s).unwrap();
                let fe = FiniteElements::new(&layout, 10).unwrap();
                let sky = fe.skyline();
                let n = fe.n_dof();
                let m = fe.n_patches() + 1;
                let eta_b = layout.beam().loss_factor;
                for f in [1.0, 37.0, 250.0, 1234.5, 10_000.0] {
                    let w = 2.0 * std::f64::consts::PI * f;
                    let g = fe.moduli_at(w);
                    let mut a = vec![c64::new(0.0, 0.0); sky.len()];
                    let z_max = sky.assemble(w, eta_b, &g, &mut a);
                    let mut b = a.clone();
                    let (mut ia, mut ib) =
                        (vec![c64::new(0.0, 0.0); n], vec![c64::new(0.0, 0.0); n]);
                    let fa = sky.factor(&mut a, z_max, &mut ia);
                    let fb = sky.factor_sequential(&mut b, z_max, &mut ib);
                    assert!(fa.usable() && fb.usable(), "{name} {f} Hz");
                    let scale = b.iter().map(|v| v.norm()).fold(0.0, f64::max);
                    let e = a
                        .iter()
                        .zip(&b)
                        .map(|(x, y)| (x - y).norm())
                        .fold(0.0, f64::max);
                    assert!(e <= 1e-12 * scale, "{name} two={two} {f} Hz: factors {e:e}");
                    let rhs: Vec<c64> = (0..n * m)
                        .map(|k| c64::new((k as f64 * 0.37).sin(), (k as f64 * 0.11).cos()))
                        .collect();
                    let (mut xa, mut xb) = (rhs.clone(), rhs.clone());
                    sky.solve(&a, &ia, &mut xa, m);
                    match m {
                        2 => sky.solve_sequential::<2>(&b, &ib, &mut xb),
                        3 => sky.solve_sequential::<3>(&b, &ib, &mut xb),
                        _ => unreachable!(),
                    }
                    let scale = xb.iter().map(|v| v.norm()).fold(0.0, f64::max);
                    let e = xa
                        .iter()
                        .zip(&xb)
                        .map(|(x, y)| (x - y).norm())
                        .fold(0.0, f64::max);
                    assert!(e <= 1e-12 * scale, "{name} two={two} {f} Hz: solve {e:e}");
                }
            }
        }
    }
}
