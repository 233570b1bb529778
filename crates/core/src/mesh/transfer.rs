//! Carrying a nodal field from one mesh of an eye onto another mesh of the same eye. Every mesh of an eye is
//! the same layered parametrisation (a planar point, a depth fraction) mapped onto the same geometry, so a
//! node of one mesh lies in the element of the other whose planar triangle holds its planar point and whose
//! layer holds its depth, and the field is that element's interpolation there (its own shape functions:
//! exact for what the element represents, linear or quadratic, wherever the triangle's planar map is affine:
//! everywhere but the triangles with an edge on a circle, whose mid-edge node lies on it, where the
//! coordinates from the corners are a close guess).

use super::Mesh;
use super::wedge;

/// Finds the element of a cut-free mesh over a planar point and depth.
pub struct Locator<'m> {
    mesh: &'m Mesh,
    /// Element of each (planar triangle, layer), `triangle * layers + layer`.
    element_at: Vec<usize>,
    origin: [f64; 2],
    cell_mm: f64,
    columns: usize,
    rows: usize,
    /// Triangles whose bounding box meets each grid cell.
    cells: Vec<Vec<usize>>,
}

/// Where a point is in an element: the element and its parametric coordinates (xi, eta, zeta).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Located {
    pub element: usize,
    pub parametric: [f64; 3],
}

/// Area coordinates within which a point counts as inside a triangle: round-off of points on an edge.
const INSIDE: f64 = -1e-10;

impl<'m> Locator<'m> {
    /// A locator over `mesh`, which must have no opened cuts (one element per triangle and layer).
    pub fn new(mesh: &'m Mesh) -> Result<Self, String> {
        if mesh.duplicated_nodes > 0 || !mesh.cuts.is_empty() {
            return Err("a field is carried from a mesh without cuts".into());
        }
        let layers = mesh.layers();
        let triangles = mesh.planar.triangles.len();
        let mut element_at = vec![usize::MAX; triangles * layers];
        for e in 0..mesh.element_count() {
            element_at[mesh.element_triangle[e] * layers + mesh.element_layer[e]] = e;
        }
        if element_at.contains(&usize::MAX) {
            return Err("the mesh has a triangle without an element in every layer".into());
        }
        let points = &mesh.planar.points;
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for p in points {
            for c in 0..2 {
                lo[c] = lo[c].min(p[c]);
                hi[c] = hi[c].max(p[c]);
            }
        }
        // About two triangles per cell.
        let area = (hi[0] - lo[0]) * (hi[1] - lo[1]);
        let cell_mm = (2.0 * area / triangles.max(1) as f64).sqrt().max(1e-6);
        let columns = ((hi[0] - lo[0]) / cell_mm).ceil() as usize + 1;
        let rows = ((hi[1] - lo[1]) / cell_mm).ceil() as usize + 1;
        let mut cells = vec![Vec::new(); columns * rows];
        for (t, tri) in mesh.planar.triangles.iter().enumerate() {
            let (mut a, mut b) = ([usize::MAX; 2], [0; 2]);
            for &v in tri {
                let (i, j) = (((points[v][0] - lo[0]) / cell_mm) as usize, ((points[v][1] - lo[1]) / cell_mm) as usize);
                a = [a[0].min(i), a[1].min(j)];
                b = [b[0].max(i), b[1].max(j)];
            }
            for j in a[1]..=b[1].min(rows - 1) {
                for i in a[0]..=b[0].min(columns - 1) {
                    cells[j * columns + i].push(t);
                }
            }
        }
        Ok(Locator { mesh, element_at, origin: lo, cell_mm, columns, rows, cells })
    }

    /// Area coordinates (xi, eta) of `p` in the element's bottom triangle, and the smallest of the three.
    fn area_coordinates(&self, element: usize, p: [f64; 2]) -> ([f64; 2], f64) {
        let el = self.mesh.element(element);
        let corner = |k: usize| self.mesh.node_info[el[k]].planar;
        let (a, b, c) = (corner(0), corner(1), corner(2));
        let (e1, e2, d) = ([b[0] - a[0], b[1] - a[1]], [c[0] - a[0], c[1] - a[1]], [p[0] - a[0], p[1] - a[1]]);
        let det = e1[0] * e2[1] - e1[1] * e2[0];
        let xi = (d[0] * e2[1] - d[1] * e2[0]) / det;
        let eta = (e1[0] * d[1] - e1[1] * d[0]) / det;
        ([xi, eta], xi.min(eta).min(1.0 - xi - eta))
    }

    /// The element over planar point `p` at depth `fraction`. A point outside the planar mesh (another mesh's
    /// boundary vertex beyond this one's chord, by the chord's sagitta) takes the triangle it is least
    /// outside, its coordinates extrapolated.
    pub fn locate(&self, p: [f64; 2], fraction: f64) -> Located {
        let mesh = self.mesh;
        let layers = mesh.layers();
        let fractions = &mesh.layer_fractions;
        let layer = (0..layers).find(|&l| fraction <= fractions[l + 1]).unwrap_or(layers - 1);
        let in_layer = |t: usize| self.element_at[t * layers + layer];
        let cell = |x: f64, n: usize| (((x / self.cell_mm).floor().max(0.0)) as usize).min(n - 1);
        let (i, j) = (cell(p[0] - self.origin[0], self.columns), cell(p[1] - self.origin[1], self.rows));
        let consider = |best: Option<(usize, [f64; 2], f64)>, t: usize| {
            let e = in_layer(t);
            let (xi, worst) = self.area_coordinates(e, p);
            match best {
                Some((_, _, w)) if w >= worst => best,
                _ => Some((e, xi, worst)),
            }
        };
        let mut best = self.cells[j * self.columns + i].iter().fold(None, |b, &t| consider(b, t));
        if best.is_none_or(|(_, _, w)| w < INSIDE) {
            best = (0..mesh.planar.triangles.len()).fold(best, consider);
        }
        // The triangles are not empty (`new`), so a best one exists.
        let (element, [xi, eta], _) = best.unwrap_or((0, [0.0; 2], 0.0));
        let el = mesh.element(element);
        let (bottom, top) = (mesh.node_info[el[0]].fraction, mesh.node_info[el[3]].fraction);
        let zeta = -1.0 + 2.0 * (fraction - bottom) / (top - bottom);
        Located { element, parametric: [xi, eta, zeta] }
    }

    /// `values` (one per node of the located mesh) at a located point.
    pub fn interpolate(&self, at: Located, values: &[[f64; 3]]) -> [f64; 3] {
        let (n, _) = wedge::shape(self.mesh.order, at.parametric);
        let mut out = [0.0; 3];
        for (w, &v) in n.iter().zip(self.mesh.element(at.element)) {
            for c in 0..3 {
                out[c] += w * values[v][c];
            }
        }
        out
    }
}

/// Each of `fields` (per node of the cut-free mesh `from`) at every node of `to`, a mesh of the same eye with
/// the same element order.
pub fn transfer(from: &Mesh, fields: &[&[[f64; 3]]], to: &Mesh) -> Result<Vec<Vec<[f64; 3]>>, String> {
    if from.order != to.order {
        return Err(format!("a field is carried between meshes of one order, not {:?} to {:?}", from.order, to.order));
    }
    if let Some(f) = fields.iter().find(|f| f.len() != from.nodes.len()) {
        return Err(format!("a field of {} values on a mesh of {} nodes", f.len(), from.nodes.len()));
    }
    let locator = Locator::new(from)?;
    let located: Vec<Located> = to.node_info.iter().map(|i| locator.locate(i.planar, i.fraction)).collect();
    Ok(fields.iter().map(|f| located.iter().map(|&at| locator.interpolate(at, f)).collect()).collect())
}

/// Whether two meshes' nodes are the same points in the same order (a plan without cuts meshes as the
/// patient's cut-free mesh), so that a field needs no interpolation between them.
pub fn same_nodes(a: &Mesh, b: &Mesh) -> bool {
    a.order == b.order && a.nodes == b.nodes
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cornea::Eye;
    use crate::mesh::ElementOrder;
    use crate::mesh::{MeshOptions, Resolution, build};
    use crate::plan::{Plan, Preset};

    /// A field each element represents exactly (affine in the measured coordinates for linear wedges,
    /// quadratic for quadratic ones, on the layered parametrisation) is carried onto a cut mesh exactly at
    /// every node away from the limbus (its triangles' mid-edge nodes lie on the circle, so their planar map is
    /// not affine and the area coordinates there are a close guess, which is all a starting state needs).
    #[test]
    fn a_field_the_elements_represent_is_carried_exactly() {
        let eye = Eye::seed_linear();
        for order in [ElementOrder::Linear, ElementOrder::Quadratic] {
            let options = MeshOptions::new(Resolution::Preview, order);
            let from = build(&eye, &Plan::empty("intact"), &options).expect("meshes");
            let to = build(&eye, &Preset::Rk4.plan(), &options).expect("meshes");
            let field = |i: &crate::mesh::NodeInfo| -> [f64; 3] {
                let [x, y] = i.planar;
                let f = i.fraction;
                match order {
                    ElementOrder::Linear => [2.0 * x - y + 0.5, x + 3.0 * y, 0.1 * x - 0.2 * y],
                    ElementOrder::Quadratic => [x * x - 0.5 * x * y + f, x * f + y, y * y - 2.0 * f * f],
                }
            };
            let values: Vec<[f64; 3]> = from.node_info.iter().map(field).collect();
            let carried = transfer(&from, &[&values], &to).expect("carries").remove(0);
            let radius = from.planar.radius_mm;
            let mut worst_inside: f64 = 0.0;
            for (info, got) in to.node_info.iter().zip(&carried) {
                let want = field(info);
                let error = (0..3).map(|c| (got[c] - want[c]).abs()).fold(0.0, f64::max);
                if info.planar[0].hypot(info.planar[1]) < radius - 1.0 {
                    worst_inside = worst_inside.max(error);
                }
            }
            // Linear wedges are bilinear through (area coordinates, depth), so x*f would not be exact; the
            // quadratic field above is in the quadratic wedge's span.
            assert!(worst_inside < 1e-10, "{order:?}: {worst_inside}");
        }
    }

    #[test]
    fn a_cut_mesh_is_not_a_source() {
        let eye = Eye::seed_linear();
        let options = MeshOptions::new(Resolution::Preview, ElementOrder::Linear);
        let cut = build(&eye, &Preset::Rk4.plan(), &options).expect("meshes");
        assert!(Locator::new(&cut).is_err());
        let intact = build(&eye, &Plan::empty("intact"), &options).expect("meshes");
        assert!(same_nodes(&intact, &build(&eye, &Plan::empty("again"), &options).expect("meshes")));
        assert!(!same_nodes(&intact, &cut));
    }
}
