//! The sample type, the [`Motion`] trait and grid sampling.

use nalgebra::{UnitQuaternion, Vector3};

/// Standard gravity (m/s²), the default gravity magnitude of every scenario.
pub const STANDARD_GRAVITY: f64 = 9.80665;

/// What the experimenter knows about an instant (labels for calibration and tracking tests).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Label {
    /// Static calibration pose number (cube: 1–12 as in paper Fig. 13) while dwelling in it.
    pub pose: Option<u32>,
    /// Commanded rotation-table rate, body frame (rad/s), while the rate is constant.
    pub w_ref: Option<Vector3<f64>>,
    /// True when the sensor is exactly at rest (zero velocity and zero angular rate).
    pub stationary: bool,
}

/// One instant of true motion. Navigation frame: right-handed, z up (ENU-like), origin at start.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TruthSample {
    /// Time (s) since the start of the scenario.
    pub t: f64,
    /// Position (m), navigation frame.
    pub pos: Vector3<f64>,
    /// Velocity (m/s), navigation frame.
    pub vel: Vector3<f64>,
    /// Attitude: rotates body vectors into the navigation frame.
    pub q_nb: UnitQuaternion<f64>,
    /// True angular rate of the body relative to the navigation frame, body frame (rad/s).
    pub omega_b: Vector3<f64>,
    /// True specific force (a − g), body frame (m/s²); at rest ≈ `R_nbᵀ·(0, 0, +g)`.
    pub f_b: Vector3<f64>,
    /// Ambient temperature (°C).
    pub temp_c: f64,
    /// Labels (pose number, commanded rate, stationarity).
    pub label: Label,
}

/// A scenario's true motion: a deterministic, smooth function of time on `[0, duration_s]`.
///
/// Times outside the interval are clamped (every scenario starts and ends at rest); a NaN time
/// is treated as 0.
pub trait Motion: Send + Sync {
    /// Length of the scenario (s).
    fn duration_s(&self) -> f64;
    /// The true state at time `t` (s). Must not allocate.
    fn sample(&self, t: f64) -> TruthSample;
}

/// Samples `m` at `t = i / rate_hz` for `i = 0, 1, …` while `t <= duration_s`.
///
/// A non-positive or non-finite rate yields no samples. Times are computed from the index (no
/// accumulated rounding).
pub fn sample_grid(m: &dyn Motion, rate_hz: f64) -> impl Iterator<Item = TruthSample> + '_ {
    let n = if rate_hz.is_finite() && rate_hz > 0.0 {
        // Small tolerance so that a duration that is an exact multiple of the period includes its
        // end sample despite rounding.
        let last = (m.duration_s() * rate_hz * (1.0 + 1e-12)).floor();
        if last.is_finite() && last >= 0.0 {
            last as u64 + 1
        } else {
            0
        }
    } else {
        0
    };
    (0..n).map(move |i| m.sample(i as f64 / rate_hz))
}

/// Clamps a query time into `[0, duration]` (NaN → 0).
pub(crate) fn clamp_time(t: f64, duration: f64) -> f64 {
    if t > 0.0 { t.min(duration) } else { 0.0 }
}
