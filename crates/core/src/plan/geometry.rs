//! The curves incisions follow in the x-y plane (projected onto the anterior surface for meshing).

/// A cut's curve: an open polyline, or an arc of the circle about the apex.
#[derive(Debug, Clone, PartialEq)]
pub enum CutPath {
    Polyline(Vec<[f64; 2]>),
    /// Arc of `radius` centred on the meridian `centre_deg`, spanning `arc_deg`.
    Arc {
        radius: f64,
        centre_deg: f64,
        arc_deg: f64,
    },
}

/// Most points `CutPath::sample` lays along one segment or arc: 20 m at 0.2 um spacing, far beyond any cut
/// inside an eye (at most 25 mm), so only a curve the plan check refuses gets coarser samples, instead of
/// an allocation that kills the process (a polyline to y = 1e300 drawn as an overlay before it was checked).
const MAX_SAMPLES_PER_PIECE: f64 = 1e5;

impl CutPath {
    /// Points along the curve no more than `spacing` apart, ends included, corners of polylines kept (at most
    /// `MAX_SAMPLES_PER_PIECE` per segment or arc, whatever the spacing).
    pub fn sample(&self, spacing: f64) -> Vec<[f64; 2]> {
        let spacing = spacing.max(1e-4);
        // A piece of no finite length (a NaN point) is one piece, its ends.
        let pieces =
            |len: f64| if len.is_finite() { (len / spacing).ceil().min(MAX_SAMPLES_PER_PIECE) as usize } else { 1 };
        match self {
            CutPath::Polyline(pts) => {
                let mut out = vec![pts[0]];
                for w in pts.windows(2) {
                    let (a, b) = (w[0], w[1]);
                    let len = (b[0] - a[0]).hypot(b[1] - a[1]);
                    let n = pieces(len).max(1);
                    for k in 1..=n {
                        let t = k as f64 / n as f64;
                        out.push([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]);
                    }
                }
                out
            }
            CutPath::Arc { radius, centre_deg, arc_deg } => {
                let len = radius * arc_deg.to_radians();
                let n = pieces(len).max(2);
                let start = (centre_deg - 0.5 * arc_deg).to_radians();
                (0..=n)
                    .map(|k| {
                        let a = start + arc_deg.to_radians() * k as f64 / n as f64;
                        [radius * a.cos(), radius * a.sin()]
                    })
                    .collect()
            }
        }
    }

    pub fn length(&self) -> f64 {
        match self {
            CutPath::Polyline(pts) => pts.windows(2).map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1])).sum(),
            CutPath::Arc { radius, arc_deg, .. } => radius * arc_deg.to_radians(),
        }
    }

    /// The point of the curve farthest from the apex: a polyline's farthest vertex (the distance from the
    /// apex is convex along each segment), any point of an arc (the middle). Found without sampling, so a
    /// curve reaching far outside the eye is refused before anything is laid along it.
    pub fn farthest_point(&self) -> [f64; 2] {
        match self {
            CutPath::Polyline(pts) => {
                pts.iter().copied().max_by(|a, b| a[0].hypot(a[1]).total_cmp(&b[0].hypot(b[1]))).unwrap_or([0.0; 2])
            }
            CutPath::Arc { radius, centre_deg, .. } => {
                let (s, c) = centre_deg.to_radians().sin_cos();
                [radius * c, radius * s]
            }
        }
    }

    /// Whether the curve is a closed loop (a polyline ending exactly on its start): a ring cut, no tips.
    pub fn is_closed(&self) -> bool {
        matches!(self, CutPath::Polyline(pts) if pts.len() > 3 && pts[0] == pts[pts.len() - 1])
    }

    /// End points (the tips of the cut; a closed loop's start twice).
    pub fn ends(&self) -> [[f64; 2]; 2] {
        let s = self.sample(f64::INFINITY);
        [s[0], s[s.len() - 1]]
    }

    pub fn min_distance_to_origin(&self) -> f64 {
        match self {
            CutPath::Polyline(pts) => {
                pts.windows(2).map(|w| point_segment_distance([0.0, 0.0], w[0], w[1])).fold(f64::INFINITY, f64::min)
            }
            CutPath::Arc { radius, .. } => *radius,
        }
    }

    /// The curve as a polyline: a polyline's own points (exact), an arc's chords 0.05 mm apart (within 0.1 um
    /// of the circle for the smallest allowed arcs).
    pub fn vertices(&self) -> Vec<[f64; 2]> {
        match self {
            CutPath::Polyline(pts) => pts.clone(),
            CutPath::Arc { .. } => self.sample(0.05),
        }
    }

    /// Distance (mm) from `p` to the curve: to its nearest segment, or for an arc to the circle where p lies
    /// within the arc's angles and to the nearer end elsewhere (exact, not to the chords).
    pub fn distance_to(&self, p: [f64; 2]) -> f64 {
        match self {
            CutPath::Polyline(pts) => pts
                .windows(2)
                .map(|w| point_segment_distance_squared(p, w[0], w[1]))
                .fold(f64::INFINITY, f64::min)
                .sqrt(),
            CutPath::Arc { radius, centre_deg, arc_deg } => {
                let off = (p[1].atan2(p[0]).to_degrees() - centre_deg + 180.0).rem_euclid(360.0) - 180.0;
                if off.abs() <= 0.5 * arc_deg {
                    (p[0].hypot(p[1]) - radius).abs()
                } else {
                    let end = (centre_deg + 0.5 * arc_deg * off.signum()).to_radians();
                    (p[0] - radius * end.cos()).hypot(p[1] - radius * end.sin())
                }
            }
        }
    }

    /// How far (deg) two arcs on one circle, or on circles less than `tolerance` mm apart, overlap, and how
    /// far apart their circles are (mm). Their sampled chords would cross each other at tiny angles along the
    /// whole overlap (2.7 deg triangles for two 7 mm arcs overlapping by 32.5 deg, the same for radii 10 nm
    /// apart), and all those crossings hide the pair from `sliver_with`. None for cuts that are not two such
    /// arcs; identical arcs are one cut sampled twice alike.
    pub fn arc_overlap_deg(&self, other: &CutPath, tolerance: f64) -> Option<(f64, f64)> {
        let (
            CutPath::Arc { radius: ra, centre_deg: ca, arc_deg: wa },
            CutPath::Arc { radius: rb, centre_deg: cb, arc_deg: wb },
        ) = (self, other)
        else {
            return None;
        };
        let same = |x: f64, y: f64| (x - y).abs() < 1e-9;
        let delta = (cb - ca).rem_euclid(360.0);
        let apart = (ra - rb).abs();
        if apart >= tolerance || (same(*ra, *rb) && same(*wa, *wb) && (delta < 1e-9 || 360.0 - delta < 1e-9)) {
            return None;
        }
        // B's centre relative to A's, tried a turn either way; the largest common stretch.
        let overlap = [delta - 360.0, delta, delta + 360.0]
            .iter()
            .map(|d| (0.5 * wa).min(d + 0.5 * wb) - (-0.5 * wa).max(d - 0.5 * wb))
            .fold(0.0f64, f64::max);
        (overlap > 1e-6).then_some((overlap, apart))
    }

    /// The first segment of a polyline shorter than `min` mm (1-based) and its length; repeated points
    /// (closer than 1 nm, dropped by the mesher) do not count.
    pub fn short_segment(&self, min: f64) -> Option<(usize, f64)> {
        let CutPath::Polyline(pts) = self else { return None };
        pts.windows(2)
            .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
            .enumerate()
            .find(|&(_, len)| len > 1e-6 && len < min)
            .map(|(k, len)| (k + 1, len))
    }

    /// Where a polyline folds back to within `gap` mm of itself without crossing: the point and the
    /// distance, or None. As in `sliver_with`, points within `junction` mm of the corner two adjacent
    /// segments share are not compared with each other's segment.
    pub fn self_sliver(&self, gap: f64, junction: f64) -> Option<([f64; 2], f64)> {
        let CutPath::Polyline(pts) = self else { return None };
        // Repeated points (dropped by the mesher) first, so the segments on either side of one are adjacent.
        let mut pts = pts.clone();
        pts.dedup_by(|b, a| (b[0] - a[0]).hypot(b[1] - a[1]) <= 1e-6);
        let mut worst: Option<([f64; 2], f64)> = None;
        // In a loop the last segment and the first meet at the start.
        let closed = pts.len() > 3 && pts[0] == pts[pts.len() - 1];
        let last = pts.len().saturating_sub(2);
        for (i, u) in pts.windows(2).enumerate() {
            let segment = CutPath::Polyline(u.to_vec());
            for p in segment.sample(0.025) {
                for (j, v) in pts.windows(2).enumerate() {
                    let corner = match j {
                        _ if j == i => continue,
                        _ if j + 1 == i => Some(u[0]),
                        _ if j == i + 1 => Some(u[1]),
                        _ if closed && i == 0 && j == last => Some(u[0]),
                        _ if closed && i == last && j == 0 => Some(u[1]),
                        _ => None,
                    };
                    if corner.is_some_and(|c| (c[0] - p[0]).hypot(c[1] - p[1]) < junction) {
                        continue;
                    }
                    let d = point_segment_distance(p, v[0], v[1]);
                    if d > 1e-6 && d < gap && worst.is_none_or(|(_, w)| d < w) {
                        worst = Some((p, d));
                    }
                }
            }
        }
        worst
    }

    /// A point where two non-adjacent segments of a polyline meet, if any.
    pub fn self_intersection(&self) -> Option<[f64; 2]> {
        let CutPath::Polyline(pts) = self else { return None };
        // A repeated point (dropped by the mesher) would make the segments either side of it touch.
        let mut pts = pts.clone();
        pts.dedup_by(|b, a| (b[0] - a[0]).hypot(b[1] - a[1]) <= 1e-6);
        let n = pts.len();
        let closed = n > 3 && pts[0] == pts[n - 1];
        for i in 0..n.saturating_sub(1) {
            for j in i + 1..n - 1 {
                // In a loop the last segment meets the first at the start, as neighbours do.
                if closed && i == 0 && j == n - 2 {
                    let (a, b, c) = (pts[n - 2], pts[0], pts[1]);
                    let cross = (b[0] - a[0]) * (c[1] - b[1]) - (b[1] - a[1]) * (c[0] - b[0]);
                    let dot = (b[0] - a[0]) * (c[0] - b[0]) + (b[1] - a[1]) * (c[1] - b[1]);
                    if cross.abs() < 1e-12 && dot < 0.0 {
                        return Some(b);
                    }
                    continue;
                }
                let adjacent = j == i + 1;
                if adjacent {
                    // Adjacent segments share a point; they intersect only if they fold back onto each other.
                    let (a, b, c) = (pts[i], pts[i + 1], pts[j + 1]);
                    let cross = (b[0] - a[0]) * (c[1] - b[1]) - (b[1] - a[1]) * (c[0] - b[0]);
                    let dot = (b[0] - a[0]) * (c[0] - b[0]) + (b[1] - a[1]) * (c[1] - b[1]);
                    if cross.abs() < 1e-12 && dot < 0.0 {
                        return Some(b);
                    }
                    continue;
                }
                if let Some(p) = segments_intersect(pts[i], pts[i + 1], pts[j], pts[j + 1]) {
                    return Some(p);
                }
            }
        }
        None
    }
}

/// A cut made ready for the gap checks between cuts (`Outline::sliver_with`): its curve as a polyline, points
/// 25 um apart along it, its bounding box and tips, each computed once per cut rather than once per pair.
pub struct Outline<'a> {
    path: &'a CutPath,
    vertices: Vec<[f64; 2]>,
    samples: Vec<[f64; 2]>,
    lo: [f64; 2],
    hi: [f64; 2],
    ends: [[f64; 2]; 2],
}

impl<'a> Outline<'a> {
    pub fn new(path: &'a CutPath) -> Self {
        let vertices = path.vertices();
        let (lo, hi) = bounds(&vertices);
        Self { path, samples: path.sample(0.025), lo, hi, ends: path.ends(), vertices }
    }

    /// Where this cut runs closer than `gap` (mm) to `other` without meeting it: the point on this cut and
    /// the distance, or None. Where the cuts meet (they cross, or one ends on or within `gap` of the other,
    /// which the mesher snaps together) they come arbitrarily close; points within `junction` mm of such a
    /// meeting are left out, so only cuts that run side by side are reported. A crossing at under
    /// asin(gap / junction) is not a meeting but running side by side: a cut traced over another, wobbling
    /// across it at a few degrees, is reported rather than hidden by its many crossings.
    pub fn sliver_with(&self, other: &Outline, gap: f64, junction: f64) -> Option<([f64; 2], f64)> {
        let (a, b) = (&self.vertices, &other.vertices);
        if self.lo[0] > other.hi[0] + gap
            || self.lo[1] > other.hi[1] + gap
            || self.hi[0] < other.lo[0] - gap
            || self.hi[1] < other.lo[1] - gap
        {
            return None;
        }
        // Closer than a nanometre is the same line (overlapping cuts, merged by the mesher).
        let close: Vec<([f64; 2], f64)> = self
            .samples
            .iter()
            .map(|&p| (p, other.path.distance_to(p)))
            .filter(|&(_, d)| d > 1e-6 && d < gap)
            .collect();
        if close.is_empty() {
            return None;
        }
        let mut meetings: Vec<[f64; 2]> = Vec::new();
        let grazing = (gap / junction).asin();
        for u in a.windows(2) {
            for v in b.windows(2) {
                let Some(at) = segments_intersect(u[0], u[1], v[0], v[1]) else { continue };
                let (du, dv) = ([u[1][0] - u[0][0], u[1][1] - u[0][1]], [v[1][0] - v[0][0], v[1][1] - v[0][1]]);
                let sine = (du[0] * dv[1] - du[1] * dv[0]).abs() / (du[0].hypot(du[1]) * dv[0].hypot(dv[1]));
                if sine >= grazing.sin() {
                    meetings.push(at);
                }
            }
        }
        meetings.extend(self.ends.iter().filter(|&&t| other.path.distance_to(t) < gap));
        meetings.extend(other.ends.iter().filter(|&&t| self.path.distance_to(t) < gap));
        close
            .into_iter()
            .filter(|(p, _)| meetings.iter().all(|m| (m[0] - p[0]).hypot(m[1] - p[1]) >= junction))
            .min_by(|x, y| x.1.total_cmp(&y.1))
    }
}

/// Lower-left and upper-right corners of the points' bounding box.
fn bounds(points: &[[f64; 2]]) -> ([f64; 2], [f64; 2]) {
    points.iter().fold(([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]), |(lo, hi), p| {
        ([lo[0].min(p[0]), lo[1].min(p[1])], [hi[0].max(p[0]), hi[1].max(p[1])])
    })
}

pub fn point_segment_distance(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    point_segment_distance_squared(p, a, b).sqrt()
}

/// Squared distance from p to segment ab (the mesher's size field takes the least of many, then one root).
pub fn point_segment_distance_squared(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len2 = dx * dx + dy * dy;
    let t = if len2 > 0.0 { (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2).clamp(0.0, 1.0) } else { 0.0 };
    let (ex, ey) = (p[0] - a[0] - t * dx, p[1] - a[1] - t * dy);
    ex * ex + ey * ey
}

/// Intersection point of segments ab and cd (touching counts), None if they do not meet.
pub fn segments_intersect(a: [f64; 2], b: [f64; 2], c: [f64; 2], d: [f64; 2]) -> Option<[f64; 2]> {
    let r = [b[0] - a[0], b[1] - a[1]];
    let s = [d[0] - c[0], d[1] - c[1]];
    let denom = r[0] * s[1] - r[1] * s[0];
    let qp = [c[0] - a[0], c[1] - a[1]];
    if denom.abs() < 1e-14 {
        // Parallel: overlapping collinear segments count as intersecting at the first shared point.
        let cross = qp[0] * r[1] - qp[1] * r[0];
        if cross.abs() > 1e-12 {
            return None;
        }
        let rr = r[0] * r[0] + r[1] * r[1];
        if rr == 0.0 {
            return None;
        }
        let t0 = (qp[0] * r[0] + qp[1] * r[1]) / rr;
        let t1 = t0 + (s[0] * r[0] + s[1] * r[1]) / rr;
        let (lo, hi) = (t0.min(t1), t0.max(t1));
        if hi < 0.0 || lo > 1.0 {
            return None;
        }
        let t = lo.max(0.0);
        return Some([a[0] + t * r[0], a[1] + t * r[1]]);
    }
    let t = (qp[0] * s[1] - qp[1] * s[0]) / denom;
    let u = (qp[0] * r[1] - qp[1] * r[0]) / denom;
    let eps = 1e-12;
    if (-eps..=1.0 + eps).contains(&t) && (-eps..=1.0 + eps).contains(&u) {
        Some([a[0] + t * r[0], a[1] + t * r[1]])
    } else {
        None
    }
}
