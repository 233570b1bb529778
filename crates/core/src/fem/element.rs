//! Wedge element stiffness and stresses. Linear wedges use B-bar (the volumetric strain averaged over the
//! element) so a nearly incompressible stroma (nu up to 0.49) does not lock, and incompatible modes (see
//! `MODES`) so a bending shell does not lock in shear; quadratic wedges use the 9-point rule (3 triangle
//! points x 3 Gauss points), as CalculiX's C3D15.
//!
//! The closed form of a block:
//! (K_ab)_ij = kappa gv_a,i gv_b,j + mu [delta_ij g_a.g_b + g_a,j g_b,i - 2/3 g_a,i g_b,j],
//! kappa the bulk modulus, g the gradients, gv those used for the volumetric strain (their element mean for
//! B-bar, zero for the modes): twenty times fewer operations than B^T D B.

use std::sync::OnceLock;

use nalgebra::SMatrix;

use super::material::{Lame, MaterialLaw, Tangent, Voigt};
use crate::mesh::wedge::{ElementOrder, jacobian, shape};

/// Quadrature for stiffness: 3 x 2 points for linear wedges, 3 x 3 for quadratic.
pub fn stiffness_quadrature(order: ElementOrder) -> Vec<([f64; 3], f64)> {
    let tri =
        [([1.0 / 6.0, 1.0 / 6.0], 1.0 / 6.0), ([2.0 / 3.0, 1.0 / 6.0], 1.0 / 6.0), ([1.0 / 6.0, 2.0 / 3.0], 1.0 / 6.0)];
    let line: Vec<(f64, f64)> = match order {
        ElementOrder::Linear => vec![(-1.0 / 3f64.sqrt(), 1.0), (1.0 / 3f64.sqrt(), 1.0)],
        ElementOrder::Quadratic => {
            let g = 0.6f64.sqrt();
            vec![(-g, 5.0 / 9.0), (0.0, 8.0 / 9.0), (g, 5.0 / 9.0)]
        }
    };
    let mut out = Vec::new();
    for (t, wt) in tri {
        for &(z, wz) in &line {
            out.push(([t[0], t[1], z], wt * wz));
        }
    }
    out
}

/// Shape function gradients in physical space at a point, and the Jacobian determinant.
pub fn gradients(order: ElementOrder, p: [f64; 3], coords: &[[f64; 3]]) -> (Vec<[f64; 3]>, f64) {
    let (_, dn) = shape(order, p);
    let (j, det) = jacobian(&dn, coords);
    // Inverse of J (columns: derivatives w.r.t. xi, eta, zeta).
    let inv = inverse(&j, det);
    // dN/dx_k = sum_c dN/dxi_c * dxi_c/dx_k, with dxi/dx = J^-1.
    let grads = dn
        .iter()
        .map(|d| {
            let mut g = [0.0; 3];
            for (k, gk) in g.iter_mut().enumerate() {
                *gk = d[0] * inv[0][k] + d[1] * inv[1][k] + d[2] * inv[2][k];
            }
            g
        })
        .collect();
    (grads, det)
}

/// Strain-displacement rows for one node's gradient g: 6 x 3 block.
fn b_block(g: [f64; 3]) -> SMatrix<f64, 6, 3> {
    #[rustfmt::skip]
    let b = SMatrix::<f64, 6, 3>::new(
        g[0], 0.0, 0.0,
        0.0, g[1], 0.0,
        0.0, 0.0, g[2],
        g[1], g[0], 0.0,
        0.0, g[2], g[1],
        g[2], 0.0, g[0],
    );
    b
}

/// Element stiffness (dense, 3n x 3n, row-major) of a linear isotropic material with Lame constants
/// `lame`, in the closed form of the module doc.
pub fn stiffness(order: ElementOrder, coords: &[[f64; 3]], lame: Lame) -> Vec<f64> {
    let ndof = 3 * coords.len();
    let mut k = vec![0.0; ndof * ndof];
    stiffness_into(order, coords, lame, &mut k);
    k
}

pub use crate::mesh::wedge::MAX_NODES;
const MAX_POINTS: usize = 9;

/// Incompatible modes of the linear wedge, as (d/dxi, d/deta, d/dzeta) of each mode at a point: the three
/// in-plane edge bubbles xi eta, eta (1 - xi - eta), xi (1 - xi - eta) and the through-thickness bubble
/// 1 - zeta^2, each for the three displacement components.
///
/// Why: a 6-node wedge interpolates linearly in its triangle, so a bending shell, whose deflection is
/// quadratic in-plane, meets it with a parasitic transverse shear strain that stiffens the element more the
/// thinner it is (shear locking), and its strain normal to the shell is constant through each layer
/// (Poisson thickness locking). The bubbles give each element the quadratic deflection. They are element-internal
/// (condensed out, so the global system keeps its unknowns) and their gradients have the element mean
/// removed (Taylor's correction), so constant strain is still represented exactly and the patch test holds.
///
/// Measured (central change of RK 4 on the default eye, standard quadratic mesh -2.444 D): the 0.7 preview
/// mesh gave -1.942 D without the modes, -2.117 D with the in-plane bubbles and -2.161 D with all four. With
/// the in-plane bubbles also varying linearly through the thickness (seven modes) the element grew too soft,
/// -2.54 and then -2.73 D on a 0.7 times finer mesh, moving away from the limit, as modes that cancel the
/// non-constant part of the strain do. The through-thickness bubble softens a coarse depth: on the
/// cantilever of `tests/fem_analytic.rs` (10 x 2 layers, Timoshenko 4.031) the tip deflects 4.207 with it
/// and 4.069 with the in-plane bubbles alone (3.160 without modes); on 40 x 2 layers 4.465, 4.328 and 4.222
/// (B-bar keeps the dilatation constant in a layer, so two layers are soft even without modes); on 40 x 8
/// layers 3.969, 3.963 and 3.850. It stays because on the cornea it brings the preview nearer the standard
/// for every sample plan but the hexagonal one, and never past it (README, "The FE model").
pub(crate) const MODES: usize = 4;
const MODE_UNKNOWNS: usize = 3 * MODES;

fn mode_derivatives(p: [f64; 3]) -> [[f64; 3]; MODES] {
    let (x, y, z) = (p[0], p[1], p[2]);
    let all = [[y, x, 0.0], [-y, 1.0 - x - 2.0 * y, 0.0], [1.0 - 2.0 * x - y, -x, 0.0], [0.0, 0.0, -2.0 * z]];
    let mut out = [[0.0; 3]; MODES];
    out.copy_from_slice(&all[..MODES]);
    out
}

/// The stiffness quadrature with the shape function derivatives at its points, which are the same for
/// every element and so are evaluated once per order.
pub(crate) struct Rule {
    pub(crate) weights: Vec<f64>,
    pub(crate) derivatives: Vec<Vec<[f64; 3]>>,
    /// Linear wedges: the incompatible modes' derivatives at the points, and the shape function
    /// derivatives at the centroid (the modes are mapped with the centroid's Jacobian).
    modes: Vec<[[f64; 3]; MODES]>,
    centroid: Vec<[f64; 3]>,
}

pub(crate) fn rule(order: ElementOrder) -> &'static Rule {
    static LINEAR: OnceLock<Rule> = OnceLock::new();
    static QUADRATIC: OnceLock<Rule> = OnceLock::new();
    let cell = match order {
        ElementOrder::Linear => &LINEAR,
        ElementOrder::Quadratic => &QUADRATIC,
    };
    cell.get_or_init(|| {
        let q = stiffness_quadrature(order);
        let linear = order == ElementOrder::Linear;
        Rule {
            weights: q.iter().map(|(_, w)| *w).collect(),
            derivatives: q.iter().map(|(p, _)| shape(order, *p).1).collect(),
            modes: if linear { q.iter().map(|(p, _)| mode_derivatives(*p)).collect() } else { vec![] },
            centroid: if linear { shape(order, CENTROID).1 } else { vec![] },
        }
    })
}

const CENTROID: [f64; 3] = [1.0 / 3.0, 1.0 / 3.0, 0.0];
/// Gradient sets integrated per element: the nodes and, for linear wedges, the incompatible modes.
const MAX_SETS: usize = MAX_NODES;

/// What the stiffness and the stresses of one element are made from: physical gradients of its shape
/// functions (then of its incompatible modes) and weight x det J at each point, and the element means of the
/// nodal gradients (the B-bar volumetric gradients of linear wedges).
struct Kinematics {
    grads: [[[f64; 3]; MAX_SETS]; MAX_POINTS],
    wdet: [f64; MAX_POINTS],
    points: usize,
    nodes: usize,
    modes: usize,
    gbar: [[f64; 3]; MAX_SETS],
    volume: f64,
    /// Inverse Jacobian at the centroid and the modes' mean parametric-to-physical gradients (linear only),
    /// to evaluate the modes away from the points.
    inv0: [[f64; 3]; 3],
    mode_mean: [[f64; 3]; MODES],
}

impl Kinematics {
    #[inline(always)]
    fn new(order: ElementOrder, coords: &[[f64; 3]]) -> Self {
        let n = coords.len().min(MAX_NODES);
        let rule = rule(order);
        let points = rule.weights.len().min(MAX_POINTS);
        let mut kin = Kinematics {
            grads: [[[0.0; 3]; MAX_SETS]; MAX_POINTS],
            wdet: [0.0; MAX_POINTS],
            points,
            nodes: n,
            modes: 0,
            gbar: [[0.0; 3]; MAX_SETS],
            volume: 0.0,
            inv0: [[0.0; 3]; 3],
            mode_mean: [[0.0; 3]; MODES],
        };
        for q in 0..points {
            let dn = &rule.derivatives[q];
            let (j, det) = jacobian(dn, coords);
            let inv = inverse(&j, det);
            for a in 0..n {
                kin.grads[q][a] = physical(dn[a], &inv);
            }
            kin.wdet[q] = det * rule.weights[q];
        }
        kin.volume = kin.wdet[..points].iter().sum();
        if order == ElementOrder::Linear {
            for a in 0..n {
                for q in 0..points {
                    for c in 0..3 {
                        kin.gbar[a][c] += kin.grads[q][a][c] * kin.wdet[q] / kin.volume;
                    }
                }
            }
            let (j0, det0) = jacobian(&rule.centroid, coords);
            kin.inv0 = inverse(&j0, det0);
            kin.modes = MODES.min(MAX_SETS - n);
            for q in 0..points {
                for m in 0..kin.modes {
                    let g = physical(rule.modes[q][m], &kin.inv0);
                    kin.grads[q][n + m] = g;
                    for c in 0..3 {
                        kin.mode_mean[m][c] += g[c] * kin.wdet[q] / kin.volume;
                    }
                }
            }
            for q in 0..points {
                for m in 0..kin.modes {
                    for c in 0..3 {
                        kin.grads[q][n + m][c] -= kin.mode_mean[m][c];
                    }
                }
            }
        }
        kin
    }

    fn bbar(&self) -> bool {
        self.modes > 0
    }

    /// Gradient of mode m at parametric point p (mean removed).
    fn mode_gradient(&self, m: usize, p: [f64; 3]) -> [f64; 3] {
        let g = physical(mode_derivatives(p)[m], &self.inv0);
        [g[0] - self.mode_mean[m][0], g[1] - self.mode_mean[m][1], g[2] - self.mode_mean[m][2]]
    }

    /// Stiffness blocks of sets a in `rows`, b in `cols` (b >= a where both ranges are the same) into `k`
    /// (row-major, leading dimension `ld`, set s at unknowns 3s..3s+3): the closed form of the module doc,
    /// B-bar for linear wedges (the modes carry no mean dilatation, so their volumetric gradient is zero).
    fn blocks_into(
        &self,
        lambda: f64,
        mu: f64,
        rows: std::ops::Range<usize>,
        cols: std::ops::Range<usize>,
        k: &mut [f64],
        ld: usize,
    ) {
        let kappa = lambda + 2.0 * mu / 3.0;
        let bbar = self.bbar();
        let vol_factor = if bbar { -(2.0 / 3.0) * mu } else { kappa - (2.0 / 3.0) * mu };
        let same = rows == cols;
        for a in rows {
            for b in cols.clone() {
                if same && b < a {
                    continue;
                }
                // m = sum over points of w g_a g_b^T; the block is mu m^T + vol_factor m + mu tr(m) I (plus the
                // B-bar volumetric part), so each point costs nine multiply-adds.
                let mut m = [[0.0f64; 3]; 3];
                for q in 0..self.points {
                    let (ga, gb, w) = (self.grads[q][a], self.grads[q][b], self.wdet[q]);
                    for (i, row) in m.iter_mut().enumerate() {
                        let wa = w * ga[i];
                        for (j, v) in row.iter_mut().enumerate() {
                            *v += wa * gb[j];
                        }
                    }
                }
                let trace = mu * (m[0][0] + m[1][1] + m[2][2]);
                for i in 0..3 {
                    for j in 0..3 {
                        let mut v = mu * m[j][i] + vol_factor * m[i][j];
                        if bbar {
                            // Volumetric part, constant over the element: kappa V gbar_a gbar_b^T.
                            v += kappa * self.volume * self.gbar[a][i] * self.gbar[b][j];
                        }
                        if i == j {
                            v += trace;
                        }
                        k[(3 * a + i) * ld + 3 * b + j] = v;
                        k[(3 * b + j) * ld + 3 * a + i] = v;
                    }
                }
            }
        }
    }
}

/// The incompatible modes of a linear wedge at its stiffness points, as the finite-strain wedge adds them
/// to its deformation gradient: each mode's physical gradient, mean removed and mapped with the centroid's
/// Jacobian, exactly as the linear kernel integrates them (so both agree at rest).
pub(crate) fn mode_point_gradients(coords: &[[f64; 3]]) -> [[[f64; 3]; MODES]; MAX_POINTS] {
    let kin = Kinematics::new(ElementOrder::Linear, coords);
    let mut out = [[[0.0; 3]; MODES]; MAX_POINTS];
    for (q, point) in out.iter_mut().enumerate().take(kin.points) {
        for (m, g) in point.iter_mut().enumerate().take(kin.modes) {
            *g = kin.grads[q][kin.nodes + m];
        }
    }
    out
}

/// The modes' gradients (mean removed) of a linear wedge at parametric point `p`.
pub(crate) fn mode_gradients_at(coords: &[[f64; 3]], p: [f64; 3]) -> [[f64; 3]; MODES] {
    let kin = Kinematics::new(ElementOrder::Linear, coords);
    let mut out = [[0.0; 3]; MODES];
    for (m, g) in out.iter_mut().enumerate().take(kin.modes) {
        *g = kin.mode_gradient(m, p);
    }
    out
}

#[inline(always)]
fn physical(d: [f64; 3], inv: &[[f64; 3]; 3]) -> [f64; 3] {
    // dN/dx_k = sum_c dN/dxi_c * dxi_c/dx_k, with dxi/dx = J^-1.
    let mut g = [0.0; 3];
    for (k, gk) in g.iter_mut().enumerate() {
        *gk = d[0] * inv[0][k] + d[1] * inv[1][k] + d[2] * inv[2][k];
    }
    g
}

/// Lower Cholesky factor of the modes' own stiffness (the trailing `MODE_UNKNOWNS` block of `k`, leading
/// dimension `ld`, from row `at`). A pivot that is not positive (a mode with no stiffness of its own, as in a
/// collapsed element) gets an infinite diagonal, which leaves that mode out.
fn mode_cholesky(k: &[f64], ld: usize, at: usize, ni: usize) -> [[f64; MODE_UNKNOWNS]; MODE_UNKNOWNS] {
    let mut l = [[0.0f64; MODE_UNKNOWNS]; MODE_UNKNOWNS];
    for i in 0..ni {
        for j in 0..=i {
            let mut s = k[(at + i) * ld + at + j];
            for p in 0..j {
                s -= l[i][p] * l[j][p];
            }
            if i == j {
                l[i][i] = if s > 0.0 && s.is_finite() { s.sqrt() } else { f64::INFINITY };
            } else {
                l[i][j] = s / l[j][j];
            }
        }
    }
    l
}

/// Forward substitution L y = r in place.
fn forward(l: &[[f64; MODE_UNKNOWNS]; MODE_UNKNOWNS], r: &mut [f64], ni: usize) {
    for i in 0..ni {
        let mut s = r[i];
        for p in 0..i {
            s -= l[i][p] * r[p];
        }
        r[i] = s / l[i][i];
    }
}

/// `stiffness` written into `k` (length (3n)^2, overwritten). Linear wedges get their incompatible modes
/// condensed out: K = Kcc - Kcm Kmm^-1 Kmc.
pub fn stiffness_into(order: ElementOrder, coords: &[[f64; 3]], lame: Lame, k: &mut [f64]) {
    let Lame { lambda, mu } = lame;
    if order == ElementOrder::Linear && coords.len() == 6 && k.len() >= LC * LC {
        // The kernel is dense small loops; compiled once more for the widest vector unit the CPU has (the
        // build targets baseline x86-64), it takes a third of the time.
        return pulp::Arch::new().dispatch(LinearKernel { coords, lambda, mu, k, stress: None });
    }
    let kin = Kinematics::new(order, coords);
    let n = kin.nodes;
    kin.blocks_into(lambda, mu, 0..n, 0..n, k, 3 * n);
}

/// Entries of a linear wedge's stress operator (`linear_stiffness_and_stress_into`): 6 stresses by 18
/// nodal displacements.
pub const LINEAR_STRESS_OPERATOR: usize = 6 * LC;

/// A linear wedge's stiffness, as `stiffness_into` gives it, and its centroid stress as a linear map of
/// its nodal displacements (`stress`, row-major 6 x 18, Voigt rows as `stress_at`): the incompatible modes'
/// recovery comes from the condensation's own factor, so the stress of a solution costs 108 products per
/// element instead of integrating the element again. False (nothing written) unless `coords` is a 6-node
/// wedge and the slices are long enough.
pub fn linear_stiffness_and_stress_into(coords: &[[f64; 3]], lame: Lame, k: &mut [f64], stress: &mut [f64]) -> bool {
    if coords.len() != 6 || k.len() < LC * LC || stress.len() < LINEAR_STRESS_OPERATOR {
        return false;
    }
    let Lame { lambda, mu } = lame;
    pulp::Arch::new().dispatch(LinearKernel { coords, lambda, mu, k, stress: Some(stress) });
    true
}

struct LinearKernel<'a> {
    coords: &'a [[f64; 3]],
    lambda: f64,
    mu: f64,
    k: &'a mut [f64],
    stress: Option<&'a mut [f64]>,
}

impl pulp::WithSimd for LinearKernel<'_> {
    type Output = ();
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _: S) {
        linear_into(self.coords, self.lambda, self.mu, self.k, self.stress)
    }
}

/// Unknowns of a linear wedge: its nodes', then its modes'.
const LC: usize = 18;
const LN: usize = LC + MODE_UNKNOWNS;
/// Row lengths padded to whole 256-bit vectors.
const LCP: usize = 20;
const LNP: usize = 32;

/// The linear wedge with its modes condensed out, written for the compiler to vectorise: the point sums of
/// gradient products as one Gram matrix over all 30 unknowns, then the closed form per 3 x 3 block, then
/// the condensation by a 12 x 12 Cholesky factor.
#[inline(always)]
fn linear_into(coords: &[[f64; 3]], lambda: f64, mu: f64, k: &mut [f64], stress: Option<&mut [f64]>) {
    let kin = Kinematics::new(ElementOrder::Linear, coords);
    let kappa = lambda + 2.0 * mu / 3.0;
    let vol_factor = -(2.0 / 3.0) * mu;
    let sets = LN / 3;
    // g[q][3s + c]: gradient component c of set s at point q; rows padded to whole vectors.
    let mut g = [[0.0f64; LNP]; 6];
    for (q, gq) in g.iter_mut().enumerate().take(kin.points) {
        for s in 0..sets {
            gq[3 * s..3 * s + 3].copy_from_slice(&kin.grads[q][s]);
        }
    }
    let mut m = [[0.0f64; LNP]; LN];
    for (q, gq) in g.iter().enumerate().take(kin.points) {
        for (r, row) in m.iter_mut().enumerate() {
            let wr = kin.wdet[q] * gq[r];
            for (v, gc) in row.iter_mut().zip(gq) {
                *v += wr * gc;
            }
        }
    }
    // The closed form in place, blocks (a, b) and (b, a) together (each needs the other's transpose).
    let kv = kappa * kin.volume;
    let gb = |s: usize, i: usize| kin.gbar[s][i];
    for a in 0..sets {
        for b in a..sets {
            let mut ab = [[0.0f64; 3]; 3];
            let mut ba = [[0.0f64; 3]; 3];
            for i in 0..3 {
                for j in 0..3 {
                    ab[i][j] = m[3 * a + i][3 * b + j];
                    ba[i][j] = m[3 * b + i][3 * a + j];
                }
            }
            let tr_ab = mu * (ab[0][0] + ab[1][1] + ab[2][2]);
            let tr_ba = mu * (ba[0][0] + ba[1][1] + ba[2][2]);
            for i in 0..3 {
                for j in 0..3 {
                    let mut vab = mu * ba[i][j] + vol_factor * ab[i][j] + kv * gb(a, i) * gb(b, j);
                    let mut vba = mu * ab[i][j] + vol_factor * ba[i][j] + kv * gb(b, i) * gb(a, j);
                    if i == j {
                        vab += tr_ab;
                        vba += tr_ba;
                    }
                    m[3 * a + i][3 * b + j] = vab;
                    m[3 * b + i][3 * a + j] = vba;
                }
            }
        }
    }
    let full = &m;
    // Kmm = L L^T; Y = L^-1 Kmc row by row; K = Kcc - Y^T Y.
    // (Reciprocals of the pivots: a division per entry would be a long dependent chain.)
    let mut l = [[0.0f64; MODE_UNKNOWNS]; MODE_UNKNOWNS];
    let mut pivot_inv = [0.0f64; MODE_UNKNOWNS];
    let mut y = [[0.0f64; LCP]; MODE_UNKNOWNS];
    for i in 0..MODE_UNKNOWNS {
        for j in 0..=i {
            let mut s = full[LC + i][LC + j];
            for p in 0..j {
                s -= l[i][p] * l[j][p];
            }
            if i == j {
                // A pivot that is not positive (a mode without stiffness of its own, as in a collapsed
                // element) leaves that mode out.
                pivot_inv[i] = if s > 0.0 && s.is_finite() { 1.0 / s.sqrt() } else { 0.0 };
                l[i][i] = s.max(0.0).sqrt();
            } else {
                l[i][j] = s * pivot_inv[j];
            }
        }
        let mut row = [0.0f64; LCP];
        row[..LC].copy_from_slice(&full[LC + i][..LC]);
        for p in 0..i {
            let lp = l[i][p];
            for (v, yp) in row.iter_mut().zip(&y[p]) {
                *v -= lp * yp;
            }
        }
        let inv = pivot_inv[i];
        for (v, r) in y[i].iter_mut().zip(&row) {
            *v = r * inv;
        }
    }
    for (r, out) in k.chunks_exact_mut(LC).take(LC).enumerate() {
        let mut row = [0.0f64; LCP];
        row[..LC].copy_from_slice(&full[r][..LC]);
        for yi in &y {
            let s = yi[r];
            for (v, yc) in row.iter_mut().zip(yi) {
                *v -= s * yc;
            }
        }
        out.copy_from_slice(&row[..LC]);
    }
    if let Some(stress) = stress {
        linear_stress_operator(&kin, &l, &pivot_inv, &y, kappa, mu, stress);
    }
}

/// The centroid stress of a linear wedge as a 6 x 18 map of its nodal displacements (row-major into
/// `out`), from the condensation's factor (Kmm = L L^T, Y = L^-1 Kmc): the modes' amplitudes are
/// alpha = -L^-T Y u, so with N the nodes' stress per unit displacement and M the modes' per unit amplitude
/// the map is N - (M L^-T) Y; M L^-T takes 6 substitutions, not the 18 that L^-T Y would.
#[inline(always)]
fn linear_stress_operator(
    kin: &Kinematics,
    l: &[[f64; MODE_UNKNOWNS]; MODE_UNKNOWNS],
    pivot_inv: &[f64; MODE_UNKNOWNS],
    y: &[[f64; LCP]; MODE_UNKNOWNS],
    kappa: f64,
    mu: f64,
    out: &mut [f64],
) {
    let rule = rule(ElementOrder::Linear);
    let mut map = [[0.0f64; LCP]; 6];
    let mut modal = [[0.0f64; MODE_UNKNOWNS]; 6];
    for a in 0..6 {
        let g = physical(rule.centroid[a], &kin.inv0);
        for i in 0..3 {
            let s = unit_deviatoric_stress(i, g, mu);
            for r in 0..6 {
                map[r][3 * a + i] = s[r] + if r < 3 { kappa * kin.gbar[a][i] } else { 0.0 };
            }
        }
    }
    for m in 0..MODES {
        let g = kin.mode_gradient(m, CENTROID);
        for j in 0..3 {
            let s = unit_deviatoric_stress(j, g, mu);
            for r in 0..6 {
                modal[r][3 * m + j] = s[r];
            }
        }
    }
    for (row, w) in map.iter_mut().zip(modal.iter_mut()) {
        // w L^T = M's row, by forward substitution; then the row minus w Y.
        forward_scaled(l, pivot_inv, w);
        for (wi, yi) in w.iter().zip(y) {
            for (v, yc) in row.iter_mut().zip(yi) {
                *v -= wi * yc;
            }
        }
    }
    for (r, row) in map.iter().enumerate() {
        out[r * LC..(r + 1) * LC].copy_from_slice(&row[..LC]);
    }
}

/// Solve L x = r in place with the reciprocal pivots of `linear_into` (0 for a mode left out).
#[inline(always)]
fn forward_scaled(
    l: &[[f64; MODE_UNKNOWNS]; MODE_UNKNOWNS],
    pivot_inv: &[f64; MODE_UNKNOWNS],
    r: &mut [f64; MODE_UNKNOWNS],
) {
    for i in 0..MODE_UNKNOWNS {
        let mut s = r[i];
        for p in 0..i {
            s -= l[i][p] * r[p];
        }
        r[i] = s * pivot_inv[i];
    }
}

/// Deviatoric stress (Voigt, as `stress_at`) of the displacement gradient e_i g^T: 2 mu dev(sym).
#[inline(always)]
fn unit_deviatoric_stress(i: usize, g: [f64; 3], mu: f64) -> [f64; 6] {
    let mut h = [[0.0f64; 3]; 3];
    h[i] = g;
    let s = deviatoric_stress(&h, mu);
    [s[0][0], s[1][1], s[2][2], s[0][1], s[1][2], s[0][2]]
}

/// The compatible stiffness of a linear wedge (B-bar, no incompatible modes), kept to show what the modes
/// buy (`tests/fem_analytic.rs`).
pub fn stiffness_without_modes(coords: &[[f64; 3]], lame: Lame) -> Vec<f64> {
    let kin = Kinematics::new(ElementOrder::Linear, coords);
    let n = kin.nodes;
    let mut k = vec![0.0; 9 * n * n];
    kin.blocks_into(lame.lambda, lame.mu, 0..n, 0..n, &mut k, 3 * n);
    k
}

/// Inverse of a 3 x 3 matrix with determinant `det` (one division: nine would be a long latency chain in
/// the element loops).
#[inline(always)]
pub(super) fn inverse(j: &[[f64; 3]; 3], det: f64) -> [[f64; 3]; 3] {
    let r = 1.0 / det;
    [
        [
            (j[1][1] * j[2][2] - j[1][2] * j[2][1]) * r,
            (j[0][2] * j[2][1] - j[0][1] * j[2][2]) * r,
            (j[0][1] * j[1][2] - j[0][2] * j[1][1]) * r,
        ],
        [
            (j[1][2] * j[2][0] - j[1][0] * j[2][2]) * r,
            (j[0][0] * j[2][2] - j[0][2] * j[2][0]) * r,
            (j[0][2] * j[1][0] - j[0][0] * j[1][2]) * r,
        ],
        [
            (j[1][0] * j[2][1] - j[1][1] * j[2][0]) * r,
            (j[0][1] * j[2][0] - j[0][0] * j[2][1]) * r,
            (j[0][0] * j[1][1] - j[0][1] * j[1][0]) * r,
        ],
    ]
}

/// The stiffness of an element of a linear anisotropic law whose elasticity matrix in the global frame is
/// `d` (the lamellar law rotated into the element's frame, `fem::lamellar`), with the same kinematics as
/// the isotropic closed form: for linear wedges B-bar (each node's volumetric strain its element mean) and
/// the incompatible modes (no volumetric strain of their own) condensed out, for quadratic wedges plain
/// B, each as B-bar^T D B-bar at the stiffness points. For a 6-node wedge `stress` (if given) receives its
/// centroid stress operator, as `linear_stiffness_and_stress_into` gives it. An isotropic `d` gives the
/// closed form's matrices (the tests hold the two together).
pub fn anisotropic_into(
    order: ElementOrder,
    coords: &[[f64; 3]],
    d: &Tangent,
    k: &mut [f64],
    stress: Option<&mut [f64]>,
) {
    // Compiled once more for the widest vector unit the CPU has, as the closed form is.
    pulp::Arch::new().dispatch(AnisotropicKernel { order, coords, d, k, stress })
}

struct AnisotropicKernel<'a> {
    order: ElementOrder,
    coords: &'a [[f64; 3]],
    d: &'a Tangent,
    k: &'a mut [f64],
    stress: Option<&'a mut [f64]>,
}

impl pulp::WithSimd for AnisotropicKernel<'_> {
    type Output = ();
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _: S) {
        anisotropic(self.order, self.coords, self.d, self.k, self.stress)
    }
}

#[inline(always)]
fn anisotropic(order: ElementOrder, coords: &[[f64; 3]], d: &Tangent, k: &mut [f64], stress: Option<&mut [f64]>) {
    let kin = Kinematics::new(order, coords);
    let (n, modes) = (kin.nodes, kin.modes);
    let sets = n + modes;
    let (nc, na) = (3 * n, 3 * sets);
    // The strain rows of set s: its gradient's, with the volumetric part replaced by `gv`'s where B-bar.
    let bbar = |g: [f64; 3], gv: [f64; 3]| -> SMatrix<f64, 6, 3> {
        let mut b = b_block(g);
        if kin.bbar() {
            for r in 0..3 {
                for c in 0..3 {
                    b[(r, c)] += (gv[c] - g[c]) / 3.0;
                }
            }
        }
        b
    };
    let volumetric = |s: usize| if s < n { kin.gbar[s] } else { [0.0; 3] };
    // Row-major over all sets' unknowns, upper triangle of blocks summed, then mirrored.
    let mut full = [0.0f64; (3 * MAX_SETS) * (3 * MAX_SETS)];
    let mut b = [SMatrix::<f64, 6, 3>::zeros(); MAX_SETS];
    let mut db = [SMatrix::<f64, 6, 3>::zeros(); MAX_SETS];
    for q in 0..kin.points {
        for s in 0..sets {
            b[s] = bbar(kin.grads[q][s], volumetric(s));
            db[s] = d * b[s] * kin.wdet[q];
        }
        for a in 0..sets {
            let bta = b[a].transpose();
            for c in a..sets {
                let block = bta * db[c];
                for i in 0..3 {
                    let row = &mut full[(3 * a + i) * na + 3 * c..(3 * a + i) * na + 3 * c + 3];
                    for (j, v) in row.iter_mut().enumerate() {
                        *v += block[(i, j)];
                    }
                }
            }
        }
    }
    for i in 0..na {
        for j in 0..i {
            full[i * na + j] = full[j * na + i];
        }
    }
    // The modes' amplitudes at equilibrium: alpha = -Kmm^-1 Kmc u, so K = Kcc - Kcm Kmm^-1 Kmc. Kmm is
    // positive definite for a positive definite D (the law's check) and an element that is not inverted
    // (the mesh's quality check); without a factor the element would be the compatible one.
    let nm = na - nc;
    // Only 6-node wedges have modes: 12 amplitudes against 18 nodal unknowns.
    let recovery = (modes == MODES && n == 6)
        .then(|| {
            let kmm = SMatrix::<f64, MODE_UNKNOWNS, MODE_UNKNOWNS>::from_fn(|i, j| full[(nc + i) * na + nc + j]);
            let kmc = SMatrix::<f64, MODE_UNKNOWNS, LC>::from_fn(|i, j| full[(nc + i) * na + j]);
            kmm.cholesky().map(|c| c.solve(&kmc))
        })
        .flatten();
    for i in 0..nc {
        for j in 0..nc {
            let mut v = full[i * na + j];
            if let Some(x) = &recovery {
                for m in 0..nm {
                    v -= full[i * na + nc + m] * x[(m, j)];
                }
            }
            k[i * nc + j] = v;
        }
    }
    for i in 0..nc {
        for j in 0..i {
            let v = 0.5 * (k[i * nc + j] + k[j * nc + i]);
            k[i * nc + j] = v;
            k[j * nc + i] = v;
        }
    }
    let Some(stress) = stress.filter(|s| order == ElementOrder::Linear && n == 6 && s.len() >= LINEAR_STRESS_OPERATOR)
    else {
        return;
    };
    // The centroid's strain rows: the nodes' gradients there and the modes' (mean removed), then
    // sigma = D (B_c - B_m Kmm^-1 Kmc) u.
    let centroid = &rule(order).centroid;
    let mut op = nalgebra::DMatrix::<f64>::zeros(6, nc);
    for a in 0..n {
        let ba = d * bbar(physical(centroid[a], &kin.inv0), kin.gbar[a]);
        op.view_mut((0, 3 * a), (6, 3)).copy_from(&ba);
    }
    if let Some(x) = &recovery {
        for m in 0..modes {
            let bm = d * bbar(kin.mode_gradient(m, CENTROID), [0.0; 3]);
            op -= bm * x.view((3 * m, 0), (3, nc));
        }
    }
    for r in 0..6 {
        for c in 0..nc {
            stress[r * nc + c] = op[(r, c)];
        }
    }
}

/// The textbook B^T D B element stiffness (no B-bar), kept to check the closed form against.
pub fn stiffness_btdb(order: ElementOrder, coords: &[[f64; 3]], d: &Tangent) -> Vec<f64> {
    let n = coords.len();
    let ndof = 3 * n;
    let mut k = vec![0.0; ndof * ndof];
    for (p, w) in stiffness_quadrature(order) {
        let (g, det) = gradients(order, p, coords);
        let blocks: Vec<SMatrix<f64, 6, 3>> = g.iter().map(|ga| b_block(*ga)).collect();
        for a in 0..n {
            let btd = blocks[a].transpose() * d;
            for b in 0..n {
                let kab = btd * blocks[b] * (det * w);
                for i in 0..3 {
                    for j in 0..3 {
                        k[(3 * a + i) * ndof + 3 * b + j] += kab[(i, j)];
                    }
                }
            }
        }
    }
    k
}

/// Stress (Voigt) at parametric point p from nodal displacements. For linear wedges, as the element's
/// energy has it: the incompatible modes recovered from the element's displacements
/// (alpha = -Kmm^-1 Kmc u) and the volumetric strain the element mean (B-bar), which needs a linear
/// isotropic law (None for any other); for quadratic wedges, the law's stress at the point's strain.
pub fn stress_at(
    order: ElementOrder,
    p: [f64; 3],
    coords: &[[f64; 3]],
    u: &[[f64; 3]],
    law: &dyn MaterialLaw,
) -> Option<Voigt> {
    if order == ElementOrder::Linear {
        let Lame { lambda, mu } = law.isotropic_lame()?;
        return Some(Voigt::from(pulp::Arch::new().dispatch(LinearStress { p, coords, u, lambda, mu })));
    }
    let (g, _) = gradients(order, p, coords);
    let mut h = [[0.0f64; 3]; 3];
    for (ga, ua) in g.iter().zip(u) {
        add_outer(&mut h, *ua, *ga);
    }
    Some(law.stress(&Voigt::from(voigt(&h))))
}

struct LinearStress<'a> {
    p: [f64; 3],
    coords: &'a [[f64; 3]],
    u: &'a [[f64; 3]],
    lambda: f64,
    mu: f64,
}

impl pulp::WithSimd for LinearStress<'_> {
    type Output = [f64; 6];
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _: S) -> [f64; 6] {
        linear_stress(self.p, self.coords, self.u, self.lambda, self.mu)
    }
}

#[inline(always)]
fn linear_stress(p: [f64; 3], coords: &[[f64; 3]], u: &[[f64; 3]], lambda: f64, mu: f64) -> [f64; 6] {
    let order = ElementOrder::Linear;
    let rule = rule(order);
    let centroid;
    let dn = if p == CENTROID {
        &rule.centroid
    } else {
        centroid = shape(order, p).1;
        &centroid
    };
    let (j, det) = jacobian(dn, coords);
    let inv = inverse(&j, det);
    let mut h = [[0.0f64; 3]; 3];
    for (d, ua) in dn.iter().zip(u) {
        add_outer(&mut h, *ua, physical(*d, &inv));
    }
    let kappa = lambda + 2.0 * mu / 3.0;
    let kin = Kinematics::new(order, coords);
    let (n, ni) = (kin.nodes, 3 * kin.modes);
    // Kmc u = sum over points of w G_m^T sigma_dev(compatible strain): the modes see only the deviatoric
    // stress, their mean dilatation being zero.
    let mut r = [0.0f64; MODE_UNKNOWNS];
    for q in 0..kin.points {
        let mut hq = [[0.0f64; 3]; 3];
        for (a, ua) in u.iter().enumerate().take(n) {
            add_outer(&mut hq, *ua, kin.grads[q][a]);
        }
        let sdev = deviatoric_stress(&hq, mu);
        for m in 0..kin.modes {
            let gm = kin.grads[q][n + m];
            for i in 0..3 {
                r[3 * m + i] += kin.wdet[q] * (0..3).map(|j| sdev[i][j] * gm[j]).sum::<f64>();
            }
        }
    }
    const LD: usize = 3 * (6 + MODES);
    if n + kin.modes > 6 + MODES {
        return [0.0; 6];
    }
    let mut full = [0.0f64; LD * LD];
    kin.blocks_into(lambda, mu, n..n + kin.modes, n..n + kin.modes, &mut full, LD);
    let l = mode_cholesky(&full, LD, 3 * n, ni);
    // alpha = -L^-T L^-1 r.
    forward(&l, &mut r, ni);
    for i in (0..ni).rev() {
        let mut s = r[i];
        for p in i + 1..ni {
            s -= l[p][i] * r[p];
        }
        r[i] = s / l[i][i];
    }
    for m in 0..kin.modes {
        let alpha = [-r[3 * m], -r[3 * m + 1], -r[3 * m + 2]];
        add_outer(&mut h, alpha, kin.mode_gradient(m, p));
    }
    let mut sigma = deviatoric_stress(&h, mu);
    let dilatation: f64 = (0..n).map(|a| (0..3).map(|c| kin.gbar[a][c] * u[a][c]).sum::<f64>()).sum();
    for (i, row) in sigma.iter_mut().enumerate() {
        row[i] += kappa * dilatation;
    }
    [sigma[0][0], sigma[1][1], sigma[2][2], sigma[0][1], sigma[1][2], sigma[0][2]]
}

/// h += u g^T (displacement gradient of one node or mode).
#[inline(always)]
fn add_outer(h: &mut [[f64; 3]; 3], u: [f64; 3], g: [f64; 3]) {
    for i in 0..3 {
        for j in 0..3 {
            h[i][j] += u[i] * g[j];
        }
    }
}

/// Engineering strain (Voigt, the order of `b_block`) of a displacement gradient.
fn voigt(h: &[[f64; 3]; 3]) -> [f64; 6] {
    [h[0][0], h[1][1], h[2][2], h[0][1] + h[1][0], h[1][2] + h[2][1], h[0][2] + h[2][0]]
}

/// 2 mu dev(sym h).
#[inline(always)]
fn deviatoric_stress(h: &[[f64; 3]; 3], mu: f64) -> [[f64; 3]; 3] {
    let tr = (h[0][0] + h[1][1] + h[2][2]) / 3.0;
    let mut s = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            s[i][j] = mu * (h[i][j] + h[j][i]);
        }
        s[i][i] -= 2.0 * mu * tr;
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fem::material::{LinearElastic, NO_STRAIN};

    fn law(e: f64, nu: f64) -> (LinearElastic, Lame, Tangent) {
        let law = LinearElastic::new(e, nu);
        (law, law.isotropic_lame().expect("isotropic"), law.tangent(&NO_STRAIN))
    }
    use crate::mesh::wedge::node_coordinates;

    fn distorted(order: ElementOrder) -> Vec<[f64; 3]> {
        node_coordinates(order)
            .iter()
            .map(|p| {
                [p[0] * 0.9 + 0.1 * p[1] + 0.02 * p[2], p[1] * 1.1 - 0.05 * p[0], 0.15 * p[2] + 0.03 * p[0] * p[1]]
            })
            .collect()
    }

    #[test]
    fn closed_form_matches_btdb_for_quadratic_wedges() {
        let (_, lame, d) = law(3.0, 0.45);
        let c = distorted(ElementOrder::Quadratic);
        let (a, b) = (stiffness(ElementOrder::Quadratic, &c, lame), stiffness_btdb(ElementOrder::Quadratic, &c, &d));
        let scale = b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for (x, y) in a.iter().zip(&b) {
            assert!((x - y).abs() < 1e-12 * scale, "{x} vs {y}");
        }
    }

    /// The anisotropic kernel with an isotropic D is the closed form, stiffness and (linear wedges) the
    /// centroid stress operator, entry by entry: the same B-bar and modes, integrated the long way.
    #[test]
    fn the_anisotropic_kernel_with_an_isotropic_law_is_the_closed_form() {
        let (_, lame, d) = law(3.0, 0.45);
        for order in [ElementOrder::Linear, ElementOrder::Quadratic] {
            let c = distorted(order);
            let n = 3 * c.len();
            let closed = stiffness(order, &c, lame);
            let mut general = vec![0.0; n * n];
            let mut op = vec![0.0; LINEAR_STRESS_OPERATOR];
            anisotropic_into(order, &c, &d, &mut general, Some(&mut op));
            let scale = closed.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            for (i, (x, y)) in closed.iter().zip(&general).enumerate() {
                assert!((x - y).abs() < 1e-11 * scale, "{order:?} entry {i}: {x} vs {y}");
            }
            if order == ElementOrder::Linear {
                let (mut k, mut want) = (vec![0.0; LC * LC], vec![0.0; LINEAR_STRESS_OPERATOR]);
                assert!(linear_stiffness_and_stress_into(&c, lame, &mut k, &mut want));
                let scale = want.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                for (i, (x, y)) in want.iter().zip(&op).enumerate() {
                    assert!((x - y).abs() < 1e-11 * scale, "stress operator entry {i}: {x} vs {y}");
                }
            }
        }
    }

    #[test]
    fn stiffness_is_symmetric_with_rigid_body_null_space() {
        let (_, lame, _) = law(3.0, 0.49);
        for order in [ElementOrder::Linear, ElementOrder::Quadratic] {
            let c = distorted(order);
            let k = stiffness(order, &c, lame);
            let n = 3 * c.len();
            let scale = k.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            for i in 0..n {
                for j in 0..n {
                    assert!((k[i * n + j] - k[j * n + i]).abs() < 1e-12 * scale);
                }
            }
            // The three translations and the three infinitesimal rotations produce no forces.
            let modes: Vec<Vec<f64>> = vec![
                c.iter().flat_map(|_| [1.0, 0.0, 0.0]).collect(),
                c.iter().flat_map(|_| [0.0, 1.0, 0.0]).collect(),
                c.iter().flat_map(|_| [0.0, 0.0, 1.0]).collect(),
                c.iter().flat_map(|x| [-x[1], x[0], 0.0]).collect(),
                c.iter().flat_map(|x| [x[2], 0.0, -x[0]]).collect(),
                c.iter().flat_map(|x| [0.0, -x[2], x[1]]).collect(),
            ];
            for m in modes {
                for i in 0..n {
                    let f: f64 = (0..n).map(|j| k[i * n + j] * m[j]).sum();
                    assert!(f.abs() < 1e-10 * scale, "{order:?}: rigid mode force {f}");
                }
            }
        }
    }

    /// The condensation written for speed (`linear_into`) against the textbook one: the full element matrix
    /// over nodes and modes from the closed form, the modes eliminated by Gauss.
    #[test]
    fn condensed_linear_wedge_matches_plain_elimination() {
        let Lame { lambda, mu } = law(3.0, 0.45).1;
        let c = distorted(ElementOrder::Linear);
        let kin = Kinematics::new(ElementOrder::Linear, &c);
        assert_eq!(kin.modes, MODES);
        let mut full = vec![0.0; LN * LN];
        kin.blocks_into(lambda, mu, 0..LN / 3, 0..LN / 3, &mut full, LN);
        for p in (LC..LN).rev() {
            let pivot = full[p * LN + p];
            assert!(pivot > 0.0);
            for r in 0..p {
                let f = full[r * LN + p] / pivot;
                for cc in 0..p {
                    full[r * LN + cc] -= f * full[p * LN + cc];
                }
            }
        }
        let k = stiffness(ElementOrder::Linear, &c, law(3.0, 0.45).1);
        let scale = k.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for r in 0..LC {
            for cc in 0..LC {
                let (x, y) = (k[r * LC + cc], full[r * LN + cc]);
                assert!((x - y).abs() < 1e-12 * scale, "({r}, {cc}): {x} vs {y}");
            }
        }
        // The modes soften the element and never stiffen it: K_without - K is positive semidefinite, and
        // not zero.
        let plain = stiffness_without_modes(&c, law(3.0, 0.45).1);
        let diff: Vec<f64> = plain.iter().zip(&k).map(|(a, b)| a - b).collect();
        let trace: f64 = (0..LC).map(|i| diff[i * LC + i]).sum();
        assert!(trace > 1e-3 * scale, "the modes change nothing: trace {trace}");
        for i in 0..LC {
            assert!(diff[i * LC + i] > -1e-12 * scale, "diagonal {i} stiffened: {}", diff[i * LC + i]);
        }
    }

    /// Taylor's correction at the level of one distorted element: under any linear displacement field the
    /// modes stay at rest, so the element's forces are those without modes (constant strain is exact).
    #[test]
    fn modes_stay_at_rest_under_constant_strain() {
        let (law, lame, d) = law(3.0, 0.49);
        let c = distorted(ElementOrder::Linear);
        let (k, plain) = (stiffness(ElementOrder::Linear, &c, lame), stiffness_without_modes(&c, lame));
        let a = [[1e-3, 2e-3, -1e-3], [0.5e-3, -1e-3, 3e-3], [2e-3, 1e-3, 1.5e-3]];
        let u: Vec<f64> =
            c.iter().flat_map(|x| (0..3).map(move |i| (0..3).map(|j| a[i][j] * x[j]).sum::<f64>())).collect();
        let f = |m: &[f64], i: usize| (0..LC).map(|j| m[i * LC + j] * u[j]).sum::<f64>();
        let scale = (0..LC).map(|i| f(&plain, i).abs()).fold(0.0, f64::max);
        assert!(scale > 0.0);
        for i in 0..LC {
            assert!((f(&k, i) - f(&plain, i)).abs() < 1e-10 * scale, "unknown {i}: {} vs {}", f(&k, i), f(&plain, i));
        }
        // And the recovered stress is the constant stress of that strain (B-bar: the mean dilatation).
        let ue: Vec<[f64; 3]> = u.chunks(3).map(|v| [v[0], v[1], v[2]]).collect();
        let s = stress_at(ElementOrder::Linear, [0.2, 0.3, -0.4], &c, &ue, &law).expect("isotropic");
        let eps = [a[0][0], a[1][1], a[2][2], a[0][1] + a[1][0], a[1][2] + a[2][1], a[0][2] + a[2][0]];
        for r in 0..6 {
            let exact: f64 = (0..6).map(|cc| d[(r, cc)] * eps[cc]).sum();
            assert!((s[r] - exact).abs() < 1e-9, "stress {r}: {} vs {exact}", s[r]);
        }
    }

    /// The stress operator stored with a linear wedge's stiffness gives `stress_at`'s centroid stress for
    /// any displacement (including bending, which engages the modes), and its stiffness is
    /// `stiffness_into`'s exactly. (Leaving the modes out of the operator fails this test.)
    #[test]
    fn linear_stress_operator_matches_stress_at() {
        let (law, lame, _) = law(3.0, 0.45);
        // Tapered and skewed, so det J varies and the modes' gradients at the centroid are not zero.
        let c = vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.1, 0.05],
            [0.1, 0.9, -0.05],
            [-0.2, -0.1, 0.5],
            [1.6, 0.0, 0.6],
            [0.0, 1.5, 0.4],
        ];
        let (mut k, mut op) = (vec![0.0; LC * LC], vec![0.0; LINEAR_STRESS_OPERATOR]);
        assert!(linear_stiffness_and_stress_into(&c, lame, &mut k, &mut op));
        let mut plain = vec![0.0; LC * LC];
        stiffness_into(ElementOrder::Linear, &c, lame, &mut plain);
        assert_eq!(k, plain);
        assert!(!linear_stiffness_and_stress_into(&c[..5], lame, &mut k, &mut op), "a 5-node element refused");
        for case in 0..4 {
            let u: Vec<[f64; 3]> = c
                .iter()
                .enumerate()
                .map(|(a, x)| {
                    let t = (a * 7 + case * 3) as f64;
                    [1e-3 * (t.sin() + x[2] * x[0]), 1e-3 * (0.5 * t).cos() * x[2], 1e-3 * (x[0] * x[0] - x[1])]
                })
                .collect();
            let direct = stress_at(ElementOrder::Linear, CENTROID, &c, &u, &law).expect("isotropic");
            let flat: Vec<f64> = u.iter().flatten().copied().collect();
            let scale = direct.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            assert!(scale > 0.0);
            for r in 0..6 {
                let mapped: f64 = (0..LC).map(|j| op[r * LC + j] * flat[j]).sum();
                assert!(
                    (mapped - direct[r]).abs() <= 1e-12 * scale,
                    "case {case} stress {r}: {mapped} vs {}",
                    direct[r]
                );
            }
        }
    }
}
