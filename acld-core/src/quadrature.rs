//! Gauss-Legendre quadrature on [-1, 1] and composite rules (used for every
//! integral of Eqs. 12-14 and for the angles of Eq. 25).

use std::f64::consts::PI;

/// An `n`-point Gauss-Legendre rule on [-1, 1].
#[derive(Clone, Debug, PartialEq)]
pub struct GaussLegendre {
    /// Nodes in increasing order.
    pub nodes: Vec<f64>,
    /// Weights (positive, summing to 2).
    pub weights: Vec<f64>,
}

/// `P_n(x)` and `P_n'(x)` by the three-term recurrence.
fn legendre(n: usize, x: f64) -> (f64, f64) {
    let (mut p0, mut p1) = (1.0, x);
    if n == 0 {
        return (1.0, 0.0);
    }
    for k in 2..=n {
        let kf = k as f64;
        let p2 = ((2.0 * kf - 1.0) * x * p1 - (kf - 1.0) * p0) / kf;
        p0 = p1;
        p1 = p2;
    }
    // P_n' = n (x P_n - P_{n-1}) / (x^2 - 1); nodes are interior so x^2 < 1.
    let dp = n as f64 * (x * p1 - p0) / (x * x - 1.0);
    (p1, dp)
}

impl GaussLegendre {
    /// The rule of `order` points: Newton iteration on `P_n` from Tricomi's
    /// initial guess; nodes and weights to ~1e-15 for orders up to several hundred.
    pub fn new(order: usize) -> Self {
        let n = order;
        let mut nodes = vec![0.0; n];
        let mut weights = vec![0.0; n];
        let nf = n as f64;
        for i in 0..n.div_ceil(2) {
            // i-th largest root.
            let theta = PI * (4.0 * i as f64 + 3.0) / (4.0 * nf + 2.0);
            let mut x = (1.0 - (nf - 1.0) / (8.0 * nf * nf * nf)) * theta.cos();
            if n % 2 == 1 && i == n / 2 {
                x = 0.0;
            }
            let mut dp = legendre(n, x).1;
            for _ in 0..100 {
                let (p, d) = legendre(n, x);
                let dx = p / d;
                x -= dx;
                dp = d;
                if dx.abs() <= 1e-16 * x.abs().max(1e-3) {
                    break;
                }
            }
            // Refresh the derivative at the final node.
            let d = legendre(n, x).1;
            if d.is_finite() {
                dp = d;
            }
            let w = 2.0 / ((1.0 - x * x) * dp * dp);
            nodes[n - 1 - i] = x;
            weights[n - 1 - i] = w;
            nodes[i] = -x;
            weights[i] = w;
        }
        Self { nodes, weights }
    }

    /// Number of points.
    pub fn order(&self) -> usize {
        self.nodes.len()
    }

    /// Nodes and weights mapped to [lo, hi].
    pub fn mapped(&self, lo: f64, hi: f64) -> (Vec<f64>, Vec<f64>) {
        let (c, h) = (0.5 * (lo + hi), 0.5 * (hi - lo));
        let x = self.nodes.iter().map(|t| c + h * t).collect();
        let w = self.weights.iter().map(|w| h * w).collect();
        (x, w)
    }
}

/// Nodes and weights of a composite rule on [lo, hi]: `panels` equal panels,
/// each with an `order`-point Gauss-Legendre rule.
pub fn composite(lo: f64, hi: f64, panels: usize, order: usize) -> (Vec<f64>, Vec<f64>) {
    let gl = GaussLegendre::new(order);
    let mut x = Vec::with_capacity(panels * order);
    let mut w = Vec::with_capacity(panels * order);
    let width = (hi - lo) / panels as f64;
    for p in 0..panels {
        let a = lo + p as f64 * width;
        let b = if p + 1 == panels { hi } else { a + width };
        let (c, h) = (0.5 * (a + b), 0.5 * (b - a));
        for (t, wt) in gl.nodes.iter().zip(&gl.weights) {
            x.push(c + h * t);
            w.push(h * wt);
        }
    }
    (x, w)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn monomial_error(gl: &GaussLegendre, k: usize) -> f64 {
        let exact = if k % 2 == 1 {
            0.0
        } else {
            2.0 / (k as f64 + 1.0)
        };
        let q: f64 = gl
            .nodes
            .iter()
            .zip(&gl.weights)
            .map(|(x, w)| w * x.powi(k as i32))
            .sum();
        (q - exact).abs()
    }

    #[test]
    fn exact_for_degree_2n_minus_1() {
        for n in (1..=40).chain([64, 100, 150, 200, 256]) {
            let gl = GaussLegendre::new(n);
            assert_eq!(gl.order(), n);
            let mut worst: f64 = 0.0;
            for k in 0..2 * n {
                worst = worst.max(monomial_error(&gl, k));
            }
            assert!(worst < 5e-15, "n = {n}: worst monomial error {worst:e}");
            // Degree 2n is not exact: the test can fail.
            if n <= 20 {
                assert!(monomial_error(&gl, 2 * n) > 1e-14, "n = {n}");
            }
        }
    }

    #[test]
    fn weights_sum_to_two_and_nodes_are_roots() {
        for n in [1, 2, 3, 7, 20, 51, 100, 200, 400] {
            let gl = GaussLegendre::new(n);
            let s: f64 = gl.weights.iter().sum();
            assert!((s - 2.0).abs() < 1e-14, "n = {n}: sum {s}");
            assert!(gl.weights.iter().all(|w| *w > 0.0));
            assert!(gl.nodes.windows(2).all(|p| p[0] < p[1]));
            for &x in &gl.nodes {
                let (p, d) = legendre(n, x);
                assert!((p / d).abs() < 1e-15, "n = {n}, x = {x}");
            }
        }
    }

    #[test]
    fn known_five_point_rule() {
        let gl = GaussLegendre::new(5);
        let x2 = (5.0 - 2.0 * (10.0f64 / 7.0).sqrt()).sqrt() / 3.0;
        let w2 = (322.0 + 13.0 * 70f64.sqrt()) / 900.0;
        assert!((gl.nodes[3] - x2).abs() < 1e-16);
        assert!((gl.weights[3] - w2).abs() < 1e-15);
        assert!((gl.weights[2] - 128.0 / 225.0).abs() < 1e-15);
        assert_eq!(gl.nodes[2], 0.0);
    }

    #[test]
    fn large_order_integrates_oscillatory_function() {
        // int_{-1}^{1} cos(50 x) dx = 2 sin(50)/50.
        let gl = GaussLegendre::new(200);
        let q: f64 = gl
            .nodes
            .iter()
            .zip(&gl.weights)
            .map(|(x, w)| w * (50.0 * x).cos())
            .sum();
        assert!((q - 2.0 * 50f64.sin() / 50.0).abs() < 1e-14);
    }

    #[test]
    fn composite_rule() {
        let (x, w) = composite(0.5, 3.0, 7, 6);
        assert_eq!(x.len(), 42);
        let q: f64 = x.iter().zip(&w).map(|(x, w)| w * x.exp()).sum();
        assert!((q - (3f64.exp() - 0.5f64.exp())).abs() < 1e-12);
        let s: f64 = w.iter().sum();
        assert!((s - 2.5).abs() < 1e-14);
        assert!(x.iter().all(|t| *t > 0.5 && *t < 3.0));
    }
}
