//! Finite-strain hyperelastic laws: the second Piola-Kirchhoff stress S and the material tangent
//! dS/dE (E the Green-Lagrange strain) of five strain energies, each split into an isochoric part in the
//! invariants of C̄ = J^(-2/3) C and a volumetric part U(J):
//!
//! - neo-Hookean: W = C10 (Ī1 - 3) + K/2 (J - 1)^2 (CalculiX's `NEO HOOKE`, C10 = mu/2, D1 = 2/K);
//! - Mooney-Rivlin: W = C10 (Ī1 - 3) + C01 (Ī2 - 3) + K/2 (J - 1)^2 (CalculiX's `MOONEY-RIVLIN`);
//! - exponential (the seed's Hart-Smith-type law): W = G ∫_3^Ī1 exp(k1 (s - 3)^2) ds + 3 G k2 ln(Ī2/3) +
//!   K/2 (ln J)^2;
//! - Demiray: W = mu / (2 gamma) [exp(gamma (Ī1 - 3)) - 1] + K/2 (ln J)^2;
//! - Holzapfel-Gasser-Ogden: W = C10 (Ī1 - 3) + sum over two families k1/(2 k2) [exp(k2 <E_i>^2) - 1] +
//!   K/2 (J - 1)^2, E_i = kappa (Ī1 - 3) + (1 - 3 kappa)(Ī4_i - 1), <.> the Macaulay bracket (fibres carry
//!   no compression), Ī4_i = J^(-2/3) a_i . C a_i.
//!
//! Every law gives the first and second derivatives of its isochoric energy in (Ī1, Ī2, Ī4, Ī6) and of U in
//! J; one chain rule (`response`) turns them into S and the tangent, so a law is a few lines and the tensor
//! algebra is written (and tested) once.

use nalgebra::{Matrix3, Vector3};

use super::material::{Lame, MaterialLaw, Tangent, Voigt};

/// The isochoric invariants a law may depend on: Ī1, Ī2 and the fibre invariants Ī4, Ī6.
pub const INVARIANTS: usize = 4;

/// First and second derivatives of an energy in the isochoric invariants (Ī1, Ī2, Ī4, Ī6).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Derivatives {
    pub first: [f64; INVARIANTS],
    pub second: [[f64; INVARIANTS]; INVARIANTS],
}

/// The two fibre directions at a point, unit vectors in the reference configuration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fibres(pub [Vector3<f64>; 2]);

impl Default for Fibres {
    /// Nasal-temporal (x) and superior-inferior (y), the central cornea's directions.
    fn default() -> Self {
        Fibres([Vector3::x(), Vector3::y()])
    }
}

/// A hyperelastic energy W = W̄(Ī1, Ī2, Ī4, Ī6) + U(J).
pub trait Hyperelastic: Send + Sync + std::fmt::Debug {
    /// W̄ at the invariants (for the energy norm and the tests).
    fn isochoric_energy(&self, invariants: &[f64; INVARIANTS]) -> f64;
    /// Derivatives of W̄ at the invariants.
    fn isochoric(&self, invariants: &[f64; INVARIANTS]) -> Derivatives;
    /// U(J), U'(J), U''(J).
    fn volumetric(&self, j: f64) -> [f64; 3];
    /// Whether the energy reads the fibre invariants (the element kernels then look up the directions).
    fn has_fibres(&self) -> bool {
        false
    }
    /// Shear and bulk moduli at zero strain, the constants of the linear law it reduces to (fibres left out).
    fn small_strain_moduli(&self) -> (f64, f64);
}

/// The invariants and their derivatives in C: what `response` builds S and the tangent from.
struct Kinematics {
    c_inv: Matrix3<f64>,
    j: f64,
    /// Ī1, Ī2, Ī4, Ī6.
    bar: [f64; INVARIANTS],
    /// dI/dC of I1, I2, I3, I4, I6 (tensor components in Voigt order).
    d: [Voigt; 5],
    /// Ī in the invariants of C: first derivatives [Ī][I], second [Ī][I][I].
    dbar: [[f64; 5]; INVARIANTS],
    ddbar: [[[f64; 5]; 5]; INVARIANTS],
}

fn voigt(t: &Matrix3<f64>) -> Voigt {
    Voigt::new(t[(0, 0)], t[(1, 1)], t[(2, 2)], t[(0, 1)], t[(1, 2)], t[(2, 0)])
}

/// Voigt index pairs (i, j).
const PAIRS: [(usize, usize); 6] = [(0, 0), (1, 1), (2, 2), (0, 1), (1, 2), (2, 0)];

/// The right Cauchy-Green tensor of a Green-Lagrange strain in Voigt form (engineering shears).
pub fn cauchy_green(strain: &Voigt) -> Matrix3<f64> {
    let e = strain;
    Matrix3::new(1.0 + 2.0 * e[0], e[3], e[5], e[3], 1.0 + 2.0 * e[1], e[4], e[5], e[4], 1.0 + 2.0 * e[2])
}

/// (A ⊙ A)_ijkl = (A_ik A_jl + A_il A_jk) / 2 in Voigt form.
fn odot(a: &Matrix3<f64>) -> Tangent {
    let mut t = Tangent::zeros();
    for (r, &(i, j)) in PAIRS.iter().enumerate() {
        for (c, &(k, l)) in PAIRS.iter().enumerate() {
            t[(r, c)] = 0.5 * (a[(i, k)] * a[(j, l)] + a[(i, l)] * a[(j, k)]);
        }
    }
    t
}

impl Kinematics {
    fn new(c: &Matrix3<f64>, fibres: &Fibres) -> Option<Self> {
        let i3 = c.determinant();
        if !(i3.is_finite() && i3 > 0.0) {
            return None;
        }
        let c_inv = c.try_inverse()?;
        let i1 = c.trace();
        let i2 = 0.5 * (i1 * i1 - (c * c).trace());
        let [a, b] = fibres.0;
        let (i4, i6) = ((a.transpose() * c * a)[0], (b.transpose() * c * b)[0]);
        let id = Matrix3::identity();
        let d = [
            voigt(&id),
            voigt(&(id * i1 - c)),
            voigt(&(c_inv * i3)),
            voigt(&(a * a.transpose())),
            voigt(&(b * b.transpose())),
        ];
        // Ī = I3^(-n/3) I for (Ī1, I1, n=1), (Ī2, I2, 2), (Ī4, I4, 1), (Ī6, I6, 1).
        let mut bar = [0.0; INVARIANTS];
        let mut dbar = [[0.0; 5]; INVARIANTS];
        let mut ddbar = [[[0.0; 5]; 5]; INVARIANTS];
        for (p, (slot, value, n)) in
            [(0usize, i1, 1.0), (1, i2, 2.0), (3, i4, 1.0), (4, i6, 1.0)].into_iter().enumerate()
        {
            let f = i3.powf(-n / 3.0);
            bar[p] = f * value;
            dbar[p][slot] = f;
            dbar[p][2] = -n / 3.0 * value * f / i3;
            ddbar[p][slot][2] = -n / 3.0 * f / i3;
            ddbar[p][2][slot] = ddbar[p][slot][2];
            ddbar[p][2][2] = n / 3.0 * (n / 3.0 + 1.0) * value * f / (i3 * i3);
        }
        Some(Kinematics { c_inv, j: i3.sqrt(), bar, d, dbar, ddbar })
    }
}

/// What `response` gives at one point.
#[derive(Debug, Clone, Copy)]
pub struct Response {
    /// Second Piola-Kirchhoff stress (Voigt).
    pub stress: Voigt,
    /// dS/dE (Voigt, engineering shears).
    pub tangent: Tangent,
    pub j: f64,
}

/// How the volumetric energy enters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Volumetric {
    /// U(J) at the point.
    Pointwise,
    /// A pressure p̄ = U'(J̄) given from outside (the element's mean dilatation); the tangent gets the part of
    /// d(J p̄ C^-1)/dC at fixed p̄, the element adds its dp̄ term itself.
    Pressure(f64),
}

/// S and dS/dE of `law` at the right Cauchy-Green tensor `c`; None where det C is not positive (an
/// inverted point).
pub fn response(law: &dyn Hyperelastic, c: &Matrix3<f64>, fibres: &Fibres, volumetric: Volumetric) -> Option<Response> {
    let k = Kinematics::new(c, fibres)?;
    let w = law.isochoric(&k.bar);
    // Derivatives in (I1, I2, I3, I4, I6).
    let mut wi = [0.0; 5];
    let mut wii = [[0.0; 5]; 5];
    for p in 0..INVARIANTS {
        if w.first[p] == 0.0 && w.second[p].iter().all(|v| *v == 0.0) {
            continue;
        }
        for a in 0..5 {
            wi[a] += w.first[p] * k.dbar[p][a];
            for b in 0..5 {
                wii[a][b] += w.first[p] * k.ddbar[p][a][b];
                for q in 0..INVARIANTS {
                    wii[a][b] += w.second[p][q] * k.dbar[p][a] * k.dbar[q][b];
                }
            }
        }
    }
    let mut stress = Voigt::zeros();
    let mut tangent = Tangent::zeros();
    for a in 0..5 {
        stress += 2.0 * wi[a] * k.d[a];
        for b in 0..5 {
            if wii[a][b] != 0.0 {
                tangent += 4.0 * wii[a][b] * k.d[a] * k.d[b].transpose();
            }
        }
    }
    // Second derivatives of the invariants themselves: d2 I2 = I x I - II; d2 I3 = I3 (C^-1 x C^-1 - C^-1 . C^-1).
    let id = Matrix3::identity();
    let ii = odot(&id);
    let iv = voigt(&id);
    tangent += 4.0 * wi[1] * (iv * iv.transpose() - ii);
    let ci = voigt(&k.c_inv);
    let cc = ci * ci.transpose();
    let co = odot(&k.c_inv);
    let i3 = k.j * k.j;
    tangent += 4.0 * wi[2] * i3 * (cc - co);
    // Volumetric: S = J p C^-1, dS/dE = J (p + J p') C^-1 x C^-1 - 2 J p C^-1 . C^-1.
    let (p, dp) = match volumetric {
        Volumetric::Pointwise => {
            let [_, u1, u2] = law.volumetric(k.j);
            (u1, u2)
        }
        Volumetric::Pressure(p) => (p, 0.0),
    };
    stress += k.j * p * ci;
    tangent += k.j * (p + k.j * dp) * cc - 2.0 * k.j * p * co;
    Some(Response { stress, tangent, j: k.j })
}

/// The strain energy per reference volume at `c` (None where det C is not positive).
pub fn energy(law: &dyn Hyperelastic, c: &Matrix3<f64>, fibres: &Fibres) -> Option<f64> {
    let k = Kinematics::new(c, fibres)?;
    Some(law.isochoric_energy(&k.bar) + law.volumetric(k.j)[0])
}

/// Cauchy stress sigma = F S F^T / J.
pub fn cauchy(f: &Matrix3<f64>, s: &Voigt) -> Matrix3<f64> {
    let s = Matrix3::new(s[0], s[3], s[5], s[3], s[1], s[4], s[5], s[4], s[2]);
    f * s * f.transpose() / f.determinant()
}

/// K/2 (J - 1)^2, CalculiX's (1/D1)(J - 1)^2.
fn quadratic_volume(bulk: f64, j: f64) -> [f64; 3] {
    [0.5 * bulk * (j - 1.0) * (j - 1.0), bulk * (j - 1.0), bulk]
}

/// K/2 (ln J)^2: the seed's logarithmic volumetric term (in ln I3 = 2 ln J).
fn log_volume(bulk: f64, j: f64) -> [f64; 3] {
    let l = j.ln();
    [0.5 * bulk * l * l, bulk * l / j, bulk * (1.0 - l) / (j * j)]
}

/// Compressible neo-Hookean, from the linear law's E and nu so that it matches it at small strain.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NeoHookean {
    pub c10_mpa: f64,
    pub bulk_mpa: f64,
}

impl NeoHookean {
    pub fn from_young(young_mpa: f64, poisson: f64) -> Self {
        let mu = young_mpa / (2.0 * (1.0 + poisson));
        NeoHookean { c10_mpa: 0.5 * mu, bulk_mpa: young_mpa / (3.0 * (1.0 - 2.0 * poisson)) }
    }
}

impl Hyperelastic for NeoHookean {
    fn isochoric_energy(&self, inv: &[f64; INVARIANTS]) -> f64 {
        self.c10_mpa * (inv[0] - 3.0)
    }
    fn isochoric(&self, _inv: &[f64; INVARIANTS]) -> Derivatives {
        Derivatives { first: [self.c10_mpa, 0.0, 0.0, 0.0], ..Default::default() }
    }
    fn volumetric(&self, j: f64) -> [f64; 3] {
        quadratic_volume(self.bulk_mpa, j)
    }
    fn small_strain_moduli(&self) -> (f64, f64) {
        (2.0 * self.c10_mpa, self.bulk_mpa)
    }
}

/// Mooney-Rivlin.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MooneyRivlin {
    pub c10_mpa: f64,
    pub c01_mpa: f64,
    pub bulk_mpa: f64,
}

impl Hyperelastic for MooneyRivlin {
    fn isochoric_energy(&self, inv: &[f64; INVARIANTS]) -> f64 {
        self.c10_mpa * (inv[0] - 3.0) + self.c01_mpa * (inv[1] - 3.0)
    }
    fn isochoric(&self, _inv: &[f64; INVARIANTS]) -> Derivatives {
        Derivatives { first: [self.c10_mpa, self.c01_mpa, 0.0, 0.0], ..Default::default() }
    }
    fn volumetric(&self, j: f64) -> [f64; 3] {
        quadratic_volume(self.bulk_mpa, j)
    }
    fn small_strain_moduli(&self) -> (f64, f64) {
        (2.0 * (self.c10_mpa + self.c01_mpa), self.bulk_mpa)
    }
}

/// The seed's exponential law (Hart-Smith's pair in the isochoric invariants, a logarithmic volume term).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Exponential {
    pub g_mpa: f64,
    pub k1: f64,
    pub k2: f64,
    pub bulk_mpa: f64,
}

/// ∫_0^x exp(k s^2) ds by Gauss-Legendre on [0, x] in 16 panels of 4 points (the integrand is smooth and
/// positive; x stays below a few units for any strain a cornea reaches).
fn exp_square_integral(k: f64, x: f64) -> f64 {
    const G: [(f64, f64); 4] = [
        (-0.861_136_311_594_052_6, 0.347_854_845_137_453_9),
        (-0.339_981_043_584_856_3, 0.652_145_154_862_546_1),
        (0.339_981_043_584_856_3, 0.652_145_154_862_546_1),
        (0.861_136_311_594_052_6, 0.347_854_845_137_453_9),
    ];
    let panels = 16;
    let h = x / panels as f64;
    let mut sum = 0.0;
    for p in 0..panels {
        let mid = (p as f64 + 0.5) * h;
        for (t, w) in G {
            let s = mid + 0.5 * h * t;
            sum += w * (k * s * s).exp();
        }
    }
    0.5 * h * sum
}

impl Hyperelastic for Exponential {
    fn isochoric_energy(&self, inv: &[f64; INVARIANTS]) -> f64 {
        self.g_mpa * exp_square_integral(self.k1, inv[0] - 3.0) + 3.0 * self.g_mpa * self.k2 * (inv[1] / 3.0).ln()
    }
    fn isochoric(&self, inv: &[f64; INVARIANTS]) -> Derivatives {
        let x = inv[0] - 3.0;
        let e = self.g_mpa * (self.k1 * x * x).exp();
        let w2 = 3.0 * self.g_mpa * self.k2 / inv[1];
        let mut d = Derivatives { first: [e, w2, 0.0, 0.0], ..Default::default() };
        d.second[0][0] = 2.0 * self.k1 * x * e;
        d.second[1][1] = -w2 / inv[1];
        d
    }
    fn volumetric(&self, j: f64) -> [f64; 3] {
        log_volume(self.bulk_mpa, j)
    }
    fn small_strain_moduli(&self) -> (f64, f64) {
        // mu = 2 (W1 + W2) at the reference, W2 = 3 G k2 / 3.
        (2.0 * self.g_mpa * (1.0 + self.k2), self.bulk_mpa)
    }
}

/// Demiray's exponential law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Demiray {
    pub mu_mpa: f64,
    pub gamma: f64,
    pub bulk_mpa: f64,
}

impl Hyperelastic for Demiray {
    fn isochoric_energy(&self, inv: &[f64; INVARIANTS]) -> f64 {
        self.mu_mpa / (2.0 * self.gamma) * ((self.gamma * (inv[0] - 3.0)).exp() - 1.0)
    }
    fn isochoric(&self, inv: &[f64; INVARIANTS]) -> Derivatives {
        let w1 = 0.5 * self.mu_mpa * (self.gamma * (inv[0] - 3.0)).exp();
        let mut d = Derivatives { first: [w1, 0.0, 0.0, 0.0], ..Default::default() };
        d.second[0][0] = self.gamma * w1;
        d
    }
    fn volumetric(&self, j: f64) -> [f64; 3] {
        log_volume(self.bulk_mpa, j)
    }
    fn small_strain_moduli(&self) -> (f64, f64) {
        (self.mu_mpa, self.bulk_mpa)
    }
}

/// Holzapfel-Gasser-Ogden with two fibre families and the dispersion kappa (0: aligned, 1/3: isotropic).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hgo {
    pub c10_mpa: f64,
    pub k1_mpa: f64,
    pub k2: f64,
    pub kappa: f64,
    pub bulk_mpa: f64,
}

impl Hgo {
    /// E_i of family `slot` (2: Ī4, 3: Ī6), with its derivatives in Ī1 and Ī_slot.
    fn fibre_strain(&self, inv: &[f64; INVARIANTS], slot: usize) -> f64 {
        self.kappa * (inv[0] - 3.0) + (1.0 - 3.0 * self.kappa) * (inv[slot] - 1.0)
    }
}

impl Hyperelastic for Hgo {
    fn isochoric_energy(&self, inv: &[f64; INVARIANTS]) -> f64 {
        let fibres: f64 = [2, 3]
            .iter()
            .map(|&s| self.fibre_strain(inv, s).max(0.0))
            .map(|e| self.k1_mpa / (2.0 * self.k2) * ((self.k2 * e * e).exp() - 1.0))
            .sum();
        self.c10_mpa * (inv[0] - 3.0) + fibres
    }
    fn isochoric(&self, inv: &[f64; INVARIANTS]) -> Derivatives {
        let mut d = Derivatives { first: [self.c10_mpa, 0.0, 0.0, 0.0], ..Default::default() };
        for slot in [2, 3] {
            let e = self.fibre_strain(inv, slot);
            if e <= 0.0 {
                continue;
            }
            let x = (self.k2 * e * e).exp();
            let (w, ww) = (self.k1_mpa * e * x, self.k1_mpa * (1.0 + 2.0 * self.k2 * e * e) * x);
            let de = [(0, self.kappa), (slot, 1.0 - 3.0 * self.kappa)];
            for &(p, dp) in &de {
                d.first[p] += w * dp;
                for &(q, dq) in &de {
                    d.second[p][q] += ww * dp * dq;
                }
            }
        }
        d
    }
    fn volumetric(&self, j: f64) -> [f64; 3] {
        quadratic_volume(self.bulk_mpa, j)
    }
    fn has_fibres(&self) -> bool {
        true
    }
    fn small_strain_moduli(&self) -> (f64, f64) {
        (2.0 * self.c10_mpa, self.bulk_mpa)
    }
}

/// Each law is also a `MaterialLaw` in the Green-Lagrange strain (S and dS/dE, the fibres in their central
/// directions), the trait the element kernels and the tests share.
macro_rules! material_law {
    ($($law:ty),*) => {$(
        impl MaterialLaw for $law {
            fn stress(&self, strain: &Voigt) -> Voigt {
                response(self, &cauchy_green(strain), &Fibres::default(), Volumetric::Pointwise)
                    .map_or(Voigt::repeat(f64::NAN), |r| r.stress)
            }
            fn tangent(&self, strain: &Voigt) -> Tangent {
                response(self, &cauchy_green(strain), &Fibres::default(), Volumetric::Pointwise)
                    .map_or(Tangent::repeat(f64::NAN), |r| r.tangent)
            }
            fn isotropic_lame(&self) -> Option<Lame> {
                None
            }
        }
    )*};
}
material_law!(NeoHookean, MooneyRivlin, Exponential, Demiray, Hgo);

#[cfg(test)]
mod tests {
    use super::*;

    fn laws() -> Vec<(&'static str, Box<dyn Hyperelastic>)> {
        vec![
            ("neo-Hookean", Box::new(NeoHookean::from_young(3.0, 0.45))),
            ("Mooney-Rivlin", Box::new(MooneyRivlin { c10_mpa: 0.4, c01_mpa: 0.15, bulk_mpa: 8.0 })),
            ("exponential", Box::new(Exponential { g_mpa: 0.3, k1: 2000.0, k2: 0.2, bulk_mpa: 8.0 })),
            ("Demiray", Box::new(Demiray { mu_mpa: 0.5, gamma: 20.0, bulk_mpa: 8.0 })),
            ("HGO", Box::new(Hgo { c10_mpa: 0.05, k1_mpa: 0.2, k2: 50.0, kappa: 0.1, bulk_mpa: 8.0 })),
        ]
    }

    /// A general strain with shear, stretching both fibre families.
    fn strain() -> Voigt {
        Voigt::new(0.06, 0.035, -0.045, 0.02, -0.015, 0.01)
    }

    /// The tangent is the derivative of the stress: central differences of S against dS/dE, relative error
    /// below 1e-6 for every law (fibres in a general direction, so every term of the chain rule is used).
    #[test]
    fn tangent_is_the_derivative_of_the_stress() {
        let fibres = Fibres([Vector3::new(0.8, 0.6, 0.0), Vector3::new(-0.6, 0.7, 0.3).normalize()]);
        for (name, law) in laws() {
            let e0 = strain();
            let at = |e: &Voigt| {
                response(law.as_ref(), &cauchy_green(e), &fibres, Volumetric::Pointwise).expect("not inverted")
            };
            let d = at(&e0).tangent;
            let h = 1e-6;
            let scale = d.abs().max();
            for c in 0..6 {
                let (mut ep, mut em) = (e0, e0);
                ep[c] += h;
                em[c] -= h;
                let fd = (at(&ep).stress - at(&em).stress) / (2.0 * h);
                for r in 0..6 {
                    let err = (fd[r] - d[(r, c)]).abs() / scale;
                    assert!(err < 1e-6, "{name}: ({r}, {c}) tangent {} against {} by differences", d[(r, c)], fd[r]);
                }
            }
            // And the stress is the derivative of the energy: S_I = dW/dE_I.
            let s = at(&e0).stress;
            for c in 0..6 {
                let (mut ep, mut em) = (e0, e0);
                ep[c] += h;
                em[c] -= h;
                let w = |e: &Voigt| energy(law.as_ref(), &cauchy_green(e), &fibres).expect("energy");
                let fd = (w(&ep) - w(&em)) / (2.0 * h);
                assert!((fd - s[c]).abs() < 1e-6 * s.abs().max(), "{name}: S[{c}] {} against dW/dE {fd}", s[c]);
            }
        }
    }

    /// At zero strain each law is linear elasticity with its small-strain moduli (fibres aside).
    #[test]
    fn small_strain_tangent_is_linear_elasticity() {
        for (name, law) in laws() {
            if law.has_fibres() {
                continue;
            }
            let (mu, bulk) = law.small_strain_moduli();
            let r =
                response(law.as_ref(), &Matrix3::identity(), &Fibres::default(), Volumetric::Pointwise).expect("ok");
            let lambda = bulk - 2.0 * mu / 3.0;
            for i in 0..6 {
                assert!(r.stress[i].abs() < 1e-14, "{name}: stress at rest");
                for j in 0..6 {
                    let expect = if i < 3 && j < 3 {
                        lambda + if i == j { 2.0 * mu } else { 0.0 }
                    } else if i == j {
                        mu
                    } else {
                        0.0
                    };
                    assert!((r.tangent[(i, j)] - expect).abs() < 1e-12 * bulk, "{name}: D[{i}][{j}]");
                }
            }
        }
    }

    /// Cauchy stress differences under volume-preserving uniaxial (lambda, 1/sqrt lambda, 1/sqrt lambda) and
    /// equibiaxial (lambda, lambda, 1/lambda^2) stretch against the textbook closed forms,
    /// sigma_1 - sigma_2 = 2 (lambda^2 - 1/lambda)(W1 + W2 / lambda) and
    /// sigma_1 - sigma_3 = 2 (lambda^2 - 1/lambda^4)(W1 + lambda^2 W2), plus 2 lambda^2 W4 for a fibre
    /// along the stretch (HGO, kappa = 0). The pressure cancels in the differences; at J = 1 the volumetric
    /// terms vanish.
    #[test]
    fn uniaxial_and_equibiaxial_stress_match_closed_forms() {
        let hgo = Hgo { c10_mpa: 0.05, k1_mpa: 0.2, k2: 50.0, kappa: 0.0, bulk_mpa: 8.0 };
        let mut all = laws();
        all.push(("HGO kappa 0", Box::new(hgo)));
        for (name, law) in all {
            if name == "HGO" {
                continue;
            }
            for lambda in [1.02f64, 1.08, 1.15] {
                // Uniaxial: fibre 1 along x, fibre 2 along y (compressed here: it carries nothing).
                let f = Matrix3::from_diagonal(&Vector3::new(lambda, lambda.powf(-0.5), lambda.powf(-0.5)));
                let c = f.transpose() * f;
                let r = response(law.as_ref(), &c, &Fibres::default(), Volumetric::Pointwise).expect("ok");
                let sigma = cauchy(&f, &r.stress);
                let inv = [c.trace(), 0.5 * (c.trace().powi(2) - (c * c).trace()), lambda * lambda, 1.0 / lambda];
                let w = law.isochoric(&inv).first;
                let fibre = if law.has_fibres() { 2.0 * lambda * lambda * w[2] } else { 0.0 };
                let expect = 2.0 * (lambda * lambda - 1.0 / lambda) * (w[0] + w[1] / lambda) + fibre;
                let got = sigma[(0, 0)] - sigma[(1, 1)];
                assert!(
                    (got - expect).abs() < 1e-10 * expect.abs(),
                    "{name} uniaxial {lambda}: {got} against {expect}"
                );
                assert!((sigma[(1, 1)] - sigma[(2, 2)]).abs() < 1e-10 * expect.abs() || law.has_fibres());
                // Equibiaxial.
                let f = Matrix3::from_diagonal(&Vector3::new(lambda, lambda, lambda.powi(-2)));
                let c = f.transpose() * f;
                let r = response(law.as_ref(), &c, &Fibres::default(), Volumetric::Pointwise).expect("ok");
                let sigma = cauchy(&f, &r.stress);
                let inv = [c.trace(), 0.5 * (c.trace().powi(2) - (c * c).trace()), lambda * lambda, lambda * lambda];
                let w = law.isochoric(&inv).first;
                let fibre = if law.has_fibres() { 2.0 * lambda * lambda * w[2] } else { 0.0 };
                let expect = 2.0 * (lambda.powi(2) - lambda.powi(-4)) * (w[0] + lambda * lambda * w[1]) + fibre;
                let got = sigma[(0, 0)] - sigma[(2, 2)];
                assert!(
                    (got - expect).abs() < 1e-10 * expect.abs(),
                    "{name} equibiaxial {lambda}: {got} against {expect}"
                );
            }
        }
        // The named closed forms themselves: neo-Hookean mu (lambda^2 - 1/lambda), Demiray
        // mu exp(gamma (I1 - 3)) (lambda^2 - 1/lambda).
        let lambda: f64 = 1.1;
        let f = Matrix3::from_diagonal(&Vector3::new(lambda, lambda.powf(-0.5), lambda.powf(-0.5)));
        let c = f.transpose() * f;
        let nh = NeoHookean { c10_mpa: 0.25, bulk_mpa: 10.0 };
        let s = cauchy(&f, &response(&nh, &c, &Fibres::default(), Volumetric::Pointwise).expect("ok").stress);
        assert!((s[(0, 0)] - s[(1, 1)] - 0.5 * (lambda * lambda - 1.0 / lambda)).abs() < 1e-12);
        let dm = Demiray { mu_mpa: 0.5, gamma: 20.0, bulk_mpa: 10.0 };
        let s = cauchy(&f, &response(&dm, &c, &Fibres::default(), Volumetric::Pointwise).expect("ok").stress);
        let i1 = lambda * lambda + 2.0 / lambda;
        let expect = 0.5 * (20.0 * (i1 - 3.0)).exp() * (lambda * lambda - 1.0 / lambda);
        assert!((s[(0, 0)] - s[(1, 1)] - expect).abs() < 1e-12 * expect);
    }

    /// The stiffening laws stiffen: the uniaxial tangent modulus grows with stretch for the exponential,
    /// Demiray and HGO laws, several-fold by 10 % stretch, and hardly for neo-Hookean.
    #[test]
    fn exponential_laws_stiffen_under_stretch() {
        for (name, law) in laws() {
            let slope = |lambda: f64| {
                let h = 1e-5;
                let s = |l: f64| {
                    let f = Matrix3::from_diagonal(&Vector3::new(l, l.powf(-0.5), l.powf(-0.5)));
                    let c = f.transpose() * f;
                    let sig = cauchy(
                        &f,
                        &response(law.as_ref(), &c, &Fibres::default(), Volumetric::Pointwise).expect("ok").stress,
                    );
                    sig[(0, 0)] - sig[(1, 1)]
                };
                (s(lambda + h) - s(lambda - h)) / (2.0 * h)
            };
            let ratio = slope(1.10) / slope(1.0 + 1e-4);
            if name == "neo-Hookean" || name == "Mooney-Rivlin" {
                assert!(ratio < 1.5, "{name}: {ratio}");
            } else {
                assert!(ratio > 2.0, "{name}: tangent at 10 % only {ratio} x the initial");
            }
        }
    }

    #[test]
    fn inverted_points_have_no_response() {
        let c = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, -0.1));
        assert!(response(&NeoHookean::from_young(3.0, 0.45), &c, &Fibres::default(), Volumetric::Pointwise).is_none());
    }
}
