//! Minimal reader for the numeric CSV files topographers export: comment/directive lines, one header, rows
//! of numbers. Written here (not with a CSV crate) because every error must name the line and the column.

use crate::error::InputError;

/// Farthest a topography sample may lie from the apex (mm): a cornea is about 6 mm in radius and
/// topographers cover up to 12 mm across, so a sample beyond is a unit error (micrometres, or a stray
/// value), and reconstructing out to it would lay a grid of millions of steps.
pub const MAX_SAMPLE_RADIUS_MM: f64 = 12.0;

/// A parsed numeric table: `# key: value` directives and rows with their 1-based line numbers.
#[derive(Debug, Clone)]
pub struct NumericTable {
    pub directives: Vec<(String, String, usize)>,
    pub rows: Vec<(usize, Vec<f64>)>,
}

impl NumericTable {
    pub fn directive(&self, key: &str) -> Option<(&str, usize)> {
        self.directives.iter().find(|(k, _, _)| k == key).map(|(_, v, l)| (v.as_str(), *l))
    }
}

/// Parse `text` expecting exactly the columns `expected` (case-insensitive) in that order.
pub fn parse_numeric_table(file: &str, text: &str, expected: &[&str]) -> Result<NumericTable, InputError> {
    let mut directives = Vec::new();
    let mut columns: Option<(Vec<String>, usize)> = None;
    let mut rows = Vec::new();
    for (idx, raw) in text.lines().enumerate() {
        let line_no = idx + 1;
        let line = raw.trim();
        if line.is_empty() {
            continue;
        }
        if let Some(comment) = line.strip_prefix('#') {
            if let Some((k, v)) = comment.split_once(':') {
                directives.push((k.trim().to_ascii_lowercase(), v.trim().to_string(), line_no));
            }
            continue;
        }
        let cells: Vec<&str> = line.split(',').map(str::trim).collect();
        match &columns {
            None => {
                let names: Vec<String> = cells.iter().map(|c| c.to_ascii_lowercase()).collect();
                if names.len() != expected.len() || names.iter().zip(expected).any(|(a, b)| a != b) {
                    return Err(InputError::new(
                        file,
                        format!("expected the header `{}`, found `{line}`", expected.join(",")),
                    )
                    .at_line(line_no));
                }
                columns = Some((names, line_no));
            }
            Some((names, _)) => {
                if cells.len() != names.len() {
                    return Err(InputError::new(
                        file,
                        format!(
                            "expected {} values, found {} (truncated or malformed row `{line}`)",
                            names.len(),
                            cells.len()
                        ),
                    )
                    .at_line(line_no));
                }
                let mut values = Vec::with_capacity(cells.len());
                for (cell, name) in cells.iter().zip(names) {
                    let v: f64 = cell.parse().map_err(|_| {
                        InputError::new(file, format!("`{cell}` is not a number")).at_line(line_no).field(name.clone())
                    })?;
                    if !v.is_finite() {
                        return Err(InputError::new(file, format!("`{cell}` is not a finite number"))
                            .at_line(line_no)
                            .field(name.clone()));
                    }
                    values.push(v);
                }
                rows.push((line_no, values));
            }
        }
    }
    let Some((_, header_line)) = columns else {
        return Err(InputError::new(
            file,
            format!("no header line `{}` (empty or truncated file)", expected.join(",")),
        ));
    };
    if rows.is_empty() {
        return Err(InputError::new(file, "no data rows after the header (truncated file?)").at_line(header_line));
    }
    Ok(NumericTable { directives, rows })
}
