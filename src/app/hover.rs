//! The shown field's value under the pointer: read from the scenes already on screen (`Scene::value_at`, a
//! search, no new computation), for the status bar and the label beside the pointer; in compare mode for
//! both plans and their difference.

use keratoplan_render::View;

use super::state::PlanId;

/// The field under the pointer in one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Hover {
    /// The planar point under the pointer (mm).
    pub mm: [f64; 2],
    pub view: View,
    /// The value of each plan shown there, in the order shown; None where the point is off its surface.
    pub values: Vec<Reading>,
}

/// One plan's value under the pointer.
#[derive(Debug, Clone, PartialEq)]
pub struct Reading {
    pub plan: PlanId,
    pub value: Option<f64>,
    /// The map shows the last finished result, not the plan as edited (it is being re-solved).
    pub stale: bool,
}

impl Hover {
    fn number(&self, v: f64) -> String {
        match self.view {
            // Signed fields: a change and a height above a sphere.
            View::Refraction | View::Elevation => format!("{v:+.2} {}", self.view.unit()),
            _ => format!("{v:.2} {}", self.view.unit()),
        }
    }

    /// A minus B where both plans are shown and both have a value here.
    fn difference(&self) -> Option<f64> {
        match self.values.as_slice() {
            [a, b] => Some(a.value? - b.value?),
            _ => None,
        }
    }

    fn readings(&self, named: bool) -> Vec<String> {
        let mut parts: Vec<String> = self
            .values
            .iter()
            .map(|r| {
                let value = r.value.map_or_else(|| "off the cornea".to_string(), |v| self.number(v));
                let stale = if r.stale { " (last finished result)" } else { "" };
                if named { format!("{} {value}{stale}", r.plan.name()) } else { format!("{value}{stale}") }
            })
            .collect();
        if let Some(d) = self.difference() {
            parts.push(format!("A - B {}", self.number(d)));
        }
        parts
    }

    /// The status bar's line: "refractive change -1.23 D at (1.00, 0.50) mm, r 1.12 mm, 27 deg".
    pub fn status_text(&self) -> String {
        let [x, y] = self.mm;
        format!(
            "{} {} at ({x:.2}, {y:.2}) mm, r {:.2} mm, {:.0} deg",
            self.view.quantity(),
            self.readings(self.values.len() > 1).join(", "),
            x.hypot(y),
            super::tools::angle_deg(self.mm)
        )
    }

    /// The label beside the pointer: the value(s) alone, one per line.
    pub fn label_text(&self) -> String {
        self.readings(self.values.len() > 1).join("\n")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn compare_mode_reads_both_plans_and_their_difference() {
        let h = Hover {
            mm: [1.0, 0.0],
            view: View::Refraction,
            values: vec![
                Reading { plan: PlanId::A, value: Some(-1.25), stale: false },
                Reading { plan: PlanId::B, value: Some(0.5), stale: true },
            ],
        };
        assert_eq!(
            h.status_text(),
            "refractive change A -1.25 D, B +0.50 D (last finished result), A - B -1.75 D at (1.00, 0.00) mm, r 1.00 mm, 0 deg"
        );
        let one = Hover { mm: [0.0, 2.0], view: View::Displacement, values: vec![h.values[0].clone()] };
        assert_eq!(one.label_text(), "-1.25 um", "one plan: the value alone, unsigned format for a magnitude");
        let off = Hover { values: vec![Reading { plan: PlanId::A, value: None, stale: false }], ..one };
        assert!(
            off.status_text().starts_with("displacement off the cornea at (0.00, 2.00) mm"),
            "{}",
            off.status_text()
        );
    }
}
