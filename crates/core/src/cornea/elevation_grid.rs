//! An elevation (sag) grid from a topographer, interpolated by a C2 tensor-product cubic spline.

use super::csv_lines::{MAX_SAMPLE_RADIUS_MM, parse_numeric_table};
use super::spline::CubicSpline;
use super::surface::{Sag, Surface};
use crate::error::{InputError, shown};

const HEADER: [&str; 3] = ["x_mm", "y_mm", "sag_mm"];

/// Sag on a rectangular grid (rows along x at each y) with spline second derivatives for C2 interpolation.
#[derive(Debug, Clone, PartialEq)]
pub struct ElevationGrid {
    xs: Vec<f64>,
    ys: Vec<f64>,
    /// f[j * nx + i] at (xs[i], ys[j]); fxx, fyy, fxxyy the spline second derivatives.
    f: Vec<f64>,
    fxx: Vec<f64>,
    fyy: Vec<f64>,
    fxxyy: Vec<f64>,
}

fn spline_m(x: &[f64], y: &[f64]) -> Vec<f64> {
    // Knots were validated (>= 4, strictly increasing), so the spline exists.
    CubicSpline::new(x, y).map(|s| s.second_derivatives().to_vec()).unwrap_or_else(|| vec![0.0; x.len()])
}

/// Grid coordinates closer than this are one grid line (a file's rounding of the same x or y).
const SAME_POINT_MM: f64 = 1e-9;

fn unique_sorted(values: impl Iterator<Item = f64>) -> Vec<f64> {
    let mut v: Vec<f64> = values.collect();
    v.sort_by(f64::total_cmp);
    v.dedup_by(|a, b| (*a - *b).abs() < SAME_POINT_MM);
    v
}

impl ElevationGrid {
    /// Parse the elevation-grid CSV format (README, "Topography files").
    pub fn parse(file: &str, text: &str) -> Result<Self, InputError> {
        let table = parse_numeric_table(file, text, &HEADER)?;
        for (line, row) in &table.rows {
            for (value, field) in [(row[0], "x_mm"), (row[1], "y_mm")] {
                if value.abs() > MAX_SAMPLE_RADIUS_MM {
                    return Err(InputError::new(
                        file,
                        format!(
                            "{field} {} is more than {MAX_SAMPLE_RADIUS_MM} mm from the apex (is the column in mm?)",
                            shown(value)
                        ),
                    )
                    .at_line(*line)
                    .field(field));
                }
            }
        }
        let xs = unique_sorted(table.rows.iter().map(|(_, r)| r[0]));
        let ys = unique_sorted(table.rows.iter().map(|(_, r)| r[1]));
        if xs.len() < 4 || ys.len() < 4 {
            return Err(InputError::new(
                file,
                format!("the grid has {} x values and {} y values; at least 4 of each are needed", xs.len(), ys.len()),
            ));
        }
        let find = |v: &[f64], t: f64| v.iter().position(|&a| (a - t).abs() < SAME_POINT_MM);
        let (nx, ny) = (xs.len(), ys.len());
        let mut f = vec![f64::NAN; nx * ny];
        let mut seen = vec![0usize; nx * ny];
        for (line, row) in &table.rows {
            let (i, j) = match (find(&xs, row[0]), find(&ys, row[1])) {
                (Some(i), Some(j)) => (i, j),
                _ => return Err(InputError::new(file, "internal: grid coordinate not found").at_line(*line)),
            };
            let k = j * nx + i;
            if seen[k] != 0 {
                let first = table.rows.iter().find(|(l, _)| *l == seen[k]).map_or(&row[..2], |(_, r)| &r[..2]);
                let same = if first == &row[..2] {
                    String::new()
                } else {
                    format!(" as ({}, {}): coordinates within {SAME_POINT_MM:e} mm are one point", first[0], first[1])
                };
                return Err(InputError::new(
                    file,
                    format!("duplicate grid point ({}, {}) (first on line {}{same})", row[0], row[1], seen[k]),
                )
                .at_line(*line));
            }
            seen[k] = *line;
            f[k] = row[2];
        }
        if let Some(k) = seen.iter().position(|&l| l == 0) {
            return Err(InputError::new(
                file,
                format!(
                    "the grid is incomplete: no point at ({}, {}); give every (x, y) of the {nx} x {ny} grid",
                    xs[k % nx],
                    ys[k / nx]
                ),
            ));
        }
        if !(xs[0] < 0.0 && xs[nx - 1] > 0.0 && ys[0] < 0.0 && ys[ny - 1] > 0.0) {
            return Err(InputError::new(file, "the grid must surround the corneal apex at (0, 0)"));
        }
        Ok(Self::from_values(xs, ys, f))
    }

    /// Build from grid coordinates (strictly increasing, >= 4 each) and sag values f[j * nx + i].
    pub fn from_values(xs: Vec<f64>, ys: Vec<f64>, f: Vec<f64>) -> Self {
        let (nx, ny) = (xs.len(), ys.len());
        let rows_m = |src: &[f64]| {
            let mut out = vec![0.0; nx * ny];
            for j in 0..ny {
                let m = spline_m(&xs, &src[j * nx..(j + 1) * nx]);
                out[j * nx..(j + 1) * nx].copy_from_slice(&m);
            }
            out
        };
        let cols_m = |src: &[f64]| {
            let mut out = vec![0.0; nx * ny];
            for i in 0..nx {
                let col: Vec<f64> = (0..ny).map(|j| src[j * nx + i]).collect();
                for (j, m) in spline_m(&ys, &col).into_iter().enumerate() {
                    out[j * nx + i] = m;
                }
            }
            out
        };
        let fxx = rows_m(&f);
        let fyy = cols_m(&f);
        let fxxyy = cols_m(&fxx);
        Self { xs, ys, f, fxx, fyy, fxxyy }
    }

    /// Sample an analytic surface onto a grid (for tests and for writing sample files).
    pub fn sample(surface: &dyn Surface, half_width_mm: f64, step_mm: f64) -> Self {
        let n = (2.0 * half_width_mm / step_mm).round() as usize + 1;
        let coords: Vec<f64> = (0..n).map(|i| -half_width_mm + i as f64 * step_mm).collect();
        let mut f = Vec::with_capacity(n * n);
        for &y in &coords {
            for &x in &coords {
                f.push(surface.sag(x, y).s);
            }
        }
        Self::from_values(coords.clone(), coords, f)
    }

    pub fn to_csv(&self) -> String {
        let mut out =
            String::from("# keratoplan elevation-grid\n# sag: mm into the eye, 0 at the apex\nx_mm,y_mm,sag_mm\n");
        for (j, &y) in self.ys.iter().enumerate() {
            for (i, &x) in self.xs.iter().enumerate() {
                out += &format!("{x},{y},{:.9}\n", self.f[j * self.xs.len() + i]);
            }
        }
        out
    }
}

/// Weights of a cubic spline segment for (value_i, value_i+1, m_i, m_i+1), each as [w, dw/dt, d2w/dt2].
fn segment_weights(knots: &[f64], t: f64) -> (usize, [[f64; 3]; 4]) {
    let n = knots.len();
    let i = match knots.partition_point(|&k| k <= t) {
        0 => 0,
        k if k >= n => n - 2,
        k => k - 1,
    };
    let h = knots[i + 1] - knots[i];
    let a = (knots[i + 1] - t) / h;
    let b = (t - knots[i]) / h;
    let h2 = h * h / 6.0;
    (
        i,
        [
            [a, -1.0 / h, 0.0],
            [b, 1.0 / h, 0.0],
            [(a * a * a - a) * h2, -(3.0 * a * a - 1.0) * h / 6.0, a],
            [(b * b * b - b) * h2, (3.0 * b * b - 1.0) * h / 6.0, b],
        ],
    )
}

impl Surface for ElevationGrid {
    fn sag(&self, x: f64, y: f64) -> Sag {
        let nx = self.xs.len();
        let (i, wx) = segment_weights(&self.xs, x);
        let (j, wy) = segment_weights(&self.ys, y);
        // Derivative orders (dx, dy) wanted: s, sx, sy, sxx, sxy, syy.
        let orders = [(0, 0), (1, 0), (0, 1), (2, 0), (1, 1), (0, 2)];
        let mut out = [0.0; 6];
        for (o, &(dx, dy)) in orders.iter().enumerate() {
            let mut acc = 0.0;
            for (bj, jj) in [(0usize, j), (1, j + 1)] {
                for (ai, ii) in [(0usize, i), (1, i + 1)] {
                    let k = jj * nx + ii;
                    let (vx, mx) = (wx[ai][dx], wx[ai + 2][dx]);
                    let (vy, my) = (wy[bj][dy], wy[bj + 2][dy]);
                    acc +=
                        vx * vy * self.f[k] + vx * my * self.fyy[k] + mx * vy * self.fxx[k] + mx * my * self.fxxyy[k];
                }
            }
            out[o] = acc;
        }
        Sag { s: out[0], sx: out[1], sy: out[2], sxx: out[3], sxy: out[4], syy: out[5] }
    }

    fn extent_radius_mm(&self) -> f64 {
        let (nx, ny) = (self.xs.len(), self.ys.len());
        (-self.xs[0]).min(self.xs[nx - 1]).min(-self.ys[0]).min(self.ys[ny - 1])
    }
}
