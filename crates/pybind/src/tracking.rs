//! Attitude and zero-velocity-aided tracking: `orientation`, `OnlineTracker`, `Trajectory`.
//!
//! Both run `ekf::track::OnlineTracker`, which gives the states of the batch driver
//! `ekf::track::track` bit for bit at the same nominal rate (ekf's `tests/online.rs`), so a
//! whole record can be processed in chunks, with a look for Ctrl-C between chunks.

use ekf::track::{self as ekf_track, Gravity, OnlineTracker as Tracker, TrackConfig};
use ekf::{ImuSample, NavState};
use nalgebra::Vector3;
use numpy::ndarray::Ix0;
use numpy::{PyArray1, PyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyDictMethods};

use crate::calibration::Calibration;
use crate::convert::{self, Input, array1, array2, input, same_rows, view1, view2};
use crate::detach::detached;
use crate::error::{error, library};
use crate::metrics::Metrics;
use crate::rec::Recording;
use offline::track::{DetectorKind, FilterKind, TrackOptions};

/// Samples pushed between two looks for Ctrl-C (≈ 1 ms of work).
const CHUNK: usize = 4096;

/// Options of a tracker, as keyword arguments (see `OnlineTracker`).
const OPTIONS: [&str; 8] = [
    "detector",
    "threshold",
    "zaru",
    "mag_heading",
    "align_window",
    "gravity",
    "max_step",
    "trapezoid",
];

fn option<'py, T: FromPyObjectOwned<'py>>(
    options: Option<&Bound<'py, PyDict>>,
    key: &str,
    what: &str,
) -> PyResult<Option<T>> {
    let Some(d) = options else { return Ok(None) };
    match d.get_item(key)? {
        None => Ok(None),
        Some(v) if v.is_none() => Ok(None),
        Some(v) => v.extract::<T>().map(Some).map_err(|_| {
            error(format!(
                "{key}: expected {what}, got {}",
                v.repr().map_or_else(|_| "?".to_string(), |r| r.to_string())
            ))
        }),
    }
}

use pyo3::conversion::FromPyObjectOwned;

/// The tracker configuration for `filter` and the keyword options: `offline::track::config`
/// (what `basestation track` builds from its flags: same defaults, same refusals), then the
/// tracker settings the command line does not expose.
pub(crate) fn config(filter: &str, options: Option<&Bound<'_, PyDict>>) -> PyResult<TrackConfig> {
    if let Some(d) = options {
        for key in d.keys() {
            let k: String = key.extract()?;
            if !OPTIONS.contains(&k.as_str()) {
                return Err(error(format!(
                    "unknown option {k:?}; the options are {}",
                    OPTIONS.join(", ")
                )));
            }
        }
    }
    let detector: Option<String> = option(options, "detector", "a detector name")?;
    let opts = TrackOptions {
        filter: filter_kind(filter)?,
        detector: detector.as_deref().map(detector_kind).transpose()?,
        threshold: option(options, "threshold", "a number")?,
        zaru: option(options, "zaru", "a standard deviation in rad/s")?,
        mag_heading: option(options, "mag_heading", "True or False")?.unwrap_or(false),
        ..TrackOptions::default()
    };
    let mut cfg = offline::track::config(&opts).map_err(|e| library(&e))?;
    if let Some(w) = option(options, "align_window", "a duration in s")? {
        cfg.align_window = w;
    }
    if let Some(g) = option(options, "gravity", "a magnitude in m/s² or None")? {
        cfg.gravity = Gravity::Fixed(g);
    }
    if let Some(s) = option(options, "max_step", "a duration in s")? {
        cfg.max_step = s;
    }
    if let Some(t) = option(options, "trapezoid", "True or False")? {
        cfg.trapezoid = t;
    }
    Ok(cfg)
}

fn filter_kind(filter: &str) -> PyResult<FilterKind> {
    filter.parse().map_err(|_| {
        error(format!(
            "filter: unknown {filter:?}; use \"eskf\" (15-state error-state EKF) or \"paper\" \
             (the paper's orientation filter)"
        ))
    })
}

fn detector_kind(detector: &str) -> PyResult<DetectorKind> {
    detector.parse().map_err(|_| {
        error(format!(
            "detector: unknown {detector:?}; use adaptive, shoe, are, mv or gyro"
        ))
    })
}

/// Time stamps: shape (N,), or a scalar for one sample when `one` is set.
fn times(a: &Input<'_>, one: bool) -> PyResult<Vec<f64>> {
    if one && a.ndim() == 0 {
        let v = a
            .as_array()
            .into_dimensionality::<Ix0>()
            .map_err(|_| error("t"))?;
        return Ok(vec![v[()]]);
    }
    Ok(view1(a, "t", "time stamp in s")?.to_vec())
}

/// `ImuSample`s from the caller's arrays; a magnetometer row with a NaN is "no sample".
/// Values are not checked here: the tracker refuses a non-finite value or a time that does
/// not increase, naming the sample and the field.
pub(crate) fn samples(
    t: &Bound<'_, PyAny>,
    accel: &Bound<'_, PyAny>,
    gyro: &Bound<'_, PyAny>,
    mag: Option<&Bound<'_, PyAny>>,
    one: bool,
) -> PyResult<Vec<ImuSample>> {
    let t = times(&input(t, "t")?, one)?;
    let a = input(accel, "accel")?;
    let a = view2(&a, "accel", 3, "specific force x, y, z in m/s²", one)?;
    let g = input(gyro, "gyro")?;
    let g = view2(&g, "gyro", 3, "angular rate x, y, z in rad/s", one)?;
    same_rows("accel", a.nrows(), "t", t.len())?;
    same_rows("gyro", g.nrows(), "t", t.len())?;
    let m = match mag {
        Some(m) => Some(input(m, "mag")?),
        None => None,
    };
    let m = match &m {
        Some(m) => {
            let v = view2(m, "mag", 3, "magnetic field x, y, z in µT", one)?;
            same_rows("mag", v.nrows(), "t", t.len())?;
            Some(convert::vectors(&v))
        }
        None => None,
    };
    let acc = convert::vectors(&a);
    let gyr = convert::vectors(&g);
    Ok((0..t.len())
        .map(|i| ImuSample {
            t: t[i],
            acc: acc[i],
            gyro: gyr[i],
            mag: m
                .as_ref()
                .map(|m| m[i])
                .filter(|v: &Vector3<f64>| v.iter().all(|x| x.is_finite())),
        })
        .collect())
}

/// The tracker's message, with the fix where the message does not say it.
fn track_error(e: &ekf::Error) -> PyErr {
    match e {
        ekf::Error::NonFinite { .. } => error(format!(
            "{e}; drop the sample or fill it (a NaN marks a missing sample)"
        )),
        _ => error(e.to_string()),
    }
}

/// Runs the online tracker over a whole record at the record's nominal rate (1 / median time
/// step, as the batch driver takes it). `None` when `stop` asked to stop.
fn run_record(
    samples: &[ImuSample],
    cfg: &TrackConfig,
    stop: &mut dyn FnMut() -> bool,
) -> Result<Option<Vec<NavState>>, ekf::Error> {
    ekf_track::validate(samples)?;
    let rate = ekf_track::nominal_rate(samples).unwrap_or(1.0);
    let mut tracker = Tracker::new(cfg, rate)?;
    let mut out = Vec::with_capacity(samples.len());
    for chunk in samples.chunks(CHUNK) {
        for s in chunk {
            if let Some(p) = tracker.push_sample(s)? {
                out.push(p);
            }
        }
        if stop() {
            return Ok(None);
        }
    }
    while let Some(p) = tracker.finish()? {
        out.push(p);
    }
    Ok(Some(out))
}

fn quaternion(s: &NavState) -> [f64; 4] {
    let q = s.q_nb;
    [q.w, q.i, q.j, q.k]
}

/// Attitude of every sample: quaternions (w, x, y, z), shape (N, 4), rotating sensor-frame
/// vectors into a right-handed z-up navigation frame whose x axis is the initial heading.
///
/// t: time stamps in s, shape (N,), strictly increasing (an exact repeat of a whole row is
///     tolerated and gets the previous attitude); need not be evenly spaced.
/// accel: specific force in m/s², shape (N, 3) (at rest it points up, +9.81 on the up axis).
/// gyro: angular rate in rad/s, shape (N, 3).
/// mag: magnetic field in µT, shape (N, 3), or None; a row with a NaN is "no reading". With
///     a field, heading is held to the initial magnetic heading while the field is undisturbed.
/// filter: "paper" (the paper's orientation Kalman filter, default) or "eskf".
/// **options: tracker options, see OnlineTracker.
///
/// The first align_window (0.1 s) must be at rest: the initial tilt comes from gravity.
/// Runs without the GIL; Ctrl-C interrupts it. Raises microimu.Error for a wrong shape, a
/// NaN, a time that does not increase, a bad option.
#[pyfunction]
#[pyo3(signature = (t, accel, gyro, mag=None, filter="paper", **options))]
pub fn orientation<'py>(
    py: Python<'py>,
    t: &Bound<'py, PyAny>,
    accel: &Bound<'py, PyAny>,
    gyro: &Bound<'py, PyAny>,
    mag: Option<&Bound<'py, PyAny>>,
    filter: &str,
    options: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let cfg = config(filter, options)?;
    let samples = samples(t, accel, gyro, mag, false)?;
    let states = detached(py, move |cp| {
        run_record(&samples, &cfg, &mut || cp.stop()).map_err(|e| track_error(&e))
    })?;
    let states = states.ok_or_else(|| error("interrupted"))?;
    let q: Vec<[f64; 4]> = states.iter().map(quaternion).collect();
    Ok(array2(py, &q))
}

/// States of a tracked record or of a batch of finalised samples: one row per sample.
///
/// Navigation frame: right-handed, z up, origin at the start position, x along the initial
/// heading of the sensor's x axis.
#[pyclass(module = "microimu", frozen)]
pub struct Trajectory {
    /// Time stamps (s), shape (N,).
    #[pyo3(get)]
    t: Py<PyArray1<f64>>,
    /// Positions (m), shape (N, 3).
    #[pyo3(get)]
    position: Py<PyArray2<f64>>,
    /// Velocities (m/s), shape (N, 3).
    #[pyo3(get)]
    velocity: Py<PyArray2<f64>>,
    /// Attitude quaternions (w, x, y, z), shape (N, 4), sensor frame to navigation frame.
    #[pyo3(get)]
    quaternion: Py<PyArray2<f64>>,
    /// Zero-velocity (stance) flags of the detector, shape (N,).
    #[pyo3(get)]
    stance: Py<PyArray1<bool>>,
    states: Vec<NavState>,
}

impl Trajectory {
    pub(crate) fn new(py: Python<'_>, states: Vec<NavState>) -> Self {
        let t: Vec<f64> = states.iter().map(|s| s.t).collect();
        let pos: Vec<[f64; 3]> = states.iter().map(|s| s.pos.into()).collect();
        let vel: Vec<[f64; 3]> = states.iter().map(|s| s.vel.into()).collect();
        let q: Vec<[f64; 4]> = states.iter().map(quaternion).collect();
        let stance: Vec<bool> = states.iter().map(|s| s.stance).collect();
        Self {
            t: array1(py, t).unbind(),
            position: array2(py, &pos).unbind(),
            velocity: array2(py, &vel).unbind(),
            quaternion: array2(py, &q).unbind(),
            stance: PyArray1::from_vec(py, stance).unbind(),
            states,
        }
    }
}

#[pymethods]
impl Trajectory {
    /// Accuracy against a reference trajectory with one position per sample (m, shape (N, 3)
    /// or (N, 2)): see microimu.evaluate.
    fn metrics(&self, reference: &Bound<'_, PyAny>) -> PyResult<Metrics> {
        let r = input(reference, "reference")?;
        let reference = convert::positions(&r, "reference")?;
        let t: Vec<f64> = self.states.iter().map(|s| s.t).collect();
        let pos: Vec<Vector3<f64>> = self.states.iter().map(|s| s.pos).collect();
        let vel: Vec<Vector3<f64>> = self.states.iter().map(|s| s.vel).collect();
        crate::metrics::evaluate_vectors(&t, &pos, &vel, &reference)
    }

    fn __len__(&self) -> usize {
        self.states.len()
    }

    fn __repr__(&self) -> String {
        match (self.states.first(), self.states.last()) {
            (Some(a), Some(b)) => format!(
                "Trajectory({} samples, t = {} .. {} s)",
                self.states.len(),
                a.t,
                b.t
            ),
            _ => "Trajectory(0 samples)".to_string(),
        }
    }
}

/// Per-sample zero-velocity-aided tracker for live data (ekf::track::OnlineTracker).
///
/// push() returns the states it could finalise: the state of sample k comes out when sample
/// k + latency_samples arrives (the stance detectors look ahead); finish() drains the rest.
/// The states equal those of the offline tracker run on the same samples at this nominal rate.
///
/// rate_hz: nominal sample rate in Hz (window lengths in samples are taken from it).
/// filter: "eskf" (15-state error-state EKF, default) or "paper" (the paper's filter).
/// detector: "adaptive" (default for eskf), "shoe", "are", "mv" or "gyro" (default for paper).
/// threshold: threshold of a fixed-threshold detector, in its unit (shoe: dimensionless,
///     default 8.5e7; are: rad²/s², 0.55; mv: m²/s⁴, 0.5; gyro: rad/s, 0.6).
/// zaru: eskf only: zero-angular-rate update in stance with this standard deviation (rad/s).
/// mag_heading: eskf only: magnetometer heading updates while the field is undisturbed.
/// align_window: initial rest used for alignment, s (default 0.1).
/// gravity: gravity magnitude in m/s², or None (default) for the norm of the mean specific
///     force over the alignment window.
/// max_step: a time step longer than this (s, default 0.05) is a gap: the state is held.
/// trapezoid: mean rate and trapezoid acceleration over a step (default True).
#[pyclass(module = "microimu")]
pub struct OnlineTracker {
    inner: Tracker,
    /// States produced by a push that then failed on a later sample of its batch; they come
    /// out with the next push or finish.
    pending: Vec<NavState>,
}

#[pymethods]
impl OnlineTracker {
    #[new]
    #[pyo3(signature = (rate_hz, filter="eskf", **options))]
    fn new(rate_hz: f64, filter: &str, options: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let cfg = config(filter, options)?;
        let inner = Tracker::new(&cfg, rate_hz).map_err(|e| error(e.to_string()))?;
        Ok(Self {
            inner,
            pending: Vec::new(),
        })
    }

    /// Adds samples: t in s (a number, or shape (N,)), accel in m/s² and gyro in rad/s
    /// (shape (3,) or (N, 3)), mag in µT or None (a row with a NaN is "no reading").
    /// Returns the Trajectory of the states finalised by these samples (often empty at first).
    ///
    /// A sample with a NaN or a time that does not increase raises microimu.Error naming it;
    /// the samples before it in this call were accepted (their states come with the next
    /// call), the bad one and those after it were not: push again from the one after it.
    #[pyo3(signature = (t, accel, gyro, mag=None))]
    fn push(
        &mut self,
        py: Python<'_>,
        t: &Bound<'_, PyAny>,
        accel: &Bound<'_, PyAny>,
        gyro: &Bound<'_, PyAny>,
        mag: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Trajectory> {
        let samples = samples(t, accel, gyro, mag, true)?;
        let mut out = std::mem::take(&mut self.pending);
        for (i, s) in samples.iter().enumerate() {
            match self.inner.push_sample(s) {
                Ok(Some(p)) => out.push(p),
                Ok(None) => {}
                Err(e) => {
                    self.pending = out;
                    return Err(error(format!(
                        "row {i} of this push: {}; rows 0..{i} were accepted",
                        track_error(&e).value(py)
                    )));
                }
            }
        }
        Ok(Trajectory::new(py, out))
    }

    /// Ends the input and returns the states still held back (the last latency_samples).
    fn finish(&mut self, py: Python<'_>) -> PyResult<Trajectory> {
        let mut out = std::mem::take(&mut self.pending);
        loop {
            match self.inner.finish() {
                Ok(Some(p)) => out.push(p),
                Ok(None) => break,
                Err(e) => {
                    self.pending = out;
                    return Err(track_error(&e));
                }
            }
        }
        Ok(Trajectory::new(py, out))
    }

    /// Samples between a sample's arrival and its state coming out.
    #[getter]
    fn latency_samples(&self) -> usize {
        self.inner.latency_samples()
    }

    /// The same delay in s at the nominal rate.
    #[getter]
    fn latency_s(&self) -> f64 {
        self.inner.latency_s()
    }

    /// Nominal sample rate (Hz).
    #[getter]
    fn rate_hz(&self) -> f64 {
        self.inner.rate_hz()
    }

    /// Samples accepted so far.
    #[getter]
    fn samples_in(&self) -> usize {
        self.inner.samples_in()
    }

    /// States returned so far (including those held for the next call after an error).
    #[getter]
    fn samples_out(&self) -> usize {
        self.inner.samples_out() - self.pending.len()
    }

    /// Summary of the states returned so far: rate_hz (Hz), gravity (m/s², 0 before the
    /// alignment window is complete), gaps, gap_time (s), duplicates, stance_fraction.
    fn report<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let r = self.inner.report();
        let d = PyDict::new(py);
        d.set_item("rate_hz", r.rate_hz)?;
        d.set_item("gravity", r.gravity)?;
        d.set_item("gaps", r.gaps)?;
        d.set_item("gap_time", r.gap_time)?;
        d.set_item("duplicates", r.duplicates)?;
        d.set_item("stance_fraction", r.stance_fraction)?;
        Ok(d)
    }

    fn __repr__(&self) -> String {
        format!(
            "OnlineTracker(rate_hz={}, latency_samples={}, samples_in={})",
            self.inner.rate_hz(),
            self.inner.latency_samples(),
            self.inner.samples_in()
        )
    }
}

/// Tracks a foot-mounted IMU recording (paper section V): zero-velocity-aided inertial
/// navigation, one state per input sample. The function behind `basestation track`
/// (offline::track::track): the same options give the same trajectory as its output file.
///
/// rec: a Recording with t (s), ax..az (m/s²), gx..gz (rad/s), optionally mx..mz (µT).
/// filter: "eskf" (15-state error-state EKF, default) or "paper" (the paper's filter).
/// detector: "adaptive", "shoe", "are", "mv" or "gyro"; None: adaptive for eskf, gyro for
///     paper.
/// calibration: a Calibration applied to the sensor columns first (temperature drift from the
///     temp column, then each section), as `track --calibration`.
/// threshold: threshold of a fixed-threshold detector, in its unit (see OnlineTracker).
/// zaru: eskf only: zero-angular-rate update in stance with this standard deviation, rad/s.
/// mag_heading: eskf only: magnetometer heading updates while the field is undisturbed.
/// gyro_bias_from_rest: start the gyro-bias estimate at the mean rate of the initial rest
///     (≥ 0.5 s of stance at the start); for an uncalibrated gyro.
/// smooth: eskf only: forward filter then a backward RTS pass over the whole run (about
///     1.4 kB of memory per sample, at most 1,000,000 samples).
///
/// Runs without the GIL. Raises microimu.Error naming the row of a NaN or of a time that does
/// not increase, a missing column or a bad option.
#[pyfunction]
#[pyo3(signature = (rec, filter="eskf", detector=None, *, calibration=None, threshold=None, zaru=None, mag_heading=false, gyro_bias_from_rest=false, smooth=false))]
#[allow(clippy::too_many_arguments)]
pub fn track<'py>(
    py: Python<'py>,
    rec: &Bound<'py, Recording>,
    filter: &str,
    detector: Option<&str>,
    calibration: Option<&Bound<'py, Calibration>>,
    threshold: Option<f64>,
    zaru: Option<f64>,
    mag_heading: bool,
    gyro_bias_from_rest: bool,
    smooth: bool,
) -> PyResult<Trajectory> {
    let opts = TrackOptions {
        filter: filter_kind(filter)?,
        detector: detector.map(detector_kind).transpose()?,
        threshold,
        zaru,
        mag_heading,
        gyro_bias_from_rest,
        smooth,
    };
    let r = rec.get();
    let input = r.name();
    let cal = match calibration {
        Some(c) => Some(c.try_borrow()?.file().clone()),
        None => None,
    };
    let inner = &r.inner;
    let mut notices = Vec::new();
    let tracked = py.detach(|| {
        offline::track::track(inner, &input, cal.as_ref(), &opts, &mut |n| notices.push(n))
    });
    crate::notices::warn(py, &notices)?;
    let tracked = tracked.map_err(|e| library(&e))?;
    Ok(Trajectory::new(py, tracked.track.states))
}
