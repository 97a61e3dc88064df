//! Offline driver: checks a recording, aligns, detects stance and runs a filter over it.

use crate::align;
use crate::detect::{self, Detector};
use crate::eskf::{Eskf, EskfConfig, Transition};
use crate::mag::MagReference;
use crate::paper::{PaperConfig, PaperFilter};
use crate::smooth::{Nominal, SmoothRecord};
use crate::{Error, ImuSample, NavState, STANDARD_GRAVITY};
use nalgebra::Vector3;

pub use crate::online::{OnlineTracker, PoseOut};

const TRAPEZOID_DEFAULT: bool = true;

/// Which filter to run.
#[derive(Debug, Clone, PartialEq)]
pub enum Filter {
    /// The paper's orientation KF with ZUPT velocity reset.
    Paper(PaperConfig),
    /// The 15-state zero-velocity-aided error-state EKF.
    Eskf(EskfConfig),
}

/// Where the gravity magnitude comes from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Gravity {
    /// A fixed value (m/s²).
    Fixed(f64),
    /// The norm of the mean specific force over the alignment window, which absorbs an
    /// accelerometer scale error along gravity. Falls back to standard gravity if that norm is
    /// more than 5 % away from it (the start was not at rest).
    FromRest,
}

/// Everything that configures a tracking run. `Default` is the published configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackConfig {
    /// The filter.
    pub filter: Filter,
    /// The stance detector.
    pub detector: Detector,
    /// Initial alignment window (s) at the start of the recording, assumed at rest.
    pub align_window: f64,
    /// Gravity magnitude.
    pub gravity: Gravity,
    /// A time step longer than this (s) is a gap: inertial data are missing, so the state is
    /// held and its uncertainty grown instead of integrating a stale sample over it.
    pub max_step: f64,
    /// Start the gyro-bias estimate at the mean angular rate over the initial rest (the
    /// leading samples within 0.5 m/s² and 0.05 rad/s of the alignment window's means, if at
    /// least `min_rest` long; at most 10 s are used). Off
    /// by default: on the PyShoe trials (a well-calibrated sensor) it raised the mean ARMSE-2D
    /// from 0.074 to 0.078 m; on the simulated uncalibrated walk (gyro bias up to 0.37 rad/s) it
    /// cut the ESKF's ARMSE-2D from 4.9 to 0.22 m.
    pub gyro_bias_from_rest: bool,
    /// Shortest initial rest (s) that `gyro_bias_from_rest` accepts.
    pub min_rest: f64,
    /// How a step from sample k−1 to k uses the samples: `false` = sample k held over the
    /// step (pyshoe/OpenShoe), `true` = mean rate and trapezoid navigation-frame acceleration
    /// (second order; on a synthetic walk at 200 Hz it cut the vertical error fivefold, and it
    /// made no difference on the PyShoe trials).
    pub trapezoid: bool,
}

impl Default for TrackConfig {
    fn default() -> Self {
        Self {
            filter: Filter::Eskf(EskfConfig::default()),
            detector: Detector::default(),
            align_window: 0.1,
            gravity: Gravity::FromRest,
            max_step: 0.05,
            gyro_bias_from_rest: false,
            min_rest: 0.5,
            trapezoid: TRAPEZOID_DEFAULT,
        }
    }
}

impl TrackConfig {
    /// The paper's configuration: its filter with its gyro-norm stance detector.
    pub fn paper() -> Self {
        Self {
            filter: Filter::Paper(PaperConfig::default()),
            detector: Detector::paper_default(),
            ..Self::default()
        }
    }
}

/// What the run found in the input besides the trajectory.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackReport {
    /// Nominal sample rate (Hz) = 1 / median time step.
    pub rate_hz: f64,
    /// Gravity magnitude used (m/s²).
    pub gravity: f64,
    /// Steps longer than `max_step` (gaps).
    pub gaps: usize,
    /// Total time spent in gaps (s).
    pub gap_time: f64,
    /// Rows that exactly repeat the previous one (same time and values) and were skipped.
    pub duplicates: usize,
    /// Fraction of samples flagged as stance.
    pub stance_fraction: f64,
}

/// A tracked trajectory: one state per input sample.
#[derive(Debug, Clone, PartialEq)]
pub struct Track {
    /// States, one per input sample, in input order.
    pub states: Vec<NavState>,
    /// Stance flags, one per input sample.
    pub stance: Vec<bool>,
    /// Run summary.
    pub report: TrackReport,
}

/// Checks that every value is finite and time strictly increases (exact repeated rows are
/// tolerated). Returns the number of exact repeats.
pub fn validate(samples: &[ImuSample]) -> Result<usize, Error> {
    if samples.is_empty() {
        return Err(Error::Empty);
    }
    let mut dups = 0;
    for (i, s) in samples.iter().enumerate() {
        let prev = i.checked_sub(1).map(|j| &samples[j]);
        dups += usize::from(check_sample(i, s, prev)?);
    }
    Ok(dups)
}

/// Checks sample `index`: every value finite, time after `prev`'s (an exact repeat of `prev`
/// is tolerated). Returns whether it is such a repeat. Shared by [`validate`] and the online
/// tracker, so that both refuse the same samples with the same errors.
pub(crate) fn check_sample(
    index: usize,
    s: &ImuSample,
    prev: Option<&ImuSample>,
) -> Result<bool, Error> {
    let m = s.mag.unwrap_or_else(Vector3::zeros);
    // x · 0 is 0 for every finite x and NaN for ±∞ and NaN, so one branch-free sum says whether
    // all ten are finite; the per-field search only runs to name the culprit. The online tracker
    // checks every sample, and ten tested branches cost it more than the sum.
    let zero = s.t * 0.0
        + s.acc.x * 0.0
        + s.acc.y * 0.0
        + s.acc.z * 0.0
        + s.gyro.x * 0.0
        + s.gyro.y * 0.0
        + s.gyro.z * 0.0
        + m.x * 0.0
        + m.y * 0.0
        + m.z * 0.0;
    if zero != 0.0 {
        return Err(non_finite(index, s, m));
    }
    match prev {
        Some(p) if s.t <= p.t => {
            if s == p {
                Ok(true)
            } else {
                Err(Error::NonIncreasingTime {
                    index,
                    t_prev: p.t,
                    t: s.t,
                })
            }
        }
        _ => Ok(false),
    }
}

/// The first non-finite field of a sample that has one, as the error that names it.
#[cold]
fn non_finite(index: usize, s: &ImuSample, m: Vector3<f64>) -> Error {
    let fields = [
        ("t", s.t),
        ("ax", s.acc.x),
        ("ay", s.acc.y),
        ("az", s.acc.z),
        ("gx", s.gyro.x),
        ("gy", s.gyro.y),
        ("gz", s.gyro.z),
        ("mx", m.x),
        ("my", m.y),
        ("mz", m.z),
    ];
    for (field, value) in fields {
        if !value.is_finite() {
            return Error::NonFinite {
                index,
                field,
                value,
            };
        }
    }
    // Unreachable when called as above (the sum was NaN); t is reported if it ever is.
    Error::NonFinite {
        index,
        field: "t",
        value: s.t,
    }
}

/// Nominal sample rate (Hz) from the median positive time step.
pub fn nominal_rate(samples: &[ImuSample]) -> Option<f64> {
    let mut dts: Vec<f64> = samples
        .windows(2)
        .map(|w| w[1].t - w[0].t)
        .filter(|d| *d > 0.0)
        .collect();
    if dts.is_empty() {
        return None;
    }
    let mid = dts.len() / 2;
    let (_, m, _) = dts.select_nth_unstable_by(mid, f64::total_cmp);
    Some(1.0 / *m)
}

/// What the set-up stage found: rate, gravity, initial attitude and magnetic reference.
pub(crate) struct Prepared {
    pub(crate) duplicates: usize,
    pub(crate) rate_hz: f64,
    pub(crate) gravity: f64,
    pub(crate) q0: nalgebra::UnitQuaternion<f64>,
    pub(crate) mag_ref: Option<MagReference>,
}

/// Checks the configuration values the driver itself uses.
pub(crate) fn check_config(cfg: &TrackConfig) -> Result<(), Error> {
    if !(cfg.max_step > 0.0 && cfg.align_window > 0.0) {
        return Err(Error::Config(format!(
            "max_step and align_window must be > 0 (got {} and {})",
            cfg.max_step, cfg.align_window
        )));
    }
    if let Filter::Eskf(e) = &cfg.filter {
        for (what, v) in [
            ("cov_step_max_s", e.cov_step_max_s),
            ("zupt_min_interval_s", e.zupt_min_interval_s),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(Error::Config(format!("{what} must be ≥ 0 s (got {v})")));
            }
        }
    }
    Ok(())
}

fn prepare(samples: &[ImuSample], cfg: &TrackConfig) -> Result<Prepared, Error> {
    let duplicates = validate(samples)?;
    check_config(cfg)?;
    // A single sample has no time step: any positive rate gives the same (trivial) result.
    let rate_hz = nominal_rate(samples).unwrap_or(1.0);
    let n_align = detect::window_samples(cfg.align_window, rate_hz);
    prepare_from_head(
        &samples[..n_align.min(samples.len())],
        rate_hz,
        cfg,
        duplicates,
    )
}

/// Set-up from the alignment window `head` (the first samples, at rest).
pub(crate) fn prepare_from_head(
    head: &[ImuSample],
    rate_hz: f64,
    cfg: &TrackConfig,
    duplicates: usize,
) -> Result<Prepared, Error> {
    let n_align = head.len();
    let acc0 = align::mean_of(head.iter().map(|s| &s.acc), n_align);
    let q0 = align::from_gravity(&acc0)
        .ok_or_else(|| Error::Config("initial specific force is zero".into()))?;
    let gravity = match cfg.gravity {
        Gravity::Fixed(g) if g.is_finite() && g > 0.0 => g,
        Gravity::Fixed(g) => return Err(Error::Config(format!("gravity must be > 0, got {g}"))),
        Gravity::FromRest => {
            let g = acc0.norm();
            if (g / STANDARD_GRAVITY - 1.0).abs() <= 0.05 {
                g
            } else {
                STANDARD_GRAVITY
            }
        }
    };
    let mut m_sum = Vector3::zeros();
    let mut m_n = 0usize;
    for m in head.iter().filter_map(|s| s.mag.as_ref()) {
        m_sum += m;
        m_n += 1;
    }
    let mag_ref = if m_n > 0 {
        MagReference::new(&(m_sum / m_n as f64), &q0)
    } else {
        None
    };
    Ok(Prepared {
        duplicates,
        rate_hz,
        gravity,
        q0,
        mag_ref,
    })
}

/// Validates and prepares `samples` and runs the configured stance detector over them.
fn prepare_and_detect(
    samples: &[ImuSample],
    cfg: &TrackConfig,
) -> Result<(Prepared, Vec<bool>), Error> {
    let prep = prepare(samples, cfg)?;
    let mut stance = Vec::with_capacity(samples.len());
    detect::detect(
        samples,
        prep.rate_hz,
        prep.gravity,
        &cfg.detector,
        &mut stance,
    )?;
    Ok((prep, stance))
}

/// Runs the configured detector and filter over `samples` (validated first).
pub fn track(samples: &[ImuSample], cfg: &TrackConfig) -> Result<Track, Error> {
    let (prep, stance) = prepare_and_detect(samples, cfg)?;
    Ok(run(samples, cfg, &prep, stance))
}

/// Like [`track`], then smoothed backwards (Rauch–Tung–Striebel, see [`crate::smooth`]): every
/// state uses the whole recording, so offline results improve, at
/// [`smooth::BYTES_PER_SAMPLE`](crate::smooth::BYTES_PER_SAMPLE) of memory per sample. ESKF
/// only; recordings over [`smooth::MAX_SAMPLES`](crate::smooth::MAX_SAMPLES) are refused.
pub fn track_smoothed(samples: &[ImuSample], cfg: &TrackConfig) -> Result<Track, Error> {
    let Filter::Eskf(ecfg) = &cfg.filter else {
        return Err(Error::Config(
            "the RTS smoother needs the ESKF filter (the paper filter has no full state)".into(),
        ));
    };
    if samples.len() > crate::smooth::MAX_SAMPLES {
        return Err(Error::Config(format!(
            "{} samples are too many to smooth (at most {}, {} bytes each); split the recording",
            samples.len(),
            crate::smooth::MAX_SAMPLES,
            crate::smooth::BYTES_PER_SAMPLE
        )));
    }
    let (prep, stance) = prepare_and_detect(samples, cfg)?;
    let log = Vec::with_capacity(samples.len());
    let (mut tr, log) = run_logged(samples, cfg, &prep, stance, Some(log));
    crate::smooth::backward(&log.unwrap_or_default(), ecfg, &mut tr.states);
    Ok(tr)
}

/// Like [`track`] but with stance flags computed elsewhere (one per sample; `cfg.detector` is
/// ignored). Used to evaluate detectors without re-running them.
pub fn track_with_stance(
    samples: &[ImuSample],
    cfg: &TrackConfig,
    stance: Vec<bool>,
) -> Result<Track, Error> {
    let prep = prepare(samples, cfg)?;
    if stance.len() != samples.len() {
        return Err(Error::Config(format!(
            "{} stance flags for {} samples",
            stance.len(),
            samples.len()
        )));
    }
    Ok(run(samples, cfg, &prep, stance))
}

/// Nominal rate (Hz) and gravity (m/s²) that [`track`] would use for `samples`, e.g. to compute
/// detector statistics the same way.
pub fn rate_and_gravity(samples: &[ImuSample], cfg: &TrackConfig) -> Result<(f64, f64), Error> {
    let p = prepare(samples, cfg)?;
    Ok((p.rate_hz, p.gravity))
}

fn run(samples: &[ImuSample], cfg: &TrackConfig, prep: &Prepared, stance: Vec<bool>) -> Track {
    run_logged(samples, cfg, prep, stance, None).0
}

/// [`run`], appending the smoother's per-sample records to `log` if given (returned filled).
fn run_logged(
    samples: &[ImuSample],
    cfg: &TrackConfig,
    prep: &Prepared,
    stance: Vec<bool>,
    log: Option<Vec<SmoothRecord>>,
) -> (Track, Option<Vec<SmoothRecord>>) {
    let mut states = Vec::with_capacity(samples.len());
    let mut runner = Runner::new(cfg, prep);
    runner.log = log;
    if cfg.gyro_bias_from_rest {
        // The rest is found without the stance detector, whose statistic a large gyro bias
        // inflates: leading samples that stay close to the alignment window's mean values.
        let max_n = detect::window_samples(10.0, prep.rate_hz);
        let n0 = detect::window_samples(cfg.align_window, prep.rate_hz);
        let a0 = align::mean_of(samples.iter().map(|s| &s.acc), n0);
        let g0 = align::mean_of(samples.iter().map(|s| &s.gyro), n0);
        let rest = samples
            .iter()
            .take(max_n)
            .take_while(|s| (s.acc - a0).norm() < 0.5 && (s.gyro - g0).norm() < 0.05)
            .count();
        if rest as f64 >= cfg.min_rest * prep.rate_hz {
            let b = align::mean_of(samples.iter().map(|s| &s.gyro), rest);
            runner.step.set_gyro_bias(b);
        }
    }
    for (k, s) in samples.iter().enumerate() {
        let prev = k.checked_sub(1).map(|j| &samples[j]);
        states.push(runner.sample(prev, s, stance[k]));
    }
    let log = runner.log.take();
    let stance_fraction = stance.iter().filter(|&&b| b).count() as f64 / samples.len() as f64;
    let track = Track {
        states,
        stance,
        report: TrackReport {
            rate_hz: prep.rate_hz,
            gravity: prep.gravity,
            gaps: runner.gaps,
            gap_time: runner.gap_time,
            duplicates: prep.duplicates,
            stance_fraction,
        },
    };
    (track, log)
}

/// The per-sample part of a run, shared by the batch driver and the online tracker so that
/// both compute exactly the same states.
pub(crate) struct Runner {
    step: Stepper,
    max_step: f64,
    trapezoid: bool,
    pub(crate) gaps: usize,
    pub(crate) gap_time: f64,
    last: Option<NavState>,
    /// What the RTS smoother needs, one record per sample, when smoothing.
    pub(crate) log: Option<Vec<SmoothRecord>>,
}

impl Runner {
    /// Prefetch hint for the runner and its filter (see `OnlineTracker::prefetch`).
    pub(crate) fn prefetch(&self) {
        crate::prefetch::line(&self.max_step);
        crate::prefetch::line(&self.last);
        match &self.step {
            Stepper::Paper(p) => p.prefetch(),
            Stepper::Eskf(e) => e.prefetch(),
        }
    }

    pub(crate) fn new(cfg: &TrackConfig, prep: &Prepared) -> Self {
        Self {
            step: Stepper::new(&cfg.filter, prep.q0, prep.gravity, prep.mag_ref),
            max_step: cfg.max_step,
            trapezoid: cfg.trapezoid,
            gaps: 0,
            gap_time: 0.0,
            last: None,
            log: None,
        }
    }

    /// Advances from `prev` (the previous input sample, `None` for the first) to `s`, whose
    /// stance flag is `stance`, and returns the state at `s`.
    pub(crate) fn sample(
        &mut self,
        prev: Option<&ImuSample>,
        s: &ImuSample,
        stance: bool,
    ) -> NavState {
        let mut trans = Transition::Hold;
        let mut pred = None;
        if let Some(p) = prev {
            let dt = s.t - p.t;
            if dt <= 0.0 {
                // Exact duplicate (validated): same state as its twin.
                if let Some(last) = self.last {
                    self.record(trans, None);
                    return last;
                }
            } else if dt > self.max_step {
                self.gaps += 1;
                self.gap_time += dt;
                trans = self.step.gap(dt);
            } else {
                let prev = self.trapezoid.then_some((&p.acc, &p.gyro));
                trans = self.step.propagate(prev, s, dt, stance);
                pred = self.predicted();
                self.step.mag(s);
            }
        }
        if pred.is_none() {
            pred = self.predicted();
        }
        if stance {
            self.step.zupt(s);
        }
        self.record(trans, pred);
        let st = self.step.state(s.t, stance);
        self.last = Some(st);
        st
    }

    /// The nominal state before this sample's measurement updates, when smoothing.
    fn predicted(&self) -> Option<Nominal> {
        match (&self.log, self.step.eskf()) {
            (Some(_), Some(e)) => Some(Nominal::of(e)),
            _ => None,
        }
    }

    fn record(&mut self, trans: Transition, pred: Option<Nominal>) {
        // The smoother needs every sample's covariance: nothing may wait.
        if self.log.is_some()
            && let Stepper::Eskf(e) = &mut self.step
        {
            e.flush_covariance();
        }
        if let (Some(log), Some(e)) = (self.log.as_mut(), self.step.eskf()) {
            log.push(SmoothRecord::new(e, trans, pred.as_ref()));
        }
    }
}

/// Either filter behind one per-sample interface.
enum Stepper {
    Paper(Box<PaperFilter>),
    Eskf(Box<Eskf>),
}

impl Stepper {
    fn new(
        f: &Filter,
        q0: nalgebra::UnitQuaternion<f64>,
        g: f64,
        mag_ref: Option<MagReference>,
    ) -> Self {
        match f {
            Filter::Paper(c) => {
                let mut p = PaperFilter::new(q0, g, *c);
                p.set_mag_reference(mag_ref);
                Stepper::Paper(Box::new(p))
            }
            Filter::Eskf(c) => {
                let mut e = Eskf::new(q0, g, *c);
                e.set_mag_reference(mag_ref);
                Stepper::Eskf(Box::new(e))
            }
        }
    }

    fn propagate(
        &mut self,
        prev: Option<(&Vector3<f64>, &Vector3<f64>)>,
        s: &ImuSample,
        dt: f64,
        stance: bool,
    ) -> Transition {
        match self {
            Stepper::Paper(p) => {
                p.step(prev, &s.acc, &s.gyro, s.mag.as_ref(), dt, stance);
                Transition::Hold
            }
            Stepper::Eskf(e) => e.propagate_from(prev, &s.acc, &s.gyro, dt),
        }
    }

    /// The ESKF's magnetometer heading update (the paper filter's is inside its step).
    fn mag(&mut self, s: &ImuSample) {
        if let (Stepper::Eskf(e), Some(m)) = (self, &s.mag) {
            e.mag_heading(m);
        }
    }

    fn eskf(&self) -> Option<&Eskf> {
        match self {
            Stepper::Eskf(e) => Some(e),
            Stepper::Paper(_) => None,
        }
    }

    fn set_gyro_bias(&mut self, b: Vector3<f64>) {
        match self {
            Stepper::Paper(p) => p.set_gyro_bias(b),
            Stepper::Eskf(e) => e.set_gyro_bias(b),
        }
    }

    /// Motion during a gap is unknown: hold the state (the next ZUPT resets velocity).
    fn gap(&mut self, dt: f64) -> Transition {
        match self {
            Stepper::Paper(_) => Transition::Hold,
            Stepper::Eskf(e) => e.inflate_for_gap(dt, 1.0),
        }
    }

    fn zupt(&mut self, s: &ImuSample) {
        match self {
            Stepper::Paper(p) => p.zupt(),
            Stepper::Eskf(e) if e.zupt_due() => {
                e.zupt();
                e.zaru(&s.gyro);
            }
            Stepper::Eskf(_) => {}
        }
    }

    fn state(&self, t: f64, stance: bool) -> NavState {
        let (pos, vel, q_nb) = match self {
            Stepper::Paper(p) => (p.pos, p.vel, p.q_nb),
            Stepper::Eskf(e) => (e.pos, e.vel, e.q_nb),
        };
        NavState {
            t,
            pos,
            vel,
            q_nb,
            stance,
        }
    }
}
