//! Interpolation primitives for reconstructed surfaces: a C2 cubic spline and quintic Hermite segments.

/// Cubic spline through (x_i, y_i) stored as knot values and second derivatives.
///
/// End conditions: clamped, with the end slopes taken from the cubic through the four end points. Natural
/// ends (y'' = 0) would put an O(h^2) error into corneal curvature near the apex, where it is largest in
/// diopters; these ends keep the O(h^4) accuracy of the interior.
#[derive(Debug, Clone, PartialEq)]
pub struct CubicSpline {
    x: Vec<f64>,
    y: Vec<f64>,
    m: Vec<f64>,
    /// Integral from x[0] to x[i].
    cumulative: Vec<f64>,
}

/// Slope at x[0] of the cubic through four points (Lagrange form differentiated).
fn end_slope(x: [f64; 4], y: [f64; 4]) -> f64 {
    let t = x[0];
    let mut slope = 0.0;
    for i in 0..4 {
        // d/dt of L_i(t) at t = x0.
        let mut denom = 1.0;
        for j in 0..4 {
            if j != i {
                denom *= x[i] - x[j];
            }
        }
        let mut num = 0.0;
        for k in 0..4 {
            if k == i {
                continue;
            }
            let mut prod = 1.0;
            for j in 0..4 {
                if j != i && j != k {
                    prod *= t - x[j];
                }
            }
            num += prod;
        }
        slope += y[i] * num / denom;
    }
    slope
}

impl CubicSpline {
    /// Needs at least four strictly increasing knots (the caller validates input and reports where it is bad).
    pub fn new(x: &[f64], y: &[f64]) -> Option<Self> {
        let n = x.len();
        if n < 4 || y.len() != n || x.windows(2).any(|w| !(w[1] > w[0])) {
            return None;
        }
        let s0 = end_slope([x[0], x[1], x[2], x[3]], [y[0], y[1], y[2], y[3]]);
        let sn = end_slope([x[n - 1], x[n - 2], x[n - 3], x[n - 4]], [y[n - 1], y[n - 2], y[n - 3], y[n - 4]]);
        // Tridiagonal system for the second derivatives (Thomas algorithm).
        let h: Vec<f64> = x.windows(2).map(|w| w[1] - w[0]).collect();
        let mut a = vec![0.0; n];
        let mut b = vec![0.0; n];
        let mut c = vec![0.0; n];
        let mut d = vec![0.0; n];
        b[0] = h[0] / 3.0;
        c[0] = h[0] / 6.0;
        d[0] = (y[1] - y[0]) / h[0] - s0;
        for i in 1..n - 1 {
            a[i] = h[i - 1] / 6.0;
            b[i] = (h[i - 1] + h[i]) / 3.0;
            c[i] = h[i] / 6.0;
            d[i] = (y[i + 1] - y[i]) / h[i] - (y[i] - y[i - 1]) / h[i - 1];
        }
        a[n - 1] = h[n - 2] / 6.0;
        b[n - 1] = h[n - 2] / 3.0;
        d[n - 1] = sn - (y[n - 1] - y[n - 2]) / h[n - 2];
        for i in 1..n {
            let w = a[i] / b[i - 1];
            b[i] -= w * c[i - 1];
            d[i] -= w * d[i - 1];
        }
        let mut m = vec![0.0; n];
        m[n - 1] = d[n - 1] / b[n - 1];
        for i in (0..n - 1).rev() {
            m[i] = (d[i] - c[i] * m[i + 1]) / b[i];
        }
        let mut cumulative = vec![0.0; n];
        for i in 0..n - 1 {
            let hi = h[i];
            cumulative[i + 1] = cumulative[i] + 0.5 * hi * (y[i] + y[i + 1]) - hi.powi(3) / 24.0 * (m[i] + m[i + 1]);
        }
        Some(Self { x: x.to_vec(), y: y.to_vec(), m, cumulative })
    }

    /// Second derivatives at the knots (for tensor-product evaluation).
    pub fn second_derivatives(&self) -> &[f64] {
        &self.m
    }

    fn interval(&self, t: f64) -> usize {
        let n = self.x.len();
        match self.x.partition_point(|&xi| xi <= t) {
            0 => 0,
            k if k >= n => n - 2,
            k => k - 1,
        }
    }

    /// Value, first and second derivative at t (the end cubics continue outside the knots).
    pub fn eval(&self, t: f64) -> (f64, f64, f64) {
        let i = self.interval(t);
        let h = self.x[i + 1] - self.x[i];
        let a = (self.x[i + 1] - t) / h;
        let b = (t - self.x[i]) / h;
        let (yi, yj, mi, mj) = (self.y[i], self.y[i + 1], self.m[i], self.m[i + 1]);
        let v = a * yi + b * yj + ((a * a * a - a) * mi + (b * b * b - b) * mj) * h * h / 6.0;
        let d1 = (yj - yi) / h - (3.0 * a * a - 1.0) / 6.0 * h * mi + (3.0 * b * b - 1.0) / 6.0 * h * mj;
        let d2 = a * mi + b * mj;
        (v, d1, d2)
    }

    /// Integral of the spline from x_min to t (exact for the piecewise cubic).
    pub fn integral_to(&self, t: f64) -> f64 {
        let i = self.interval(t);
        let h = self.x[i + 1] - self.x[i];
        let (yi, yj, mi, mj) = (self.y[i], self.y[i + 1], self.m[i], self.m[i + 1]);
        // Antiderivative in terms of a = (x_{i+1} - t)/h and b = (t - x_i)/h, from x_i to t.
        let prim = |tt: f64| {
            let a = (self.x[i + 1] - tt) / h;
            let b = (tt - self.x[i]) / h;
            -h * a * a / 2.0 * yi
                + h * b * b / 2.0 * yj
                + h * h * h / 6.0 * (-(a.powi(4) / 4.0 - a * a / 2.0) * mi + (b.powi(4) / 4.0 - b * b / 2.0) * mj)
        };
        self.cumulative[i] + prim(t) - prim(self.x[i])
    }
}

/// Quintic Hermite interpolation on [0, h] from value, first and second derivative at both ends.
/// Returns value, first and second derivative at t.
pub fn quintic_hermite(h: f64, t: f64, left: [f64; 3], right: [f64; 3]) -> [f64; 3] {
    let u = t / h;
    let (u2, u3, u4, u5) = (u * u, u * u * u, u.powi(4), u.powi(5));
    // Basis functions and their u-derivatives.
    let h0 = [
        1.0 - 10.0 * u3 + 15.0 * u4 - 6.0 * u5,
        -30.0 * u2 + 60.0 * u3 - 30.0 * u4,
        -60.0 * u + 180.0 * u2 - 120.0 * u3,
    ];
    let h1 = [
        u - 6.0 * u3 + 8.0 * u4 - 3.0 * u5,
        1.0 - 18.0 * u2 + 32.0 * u3 - 15.0 * u4,
        -36.0 * u + 96.0 * u2 - 60.0 * u3,
    ];
    let h2 = [
        0.5 * u2 - 1.5 * u3 + 1.5 * u4 - 0.5 * u5,
        u - 4.5 * u2 + 6.0 * u3 - 2.5 * u4,
        1.0 - 9.0 * u + 18.0 * u2 - 10.0 * u3,
    ];
    let h3 = [10.0 * u3 - 15.0 * u4 + 6.0 * u5, 30.0 * u2 - 60.0 * u3 + 30.0 * u4, 60.0 * u - 180.0 * u2 + 120.0 * u3];
    let h4 = [-4.0 * u3 + 7.0 * u4 - 3.0 * u5, -12.0 * u2 + 28.0 * u3 - 15.0 * u4, -24.0 * u + 84.0 * u2 - 60.0 * u3];
    let h5 = [0.5 * u3 - u4 + 0.5 * u5, 1.5 * u2 - 4.0 * u3 + 2.5 * u4, 3.0 * u - 12.0 * u2 + 10.0 * u3];
    let mut out = [0.0; 3];
    let scale = [1.0, 1.0 / h, 1.0 / (h * h)];
    for (k, o) in out.iter_mut().enumerate() {
        *o = scale[k]
            * (h0[k] * left[0]
                + h1[k] * h * left[1]
                + h2[k] * h * h * left[2]
                + h3[k] * right[0]
                + h4[k] * h * right[1]
                + h5[k] * h * h * right[2]);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spline_reproduces_cubics_exactly() {
        let x: Vec<f64> = vec![0.0, 0.3, 0.5, 1.0, 1.4, 2.0, 2.2];
        let f = |t: f64| 1.0 - 2.0 * t + 0.5 * t * t + 0.3 * t * t * t;
        let y: Vec<f64> = x.iter().map(|&t| f(t)).collect();
        let s = CubicSpline::new(&x, &y).expect("valid knots");
        for &t in &[0.0, 0.1, 0.77, 1.9, 2.2] {
            let (v, d1, d2) = s.eval(t);
            assert!((v - f(t)).abs() < 1e-12);
            assert!((d1 - (-2.0 + t + 0.9 * t * t)).abs() < 1e-11);
            assert!((d2 - (1.0 + 1.8 * t)).abs() < 1e-10);
            let integral = t - t * t + t.powi(3) / 6.0 + 0.075 * t.powi(4);
            assert!((s.integral_to(t) - integral).abs() < 1e-12, "{t}");
        }
    }

    #[test]
    fn spline_is_fourth_order_on_smooth_data() {
        let f = |t: f64| (1.3 * t).sin();
        let err = |n: usize| {
            let x: Vec<f64> = (0..=n).map(|i| 3.0 * i as f64 / n as f64).collect();
            let y: Vec<f64> = x.iter().map(|&t| f(t)).collect();
            let s = CubicSpline::new(&x, &y).expect("valid knots");
            (0..=300).map(|i| 3.0 * i as f64 / 300.0).map(|t| (s.eval(t).0 - f(t)).abs()).fold(0.0, f64::max)
        };
        let (e1, e2) = (err(12), err(24));
        assert!(e1 / e2 > 12.0, "ratio {}", e1 / e2);
    }

    #[test]
    fn quintic_hermite_reproduces_quintics() {
        let f = |t: f64| [1.0 + t - t.powi(5), 1.0 - 5.0 * t.powi(4), -20.0 * t.powi(3)];
        let h = 0.7;
        for &t in &[0.0, 0.2, 0.5, 0.7] {
            let got = quintic_hermite(h, t, f(0.0), f(h));
            for k in 0..3 {
                assert!((got[k] - f(t)[k]).abs() < 1e-12, "{t} {k}");
            }
        }
    }
}
