//! The command line's names for the domain's choices. The core library knows nothing of clap: each enum here
//! mirrors one of the core's or the renderer's, variant for variant, and converts into it.

use clap::ValueEnum;

/// A clap value enum that mirrors a domain enum variant for variant and converts into it.
macro_rules! mirror {
    ($(#[$meta:meta])* $name:ident => $domain:ty { $($(#[$vmeta:meta])* $variant:ident),+ $(,)? }) => {
        $(#[$meta])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
        pub enum $name { $($(#[$vmeta])* $variant),+ }

        impl From<$name> for $domain {
            fn from(v: $name) -> Self {
                match v { $($name::$variant => <$domain>::$variant),+ }
            }
        }
    };
}

mirror!(
    /// The mesh a plan is solved on.
    MeshArg => keratoplan_core::mesh::Resolution { Preview, Standard, Fine }
);

mirror!(
    /// 6-node or 15-node wedges.
    OrderArg => keratoplan_core::mesh::ElementOrder { Linear, Quadratic }
);

mirror!(
    /// The fill-reducing ordering of the sparse solve.
    OrderingArg => keratoplan_core::fem::FillOrdering {
        /// The faster of the two for the model's size (AMD below 50k unknowns, nested dissection above).
        Auto,
        /// METIS nested dissection of the node graph.
        NestedDissection,
        /// faer's approximate minimum degree.
        Amd,
    }
);

mirror!(
    /// Which model: the cuts closed or open.
    StateArg => keratoplan_core::fem::State { Intact, Incised }
);

mirror!(
    /// A preset plan by name.
    PresetArg => keratoplan_core::plan::Preset {
        Empty, Rk4, Rk8, Arcs45, Arcs60, Arcs90, TCuts, RuizTrapezoid, Hexagonal,
    }
);

mirror!(
    /// The field a rendered picture shows.
    ViewArg => keratoplan_render::View {
        /// Axial refractive change, incised minus intact (D).
        Refraction,
        /// Displacement magnitude of the incised cornea (um).
        Displacement,
        /// Axial power of the incised cornea at IOP (D).
        Axial,
        /// Tangential power of the incised cornea at IOP (D).
        Tangential,
        /// Elevation of the incised cornea at IOP above its best-fit sphere (um, fitted over 8 mm).
        Elevation,
    }
);

mirror!(
    /// The camera of a rendered picture.
    CameraArg => keratoplan_render::CameraKind {
        /// The topographer's view: 0 deg right, 90 deg up.
        Top,
        /// Lit 3D.
        Orbit,
    }
);

mirror!(
    /// The step of an absolute diopter scale.
    StepArg => keratoplan_core::optics::DiopterStep {
        #[value(name = "0.5")]
        Half,
        #[value(name = "1.0")]
        One,
        #[value(name = "1.5")]
        OneAndHalf,
    }
);

/// How the curvature of a surface is taken.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum MethodArg {
    /// From the surface's derivatives.
    Analytic,
    /// The seed's discrete method: the circle through three successive points of a meridian.
    ThreePoint,
}

impl From<MethodArg> for keratoplan_core::optics::CurvatureMethod {
    fn from(m: MethodArg) -> Self {
        use keratoplan_core::optics::CurvatureMethod;
        match m {
            MethodArg::Analytic => CurvatureMethod::Analytic,
            MethodArg::ThreePoint => CurvatureMethod::ThreePointCircle,
        }
    }
}
