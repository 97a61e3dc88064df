//! Extending wrapping hardware counters to monotonic 64-bit counts.

/// Unwraps the 16-bit sample counter (640 Hz, wraps every 102.4 s) to a 64-bit sample index.
///
/// A forward step is taken as the smallest one modulo 2^16; when a longer silence could hide
/// whole wraps, the elapsed receiver time decides how many (see [`CounterUnwrapper::unwrap`]).
#[derive(Debug, Clone, Default)]
pub struct CounterUnwrapper {
    last: Option<(u64, f64)>,
}

/// Result of unwrapping one counter value.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Step {
    /// The first value seen.
    First(u64),
    /// A new index at or after the last one.
    Forward(u64),
    /// A value that lies behind the last one (a duplicate or stale packet).
    Behind(u64),
}

impl CounterUnwrapper {
    /// Unwraps `counter` observed at receiver time `rx_time_s` for a sample period
    /// `period_s`. Returns the 64-bit index.
    pub fn unwrap(&mut self, counter: u16, rx_time_s: f64, period_s: f64) -> Step {
        let Some((last, last_t)) = self.last else {
            let idx = u64::from(counter);
            self.last = Some((idx, rx_time_s));
            return Step::First(idx);
        };
        let last_low = (last & 0xFFFF) as u16;
        let delta = counter.wrapping_sub(last_low);
        // Half the counter range back counts as "behind" (duplicates, reordering).
        if delta >= 0x8000 {
            let back = u64::from(0u16.wrapping_sub(delta));
            return Step::Behind(last.saturating_sub(back));
        }
        let mut forward = u64::from(delta);
        let elapsed = rx_time_s - last_t;
        if period_s > 0.0 && elapsed.is_finite() && elapsed > 0.0 {
            let expected = elapsed / period_s;
            let wraps = ((expected - forward as f64) / 65536.0).round();
            if (1.0..1e9).contains(&wraps) {
                forward += (wraps as u64) << 16;
            }
        }
        let idx = last + forward;
        self.last = Some((idx, rx_time_s));
        Step::Forward(idx)
    }

    /// The last index returned as first or forward.
    pub fn last(&self) -> Option<u64> {
        self.last.map(|(i, _)| i)
    }
}

/// Unwraps a 32-bit µs clock (the receiver's, wraps every 71.6 min) to 64 bits, assuming
/// consecutive readings are less than one wrap apart (status frames arrive every second).
#[derive(Debug, Clone, Default)]
pub struct Wrap32 {
    last: Option<u64>,
}

impl Wrap32 {
    /// The 64-bit value of `raw`.
    pub fn unwrap(&mut self, raw: u32) -> u64 {
        let v = match self.last {
            None => u64::from(raw),
            Some(last) => {
                let delta = raw.wrapping_sub((last & 0xFFFF_FFFF) as u32);
                if delta < 0x8000_0000 {
                    last + u64::from(delta)
                } else {
                    // A slightly older stamp (frames are not strictly ordered by stamp).
                    return last.saturating_sub(u64::from(0u32.wrapping_sub(delta)));
                }
            }
        };
        self.last = Some(v);
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const P: f64 = 1.0 / 640.0;

    #[test]
    fn counter_unwraps_across_the_16_bit_boundary() {
        let mut u = CounterUnwrapper::default();
        assert_eq!(u.unwrap(65532, 0.0, P), Step::First(65532));
        assert_eq!(u.unwrap(0, 4.0 * P, P), Step::Forward(65536));
        assert_eq!(u.unwrap(4, 8.0 * P, P), Step::Forward(65540));
    }

    #[test]
    fn long_silence_counts_whole_wraps_from_receiver_time() {
        let mut u = CounterUnwrapper::default();
        u.unwrap(100, 0.0, P);
        // 250 s of silence = 160000 samples = 2 wraps + 28928.
        let counter = ((100 + 160_000) % 65536) as u16;
        assert_eq!(u.unwrap(counter, 250.0, P), Step::Forward(100 + 160_000));
    }

    #[test]
    fn duplicates_are_behind() {
        let mut u = CounterUnwrapper::default();
        u.unwrap(10, 0.0, P);
        u.unwrap(14, 4.0 * P, P);
        assert_eq!(u.unwrap(10, 5.0 * P, P), Step::Behind(10));
    }

    #[test]
    fn receiver_clock_unwraps() {
        let mut w = Wrap32::default();
        assert_eq!(w.unwrap(u32::MAX - 10), u64::from(u32::MAX - 10));
        assert_eq!(w.unwrap(5), u64::from(u32::MAX) + 6);
        assert_eq!(
            w.unwrap(3),
            u64::from(u32::MAX) + 4,
            "older stamp does not wrap forward"
        );
    }
}
