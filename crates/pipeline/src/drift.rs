//! Estimating the device clock against the receiver clock from (sample index, receive time).

/// Online least-squares line `rx_time ≈ offset + period · index` over all packets.
///
/// Sums are kept relative to the first observation so that hours of data at µs resolution do
/// not lose precision. The slope is the device's true sample period measured in receiver
/// seconds; its ratio to the nominal period is the device crystal's frequency error.
#[derive(Debug, Clone, Default)]
pub struct DriftEstimator {
    origin: Option<(u64, f64)>,
    n: f64,
    sx: f64,
    sy: f64,
    sxx: f64,
    sxy: f64,
}

impl DriftEstimator {
    /// Adds one observation: sample `index` was received at `rx_time_s` (receiver clock, s).
    pub fn add(&mut self, index: u64, rx_time_s: f64) {
        let (i0, t0) = *self.origin.get_or_insert((index, rx_time_s));
        let x = index as f64 - i0 as f64;
        let y = rx_time_s - t0;
        self.n += 1.0;
        self.sx += x;
        self.sy += y;
        self.sxx += x * x;
        self.sxy += x * y;
    }

    /// Estimated sample period in receiver seconds, once the fit is determined.
    pub fn period_s(&self) -> Option<f64> {
        let d = self.n * self.sxx - self.sx * self.sx;
        if self.n < 2.0 || d <= 0.0 {
            return None;
        }
        let slope = (self.n * self.sxy - self.sx * self.sy) / d;
        (slope.is_finite() && slope > 0.0).then_some(slope)
    }

    /// Device clock frequency error relative to `nominal_period_s`, ppm (positive: the
    /// device's clock runs fast, its samples come more often than nominal).
    pub fn drift_ppm(&self, nominal_period_s: f64) -> Option<f64> {
        self.period_s().map(|p| (nominal_period_s / p - 1.0) * 1e6)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_a_50_ppm_fast_clock_despite_latency_jitter() {
        let nominal = 1.0 / 640.0;
        let true_period = nominal / (1.0 + 50e-6);
        let mut d = DriftEstimator::default();
        // One packet per 4 samples for an hour; ±200 µs deterministic jitter.
        for k in 0..(640 * 3600 / 4u64) {
            let idx = 1000 + 4 * k + 3;
            let jitter = (((k * 7919) % 401) as f64 - 200.0) * 1e-6;
            d.add(idx, 12.5 + idx as f64 * true_period + 0.002 + jitter);
        }
        let ppm = d.drift_ppm(nominal).unwrap();
        assert!((ppm - 50.0).abs() < 0.5, "{ppm}");
    }
}
