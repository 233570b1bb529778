//! The value a scene shows at a planar point: the triangle of the drawn surface over the point, found in a
//! bucket grid, and its vertex values interpolated as the GPU interpolates them. The planner reads the
//! field under the pointer with it every frame, so it searches what the scene holds and computes nothing
//! new.

/// Surface triangles of a scene bucketed by their planar bounding boxes on a square grid.
#[derive(Debug, Clone)]
pub struct Probe {
    /// The grid's lower-left corner and cell size (mm), and cells per side.
    origin: [f64; 2],
    cell_mm: f64,
    cells: usize,
    /// For each cell, `start[c]..start[c + 1]` indexes `members`: the triangles overlapping the cell.
    start: Vec<u32>,
    members: Vec<u32>,
}

/// Barycentric slack: a point on a shared edge belongs to both triangles, round-off must not drop it.
const EDGE_SLACK: f64 = 1e-9;

impl Probe {
    /// Index `triangles` (vertex indices, three per triangle) over the vertices' planar points.
    pub fn new(planar: &[[f32; 2]], triangles: &[[u32; 3]]) -> Self {
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for p in planar {
            for a in 0..2 {
                lo[a] = lo[a].min(f64::from(p[a]));
                hi[a] = hi[a].max(f64::from(p[a]));
            }
        }
        if !(lo[0].is_finite() && hi[0].is_finite()) || triangles.is_empty() {
            return Self { origin: [0.0; 2], cell_mm: 1.0, cells: 0, start: vec![0], members: vec![] };
        }
        // About two triangles to a cell.
        let cells = ((triangles.len() as f64 / 2.0).sqrt().ceil() as usize).clamp(1, 1024);
        let extent = (hi[0] - lo[0]).max(hi[1] - lo[1]).max(1e-9);
        let cell_mm = extent / cells as f64 * (1.0 + 1e-9);
        let cell_of = |v: f64, a: usize| (((v - lo[a]) / cell_mm).floor().max(0.0) as usize).min(cells - 1);
        let boxes: Vec<[usize; 4]> = triangles
            .iter()
            .map(|t| {
                let xs = t.map(|i| f64::from(planar[i as usize][0]));
                let ys = t.map(|i| f64::from(planar[i as usize][1]));
                let min = |v: [f64; 3]| v[0].min(v[1]).min(v[2]);
                let max = |v: [f64; 3]| v[0].max(v[1]).max(v[2]);
                [cell_of(min(xs), 0), cell_of(max(xs), 0), cell_of(min(ys), 1), cell_of(max(ys), 1)]
            })
            .collect();
        // Counting sort into cells: one pass to count, one to place.
        let mut count = vec![0u32; cells * cells + 1];
        for b in &boxes {
            for cy in b[2]..=b[3] {
                for cx in b[0]..=b[1] {
                    count[cy * cells + cx + 1] += 1;
                }
            }
        }
        for c in 1..count.len() {
            count[c] += count[c - 1];
        }
        let start = count.clone();
        let mut next = count;
        let mut members = vec![0u32; start[cells * cells] as usize];
        for (t, b) in boxes.iter().enumerate() {
            for cy in b[2]..=b[3] {
                for cx in b[0]..=b[1] {
                    let c = cy * cells + cx;
                    members[next[c] as usize] = t as u32;
                    next[c] += 1;
                }
            }
        }
        Self { origin: lo, cell_mm, cells, start, members }
    }

    /// The triangle over planar `p` and its barycentric weights; None off the surface.
    pub fn locate(&self, planar: &[[f32; 2]], triangles: &[[u32; 3]], p: [f64; 2]) -> Option<(usize, [f64; 3])> {
        if self.cells == 0 || !(p[0].is_finite() && p[1].is_finite()) {
            return None;
        }
        let cell = |a: usize| {
            let c = ((p[a] - self.origin[a]) / self.cell_mm).floor();
            (c >= 0.0 && c < self.cells as f64).then_some(c as usize)
        };
        let c = cell(1)? * self.cells + cell(0)?;
        let range = self.start[c] as usize..self.start[c + 1] as usize;
        self.members[range].iter().find_map(|&t| {
            let v = triangles[t as usize].map(|i| planar[i as usize].map(f64::from));
            let w = barycentric(v, p)?;
            Some((t as usize, w))
        })
    }
}

/// Barycentric weights of `p` in the planar triangle `v`, None outside it (or for a degenerate triangle).
fn barycentric(v: [[f64; 2]; 3], p: [f64; 2]) -> Option<[f64; 3]> {
    let (e1, e2) = ([v[1][0] - v[0][0], v[1][1] - v[0][1]], [v[2][0] - v[0][0], v[2][1] - v[0][1]]);
    let det = e1[0] * e2[1] - e1[1] * e2[0];
    if det.abs() < 1e-18 {
        return None;
    }
    let d = [p[0] - v[0][0], p[1] - v[0][1]];
    let b1 = (d[0] * e2[1] - d[1] * e2[0]) / det;
    let b2 = (e1[0] * d[1] - e1[1] * d[0]) / det;
    let w = [1.0 - b1 - b2, b1, b2];
    w.iter().all(|&x| x >= -EDGE_SLACK).then_some(w)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A square of 2 x 2 cells, each split into two triangles, with the value x + 2y at every vertex.
    fn square() -> (Vec<[f32; 2]>, Vec<[u32; 3]>, Vec<f64>) {
        let mut planar = vec![];
        for j in 0..3 {
            for i in 0..3 {
                planar.push([i as f32, j as f32]);
            }
        }
        let mut tris = vec![];
        for j in 0..2u32 {
            for i in 0..2u32 {
                let a = j * 3 + i;
                tris.push([a, a + 1, a + 4]);
                tris.push([a, a + 4, a + 3]);
            }
        }
        let values = planar.iter().map(|p| f64::from(p[0]) + 2.0 * f64::from(p[1])).collect();
        (planar, tris, values)
    }

    #[test]
    fn a_linear_field_is_read_back_exactly_anywhere_on_the_surface() {
        let (planar, tris, values) = square();
        let probe = Probe::new(&planar, &tris);
        for &(x, y) in &[(0.3, 0.2), (1.0, 1.0), (1.7, 0.05), (2.0, 2.0), (0.0, 1.5), (1.999, 0.001)] {
            let (t, w) = probe.locate(&planar, &tris, [x, y]).unwrap_or_else(|| panic!("({x}, {y}) not found"));
            let v: f64 = (0..3).map(|k| w[k] * values[tris[t][k] as usize]).sum();
            assert!((v - (x + 2.0 * y)).abs() < 1e-9, "({x}, {y}): {v}");
        }
    }

    #[test]
    fn points_off_the_surface_and_nan_are_not_found() {
        let (planar, tris, _) = square();
        let probe = Probe::new(&planar, &tris);
        for p in [[-0.1, 1.0], [2.1, 1.0], [1.0, 2.5], [f64::NAN, 0.0]] {
            assert!(probe.locate(&planar, &tris, p).is_none(), "{p:?}");
        }
        assert!(Probe::new(&[], &[]).locate(&[], &[], [0.0, 0.0]).is_none());
    }
}
