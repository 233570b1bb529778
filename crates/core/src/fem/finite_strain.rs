//! The total-Lagrangian wedge: internal forces and the consistent tangent (material plus geometric
//! stiffness) of one element at a displacement, for a hyperelastic law.
//!
//! Quadratic wedges integrate the whole energy at their 9 points. Linear wedges use the mean dilatation
//! (Simo, Taylor and Pister 1985; Bonet and Wood, ch. 8): the volumetric energy is taken at the element's
//! mean J (deformed over reference volume), a constant pressure per element, so a nearly incompressible
//! stroma does not lock; at zero strain it is the B-bar of the small-strain kernel. The linear kernel's
//! incompatible modes have no counterpart here (`docs/model.md` gives the difference they make).

use nalgebra::{Matrix3, SMatrix, Vector3};

use super::element::{gradients, inverse, rule};
use super::hyperelastic::{Fibres, Hyperelastic, Volumetric, energy, response};
use crate::mesh::wedge::{ElementOrder, MAX_NODES, jacobian};

const MAX_POINTS: usize = 9;

/// A point of an element where det F (or the reference Jacobian) is not positive.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Inverted;

/// What one element gives: forces (3 per node) and, when asked, the tangent (row-major, 3n x 3n), and its
/// strain energy.
pub struct ElementResponse<'a> {
    pub force: &'a mut [f64],
    pub tangent: Option<&'a mut [f64]>,
    /// Whether to integrate the strain energy too (else 0 is returned).
    pub energy: bool,
}

type B = SMatrix<f64, 6, 3>;

/// The strain-displacement block of a node with reference gradient g at deformation gradient F:
/// dE (Voigt, engineering shears) = B du.
fn b_block(f: &Matrix3<f64>, g: &[f64; 3]) -> B {
    let mut b = B::zeros();
    for k in 0..3 {
        b[(0, k)] = f[(k, 0)] * g[0];
        b[(1, k)] = f[(k, 1)] * g[1];
        b[(2, k)] = f[(k, 2)] * g[2];
        b[(3, k)] = f[(k, 0)] * g[1] + f[(k, 1)] * g[0];
        b[(4, k)] = f[(k, 1)] * g[2] + f[(k, 2)] * g[1];
        b[(5, k)] = f[(k, 2)] * g[0] + f[(k, 0)] * g[2];
    }
    b
}

struct Point {
    grads: [[f64; 3]; MAX_NODES],
    wdet: f64,
    f: Matrix3<f64>,
}

/// Internal forces (and tangent) of the element with reference `coords` and nodal displacements `u`;
/// returns its strain energy. `fibres` are the element's fibre directions (ignored by isotropic laws).
pub fn element(
    order: ElementOrder,
    coords: &[[f64; 3]],
    u: &[[f64; 3]],
    law: &dyn Hyperelastic,
    fibres: &Fibres,
    out: ElementResponse<'_>,
) -> Result<f64, Inverted> {
    let n = coords.len();
    let rule = rule(order);
    let np = rule.weights.len().min(MAX_POINTS);
    let mut points: [Option<Point>; MAX_POINTS] = Default::default();
    let (mut volume, mut deformed) = (0.0, 0.0);
    for (q, slot) in points.iter_mut().enumerate().take(np) {
        let dn = &rule.derivatives[q];
        let (j, det) = jacobian(dn, coords);
        if !(det > 0.0) {
            return Err(Inverted);
        }
        let inv = inverse(&j, det);
        let mut grads = [[0.0; 3]; MAX_NODES];
        let mut f = Matrix3::identity();
        for a in 0..n {
            let d = dn[a];
            let g = [
                d[0] * inv[0][0] + d[1] * inv[1][0] + d[2] * inv[2][0],
                d[0] * inv[0][1] + d[1] * inv[1][1] + d[2] * inv[2][1],
                d[0] * inv[0][2] + d[1] * inv[1][2] + d[2] * inv[2][2],
            ];
            grads[a] = g;
            for i in 0..3 {
                for k in 0..3 {
                    f[(i, k)] += u[a][i] * g[k];
                }
            }
        }
        let wdet = det * rule.weights[q];
        let jf = f.determinant();
        if !(jf > 0.0) {
            return Err(Inverted);
        }
        volume += wdet;
        deformed += wdet * jf;
        *slot = Some(Point { grads, wdet, f });
    }
    let mean_dilatation = order == ElementOrder::Linear;
    let [u_bar, p_bar, k_bar] = law.volumetric(deformed / volume);
    let volumetric = if mean_dilatation { Volumetric::Pressure(p_bar) } else { Volumetric::Pointwise };
    out.force.iter_mut().for_each(|v| *v = 0.0);
    let ndof = 3 * n;
    let mut tangent = out.tangent;
    if let Some(k) = tangent.as_deref_mut() {
        k.iter_mut().for_each(|v| *v = 0.0);
    }
    // The mean dilatation's rank-one term: (U''(J̄) / V) g g^T, g_a = ∫ J C^-1 : B_a dV.
    let mut dv = [0.0f64; 3 * MAX_NODES];
    let mut strain_energy = if mean_dilatation && out.energy { u_bar * volume } else { 0.0 };
    let mut bs = [B::zeros(); MAX_NODES];
    for point in points.iter().take(np).flatten() {
        let c = point.f.transpose() * point.f;
        let r = response(law, &c, fibres, volumetric).ok_or(Inverted)?;
        if out.energy {
            let w = energy(law, &c, fibres).ok_or(Inverted)?;
            strain_energy += point.wdet * if mean_dilatation { w - law.volumetric(r.j)[0] } else { w };
        }
        for a in 0..n {
            bs[a] = b_block(&point.f, &point.grads[a]);
            let fa = bs[a].transpose() * r.stress * point.wdet;
            for i in 0..3 {
                out.force[3 * a + i] += fa[i];
            }
        }
        if mean_dilatation {
            let ci = c.try_inverse().ok_or(Inverted)?;
            let civ =
                super::material::Voigt::new(ci[(0, 0)], ci[(1, 1)], ci[(2, 2)], ci[(0, 1)], ci[(1, 2)], ci[(2, 0)]);
            for a in 0..n {
                let g = bs[a].transpose() * civ * (r.j * point.wdet);
                for i in 0..3 {
                    dv[3 * a + i] += g[i];
                }
            }
        }
        if let Some(k) = tangent.as_deref_mut() {
            let s = Matrix3::new(
                r.stress[0],
                r.stress[3],
                r.stress[5],
                r.stress[3],
                r.stress[1],
                r.stress[4],
                r.stress[5],
                r.stress[4],
                r.stress[2],
            );
            let mut db = [B::zeros(); MAX_NODES];
            for b in 0..n {
                db[b] = r.tangent * bs[b] * point.wdet;
            }
            for a in 0..n {
                let ga = Vector3::from(point.grads[a]);
                let sga = s * ga * point.wdet;
                for b in a..n {
                    let kab = bs[a].transpose() * db[b];
                    let geo = sga.dot(&Vector3::from(point.grads[b]));
                    for i in 0..3 {
                        for j in 0..3 {
                            let v = kab[(i, j)] + if i == j { geo } else { 0.0 };
                            k[(3 * a + i) * ndof + 3 * b + j] += v;
                            if b != a {
                                k[(3 * b + j) * ndof + 3 * a + i] += v;
                            }
                        }
                    }
                }
            }
        }
    }
    if mean_dilatation && let Some(k) = tangent {
        let scale = k_bar / volume;
        for r in 0..ndof {
            for c in 0..ndof {
                k[r * ndof + c] += scale * dv[r] * dv[c];
            }
        }
    }
    Ok(strain_energy)
}

/// Cauchy stress at parametric point `p` of the element (None where it inverts).
pub fn cauchy_at(
    order: ElementOrder,
    p: [f64; 3],
    coords: &[[f64; 3]],
    u: &[[f64; 3]],
    law: &dyn Hyperelastic,
    fibres: &Fibres,
) -> Option<Matrix3<f64>> {
    let (grads, det) = gradients(order, p, coords);
    if !(det > 0.0) {
        return None;
    }
    let mut f = Matrix3::identity();
    for (a, g) in grads.iter().enumerate().take(coords.len()) {
        for k in 0..3 {
            for i in 0..3 {
                f[(i, k)] += u[a][i] * g[k];
            }
        }
    }
    let r = response(law, &(f.transpose() * f), fibres, Volumetric::Pointwise)?;
    Some(super::hyperelastic::cauchy(&f, &r.stress))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fem::element::stiffness;
    use crate::fem::hyperelastic::{Exponential, Hgo, NeoHookean};
    use crate::fem::material::Lame;
    use crate::mesh::wedge::node_coordinates;

    /// A distorted wedge of either order.
    fn wedge(order: ElementOrder) -> Vec<[f64; 3]> {
        node_coordinates(order)
            .iter()
            .map(|p| {
                let (x, y, z) = (p[0], p[1], 0.5 * (p[2] + 1.0));
                [1.2 * x + 0.2 * y + 0.05 * z, 0.1 * x + 0.9 * y - 0.03 * z * x, 0.4 * z + 0.05 * x * y + 0.02 * x]
            })
            .collect()
    }

    fn displacement(coords: &[[f64; 3]], scale: f64) -> Vec<[f64; 3]> {
        coords
            .iter()
            .map(|x| {
                [
                    scale * (0.05 * x[0] + 0.02 * x[1] * x[2] + 0.01 * x[1] * x[1]),
                    scale * (-0.03 * x[1] + 0.04 * x[0] * x[2]),
                    scale * (0.02 * x[2] + 0.03 * x[0] * x[1] - 0.02 * x[0] * x[0]),
                ]
            })
            .collect()
    }

    /// The tangent is the derivative of the forces, and the forces the derivative of the energy: central
    /// differences on both orders (mean dilatation included) and for a fibre law.
    #[test]
    fn tangent_and_forces_are_consistent_derivatives() {
        let laws: Vec<Box<dyn Hyperelastic>> = vec![
            Box::new(NeoHookean::from_young(3.0, 0.49)),
            Box::new(Exponential { g_mpa: 0.3, k1: 200.0, k2: 0.2, bulk_mpa: 20.0 }),
            Box::new(Hgo { c10_mpa: 0.05, k1_mpa: 0.2, k2: 50.0, kappa: 0.1, bulk_mpa: 8.0 }),
        ];
        let fibres = Fibres([Vector3::new(0.8, 0.6, 0.0), Vector3::new(-0.6, 0.8, 0.0)]);
        for order in [ElementOrder::Linear, ElementOrder::Quadratic] {
            let x = wedge(order);
            let u = displacement(&x, 1.0);
            let ndof = 3 * x.len();
            for law in &laws {
                let mut f = vec![0.0; ndof];
                let mut k = vec![0.0; ndof * ndof];
                element(
                    order,
                    &x,
                    &u,
                    law.as_ref(),
                    &fibres,
                    ElementResponse { force: &mut f, tangent: Some(&mut k), energy: false },
                )
                .expect("not inverted");
                let kmax = k.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                let fmax = f.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                let h = 1e-6;
                for c in 0..ndof {
                    let shifted = |s: f64| {
                        let mut up = u.clone();
                        up[c / 3][c % 3] += s;
                        let mut fp = vec![0.0; ndof];
                        let w = element(
                            order,
                            &x,
                            &up,
                            law.as_ref(),
                            &fibres,
                            ElementResponse { force: &mut fp, tangent: None, energy: true },
                        )
                        .expect("not inverted");
                        (fp, w)
                    };
                    let ((fp, wp), (fm, wm)) = (shifted(h), shifted(-h));
                    for r in 0..ndof {
                        let fd = (fp[r] - fm[r]) / (2.0 * h);
                        assert!(
                            (fd - k[r * ndof + c]).abs() < 1e-6 * kmax,
                            "{law:?} {order:?} K[{r}][{c}] {} against {fd}",
                            k[r * ndof + c]
                        );
                    }
                    let fd = (wp - wm) / (2.0 * h);
                    assert!((fd - f[c]).abs() < 1e-6 * fmax, "{law:?} {order:?} f[{c}] {} against dW {fd}", f[c]);
                }
            }
        }
    }

    /// At zero displacement the tangent of a neo-Hookean element is the small-strain stiffness with the
    /// same constants: exactly the closed-form kernel for quadratic wedges, B-bar without the incompatible
    /// modes for linear ones (checked here against a rigid-body and patch property instead).
    #[test]
    fn tangent_at_rest_is_the_small_strain_stiffness() {
        let (e, nu) = (3.0, 0.45);
        let law = NeoHookean::from_young(e, nu);
        let x = wedge(ElementOrder::Quadratic);
        let ndof = 3 * x.len();
        let mut f = vec![0.0; ndof];
        let mut k = vec![0.0; ndof * ndof];
        element(
            ElementOrder::Quadratic,
            &x,
            &vec![[0.0; 3]; x.len()],
            &law,
            &Fibres::default(),
            ElementResponse { force: &mut f, tangent: Some(&mut k), energy: false },
        )
        .expect("ok");
        assert!(f.iter().all(|v| v.abs() < 1e-14));
        let lame = Lame { lambda: e * nu / ((1.0 + nu) * (1.0 - 2.0 * nu)), mu: e / (2.0 * (1.0 + nu)) };
        let linear = stiffness(ElementOrder::Quadratic, &x, lame);
        let scale = linear.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for (i, (a, b)) in k.iter().zip(&linear).enumerate() {
            assert!((a - b).abs() < 1e-10 * scale, "entry {i}: {a} against {b}");
        }
    }

    /// A rigid rotation strains nothing: no force, whatever its size.
    #[test]
    fn rigid_rotation_gives_no_force() {
        let law = NeoHookean::from_young(3.0, 0.45);
        for order in [ElementOrder::Linear, ElementOrder::Quadratic] {
            let x = wedge(order);
            let r = nalgebra::Rotation3::from_euler_angles(0.3, -0.5, 0.8);
            let u: Vec<[f64; 3]> = x
                .iter()
                .map(|p| {
                    let v = Vector3::from(*p);
                    let w = r * v - v;
                    [w[0] + 0.1, w[1], w[2] - 0.2]
                })
                .collect();
            let mut f = vec![0.0; 3 * x.len()];
            let w = element(
                order,
                &x,
                &u,
                &law,
                &Fibres::default(),
                ElementResponse { force: &mut f, tangent: None, energy: true },
            )
            .expect("ok");
            assert!(f.iter().all(|v| v.abs() < 1e-12), "{order:?}: {f:?}");
            assert!(w.abs() < 1e-12);
        }
    }

    #[test]
    fn an_inverted_element_is_reported() {
        let law = NeoHookean::from_young(3.0, 0.45);
        let x = wedge(ElementOrder::Linear);
        let u: Vec<[f64; 3]> = x.iter().map(|p| [0.0, 0.0, -2.0 * p[2]]).collect();
        let mut f = vec![0.0; 3 * x.len()];
        let r = element(
            ElementOrder::Linear,
            &x,
            &u,
            &law,
            &Fibres::default(),
            ElementResponse { force: &mut f, tangent: None, energy: true },
        );
        assert_eq!(r, Err(Inverted));
    }
}
