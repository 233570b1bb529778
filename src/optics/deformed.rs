//! The deformed anterior surface of an FE solution as a `Surface`, so every optics function (maps, Sim-K,
//! keratometry) works on it unchanged.
//!
//! To first order in the displacement u (the linear FE is first order), the sag of the displaced surface
//! over the reference point (x, y) is s(x, y) - (u_z + u_x s_x + u_y s_y). That sag change is known at the
//! anterior nodes and smoothed by moving least squares: around each query point a cubic polynomial is fitted
//! to the nodes within `radius_mm` with compact quartic weights, and its value and derivatives at the point
//! are taken (diffuse derivatives). Near a gaping cut the fit spans both lips; curvature there describes the
//! smoothed surface a topographer would see, not the wound itself.

use crate::cornea::surface::{Sag, Surface};

/// Anterior sag changes at scattered reference points, bucketed for neighbour search.
#[derive(Debug, Clone)]
pub struct DeformedSurface<S> {
    base: S,
    points: Vec<[f64; 2]>,
    /// Sag change (mm) at each point.
    delta: Vec<f64>,
    radius_mm: f64,
    cell: f64,
    grid_origin: f64,
    grid_n: usize,
    buckets: Vec<Vec<usize>>,
    extent_mm: f64,
}

impl<S: Surface> DeformedSurface<S> {
    /// `points` are anterior reference positions (x, y), `u` their displacements.
    pub fn new(base: S, points: Vec<[f64; 2]>, u: &[[f64; 3]], radius_mm: f64, extent_mm: f64) -> Self {
        let delta: Vec<f64> = points
            .iter()
            .zip(u)
            .map(|(p, d)| {
                let s = base.sag(p[0], p[1]);
                -(d[2] + d[0] * s.sx + d[1] * s.sy)
            })
            .collect();
        let cell = radius_mm.max(1e-3);
        let grid_origin = -extent_mm - cell;
        let grid_n = ((2.0 * (extent_mm + cell)) / cell).ceil() as usize + 1;
        let mut buckets = vec![Vec::new(); grid_n * grid_n];
        for (k, p) in points.iter().enumerate() {
            let (i, j) = Self::bucket_of(grid_origin, cell, grid_n, *p);
            buckets[j * grid_n + i].push(k);
        }
        Self { base, points, delta, radius_mm, cell, grid_origin, grid_n, buckets, extent_mm }
    }

    fn bucket_of(origin: f64, cell: f64, n: usize, p: [f64; 2]) -> (usize, usize) {
        let f = |v: f64| (((v - origin) / cell).floor().max(0.0) as usize).min(n - 1);
        (f(p[0]), f(p[1]))
    }

    /// Sag change at (x, y) with derivatives, by the local cubic fit.
    pub fn delta_sag(&self, x: f64, y: f64) -> Sag {
        let mut radius = self.radius_mm;
        for _ in 0..4 {
            if let Some(s) = self.fit(x, y, radius) {
                return s;
            }
            radius *= 1.5;
        }
        Sag { s: 0.0, sx: 0.0, sy: 0.0, sxx: 0.0, sxy: 0.0, syy: 0.0 }
    }

    fn fit(&self, x: f64, y: f64, radius: f64) -> Option<Sag> {
        const N: usize = 10;
        let mut ata = [[0.0f64; N]; N];
        let mut atb = [0.0f64; N];
        let reach = (radius / self.cell).ceil() as isize;
        let (ci, cj) = Self::bucket_of(self.grid_origin, self.cell, self.grid_n, [x, y]);
        let mut count = 0;
        // Scale coordinates by the radius so the normal equations stay well conditioned.
        let inv = 1.0 / radius;
        for dj in -reach..=reach {
            for di in -reach..=reach {
                let (i, j) = (ci as isize + di, cj as isize + dj);
                if i < 0 || j < 0 || i >= self.grid_n as isize || j >= self.grid_n as isize {
                    continue;
                }
                for &k in &self.buckets[j as usize * self.grid_n + i as usize] {
                    let (dx, dy) = ((self.points[k][0] - x) * inv, (self.points[k][1] - y) * inv);
                    let r2 = dx * dx + dy * dy;
                    if r2 >= 1.0 {
                        continue;
                    }
                    let w = (1.0 - r2) * (1.0 - r2);
                    let basis = [
                        1.0,
                        dx,
                        dy,
                        dx * dx,
                        dx * dy,
                        dy * dy,
                        dx * dx * dx,
                        dx * dx * dy,
                        dx * dy * dy,
                        dy * dy * dy,
                    ];
                    for a in 0..N {
                        atb[a] += w * basis[a] * self.delta[k];
                        for b in a..N {
                            ata[a][b] += w * basis[a] * basis[b];
                        }
                    }
                    count += 1;
                }
            }
        }
        if count < 2 * N {
            return None;
        }
        for a in 0..N {
            for b in 0..a {
                ata[a][b] = ata[b][a];
            }
        }
        let c = solve_spd(ata, atb)?;
        Some(Sag {
            s: c[0],
            sx: c[1] * inv,
            sy: c[2] * inv,
            sxx: 2.0 * c[3] * inv * inv,
            sxy: c[4] * inv * inv,
            syy: 2.0 * c[5] * inv * inv,
        })
    }
}

/// Cholesky solve of a small SPD system; None when it is singular (too few or collinear points).
fn solve_spd<const N: usize>(mut a: [[f64; N]; N], mut b: [f64; N]) -> Option<[f64; N]> {
    let scale = (0..N).map(|i| a[i][i]).fold(0.0f64, f64::max);
    for j in 0..N {
        let mut d = a[j][j];
        for k in 0..j {
            d -= a[j][k] * a[j][k];
        }
        if d <= 1e-12 * scale {
            return None;
        }
        let d = d.sqrt();
        a[j][j] = d;
        for i in j + 1..N {
            let mut s = a[i][j];
            for k in 0..j {
                s -= a[i][k] * a[j][k];
            }
            a[i][j] = s / d;
        }
    }
    for i in 0..N {
        let mut s = b[i];
        for k in 0..i {
            s -= a[i][k] * b[k];
        }
        b[i] = s / a[i][i];
    }
    for i in (0..N).rev() {
        let mut s = b[i];
        for k in i + 1..N {
            s -= a[k][i] * b[k];
        }
        b[i] = s / a[i][i];
    }
    Some(b)
}

impl<S: Surface> Surface for DeformedSurface<S> {
    fn sag(&self, x: f64, y: f64) -> Sag {
        self.base.sag(x, y) + self.delta_sag(x, y)
    }

    fn extent_radius_mm(&self) -> f64 {
        self.extent_mm
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cornea::Conic;

    /// A displacement field that turns a 7.8 mm sphere into (to first order) a flatter one is read back as
    /// the flatter sphere's curvature.
    #[test]
    fn uniform_flattening_is_recovered() {
        let base = Conic::new(7.8, 0.0);
        let target = Conic::new(7.9, 0.0);
        let mut pts = Vec::new();
        let mut u = Vec::new();
        for i in -40..=40 {
            for j in -40..=40 {
                let (x, y) = (i as f64 * 0.1 + 0.013 * j as f64 % 0.05, j as f64 * 0.1);
                if x.hypot(y) > 4.0 {
                    continue;
                }
                pts.push([x, y]);
                // Vertical displacement only: sag change = -u_z.
                u.push([0.0, 0.0, base.sag(x, y).s - target.sag(x, y).s]);
            }
        }
        let d = DeformedSurface::new(base, pts, &u, 0.5, 4.0);
        let k = d.principal_curvatures(0.0, 0.0);
        assert!((337.5 * (k.mean() - 1.0 / 7.9)).abs() < 5e-3, "{}", 337.5 * k.mean());
        let k = d.principal_curvatures(1.5, 1.0);
        let expect = target.principal_curvatures(1.5, 1.0).mean();
        assert!((337.5 * (k.mean() - expect)).abs() < 5e-3);
    }
}
