//! The outputs a study aims at or plots, by their file spellings: the column names of a sweep's table and
//! the keys of `simulate --json`. A misspelled name is refused when the command is read, before any solve,
//! with the list of valid names.

use super::Outcome;

/// One number of an `Outcome` that `fit --target`, `sweep --plot` and the planner's Sweep and Solve-for
/// windows can name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Output {
    CentralChange,
    InducedCylinder,
    InducedAxis,
    KeratometricChangeHorizontal,
    KeratometricChangeVertical,
    CouplingRatio,
    ApexRise,
    InducedTilt,
    MaxDisplacement,
    MaxPrincipalStress,
    SimKAfterFlat,
    SimKAfterSteep,
    SimKAfterCylinder,
    SimKAfterMean,
}

/// `Output::parse` found no output of that name.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown output `{name}`; valid: {}", Output::valid_names())]
pub struct UnknownOutput {
    pub name: String,
}

impl Output {
    pub const ALL: [Output; 14] = [
        Output::CentralChange,
        Output::InducedCylinder,
        Output::InducedAxis,
        Output::KeratometricChangeHorizontal,
        Output::KeratometricChangeVertical,
        Output::CouplingRatio,
        Output::ApexRise,
        Output::InducedTilt,
        Output::MaxDisplacement,
        Output::MaxPrincipalStress,
        Output::SimKAfterFlat,
        Output::SimKAfterSteep,
        Output::SimKAfterCylinder,
        Output::SimKAfterMean,
    ];

    /// The name in files and on the command line: the sweep table's column.
    pub fn name(self) -> &'static str {
        match self {
            Output::CentralChange => "central_change_d",
            Output::InducedCylinder => "induced_cylinder_d",
            Output::InducedAxis => "induced_axis_deg",
            Output::KeratometricChangeHorizontal => "keratometric_change_d.horizontal",
            Output::KeratometricChangeVertical => "keratometric_change_d.vertical",
            Output::CouplingRatio => "coupling_ratio",
            Output::ApexRise => "apex_displacement_mm.2",
            Output::InducedTilt => "induced_tilt_deg",
            Output::MaxDisplacement => "max_displacement_mm",
            Output::MaxPrincipalStress => "max_principal_stress_mpa",
            Output::SimKAfterFlat => "sim_k_after.k1_d",
            Output::SimKAfterSteep => "sim_k_after.k2_d",
            Output::SimKAfterCylinder => "sim_k_after.cylinder_d",
            Output::SimKAfterMean => "sim_k_after.mean_k_d",
        }
    }

    /// What it is, with its unit, for plot axes and windows.
    pub fn label(self) -> &'static str {
        match self {
            Output::CentralChange => "central refractive change (D)",
            Output::InducedCylinder => "induced cylinder (D)",
            Output::InducedAxis => "induced cylinder axis (deg)",
            Output::KeratometricChangeHorizontal => "keratometric change, horizontal (D)",
            Output::KeratometricChangeVertical => "keratometric change, vertical (D)",
            Output::CouplingRatio => "coupling ratio",
            Output::ApexRise => "apex displacement along the axis (mm)",
            Output::InducedTilt => "induced tilt (deg)",
            Output::MaxDisplacement => "largest displacement (mm)",
            Output::MaxPrincipalStress => "largest principal stress (MPa)",
            Output::SimKAfterFlat => "Sim-K after, flat (D)",
            Output::SimKAfterSteep => "Sim-K after, steep (D)",
            Output::SimKAfterCylinder => "Sim-K after, cylinder (D)",
            Output::SimKAfterMean => "Sim-K after, mean (D)",
        }
    }

    pub fn parse(name: &str) -> Result<Output, UnknownOutput> {
        let name = name.trim();
        Output::ALL.into_iter().find(|o| o.name() == name).ok_or_else(|| UnknownOutput { name: name.to_string() })
    }

    pub fn valid_names() -> String {
        Output::ALL.map(Output::name).join(", ")
    }

    /// Its value in `outcome`; None where the outcome has none (a coupling ratio without an astigmatic cut).
    pub fn value(self, outcome: &Outcome) -> Option<f64> {
        Some(match self {
            Output::CentralChange => outcome.central_change_d,
            Output::InducedCylinder => outcome.induced_cylinder_d,
            Output::InducedAxis => outcome.induced_axis_deg,
            Output::KeratometricChangeHorizontal => outcome.keratometric_change_d.horizontal,
            Output::KeratometricChangeVertical => outcome.keratometric_change_d.vertical,
            Output::CouplingRatio => outcome.coupling_ratio?,
            Output::ApexRise => outcome.apex_displacement_mm[2],
            Output::InducedTilt => outcome.induced_tilt_deg,
            Output::MaxDisplacement => outcome.max_displacement_mm,
            Output::MaxPrincipalStress => outcome.max_principal_stress_mpa,
            Output::SimKAfterFlat => outcome.sim_k_after.k1_d,
            Output::SimKAfterSteep => outcome.sim_k_after.k2_d,
            Output::SimKAfterCylinder => outcome.sim_k_after.cylinder_d,
            Output::SimKAfterMean => outcome.sim_k_after.mean_k_d,
        })
    }
}

impl std::fmt::Display for Output {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Output {
    type Err = UnknownOutput;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Output::parse(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_a_typo_lists_the_valid_names() {
        for o in Output::ALL {
            assert_eq!(Output::parse(o.name()), Ok(o));
        }
        let err = Output::parse("induced_cylindre_d").expect_err("a typo");
        let msg = err.to_string();
        assert!(msg.contains("unknown output `induced_cylindre_d`") && msg.contains("induced_cylinder_d"), "{msg}");
    }

    /// Each output's name is a column of the sweep's table with the value `Output::value` reads, so a plot
    /// of a checked name finds its column (paired arcs: every output, the coupling ratio too, has a value).
    #[test]
    fn every_output_is_the_sweep_column_of_its_name() {
        use crate::mesh::Resolution;
        use crate::study::{SimulationOptions, simulate, sweep::outcome_numbers};
        let outcome = simulate(
            &crate::cornea::Eye::seed_linear(),
            &crate::plan::Preset::Arcs60.plan(),
            &SimulationOptions::new(Resolution::Preview),
            None,
        )
        .expect("simulates");
        let columns = outcome_numbers(&outcome);
        for o in Output::ALL {
            let column = columns.iter().find(|(k, _)| k == o.name()).and_then(|(_, v)| v.as_f64());
            assert_eq!(column, o.value(&outcome), "{o}");
            assert!(column.is_some(), "{o} has no value");
        }
    }
}
