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
    Ok(Plan { name, incisions: spec.incisions })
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
