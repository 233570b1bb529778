//! Zernike polynomials (OSA/ANSI Z80.28 normalisation and single index) added to a base surface.
//!
//! Terms are written in Cartesian form, rho^|m| cos(m phi) = Re((x + i y)^|m|), so they are polynomials in
//! x and y and their derivatives are exact (including at the apex, where polar forms divide by r).

use super::jet::Jet2;
use super::surface::Sag;

/// One Zernike term: radial order n, azimuthal frequency m (m < 0: sine terms), coefficient in micrometres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ZernikeTerm {
    pub n: u32,
    pub m: i32,
    pub coefficient_um: f64,
}

/// OSA/ANSI single index j -> (n, m).
pub fn osa_index_to_nm(j: u32) -> (u32, i32) {
    let mut n = 0u32;
    while (n + 1) * (n + 2) / 2 <= j {
        n += 1;
    }
    let m = 2 * j as i32 - (n * (n + 2)) as i32;
    (n, m)
}

/// Whether (n, m) names a Zernike polynomial: |m| <= n and n - |m| even.
pub fn is_valid_nm(n: u32, m: i32) -> bool {
    m.unsigned_abs() <= n && (n - m.unsigned_abs()).is_multiple_of(2)
}

fn factorial(k: u32) -> f64 {
    (1..=k).map(f64::from).product()
}

/// Z_n^m at normalised coordinates (u, v) = (x, y) / a, OSA normalisation, as a jet in (u, v).
pub fn zernike_jet(n: u32, m: i32, u: Jet2, v: Jet2) -> Jet2 {
    let ma = m.unsigned_abs();
    // Re / Im of (u + i v)^|m| by repeated complex multiplication.
    let (mut re, mut im) = (Jet2::constant(1.0), Jet2::constant(0.0));
    for _ in 0..ma {
        let nre = re * u - im * v;
        let nim = re * v + im * u;
        re = nre;
        im = nim;
    }
    let angular = if m >= 0 { re } else { im };
    // Radial part divided by rho^|m|: a polynomial in rho^2.
    let rho2 = u * u + v * v;
    let mut radial = Jet2::constant(0.0);
    for k in 0..=(n - ma) / 2 {
        let c = (if k % 2 == 0 { 1.0 } else { -1.0 }) * factorial(n - k)
            / (factorial(k) * factorial((n + ma) / 2 - k) * factorial((n - ma) / 2 - k));
        radial = radial + rho2.powi((n - ma) / 2 - k) * c;
    }
    let norm = if m == 0 { f64::from(n + 1).sqrt() } else { (2.0 * f64::from(n + 1)).sqrt() };
    angular * radial * norm
}

/// Sum of Zernike terms as elevation (mm) with derivatives in x, y (mm).
pub fn zernike_elevation(radius_mm: f64, terms: &[ZernikeTerm], x: f64, y: f64) -> Sag {
    let u = Jet2::var_x(x) * (1.0 / radius_mm);
    let v = Jet2::var_y(y) * (1.0 / radius_mm);
    let mut sum = Jet2::constant(0.0);
    for t in terms {
        sum = sum + zernike_jet(t.n, t.m, u, v) * (t.coefficient_um * 1e-3);
    }
    sum.into()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// (n, m) -> OSA/ANSI single index j = (n (n + 2) + m) / 2, the inverse checked against.
    fn nm_to_osa_index(n: u32, m: i32) -> u32 {
        ((n as i32 * (n as i32 + 2) + m) / 2) as u32
    }

    #[test]
    fn osa_index_round_trips() {
        let expected = [(0, 0), (1, -1), (1, 1), (2, -2), (2, 0), (2, 2), (3, -3), (3, -1), (3, 1), (3, 3)];
        for (j, &(n, m)) in expected.iter().enumerate() {
            assert_eq!(osa_index_to_nm(j as u32), (n, m), "j = {j}");
            assert_eq!(nm_to_osa_index(n, m), j as u32);
        }
        for j in 0..200 {
            let (n, m) = osa_index_to_nm(j);
            assert!(is_valid_nm(n, m));
            assert_eq!(nm_to_osa_index(n, m), j);
        }
    }

    #[test]
    fn known_polynomials() {
        let (rho, phi) = (0.6f64, 0.7f64);
        let (u, v) = (Jet2::var_x(rho * phi.cos()), Jet2::var_y(rho * phi.sin()));
        let defocus = zernike_jet(2, 0, u, v).v;
        assert!((defocus - 3f64.sqrt() * (2.0 * rho * rho - 1.0)).abs() < 1e-14);
        let coma = zernike_jet(3, 1, u, v).v;
        assert!((coma - 8f64.sqrt() * (3.0 * rho.powi(3) - 2.0 * rho) * phi.cos()).abs() < 1e-14);
        let trefoil = zernike_jet(3, -3, u, v).v;
        assert!((trefoil - 8f64.sqrt() * rho.powi(3) * (3.0 * phi).sin()).abs() < 1e-14);
        let spherical = zernike_jet(4, 0, u, v).v;
        let r2 = rho * rho;
        assert!((spherical - 5f64.sqrt() * (6.0 * r2 * r2 - 6.0 * r2 + 1.0)).abs() < 1e-13);
    }

    /// Orthonormality over the unit disk (OSA normalisation: mean of Z^2 over the disk is 1).
    #[test]
    fn orthonormal_on_unit_disk() {
        let terms = [(2u32, 0i32), (3, 1), (3, -3), (4, 2)];
        let n = 200;
        let mut gram = [[0.0; 4]; 4];
        let mut count = 0.0;
        for i in 0..n {
            for j in 0..n {
                let (x, y) = (-1.0 + (i as f64 + 0.5) * 2.0 / n as f64, -1.0 + (j as f64 + 0.5) * 2.0 / n as f64);
                if x * x + y * y > 1.0 {
                    continue;
                }
                count += 1.0;
                let z: Vec<f64> =
                    terms.iter().map(|&(nn, m)| zernike_jet(nn, m, Jet2::var_x(x), Jet2::var_y(y)).v).collect();
                for a in 0..4 {
                    for b in 0..4 {
                        gram[a][b] += z[a] * z[b];
                    }
                }
            }
        }
        for (a, row) in gram.iter().enumerate() {
            for (b, &g) in row.iter().enumerate() {
                let expect = if a == b { 1.0 } else { 0.0 };
                assert!((g / count - expect).abs() < 0.02, "({a},{b}) {}", g / count);
            }
        }
    }
}
