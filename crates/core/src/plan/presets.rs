//! Standard incision patterns, as plans made of the basic incision types.

use super::{Depth, Incision, Plan};

/// The plans a surgeon starts from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Preset {
    Empty,
    Rk4,
    Rk8,
    Arcs45,
    Arcs60,
    Arcs90,
    TCuts,
    RuizTrapezoid,
    Hexagonal,
}

impl Preset {
    pub const ALL: [Preset; 9] = [
        Preset::Empty,
        Preset::Rk4,
        Preset::Rk8,
        Preset::Arcs45,
        Preset::Arcs60,
        Preset::Arcs90,
        Preset::TCuts,
        Preset::RuizTrapezoid,
        Preset::Hexagonal,
    ];

    pub fn file_stem(self) -> &'static str {
        match self {
            Preset::Empty => "empty",
            Preset::Rk4 => "rk4-oz3",
            Preset::Rk8 => "rk8-oz3",
            Preset::Arcs45 => "arcs45-oz7",
            Preset::Arcs60 => "arcs60-oz7",
            Preset::Arcs90 => "arcs90-oz7",
            Preset::TCuts => "t-cuts",
            Preset::RuizTrapezoid => "ruiz-trapezoid",
            Preset::Hexagonal => "hexagonal",
        }
    }

    pub fn plan(self) -> Plan {
        let d = Depth::fraction(0.9);
        let rk = |count| Incision::Radial {
            count,
            optical_zone_mm: 3.0,
            outer_diameter_mm: Some(9.0),
            length_mm: None,
            axis_deg: 0.0,
            depth: d,
        };
        let arcs =
            |arc_deg| Incision::Arcuate { optical_zone_mm: 7.0, arc_deg, axis_deg: 90.0, paired: true, depth: d };
        let (name, incisions) = match self {
            Preset::Empty => ("empty plan", vec![]),
            Preset::Rk4 => ("RK 4 incisions, 3 mm optical zone", vec![rk(4)]),
            Preset::Rk8 => ("RK 8 incisions, 3 mm optical zone", vec![rk(8)]),
            Preset::Arcs45 => ("paired 45 deg arcs at 7 mm", vec![arcs(45.0)]),
            Preset::Arcs60 => ("paired 60 deg arcs at 7 mm", vec![arcs(60.0)]),
            Preset::Arcs90 => ("paired 90 deg arcs at 7 mm", vec![arcs(90.0)]),
            Preset::TCuts => (
                "T-cut pair, 3 mm long at 3.5 mm on 90 deg",
                vec![Incision::Transverse { length_mm: 3.0, distance_mm: 3.5, axis_deg: 90.0, paired: true, depth: d }],
            ),
            Preset::RuizTrapezoid => {
                // Two transverse cuts in the steep meridian joined by semi-radial cuts that converge outwards.
                let mut v = vec![Incision::Transverse {
                    length_mm: 3.0,
                    distance_mm: 2.5,
                    axis_deg: 90.0,
                    paired: true,
                    depth: d,
                }];
                for (sx, sy) in [(1.0, 1.0), (-1.0, 1.0), (1.0, -1.0), (-1.0, -1.0)] {
                    v.push(Incision::Polyline {
                        points_mm: vec![[sx * 1.5, sy * 2.5], [sx * 1.0, sy * 4.5]],
                        depth: d,
                    });
                }
                ("Ruiz trapezoidal keratotomy, steep meridian 90 deg", v)
            }
            Preset::Hexagonal => {
                // Six straight cuts around a 6 mm zone, corners left uncut so the centre stays attached.
                let v = [30.0, 90.0, 150.0]
                    .iter()
                    .map(|&axis_deg| Incision::Transverse {
                        length_mm: 2.4,
                        distance_mm: 3.0,
                        axis_deg,
                        paired: true,
                        depth: d,
                    })
                    .collect();
                ("hexagonal keratotomy, 6 mm zone", v)
            }
        };
        Plan { name: name.into(), incisions }
    }

    /// The name for `after`, an edit of `before`: a preset's name describes its cuts ("RK 4 incisions, 3 mm
    /// optical zone"), so once the cuts change while the name does not, the name says it was edited
    /// (the empty preset's becomes "untitled"). A name the user gave, or changed in the same edit, is kept.
    pub fn name_after_edit(before: &Plan, after: &Plan) -> String {
        if after.name != before.name || after.incisions == before.incisions {
            return after.name.clone();
        }
        match Preset::ALL.into_iter().find(|p| p.plan() == *before) {
            Some(Preset::Empty) => "untitled".into(),
            Some(_) => format!("{} (edited)", before.name),
            None => after.name.clone(),
        }
    }
}
