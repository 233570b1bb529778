//! Assembly: element matrices scattered into the stiffness values of one or more models of one mesh.

use std::sync::atomic::AtomicBool;

use rayon::prelude::*;

use super::dofs::DofMap;
use super::error::{FemError, check_cancel};
use super::material::Materials;
use super::pattern::Pattern;
use super::store::ElementMatrices;
use super::store::small_strain_into;
use crate::mesh::Mesh;

/// Numeric values of the stiffness matrix on `pattern`, elements assembled in parallel.
pub fn assemble(mesh: &Mesh, dofs: &DofMap, pattern: &Pattern, materials: &Materials) -> Result<Vec<f64>, FemError> {
    let mut values = assemble_many(mesh, &[(dofs, pattern)], materials, None, None)?;
    values.pop().ok_or_else(|| FemError::Invalid("assembly lost the model".into()))
}

/// Elements integrated per batch: enough to keep both cores busy, small enough to stay in cache.
const BATCH: usize = 128;

/// The stiffness values of several models of one mesh (the intact and the incised cornea: same elements,
/// different unknowns). Each element matrix is integrated once, in parallel batches, and then scattered into
/// every system, each system by one thread, so no thread needs a private copy of a whole matrix; with
/// `integrated` (made for this mesh and `materials`) the element matrices are read from there instead.
/// `cancel` is checked between batches (the preview's assembly takes ~20 ms, too long to ignore a cancel).
pub fn assemble_many(
    mesh: &Mesh,
    systems: &[(&DofMap, &Pattern)],
    materials: &Materials,
    integrated: Option<&ElementMatrices>,
    cancel: Option<&AtomicBool>,
) -> Result<Vec<Vec<f64>>, FemError> {
    let laws = materials.small_strain()?;
    let ne = mesh.element_count();
    let npe = mesh.order.nodes_per_element();
    let ndof = 3 * npe;
    if let Some(m) = integrated
        && (m.values.len() != ne * ndof * ndof || m.d != materials.tangents() || m.regions != mesh.element_region)
    {
        return Err(FemError::Invalid("element matrices integrated for another mesh or material".into()));
    }
    let mut values: Vec<Vec<f64>> = systems.iter().map(|(_, p)| written_zeros(p.nnz())).collect();
    let mut buffer = if integrated.is_some() { Vec::new() } else { vec![0.0; BATCH * ndof * ndof] };
    for first in (0..ne).step_by(BATCH) {
        check_cancel(cancel)?;
        let last = (first + BATCH).min(ne);
        let batch: &[f64] = match integrated {
            Some(m) => &m.values[first * ndof * ndof..last * ndof * ndof],
            None => {
                buffer[..(last - first) * ndof * ndof].par_chunks_mut(ndof * ndof).enumerate().for_each(|(i, ke)| {
                    small_strain_into(mesh, first + i, &laws, ke, None);
                });
                &buffer
            }
        };
        values.par_iter_mut().zip(systems.par_iter()).for_each(|(values, &(dofs, pattern))| {
            for e in first..last {
                let ke = &batch[(e - first) * ndof * ndof..(e - first + 1) * ndof * ndof];
                scatter(mesh.element(e), ke, dofs, pattern, values);
            }
        });
    }
    Ok(values)
}

/// A vector of zeros that are really written. `vec![0.0; n]` maps the kernel's shared zero page, so the
/// first `+=` on each page is a copy-on-write fault that flushes the TLB of every core running this
/// process; on two cores that cost a fifth of the preview's assembly.
pub(crate) fn written_zeros(n: usize) -> Vec<f64> {
    let mut v = Vec::with_capacity(n);
    v.resize(n, 0.0);
    v
}

/// Add one element matrix (dense, row-major, 3 unknowns per node) into the lower triangle `values`.
pub(crate) fn scatter(el: &[usize], ke: &[f64], dofs: &DofMap, pattern: &Pattern, values: &mut [f64]) {
    let npe = el.len();
    let ndof = 3 * npe;
    for a in 0..npe {
        let Some(ga) = dofs.node_group[el[a]] else { continue };
        let la = dofs.node_lever[el[a]];
        for b in 0..npe {
            let Some(gb) = dofs.node_group[el[b]] else { continue };
            if ga < gb {
                continue;
            }
            let lb = dofs.node_lever[el[b]];
            let block = |i: usize, j: usize| ke[(3 * a + i) * ndof + 3 * b + j];
            // One search per block; then (row unknown i of ga, column unknown j of gb) sits at `at(i, j)`.
            let base = if ga == gb {
                None
            } else {
                match pattern.block_base(ga, gb) {
                    Some(base) => Some(base),
                    None => continue,
                }
            };
            let (col0, size) = (dofs.group_offset[gb], dofs.group_size[gb]);
            let at = |i: usize, j: usize| {
                let start = pattern.col_ptr[col0 + j];
                match base {
                    None => start + i - j,
                    Some(base) => start + (size - j) + base + i,
                }
            };
            match (la, lb) {
                (None, None) => {
                    for j in 0..3 {
                        let imin = if base.is_none() { j } else { 0 };
                        for i in imin..3 {
                            values[at(i, j)] += block(i, j);
                        }
                    }
                }
                (None, Some(lb)) => {
                    for i in 0..3 {
                        values[at(i, 0)] += (0..3).map(|j| block(i, j) * lb[j]).sum::<f64>();
                    }
                }
                (Some(la), None) => {
                    for j in 0..3 {
                        values[at(0, j)] += (0..3).map(|i| la[i] * block(i, j)).sum::<f64>();
                    }
                }
                (Some(la), Some(lb)) => {
                    let v: f64 = (0..3).map(|i| (0..3).map(|j| la[i] * block(i, j) * lb[j]).sum::<f64>()).sum();
                    values[at(0, 0)] += v;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fem::State;
    use crate::mesh::wedge::ElementOrder;
    use crate::model::fixture;

    /// A set cancel flag stops the analysis and the assembly with `Cancelled`; a clear one changes nothing.
    /// Element matrices integrated once give both models exactly what their own integration gives, and
    /// matrices made for another material are refused.
    #[test]
    fn shared_element_matrices_assemble_the_same_values() {
        let (mesh, problem) = fixture::rk4_preview(ElementOrder::Linear);
        let d = crate::fem::material::Materials::uniform(crate::fem::material::LinearElastic::new(3.0, 0.45));
        let integrated = ElementMatrices::new(&mesh, &d).expect("isotropic");
        let held = integrated.values.len() + integrated.stress.len() + integrated.keys.len();
        assert_eq!(held * 8, ElementMatrices::bytes(&mesh));
        for state in [State::Intact, State::Incised] {
            let mut dofs = DofMap::new(&mesh, &problem.support, state);
            let (system, _) =
                crate::fem::analyse(&mesh, &mut dofs, crate::fem::FillOrdering::Amd, None).expect("analysis");
            let pair = [(&dofs, &system.pattern)];
            let shared = assemble_many(&mesh, &pair, &d, Some(&integrated), None).expect("assembled");
            assert_eq!(shared, vec![assemble(&mesh, &dofs, &system.pattern, &d).expect("assembled")], "{state:?}");
            let other = crate::fem::material::Materials::uniform(crate::fem::material::LinearElastic::new(2.0, 0.45));
            let err = assemble_many(&mesh, &pair, &other, Some(&integrated), None).expect_err("other material");
            assert!(matches!(err, FemError::Invalid(_)), "{err:?}");
        }
        // Their stress maps give the stresses that recovering each element from its kinematics gives.
        let solution =
            crate::fem::inflate(&mesh, &problem, State::Incised, crate::fem::FillOrdering::Amd).expect("solved");
        let u = &solution.displacements;
        let direct = crate::fem::max_principal_stress(&mesh, &problem, u, &[], None).expect("stress");
        let mapped = crate::fem::max_principal_stress(&mesh, &problem, u, &[], Some(&integrated)).expect("stress");
        let scale = direct.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!(scale > 0.0 && direct.len() == mesh.element_count());
        for (e, (a, b)) in direct.iter().zip(&mapped).enumerate() {
            assert!((a - b).abs() <= 1e-12 * scale, "element {e}: {b} from the map, {a} recovered");
        }
        assert!(
            integrated
                .stress_maps(
                    mesh.element_count(),
                    &crate::fem::material::Materials::uniform(crate::fem::material::LinearElastic::new(2.0, 0.45))
                )
                .is_none()
        );
        assert!(integrated.stress_maps(mesh.element_count() + 1, &d).is_none());
    }

    #[test]
    fn analysis_and_assembly_stop_when_cancelled() {
        use std::sync::atomic::Ordering as AtomicOrdering;
        let (mesh, problem) = fixture::rk4_preview(ElementOrder::Linear);
        let d = crate::fem::material::Materials::uniform(crate::fem::material::LinearElastic::new(3.0, 0.45));
        let cancel = AtomicBool::new(true);
        let mut dofs = DofMap::new(&mesh, &problem.support, State::Incised);
        let err = crate::fem::analyse(&mesh, &mut dofs, crate::fem::FillOrdering::Amd, Some(&cancel)).err();
        assert_eq!(err, Some(FemError::Cancelled));
        let mut dofs = DofMap::new(&mesh, &problem.support, State::Incised);
        let (system, _) = crate::fem::analyse(&mesh, &mut dofs, crate::fem::FillOrdering::Amd, None).expect("analysis");
        let err = assemble_many(&mesh, &[(&dofs, &system.pattern)], &d, None, Some(&cancel)).err();
        assert_eq!(err, Some(FemError::Cancelled));
        cancel.store(false, AtomicOrdering::Relaxed);
        let values = assemble_many(&mesh, &[(&dofs, &system.pattern)], &d, None, Some(&cancel)).expect("assembled");
        assert_eq!(values, vec![assemble(&mesh, &dofs, &system.pattern, &d).expect("assembled")]);
        assert!(values[0].iter().any(|&v| v != 0.0));
    }
}
