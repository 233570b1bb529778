//! The tissue's constitutive description: the laws a region of the eye can have, with their parameters as
//! the patient file names them, and the configuration they are measured from. Read by the patient file and
//! the planner (`cornea`), solved by `fem`; neither of those is imported here.

/// The values the model accepts, wherever they are entered (patient file, planner panel): Young's modulus
/// (MPa) and Poisson's ratio (the elements are tested free of locking up to 0.49; patient files have always
/// been allowed up to 0.499), and the IOP (`eye::IOP_MMHG_RANGE`). One set, so a value a patient file holds
/// is never clamped by the panel's fields (egui clamps a shown value to the field's range) nor refused by
/// the planner.
pub const YOUNG_MPA_RANGE: (f64, f64) = (0.01, 100.0);
pub const POISSON_RANGE: (f64, f64) = (0.0, 0.499);

/// The range each material parameter must lie in (moduli in MPa).
pub fn material_range(name: &str) -> (f64, f64) {
    match name {
        "young_mpa" => YOUNG_MPA_RANGE,
        "poisson" => POISSON_RANGE,
        "c10_mpa" | "c01_mpa" => (0.0, 50.0),
        "g_mpa" | "mu_mpa" => (1e-4, 50.0),
        "bulk_mpa" => (1e-3, 1e4),
        "k1" => (0.0, 1e5),
        "k2" => (0.0, 1e4),
        "k1_mpa" => (0.0, 100.0),
        "gamma" => (1e-3, 1e4),
        "kappa" => (0.0, 1.0 / 3.0),
        "young_transverse_mpa" => YOUNG_MPA_RANGE,
        "shear_transverse_mpa" => (1e-4, 50.0),
        "poisson_transverse" => (0.0, 0.499),
        _ => (f64::NEG_INFINITY, f64::INFINITY),
    }
}

/// The age the calibrated laws are for (years), where Knox Cartwright et al.'s line gives 0.348 MPa at
/// 15 mmHg, which Orssengo & Pye's 0.0229 MPa per mmHg gives at 15.2 mmHg: the two sources agree there.
/// A patient without an age is taken to be this age.
pub const REFERENCE_AGE_YEARS: f64 = 45.0;

/// The ages a patient may have (years): Knox Cartwright et al.'s donors were 24-102.
pub const AGE_RANGE_YEARS: (f64, f64) = (10.0, 100.0);

/// Knox Cartwright et al.'s incremental modulus at 15 mmHg (MPa): 0.27 MPa at 20 years to 0.52 at 100,
/// linear in age.
pub fn knox_cartwright_mpa(age_years: f64) -> f64 {
    0.27 + (0.52 - 0.27) * (age_years - 20.0) / 80.0
}

/// Constitutive model of the stroma: linear elasticity (small strains, the seed's model) or one of the
/// finite-strain hyperelastic laws of `fem::hyperelastic` (solved by Newton's method, `fem::newton`).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "model", rename_all = "kebab-case")]
pub enum Material {
    /// Linear elastic isotropic: Young's modulus (MPa) and Poisson's ratio.
    Linear {
        young_mpa: f64,
        poisson: f64,
    },
    /// Compressible neo-Hookean with the linear law's constants at small strain.
    NeoHookean {
        young_mpa: f64,
        poisson: f64,
    },
    MooneyRivlin {
        c10_mpa: f64,
        c01_mpa: f64,
        bulk_mpa: f64,
    },
    /// The seed's Hart-Smith-type exponential law.
    Exponential {
        g_mpa: f64,
        k1: f64,
        k2: f64,
        bulk_mpa: f64,
    },
    Demiray {
        mu_mpa: f64,
        gamma: f64,
        bulk_mpa: f64,
    },
    /// Holzapfel-Gasser-Ogden, two fibre families with dispersion kappa.
    Hgo {
        c10_mpa: f64,
        k1_mpa: f64,
        k2: f64,
        kappa: f64,
        bulk_mpa: f64,
    },
    /// Linear elastic (small strains), transversely isotropic about the through-thickness direction: the
    /// lamellae's plane is its plane of isotropy (`fem::lamellar`). In the plane E and nu; across it E_t,
    /// nu_pt (the thickness's contraction under an in-plane stress, CalculiX's nu13) and the out-of-plane
    /// shear modulus G_t.
    TransverselyIsotropic {
        young_mpa: f64,
        poisson: f64,
        young_transverse_mpa: f64,
        poisson_transverse: f64,
        shear_transverse_mpa: f64,
    },
}

impl Material {
    /// The seed's effective cornea, linear elastic (E 3 MPa, nu 0.45): the linear model's defaults, and the
    /// default eye's material before the calibrated law became the default (`Eye::seed_linear`).
    pub const SEED_LINEAR: Material = Material::Linear { young_mpa: 3.0, poisson: 0.45 };
    /// The Demiray law calibrated to inflation data (`default_for("demiray")`): the default eye's cornea.
    pub const CALIBRATED_DEMIRAY: Material = Material::Demiray { mu_mpa: 0.0326, gamma: 76.0, bulk_mpa: 1.62 };

    /// The defaults of each model (the patient file's absent fields), None for an unknown name. Linear is
    /// the seed's effective cornea (E 3 MPa, nu 0.45). Every finite-strain law is calibrated to inflation
    /// data at `REFERENCE_AGE_YEARS` (`study::calibrate`, `keratoplan calibrate --model M`, docs/model.md):
    /// the default eye's intact stress-free inflation reads the target tangent modulus (proportional to
    /// the IOP at Knox Cartwright's 0.348 MPa at 15 mmHg) within 4.5 % over 8-40 mmHg (Demiray) and 15 %
    /// (exponential, whose tangent grows faster than the pressure); HGO's fibre field leaves it 14 % stiff
    /// at 15 mmHg and 15 % soft at 30, and the laws that do not stiffen match it at 15 mmHg and give half
    /// of it at 30. Each bulk modulus keeps
    /// Poisson's ratio at 0.49 at small strain. The constants are the fits' rounded to three figures.
    pub fn default_for(model: &str) -> Option<Material> {
        Some(match model {
            "linear" => Material::SEED_LINEAR,
            "neo-hookean" => Material::NeoHookean { young_mpa: 0.409, poisson: 0.49 },
            "mooney-rivlin" => Material::MooneyRivlin { c10_mpa: 0.0546, c01_mpa: 0.0137, bulk_mpa: 6.78 },
            "exponential" => Material::Exponential { g_mpa: 0.0392, k1: 3820.0, k2: 0.1, bulk_mpa: 4.28 },
            "demiray" => Material::CALIBRATED_DEMIRAY,
            "hgo" => Material::Hgo { c10_mpa: 0.0437, k1_mpa: 0.0300, k2: 915.0, kappa: 0.0, bulk_mpa: 4.34 },
            // The seed's effective cornea in the plane and across it, with the out-of-plane shear modulus a
            // hundredth of the in-plane Young's modulus, as acoustic micro-tapping elastography measured
            // (188 kPa against 19 MPa, the literature file's calibration entries).
            "transversely-isotropic" => Material::TransverselyIsotropic {
                young_mpa: 3.0,
                poisson: 0.45,
                young_transverse_mpa: 3.0,
                poisson_transverse: 0.45,
                shear_transverse_mpa: 0.03,
            },
            _ => return None,
        })
    }

    /// This material as the law `model` (a model's name, `MODELS`): the new law's calibrated defaults whole,
    /// except between the linear, neo-Hookean and transversely isotropic laws, which share the meaning of
    /// E and nu (the same small-strain constants, in the plane for the last), so those are kept. Carrying a constant of one calibrated law into another
    /// (a bulk modulus fitted with Demiray's mu into Mooney-Rivlin's) would make a law nobody calibrated.
    /// None for an unknown model.
    pub fn switched_to(&self, model: &str) -> Option<Material> {
        let mut next = Material::default_for(model)?;
        let small_strain = |m: &str| m == "linear" || m == "neo-hookean" || m == "transversely-isotropic";
        if small_strain(self.model_name()) && small_strain(model) {
            for (name, v) in self.parameters() {
                next.set(name, v);
            }
        }
        Some(next)
    }

    /// This law at `age_years`, the law being that of `REFERENCE_AGE_YEARS`: the tangent modulus at every
    /// stress multiplied by k = `knox_cartwright_mpa(age) / knox_cartwright_mpa(REFERENCE_AGE_YEARS)`.
    ///
    /// Knox Cartwright's modulus at 15 mmHg grows linearly with age, and where the tangent modulus is
    /// proportional to the pressure (Orssengo & Pye) scaling a law's stresses cannot change it: a law whose
    /// stresses are all k times larger reaches the same strain at k times the pressure, so its tangent at
    /// a given pressure stays. What changes it is compressing the strain axis: W_a(E) = W(k E) / k^2,
    /// whose tangent at every stress is k times larger while its small-strain moduli stay. For the
    /// invariants' exponential laws, whose exponents are quadratic in the strain at corneal strains, that
    /// is the stiffening constant times k^2 (the exponential law's k1 times k^4, its exponent quartic);
    /// the laws that do not stiffen scale their moduli by k instead (`docs/model.md`).
    pub fn at_age(self, age_years: f64) -> Material {
        let k = knox_cartwright_mpa(age_years) / knox_cartwright_mpa(REFERENCE_AGE_YEARS);
        match self {
            Material::Linear { young_mpa, poisson } => Material::Linear { young_mpa: young_mpa * k, poisson },
            Material::NeoHookean { young_mpa, poisson } => Material::NeoHookean { young_mpa: young_mpa * k, poisson },
            Material::MooneyRivlin { c10_mpa, c01_mpa, bulk_mpa } => {
                Material::MooneyRivlin { c10_mpa: c10_mpa * k, c01_mpa: c01_mpa * k, bulk_mpa: bulk_mpa * k }
            }
            Material::Exponential { g_mpa, k1, k2, bulk_mpa } => {
                Material::Exponential { g_mpa, k1: k1 * k.powi(4), k2, bulk_mpa }
            }
            Material::Demiray { mu_mpa, gamma, bulk_mpa } => {
                Material::Demiray { mu_mpa, gamma: gamma * k * k, bulk_mpa }
            }
            Material::Hgo { c10_mpa, k1_mpa, k2, kappa, bulk_mpa } => {
                Material::Hgo { c10_mpa, k1_mpa, k2: k2 * k * k, kappa, bulk_mpa }
            }
            // Every modulus scaled, as the isotropic linear law's.
            mut lamellar @ Material::TransverselyIsotropic { .. } => {
                for name in ["young_mpa", "young_transverse_mpa", "shear_transverse_mpa"] {
                    let v = lamellar.get(name).unwrap_or(f64::NAN);
                    lamellar.set(name, v * k);
                }
                lamellar
            }
        }
    }

    /// The HGO set a FEniCSx model attributes to Pandolfi and Manganiello 2006 (C10 0.08, k1 0.055 MPa, k2
    /// 750, D 0.3636), the HGO default before the calibration; kept for the cross-checks with CalculiX and
    /// for a fibred limbus.
    pub fn published_hgo() -> Material {
        Material::Hgo { c10_mpa: 0.08, k1_mpa: 0.055, k2: 750.0, kappa: 0.0, bulk_mpa: 5.5 }
    }

    /// The seed's exponential law at the linear seed's small-strain moduli (E 3 MPa, nu 0.45), the
    /// exponential default before the calibration; kept for the solver's tests and benchmarks, whose
    /// figures it gives.
    pub fn seed_exponential() -> Material {
        let (e, nu) = (3.0, 0.45);
        let mu = e / (2.0 * (1.0 + nu));
        Material::Exponential { g_mpa: mu / 2.2, k1: 1000.0, k2: 0.1, bulk_mpa: e / (3.0 * (1.0 - 2.0 * nu)) }
    }

    /// Every model's name, in the patient file's spelling.
    pub const MODELS: [&'static str; 7] =
        ["linear", "neo-hookean", "mooney-rivlin", "exponential", "demiray", "hgo", "transversely-isotropic"];

    /// The model's name as the patient file spells it.
    pub fn model_name(&self) -> &'static str {
        match self {
            Material::Linear { .. } => "linear",
            Material::NeoHookean { .. } => "neo-hookean",
            Material::MooneyRivlin { .. } => "mooney-rivlin",
            Material::Exponential { .. } => "exponential",
            Material::Demiray { .. } => "demiray",
            Material::Hgo { .. } => "hgo",
            Material::TransverselyIsotropic { .. } => "transversely-isotropic",
        }
    }

    /// Whether the law is linear elastic (solved by the linear solve, small strains).
    pub fn is_linear(&self) -> bool {
        matches!(self, Material::Linear { .. } | Material::TransverselyIsotropic { .. })
    }

    /// The value of its field `name`, None where the model has no such field.
    pub fn get(&self, name: &str) -> Option<f64> {
        self.parameters().into_iter().find(|(n, _)| *n == name).map(|(_, v)| v)
    }

    /// Whether the model has fibre families (and so needs the fibre field, `fem::fibres`).
    pub fn has_fibres(&self) -> bool {
        matches!(self, Material::Hgo { .. })
    }

    /// Its parameters as (name, value), in the patient file's order.
    pub fn parameters(&self) -> Vec<(&'static str, f64)> {
        match *self {
            Material::Linear { young_mpa, poisson } | Material::NeoHookean { young_mpa, poisson } => {
                vec![("young_mpa", young_mpa), ("poisson", poisson)]
            }
            Material::MooneyRivlin { c10_mpa, c01_mpa, bulk_mpa } => {
                vec![("c10_mpa", c10_mpa), ("c01_mpa", c01_mpa), ("bulk_mpa", bulk_mpa)]
            }
            Material::Exponential { g_mpa, k1, k2, bulk_mpa } => {
                vec![("g_mpa", g_mpa), ("k1", k1), ("k2", k2), ("bulk_mpa", bulk_mpa)]
            }
            Material::Demiray { mu_mpa, gamma, bulk_mpa } => {
                vec![("mu_mpa", mu_mpa), ("gamma", gamma), ("bulk_mpa", bulk_mpa)]
            }
            Material::Hgo { c10_mpa, k1_mpa, k2, kappa, bulk_mpa } => {
                vec![("c10_mpa", c10_mpa), ("k1_mpa", k1_mpa), ("k2", k2), ("kappa", kappa), ("bulk_mpa", bulk_mpa)]
            }
            Material::TransverselyIsotropic {
                young_mpa,
                poisson,
                young_transverse_mpa,
                poisson_transverse,
                shear_transverse_mpa,
            } => vec![
                ("young_mpa", young_mpa),
                ("poisson", poisson),
                ("young_transverse_mpa", young_transverse_mpa),
                ("poisson_transverse", poisson_transverse),
                ("shear_transverse_mpa", shear_transverse_mpa),
            ],
        }
    }

    /// Why the parameters do not make a usable energy, naming the field: every modulus finite and positive
    /// (Mooney-Rivlin: C10 and C01 not negative, their sum positive, which keeps the energy polyconvex;
    /// HGO: k1 not negative, k2 positive, kappa in [0, 1/3]; exponential: k1 and k2 not negative), each
    /// within `MATERIAL_RANGES`.
    pub fn check(&self) -> Result<(), (&'static str, String)> {
        for (name, v) in self.parameters() {
            let (lo, hi) = material_range(name);
            if !(v.is_finite() && v >= lo && v <= hi) {
                return Err((
                    name,
                    format!("{v} is out of range: it must lie in [{lo}, {hi}] for the {} model", self.model_name()),
                ));
            }
        }
        match *self {
            Material::Hgo { k2, .. } if k2 <= 0.0 => Err(("k2", "the HGO fibre exponent k2 must be positive".into())),
            Material::MooneyRivlin { c10_mpa, c01_mpa, .. } if c10_mpa + c01_mpa <= 0.0 => {
                Err(("c10_mpa", "C10 + C01 must be positive (the small-strain shear modulus is 2 (C10 + C01))".into()))
            }
            // The normal block of the compliance is positive definite when nu_pt^2 < (1 - nu) E / (2 E_t)
            // (the in-plane block's |nu| < 1 the range keeps; the shear moduli are positive by their ranges).
            Material::TransverselyIsotropic {
                young_mpa, poisson, young_transverse_mpa, poisson_transverse, ..
            } if poisson_transverse * poisson_transverse
                >= (1.0 - poisson) * young_mpa / (2.0 * young_transverse_mpa) =>
            {
                Err((
                    "poisson_transverse",
                    format!(
                        "{poisson_transverse} with nu {poisson}, E {young_mpa} and E_t {young_transverse_mpa} MPa \
                         makes the law not positive definite: nu_pt^2 must stay below (1 - nu) E / (2 E_t) = {:.4}",
                        (1.0 - poisson) * young_mpa / (2.0 * young_transverse_mpa)
                    ),
                ))
            }
            _ => Ok(()),
        }
    }

    /// Set the parameter `name` to `v`; false when the model has no such parameter.
    pub fn set(&mut self, name: &str, v: f64) -> bool {
        let slot = match (self, name) {
            (
                Material::Linear { young_mpa, .. }
                | Material::NeoHookean { young_mpa, .. }
                | Material::TransverselyIsotropic { young_mpa, .. },
                "young_mpa",
            ) => young_mpa,
            (
                Material::Linear { poisson, .. }
                | Material::NeoHookean { poisson, .. }
                | Material::TransverselyIsotropic { poisson, .. },
                "poisson",
            ) => poisson,
            (Material::TransverselyIsotropic { young_transverse_mpa, .. }, "young_transverse_mpa") => {
                young_transverse_mpa
            }
            (Material::TransverselyIsotropic { poisson_transverse, .. }, "poisson_transverse") => poisson_transverse,
            (Material::TransverselyIsotropic { shear_transverse_mpa, .. }, "shear_transverse_mpa") => {
                shear_transverse_mpa
            }
            (Material::MooneyRivlin { c10_mpa, .. } | Material::Hgo { c10_mpa, .. }, "c10_mpa") => c10_mpa,
            (Material::MooneyRivlin { c01_mpa, .. }, "c01_mpa") => c01_mpa,
            (
                Material::MooneyRivlin { bulk_mpa, .. }
                | Material::Exponential { bulk_mpa, .. }
                | Material::Demiray { bulk_mpa, .. }
                | Material::Hgo { bulk_mpa, .. },
                "bulk_mpa",
            ) => bulk_mpa,
            (Material::Exponential { g_mpa, .. }, "g_mpa") => g_mpa,
            (Material::Exponential { k1, .. }, "k1") => k1,
            (Material::Exponential { k2, .. } | Material::Hgo { k2, .. }, "k2") => k2,
            (Material::Demiray { mu_mpa, .. }, "mu_mpa") => mu_mpa,
            (Material::Demiray { gamma, .. }, "gamma") => gamma,
            (Material::Hgo { k1_mpa, .. }, "k1_mpa") => k1_mpa,
            (Material::Hgo { kappa, .. }, "kappa") => kappa,
            _ => return false,
        };
        *slot = v;
        true
    }

    /// A parameter's label for forms.
    pub fn label(name: &str) -> &'static str {
        match name {
            "young_mpa" => "E (MPa)",
            "poisson" => "Poisson's ratio",
            "c10_mpa" => "C10 (MPa)",
            "c01_mpa" => "C01 (MPa)",
            "bulk_mpa" => "Bulk modulus K (MPa)",
            "g_mpa" => "G (MPa)",
            "k1" => "k1",
            "k2" => "k2",
            "mu_mpa" => "mu (MPa)",
            "gamma" => "gamma",
            "k1_mpa" => "k1 (MPa)",
            "kappa" => "kappa (dispersion)",
            "young_transverse_mpa" => "E across the lamellae (MPa)",
            "poisson_transverse" => "nu_pt (thickness / in-plane)",
            "shear_transverse_mpa" => "G out of plane (MPa)",
            _ => "?",
        }
    }

    /// One line for labels: the model and its parameters.
    pub fn describe(&self) -> String {
        let params: Vec<String> = self.parameters().iter().map(|(n, v)| format!("{n} {v}")).collect();
        format!("{} {}", self.model_name(), params.join(" "))
    }
}

/// Which geometry is the model's reference: the measured cornea itself (already loaded by the IOP, the
/// seed's approach) or the stress-free shape recovered so that the intact model, inflated, meets the
/// measured one. The default eye's is the stress-free shape (`Eye::default_eye`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Reference {
    AsMeasured,
    StressFree,
}

impl Reference {
    pub fn name(self) -> &'static str {
        match self {
            Reference::AsMeasured => "as-measured",
            Reference::StressFree => "stress-free",
        }
    }
}

#[cfg(test)]
mod switching {
    use super::Material;

    /// A switch of law takes the new law's calibrated defaults, keeping E and nu only between the linear and
    /// the neo-Hookean law.
    #[test]
    fn a_switched_law_takes_its_own_calibration() {
        let demiray = Material::default_for("demiray").expect("a law");
        let mr = demiray.switched_to("mooney-rivlin").expect("a law");
        assert_eq!(mr, Material::default_for("mooney-rivlin").expect("a law"), "no bulk modulus carried over");
        let sclera = Material::Linear { young_mpa: 12.0, poisson: 0.45 };
        assert_eq!(sclera.switched_to("neo-hookean"), Some(Material::NeoHookean { young_mpa: 12.0, poisson: 0.45 }));
        let back = Material::NeoHookean { young_mpa: 12.0, poisson: 0.45 }.switched_to("linear");
        assert_eq!(back, Some(sclera));
        assert_eq!(demiray.switched_to("plasticine"), None);
    }
}
