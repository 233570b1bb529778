//! Stresses recovered from a solution.

use rayon::prelude::*;

use super::element;
use super::error::FemError;
use super::finite_strain::Modes;
use super::inflate::materials;
use super::lamellar;
use super::material::{self, Voigt};
use super::problem::Problem;
use super::store::ElementMatrices;
use crate::mesh::Mesh;

/// Maximum principal stress (MPa) at each element's centroid (`modes`: a finite-strain solution's, see
/// `Solution::modes`; solved here where it has none). With `integrated` (made for this mesh and
/// material) holding stress maps, each element's stress is its map times its displacements, not a
/// recovery from its kinematics.
pub fn max_principal_stress(
    mesh: &Mesh,
    problem: &Problem,
    u: &[[f64; 3]],
    modes: &[Modes],
    integrated: Option<&ElementMatrices>,
) -> Result<Vec<f64>, FemError> {
    if !problem.is_linear() {
        return max_principal_cauchy(mesh, problem, u, modes);
    }
    let materials = materials(problem)?;
    let maps = integrated.and_then(|m| m.stress_maps(mesh.element_count(), &materials));
    let stresses: Option<Vec<f64>> = (0..mesh.element_count())
        .into_par_iter()
        .map(|el| {
            let nodes = mesh.element(el);
            let mut ue = [[0.0; 3]; element::MAX_NODES];
            for (x, &v) in ue.iter_mut().zip(nodes) {
                *x = u[v];
            }
            let s = match maps {
                Some(maps) => {
                    let map = &maps[el * element::LINEAR_STRESS_OPERATOR..(el + 1) * element::LINEAR_STRESS_OPERATOR];
                    let (flat, cols) = (ue[..6].iter().flatten(), element::LINEAR_STRESS_OPERATOR / 6);
                    Some(Voigt::from_fn(|r, _| {
                        map[r * cols..(r + 1) * cols].iter().zip(flat.clone()).map(|(a, b)| a * b).sum()
                    }))
                }
                None => {
                    let (coords, n) = mesh.element_coords(el);
                    let law = materials.law(mesh.element_region[el]);
                    match law.lamellar() {
                        // The lamellar law in the element's frame, with the kinematics its stiffness has.
                        Some(l) => {
                            let d = l.rotated(lamellar::through_thickness(mesh, el));
                            lamellar_stress(mesh.order, &coords[..n], &ue[..n], &d)
                        }
                        None => {
                            element::stress_at(mesh.order, [1.0 / 3.0, 1.0 / 3.0, 0.0], &coords[..n], &ue[..n], law)
                        }
                    }
                }
            };
            Some(material::principal_values(&s?)[0])
        })
        .collect();
    stresses.ok_or_else(|| FemError::Invalid(format!("{materials:?}: no stress recovery for these laws")))
}

/// The centroid stress of an element of the lamellar law whose matrix in the global frame is `d`: for a
/// 6-node wedge through its stress operator (modes recovered, B-bar), else D times the strain there.
fn lamellar_stress(
    order: crate::mesh::ElementOrder,
    coords: &[[f64; 3]],
    u: &[[f64; 3]],
    d: &material::Tangent,
) -> Option<Voigt> {
    let n = coords.len();
    if order == crate::mesh::ElementOrder::Linear && n == 6 {
        let (mut k, mut op) = (vec![0.0; 9 * n * n], vec![0.0; element::LINEAR_STRESS_OPERATOR]);
        element::anisotropic_into(order, coords, d, &mut k, Some(&mut op));
        let flat: Vec<f64> = u.iter().flatten().copied().collect();
        return Some(Voigt::from_fn(|r, _| op[r * 18..(r + 1) * 18].iter().zip(&flat).map(|(a, b)| a * b).sum()));
    }
    element::stress_at(order, [1.0 / 3.0, 1.0 / 3.0, 0.0], coords, u, &lamellar::Oriented(*d))
}

/// The finite-strain models' maximum principal Cauchy stress (MPa) at each element's centroid.
fn max_principal_cauchy(mesh: &Mesh, problem: &Problem, u: &[[f64; 3]], modes: &[Modes]) -> Result<Vec<f64>, FemError> {
    let laws = super::inflate::laws(problem)?;
    let fibres = super::newton::element_fibres(mesh, &laws, problem.limbus_radius_mm());
    let default = super::hyperelastic::Fibres::default();
    (0..mesh.element_count())
        .into_par_iter()
        .map(|el| {
            let nodes = mesh.element(el);
            let mut ue = [[0.0; 3]; element::MAX_NODES];
            for (x, &v) in ue.iter_mut().zip(nodes) {
                *x = u[v];
            }
            let (coords, n) = mesh.element_coords(el);
            let law = laws[mesh.element_region[el].index()].as_ref();
            let fibres = fibres.get(el).unwrap_or(&default);
            let inverted = || FemError::Invalid(format!("element {el} is inverted in the solution"));
            let modes = match modes.get(el) {
                Some(m) => *m,
                None => super::finite_strain::solved_modes(mesh.order, &coords[..n], &ue[..n], law, fibres)
                    .map_err(|_| inverted())?,
            };
            let sigma = super::finite_strain::cauchy_at(
                mesh.order,
                [1.0 / 3.0, 1.0 / 3.0, 0.0],
                &coords[..n],
                &ue[..n],
                law,
                fibres,
                &modes,
            )
            .ok_or_else(inverted)?;
            let v =
                Voigt::new(sigma[(0, 0)], sigma[(1, 1)], sigma[(2, 2)], sigma[(0, 1)], sigma[(1, 2)], sigma[(2, 0)]);
            Ok(material::principal_values(&v)[0])
        })
        .collect()
}
