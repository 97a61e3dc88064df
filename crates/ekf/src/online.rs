//! Online (causal, per-sample) tracking for live data: the batch driver's results, one sample
//! at a time, after a fixed delay.
//!
//! The windowed stance detectors look ahead: the window of the SHOE/ARE/MV statistic is centred
//! on the sample, and the adaptive detector also takes the quietest and busiest statistic over
//! ±`span`/2 around it. The tracker therefore returns the state of sample k when sample
//! k + [`OnlineTracker::latency_samples`] arrives, which makes it give exactly (bit for bit) the
//! states of [`track::track`] run on the same samples at the same nominal
//! rate, including the end of the recording once [`OnlineTracker::finish`] drains it. At 640 Hz
//! the default adaptive detector delays by 407 samples (0.64 s), fixed-window SHOE by 63
//! (the 0.1 s alignment window dominates), the gyro-norm detector by 63.
//!
//! Memory is allocated once in [`OnlineTracker::new`] (a ring of the next power of two ≥ latency +
//! window samples, ≈ 45 KiB at 640 Hz, and the detector's windows); [`OnlineTracker::push`] does not allocate.

use nalgebra::Vector3;

use crate::detect::extremes::SlidingExtremes;
use crate::detect::{self, Detector, adaptive, stats};
use crate::track::{self, Runner, TrackConfig, TrackReport};
use crate::{Error, ImuSample, NavState};

/// Longest detector window, adaptive span or alignment window the online tracker takes, in
/// samples (27 min at 640 Hz): its rings hold that span per device.
pub const MAX_SPAN_SAMPLES: usize = 1 << 20;

/// The state returned per sample: position (m), velocity (m/s), attitude and stance flag.
pub type PoseOut = NavState;

/// Which statistic the detector thresholds.
#[derive(Debug, Clone, Copy)]
enum Stat {
    Shoe { ia: f64, ig: f64 },
    Are,
    Mv,
}

#[derive(Debug, Clone, Copy)]
enum Rule {
    /// ‖ω‖ < threshold, per sample.
    GyroNorm(f64),
    /// Windowed statistic below a fixed threshold.
    Fixed(f64),
    /// SHOE statistic below the adaptive threshold; `half` = span half width (samples).
    Adaptive {
        bounds: adaptive::LogBounds,
        half: usize,
    },
}

/// Incremental detector state: statistic values in a ring, sliding extremes for the adaptive
/// threshold.
struct DetectorState {
    rule: Rule,
    stat: Stat,
    /// Statistic window (samples).
    w: usize,
    /// Ring of the statistic for sample indices `n_t - ring.len() .. n_t`; its length is a
    /// power of two so that indexing is a mask, not a division.
    ring: Vec<f64>,
    /// Statistic computed for samples `0..n_t`.
    n_t: usize,
    /// The adaptive threshold's quietest and busiest statistic around each sample.
    ext: SlidingExtremes,
    /// SHOE window sums, slid from one sample's window to the next.
    slider: stats::ShoeSlider,
    /// (bits of the statistic, its log) of the last quietest and busiest values: the extremes
    /// stay the same for many samples, so their logarithms are taken once.
    ln_lo: (u64, f64),
    ln_hi: (u64, f64),
    /// The adaptive threshold of `ln_lo` and `ln_hi` (SHOE scale).
    threshold: f64,
}

/// Per-sample zero-velocity-aided tracker; see the [module docs](self).
pub struct OnlineTracker {
    cfg: TrackConfig,
    rate_hz: f64,
    n_align: usize,
    latency: usize,
    /// Sample i is stored at `i & mask` (the ring's length is a power of two).
    mask: usize,
    buf: Vec<ImuSample>,
    /// Copies of the last sample in and the last one processed: with a thousand devices their
    /// ring slots have left the cache by the next packet, these travel with the struct.
    last_in: ImuSample,
    last_out: ImuSample,
    n_in: usize,
    n_out: usize,
    duplicates: usize,
    stance_count: usize,
    det: DetectorState,
    runner: Option<Runner>,
    gravity: f64,
    failed: Option<Error>,
    finished: bool,
}

impl OnlineTracker {
    /// Tracker for samples at nominal rate `rate_hz` (Hz; window lengths in samples are taken
    /// from it, as the batch driver takes them from the median time step).
    ///
    /// `cfg.gyro_bias_from_rest` is rejected: it needs up to 10 s of look-ahead.
    pub fn new(cfg: &TrackConfig, rate_hz: f64) -> Result<Self, Error> {
        track::check_config(cfg)?;
        cfg.detector.validate()?;
        if !(rate_hz.is_finite() && rate_hz > 0.0) {
            return Err(Error::Config(format!(
                "sample rate must be > 0, got {rate_hz}"
            )));
        }
        if cfg.gyro_bias_from_rest {
            return Err(Error::Config(
                "gyro_bias_from_rest needs up to 10 s of look-ahead and is offline only".into(),
            ));
        }
        let (rule, stat, w) = match &cfg.detector {
            Detector::GyroNorm { threshold } => (Rule::GyroNorm(*threshold), Stat::Are, 1),
            Detector::Shoe {
                window,
                weights,
                threshold,
            } => {
                let (ia, ig) = stats::shoe_inverse_weights(weights);
                (
                    Rule::Fixed(*threshold),
                    Stat::Shoe { ia, ig },
                    detect::window_samples(*window, rate_hz),
                )
            }
            Detector::Are { window, threshold } => (
                Rule::Fixed(*threshold),
                Stat::Are,
                detect::window_samples(*window, rate_hz),
            ),
            Detector::Mv { window, threshold } => (
                Rule::Fixed(*threshold),
                Stat::Mv,
                detect::window_samples(*window, rate_hz),
            ),
            Detector::Adaptive(a) => {
                let (ia, ig) = stats::shoe_inverse_weights(&a.weights);
                (
                    Rule::Adaptive {
                        bounds: adaptive::LogBounds::of(a),
                        half: adaptive::span_half(rate_hz, a),
                    },
                    Stat::Shoe { ia, ig },
                    detect::window_samples(a.window, rate_hz),
                )
            }
        };
        let n_align = detect::window_samples(cfg.align_window, rate_hz);
        // Sample k needs the statistic up to k + half, whose window ends at k + half + w − w/2 − 1
        // (or at w − 1 near the start), and the filter needs the alignment window.
        let half = match rule {
            Rule::Adaptive { half, .. } => half,
            _ => 0,
        };
        // The rings are sized by these spans: a configuration (from a file or Python) asking
        // for hours of look-ahead is refused here rather than allocated per device.
        for (what, n) in [
            ("detector window", w),
            ("adaptive span", half.saturating_mul(2)),
            ("alignment window", n_align),
        ] {
            if n > MAX_SPAN_SAMPLES {
                return Err(Error::Config(format!(
                    "{what} of {n} samples at {rate_hz} Hz is longer than the online tracker's \
                     {MAX_SPAN_SAMPLES} samples"
                )));
            }
        }
        let look = match rule {
            Rule::GyroNorm(_) => 0,
            _ => (half + w - w / 2 - 1).max(w - 1),
        };
        let latency = look.max(n_align - 1);
        // The ring must hold the alignment window and the delayed sample's look-ahead, and the
        // SHOE sums may be recomputed from up to REFRESH − 1 samples before a window's start.
        let cap = (latency + w + 2 + stats::REFRESH)
            .max(n_align)
            .next_power_of_two();
        let ring_len = (2 * half + 4).next_power_of_two();
        let zero = ImuSample::new(0.0, Vector3::zeros(), Vector3::zeros());
        Ok(Self {
            cfg: cfg.clone(),
            rate_hz,
            n_align,
            latency,
            mask: cap - 1,
            buf: vec![zero; cap],
            last_in: zero,
            last_out: zero,
            n_in: 0,
            n_out: 0,
            duplicates: 0,
            stance_count: 0,
            det: DetectorState {
                rule,
                stat,
                w,
                ring: vec![0.0; ring_len],
                n_t: 0,
                ext: SlidingExtremes::new(2 * half + 1),
                slider: stats::ShoeSlider::default(),
                // A NaN's bits: no statistic has them, so the first extremes take their log.
                ln_lo: (u64::MAX, 0.0),
                ln_hi: (u64::MAX, 0.0),
                threshold: 0.0,
            },
            runner: None,
            gravity: 0.0,
            failed: None,
            finished: false,
        })
    }

    /// Hints the CPU to fetch what the next few [`push`](Self::push) calls will touch: the
    /// filter state and covariance, and the ring slots of the samples that come in, go out and
    /// leave the detector window. It changes nothing else.
    ///
    /// For a caller that interleaves many trackers: call it for the tracker whose samples come
    /// next while the current ones are pushed, and [`prefetch_head`](Self::prefetch_head) for
    /// the one after. With a thousand devices each tracker's state has left the cache by its
    /// next packet; fetched ahead, it arrives while other work is done instead of stalling each
    /// push on a dozen cache misses.
    pub fn prefetch(&self) {
        use crate::prefetch::line;
        let half_w = self.det.w / 2;
        let leaving = self.det.n_t.saturating_sub(half_w + 1);
        for first in [self.n_in, self.n_out, leaving] {
            for j in first..first + 4 {
                let s = &self.buf[j & self.mask];
                line(&s.t);
                line(&s.mag);
            }
        }
        let rmask = self.det.ring.len() - 1;
        line(&self.det.ring[self.n_out & rmask]);
        line(&self.det.ring[self.det.n_t & rmask]);
        if let Rule::Adaptive { half, .. } = self.det.rule {
            self.det.ext.prefetch(self.n_out.saturating_sub(half));
        }
        if let Some(r) = &self.runner {
            r.prefetch();
        }
    }

    /// Hints the CPU to fetch the tracker's own fields (counters, detector state, the filter's
    /// handle): the first of two prefetch stages, as [`prefetch`](Self::prefetch) reads them to
    /// find the rest.
    pub fn prefetch_head(&self) {
        use crate::prefetch::line;
        line(&self.n_in);
        line(&self.n_out);
        line(&self.mask);
        line(&self.buf);
        line(&self.last_in);
        line(&self.last_in.mag);
        line(&self.last_out);
        line(&self.last_out.mag);
        line(&self.det.rule);
        line(&self.det.n_t);
        line(&self.det.ring);
        line(&self.det.ext);
        line(&self.det.slider);
        line(&self.det.ln_hi);
        line(&self.runner);
        line(&self.failed);
        line(&self.finished);
    }

    /// Delay (samples) between a sample's arrival and the return of its state.
    pub fn latency_samples(&self) -> usize {
        self.latency
    }

    /// Delay (s) at the nominal rate.
    pub fn latency_s(&self) -> f64 {
        self.latency as f64 / self.rate_hz
    }

    /// Nominal sample rate (Hz) given to [`new`](Self::new).
    pub fn rate_hz(&self) -> f64 {
        self.rate_hz
    }

    /// Samples accepted so far.
    pub fn samples_in(&self) -> usize {
        self.n_in
    }

    /// States returned so far.
    pub fn samples_out(&self) -> usize {
        self.n_out
    }

    /// Summary of the states returned so far (gravity is 0 before the alignment window is
    /// complete; `stance_fraction` is over the returned states).
    pub fn report(&self) -> TrackReport {
        let (gaps, gap_time) = self
            .runner
            .as_ref()
            .map_or((0, 0.0), |r| (r.gaps, r.gap_time));
        TrackReport {
            rate_hz: self.rate_hz,
            gravity: self.gravity,
            gaps,
            gap_time,
            duplicates: self.duplicates,
            stance_fraction: if self.n_out > 0 {
                self.stance_count as f64 / self.n_out as f64
            } else {
                0.0
            },
        }
    }

    /// Adds one sample: time `t_s` (s), specific force `accel_mps2` (m/s²), angular rate
    /// `gyro_radps` (rad/s), magnetic field `mag` (µT) if sampled. Returns the state of the
    /// sample [`latency_samples`](Self::latency_samples) earlier, once there is one.
    ///
    /// A non-finite value or a time that does not increase (other than an exact repeat of the
    /// previous sample) is rejected with an error naming the sample index and leaves the
    /// tracker unchanged, so the caller may skip the sample and go on.
    pub fn push(
        &mut self,
        t_s: f64,
        accel_mps2: [f64; 3],
        gyro_radps: [f64; 3],
        mag: Option<[f64; 3]>,
    ) -> Result<Option<PoseOut>, Error> {
        self.push_sample(&ImuSample {
            t: t_s,
            acc: Vector3::from(accel_mps2),
            gyro: Vector3::from(gyro_radps),
            mag: mag.map(Vector3::from),
        })
    }

    /// [`push`](Self::push) for an [`ImuSample`].
    pub fn push_sample(&mut self, s: &ImuSample) -> Result<Option<PoseOut>, Error> {
        if self.finished {
            return Err(Error::Config("sample pushed after finish()".into()));
        }
        if let Some(e) = &self.failed {
            return Err(e.clone());
        }
        self.check(s)?;
        let i = self.n_in & self.mask;
        self.buf[i] = *s;
        self.last_in = *s;
        self.n_in += 1;
        if self.runner.is_none() && self.n_in >= self.n_align {
            self.init()?;
        }
        self.advance_stat();
        if self.n_in > self.latency {
            Ok(Some(self.process(None)))
        } else {
            Ok(None)
        }
    }

    /// Ends the input: call repeatedly after the last push; each call returns the next
    /// delayed state until all are out (then `None`). Near the end the detector windows are
    /// clipped as in the batch driver.
    pub fn finish(&mut self) -> Result<Option<PoseOut>, Error> {
        if let Some(e) = &self.failed {
            return Err(e.clone());
        }
        self.finished = true;
        if self.n_out >= self.n_in {
            return Ok(None);
        }
        if self.runner.is_none() {
            self.init()?;
        }
        Ok(Some(self.process(Some(self.n_in))))
    }

    fn check(&mut self, s: &ImuSample) -> Result<(), Error> {
        let index = self.n_in;
        let prev = index.checked_sub(1).map(|_| self.last_in);
        self.duplicates += usize::from(track::check_sample(index, s, prev.as_ref())?);
        Ok(())
    }

    fn init(&mut self) -> Result<(), Error> {
        let n = self.n_align.min(self.n_in);
        // The head has not wrapped: init runs once n_align ≤ ring length samples are in.
        let prep = track::prepare_from_head(&self.buf[..n], self.rate_hz, &self.cfg, 0);
        match prep {
            Ok(p) => {
                self.gravity = p.gravity;
                self.runner = Some(Runner::new(&self.cfg, &p));
                Ok(())
            }
            Err(e) => {
                self.failed = Some(e.clone());
                Err(e)
            }
        }
    }

    fn sample(&self, i: usize) -> ImuSample {
        self.buf[i & self.mask]
    }

    /// Samples `start .. start + len`, in one or two slices.
    fn window(&self, start: usize, len: usize) -> stats::Win<'_> {
        debug_assert!(start + self.buf.len() >= self.n_in && start + len <= self.n_in);
        ring_window(&self.buf, start, len)
    }

    /// Runs the filter over the next sample; `n_final` = total sample count once known.
    fn process(&mut self, n_final: Option<usize>) -> PoseOut {
        let k = self.n_out;
        let stance = self.stance_of(k, n_final);
        let s = self.sample(k);
        let prev = k.checked_sub(1).map(|_| self.last_out);
        self.last_out = s;
        self.n_out += 1;
        self.stance_count += usize::from(stance);
        match self.runner.as_mut() {
            Some(r) => r.sample(prev.as_ref(), &s, stance),
            // Unreachable: `init` ran (or failed and stopped the tracker) before any output.
            None => NavState {
                t: s.t,
                pos: Vector3::zeros(),
                vel: Vector3::zeros(),
                q_nb: nalgebra::UnitQuaternion::identity(),
                stance,
            },
        }
    }

    fn stance_of(&mut self, k: usize, n_final: Option<usize>) -> bool {
        match self.det.rule {
            Rule::GyroNorm(th) => self.sample(k).gyro.norm() < th,
            Rule::Fixed(th) => {
                self.ensure_stat(k, n_final);
                self.stat_at(k) < th
            }
            Rule::Adaptive { bounds, half } => {
                let j_hi = match n_final {
                    Some(n) => (k + half).min(n - 1),
                    None => k + half,
                };
                self.ensure_stat(j_hi, n_final);
                let det = &mut self.det;
                let ring = &det.ring;
                let value = |j: usize| ring[j & (ring.len() - 1)];
                while det.ext.len() <= j_hi {
                    det.ext.push(value(det.ext.len()), value);
                }
                if n_final.is_some_and(|n| det.ext.len() == n) {
                    det.ext.seal(value);
                }
                let [lo, hi] = det.ext.extremes(k.saturating_sub(half), j_hi, value);
                // The logarithm is monotone, so the log of the quietest is the quietest log
                // the batch detector takes.
                let mut moved = false;
                if det.ln_lo.0 != lo.to_bits() {
                    det.ln_lo = (lo.to_bits(), adaptive::log_stat(lo));
                    moved = true;
                }
                if det.ln_hi.0 != hi.to_bits() {
                    det.ln_hi = (hi.to_bits(), adaptive::log_stat(hi));
                    moved = true;
                }
                // The threshold is a function of the two extremes only: its `exp` is taken
                // again when one of them moves, not per sample.
                if moved {
                    det.threshold = adaptive::threshold_between(det.ln_lo.1, det.ln_hi.1, &bounds);
                }
                value(k) < det.threshold
            }
        }
    }

    fn stat_at(&self, j: usize) -> f64 {
        self.det.ring[j & (self.det.ring.len() - 1)]
    }

    /// Computes the statistic of every sample whose centred window is complete, as samples
    /// arrive. Left to the first output, the look-ahead's few hundred windows were computed at
    /// once: with a thousand devices started together that burst held the daemon's processing
    /// thread for tens of milliseconds. The values are the same (same windows, same gravity).
    fn advance_stat(&mut self) {
        if self.runner.is_none() || matches!(self.det.rule, Rule::GyroNorm(_)) {
            return;
        }
        let w = self.det.w;
        // No further than the next output will look (the ring holds that span, no more).
        let half = match self.det.rule {
            Rule::Adaptive { half, .. } => half,
            _ => 0,
        };
        if self.n_in >= w {
            let j = (self.n_in - w + w / 2).min(self.n_out + half);
            if j >= self.det.n_t {
                self.ensure_stat(j, None);
            }
        }
    }

    /// Computes the detector statistic for samples up to `j_hi`, with the batch driver's
    /// centred (and, once `n_final` is known, end-clipped) windows.
    fn ensure_stat(&mut self, j_hi: usize, n_final: Option<usize>) {
        while self.det.n_t <= j_hi {
            let j = self.det.n_t;
            let (start, w) = match n_final {
                Some(n) => {
                    let w = self.det.w.min(n).max(1);
                    (stats::window_start(j, w, n), w)
                }
                None => (j.saturating_sub(self.det.w / 2), self.det.w),
            };
            let v = match self.det.stat {
                Stat::Shoe { ia, ig } => {
                    let buf = &self.buf;
                    debug_assert!(start + buf.len() >= self.n_in + stats::REFRESH);
                    self.det
                        .slider
                        .sums(start, w, |a, len| ring_window(buf, a, len))
                        .statistic(w, self.gravity, ia, ig)
                }
                Stat::Are => stats::are_window(self.window(start, w)),
                Stat::Mv => stats::mv_window(self.window(start, w)),
            };
            let mask = self.det.ring.len() - 1;
            self.det.ring[j & mask] = v;
            self.det.n_t += 1;
        }
    }
}

/// Samples `start .. start + len` of a power-of-two ring holding sample i at `i mod len`, in
/// one or two slices.
fn ring_window(buf: &[ImuSample], start: usize, len: usize) -> stats::Win<'_> {
    let s = start & (buf.len() - 1);
    let first = len.min(buf.len() - s);
    stats::Win {
        a: &buf[s..s + first],
        b: &buf[..len - first],
    }
}
