//! The radio channel between the device and the receiver: independent loss, Gilbert–Elliott
//! bursty loss and bit errors at a bit-error rate. The channel records exactly what it injected.

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// Channel parameters (all probabilities per packet unless said otherwise).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ChannelConfig {
    /// Independent packet-loss probability.
    pub loss: f64,
    /// Gilbert–Elliott: probability of moving good → bad per packet (0 disables bursts).
    pub ge_p_good_bad: f64,
    /// Gilbert–Elliott: probability of moving bad → good per packet.
    pub ge_p_bad_good: f64,
    /// Loss probability in the bad state (the good state adds none beyond `loss`).
    pub ge_loss_bad: f64,
    /// Bit-error rate over the packet bytes after the sync word (length .. CRC).
    pub ber: f64,
}

impl Default for ChannelConfig {
    fn default() -> Self {
        Self {
            loss: 0.0,
            ge_p_good_bad: 0.0,
            ge_p_bad_good: 0.5,
            ge_loss_bad: 1.0,
            ber: 0.0,
        }
    }
}

/// What the channel did, counted per packet.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct ChannelStats {
    /// Packets offered.
    pub sent: u64,
    /// Packets erased (independent or burst loss).
    pub lost: u64,
    /// Of those, lost in the Gilbert–Elliott bad state.
    pub lost_burst: u64,
    /// Packets delivered with at least one flipped bit.
    pub corrupted: u64,
    /// Bits flipped in delivered packets.
    pub bit_errors: u64,
}

/// Fate of one packet.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Fate {
    /// Not received at all.
    Lost,
    /// Received; `bit_errors` bits were flipped in place.
    Delivered {
        /// Number of flipped bits.
        bit_errors: u32,
    },
}

/// The channel state.
#[derive(Clone, Debug)]
pub struct Channel {
    cfg: ChannelConfig,
    rng: ChaCha8Rng,
    bad: bool,
    /// Bits until the next bit error (geometric skip, so clean bits cost nothing).
    gap: u64,
    stats: ChannelStats,
}

impl Channel {
    /// A channel in the good state.
    pub fn new(cfg: ChannelConfig, mut rng: ChaCha8Rng) -> Self {
        let gap = Self::draw_gap(cfg.ber, &mut rng);
        Self {
            cfg,
            rng,
            bad: false,
            gap,
            stats: ChannelStats::default(),
        }
    }

    fn draw_gap(ber: f64, rng: &mut ChaCha8Rng) -> u64 {
        if ber <= 0.0 {
            return u64::MAX;
        }
        if ber >= 1.0 {
            return 0;
        }
        // number of clean bits before the next error: geometric(ber)
        let u: f64 = rng.random::<f64>();
        let g = ((1.0 - u).ln() / (1.0 - ber).ln()).floor();
        if g >= u64::MAX as f64 {
            u64::MAX
        } else {
            g as u64
        }
    }

    /// What was injected so far.
    pub fn stats(&self) -> &ChannelStats {
        &self.stats
    }

    /// Send one over-air frame (length byte .. CRC); flips bits in place when delivered.
    pub fn transmit(&mut self, frame: &mut [u8]) -> Fate {
        self.stats.sent += 1;
        let c = &self.cfg;
        if c.ge_p_good_bad > 0.0 {
            let p = if self.bad {
                c.ge_p_bad_good
            } else {
                c.ge_p_good_bad
            };
            if self.rng.random::<f64>() < p {
                self.bad = !self.bad;
            }
        }
        let burst = self.bad && self.rng.random::<f64>() < c.ge_loss_bad;
        let indep = c.loss > 0.0 && self.rng.random::<f64>() < c.loss;
        if burst || indep {
            self.stats.lost += 1;
            if burst {
                self.stats.lost_burst += 1;
            }
            return Fate::Lost;
        }
        let bits = frame.len() as u64 * 8;
        let mut pos = 0u64;
        let mut flipped = 0u32;
        loop {
            let remaining = bits - pos;
            if self.gap >= remaining {
                self.gap -= remaining;
                break;
            }
            pos += self.gap;
            frame[(pos / 8) as usize] ^= 0x80 >> (pos % 8);
            flipped += 1;
            pos += 1;
            self.gap = Self::draw_gap(self.cfg.ber, &mut self.rng);
        }
        if flipped > 0 {
            self.stats.corrupted += 1;
            self.stats.bit_errors += u64::from(flipped);
        }
        Fate::Delivered {
            bit_errors: flipped,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn bit_error_rate_matches_configuration() {
        let cfg = ChannelConfig {
            ber: 1e-3,
            ..ChannelConfig::default()
        };
        let mut ch = Channel::new(cfg, ChaCha8Rng::seed_from_u64(3));
        let mut total = 0u64;
        for _ in 0..20_000 {
            let mut f = [0u8; 56];
            ch.transmit(&mut f);
            total += f.iter().map(|b| u64::from(b.count_ones())).sum::<u64>();
        }
        let n_bits = 20_000.0 * 56.0 * 8.0;
        let expect = n_bits * 1e-3;
        // binomial: 5 σ
        assert!(
            (total as f64 - expect).abs() < 5.0 * expect.sqrt(),
            "{total} vs {expect}"
        );
        assert_eq!(total, ch.stats().bit_errors);
    }

    #[test]
    fn gilbert_elliott_loss_rate_and_burst_length() {
        // stationary P(bad) = p_gb / (p_gb + p_bg) = 0.01/0.11; mean burst length 1/p_bg = 10
        let cfg = ChannelConfig {
            ge_p_good_bad: 0.01,
            ge_p_bad_good: 0.1,
            ge_loss_bad: 1.0,
            ..Default::default()
        };
        let mut ch = Channel::new(cfg, ChaCha8Rng::seed_from_u64(5));
        let n = 200_000;
        let (mut runs, mut prev) = (0u64, false);
        for _ in 0..n {
            let lost = ch.transmit(&mut [0u8; 8]) == Fate::Lost;
            if lost && !prev {
                runs += 1;
            }
            prev = lost;
        }
        let p = ch.stats().lost as f64 / n as f64;
        let want = 0.01 / 0.11;
        // bursts are correlated: ~ n/(mean burst 10) independent runs → generous 5σ on runs
        let sd = (want * (1.0 - want) / (n as f64 / 20.0)).sqrt();
        assert!((p - want).abs() < 5.0 * sd, "{p} vs {want}");
        let mean_burst = ch.stats().lost as f64 / runs as f64;
        assert!((mean_burst - 10.0).abs() < 1.0, "{mean_burst}");
    }
}
