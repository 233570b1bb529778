//! The in-plane mesh: a constrained Delaunay triangulation of the corneal disk with every cut as constraint
//! edges, graded by a size field towards cuts and their tips, with a minimum-angle guarantee (spade).

use spade::{AngleLimit, ConstrainedDelaunayTriangulation, Point2, RefinementParameters, Triangulation};

use super::MeshError;
use super::domain::{Domain, Region};
use crate::plan::{Cut, point_segment_distance, point_segment_distance_squared, segments_intersect};

/// Target sizes of the in-plane mesh (mm).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SizeField {
    /// Edge length far from cuts.
    pub far_mm: f64,
    /// Edge length along cuts.
    pub cut_mm: f64,
    /// Edge length at cut tips (where the stress concentrates).
    pub tip_mm: f64,
    /// How fast the size may grow with distance from a cut (mm per mm).
    pub growth: f64,
}

impl PlanarMesh {
    /// Whether the edge a-b lies on the limbus.
    pub fn is_boundary_edge(&self, a: usize, b: usize) -> bool {
        self.boundary_edges.contains(&(a.min(b), a.max(b)))
    }
}

impl SizeField {
    /// The target edge length at `p`, for the cut polylines `cuts` (with their bounding boxes) and tips.
    fn at(&self, p: [f64; 2], cuts: &[(Vec<[f64; 2]>, [f64; 4])], tips: &[[f64; 2]]) -> f64 {
        self.at_with_far(p, cuts, tips, self.far_mm)
    }

    /// `at` with the size far from cuts `far` (the shell's, which grows away from the limbus).
    fn at_with_far(&self, p: [f64; 2], cuts: &[(Vec<[f64; 2]>, [f64; 4])], tips: &[[f64; 2]], far: f64) -> f64 {
        // Sizes grow with distance (growth >= 0), so the nearest cut and tip decide: compare squared
        // distances and take one root each (the size field is evaluated for every refined triangle, in
        // every refinement pass). Only the nearest segment counts, and only within `reach` (farther, the
        // size is `far_mm` anyway): a cut whose bounding box lies beyond the nearest segment so far, or
        // beyond the reach, cannot change the minimum, so its segments are not visited. The result is
        // the same to the bit as visiting them all.
        let reach = (far - self.cut_mm) / self.growth;
        let mut cut_d2 = if reach <= 0.0 {
            0.0
        } else if reach.is_finite() {
            (reach * (1.0 + 1e-6)).powi(2)
        } else {
            f64::INFINITY
        };
        for (pts, [x0, y0, x1, y1]) in cuts {
            let (dx, dy) = ((x0 - p[0]).max(p[0] - x1).max(0.0), (y0 - p[1]).max(p[1] - y1).max(0.0));
            // (With room for the rounding of the segment distances, which the box's does not share.)
            if dx * dx + dy * dy > cut_d2 + 1e-12 {
                continue;
            }
            for w in pts.windows(2) {
                cut_d2 = cut_d2.min(point_segment_distance_squared(p, w[0], w[1]));
            }
        }
        let tip_d2 = tips.iter().map(|t| (p[0] - t[0]).powi(2) + (p[1] - t[1]).powi(2)).fold(f64::INFINITY, f64::min);
        let mut h = far;
        if cut_d2.is_finite() {
            h = h.min(self.cut_mm + self.growth * cut_d2.sqrt());
        }
        if tip_d2.is_finite() {
            h = h.min(self.tip_mm + self.growth * tip_d2.sqrt());
        }
        h
    }
}

/// A polyline with its bounding box (x0, y0, x1, y1).
fn with_bounds(pts: &[[f64; 2]]) -> (Vec<[f64; 2]>, [f64; 4]) {
    let b = pts.iter().fold([f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY], |b, p| {
        [b[0].min(p[0]), b[1].min(p[1]), b[2].max(p[0]), b[3].max(p[1])]
    });
    (pts.to_vec(), b)
}

/// A constraint edge of the final triangulation, and the cut it belongs to.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CutEdge {
    pub a: usize,
    pub b: usize,
    /// Index into the plan's cut list.
    pub cut: usize,
    /// Radius of the circle the cut follows (arcuate cuts), so curved-edge nodes can be put on it.
    pub arc_radius: Option<f64>,
}

/// Triangles (counter-clockwise) over points of the disk, and which edges are cut.
#[derive(Debug, Clone)]
pub struct PlanarMesh {
    pub points: Vec<[f64; 2]>,
    pub triangles: Vec<[usize; 3]>,
    pub cut_edges: Vec<CutEdge>,
    /// Points on the outer circle (the limbus, or the shell's far edge).
    pub on_boundary: Vec<bool>,
    /// Edges on the outer circle (vertex pairs, smaller first). Two boundary vertices can also be joined
    /// by an interior chord, so edges are recorded, not inferred from their ends.
    pub boundary_edges: std::collections::HashSet<(usize, usize)>,
    /// Edges on the interior circles of a shell domain (limbus, end of the limbal zone), with the radius.
    pub ring_edges: std::collections::HashMap<(usize, usize), f64>,
    /// Region of each triangle.
    pub triangle_region: Vec<Region>,
    /// The limbus radius (mm).
    pub radius_mm: f64,
    pub domain: Domain,
}

/// Split every cut's sampled polyline where it meets another cut, so constraints only meet at vertices.
/// Samples closer than `clearance` to a junction are dropped: a sliver edge next to the crossing point would
/// force triangles far smaller and flatter than the size field asks for. Junctions (crossings and cut ends
/// lying on another cut) are never dropped.
fn split_at_crossings(paths: &mut [Vec<[f64; 2]>], clearance: f64) {
    split_once(paths, clearance);
    // Dropping samples lengthens chords of curved cuts, which can move a crossing slightly: split again
    // (without dropping anything) until the crossings are all vertices.
    for _ in 0..8 {
        if split_once(paths, 0.0) == 0 {
            break;
        }
    }
}

/// One pass of `split_at_crossings`; returns how many points were inserted.
fn split_once(paths: &mut [Vec<[f64; 2]>], clearance: f64) -> usize {
    let n = paths.len();
    let mut hits: Vec<Vec<(usize, [f64; 2])>> = vec![Vec::new(); n];
    let mut junctions: Vec<[f64; 2]> = Vec::new();
    for i in 0..n {
        for j in i + 1..n {
            for si in 0..paths[i].len() - 1 {
                for sj in 0..paths[j].len() - 1 {
                    let (a, b) = (paths[i][si], paths[i][si + 1]);
                    let (c, d) = (paths[j][sj], paths[j][sj + 1]);
                    if let Some(p) = segments_intersect(a, b, c, d) {
                        hits[i].push((si, p));
                        hits[j].push((sj, p));
                        junctions.push(p);
                    }
                }
            }
        }
    }
    let mut inserted = 0;
    for (path, h) in paths.iter_mut().zip(hits) {
        inserted += insert_points(path, h);
    }
    if clearance > 0.0 && !junctions.is_empty() {
        for path in paths.iter_mut() {
            clear_around(path, &junctions, clearance);
        }
    }
    inserted
}

/// A cut whose end stops a hair short of (or a hair past) another cut is taken to meet it: the end moves
/// onto the other cut. Otherwise the gap, a fraction of the mesh size, would leave sliver triangles.
fn snap_near_tips(paths: &mut [Vec<[f64; 2]>], clearance: f64) {
    for i in 0..paths.len() {
        for end in [0, paths[i].len() - 1] {
            let p = paths[i][end];
            let mut best: Option<(f64, [f64; 2])> = None;
            for (j, other) in paths.iter().enumerate() {
                if j == i {
                    continue;
                }
                for w in other.windows(2) {
                    let (a, b) = (w[0], w[1]);
                    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
                    let len2 = dx * dx + dy * dy;
                    let t = if len2 > 0.0 {
                        (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2).clamp(0.0, 1.0)
                    } else {
                        0.0
                    };
                    let q = [a[0] + t * dx, a[1] + t * dy];
                    let d = (q[0] - p[0]).hypot(q[1] - p[1]);
                    if d < clearance && best.is_none_or(|(bd, _)| d < bd) {
                        best = Some((d, q));
                    }
                }
            }
            if let Some((d, q)) = best
                && d > SNAP_MM
            {
                paths[i][end] = q;
            }
        }
    }
}

/// Remove interior samples within `clearance` of a crossing (the crossing points and the ends stay).
fn clear_around(path: &mut Vec<[f64; 2]>, crossings: &[[f64; 2]], clearance: f64) {
    let n = path.len();
    let keep: Vec<bool> = (0..n)
        .map(|k| {
            let p = path[k];
            let is_crossing = crossings.iter().any(|c| (c[0] - p[0]).hypot(c[1] - p[1]) < SNAP_MM);
            k == 0
                || k == n - 1
                || is_crossing
                || crossings.iter().all(|c| (c[0] - p[0]).hypot(c[1] - p[1]) >= clearance)
        })
        .collect();
    let mut k = 0;
    path.retain(|_| {
        k += 1;
        keep[k - 1]
    });
}

fn insert_points(path: &mut Vec<[f64; 2]>, mut hits: Vec<(usize, [f64; 2])>) -> usize {
    let mut inserted = 0;
    // Insert from the end so earlier segment indices stay valid; within one segment, farthest first.
    hits.sort_by(|x, y| {
        y.0.cmp(&x.0).then_with(|| {
            let a = path[x.0];
            let dx = (x.1[0] - a[0]).hypot(x.1[1] - a[1]);
            let dy = (y.1[0] - a[0]).hypot(y.1[1] - a[1]);
            dy.total_cmp(&dx)
        })
    });
    for (seg, p) in hits {
        let (a, b) = (path[seg], path[seg + 1]);
        let near = |q: [f64; 2]| (q[0] - p[0]).hypot(q[1] - p[1]) < SNAP_MM;
        if near(a) || near(b) {
            continue;
        }
        path.insert(seg + 1, p);
        inserted += 1;
    }
    inserted
}

/// Points of different cuts (or of one cut) closer than this are the same point: a cut drawn to end on
/// another must meet it exactly, not leave a sliver a few ulps wide.
const SNAP_MM: f64 = 1e-6;

fn snap_coincident(paths: &mut [Vec<[f64; 2]>]) {
    let mut seen: Vec<[f64; 2]> = Vec::new();
    for path in paths.iter_mut() {
        for p in path.iter_mut() {
            match seen.iter().find(|q| (q[0] - p[0]).hypot(q[1] - p[1]) < SNAP_MM) {
                Some(q) => *p = *q,
                None => seen.push(*p),
            }
        }
        path.dedup();
    }
}

/// Points along a cut, spaced from `tip` at the ends growing geometrically to `cut` in the middle.
fn graded_samples(path: &crate::plan::CutPath, size: &SizeField) -> Vec<[f64; 2]> {
    let dense = path.sample(0.01);
    let mut cumulative = vec![0.0];
    for w in dense.windows(2) {
        let l = cumulative[cumulative.len() - 1] + (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]);
        cumulative.push(l);
    }
    let total = cumulative[cumulative.len() - 1];
    let spacing = |s: f64| {
        let d = s.min(total - s).max(0.0);
        (size.tip_mm + size.growth * d).min(size.cut_mm)
    };
    // March along the arc length; then stretch the stations so the last lands exactly on the end.
    let mut stations = vec![0.0];
    while let Some(&s) = stations.last() {
        if s >= total {
            break;
        }
        stations.push(s + spacing(s));
    }
    let last = stations[stations.len() - 1];
    let k = total / last;
    let mut out = Vec::with_capacity(stations.len());
    let mut seg = 0;
    for s in stations.iter().map(|s| s * k) {
        while seg + 2 < cumulative.len() && cumulative[seg + 1] < s {
            seg += 1;
        }
        let (a, b) = (dense[seg], dense[seg + 1]);
        let len = cumulative[seg + 1] - cumulative[seg];
        let t = if len > 0.0 { ((s - cumulative[seg]) / len).clamp(0.0, 1.0) } else { 0.0 };
        out.push([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]);
    }
    // Keep polyline corners exactly (they are features of the cut).
    if let crate::plan::CutPath::Polyline(pts) = path {
        for &c in &pts[1..pts.len() - 1] {
            let nearest = (1..out.len() - 1).min_by(|&i, &j| {
                let di = (out[i][0] - c[0]).hypot(out[i][1] - c[1]);
                let dj = (out[j][0] - c[0]).hypot(out[j][1] - c[1]);
                di.total_cmp(&dj)
            });
            if let Some(i) = nearest {
                out[i] = c;
            }
        }
    }
    out
}

/// Build the planar mesh of `domain` with `cuts` as constraints.
pub fn triangulate(domain: &Domain, cuts: &[Cut], size: &SizeField) -> Result<PlanarMesh, MeshError> {
    let radius_mm = domain.outer_mm();
    let mut cdt: ConstrainedDelaunayTriangulation<Point2<f64>> = ConstrainedDelaunayTriangulation::new();
    let insert = |cdt: &mut ConstrainedDelaunayTriangulation<Point2<f64>>, p: [f64; 2]| {
        cdt.insert(Point2::new(p[0], p[1]))
            .map_err(|e| MeshError::Triangulation(format!("inserting ({:.4}, {:.4}): {e:?}", p[0], p[1])))
    };
    // The outer circle.
    let n_boundary =
        ((std::f64::consts::TAU * radius_mm / domain.far_at(size.far_mm, radius_mm)).ceil() as usize).max(24);
    let boundary: Vec<_> = (0..n_boundary)
        .map(|k| {
            let a = std::f64::consts::TAU * k as f64 / n_boundary as f64;
            insert(&mut cdt, [radius_mm * a.cos(), radius_mm * a.sin()])
        })
        .collect::<Result<_, _>>()?;
    for k in 0..n_boundary {
        cdt.add_constraint(boundary[k], boundary[(k + 1) % n_boundary]);
    }
    // The apex is a vertex, so every model has a node exactly on the optical axis.
    insert(&mut cdt, [0.0, 0.0])?;
    // Cuts, split where they cross each other.
    let mut paths: Vec<Vec<[f64; 2]>> = cuts.iter().map(|c| graded_samples(&c.path, size)).collect();
    snap_near_tips(&mut paths, 0.6 * size.tip_mm);
    // A shell's interior circles are closed polylines split where cuts cross them, like cuts among
    // themselves, so a cut may run from the cornea into the limbal zone.
    let ring_radii: Vec<f64> = domain.shell.map(|s| vec![domain.limbus_mm, s.zone_mm]).unwrap_or_default();
    for &r in &ring_radii {
        let n = ((std::f64::consts::TAU * r / domain.far_at(size.far_mm, r)).ceil() as usize).max(24);
        paths.push(
            (0..=n)
                .map(|k| {
                    let a = std::f64::consts::TAU * (k % n) as f64 / n as f64;
                    [r * a.cos(), r * a.sin()]
                })
                .collect(),
        );
    }
    split_at_crossings(&mut paths, 0.6 * size.tip_mm);
    snap_coincident(&mut paths);
    let tips: Vec<[f64; 2]> = cuts.iter().flat_map(|c| c.path.ends()).collect();
    for (ci, pts) in paths.iter().enumerate() {
        let handles: Vec<_> = pts.iter().map(|&p| insert(&mut cdt, p)).collect::<Result<_, _>>()?;
        for w in handles.windows(2) {
            if w[0] == w[1] {
                continue;
            }
            let added = cdt.try_add_constraint(w[0], w[1]);
            if added.is_empty() && !cdt.exists_constraint(w[0], w[1]) {
                let what = if ci < cuts.len() { format!("cut {}", ci + 1) } else { "the limbal circle".to_string() };
                return Err(MeshError::Triangulation(format!(
                    "{what} could not be inserted as a constraint near ({:.3}, {:.3})",
                    cdt.vertex(w[0]).position().x,
                    cdt.vertex(w[0]).position().y
                )));
            }
        }
    }
    // Refine: quality first, then the size field by inserting centroids of oversized triangles, repeated
    // until every triangle is within 1.5x of the local target size.
    let min_area = 1e-3 * size.tip_mm * size.tip_mm;
    let max_far = domain.shell.map_or(size.far_mm, |s| s.max_size_mm.max(size.far_mm));
    let params = || {
        RefinementParameters::<f64>::new()
            .with_angle_limit(AngleLimit::from_deg(25.0))
            .with_min_required_area(min_area)
            .with_max_allowed_area(0.433 * max_far * max_far)
            .with_max_additional_vertices(400_000)
    };
    let mut result = cdt.refine(params());
    let bounded: Vec<_> = paths[..cuts.len()].iter().map(|p| with_bounds(p)).collect();
    for _pass in 0..30 {
        let mut add = Vec::new();
        for f in cdt.inner_faces() {
            let p = f.positions();
            let c = [(p[0].x + p[1].x + p[2].x) / 3.0, (p[0].y + p[1].y + p[2].y) / 3.0];
            let h = match domain.shell {
                None => size.at(c, &bounded, &tips),
                Some(_) => size.at_with_far(c, &bounded, &tips, domain.far_at(size.far_mm, c[0].hypot(c[1]))),
            };
            let area = 0.5 * ((p[1].x - p[0].x) * (p[2].y - p[0].y) - (p[2].x - p[0].x) * (p[1].y - p[0].y)).abs();
            if area > 1.5 * 0.433 * h * h {
                add.push(c);
            }
        }
        if add.is_empty() {
            break;
        }
        for c in add {
            insert(&mut cdt, c)?;
        }
        result = cdt.refine(params());
    }
    if !result.refinement_complete {
        return Err(MeshError::Triangulation("refinement did not finish within its vertex budget".into()));
    }
    // Read back; boundary vertices are moved onto the circle (refinement splits boundary chords).
    let mut points = Vec::with_capacity(cdt.num_vertices());
    let mut on_boundary = vec![false; cdt.num_vertices()];
    let mut boundary_edges = std::collections::HashSet::new();
    for v in cdt.vertices() {
        let p = v.position();
        points.push([p.x, p.y]);
    }
    let mut cut_edges = Vec::new();
    let mut ring_edges = std::collections::HashMap::new();
    let mut segment_owner: Vec<(usize, [f64; 2], [f64; 2])> = Vec::new();
    for (ci, pts) in paths.iter().enumerate() {
        for w in pts.windows(2) {
            segment_owner.push((ci, w[0], w[1]));
        }
    }
    for e in cdt.undirected_edges() {
        if !e.is_constraint_edge() {
            continue;
        }
        let [a, b] = e.vertices();
        let (ia, ib) = (a.fix().index(), b.fix().index());
        let (pa, pb) = (points[ia], points[ib]);
        let mid = [0.5 * (pa[0] + pb[0]), 0.5 * (pa[1] + pb[1])];
        let owner = segment_owner.iter().find(|(_, s0, s1)| point_segment_distance(mid, *s0, *s1) < 1e-7);
        match owner {
            Some(&(ring, _, _)) if ring >= cuts.len() => {
                ring_edges.insert((ia.min(ib), ia.max(ib)), ring_radii[ring - cuts.len()]);
            }
            Some(&(cut, _, _)) => {
                let arc_radius = match cuts[cut].path {
                    crate::plan::CutPath::Arc { radius, .. } => Some(radius),
                    crate::plan::CutPath::Polyline(_) => None,
                };
                cut_edges.push(CutEdge { a: ia, b: ib, cut, arc_radius });
            }
            None => {
                on_boundary[ia] = true;
                on_boundary[ib] = true;
                boundary_edges.insert((ia.min(ib), ia.max(ib)));
            }
        }
    }
    let triangles: Vec<[usize; 3]> = cdt
        .inner_faces()
        .map(|f| {
            let v = f.vertices();
            [v[0].fix().index(), v[1].fix().index(), v[2].fix().index()]
        })
        .collect();
    let mut around: Vec<Vec<usize>> = vec![Vec::new(); points.len()];
    for (t, tri) in triangles.iter().enumerate() {
        for &v in tri {
            around[v].push(t);
        }
    }
    // Signed area of triangle t with vertex v placed at q.
    let area_with = |pts: &[[f64; 2]], t: &[usize; 3], v: usize, q: [f64; 2]| {
        let at = |k: usize| if t[k] == v { q } else { pts[t[k]] };
        let (a, b, c) = (at(0), at(1), at(2));
        0.5 * ((b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1]))
    };
    // Move a vertex radially onto a circle unless that would flatten or flip a triangle around it (where
    // two cuts run a few micrometres apart).
    let onto_circle = |points: &mut Vec<[f64; 2]>, v: usize, radius: f64| {
        let old = points[v];
        let r = old[0].hypot(old[1]);
        let new = [old[0] * radius / r, old[1] * radius / r];
        let ok = around[v]
            .iter()
            .all(|&t| area_with(points, &triangles[t], v, new) > 0.5 * area_with(points, &triangles[t], v, old));
        if ok {
            points[v] = new;
        }
    };
    for v in 0..points.len() {
        if on_boundary[v] {
            onto_circle(&mut points, v, radius_mm);
        }
    }
    for (&(a, b), &radius) in &ring_edges {
        for v in [a, b] {
            let off = (points[v][0].hypot(points[v][1]) - radius).abs();
            if off > 1e-12 && off < 0.05 {
                onto_circle(&mut points, v, radius);
            }
        }
    }
    // Refinement splits arc chords at their midpoints; those vertices go back onto the arc (a move of
    // h^2 / 8R, a micrometre or two). A vertex further off the circle is a point where another cut meets
    // the arc and stays where it is.
    for ce in &cut_edges {
        if let Some(radius) = ce.arc_radius {
            for v in [ce.a, ce.b] {
                let off = (points[v][0].hypot(points[v][1]) - radius).abs();
                if off > 1e-12 && off < 0.01 {
                    onto_circle(&mut points, v, radius);
                }
            }
        }
    }
    let triangle_region = triangles
        .iter()
        .map(|t| {
            let c = [0, 1].map(|k| (points[t[0]][k] + points[t[1]][k] + points[t[2]][k]) / 3.0);
            domain.region_at(c[0].hypot(c[1]))
        })
        .collect();
    Ok(PlanarMesh {
        points,
        triangles,
        cut_edges,
        on_boundary,
        boundary_edges,
        ring_edges,
        triangle_region,
        radius_mm: domain.limbus_mm,
        domain: *domain,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Skipping the cuts whose bounding box cannot hold the nearest segment gives the size of visiting
    /// every segment, to the bit, near cuts, between them, beyond the reach and with no cut at all.
    #[test]
    fn the_culled_size_field_is_the_full_one() {
        let size = SizeField { far_mm: 0.35, cut_mm: 0.06, tip_mm: 0.03, growth: 0.3 };
        let radial = |deg: f64| -> Vec<[f64; 2]> {
            let a = deg.to_radians();
            (0..=20).map(|k| 1.5 + 0.15 * k as f64).map(|r| [r * a.cos(), r * a.sin()]).collect()
        };
        let arc: Vec<[f64; 2]> =
            (0..=30).map(|k| (0.4 + 0.03 * k as f64, 3.5)).map(|(a, r)| [r * f64::cos(a), r * f64::sin(a)]).collect();
        let cuts = [radial(0.0), radial(90.0), radial(200.0), arc];
        let tips: Vec<[f64; 2]> = cuts.iter().flat_map(|c| [c[0], c[c.len() - 1]]).collect();
        let full = |p: [f64; 2]| -> f64 {
            let d2 = cuts
                .iter()
                .flat_map(|c| c.windows(2).map(move |w| point_segment_distance_squared(p, w[0], w[1])))
                .fold(f64::INFINITY, f64::min);
            let t2 = tips.iter().map(|t| (p[0] - t[0]).powi(2) + (p[1] - t[1]).powi(2)).fold(f64::INFINITY, f64::min);
            size.far_mm.min(size.cut_mm + size.growth * d2.sqrt()).min(size.tip_mm + size.growth * t2.sqrt())
        };
        let bounded: Vec<_> = cuts.iter().map(|c| with_bounds(c)).collect();
        let mut near = 0;
        for k in 0..4000 {
            let (t, r) = (k as f64 * 0.618_034 * std::f64::consts::TAU, 5.8 * (k as f64 / 3999.0).sqrt());
            let p = [r * t.cos(), r * t.sin()];
            let (got, want) = (size.at(p, &bounded, &tips), full(p));
            assert_eq!(got.to_bits(), want.to_bits(), "at ({:.4}, {:.4}): {got} against {want}", p[0], p[1]);
            near += usize::from(want < size.far_mm);
        }
        assert!(near > 400 && near < 3600, "{near} of 4000 points near a cut");
        assert_eq!(size.at([1.0, 1.0], &[], &[]), size.far_mm);
    }
}
