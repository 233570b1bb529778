//! The in-plane domain of the mesh (the corneal disk, or the disk out to a scleral shell's far edge) and
//! the tissue regions it is divided into.

/// Which tissue a part of the mesh is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Region {
    Cornea,
    /// The limbal zone, where cornea and sclera blend.
    Limbus,
    Sclera,
}

impl Region {
    pub const ALL: [Region; 3] = [Region::Cornea, Region::Limbus, Region::Sclera];

    pub fn name(self) -> &'static str {
        match self {
            Region::Cornea => "cornea",
            Region::Limbus => "limbus",
            Region::Sclera => "sclera",
        }
    }

    /// Position in `ALL`.
    pub fn index(self) -> usize {
        self as usize
    }
}

/// The in-plane domain: the corneal disk, or the disk out to the scleral shell's far edge with the limbus
/// and the end of the limbal zone as interior circles that the triangles do not cross.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Domain {
    pub limbus_mm: f64,
    pub shell: Option<ShellDomain>,
}

/// The shell part of a `Domain` (planar radii, mm).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShellDomain {
    pub zone_mm: f64,
    pub outer_mm: f64,
    /// Largest in-plane edge on the shell, reached growing from the cornea's far size at the limbus.
    pub max_size_mm: f64,
}

/// How fast the shell's elements grow away from the limbus (mm per mm).
const SHELL_GROWTH: f64 = 1.0;

impl Domain {
    pub fn disk(limbus_mm: f64) -> Self {
        Domain { limbus_mm, shell: None }
    }

    pub fn outer_mm(&self) -> f64 {
        self.shell.map_or(self.limbus_mm, |s| s.outer_mm)
    }

    /// Size far from cuts at planar radius r, for the cornea's far size `far_mm` (the size field's).
    pub(super) fn far_at(&self, far_mm: f64, r: f64) -> f64 {
        match self.shell {
            Some(s) if r > self.limbus_mm => {
                (far_mm + SHELL_GROWTH * (r - self.limbus_mm)).min(s.max_size_mm.max(far_mm))
            }
            _ => far_mm,
        }
    }

    /// The region of a triangle with centroid radius r.
    pub fn region_at(&self, r: f64) -> Region {
        match self.shell {
            Some(s) if r > s.zone_mm => Region::Sclera,
            Some(_) if r > self.limbus_mm => Region::Limbus,
            _ => Region::Cornea,
        }
    }
}
