//! The deformed anterior surface of an FE solution as a `Surface`, so every optics function (maps, Sim-K,
//! keratometry) works on it unchanged.
//!
//! To first order in the displacement u (the linear FE is first order), the sag of the displaced surface
//! over the reference point (x, y) is s(x, y) - (u_z + u_x s_x + u_y s_y). That sag change is known at the
//! anterior nodes and smoothed by moving least squares: around each query point a cubic polynomial is fitted
//! to the nodes within `radius_mm` with compact quartic weights, and its value and derivatives at the point
//! are taken (diffuse derivatives). Near a gaping cut the fit spans both lips; curvature there describes the
//! smoothed surface a topographer would see, not the wound itself.

use std::sync::Arc;

use nalgebra::{Cholesky, Const, SMatrix, SVector};

use crate::cornea::{Sag, Surface};

/// Anterior sag changes at scattered reference points, bucketed for neighbour search.
#[derive(Debug, Clone)]
pub struct DeformedSurface<S> {
    base: S,
    nodes: Arc<FitNodes>,
    /// Sag change (mm) at each point.
    delta: Vec<f64>,
    extent_mm: f64,
}

/// The reference points of the fit, stored bucket by bucket. Shared by the deformed states of one mesh (the
/// intact and the incised cornea), whose fits then have the same neighbourhoods and normal equations.
///
/// The buckets are square cells of half the fit radius, numbered row by row, and the points (and every
/// surface's sag changes) are kept in that order: the cells of one row of a neighbourhood are then one
/// contiguous run of memory, walked without indirection, and the 5 x 5 cells searched cover 6.25 r^2
/// instead of the 9 r^2 of radius-sized cells, for the pi r^2 inside the radius.
#[derive(Debug)]
struct FitNodes {
    /// Points in bucket order.
    points: Vec<[f64; 2]>,
    /// The caller's index of each point in `points`.
    order: Vec<usize>,
    radius_mm: f64,
    cell: f64,
    grid_origin: f64,
    grid_n: usize,
    /// Bucket b holds `points[starts[b]..starts[b + 1]]`.
    starts: Vec<usize>,
}

const ZERO_SAG: Sag = Sag { s: 0.0, sx: 0.0, sy: 0.0, sxx: 0.0, sxy: 0.0, syy: 0.0 };

impl<S: Surface> DeformedSurface<S> {
    /// `points` are anterior reference positions (x, y), `u` their displacements.
    pub fn new(base: S, points: Vec<[f64; 2]>, u: &[[f64; 3]], radius_mm: f64, extent_mm: f64) -> Self {
        let cell = 0.5 * radius_mm.max(1e-3);
        let grid_origin = -extent_mm - 2.0 * cell;
        let grid_n = ((2.0 * (extent_mm + 2.0 * cell)) / cell).ceil() as usize + 1;
        let bucket = |p: [f64; 2]| {
            let (i, j) = bucket_of(grid_origin, cell, grid_n, p);
            j * grid_n + i
        };
        let mut order: Vec<usize> = (0..points.len()).collect();
        // Stable, so points of one bucket keep the caller's order.
        order.sort_by_key(|&k| bucket(points[k]));
        let mut starts = vec![0; grid_n * grid_n + 1];
        for p in &points {
            starts[bucket(*p) + 1] += 1;
        }
        for b in 0..grid_n * grid_n {
            starts[b + 1] += starts[b];
        }
        let points = order.iter().map(|&k| points[k]).collect();
        let nodes = Arc::new(FitNodes { points, order, radius_mm, cell, grid_origin, grid_n, starts });
        let delta = sag_change(&base, &nodes, u);
        Self { base, nodes, delta, extent_mm }
    }

    /// The same reference surface and points displaced by `u` instead (one displacement per point): its
    /// fits share this one's neighbourhoods, so `sag_together` fits the two at once.
    pub fn sibling(&self, u: &[[f64; 3]]) -> Self
    where
        S: Clone,
    {
        let delta = sag_change(&self.base, &self.nodes, u);
        Self { base: self.base.clone(), nodes: Arc::clone(&self.nodes), delta, extent_mm: self.extent_mm }
    }

    /// This surface turned to meet `reference` square at the apex: the difference of their sag slopes there
    /// (the tilt the incisions give the central cornea: 0.1 deg for a fifth radial cut at 45 deg beside RK 4,
    /// 0.27 deg for the crossing plan, under 0.01 deg for plans symmetric under a half turn) is taken out of
    /// the sag change as a linear term, which the cubic fit reproduces exactly. Axial powers about the fixed
    /// axis would otherwise read the tilt as (n - 1) tilt / r of power, one sign each side of the apex: 3 D
    /// at 0.2 mm and 0.4 D at the 3 mm zone for the fifth cut. A topographer is aligned on the cornea at
    /// each examination, so the change it shows has no such term. Sim-K, keratometry and the apical power
    /// hardly feel a tilt; the maps do. Returns the surface and the tilt removed (sag slopes along x, y).
    pub fn aligned_to(mut self, reference: &Self) -> (Self, [f64; 2]) {
        let [own, other] = reference_slopes(&self, reference);
        let tilt = [own.sx - other.sx, own.sy - other.sy];
        for (d, p) in self.delta.iter_mut().zip(&self.nodes.points) {
            *d -= tilt[0] * p[0] + tilt[1] * p[1];
        }
        (self, tilt)
    }

    /// Sag change at (x, y) with derivatives, by the local cubic fit.
    pub fn delta_sag(&self, x: f64, y: f64) -> Sag {
        self.nodes.fit_widening([&self.delta[..]], x, y).map_or(ZERO_SAG, |[s]| s)
    }

    /// The sags of this surface and of `other` at (x, y), as `sag` gives them. When `other` is a sibling
    /// (same points, `sibling`), one fit serves both: its neighbour search and normal equations are
    /// shared, only the right-hand sides differ, so the pair costs little more than one surface.
    pub fn sag_together(&self, other: &Self, x: f64, y: f64) -> [Sag; 2] {
        if !Arc::ptr_eq(&self.nodes, &other.nodes) {
            return [self.sag(x, y), other.sag(x, y)];
        }
        let [a, b] = self.nodes.fit_widening([&self.delta[..], &other.delta[..]], x, y).unwrap_or([ZERO_SAG; 2]);
        let (base_a, base_b) = (self.base.sag(x, y), other.base.sag(x, y));
        [base_a + a, base_b + b]
    }
}

/// The sag changes of `a` and `b` at the apex, with their derivatives (one fit where they are siblings).
fn reference_slopes<S: Surface>(a: &DeformedSurface<S>, b: &DeformedSurface<S>) -> [Sag; 2] {
    if Arc::ptr_eq(&a.nodes, &b.nodes) {
        a.nodes.fit_widening([&a.delta[..], &b.delta[..]], 0.0, 0.0).unwrap_or([ZERO_SAG; 2])
    } else {
        [a.delta_sag(0.0, 0.0), b.delta_sag(0.0, 0.0)]
    }
}

/// Sag change of the displaced surface over each reference point (first order in u), in bucket order; `u`
/// is in the caller's order.
fn sag_change<S: Surface>(base: &S, nodes: &FitNodes, u: &[[f64; 3]]) -> Vec<f64> {
    nodes
        .points
        .iter()
        .zip(&nodes.order)
        .map(|(p, &k)| {
            let d = u[k];
            let s = base.sag(p[0], p[1]);
            -(d[2] + d[0] * s.sx + d[1] * s.sy)
        })
        .collect()
}

fn bucket_of(origin: f64, cell: f64, n: usize, p: [f64; 2]) -> (usize, usize) {
    let f = |v: f64| (((v - origin) / cell).floor().max(0.0) as usize).min(n - 1);
    (f(p[0]), f(p[1]))
}

impl FitNodes {
    /// The fit at the nominal radius, widened (x 1.5, up to three times) where too few points lie within
    /// it; None if even the widest has too few.
    fn fit_widening<const K: usize>(&self, deltas: [&[f64]; K], x: f64, y: f64) -> Option<[Sag; K]> {
        let mut radius = self.radius_mm;
        for _ in 0..4 {
            if let Some(s) = self.fit(deltas, x, y, radius) {
                return Some(s);
            }
            radius *= 1.5;
        }
        None
    }

    /// The local cubic fit of each of `deltas` (values at the points) around (x, y): one set of normal
    /// equations, one factorisation, K right-hand sides.
    ///
    /// The normal matrix of the cubic basis dx^p dy^q (p + q <= 3) holds only the 28 weighted moments
    /// sum w dx^p dy^q with p + q <= 6, so those are summed instead of its 55 distinct products.
    fn fit<const K: usize>(&self, deltas: [&[f64]; K], x: f64, y: f64, radius: f64) -> Option<[Sag; K]> {
        const N: usize = 10;
        // The basis, as (power of dx, power of dy).
        const BASIS: [(usize, usize); N] =
            [(0, 0), (1, 0), (0, 1), (2, 0), (1, 1), (0, 2), (3, 0), (2, 1), (1, 2), (0, 3)];
        // moments[p][q] = sum of w dx^p dy^q, for p + q <= 6.
        let mut moments = [[0.0f64; 7]; 7];
        let mut atb = [[0.0f64; N]; K];
        let reach = (radius / self.cell).ceil() as isize;
        let (ci, cj) = bucket_of(self.grid_origin, self.cell, self.grid_n, [x, y]);
        let n = self.grid_n as isize;
        let (i0, i1) = ((ci as isize - reach).max(0), (ci as isize + reach).min(n - 1));
        let mut count = 0;
        // Scale coordinates by the radius so the normal equations stay well conditioned.
        let inv = 1.0 / radius;
        for j in (cj as isize - reach).max(0)..=(cj as isize + reach).min(n - 1) {
            let row = j as usize * self.grid_n;
            let run = self.starts[row + i0 as usize]..self.starts[row + i1 as usize + 1];
            for (k, p) in run.clone().zip(&self.points[run]) {
                let (dx, dy) = ((p[0] - x) * inv, (p[1] - y) * inv);
                let r2 = dx * dx + dy * dy;
                if r2 >= 1.0 {
                    continue;
                }
                let w = (1.0 - r2) * (1.0 - r2);
                let mut px = [0.0f64; 7];
                let mut py = [0.0f64; 7];
                px[0] = w;
                py[0] = 1.0;
                for e in 1..7 {
                    px[e] = px[e - 1] * dx;
                    py[e] = py[e - 1] * dy;
                }
                for (p, row) in moments.iter_mut().enumerate() {
                    for (q, m) in row.iter_mut().enumerate().take(7 - p) {
                        *m += px[p] * py[q];
                    }
                }
                for (rhs, delta) in atb.iter_mut().zip(&deltas) {
                    let v = delta[k];
                    for (r, &(p, q)) in rhs.iter_mut().zip(&BASIS) {
                        *r += px[p] * py[q] * v;
                    }
                }
                count += 1;
            }
        }
        if count < 2 * N {
            return None;
        }
        let mut ata = [[0.0f64; N]; N];
        for (a, &(pa, qa)) in BASIS.iter().enumerate() {
            for (b, &(pb, qb)) in BASIS.iter().enumerate() {
                ata[a][b] = moments[pa + pb][qa + qb];
            }
        }
        let l = cholesky(ata)?;
        Some(atb.map(|rhs| {
            let c = cholesky_solve(&l, rhs);
            Sag {
                s: c[0],
                sx: c[1] * inv,
                sy: c[2] * inv,
                sxx: 2.0 * c[3] * inv * inv,
                sxy: c[4] * inv * inv,
                syy: 2.0 * c[5] * inv * inv,
            }
        }))
    }
}

/// The Cholesky factorisation of a small normal matrix; None when it is singular (too few or collinear
/// points): a pivot below 1e-12 of the largest diagonal entry, not only a non-positive one.
fn cholesky<const N: usize>(a: [[f64; N]; N]) -> Option<Cholesky<f64, Const<N>>> {
    let scale = (0..N).map(|i| a[i][i]).fold(0.0f64, f64::max);
    let chol = SMatrix::<f64, N, N>::from_fn(|i, j| a[i][j]).cholesky()?;
    let l = chol.l_dirty();
    (0..N).all(|j| l[(j, j)] * l[(j, j)] > 1e-12 * scale).then_some(chol)
}

/// Solve the factored normal equations for one right-hand side.
fn cholesky_solve<const N: usize>(chol: &Cholesky<f64, Const<N>>, b: [f64; N]) -> [f64; N] {
    chol.solve(&SVector::<f64, N>::from(b)).into()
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

    /// Two sibling surfaces fitted together give exactly what each gives on its own: the maps, the Sim-K
    /// and the sags.
    #[test]
    fn fitting_siblings_together_changes_nothing() {
        use crate::optics::CurvatureMethod;
        use crate::optics::keratometry::{sim_k, sim_k_together};
        use crate::optics::map::{MapQuantity, PolarGrid, axial_power_maps_together, power_map};
        let base = Conic::new(7.8, -0.2);
        let mut pts = Vec::new();
        for i in -45..=45 {
            for j in -45..=45 {
                let (x, y) = (i as f64 * 0.1 + 0.017 * (j % 3) as f64, j as f64 * 0.1);
                if x.hypot(y) <= 4.5 {
                    pts.push([x, y]);
                }
            }
        }
        let field = |a: f64, b: f64| -> Vec<[f64; 3]> {
            pts.iter().map(|p| [a * p[1], b * p[0] * p[1], 1e-3 * (a * p[0] * p[0] - b * p[1] * p[1])]).collect()
        };
        let one = DeformedSurface::new(base, pts.clone(), &field(2e-3, 1e-3), 0.5, 4.5);
        let two = one.sibling(&field(-1e-3, 3e-3));
        let alone = DeformedSurface::new(base, pts.clone(), &field(-1e-3, 3e-3), 0.5, 4.5);
        // (4.9, 0) lies beyond the points: few are within the radius there, so the fit is widened.
        for (x, y) in [(0.0, 0.0), (1.2, -0.7), (4.4, 0.3), (-3.1, 3.1), (4.9, 0.0)] {
            let [a, b] = one.sag_together(&two, x, y);
            assert_eq!((a, b), (one.sag(x, y), alone.sag(x, y)), "at ({x}, {y})");
        }
        let grid = PolarGrid::new(4.4, 12, 16);
        let [ma, mb] = axial_power_maps_together(&one, &two, &grid, ["one", "two"]).expect("maps");
        let single = |s: &DeformedSurface<Conic>, label| {
            power_map(s, MapQuantity::AxialPower, &grid, CurvatureMethod::Analytic, label).expect("map")
        };
        assert_eq!(ma, single(&one, "one"));
        assert_eq!(mb, single(&alone, "two"));
        let [ka, kb] = sim_k_together(&one, &two, 3.0);
        assert_eq!(
            (ka, kb),
            (sim_k(&one, 3.0, CurvatureMethod::Analytic), sim_k(&alone, 3.0, CurvatureMethod::Analytic))
        );
        // The fit does see the displacements: the two surfaces differ.
        assert!(ma.values.iter().zip(&mb.values).any(|(a, b)| (a - b).abs() > 1e-3));
    }

    /// The bucketed moment fit is the plain weighted least-squares fit over every point within the radius:
    /// the same neighbours (none missed at bucket edges, the grid's border or a widened radius) and the
    /// same normal equations, to rounding.
    #[test]
    fn the_fit_is_the_plain_least_squares_fit_over_all_points_in_reach() {
        let base = Conic::new(7.8, -0.2);
        let mut pts = Vec::new();
        for i in 0..2000 {
            // A scattered, uneven cloud: denser near the apex, none beyond 4.2 mm.
            let (t, r) = (i as f64 * 2.399_963, 4.2 * ((i as f64 + 0.5) / 2000.0).powf(0.7));
            pts.push([r * t.cos(), r * t.sin()]);
        }
        let u: Vec<[f64; 3]> =
            pts.iter().map(|p| [1e-3 * p[1], -2e-3 * p[0] * p[1], 1e-3 * (p[0] * p[0] - 0.5 * p[1].powi(3))]).collect();
        let radius = 0.45;
        let surface = DeformedSurface::new(base, pts.clone(), &u, radius, 4.2);
        let delta: Vec<f64> = pts
            .iter()
            .zip(&u)
            .map(|(p, d)| {
                let s = base.sag(p[0], p[1]);
                -(d[2] + d[0] * s.sx + d[1] * s.sy)
            })
            .collect();
        // The textbook fit: every point tested, the basis products summed one by one, widened as `fit_widening`.
        let plain = |x: f64, y: f64| -> Sag {
            let mut radius = radius;
            loop {
                let inv = 1.0 / radius;
                let mut ata = [[0.0; 10]; 10];
                let mut atb = [0.0; 10];
                let mut count = 0;
                for (p, d) in pts.iter().zip(&delta) {
                    let (dx, dy) = ((p[0] - x) * inv, (p[1] - y) * inv);
                    let r2 = dx * dx + dy * dy;
                    if r2 >= 1.0 {
                        continue;
                    }
                    let w = (1.0 - r2) * (1.0 - r2);
                    let b = [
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
                    for i in 0..10 {
                        atb[i] += w * b[i] * d;
                        for j in 0..10 {
                            ata[i][j] += w * b[i] * b[j];
                        }
                    }
                    count += 1;
                }
                if count >= 20 {
                    let Some(l) = cholesky(ata) else { panic!("the textbook fit at ({x}, {y}) is singular") };
                    let c = cholesky_solve(&l, atb);
                    let inv2 = inv * inv;
                    return Sag {
                        s: c[0],
                        sx: c[1] * inv,
                        sy: c[2] * inv,
                        sxx: 2.0 * c[3] * inv2,
                        sxy: c[4] * inv2,
                        syy: 2.0 * c[5] * inv2,
                    };
                }
                radius *= 1.5;
            }
        };
        let mut widened = 0;
        for k in 0..400 {
            // Queries on and between points, at cell edges, out to and past the cloud's rim.
            let (t, r) = (k as f64 * 0.731, 4.6 * (k as f64 / 399.0).sqrt());
            let (x, y) = if k % 7 == 0 { (pts[k][0], pts[k][1]) } else { (r * t.cos(), r * t.sin()) };
            if r > 4.3 {
                widened += 1;
            }
            let (got, want) = (surface.delta_sag(x, y), plain(x, y));
            for (name, g, w, scale) in [
                ("s", got.s, want.s, 1e-3),
                ("sx", got.sx, want.sx, 1e-3),
                ("sy", got.sy, want.sy, 1e-3),
                ("sxx", got.sxx, want.sxx, 1e-2),
                ("sxy", got.sxy, want.sxy, 1e-2),
                ("syy", got.syy, want.syy, 1e-2),
            ] {
                // Rounding only: the widened fits at the rim are the worst conditioned.
                assert!((g - w).abs() <= 1e-8 * w.abs().max(scale), "{name} at ({x:.3}, {y:.3}): {g} against {w}");
            }
        }
        assert!(widened > 10, "only {widened} queries beyond the rim");
    }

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

    /// A flattening with a tilt on top: aligned to the intact surface, the tilt is found and removed, and
    /// the axial power near the apex is the untilted flattening's; left in, it adds about tilt / r.
    #[test]
    fn an_induced_tilt_is_removed_before_powers_are_taken() {
        use crate::optics::curvature::axial_curvature;
        let base = Conic::new(7.8, 0.0);
        let target = Conic::new(7.9, 0.0);
        let tilt = 0.003;
        let mut pts = Vec::new();
        for i in -40..=40 {
            for j in -40..=40 {
                let (x, y) = (i as f64 * 0.1 + 0.013 * j as f64 % 0.05, j as f64 * 0.1);
                if x.hypot(y) <= 4.0 {
                    pts.push([x, y]);
                }
            }
        }
        let flatten = |p: &[f64; 2]| base.sag(p[0], p[1]).s - target.sag(p[0], p[1]).s;
        let intact = DeformedSurface::new(base, pts.clone(), &vec![[0.0; 3]; pts.len()], 0.5, 4.0);
        let plain = intact.sibling(&pts.iter().map(|p| [0.0, 0.0, flatten(p)]).collect::<Vec<_>>());
        // A vertical displacement of -tilt x is a sag change of +tilt x: the surface turned about y.
        let tilted = intact.sibling(&pts.iter().map(|p| [0.0, 0.0, flatten(p) - tilt * p[0]]).collect::<Vec<_>>());
        let (aligned, found) = tilted.clone().aligned_to(&intact);
        assert!((found[0] - tilt).abs() < 1e-9 && found[1].abs() < 1e-9, "{found:?}");
        let (same, none) = plain.clone().aligned_to(&intact);
        assert!(none[0].abs() < 1e-9 && none[1].abs() < 1e-9, "an untilted flattening has no tilt: {none:?}");
        for (x, y) in [(0.3, 0.0), (-0.3, 0.0), (1.5, 0.0), (0.0, 0.8), (1.0, -1.0)] {
            let phi = f64::atan2(y, x);
            let want = axial_curvature(&plain, x, y, phi);
            assert!((axial_curvature(&aligned, x, y, phi) - want).abs() < 1e-9, "at ({x}, {y})");
            assert!((axial_curvature(&same, x, y, phi) - want).abs() < 1e-12);
            // Left in, the tilt reads as curvature tilt cos(phi) / r, less the slope's factor (1 + s_r^2)^-1.5
            // (0.95 at 1.5 mm).
            let r = f64::hypot(x, y);
            let extra = axial_curvature(&tilted, x, y, phi) - want;
            assert!((extra - tilt * phi.cos() / r).abs() < 0.1 * tilt / r, "at ({x}, {y}): {extra}");
        }
    }
}
