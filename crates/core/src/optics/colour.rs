//! Colour scales for maps, as data: bin edges, colours and the legend's ticks. The CPU map export and the
//! GPU renderer both read these, so a PNG and the window always agree.

use serde::Serialize;

/// Step of the absolute (standard) diopter scale.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum DiopterStep {
    Half,
    One,
    OneAndHalf,
}

impl DiopterStep {
    pub fn diopters(self) -> f64 {
        match self {
            DiopterStep::Half => 0.5,
            DiopterStep::One => 1.0,
            DiopterStep::OneAndHalf => 1.5,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Tick {
    pub value: f64,
    pub label: String,
}

/// Bins [edges[i], edges[i+1]) each with a colour; values beyond the ends take the end colours.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ColourScale {
    pub name: String,
    pub unit: String,
    pub edges: Vec<f64>,
    pub colours: Vec<[u8; 3]>,
    pub ticks: Vec<Tick>,
}

/// Piecewise-linear interpolation through anchor colours, t in [0, 1].
fn ramp(anchors: &[[u8; 3]], t: f64) -> [u8; 3] {
    let t = t.clamp(0.0, 1.0) * (anchors.len() - 1) as f64;
    let i = (t.floor() as usize).min(anchors.len() - 2);
    let f = t - i as f64;
    let mut out = [0u8; 3];
    for (k, o) in out.iter_mut().enumerate() {
        *o = (anchors[i][k] as f64 * (1.0 - f) + anchors[i + 1][k] as f64 * f).round() as u8;
    }
    out
}

/// Cool (flat) to warm (steep), as clinical topography maps are read.
const ABSOLUTE_ANCHORS: [[u8; 3]; 9] = [
    [20, 20, 120],
    [0, 60, 200],
    [0, 150, 230],
    [0, 190, 150],
    [60, 200, 60],
    [230, 230, 40],
    [250, 150, 20],
    [220, 40, 30],
    [130, 0, 60],
];

/// Light to dark, for magnitudes (zero and up): the diverging scale's warm half from its neutral centre.
const SEQUENTIAL_ANCHORS: [[u8; 3]; 4] = [[235, 235, 235], [250, 205, 180], [225, 90, 60], [150, 20, 30]];

const DIVERGING_NEGATIVE: [[u8; 3]; 3] = [[30, 40, 150], [70, 130, 220], [180, 210, 245]];
const DIVERGING_CENTRE: [u8; 3] = [235, 235, 235];
const DIVERGING_POSITIVE: [[u8; 3]; 3] = [[250, 205, 180], [225, 90, 60], [150, 20, 30]];

fn format_value(v: f64, step: f64) -> String {
    let decimals = if (step * 10.0 - (step * 10.0).round()).abs() > 1e-9 {
        2
    } else if (step - step.round()).abs() > 1e-9 {
        1
    } else {
        0
    };
    let v = if v.abs() < 1e-12 { 0.0 } else { v };
    format!("{v:.decimals$}")
}

/// A tick at every `every`-th bin edge, labelled to the precision of `step`.
fn edge_ticks(edges: &[f64], every: usize, step: f64) -> Vec<Tick> {
    edges.iter().step_by(every).map(|&e| Tick { value: e, label: format_value(e, step) }).collect()
}

impl ColourScale {
    /// Absolute keratometric power scale with fixed bins of `step` centred on 43.5 D (24 bins), the same
    /// for every map so maps of different eyes compare by colour.
    pub fn absolute_diopter(step: DiopterStep) -> Self {
        let s = step.diopters();
        let n = 24;
        let edges: Vec<f64> = (0..=n).map(|k| 43.5 + s * (k as f64 - n as f64 / 2.0)).collect();
        let colours = (0..n).map(|k| ramp(&ABSOLUTE_ANCHORS, k as f64 / (n - 1) as f64)).collect();
        let ticks = edge_ticks(&edges, if s < 1.0 { 2 } else { 1 }, s);
        Self { name: format!("absolute {s} D"), unit: "D".into(), edges, colours, ticks }
    }

    /// Diverging scale centred on zero for difference maps: a neutral bin around zero and a "nice" step so
    /// that `max_abs` falls within at most 8 bins each side. Ticks at bin centres (multiples of the step).
    pub fn diverging(max_abs: f64, unit: &str) -> Self {
        let nice =
            [0.01, 0.02, 0.05, 0.1, 0.2, 0.25, 0.5, 1.0, 2.0, 2.5, 5.0, 10.0, 20.0, 25.0, 50.0, 100.0, 200.0, 500.0];
        let target = if max_abs.is_finite() && max_abs > 0.0 { max_abs } else { 1.0 };
        let step = nice.iter().copied().find(|s| target / s <= 8.0).unwrap_or(target / 8.0);
        let k = ((target / step - 0.5).ceil() as i64).max(1);
        let edges: Vec<f64> = (-k..=k + 1).map(|i| (i as f64 - 0.5) * step).collect();
        let colours = (-k..=k)
            .map(|i| match i.cmp(&0) {
                std::cmp::Ordering::Less => ramp(&DIVERGING_NEGATIVE, (i + k) as f64 / (k - 1).max(1) as f64),
                std::cmp::Ordering::Equal => DIVERGING_CENTRE,
                std::cmp::Ordering::Greater => ramp(&DIVERGING_POSITIVE, (i - 1) as f64 / (k - 1).max(1) as f64),
            })
            .collect();
        let tick_every = if k > 6 { 2 } else { 1 };
        let ticks = (-k..=k)
            .filter(|i| i % tick_every == 0)
            .map(|i| {
                let v = i as f64 * step;
                let label = match i.cmp(&0) {
                    std::cmp::Ordering::Greater => format!("+{}", format_value(v, step)),
                    std::cmp::Ordering::Equal => "0".to_string(),
                    std::cmp::Ordering::Less => format_value(v, step),
                };
                Tick { value: v, label }
            })
            .collect();
        Self { name: format!("difference {step} {unit}"), unit: unit.into(), edges, colours, ticks }
    }

    /// Sequential scale from zero for magnitudes: a "nice" step so that `max` falls within at most 10 bins,
    /// the lightest bin at zero and the darkest at the maximum. Ticks at the bin edges.
    pub fn sequential(max: f64, unit: &str) -> Self {
        let nice =
            [0.01, 0.02, 0.05, 0.1, 0.2, 0.25, 0.5, 1.0, 2.0, 2.5, 5.0, 10.0, 20.0, 25.0, 50.0, 100.0, 200.0, 500.0];
        let target = if max.is_finite() && max > 0.0 { max } else { 1.0 };
        let step = nice.iter().copied().find(|s| target / s <= 10.0).unwrap_or(target / 10.0);
        let n = ((target / step).ceil() as usize).max(1);
        let edges: Vec<f64> = (0..=n).map(|i| i as f64 * step).collect();
        let colours = (0..n).map(|i| ramp(&SEQUENTIAL_ANCHORS, i as f64 / (n - 1).max(1) as f64)).collect();
        let ticks = edge_ticks(&edges, if n > 6 { 2 } else { 1 }, step);
        Self { name: format!("magnitude {step} {unit}"), unit: unit.into(), edges, colours, ticks }
    }

    /// Bin index of a value (clamped to the end bins); None for NaN.
    pub fn bin_of(&self, v: f64) -> Option<usize> {
        if v.is_nan() {
            return None;
        }
        let n = self.colours.len();
        Some(self.edges.partition_point(|&e| e <= v).saturating_sub(1).min(n - 1))
    }

    pub fn colour_of(&self, v: f64) -> [u8; 3] {
        self.bin_of(v).map(|b| self.colours[b]).unwrap_or([128, 128, 128])
    }

    pub fn min(&self) -> f64 {
        self.edges[0]
    }
    pub fn max(&self) -> f64 {
        self.edges[self.edges.len() - 1]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn absolute_scale_bins_are_fixed_steps() {
        for step in [DiopterStep::Half, DiopterStep::One, DiopterStep::OneAndHalf] {
            let s = ColourScale::absolute_diopter(step);
            assert_eq!(s.colours.len(), 24);
            for w in s.edges.windows(2) {
                assert!((w[1] - w[0] - step.diopters()).abs() < 1e-12);
            }
            assert_eq!(s.bin_of(43.5 + 0.01), Some(12));
            assert_eq!(s.bin_of(43.5 - 0.01), Some(11));
            assert_eq!(s.bin_of(1000.0), Some(23));
            assert_eq!(s.bin_of(-5.0), Some(0));
        }
        let s = ColourScale::absolute_diopter(DiopterStep::OneAndHalf);
        assert_eq!(s.ticks.first().map(|t| t.label.as_str()), Some("25.5"));
    }

    #[test]
    fn sequential_scale_starts_at_zero_and_covers_the_maximum() {
        let s = ColourScale::sequential(50.66, "um");
        assert_eq!(s.min(), 0.0);
        assert!(s.max() >= 50.66 && s.max() < 50.66 + 10.0, "{:?}", s.edges);
        assert!(s.colours.len() <= 10);
        assert_eq!(s.colours[0], [235, 235, 235]);
        assert_eq!(*s.colours.last().unwrap(), [150, 20, 30]);
        assert_eq!(s.bin_of(0.0), Some(0));
        assert_eq!(s.bin_of(50.0), Some(s.colours.len() - 1));
        assert_eq!(s.ticks.first().map(|t| t.label.as_str()), Some("0"));
        // Each bin darker than the one before (sum of channels falls).
        let sum = |c: &[u8; 3]| c.iter().map(|&v| u32::from(v)).sum::<u32>();
        assert!(s.colours.windows(2).all(|w| sum(&w[1]) < sum(&w[0])), "{:?}", s.colours);
        // A tiny field still gets a scale.
        assert!(ColourScale::sequential(0.0, "um").max() > 0.0);
    }

    #[test]
    fn diverging_scale_is_symmetric_about_zero() {
        let s = ColourScale::diverging(3.2, "D");
        let n = s.colours.len();
        assert_eq!(n % 2, 1);
        let centre = n / 2;
        assert_eq!(s.bin_of(0.0), Some(centre));
        assert_eq!(s.colours[centre], DIVERGING_CENTRE);
        assert_eq!(s.bin_of(-0.3), Some(centre - 1));
        assert_eq!(s.bin_of(0.3), Some(centre + 1));
        assert!(s.max() >= 3.2 && s.min() <= -3.2);
        assert!((s.max() + s.min()).abs() < 1e-12);
        assert!(s.ticks.iter().any(|t| t.label == "0"));
        // Negative (flattening) values are blue, positive red.
        let neg = s.colour_of(-3.0);
        let pos = s.colour_of(3.0);
        assert!(neg[2] > neg[0] && pos[0] > pos[2]);
    }
}
