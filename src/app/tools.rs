//! Mouse tools of the plan editor as plain geometry: a drag from one surface point to another becomes an
//! incision (with snapping to 5 degree meridians and to the optical-zone circle), and a selected incision
//! offers handles that move or resize it. No egui types here, so all of it is unit-tested.

use keratoplan_core::plan::{CutPath, Depth, Incision};

/// A polyline drawn back to within this of its start (mm) closes into a loop.
pub const CLOSE_ON_START_MM: f64 = 0.3;

/// What a drag in the viewport does.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Tool {
    /// Click selects an incision; dragging a handle moves or resizes it; dragging elsewhere orbits.
    Select,
    Radial,
    Arcuate,
    Straight,
    Polyline,
}

impl Tool {
    pub const ALL: [Tool; 5] = [Tool::Select, Tool::Radial, Tool::Arcuate, Tool::Straight, Tool::Polyline];
    pub fn label(self) -> &'static str {
        match self {
            Tool::Select => "Select",
            Tool::Radial => "Radial",
            Tool::Arcuate => "Arcuate",
            Tool::Straight => "Straight",
            Tool::Polyline => "Polyline",
        }
    }

    /// The key that picks this tool (1 to 5, in the order of the tool buttons).
    pub fn key(self) -> eframe::egui::Key {
        use eframe::egui::Key;
        match self {
            Tool::Select => Key::Num1,
            Tool::Radial => Key::Num2,
            Tool::Arcuate => Key::Num3,
            Tool::Straight => Key::Num4,
            Tool::Polyline => Key::Num5,
        }
    }

    /// What to do with this tool in hand on an empty plan (the viewport's one-line hint for a newcomer).
    pub fn hint(self) -> &'static str {
        match self {
            Tool::Select => {
                "Empty plan: press 2 (or pick Radial above) and drag outward from the optical zone to add a radial cut"
            }
            Tool::Radial => "Radial: drag outward from the optical-zone circle to add a radial cut",
            Tool::Arcuate => "Arcuate: drag around the cornea at the arc's diameter to add an arcuate cut",
            Tool::Straight => "Straight: drag from one end of the cut to the other to add a straight cut",
            Tool::Polyline => {
                "Polyline: drag along the path of the cut to add a free polyline cut; end on its start for a ring"
            }
        }
    }
}

/// Snapping settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Snap {
    pub enabled: bool,
    /// Meridian step (deg).
    pub meridian_step_deg: f64,
    /// Diameter of the optical-zone circle that radii snap to (mm).
    pub optical_zone_mm: f64,
    /// How near (mm) a radius must come to the optical-zone circle to snap onto it.
    pub radius_tolerance_mm: f64,
}

impl Default for Snap {
    fn default() -> Self {
        Self { enabled: true, meridian_step_deg: 5.0, optical_zone_mm: 3.0, radius_tolerance_mm: 0.3 }
    }
}

impl Snap {
    pub fn angle(&self, deg: f64) -> f64 {
        let a = deg.rem_euclid(360.0);
        // Unsnapped, to 0.1 deg: finer than a hand places a cut, and the plan file and labels say 47.4, not
        // 47.38261092.
        let step = if self.enabled { self.meridian_step_deg } else { 0.1 };
        round(a, step).rem_euclid(360.0)
    }
    pub fn radius(&self, r: f64) -> f64 {
        let oz = 0.5 * self.optical_zone_mm;
        if self.enabled && (r - oz).abs() <= self.radius_tolerance_mm { oz } else { r }
    }
    /// A point snapped in angle and radius.
    pub fn point(&self, p: [f64; 2]) -> [f64; 2] {
        let (r, a) = (self.radius(p[0].hypot(p[1])), self.angle(angle_deg(p)));
        polar(r, a)
    }
}

/// A drawn point to the micrometre (polyline vertices), for the same reason.
fn round_point(p: [f64; 2]) -> [f64; 2] {
    [round(p[0], 0.001), round(p[1], 0.001)]
}

pub fn angle_deg(p: [f64; 2]) -> f64 {
    p[1].atan2(p[0]).to_degrees().rem_euclid(360.0)
}

pub fn polar(r: f64, deg: f64) -> [f64; 2] {
    let (s, c) = deg.to_radians().sin_cos();
    [r * c, r * s]
}

/// `v` to the nearest multiple of `step`. A decimal step divides by its reciprocal, so the result is the
/// double nearest the decimal (706 / 100 = 7.06, where 706 * 0.01 = 7.0600000000000005 went into the plan
/// file and every label).
fn round(v: f64, step: f64) -> f64 {
    let per_unit = (1.0 / step).round();
    if step < 1.0 && (per_unit * step - 1.0).abs() < 1e-12 {
        (v * per_unit).round() / per_unit
    } else {
        (v / step).round() * step
    }
}

/// Signed smallest angle from a to b (deg), in (-180, 180].
fn angle_between(a: f64, b: f64) -> f64 {
    let d = (b - a).rem_euclid(360.0);
    if d > 180.0 { d - 360.0 } else { d }
}

/// The incision a drag from `start` to `end` draws with `tool` (planar mm); `trail` holds the points the
/// pointer passed through (for the polyline). None when the drag is too short to mean anything yet.
pub fn incision_from_drag(
    tool: Tool,
    start: [f64; 2],
    end: [f64; 2],
    trail: &[[f64; 2]],
    snap: &Snap,
    depth: Depth,
) -> Option<Incision> {
    let moved = (end[0] - start[0]).hypot(end[1] - start[1]);
    match tool {
        Tool::Select => None,
        Tool::Radial => {
            // Along the meridian of the start point, from the nearer radius to the farther one.
            let axis = snap.angle(angle_deg(start));
            let (r0, r1) = (snap.radius(start[0].hypot(start[1])), end[0].hypot(end[1]));
            let (inner, outer) = if r0 <= r1 { (r0, r1) } else { (r1, r0) };
            if outer - inner < 0.05 {
                return None;
            }
            Some(Incision::Radial {
                count: 1,
                optical_zone_mm: round(2.0 * inner, 0.01),
                outer_diameter_mm: Some(round(2.0 * outer, 0.01)),
                length_mm: None,
                axis_deg: axis,
                depth,
            })
        }
        Tool::Arcuate => {
            // On the circle through the start point; the arc spans from the start angle to the end angle.
            let radius = snap.radius(start[0].hypot(start[1]));
            let (a0, a1) = (snap.angle(angle_deg(start)), snap.angle(angle_deg(end)));
            let span = angle_between(a0, a1);
            if span.abs() < 1.0 {
                return None;
            }
            Some(Incision::Arcuate {
                optical_zone_mm: round(2.0 * radius, 0.01),
                arc_deg: span.abs(),
                axis_deg: (a0 + 0.5 * span).rem_euclid(360.0),
                paired: false,
                depth,
            })
        }
        Tool::Straight => {
            if moved < 0.05 {
                return None;
            }
            let mid = [0.5 * (start[0] + end[0]), 0.5 * (start[1] + end[1])];
            let axis = angle_deg(mid);
            let dir = angle_deg([end[0] - start[0], end[1] - start[1]]);
            // Nearly perpendicular to the meridian through its middle: a transverse cut on that meridian.
            let off = angle_between(axis + 90.0, dir).abs();
            let off = off.min(180.0 - off);
            if snap.enabled && off <= 0.5 * snap.meridian_step_deg {
                Some(Incision::Transverse {
                    length_mm: round(moved, 0.01),
                    distance_mm: round(mid[0].hypot(mid[1]), 0.01),
                    axis_deg: snap.angle(axis),
                    paired: false,
                    depth,
                })
            } else {
                Some(Incision::Polyline { points_mm: vec![round_point(start), round_point(end)], depth })
            }
        }
        Tool::Polyline => {
            let mut points = vec![start];
            for &p in trail.iter().chain(std::iter::once(&end)) {
                let last = points[points.len() - 1];
                if (p[0] - last[0]).hypot(p[1] - last[1]) >= 0.2 {
                    points.push(p);
                }
            }
            let mut points: Vec<[f64; 2]> = points.into_iter().map(round_point).collect();
            // Back on its start after going round: a closed loop (a ring cut), ended exactly on the start.
            let back = (end[0] - start[0]).hypot(end[1] - start[1]) < CLOSE_ON_START_MM;
            let round = CutPath::Polyline(points.clone()).length() > 4.0 * CLOSE_ON_START_MM;
            if back && round && points.len() >= 4 {
                let n = points.len();
                points[n - 1] = points[0];
                // A corner left within a sample's spacing of the start would make a segment too short to mesh.
                while points.len() > 4 {
                    let (p, q) = (points[points.len() - 2], points[0]);
                    if (p[0] - q[0]).hypot(p[1] - q[1]) >= 0.2 {
                        break;
                    }
                    points.remove(points.len() - 2);
                }
            }
            (points.len() >= 2).then_some(Incision::Polyline { points_mm: points, depth })
        }
    }
}

/// What a handle of the selected incision changes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HandleKind {
    /// Radial: the inner end (optical zone); arcuate and transverse: one end (0 or 1).
    End(usize),
    /// Radial: the outer end.
    Outer,
    /// The whole incision (rotate about the apex, or move in radius).
    Body,
    /// Polyline vertex k.
    Vertex(usize),
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Handle {
    pub kind: HandleKind,
    pub at: [f64; 2],
}

/// Handles of an incision (on its first cut for the multi-cut types).
pub fn handles(incision: &Incision) -> Vec<Handle> {
    let h = |kind, at| Handle { kind, at };
    match *incision {
        Incision::Radial { optical_zone_mm, outer_diameter_mm, length_mm, axis_deg, .. } => {
            let r0 = 0.5 * optical_zone_mm;
            let r1 = outer_diameter_mm.map(|d| 0.5 * d).or(length_mm.map(|l| r0 + l)).unwrap_or(r0);
            vec![
                h(HandleKind::End(0), polar(r0, axis_deg)),
                h(HandleKind::Outer, polar(r1, axis_deg)),
                h(HandleKind::Body, polar(0.5 * (r0 + r1), axis_deg)),
            ]
        }
        Incision::Arcuate { optical_zone_mm, arc_deg, axis_deg, .. } => {
            let r = 0.5 * optical_zone_mm;
            vec![
                h(HandleKind::End(0), polar(r, axis_deg - 0.5 * arc_deg)),
                h(HandleKind::End(1), polar(r, axis_deg + 0.5 * arc_deg)),
                h(HandleKind::Body, polar(r, axis_deg)),
            ]
        }
        Incision::Transverse { length_mm, distance_mm, axis_deg, .. } => {
            let mid = polar(distance_mm, axis_deg);
            let t = polar(0.5 * length_mm, axis_deg + 90.0);
            vec![
                h(HandleKind::End(0), [mid[0] - t[0], mid[1] - t[1]]),
                h(HandleKind::End(1), [mid[0] + t[0], mid[1] + t[1]]),
                h(HandleKind::Body, mid),
            ]
        }
        Incision::Polyline { ref points_mm, .. } => {
            points_mm.iter().enumerate().map(|(k, &p)| h(HandleKind::Vertex(k), p)).collect()
        }
    }
}

/// The incision with handle `kind` dragged to `p`; None where the handle does not belong to it.
pub fn drag_handle(incision: &Incision, kind: HandleKind, p: [f64; 2], snap: &Snap) -> Option<Incision> {
    let mut out = incision.clone();
    let (r, a) = (p[0].hypot(p[1]), snap.angle(angle_deg(p)));
    match (&mut out, kind) {
        (Incision::Radial { optical_zone_mm, .. }, HandleKind::End(0)) => {
            *optical_zone_mm = round(2.0 * snap.radius(r), 0.01);
        }
        (Incision::Radial { outer_diameter_mm, length_mm, optical_zone_mm, .. }, HandleKind::Outer) => {
            if length_mm.is_some() {
                *length_mm = Some(round(r - 0.5 * *optical_zone_mm, 0.01));
            } else {
                *outer_diameter_mm = Some(round(2.0 * r, 0.01));
            }
        }
        (Incision::Radial { axis_deg, .. }, HandleKind::Body) => *axis_deg = a,
        (Incision::Arcuate { arc_deg, axis_deg, .. }, HandleKind::End(end)) => {
            // Keep the other end where it is.
            let sign = if end == 0 { 1.0 } else { -1.0 };
            let fixed = *axis_deg + sign * 0.5 * *arc_deg;
            let span = angle_between(fixed, a);
            if span.abs() < 1.0 {
                return None;
            }
            *arc_deg = span.abs();
            *axis_deg = (fixed + 0.5 * span).rem_euclid(360.0);
        }
        (Incision::Arcuate { optical_zone_mm, axis_deg, .. }, HandleKind::Body) => {
            *optical_zone_mm = round(2.0 * snap.radius(r), 0.01);
            *axis_deg = a;
        }
        (Incision::Transverse { length_mm, distance_mm, axis_deg, .. }, HandleKind::End(end)) => {
            let mid = polar(*distance_mm, *axis_deg);
            let t = polar(0.5 * *length_mm, *axis_deg + 90.0);
            let sign = if end == 0 { 1.0 } else { -1.0 };
            let fixed = [mid[0] + sign * t[0], mid[1] + sign * t[1]];
            let length = (p[0] - fixed[0]).hypot(p[1] - fixed[1]);
            if length < 0.05 {
                return None;
            }
            // Stay perpendicular to the meridian: only the length changes, symmetrically.
            *length_mm = round(length, 0.01);
        }
        (Incision::Transverse { distance_mm, axis_deg, .. }, HandleKind::Body) => {
            *distance_mm = round(r, 0.01);
            *axis_deg = a;
        }
        (Incision::Polyline { points_mm, .. }, HandleKind::Vertex(k)) if k < points_mm.len() => {
            points_mm[k] = round_point(p)
        }
        _ => return None,
    }
    Some(out)
}

/// The handle of `incision` nearest `p` within `tolerance_mm`.
pub fn handle_near(incision: &Incision, p: [f64; 2], tolerance_mm: f64) -> Option<HandleKind> {
    handles(incision)
        .into_iter()
        .map(|h| (h.kind, (h.at[0] - p[0]).hypot(h.at[1] - p[1])))
        .filter(|&(_, d)| d <= tolerance_mm)
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(k, _)| k)
}

/// Index of the incision whose cuts pass nearest `p`, within `tolerance_mm`.
pub fn incision_near(incisions: &[Incision], p: [f64; 2], tolerance_mm: f64) -> Option<usize> {
    let mut best: Option<(usize, f64)> = None;
    for (k, inc) in incisions.iter().enumerate() {
        let Ok(paths) = inc.paths() else { continue };
        for path in paths {
            let pts = path.sample(0.05);
            for w in pts.windows(2) {
                let d = keratoplan_core::plan::point_segment_distance(p, w[0], w[1]);
                if d <= tolerance_mm && best.is_none_or(|(_, bd)| d < bd) {
                    best = Some((k, d));
                }
            }
        }
    }
    best.map(|(k, _)| k)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn depth() -> Depth {
        Depth::fraction(0.9)
    }

    #[test]
    fn rounded_values_are_the_decimals_they_stand_for() {
        for k in 0..2000 {
            let v = round(k as f64 * 0.005 + 0.0013, 0.01);
            let text = v.to_string();
            assert!(text.split('.').nth(1).is_none_or(|d| d.len() <= 2), "{k}: {text}");
        }
        assert_eq!(round(7.0612, 0.01).to_string(), "7.06");
        assert_eq!(round(47.4, 5.0), 45.0);
        assert_eq!(round(-3.3, 0.5), -3.5);
        let free = Snap { enabled: false, ..Snap::default() };
        assert_eq!(free.angle(47.38261092).to_string(), "47.4");
        let drawn = incision_from_drag(Tool::Polyline, [1.23456789, 2.0], [2.2, 2.98765], &[], &free, depth());
        let Some(Incision::Polyline { points_mm, .. }) = drawn else { panic!("a polyline: {drawn:?}") };
        assert_eq!(format!("{points_mm:?}"), "[[1.235, 2.0], [2.2, 2.988]]");
    }

    #[test]
    fn radial_drag_snaps_to_meridian_and_optical_zone() {
        let snap = Snap::default();
        let start = polar(1.62, 47.0);
        let end = polar(5.0, 48.0);
        let inc = incision_from_drag(Tool::Radial, start, end, &[], &snap, depth()).expect("long enough");
        match inc {
            Incision::Radial { count, optical_zone_mm, outer_diameter_mm, axis_deg, .. } => {
                assert_eq!(count, 1);
                assert_eq!(optical_zone_mm, 3.0);
                assert!((outer_diameter_mm.expect("outer") - 10.0).abs() < 0.011);
                assert_eq!(axis_deg, 45.0);
            }
            other => panic!("{other:?}"),
        }
        let free = Snap { enabled: false, ..snap };
        match incision_from_drag(Tool::Radial, start, end, &[], &free, depth()) {
            Some(Incision::Radial { axis_deg, optical_zone_mm, .. }) => {
                assert!((axis_deg - 47.0).abs() < 1e-9);
                assert!((optical_zone_mm - 3.24).abs() < 1e-9);
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn arcuate_drag_spans_the_two_angles() {
        let snap = Snap::default();
        let inc = incision_from_drag(Tool::Arcuate, polar(3.5, 62.0), polar(3.4, 118.0), &[], &snap, depth());
        match inc {
            Some(Incision::Arcuate { optical_zone_mm, arc_deg, axis_deg, .. }) => {
                assert_eq!(optical_zone_mm, 7.0);
                assert!((arc_deg - 60.0).abs() < 1e-9, "{arc_deg}");
                assert!((axis_deg - 90.0).abs() < 1e-9, "{axis_deg}");
            }
            other => panic!("{other:?}"),
        }
        // Across 0 deg the arc takes the short way round.
        match incision_from_drag(Tool::Arcuate, polar(3.5, 340.0), polar(3.5, 20.0), &[], &snap, depth()) {
            Some(Incision::Arcuate { arc_deg, axis_deg, .. }) => {
                assert!((arc_deg - 40.0).abs() < 1e-9);
                assert!(axis_deg.abs() < 1e-9 || (axis_deg - 360.0).abs() < 1e-9, "{axis_deg}");
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn straight_drag_is_transverse_when_perpendicular_else_a_segment() {
        let snap = Snap::default();
        match incision_from_drag(Tool::Straight, [3.0, -1.5], [3.0, 1.5], &[], &snap, depth()) {
            Some(Incision::Transverse { length_mm, distance_mm, axis_deg, .. }) => {
                assert!((length_mm - 3.0).abs() < 1e-9 && (distance_mm - 3.0).abs() < 1e-9 && axis_deg == 0.0);
            }
            other => panic!("{other:?}"),
        }
        assert!(matches!(
            incision_from_drag(Tool::Straight, [1.0, 1.0], [4.0, 2.0], &[], &snap, depth()),
            Some(Incision::Polyline { .. })
        ));
        assert!(incision_from_drag(Tool::Straight, [1.0, 1.0], [1.01, 1.0], &[], &snap, depth()).is_none());
    }

    #[test]
    fn a_polyline_drawn_back_onto_its_start_closes_into_a_ring() {
        let square: Vec<[f64; 2]> = (0..=40)
            .map(|k| {
                let t = k as f64 / 10.0;
                match k / 10 {
                    0 => [2.0 + t, 2.0],
                    1 => [3.0, 2.0 + (t - 1.0)],
                    2 => [3.0 - (t - 2.0), 3.0],
                    _ => [2.0, 3.0 - (t - 3.0)],
                }
            })
            .collect();
        let end = [2.05, 2.1];
        let drawn =
            incision_from_drag(Tool::Polyline, square[0], end, &square[1..], &Snap::default(), Depth::fraction(0.5));
        let Some(Incision::Polyline { points_mm, .. }) = drawn else { panic!("a polyline: {drawn:?}") };
        assert_eq!(points_mm.first(), points_mm.last(), "closed exactly on its start");
        assert!(CutPath::Polyline(points_mm.clone()).is_closed());
        let n = points_mm.len();
        let gap = (points_mm[n - 2][0] - points_mm[0][0]).hypot(points_mm[n - 2][1] - points_mm[0][1]);
        assert!(gap >= 0.2, "no segment shorter than the sampling: {gap}");
        // Ended away from the start it stays open.
        let open = incision_from_drag(
            Tool::Polyline,
            square[0],
            [2.0, 2.5],
            &square[1..35],
            &Snap::default(),
            Depth::fraction(0.5),
        );
        let Some(Incision::Polyline { points_mm, .. }) = open else { panic!("a polyline") };
        assert_ne!(points_mm.first(), points_mm.last());
    }

    #[test]
    fn polyline_keeps_points_0_2_mm_apart() {
        let trail: Vec<[f64; 2]> = (1..100).map(|k| [1.0 + 0.02 * k as f64, 1.0]).collect();
        match incision_from_drag(Tool::Polyline, [1.0, 1.0], [3.0, 1.0], &trail, &Snap::default(), depth()) {
            Some(Incision::Polyline { points_mm, .. }) => {
                assert!(points_mm.len() >= 10 && points_mm.len() <= 11, "{}", points_mm.len());
                for w in points_mm.windows(2) {
                    assert!((w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]) >= 0.2 - 1e-12);
                }
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn handles_move_and_resize() {
        let snap = Snap::default();
        let radial =
            incision_from_drag(Tool::Radial, polar(1.5, 0.0), polar(4.5, 0.0), &[], &snap, depth()).expect("radial");
        let hs = handles(&radial);
        assert_eq!(handle_near(&radial, hs[1].at, 0.2), Some(HandleKind::Outer));
        let longer = drag_handle(&radial, HandleKind::Outer, [5.0, 0.0], &snap).expect("resizes");
        assert!(matches!(longer, Incision::Radial { outer_diameter_mm: Some(d), .. } if (d - 10.0).abs() < 1e-9));
        let rotated = drag_handle(&radial, HandleKind::Body, polar(3.0, 91.0), &snap).expect("rotates");
        assert!(matches!(rotated, Incision::Radial { axis_deg, .. } if axis_deg == 90.0));
        let arc =
            Incision::Arcuate { optical_zone_mm: 7.0, arc_deg: 60.0, axis_deg: 90.0, paired: true, depth: depth() };
        // Dragging the 120 deg end to 135 deg keeps the 60 deg end: a 75 deg arc centred on 97.5 deg.
        let wider = drag_handle(&arc, HandleKind::End(1), polar(3.5, 135.0), &snap).expect("resizes");
        assert!(
            matches!(wider, Incision::Arcuate { arc_deg, axis_deg, .. } if (arc_deg - 75.0).abs() < 1e-9 && (axis_deg - 97.5).abs() < 1e-9),
            "{wider:?}"
        );
        assert_eq!(incision_near(&[radial.clone(), arc.clone()], polar(3.5, 80.0), 0.2), Some(1));
        assert_eq!(incision_near(&[radial, arc], polar(2.0, 200.0), 0.2), None);
    }
}
