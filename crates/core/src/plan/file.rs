//! The plan file (JSON, `version` 1): reading with located errors, and writing.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::{Incision, Plan};
use crate::error::{Error, InputError};

#[derive(Debug, Serialize, Deserialize)]
struct PlanFile {
    version: u32,
    #[serde(default)]
    name: Option<String>,
    #[serde(default)]
    incisions: Vec<Incision>,
}

/// Parse plan JSON; `file` names it in errors. Geometry is checked against an eye by `cuts_for`.
pub fn parse_plan(file: &str, text: &str) -> Result<Plan, InputError> {
    let spec: PlanFile = serde_json::from_str(text).map_err(|e| {
        let line = (e.line() > 0).then_some(e.line());
        InputError::new(file, format!("invalid plan file: {e}")).with_line(line)
    })?;
    if spec.version != 1 {
        return Err(InputError::new(
            file,
            format!("version {} is not supported (this program reads version 1)", spec.version),
        )
        .with_line(crate::error::json_line_of(text, "version"))
        .field("version"));
    }
    let name = spec.name.unwrap_or_else(|| {
        Path::new(file).file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "plan".into())
    });
    let mut incisions = spec.incisions;
    close_loops(file, text, &mut incisions)?;
    Ok(Plan { name, incisions })
}

/// `"closed": true` on a polyline closes it: its start is repeated at its end, which is how a loop is held
/// (and written back). The text parsed already, so reading it again as a value cannot fail.
fn close_loops(file: &str, text: &str, incisions: &mut [Incision]) -> Result<(), InputError> {
    let value: serde_json::Value = serde_json::from_str(text).unwrap_or_default();
    let Some(list) = value.get("incisions").and_then(|v| v.as_array()) else { return Ok(()) };
    for (i, (raw, inc)) in list.iter().zip(incisions.iter_mut()).enumerate() {
        let Some(flag) = raw.get("closed") else { continue };
        let refuse = |message: String| {
            InputError::new(file, message)
                .with_line(crate::error::json_line_of(text, "closed"))
                .field(format!("incisions[{i}].closed"))
        };
        let Some(closed) = flag.as_bool() else {
            return Err(refuse(format!("incision {}: `closed` must be true or false, not {flag}", i + 1)));
        };
        match inc {
            Incision::Polyline { points_mm, .. } => {
                let (Some(&first), Some(&last)) = (points_mm.first(), points_mm.last()) else { continue };
                if closed && first != last {
                    points_mm.push(first);
                }
            }
            other if closed => {
                let kind = other.kind_name();
                return Err(refuse(format!("incision {} ({kind}): only a polyline can be closed into a loop", i + 1)));
            }
            _ => {}
        }
    }
    Ok(())
}

pub fn load_plan(path: &Path) -> Result<Plan, Error> {
    let text = std::fs::read_to_string(path).map_err(|source| Error::Read { path: path.to_path_buf(), source })?;
    Ok(parse_plan(&path.display().to_string(), &text)?)
}

/// The plan as pretty JSON in the file format.
pub fn plan_to_json(plan: &Plan) -> String {
    let file = PlanFile { version: 1, name: Some(plan.name.clone()), incisions: plan.incisions.clone() };
    // Serialising plain data with string keys cannot fail.
    serde_json::to_string_pretty(&file).unwrap_or_default() + "\n"
}
