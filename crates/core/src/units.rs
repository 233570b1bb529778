//! Units and constants below every stage: the code works in millimetres, MPa (N/mm^2) and newtons.

/// One mmHg in MPa: IOP is entered in mmHg.
pub const MMHG_TO_MPA: f64 = 1.333_22e-4;

/// Keratometric power constant: (1.3375 - 1) * 1000, so P [D] = 337.5 / R [mm].
pub const KERATOMETRIC_INDEX_CONSTANT: f64 = 337.5;
