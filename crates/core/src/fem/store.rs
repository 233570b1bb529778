//! The element-matrix store: every element's stiffness matrix of one mesh and material, integrated once and
//! shared by the models of that mesh, and taken over element by element by the next mesh of a drag.

use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};
use std::sync::atomic::{AtomicUsize, Ordering as AtomicOrdering};

use rayon::prelude::*;

use super::element::{LINEAR_STRESS_OPERATOR, anisotropic_into, linear_stiffness_and_stress_into, stiffness_into};
use super::error::FemError;
use super::lamellar::through_thickness;
use super::material::{Materials, SmallStrain, Tangent};
use crate::mesh::Mesh;
use crate::mesh::Region;
use crate::mesh::wedge::ElementOrder;

/// Every element's stiffness matrix of one mesh and material (dense, row-major), integrated once in
/// parallel, for models of that mesh that are assembled apart: the intact and incised preview models run
/// side by side from ordering to solution, and each integrated every element again (a fifth of the
/// preview's CPU time went to the linear wedge's kernel, twice over).
///
/// For linear wedges it also keeps each element's centroid stress as a map of its nodal displacements
/// (`element::linear_stiffness_and_stress_into`): recovering the stress of a solution by integrating every
/// element again took as long as a third of the preview's assembly.
pub struct ElementMatrices {
    pub(super) values: Vec<f64>,
    /// Linear wedges: 6 x 18 per element (empty for other orders).
    pub(super) stress: Vec<f64>,
    /// Each element's node coordinates, bit for bit (3 per node), so a later store can take over the
    /// matrices of elements that did not move (`new_reusing`).
    pub(super) keys: Vec<u64>,
    order: ElementOrder,
    /// The small-strain tangent of each region's law the matrices were integrated for.
    pub(super) d: [Tangent; 3],
    /// The region of each element they were integrated for.
    pub(super) regions: Vec<Region>,
    reused: usize,
    /// The matrices and stress maps of the store before this one (`recycle`), overwritten by the next
    /// store instead of fresh memory: on the preview mesh those are 28 MB, whose zeroing and first-touch
    /// page faults took 3-11 ms of each drag step, on one core.
    pub(super) spare: (Vec<f64>, Vec<f64>),
}

/// Element `e`'s small-strain stiffness into `ke` for its region's law (`laws`, by region), and for a
/// 6-node wedge its centroid stress operator into `stress` where given. False where a stress operator was
/// asked of an element that has none (not a 6-node wedge): then `ke` is written and `stress` is not.
pub(super) fn small_strain_into(
    mesh: &Mesh,
    e: usize,
    laws: &[SmallStrain; 3],
    ke: &mut [f64],
    stress: Option<&mut [f64]>,
) -> bool {
    let (coords, n) = mesh.element_coords(e);
    let coords = &coords[..n];
    match (&laws[mesh.element_region[e].index()], stress) {
        (&SmallStrain::Isotropic(lame), Some(se)) => {
            let written = linear_stiffness_and_stress_into(coords, lame, ke, se);
            if !written {
                stiffness_into(mesh.order, coords, lame, ke);
            }
            written
        }
        (&SmallStrain::Isotropic(lame), None) => {
            stiffness_into(mesh.order, coords, lame, ke);
            true
        }
        (SmallStrain::Lamellar(law), stress) => {
            let d = law.rotated(through_thickness(mesh, e));
            let asked = stress.is_some();
            let wedge = n == 6 && mesh.order == ElementOrder::Linear;
            anisotropic_into(mesh.order, coords, &d, ke, stress);
            !asked || wedge
        }
    }
}

/// Hashes element keys (coordinate bits) by multiply-and-rotate: they are not chosen by an adversary, and
/// SipHash over 144 bytes a key would cost a tenth of integrating the element.
#[derive(Default)]
struct KeyHasher(u64);

impl Hasher for KeyHasher {
    fn finish(&self) -> u64 {
        self.0
    }

    fn write(&mut self, bytes: &[u8]) {
        let mut chunks = bytes.chunks_exact(8);
        for c in &mut chunks {
            let mut word = [0u8; 8];
            word.copy_from_slice(c);
            self.write_u64(u64::from_le_bytes(word));
        }
        for &b in chunks.remainder() {
            self.write_u64(u64::from(b));
        }
    }

    fn write_u64(&mut self, v: u64) {
        self.0 = (self.0.rotate_left(5) ^ v).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }

    fn write_usize(&mut self, v: usize) {
        self.write_u64(v as u64);
    }
}

impl ElementMatrices {
    /// Bytes that `new` would hold for `mesh`.
    pub fn bytes(mesh: &Mesh) -> usize {
        let npe = mesh.order.nodes_per_element();
        let ndof = 3 * npe;
        let stress = if mesh.order == ElementOrder::Linear { LINEAR_STRESS_OPERATOR } else { 0 };
        mesh.element_count() * (ndof * ndof + stress + ndof) * std::mem::size_of::<f64>()
    }

    /// Every element's matrix for `law`; refused for a law the small-strain kernels do not take.
    pub fn new(mesh: &Mesh, materials: &Materials) -> Result<Self, FemError> {
        Self::new_reusing(mesh, materials, None)
    }

    /// Keep the buffers of `older` (a store this one replaces) for the next `new_reusing` to overwrite.
    pub fn recycle(&mut self, older: ElementMatrices) {
        self.spare = (older.values, older.stress);
    }

    /// As `new`, copying from `previous` (a store of an earlier mesh, such as the last preview of a drag)
    /// the matrices of every element whose nodes sit at exactly the same coordinates, in the same order,
    /// with the same material: the matrices are a function of those alone, so the copy is what integrating
    /// would give, bit for bit. Moving one cut leaves most of the preview mesh where it was (62-69 % of
    /// the elements when a radial cut's end moves by 0.05-0.55 mm).
    ///
    /// The buffers `previous` was given by `recycle` are taken over and overwritten: every element's matrix
    /// (and stress map) is written whole, copied or integrated.
    pub fn new_reusing(
        mesh: &Mesh,
        materials: &Materials,
        mut previous: Option<&mut ElementMatrices>,
    ) -> Result<Self, FemError> {
        let laws = materials.small_strain()?;
        let d = &materials.tangents();
        let (spare_values, spare_stress) =
            previous.as_deref_mut().map(|p| std::mem::take(&mut p.spare)).unwrap_or_default();
        let previous = previous.map(|p| &*p);
        let ne = mesh.element_count();
        let ndof = 3 * mesh.order.nodes_per_element();
        let linear = mesh.order == ElementOrder::Linear;
        let op = if linear { LINEAR_STRESS_OPERATOR } else { 0 };
        let mut keys = vec![0u64; ne * ndof];
        keys.par_chunks_mut(ndof).enumerate().for_each(|(e, key)| {
            let (coords, n) = mesh.element_coords(e);
            for (k, v) in key.iter_mut().zip(coords[..n].iter().flatten()) {
                *k = v.to_bits();
            }
        });
        // A store of another order or material, or one without the stress maps this one needs, gives
        // nothing.
        let previous =
            previous.filter(|p| p.order == mesh.order && p.d == *d && p.stress.len() * ndof == p.keys.len() * op);
        let index: HashMap<&[u64], usize, BuildHasherDefault<KeyHasher>> = previous
            .map(|p| p.keys.chunks_exact(ndof).enumerate().map(|(j, key)| (key, j)).collect())
            .unwrap_or_default();
        let reused = AtomicUsize::new(0);
        let element = |e: usize, key: &[u64], ke: &mut [f64], se: &mut [f64]| -> bool {
            if let (Some(p), Some(&j)) = (previous, index.get(key))
                && p.regions[j] == mesh.element_region[e]
            {
                ke.copy_from_slice(&p.values[j * ndof * ndof..(j + 1) * ndof * ndof]);
                se.copy_from_slice(&p.stress[j * op..(j + 1) * op]);
                reused.fetch_add(1, AtomicOrdering::Relaxed);
                return true;
            }
            small_strain_into(mesh, e, &laws, ke, linear.then_some(se))
        };
        let store = |values, stress, keys, reused| Self {
            values,
            stress,
            keys,
            order: mesh.order,
            d: *d,
            regions: mesh.element_region.clone(),
            reused,
            spare: Default::default(),
        };
        let mut values = overwritable(spare_values, ne * ndof * ndof);
        if linear {
            let mut stress = overwritable(spare_stress, ne * op);
            let all = values
                .par_chunks_mut(ndof * ndof)
                .zip(stress.par_chunks_mut(op))
                .zip(keys.par_chunks(ndof))
                .enumerate()
                .map(|(e, ((ke, se), key))| element(e, key, ke, se))
                .all(|written| written);
            if all {
                return Ok(store(values, stress, keys, reused.into_inner()));
            }
            // Not all 6-node wedges (never, for a linear mesh): no stress maps, every element integrated.
            values.par_chunks_mut(ndof * ndof).enumerate().for_each(|(e, ke)| {
                small_strain_into(mesh, e, &laws, ke, None);
            });
            return Ok(store(values, Vec::new(), Vec::new(), 0));
        }
        values.par_chunks_mut(ndof * ndof).zip(keys.par_chunks(ndof)).enumerate().for_each(|(e, (ke, key))| {
            element(e, key, ke, &mut []);
        });
        Ok(store(values, Vec::new(), keys, reused.into_inner()))
    }

    /// How many elements `new_reusing` copied from the earlier store.
    pub fn reused(&self) -> usize {
        self.reused
    }

    /// Each element's centroid stress map (6 x 18, row-major, Voigt rows as `element::stress_at`), if this
    /// store holds them for a mesh of `elements` elements and materials `materials`.
    pub fn stress_maps(&self, elements: usize, materials: &Materials) -> Option<&[f64]> {
        let same = self.stress.len() == elements * LINEAR_STRESS_OPERATOR && self.d == materials.tangents();
        same.then_some(&self.stress[..])
    }
}

/// `n` values for a store to overwrite: `spare` cut or grown to length `n` where it has the room (its old
/// values stand until overwritten), fresh zeros otherwise. A fresh buffer has room for a quarter more: a
/// cut dragged longer adds elements at every step, and a buffer sized exactly would be too small for the
/// next step each time (a serial 28 MB memset on the preview mesh instead of a reuse). The room is never
/// touched until used, so it costs address space, not memory.
fn overwritable(mut spare: Vec<f64>, n: usize) -> Vec<f64> {
    if spare.capacity() < n {
        let mut fresh = Vec::with_capacity(n + n / 4);
        fresh.resize(n, 0.0);
        return fresh;
    }
    spare.resize(n, 0.0);
    spare
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::wedge::ElementOrder;
    use crate::model::fixture;
    use crate::plan::Preset;

    /// A store that takes over an earlier mesh's matrices equals one integrated from scratch, bit for bit,
    /// and really takes most of them over when one cut's end moves; a store for another material gives
    /// nothing.
    #[test]
    fn reused_element_matrices_are_those_integrated_afresh() {
        use crate::plan::{Depth, Incision};
        let mesh_for = |outer: f64| {
            let mut plan = Preset::Rk4.plan();
            plan.incisions.push(Incision::Radial {
                count: 1,
                optical_zone_mm: 3.0,
                outer_diameter_mm: Some(outer),
                length_mm: None,
                axis_deg: 30.0,
                depth: Depth::fraction(0.9),
            });
            fixture::preview_mesh(&plan, ElementOrder::Linear)
        };
        let (before, after) = (mesh_for(6.0), mesh_for(6.3));
        let d = crate::fem::material::Materials::uniform(crate::fem::material::LinearElastic::new(3.0, 0.45));
        let mut earlier = ElementMatrices::new(&before, &d).expect("isotropic");
        assert_eq!(earlier.reused(), 0);
        let mut reused = ElementMatrices::new_reusing(&after, &d, Some(&mut earlier)).expect("isotropic");
        let fresh = ElementMatrices::new(&after, &d).expect("isotropic");
        assert!(reused.values == fresh.values && reused.stress == fresh.stress && reused.keys == fresh.keys);
        assert!(!fresh.stress.is_empty());
        let n = after.element_count();
        assert!(2 * reused.reused() > n && reused.reused() < n, "{} of {n} elements reused", reused.reused());
        let other = crate::fem::material::Materials::uniform(crate::fem::material::LinearElastic::new(2.0, 0.45));
        assert_eq!(ElementMatrices::new_reusing(&after, &other, Some(&mut earlier)).expect("isotropic").reused(), 0);

        // Buffers recycled from a replaced store are overwritten whole: filled with NaN, taken over by
        // the next store (the same memory), they leave nothing of theirs in it.
        let mut junk = ElementMatrices::new(&after, &d).expect("isotropic");
        junk.values.fill(f64::NAN);
        junk.stress.fill(f64::NAN);
        let at = (junk.values.as_ptr(), junk.stress.as_ptr());
        reused.recycle(junk);
        let next = ElementMatrices::new_reusing(&before, &d, Some(&mut reused)).expect("isotropic");
        assert_eq!((next.values.as_ptr(), next.stress.as_ptr()), at, "the recycled buffers were not taken over");
        let fresh = ElementMatrices::new(&before, &d).expect("isotropic");
        assert!(next.reused() > 0 && next.values == fresh.values && next.stress == fresh.stress);
        assert!(reused.spare.0.is_empty(), "a recycled buffer is handed on once");

        // A cut dragged longer adds elements at each step: the buffers of the shorter cut's store still
        // take the longer cut's matrices (the memory of an exactly sized buffer could not).
        assert!(after.element_count() > before.element_count());
        let mut shorter = ElementMatrices::new(&before, &d).expect("isotropic");
        shorter.values.fill(f64::NAN);
        shorter.stress.fill(f64::NAN);
        let at = (shorter.values.as_ptr(), shorter.stress.as_ptr());
        let mut replacing = ElementMatrices::new(&before, &d).expect("isotropic");
        replacing.recycle(shorter);
        let longer = ElementMatrices::new_reusing(&after, &d, Some(&mut replacing)).expect("isotropic");
        assert_eq!((longer.values.as_ptr(), longer.stress.as_ptr()), at, "a longer cut's store allocated afresh");
        let fresh = ElementMatrices::new(&after, &d).expect("isotropic");
        assert!(longer.values == fresh.values && longer.stress == fresh.stress);
    }
}
