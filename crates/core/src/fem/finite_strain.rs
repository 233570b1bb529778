//! The total-Lagrangian wedge: internal forces and the consistent tangent (material plus geometric
//! stiffness) of one element at a displacement, for a hyperelastic law.
//!
//! Quadratic wedges integrate the whole energy at their 9 points. Linear wedges use the mean dilatation
//! (Simo, Taylor and Pister 1985; Bonet and Wood, ch. 8): the volumetric energy is taken at the element's
//! mean J (deformed over reference volume), a constant pressure per element, so a nearly incompressible
//! stroma does not lock; at zero strain it is the B-bar of the small-strain kernel. They also carry the
//! linear kernel's incompatible modes, solved and condensed in the element (`element`), so at rest the
//! tangent is the linear kernel's and a bending shell does not lock in shear at finite strain either.

use nalgebra::{Matrix3, SMatrix, Vector3};

use super::element::{MODES, gradients, inverse, mode_gradients_at, mode_point_gradients, rule};
use super::hyperelastic::{Fibres, Hyperelastic, Volumetric, energy, response};
use crate::mesh::wedge::{ElementOrder, MAX_NODES, jacobian};

const MAX_POINTS: usize = 9;

/// A point of an element where det F (or the reference Jacobian) is not positive.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Inverted;

/// The amplitudes of a linear wedge's incompatible modes (a displacement per mode, see `element::MODES`).
/// They are solved element by element at every evaluation; the caller keeps them between evaluations as
/// the next solve's start, which near convergence leaves one evaluation per element.
pub type Modes = [[f64; 3]; MODES];

/// Nodes of a linear wedge, and their unknowns.
const LINEAR_NODES: usize = 6;
const LINEAR_DOFS: usize = 3 * LINEAR_NODES;
/// A linear wedge's unknowns with its modes'.
const ENHANCED_DOFS: usize = LINEAR_DOFS + MODE_DOFS;

/// A linear wedge's modes as its last evaluation solved them, with the nodal displacements there and how
/// the modes move with them (-Kaa^-1 Kau, the condensation's own matrix): the next evaluation starts from
/// that linear prediction (Simo and Armero's update), whose error is of the order of the square of the
/// nodes' step, so near convergence one evaluation meets the modes' tolerance.
#[derive(Debug, Clone, Copy, Default)]
pub struct ModeState {
    pub modes: Modes,
    at: [[f64; 3]; LINEAR_NODES],
    slope: Option<SMatrix<f64, MODE_DOFS, LINEAR_DOFS>>,
}

impl ModeState {
    /// Modes solved elsewhere (nearby), with no prediction of how they move.
    pub fn from_modes(modes: Modes) -> Self {
        ModeState { modes, ..ModeState::default() }
    }

    /// The modes' start for nodal displacements `u`.
    fn predicted(&self, u: &[[f64; 3]]) -> Modes {
        let mut modes = self.modes;
        if let Some(slope) = &self.slope
            && u.len() == LINEAR_NODES
        {
            for (i, m) in modes.iter_mut().flatten().enumerate() {
                for (j, (a, b)) in u.iter().flatten().zip(self.at.iter().flatten()).enumerate() {
                    *m += slope[(i, j)] * (a - b);
                }
            }
        }
        modes
    }
}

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

/// Gradient sets an element integrates: its nodes, then (linear wedges) its modes.
const MAX_SETS: usize = MAX_NODES;
const MAX_DOFS: usize = 3 * MAX_SETS;
const MODE_DOFS: usize = 3 * MODES;

/// An element's quadrature points: the reference gradients of every set and weight x det J, and the
/// deformation gradient of the state last given to `deform`.
struct Points {
    grads: [[[f64; 3]; MAX_SETS]; MAX_POINTS],
    wdet: [f64; MAX_POINTS],
    f: [Matrix3<f64>; MAX_POINTS],
    /// The compatible part of F (the nodes' alone), where modes are added to it.
    fc: [Matrix3<f64>; MAX_POINTS],
    count: usize,
    nodes: usize,
    sets: usize,
    volume: f64,
}

impl Points {
    fn new(order: ElementOrder, coords: &[[f64; 3]]) -> Result<Self, Inverted> {
        let n = coords.len();
        let rule = rule(order);
        let count = rule.weights.len().min(MAX_POINTS);
        let mut points = Points {
            grads: [[[0.0; 3]; MAX_SETS]; MAX_POINTS],
            wdet: [0.0; MAX_POINTS],
            f: [Matrix3::identity(); MAX_POINTS],
            fc: [Matrix3::identity(); MAX_POINTS],
            count,
            nodes: n,
            sets: n,
            volume: 0.0,
        };
        for q in 0..count {
            let dn = &rule.derivatives[q];
            let (j, det) = jacobian(dn, coords);
            if !(det > 0.0) {
                return Err(Inverted);
            }
            let inv = inverse(&j, det);
            for a in 0..n {
                let d = dn[a];
                points.grads[q][a] = [
                    d[0] * inv[0][0] + d[1] * inv[1][0] + d[2] * inv[2][0],
                    d[0] * inv[0][1] + d[1] * inv[1][1] + d[2] * inv[2][1],
                    d[0] * inv[0][2] + d[1] * inv[1][2] + d[2] * inv[2][2],
                ];
            }
            points.wdet[q] = det * rule.weights[q];
            points.volume += points.wdet[q];
        }
        if order == ElementOrder::Linear && n == LINEAR_NODES {
            let modes = mode_point_gradients(coords);
            for q in 0..count {
                points.grads[q][n..n + MODES].copy_from_slice(&modes[q]);
            }
            points.sets = n + MODES;
        }
        Ok(points)
    }

    /// F at every point for the displacements `x` of the sets (and its compatible part); the deformed
    /// volume of the compatible field (the integral of its J).
    #[inline(always)]
    fn deform(&mut self, x: &[[f64; 3]]) -> Result<f64, Inverted> {
        let mut deformed = 0.0;
        for q in 0..self.count {
            let mut f = Matrix3::identity();
            let mut fc = f;
            for (s, (xs, g)) in x.iter().zip(&self.grads[q][..self.sets]).enumerate() {
                if s == self.nodes {
                    fc = f;
                }
                for i in 0..3 {
                    for k in 0..3 {
                        f[(i, k)] += xs[i] * g[k];
                    }
                }
            }
            if self.sets == self.nodes {
                fc = f;
            }
            let (jf, jc) = (f.determinant(), fc.determinant());
            if !(jf > 0.0 && jc > 0.0) {
                return Err(Inverted);
            }
            deformed += self.wdet[q] * jc;
            self.f[q] = f;
            self.fc[q] = fc;
        }
        Ok(deformed)
    }
}

/// Local Newton iterations on the modes at most (a step is halved, up to 8 times, while it fails or raises
/// their residual), and how far their residual must fall against the element's nodal forces. The
/// condensation then takes one more linearised step, so the forces' error is of the order of the square of
/// this and the tangent's of this: 1e-8 cost 17 % more time than 1e-6 on the calibrated RK 4 preview for
/// the same central change to the thousandth; 10 iterations instead of 25 cut more global steps.
const MODE_ITERATIONS: usize = 25;
const MODE_TOLERANCE: f64 = 1e-6;
const ROUND_OFF: f64 = 1e-13;

/// Internal forces (and tangent) of the element with reference `coords` and nodal displacements `u`;
/// returns its strain energy. `fibres` are the element's fibre directions (ignored by isotropic laws).
///
/// Linear wedges carry the linear kernel's incompatible modes (`element::MODES`) in their deformation
/// gradient, F = I + sum u_a (x) g_a + sum alpha_m (x) h_m: the amplitudes alpha are solved in the element
/// so that the modes' forces vanish (Newton from `modes`, which returns the solution), and condensed out of
/// the forces and the tangent. At rest this is the linear kernel exactly; without it a bending shell of
/// linear wedges locks at finite strain as the linear one would (see `docs/model.md`). Quadratic wedges
/// ignore `modes`.
pub fn element(
    order: ElementOrder,
    coords: &[[f64; 3]],
    u: &[[f64; 3]],
    law: &dyn Hyperelastic,
    fibres: &Fibres,
    modes: &mut ModeState,
    out: ElementResponse<'_>,
) -> Result<f64, Inverted> {
    // The element's dense loops, compiled once more for the widest vector unit the CPU has (as the linear
    // kernel's; the build targets baseline x86-64): 16 % of the calibrated RK 4 preview's time.
    pulp::Arch::new().dispatch(Kernel { order, coords, u, law, fibres, modes, out })
}

struct Kernel<'a, 'o> {
    order: ElementOrder,
    coords: &'a [[f64; 3]],
    u: &'a [[f64; 3]],
    law: &'a dyn Hyperelastic,
    fibres: &'a Fibres,
    modes: &'a mut ModeState,
    out: ElementResponse<'o>,
}

impl pulp::WithSimd for Kernel<'_, '_> {
    type Output = Result<f64, Inverted>;
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _: S) -> Self::Output {
        let mut points = Points::new(self.order, self.coords)?;
        if points.sets == self.coords.len() {
            let deformed = points.deform(self.u)?;
            let mean_dilatation = self.order == ElementOrder::Linear;
            return integrate(&points, deformed, self.law, self.fibres, mean_dilatation, self.out);
        }
        condensed(&mut points, self.u, self.law, self.fibres, self.modes, ModeSolve::ELEMENT, self.out)
    }
}

/// How far the modes are solved, and whether a start with no answer is followed from rest once more.
#[derive(Debug, Clone, Copy)]
struct ModeSolve {
    tolerance: f64,
    follow: bool,
}

impl ModeSolve {
    const ELEMENT: ModeSolve = ModeSolve { tolerance: MODE_TOLERANCE, follow: true };
}

/// The element's forces and tangent with its modes solved for and condensed out (see `element`).
#[inline(always)]
fn condensed(
    points: &mut Points,
    u: &[[f64; 3]],
    law: &dyn Hyperelastic,
    fibres: &Fibres,
    modes: &mut ModeState,
    solve: ModeSolve,
    out: ElementResponse<'_>,
) -> Result<f64, Inverted> {
    let n = u.len();
    let size = u.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
    let sets = points.sets;
    let (nu, nd) = (3 * n, 3 * sets);
    let mut x = [[0.0; 3]; MAX_SETS];
    x[..n].copy_from_slice(u);
    x[n..sets].copy_from_slice(&modes.predicted(u));
    let mut force = [0.0; ENHANCED_DOFS];
    let mut k = [0.0; ENHANCED_DOFS * ENHANCED_DOFS];
    let mut strain_energy;
    let mut step = [0.0; MODE_DOFS];
    let mut halvings = 0;
    let mut kaa = SMatrix::<f64, MODE_DOFS, MODE_DOFS>::zeros();
    let mut residual = SMatrix::<f64, MODE_DOFS, 1>::zeros();
    let mut iteration = 0;
    let mut restarted = false;
    let mut last_norm = f64::INFINITY;
    loop {
        let evaluated = points.deform(&x[..sets]).and_then(|deformed| {
            integrate(
                points,
                deformed,
                law,
                fibres,
                true,
                ElementResponse { force: &mut force[..nd], tangent: Some(&mut k[..nd * nd]), energy: out.energy },
            )
            .and_then(|w| if force[..nd].iter().all(|v| v.is_finite()) { Ok(w) } else { Err(Inverted) })
        });
        let norm = force[nu..nd].iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let stepped = step.iter().any(|s| *s != 0.0);
        // A local step that fails (an inverted point, a law with no answer there) or raises the modes'
        // residual is halved, as the global line search does.
        let worse = evaluated.is_err() || norm >= last_norm;
        if stepped && worse && halvings < 8 {
            halvings += 1;
            for (i, s) in step.iter_mut().enumerate() {
                *s *= 0.5;
                x[n + i / 3][i % 3] -= *s;
            }
            continue;
        }
        let accepted = match evaluated {
            Ok(w) if !(stepped && worse) => Some(w),
            _ => None,
        };
        // Converged against the nodal forces, or at round-off against the modes' own stiffness (a rigid
        // motion strains nothing, and its forces are round-off).
        let nodal = force[..nu].iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let stiffness = (0..MODE_DOFS).fold(0.0f64, |m, i| m.max(k[(nu + i) * nd + nu + i].abs()));
        let converged = accepted.is_some()
            && (norm <= solve.tolerance * nodal || norm <= ROUND_OFF * stiffness * (points.volume.cbrt() + size));
        let d = match accepted {
            Some(w) => {
                strain_energy = w;
                last_norm = norm;
                for i in 0..MODE_DOFS {
                    residual[i] = force[nu + i];
                    for j in 0..MODE_DOFS {
                        kaa[(i, j)] = k[(nu + i) * nd + nu + j];
                    }
                }
                iteration += 1;
                if converged {
                    break;
                }
                solve_modes(&kaa, &residual).filter(|_| iteration < MODE_ITERATIONS)
            }
            None => None,
        };
        let Some(d) = d else {
            // No equilibrium of the modes from this start: once more from the modes followed from rest
            // along the element's own path (where the compatible state itself is valid), then the
            // element has no answer here and the global step is cut.
            if restarted || !solve.follow {
                return Err(Inverted);
            }
            restarted = true;
            iteration = 0;
            last_norm = f64::INFINITY;
            step = [0.0; MODE_DOFS];
            let followed = followed_modes(points, u, law, fibres, solve.tolerance).unwrap_or_default();
            x[n..sets].copy_from_slice(&followed);
            continue;
        };
        halvings = 0;
        for (i, s) in step.iter_mut().enumerate() {
            *s = -d[i];
            x[n + i / 3][i % 3] += *s;
        }
    }
    // Condensation about the last evaluation, one solve for both: z = Kaa^-1 r, the modes' remaining
    // step, and Y = Kaa^-1 Kau.
    let mut rhs = SMatrix::<f64, MODE_DOFS, { LINEAR_DOFS + 1 }>::zeros();
    for p in 0..MODE_DOFS {
        for j in 0..nu {
            rhs[(p, j)] = k[(nu + p) * nd + j];
        }
        rhs[(p, LINEAR_DOFS)] = residual[p];
    }
    let y = solve_modes(&kaa, &rhs).ok_or(Inverted)?;
    let z = y.column(LINEAR_DOFS);
    for i in 0..nu {
        let mut v = force[i];
        for p in 0..MODE_DOFS {
            v -= k[i * nd + nu + p] * z[p];
        }
        out.force[i] = v;
    }
    match out.tangent {
        Some(t) => {
            let mut slope = SMatrix::<f64, MODE_DOFS, LINEAR_DOFS>::zeros();
            for p in 0..MODE_DOFS {
                for j in 0..nu {
                    slope[(p, j)] = -y[(p, j)];
                }
            }
            modes.slope = Some(slope);
            modes.at.copy_from_slice(u);
            for i in 0..nu {
                for j in 0..nu {
                    let mut v = k[i * nd + j];
                    for p in 0..MODE_DOFS {
                        v -= k[i * nd + nu + p] * y[(p, j)];
                    }
                    t[i * nu + j] = v;
                }
            }
        }
        None => modes.slope = None,
    }
    for (i, zi) in z.iter().enumerate() {
        x[n + i / 3][i % 3] -= zi;
    }
    modes.modes.copy_from_slice(&x[n..sets]);
    Ok(strain_energy)
}

/// The modes at `u` followed from rest in quarters of it, each solve starting from the last (None where a
/// quarter has no answer).
fn followed_modes(
    points: &mut Points,
    u: &[[f64; 3]],
    law: &dyn Hyperelastic,
    fibres: &Fibres,
    tolerance: f64,
) -> Option<Modes> {
    let mut state = ModeState::default();
    let mut force = [0.0; MAX_DOFS];
    let mut scaled = [[0.0; 3]; MAX_SETS];
    for quarter in 1..4 {
        let s = quarter as f64 / 4.0;
        for (v, x) in scaled.iter_mut().zip(u) {
            *v = x.map(|c| s * c);
        }
        let out = ElementResponse { force: &mut force[..3 * u.len()], tangent: None, energy: false };
        let solve = ModeSolve { tolerance, follow: false };
        condensed(points, &scaled[..u.len()], law, fibres, &mut state, solve, out).ok()?;
    }
    Some(state.modes)
}

/// Kaa^-1 B: Cholesky while the modes' own stiffness is positive definite, else LU (an element far from
/// rest); None where it is singular.
fn solve_modes<const C: usize>(
    kaa: &SMatrix<f64, MODE_DOFS, MODE_DOFS>,
    b: &SMatrix<f64, MODE_DOFS, C>,
) -> Option<SMatrix<f64, MODE_DOFS, C>> {
    match kaa.cholesky() {
        Some(c) => Some(c.solve(b)),
        None => kaa.lu().solve(b),
    }
    .filter(|d| d.iter().all(|v| v.is_finite()))
}

/// Forces (and tangent, and energy) of the element's sets at the state `points` was last deformed to.
///
/// With the mean dilatation the volumetric energy is V U(J̄), J̄ the compatible field's mean J: the modes
/// carry no volume change, as in the linear kernel's B-bar. So the isochoric response is taken at the
/// enhanced F on every set and the volumetric one (the pressure p̄ = U'(J̄)) at the compatible F on the
/// nodes only. Were the pressure's work on the modes kept, their own stiffness would lose its definiteness
/// where p̄ approaches the shear modulus: the soft-at-rest calibrated cornea met that at 15 mmHg.
#[inline(always)]
fn integrate(
    points: &Points,
    deformed: f64,
    law: &dyn Hyperelastic,
    fibres: &Fibres,
    mean_dilatation: bool,
    out: ElementResponse<'_>,
) -> Result<f64, Inverted> {
    let n = points.sets;
    let nodes = points.nodes;
    let np = points.count;
    let volume = points.volume;
    let [u_bar, p_bar, k_bar] = law.volumetric(deformed / volume);
    out.force.iter_mut().for_each(|v| *v = 0.0);
    let ndof = 3 * n;
    let mut tangent = out.tangent;
    if let Some(k) = tangent.as_deref_mut() {
        k.iter_mut().for_each(|v| *v = 0.0);
    }
    // The mean dilatation's rank-one term: (U''(J̄) / V) g g^T, g_a = ∫ J C^-1 : B_a dV (compatible).
    let mut dv = [0.0f64; MAX_DOFS];
    let mut strain_energy = if mean_dilatation && out.energy { u_bar * volume } else { 0.0 };
    let enhanced = n > nodes;
    for q in 0..np {
        let (f, grads, wdet) = (&points.f[q], &points.grads[q], points.wdet[q]);
        let c = f.transpose() * f;
        // Without modes one response carries both parts; with them the pressure goes on below.
        let volumetric = match (mean_dilatation, enhanced) {
            (false, _) => Volumetric::Pointwise,
            (true, false) => Volumetric::Pressure(p_bar),
            (true, true) => Volumetric::Pressure(0.0),
        };
        let r = response(law, &c, fibres, volumetric).ok_or(Inverted)?;
        if out.energy {
            let w = energy(law, &c, fibres).ok_or(Inverted)?;
            strain_energy += wdet * if mean_dilatation { w - law.volumetric(r.j)[0] } else { w };
        }
        let mut bs = [B::zeros(); MAX_SETS];
        add_response(f, grads, 0..n, &r.stress, &r.tangent, wdet, &mut bs, out.force, tangent.as_deref_mut(), ndof);
        if enhanced {
            // The pressure's part on the compatible field in closed form: with b_a = F^-T g_a,
            // d(J) = J b_a . du_a, so the force is p J b_a and the stiffness p J (b_a b_b^T - b_b b_a^T).
            let fc = &points.fc[q];
            let jc = fc.determinant();
            let fit = fc.try_inverse().ok_or(Inverted)?.transpose();
            let mut b = [Vector3::zeros(); LINEAR_NODES];
            for (a, ba) in b.iter_mut().enumerate().take(nodes) {
                *ba = fit * Vector3::from(grads[a]);
                for i in 0..3 {
                    out.force[3 * a + i] += p_bar * jc * wdet * ba[i];
                    dv[3 * a + i] += jc * wdet * ba[i];
                }
            }
            if let Some(k) = tangent.as_deref_mut() {
                let w = p_bar * jc * wdet;
                for a in 0..nodes {
                    for bb in 0..nodes {
                        for i in 0..3 {
                            for j in 0..3 {
                                k[(3 * a + i) * ndof + 3 * bb + j] += w * (b[a][i] * b[bb][j] - b[a][j] * b[bb][i]);
                            }
                        }
                    }
                }
            }
        } else if mean_dilatation {
            let ci = c.try_inverse().ok_or(Inverted)?;
            let civ =
                super::material::Voigt::new(ci[(0, 0)], ci[(1, 1)], ci[(2, 2)], ci[(0, 1)], ci[(1, 2)], ci[(2, 0)]);
            for a in 0..n {
                let g = bs[a].transpose() * civ * (r.j * wdet);
                for i in 0..3 {
                    dv[3 * a + i] += g[i];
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

/// One point's stress `stress` and tangent `d` (at deformation gradient `f`) on the sets `sets`: B^T S into
/// `force`, B^T D B plus the geometric stiffness into `tangent` (leading dimension `ndof`); `bs` gets the
/// sets' B blocks.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn add_response(
    f: &Matrix3<f64>,
    grads: &[[f64; 3]; MAX_SETS],
    sets: std::ops::Range<usize>,
    stress: &super::material::Voigt,
    d: &super::material::Tangent,
    wdet: f64,
    bs: &mut [B; MAX_SETS],
    force: &mut [f64],
    tangent: Option<&mut [f64]>,
    ndof: usize,
) {
    for a in sets.clone() {
        bs[a] = b_block(f, &grads[a]);
        let fa = bs[a].transpose() * stress * wdet;
        for i in 0..3 {
            force[3 * a + i] += fa[i];
        }
    }
    let Some(k) = tangent else { return };
    let s =
        Matrix3::new(stress[0], stress[3], stress[5], stress[3], stress[1], stress[4], stress[5], stress[4], stress[2]);
    let mut db = [B::zeros(); MAX_SETS];
    for b in sets.clone() {
        db[b] = d * bs[b] * wdet;
    }
    for a in sets.clone() {
        let ga = Vector3::from(grads[a]);
        let sga = s * ga * wdet;
        for b in a..sets.end {
            let kab = bs[a].transpose() * db[b];
            let geo = sga.dot(&Vector3::from(grads[b]));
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

/// The modes' amplitudes `element` solves for at `u` from rest (zero for quadratic wedges; where rest has
/// no answer, the element follows them along its own path, as `element` does).
pub fn solved_modes(
    order: ElementOrder,
    coords: &[[f64; 3]],
    u: &[[f64; 3]],
    law: &dyn Hyperelastic,
    fibres: &Fibres,
) -> Result<Modes, Inverted> {
    let mut modes = ModeState::default();
    let mut force = [0.0; MAX_DOFS];
    let out = ElementResponse { force: &mut force[..3 * u.len()], tangent: None, energy: false };
    element(order, coords, u, law, fibres, &mut modes, out)?;
    Ok(modes.modes)
}

/// Cauchy stress at parametric point `p` of the element with its modes' amplitudes `modes` (as `element`
/// solved them; linear wedges only), None where it inverts.
pub fn cauchy_at(
    order: ElementOrder,
    p: [f64; 3],
    coords: &[[f64; 3]],
    u: &[[f64; 3]],
    law: &dyn Hyperelastic,
    fibres: &Fibres,
    modes: &Modes,
) -> Option<Matrix3<f64>> {
    let (grads, det) = gradients(order, p, coords);
    if !(det > 0.0) {
        return None;
    }
    let mut f = Matrix3::identity();
    let mut add = |x: &[f64; 3], g: &[f64; 3]| {
        for k in 0..3 {
            for i in 0..3 {
                f[(i, k)] += x[i] * g[k];
            }
        }
    };
    for (a, g) in grads.iter().enumerate().take(coords.len()) {
        add(&u[a], g);
    }
    if order == ElementOrder::Linear {
        for (x, g) in modes.iter().zip(&mode_gradients_at(coords, p)) {
            add(x, g);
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

    /// `element` with the modes solved to 1e-12 of the nodal forces, so that differences see the exact
    /// condensed element (the solve's 1e-6 leaves the tangent that far from it).
    fn tight(
        order: ElementOrder,
        x: &[[f64; 3]],
        u: &[[f64; 3]],
        law: &dyn Hyperelastic,
        fibres: &Fibres,
        out: ElementResponse<'_>,
    ) -> Result<f64, Inverted> {
        let mut points = Points::new(order, x)?;
        if points.sets == x.len() {
            let deformed = points.deform(u)?;
            return integrate(&points, deformed, law, fibres, order == ElementOrder::Linear, out);
        }
        condensed(
            &mut points,
            u,
            law,
            fibres,
            &mut ModeState::default(),
            ModeSolve { tolerance: 1e-12, follow: true },
            out,
        )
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
            // Linear wedges at a quarter of the strain: at the full strain these compressible laws carry a
            // hydrostatic tension above their shear modulus, where the modes lose stability (the known
            // limit of incompatible modes at finite strain, far from the cornea's stresses).
            let u = displacement(&x, if order == ElementOrder::Linear { 0.25 } else { 1.0 });
            let ndof = 3 * x.len();
            for law in &laws {
                let mut f = vec![0.0; ndof];
                let mut k = vec![0.0; ndof * ndof];
                tight(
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
                        let w = tight(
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
    /// same constants, exactly the closed-form kernel: for quadratic wedges the 9-point rule, for linear ones
    /// B-bar with the incompatible modes condensed out (the modes solved at rest are zero).
    #[test]
    fn tangent_at_rest_is_the_small_strain_stiffness() {
        let (e, nu) = (3.0, 0.45);
        let law = NeoHookean::from_young(e, nu);
        let lame = Lame { lambda: e * nu / ((1.0 + nu) * (1.0 - 2.0 * nu)), mu: e / (2.0 * (1.0 + nu)) };
        for order in [ElementOrder::Quadratic, ElementOrder::Linear] {
            let x = wedge(order);
            let ndof = 3 * x.len();
            let mut f = vec![0.0; ndof];
            let mut k = vec![0.0; ndof * ndof];
            let mut modes = ModeState::default();
            element(
                order,
                &x,
                &vec![[0.0; 3]; x.len()],
                &law,
                &Fibres::default(),
                &mut modes,
                ElementResponse { force: &mut f, tangent: Some(&mut k), energy: false },
            )
            .expect("ok");
            assert!(f.iter().all(|v| v.abs() < 1e-14));
            assert!(modes.modes.iter().flatten().all(|v| *v == 0.0), "{order:?}: no mode moves at rest");
            let linear = stiffness(order, &x, lame);
            let scale = linear.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            for (i, (a, b)) in k.iter().zip(&linear).enumerate() {
                assert!((a - b).abs() < 1e-10 * scale, "{order:?} entry {i}: {a} against {b}");
            }
        }
    }

    /// The modes solved in the element make their own forces vanish: with the amplitudes it returns, the
    /// element's forces on the modes are zero, and a start near them (a warm start) gives the same forces;
    /// `solved_modes` (the stresses' recovery) finds the same amplitudes.
    #[test]
    fn the_modes_are_solved_and_a_warm_start_changes_nothing() {
        let law = NeoHookean::from_young(3.0, 0.45);
        let x = wedge(ElementOrder::Linear);
        let u = displacement(&x, 1.0);
        let ndof = 3 * x.len();
        let evaluate = |modes: &mut ModeState| {
            let mut f = vec![0.0; ndof];
            element(
                ElementOrder::Linear,
                &x,
                &u,
                &law,
                &Fibres::default(),
                modes,
                ElementResponse { force: &mut f, tangent: None, energy: false },
            )
            .expect("not inverted");
            f
        };
        let mut cold_state = ModeState::default();
        let f_cold = evaluate(&mut cold_state);
        let cold = cold_state.modes;
        assert!(cold.iter().flatten().any(|v| v.abs() > 1e-4), "a bent element moves its modes: {cold:?}");
        let mut warm = ModeState { modes: cold.map(|m| m.map(|v| v * 1.01)), ..ModeState::default() };
        let f_warm = evaluate(&mut warm);
        let fmax = f_cold.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for (a, b) in f_cold.iter().zip(&f_warm) {
            assert!((a - b).abs() < 1e-12 * fmax, "{a} against {b}");
        }
        let recovered = solved_modes(ElementOrder::Linear, &x, &u, &law, &Fibres::default()).expect("solved");
        for ((a, b), c) in cold.iter().flatten().zip(warm.modes.iter().flatten()).zip(recovered.iter().flatten()) {
            assert!((a - b).abs() < 1e-12, "modes {a} against {b}");
            assert!((a - c).abs() < 1e-12, "the stresses' modes {c} against the element's {a}");
        }
        // The modes' own forces at the returned amplitudes, from the element with them as nodes.
        let mut points = Points::new(ElementOrder::Linear, &x).expect("valid");
        let mut all = u.clone();
        all.extend_from_slice(&cold);
        let deformed = points.deform(&all).expect("valid");
        let mut f = vec![0.0; 3 * all.len()];
        integrate(
            &points,
            deformed,
            &law,
            &Fibres::default(),
            true,
            ElementResponse { force: &mut f, tangent: None, energy: false },
        )
        .expect("valid");
        let rmax = f[ndof..].iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!(rmax < 1e-12 * fmax, "the modes' forces {rmax:e} against the nodes' {fmax:e}");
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
                &mut ModeState::default(),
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
            &mut ModeState::default(),
            ElementResponse { force: &mut f, tangent: None, energy: true },
        );
        assert_eq!(r, Err(Inverted));
    }
}
