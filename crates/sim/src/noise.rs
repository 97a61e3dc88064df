//! Stochastic error processes of one sensor axis: white noise, bias instability and random walk.
//!
//! Bias instability is a *flicker approximation*: a sum of first-order Gauss–Markov (GM) processes
//! with equal variance and correlation times spaced geometrically between `corr_time_s[0]` and
//! `corr_time_s[1]`. Equal-variance GM poles spaced evenly in log-frequency have a PSD close to
//! 1/f between the corner frequencies, so the Allan deviation has a flat floor there, like the
//! flicker floor the paper reads its "drift" from. The variance is scaled so that the Allan
//! deviation of the bias process *alone* equals `bias_instability` at the geometric centre of the
//! band (see [`gm_allan_variance`]); ripple over the band is a few per cent (tested).
//!
//! Relation to the IEEE flicker coefficient: a pure 1/f process of coefficient B has an Allan floor
//! of `B·sqrt(2 ln 2 / π) ≈ 0.664 B`. The paper (Section IV-C) defines "drift" as the *value* of the
//! Allan-deviation minimum, so our `bias_instability` is that floor value, not B.

use rand::Rng;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

/// Maximum number of Gauss–Markov poles in the flicker approximation.
pub const MAX_POLES: usize = 4;

/// Noise parameters of one axis (units of the sensor's SI quantity `u`: m/s² or rad/s or µT).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AxisNoise {
    /// White-noise density N, u/√Hz: the Allan deviation at τ = 1 s of the white part.
    pub white_density: f64,
    /// Bias instability, u: Allan-deviation floor of the bias process alone.
    pub bias_instability: f64,
    /// Correlation-time band of the flicker approximation, s: `[shortest, longest]`.
    pub corr_time_s: [f64; 2],
    /// Number of Gauss–Markov poles spanning the band (1..=4).
    pub poles: usize,
    /// Rate random walk K, u/√s (Allan slope +1/2: σ(τ) = K·sqrt(τ/3)).
    pub random_walk: f64,
}

/// Allan variance of a stationary first-order Gauss–Markov process of variance `var` and
/// correlation time `tc` at averaging time `tau` (exact, from its autocorrelation).
pub fn gm_allan_variance(var: f64, tc: f64, tau: f64) -> f64 {
    let x = tau / tc;
    if x < 1e-4 {
        // series: 2/3 x³ / x² (avoids cancellation)
        return var * (2.0 / 3.0) * x;
    }
    var * (2.0 * x - 3.0 + 4.0 * (-x).exp() - (-2.0 * x).exp()) / (x * x)
}

impl AxisNoise {
    /// Correlation times of the poles, s.
    pub fn pole_times(&self) -> ([f64; MAX_POLES], usize) {
        let n = self.poles.clamp(1, MAX_POLES);
        let mut t = [0.0; MAX_POLES];
        let [lo, hi] = self.corr_time_s;
        for (i, ti) in t.iter_mut().enumerate().take(n) {
            *ti = if n == 1 {
                (lo * hi).sqrt()
            } else {
                lo * (hi / lo).powf(i as f64 / (n - 1) as f64)
            };
        }
        (t, n)
    }

    /// Averaging time at which the bias process's Allan deviation is matched, s.
    pub fn match_tau(&self) -> f64 {
        // a single GM peaks at τ ≈ 1.89 Tc; use the geometric centre of the band
        1.89 * (self.corr_time_s[0] * self.corr_time_s[1]).sqrt()
    }

    /// Variance of each Gauss–Markov pole, u².
    pub fn pole_variance(&self) -> f64 {
        let (t, n) = self.pole_times();
        let tau = self.match_tau();
        let unit: f64 = t[..n]
            .iter()
            .map(|&tc| gm_allan_variance(1.0, tc, tau))
            .sum();
        if unit > 0.0 {
            self.bias_instability * self.bias_instability / unit
        } else {
            0.0
        }
    }

    /// Allan variance of the modelled process (white + bias + random walk, no quantisation) at τ, u².
    pub fn allan_variance(&self, tau: f64) -> f64 {
        let (t, n) = self.pole_times();
        let v = self.pole_variance();
        let bias: f64 = t[..n].iter().map(|&tc| gm_allan_variance(v, tc, tau)).sum();
        self.white_density.powi(2) / tau + bias + self.random_walk.powi(2) * tau / 3.0
    }
}

/// Running state of one axis's noise, advanced once per sample at a fixed sample interval.
#[derive(Clone, Debug)]
pub struct AxisNoiseState {
    white_sigma: f64,
    phi: [f64; MAX_POLES],
    drive: [f64; MAX_POLES],
    gm: [f64; MAX_POLES],
    poles: usize,
    rw_step: f64,
    rw: f64,
}

impl AxisNoiseState {
    /// State for samples taken every `dt` seconds; the GM poles start in their stationary
    /// distribution so that the bias does not "warm up".
    pub fn new<R: Rng>(p: &AxisNoise, dt: f64, rng: &mut R) -> Self {
        let (t, n) = p.pole_times();
        let var = p.pole_variance();
        let sd = var.sqrt();
        let mut s = Self {
            // discrete white noise with Allan deviation N/√τ: σ_d = N/√dt
            white_sigma: p.white_density / dt.sqrt(),
            phi: [0.0; MAX_POLES],
            drive: [0.0; MAX_POLES],
            gm: [0.0; MAX_POLES],
            poles: if p.bias_instability > 0.0 { n } else { 0 },
            rw_step: p.random_walk * dt.sqrt(),
            rw: 0.0,
        };
        for (i, &tc) in t.iter().enumerate().take(s.poles) {
            let phi = (-dt / tc).exp();
            s.phi[i] = phi;
            s.drive[i] = sd * (1.0 - phi * phi).sqrt();
            s.gm[i] = sd * rng.sample::<f64, _>(StandardNormal);
        }
        s
    }

    /// Advance one sample and return the noise value to add, u.
    #[inline]
    pub fn next<R: Rng>(&mut self, rng: &mut R) -> f64 {
        let mut v = self.white_sigma * rng.sample::<f64, _>(StandardNormal);
        for i in 0..self.poles {
            self.gm[i] =
                self.phi[i] * self.gm[i] + self.drive[i] * rng.sample::<f64, _>(StandardNormal);
            v += self.gm[i];
        }
        if self.rw_step > 0.0 {
            self.rw += self.rw_step * rng.sample::<f64, _>(StandardNormal);
            v += self.rw;
        }
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(b: f64) -> AxisNoise {
        AxisNoise {
            white_density: 0.0,
            bias_instability: b,
            corr_time_s: [5.0, 2000.0],
            poles: 4,
            random_walk: 0.0,
        }
    }

    #[test]
    fn gm_allan_peak_is_0_618_sigma_at_1_89_tc() {
        let peak = (1..4000)
            .map(|i| gm_allan_variance(1.0, 1.0, i as f64 * 0.001))
            .fold(0.0, f64::max);
        assert!((peak.sqrt() - 0.6182).abs() < 1e-3, "{}", peak.sqrt());
    }

    #[test]
    fn flicker_floor_is_flat_and_matches_bias_instability() {
        let n = p(4e-5);
        let (t, _) = n.pole_times();
        // over the inner band the Allan deviation stays within 10 % of the configured floor
        let mut tau = t[0] * 2.0;
        while tau < t[3] {
            let ad = n.allan_variance(tau).sqrt();
            assert!((ad / 4e-5 - 1.0).abs() < 0.10, "tau {tau}: {ad}");
            tau *= 1.3;
        }
        assert!((n.allan_variance(n.match_tau()).sqrt() / 4e-5 - 1.0).abs() < 1e-9);
    }
}
