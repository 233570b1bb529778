//! The deformed model with its fields as VTK, for ParaView.

use std::path::Path;

use super::Outcome;
use crate::error::Error;
use crate::fem::State;
use crate::mesh::vtk::{Field, write_vtu as write_mesh_vtu};

/// Write the mesh of an outcome with displacement (mm), displacement magnitude, the refractive change on the
/// anterior nodes (D; 0 elsewhere) and, for the incised state, the max principal stress per element.
pub fn write_vtu(outcome: &Outcome, state: State, path: &Path) -> Result<(), Error> {
    let f = &outcome.fields;
    let u = match state {
        State::Intact => &f.intact.displacements,
        State::Incised => &f.incised.displacements,
    };
    let magnitude: Vec<f64> = u.iter().map(|d| (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()).collect();
    let mut change = vec![0.0; f.mesh.nodes.len()];
    for &v in &f.anterior_nodes {
        let p = f.mesh.node_info[v].planar;
        change[v] = outcome.refractive_change_map.value_at(p[0], p[1]).unwrap_or(0.0);
    }
    let mut fields = vec![
        Field::PointVector("displacement_mm", u),
        Field::PointScalar("displacement_magnitude_mm", &magnitude),
        Field::PointScalar("refractive_change_d", &change),
    ];
    if state == State::Incised {
        fields.push(Field::CellScalar("max_principal_stress_mpa", &f.incised_stress));
    }
    write_mesh_vtu(&f.mesh, &fields, path)
}
