//! The paper's numbers (its Sec. II) and the tolerances they are held to.

/// Slack time with tension control alone [h].
pub(crate) const SLACK_TIME_H: f64 = 6.65;
/// Deployed length at slack [km] (two figures: tolerance 10 %).
pub(crate) const SLACK_LENGTH_KM: f64 = 5.2;
/// Retrieval 100 km → 9 m with thrust, ε = 1.27 [h] ("approximately 10 h").
pub(crate) const RETRIEVAL_H: f64 = 10.0;
/// Total thrust impulse, ε = 1.27 [N·s].
pub(crate) const IMPULSE_N_S: f64 = 35_300.0;
/// Total thrust impulse, ε = 2.00 [N·s].
pub(crate) const IMPULSE_FAST_N_S: f64 = 45_444.0;
/// Terminal reel-in rate once the axial thruster is on [m/s].
pub(crate) const REEL_RATE_M_PER_S: f64 = 1.0;
/// End-of-stationkeeping in-plane angle [rad].
pub(crate) const SK_ALPHA_RAD: f64 = -0.05;
/// End-of-stationkeeping out-of-plane angle [rad].
pub(crate) const SK_BETA_RAD: f64 = 0.004;
/// The stationkeeping angles are quoted to one figure ("about -0.05 and 0.004 rad"): the
/// tolerance is their rounding interval, half a unit of the last digit, as a fraction.
pub(crate) const TOL_SK_ALPHA: f64 = 0.005 / 0.05;
/// As [`TOL_SK_ALPHA`] for β.
pub(crate) const TOL_SK_BETA: f64 = 0.0005 / 0.004;
/// Tolerance on every number but the slack length.
pub(crate) const TOL: f64 = 0.05;
/// Tolerance on the slack length.
pub(crate) const TOL_SLACK_LENGTH: f64 = 0.10;
