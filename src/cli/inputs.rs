//! What several subcommands read the same way: a patient or a plan by file or by name, a picture size.

use std::path::Path;

use anyhow::{Context, Result};
use clap::ValueEnum;

use keratoplan_core::cornea::{Eye, SchematicEye, load_patient};
use keratoplan_core::plan::{Cut, Plan, Preset, cuts_for, parse_plan, validate_plan_file};

use super::values::PresetArg;

/// The help of every `--patient`.
pub const PATIENT_HELP: &str =
    "Patient file (JSON), or a schematic eye by name: default, steep, flat, with-the-rule, thin";
/// The help of every `--plan`.
pub const PLAN_HELP: &str = "Plan file (JSON), or a preset by name (rk4, arcs60, ...; `default` is rk4)";

/// A patient by file name; where no such file exists, a schematic eye by name (`default`, `steep`, ...).
pub fn load_eye(patient: &str) -> Result<Eye> {
    let exists = Path::new(patient).exists();
    if !exists && let Some(e) = SchematicEye::ALL.into_iter().find(|e| e.name() == patient) {
        return Ok(e.eye());
    }
    load_patient(Path::new(patient)).with_context(|| {
        // A file that is there but broken needs no word about names.
        let names: Vec<&str> = SchematicEye::ALL.iter().map(|e| e.name()).collect();
        let hint =
            if exists { String::new() } else { format!(" (a patient file, or a schematic eye: {})", names.join(", ")) };
        format!("loading patient {patient}{hint}")
    })
}

/// A plan by file name, validated against the eye with located errors; where no such file exists, a preset
/// by name (`rk4`, `arcs60`, ...; `default` is `rk4`).
pub fn load_plan_for(arg: &str, eye: &Eye) -> Result<(Plan, Vec<Cut>)> {
    let preset =
        if arg == "default" { Some(Preset::Rk4) } else { PresetArg::from_str(arg, true).ok().map(Preset::from) };
    if let Some(preset) = preset.filter(|_| !Path::new(arg).exists()) {
        let plan = preset.plan();
        let cuts = cuts_for(&plan, eye).with_context(|| format!("the preset plan {arg}"))?;
        return Ok((plan, cuts));
    }
    let text = std::fs::read_to_string(arg).with_context(|| {
        let presets: Vec<String> = PresetArg::value_variants()
            .iter()
            .filter_map(|p| p.to_possible_value())
            .map(|v| v.get_name().to_string())
            .collect();
        format!("reading plan {arg} (a plan file, or a preset: {})", presets.join(", "))
    })?;
    let plan = parse_plan(arg, &text)?;
    let cuts = validate_plan_file(&plan, eye, arg, &text)?;
    Ok((plan, cuts))
}

/// A picture size given as WIDTHxHEIGHT.
pub fn parse_size(s: &str) -> Result<(u32, u32)> {
    let (w, h) = s.split_once('x').with_context(|| format!("--size {s}: expected WIDTHxHEIGHT, e.g. 900x700"))?;
    Ok((w.trim().parse().context("--size width")?, h.trim().parse().context("--size height")?))
}
