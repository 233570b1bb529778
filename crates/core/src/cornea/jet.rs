//! Second-order jets in two variables: a value with its exact gradient and Hessian.
//!
//! Surfaces are written once as ordinary arithmetic on `Jet2` and get exact slopes and curvatures for free,
//! so every analytic surface (conic, toric, Zernike) has derivatives that agree with its elevation to
//! round-off. Hand-derived second derivatives of a rotated biconic are where sign slips hide.

use std::ops::{Add, Div, Mul, Neg, Sub};

/// f(x, y) with df/dx, df/dy, d2f/dx2, d2f/dxdy, d2f/dy2 at one point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Jet2 {
    pub v: f64,
    pub dx: f64,
    pub dy: f64,
    pub dxx: f64,
    pub dxy: f64,
    pub dyy: f64,
}

impl Jet2 {
    pub const fn constant(v: f64) -> Self {
        Self { v, dx: 0.0, dy: 0.0, dxx: 0.0, dxy: 0.0, dyy: 0.0 }
    }
    /// The independent variable x at the value `x`.
    pub const fn var_x(x: f64) -> Self {
        Self { v: x, dx: 1.0, dy: 0.0, dxx: 0.0, dxy: 0.0, dyy: 0.0 }
    }
    /// The independent variable y at the value `y`.
    pub const fn var_y(y: f64) -> Self {
        Self { v: y, dx: 0.0, dy: 1.0, dxx: 0.0, dxy: 0.0, dyy: 0.0 }
    }

    /// g(self) given g, g', g'' at self.v (the chain rule to second order).
    pub fn chain(self, g: f64, g1: f64, g2: f64) -> Self {
        Self {
            v: g,
            dx: g1 * self.dx,
            dy: g1 * self.dy,
            dxx: g2 * self.dx * self.dx + g1 * self.dxx,
            dxy: g2 * self.dx * self.dy + g1 * self.dxy,
            dyy: g2 * self.dy * self.dy + g1 * self.dyy,
        }
    }

    pub fn sqrt(self) -> Self {
        let s = self.v.sqrt();
        self.chain(s, 0.5 / s, -0.25 / (s * self.v))
    }

    pub fn scale(self, k: f64) -> Self {
        Self {
            v: self.v * k,
            dx: self.dx * k,
            dy: self.dy * k,
            dxx: self.dxx * k,
            dxy: self.dxy * k,
            dyy: self.dyy * k,
        }
    }

    pub fn powi(self, n: u32) -> Self {
        let mut out = Jet2::constant(1.0);
        for _ in 0..n {
            out = out * self;
        }
        out
    }
}

impl Add for Jet2 {
    type Output = Jet2;
    fn add(self, o: Jet2) -> Jet2 {
        Jet2 {
            v: self.v + o.v,
            dx: self.dx + o.dx,
            dy: self.dy + o.dy,
            dxx: self.dxx + o.dxx,
            dxy: self.dxy + o.dxy,
            dyy: self.dyy + o.dyy,
        }
    }
}

impl Sub for Jet2 {
    type Output = Jet2;
    fn sub(self, o: Jet2) -> Jet2 {
        self + (-o)
    }
}

impl Neg for Jet2 {
    type Output = Jet2;
    fn neg(self) -> Jet2 {
        self.scale(-1.0)
    }
}

impl Mul for Jet2 {
    type Output = Jet2;
    fn mul(self, o: Jet2) -> Jet2 {
        Jet2 {
            v: self.v * o.v,
            dx: self.dx * o.v + self.v * o.dx,
            dy: self.dy * o.v + self.v * o.dy,
            dxx: self.dxx * o.v + 2.0 * self.dx * o.dx + self.v * o.dxx,
            dxy: self.dxy * o.v + self.dx * o.dy + self.dy * o.dx + self.v * o.dxy,
            dyy: self.dyy * o.v + 2.0 * self.dy * o.dy + self.v * o.dyy,
        }
    }
}

impl Div for Jet2 {
    type Output = Jet2;
    fn div(self, o: Jet2) -> Jet2 {
        let inv = o.chain(1.0 / o.v, -1.0 / (o.v * o.v), 2.0 / (o.v * o.v * o.v));
        self * inv
    }
}

impl Add<f64> for Jet2 {
    type Output = Jet2;
    fn add(mut self, k: f64) -> Jet2 {
        self.v += k;
        self
    }
}

impl Sub<f64> for Jet2 {
    type Output = Jet2;
    fn sub(mut self, k: f64) -> Jet2 {
        self.v -= k;
        self
    }
}

impl Mul<f64> for Jet2 {
    type Output = Jet2;
    fn mul(self, k: f64) -> Jet2 {
        self.scale(k)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// f(x, y) = sqrt(1 + x^2 y) / (2 + y): compare the jet with central finite differences.
    #[test]
    fn jet_matches_finite_differences() {
        let f = |x: Jet2, y: Jet2| (Jet2::constant(1.0) + x * x * y).sqrt() / (y + 2.0);
        let fv = |x: f64, y: f64| (1.0 + x * x * y).sqrt() / (2.0 + y);
        let (x0, y0, h) = (0.7, 0.3, 1e-4);
        let j = f(Jet2::var_x(x0), Jet2::var_y(y0));
        assert!((j.v - fv(x0, y0)).abs() < 1e-14);
        let dx = (fv(x0 + h, y0) - fv(x0 - h, y0)) / (2.0 * h);
        let dy = (fv(x0, y0 + h) - fv(x0, y0 - h)) / (2.0 * h);
        let dxx = (fv(x0 + h, y0) - 2.0 * fv(x0, y0) + fv(x0 - h, y0)) / (h * h);
        let dyy = (fv(x0, y0 + h) - 2.0 * fv(x0, y0) + fv(x0, y0 - h)) / (h * h);
        let dxy = (fv(x0 + h, y0 + h) - fv(x0 + h, y0 - h) - fv(x0 - h, y0 + h) + fv(x0 - h, y0 - h)) / (4.0 * h * h);
        assert!((j.dx - dx).abs() < 1e-8, "{} vs {dx}", j.dx);
        assert!((j.dy - dy).abs() < 1e-8);
        assert!((j.dxx - dxx).abs() < 1e-6, "{} vs {dxx}", j.dxx);
        assert!((j.dxy - dxy).abs() < 1e-6);
        assert!((j.dyy - dyy).abs() < 1e-6);
    }
}
