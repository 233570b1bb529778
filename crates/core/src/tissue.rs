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
        _ => (f64::NEG_INFINITY, f64::INFINITY),
    }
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
}

impl Material {
    /// The defaults of each model (the patient file's absent fields), None for an unknown name. Every
    /// model's small-strain shear and bulk moduli are the linear default's (E 3 MPa, nu 0.45: mu 1.034,
    /// K 10 MPa), so switching the model changes only how the tissue stiffens, except HGO, whose constants
    /// are the published set of `docs/model.md`. The stiffening constants (exponential k1, Demiray gamma)
    /// are not fitted to a measured curve yet (`docs/model.md`).
    pub fn default_for(model: &str) -> Option<Material> {
        let (e, nu) = (3.0, 0.45);
        let mu = e / (2.0 * (1.0 + nu));
        let bulk = e / (3.0 * (1.0 - 2.0 * nu));
        Some(match model {
            "linear" => Material::Linear { young_mpa: e, poisson: nu },
            "neo-hookean" => Material::NeoHookean { young_mpa: e, poisson: nu },
            "mooney-rivlin" => Material::MooneyRivlin { c10_mpa: 0.4 * mu, c01_mpa: 0.1 * mu, bulk_mpa: bulk },
            "exponential" => Material::Exponential { g_mpa: mu / 2.2, k1: 1000.0, k2: 0.1, bulk_mpa: bulk },
            "demiray" => Material::Demiray { mu_mpa: mu, gamma: 20.0, bulk_mpa: bulk },
            "hgo" => Material::Hgo { c10_mpa: 0.08, k1_mpa: 0.055, k2: 750.0, kappa: 0.0, bulk_mpa: 5.5 },
            _ => return None,
        })
    }

    /// Every model's name, in the patient file's spelling.
    pub const MODELS: [&'static str; 6] = ["linear", "neo-hookean", "mooney-rivlin", "exponential", "demiray", "hgo"];

    /// The model's name as the patient file spells it.
    pub fn model_name(&self) -> &'static str {
        match self {
            Material::Linear { .. } => "linear",
            Material::NeoHookean { .. } => "neo-hookean",
            Material::MooneyRivlin { .. } => "mooney-rivlin",
            Material::Exponential { .. } => "exponential",
            Material::Demiray { .. } => "demiray",
            Material::Hgo { .. } => "hgo",
        }
    }

    pub fn is_linear(&self) -> bool {
        matches!(self, Material::Linear { .. })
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
            _ => Ok(()),
        }
    }

    /// Set the parameter `name` to `v`; false when the model has no such parameter.
    pub fn set(&mut self, name: &str, v: f64) -> bool {
        let slot = match (self, name) {
            (Material::Linear { young_mpa, .. } | Material::NeoHookean { young_mpa, .. }, "young_mpa") => young_mpa,
            (Material::Linear { poisson, .. } | Material::NeoHookean { poisson, .. }, "poisson") => poisson,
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
/// measured one.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Reference {
    #[default]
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
