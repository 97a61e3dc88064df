//! The sample schedule: an exact rate from the 32768 Hz ACLK with integer compare steps.
//!
//! 32768 / 640 = 51.2 ticks is not an integer. Sample k fires at tick `floor(k · 32768 / rate)`
//! (a Bresenham/phase-accumulator step): at 640 Hz the steps are 51, 51, 51, 51, 52 ticks,
//! 256 ticks per 5 samples, so the long-run rate is exactly 640 Hz of the crystal and the
//! jitter is < 1 tick (30.5 µs). Only integer adds: an accumulator of the remainder.

/// ACLK crystal frequency, Hz.
pub const ACLK_HZ: u32 = 32_768;

/// Compare-tick generator for one sample rate.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SampleSchedule {
    rate: u32,
    whole: u32,
    frac: u32,
    acc: u32,
    next: u32,
}

impl SampleSchedule {
    /// Schedule for `rate_hz` samples/s (1..=ACLK_HZ) starting at tick `start`.
    pub const fn new(rate_hz: u16, start: u32) -> Self {
        let rate = if rate_hz == 0 { 1 } else { rate_hz as u32 };
        Self {
            rate,
            whole: ACLK_HZ / rate,
            frac: ACLK_HZ % rate,
            acc: 0,
            next: start,
        }
    }

    /// Tick of the next sample.
    pub const fn next_tick(&self) -> u32 {
        self.next
    }

    /// Step to the sample after the next one; returns the tick of the sample just passed.
    pub fn advance(&mut self) -> u32 {
        let now = self.next;
        self.acc += self.frac;
        let mut step = self.whole;
        if self.acc >= self.rate {
            self.acc -= self.rate;
            step += 1;
        }
        self.next = self.next.wrapping_add(step);
        now
    }

    /// Nominal period × 256 in ticks, rounded (the INFO field; 51.2 ticks → 13107).
    pub const fn period_ticks_x256(&self) -> u16 {
        let v = ((ACLK_HZ as u64) * 256 + (self.rate as u64) / 2) / self.rate as u64;
        if v > u16::MAX as u64 {
            u16::MAX
        } else {
            v as u16
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_640_hz_from_32768() {
        let mut s = SampleSchedule::new(640, 0);
        let steps: [u32; 5] = core::array::from_fn(|_| {
            let a = s.advance();
            s.next_tick() - a
        });
        assert_eq!(steps.iter().sum::<u32>(), 256);
        assert!(steps.iter().all(|&d| d == 51 || d == 52));
        for _ in 0..(640 * 10 - 5) {
            s.advance();
        }
        assert_eq!(s.next_tick(), 32768 * 10);
        assert_eq!(SampleSchedule::new(640, 0).period_ticks_x256(), 13107);
    }

    #[test]
    fn every_sample_at_floor_k_times_period() {
        let mut s = SampleSchedule::new(340, 7);
        for k in 0u64..5000 {
            assert_eq!(s.advance() as u64, 7 + k * 32768 / 340);
        }
    }
}
