//! `microimu.Daemon`: the base-station daemon (the `daemon` crate, what `basestation run`
//! runs) as a context manager, with its live tap as an iterator of per-device batches.

use std::collections::VecDeque;
use std::sync::Arc;
use std::time::Duration;

use daemon::{DaemonConfig, SourceSpec, Subscription, Summary, Tap, TapOptions, TapUpdate};
use ekf::NavState;
use numpy::{PyArray1, PyArray2};
use offline::track::{DetectorKind, FilterKind};
use pyo3::exceptions::PyStopIteration;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::calibration::Calibration;
use crate::convert::{array1, array2};
use crate::detach::detached;
use crate::error::{error, library};
use crate::rec::{Recording, path_arg};
use crate::tracking::Trajectory;

/// How long one wait for a tap update lasts before Ctrl-C is looked at again.
const WAIT: Duration = Duration::from_millis(50);

/// The samples and poses of one device in one tap update (every `tap_interval_s` of host
/// time): arrays in SI units, one row per sample.
#[pyclass(module = "microimu", frozen)]
pub struct DeviceBatch {
    /// Receiver number (order of first frame), as in the recording and the summary.
    #[pyo3(get)]
    receiver: u32,
    /// Radio address of the device.
    #[pyo3(get)]
    address: u8,
    /// Where its receiver's bytes come from (e.g. "sim:static,duration_s=2").
    #[pyo3(get)]
    stream: String,
    /// The update's number (0, 1, …): a jump means updates this subscriber lost.
    #[pyo3(get)]
    seq: u64,
    /// Whether this is from the run's final update.
    #[pyo3(get)]
    last: bool,
    /// Device time of each sample, s, shape (N,).
    #[pyo3(get)]
    t: Py<PyArray1<f64>>,
    /// Unwrapped sample index of each sample, shape (N,).
    #[pyo3(get)]
    index: Py<PyArray1<u64>>,
    /// Host receive time of each sample's bytes, s on the daemon's clock, shape (N,).
    #[pyo3(get)]
    host_time: Py<PyArray1<f64>>,
    /// Specific force, m/s², shape (N, 3): calibrated when the daemon has a calibration, else
    /// at the nominal datasheet scale.
    #[pyo3(get)]
    accel: Py<PyArray2<f64>>,
    /// Angular rate, rad/s, shape (N, 3), calibrated like accel.
    #[pyo3(get)]
    gyro: Py<PyArray2<f64>>,
    /// The kept poses of its live tracker (every pose_every-th; empty without track=True).
    #[pyo3(get)]
    poses: Py<Trajectory>,
    /// Its samples cut from this update (over max_samples_per_device).
    #[pyo3(get)]
    samples_cut: u32,
    /// The device's counters since the start: samples, packets, packets_per_s (the packet
    /// rate over the last second of its time line, None at first), packets_lost,
    /// samples_missing, gaps, sample_rate_hz (Hz), rssi_dbm (dBm), lqi, drift_ppm (ppm),
    /// temp_mcu_c, temp_gyro_c (°C), mag_ut (µT, the last field reading), calibrated, tracking.
    #[pyo3(get)]
    state: Py<PyDict>,
}

#[pymethods]
impl DeviceBatch {
    fn __len__(&self, py: Python<'_>) -> usize {
        self.t.bind(py).len().unwrap_or(0)
    }

    fn __repr__(&self, py: Python<'_>) -> String {
        format!(
            "DeviceBatch(receiver {}, device {}, update {}, {} samples, {} poses)",
            self.receiver,
            self.address,
            self.seq,
            self.__len__(py),
            self.poses.bind(py).len().unwrap_or(0)
        )
    }
}

fn state<'py>(py: Python<'py>, d: &daemon::DeviceState) -> PyResult<Bound<'py, PyDict>> {
    let s = PyDict::new(py);
    s.set_item("samples", d.samples)?;
    s.set_item("packets", d.packets)?;
    s.set_item("packets_per_s", d.packets_per_s)?;
    s.set_item("packets_lost", d.packets_lost)?;
    s.set_item("samples_missing", d.samples_missing)?;
    s.set_item("gaps", d.gaps)?;
    s.set_item("sample_rate_hz", d.sample_rate_hz)?;
    s.set_item("rssi_dbm", d.rssi_dbm)?;
    s.set_item("lqi", d.lqi)?;
    s.set_item("drift_ppm", d.drift_ppm)?;
    s.set_item("temp_mcu_c", d.temp_mcu_c)?;
    s.set_item("temp_gyro_c", d.temp_gyro_c)?;
    s.set_item("mag_ut", d.mag_ut.map(|m| m.to_vec()))?;
    s.set_item("calibrated", d.calibrated)?;
    s.set_item("tracking", d.tracking)?;
    Ok(s)
}

/// The per-device batches of `u`: devices with samples or poses in it, in device order.
fn batches(py: Python<'_>, u: &TapUpdate) -> PyResult<Vec<DeviceBatch>> {
    let n = u.devices.len();
    let mut samples: Vec<Vec<&daemon::TapSample>> = vec![Vec::new(); n];
    for s in &u.samples {
        if let Some(v) = samples.get_mut(s.device as usize) {
            v.push(s);
        }
    }
    let mut poses: Vec<Vec<NavState>> = vec![Vec::new(); n];
    for p in &u.poses {
        if let Some(v) = poses.get_mut(p.device as usize) {
            v.push(p.pose);
        }
    }
    let mut out = Vec::new();
    for (i, d) in u.devices.iter().enumerate() {
        let (s, p) = (&samples[i], std::mem::take(&mut poses[i]));
        if s.is_empty() && p.is_empty() {
            continue;
        }
        let acc: Vec<[f64; 3]> = s.iter().map(|x| x.accel_mps2).collect();
        let gyr: Vec<[f64; 3]> = s.iter().map(|x| x.gyro_radps).collect();
        out.push(DeviceBatch {
            receiver: d.receiver,
            address: d.address,
            stream: d.stream_label.to_string(),
            seq: u.seq,
            last: u.last,
            t: array1(py, s.iter().map(|x| x.t_s).collect()).unbind(),
            index: PyArray1::from_vec(py, s.iter().map(|x| x.index).collect()).unbind(),
            host_time: array1(py, s.iter().map(|x| x.host_time_s).collect()).unbind(),
            accel: array2(py, &acc).unbind(),
            gyro: array2(py, &gyr).unbind(),
            poses: Py::new(py, Trajectory::new(py, p))?,
            samples_cut: d.samples_cut,
            state: state(py, d)?.unbind(),
        });
    }
    Ok(out)
}

/// The run's summary as plain Python objects.
fn summary<'py>(py: Python<'py>, s: Summary) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let streams = PyList::empty(py);
    for st in &s.streams {
        let x = PyDict::new(py);
        x.set_item("receiver", st.receiver)?;
        x.set_item("label", &st.label)?;
        x.set_item("bytes", st.decoder.bytes_received)?;
        x.set_item("frames_ok", st.decoder.frames_ok)?;
        x.set_item("frames_dropped", st.decoder.frames_dropped())?;
        x.set_item("failure", st.failure.as_deref())?;
        let devices = PyList::empty(py);
        for dev in &st.devices {
            let y = PyDict::new(py);
            y.set_item("address", dev.address)?;
            y.set_item("samples", dev.samples)?;
            y.set_item("samples_missing", dev.samples_missing)?;
            y.set_item("gaps", dev.gaps)?;
            y.set_item("packets_lost", dev.packets_lost)?;
            y.set_item("duplicates", dev.duplicates)?;
            y.set_item("drift_ppm", dev.drift_ppm)?;
            devices.append(y)?;
        }
        x.set_item("devices", devices)?;
        streams.append(x)?;
    }
    d.set_item("streams", streams)?;
    let live = PyList::empty(py);
    for l in &s.live {
        let x = PyDict::new(py);
        x.set_item("receiver", l.receiver)?;
        x.set_item("address", l.address)?;
        x.set_item("calibrated", l.calibration.is_some())?;
        if let Some(c) = &l.calibration {
            x.set_item("samples_without_temperature", c.samples_without_temperature)?;
            x.set_item("clamped_temperatures", c.clamped_temperatures)?;
        }
        if let Some(t) = &l.tracking {
            x.set_item("poses", t.poses)?;
            x.set_item("pose_delay_s", t.pose_delay_s)?;
            x.set_item("path_xy_m", t.path_xy_m)?;
            x.set_item(
                "last_position",
                t.last_pose.map(|p| [p.pos.x, p.pos.y, p.pos.z].to_vec()),
            )?;
            x.set_item("rejected", t.rejected)?;
            x.set_item("rate_hz", t.rate_hz)?;
        }
        live.append(x)?;
    }
    d.set_item("live", live)?;
    match &s.recording {
        Some(r) => {
            let x = PyDict::new(py);
            x.set_item("path", r.path.display().to_string())?;
            x.set_item("messages", r.messages)?;
            x.set_item("failure", r.failure.as_deref())?;
            x.set_item("dropped", r.dropped)?;
            d.set_item("recording", x)?;
        }
        None => d.set_item("recording", py.None())?,
    }
    d.set_item("dropped_bytes", s.dropped_bytes)?;
    d.set_item("notices", s.notices.clone())?;
    d.set_item("live_notes", s.live_notes.clone())?;
    let tap = PyDict::new(py);
    tap.set_item("updates", s.tap.updates)?;
    tap.set_item("samples", s.tap.samples)?;
    tap.set_item("poses", s.tap.poses)?;
    tap.set_item("samples_cut", s.tap.samples_cut)?;
    tap.set_item("poses_cut", s.tap.poses_cut)?;
    d.set_item("tap", tap)?;
    d.set_item("pose_every", s.pose_every)?;
    let collected = PyList::empty(py);
    for c in s.collected {
        let x = PyDict::new(py);
        x.set_item("receiver", c.receiver)?;
        x.set_item("address", c.address)?;
        x.set_item("truncated", c.truncated)?;
        x.set_item("recording", Recording { inner: c.recording })?;
        collected.append(x)?;
    }
    d.set_item("collected", collected)?;
    Ok(d)
}

/// The base-station daemon: sources → decoding → (calibration, tracking) → recording, with a
/// live tap. The function behind `basestation run` (the daemon crate).
///
/// Use it as a context manager and iterate it for the live data:
///
/// ```python
/// with microimu.Daemon(["sim:walk,duration_s=10"], track=True) as d:
///     for batch in d:              # DeviceBatch: one device, one tap update
///         print(batch.address, batch.accel.shape, len(batch.poses))
/// print(d.summary["streams"])
/// ```
///
/// sources: source strings as `basestation run --source`: serial:/dev/ttyACM0[,BAUD],
///     tcp:HOST:PORT, tcp-listen:[ADDR:]PORT, udp:[ADDR:]PORT, file:REC.bin|REC.mcap,
///     sim:SCENARIO[,key=value…] (a str is one source).
/// record: record everything (raw bytes, decoded samples, poses) to this MCAP file.
/// calibration: a Calibration or the path of a calibration file, applied live.
/// track: run the ZUPT tracker on every device (filter, detector as in track()).
/// duration_s: stop after this many seconds of host time.
/// realtime: pace simulated sources to real time (default: as fast as possible).
/// pose_every: keep (record, tap) every k-th pose (default 10).
/// collect: keep each device's samples for the summary ("collected": Recordings).
/// tap_interval_s: host time between two tap updates, s (default 0.04).
/// max_samples_per_device: most samples a batch carries (default 128; a fast simulation
///     produces more per interval: raise it to see every sample).
/// queue: updates the iterator's queue holds; an update it has no room for is lost for it
///     (counted in lost, lost_samples) and the daemon never waits for Python.
#[pyclass(module = "microimu")]
pub struct Daemon {
    config: Option<DaemonConfig>,
    running: Option<daemon::Daemon>,
    sub: Option<Subscription>,
    pending: VecDeque<DeviceBatch>,
    summary: Option<Py<PyDict>>,
}

impl Daemon {
    fn start_if_needed(&mut self) -> PyResult<()> {
        if let Some(config) = self.config.take() {
            self.running = Some(daemon::Daemon::start(config).map_err(|e| library(&e))?);
        }
        Ok(())
    }

    /// Stops nothing: waits for the end and keeps the summary.
    fn finish(&mut self, py: Python<'_>) -> PyResult<()> {
        self.pending.clear();
        if let Some(d) = self.running.take() {
            let s = detached(py, move |cp| {
                // Joining waits for the sources; a look for Ctrl-C between short waits.
                while !d.is_finished() {
                    if cp.stop() {
                        d.stop();
                    }
                    std::thread::sleep(Duration::from_millis(10));
                }
                d.join().map_err(|e| library(&e))
            })?;
            self.summary = Some(summary(py, s)?.unbind());
        }
        Ok(())
    }
}

#[pymethods]
impl Daemon {
    #[new]
    #[pyo3(signature = (sources, record=None, calibration=None, track=false, *, filter="eskf", detector=None, duration_s=None, realtime=false, pose_every=10, collect=false, tap_interval_s=0.04, max_samples_per_device=128, queue=64))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        sources: &Bound<'_, PyAny>,
        record: Option<&Bound<'_, PyAny>>,
        calibration: Option<&Bound<'_, PyAny>>,
        track: bool,
        filter: &str,
        detector: Option<&str>,
        duration_s: Option<f64>,
        realtime: bool,
        pose_every: u32,
        collect: bool,
        tap_interval_s: f64,
        max_samples_per_device: u32,
        queue: usize,
    ) -> PyResult<Self> {
        let list: Vec<String> = match sources.extract::<String>() {
            Ok(s) => vec![s],
            Err(_) => sources.extract().map_err(|_| {
                error("sources: expected a list of source strings such as [\"sim:walk\"]")
            })?,
        };
        if list.is_empty() {
            return Err(error(
                "sources: give at least one source, e.g. [\"sim:walk\"] or [\"serial:/dev/ttyACM0\"]",
            ));
        }
        let specs = list
            .iter()
            .map(|s| {
                s.parse::<SourceSpec>()
                    .map_err(|e| error(format!("sources: {s:?}: {e:#}")))
            })
            .collect::<PyResult<Vec<_>>>()?;
        if pose_every == 0 {
            return Err(error("pose_every: expected at least 1"));
        }
        if let Some(d) = duration_s
            && !(d.is_finite() && d > 0.0)
        {
            return Err(error(format!(
                "duration_s: expected a positive number of s, got {d}"
            )));
        }
        if !(tap_interval_s.is_finite() && tap_interval_s > 0.0) {
            return Err(error(format!(
                "tap_interval_s: expected a positive number of s, got {tap_interval_s}"
            )));
        }
        if max_samples_per_device == 0 || queue == 0 {
            return Err(error(
                "max_samples_per_device and queue: expected at least 1",
            ));
        }
        let tap = Tap::new(TapOptions {
            interval_s: tap_interval_s,
            max_samples_per_device,
        });
        let sub = tap.subscribe_with_queue(queue);
        let mut config = DaemonConfig::new(specs).with_tap(tap);
        config.duration_s = duration_s;
        config.realtime = realtime;
        config.pose_every = pose_every;
        config.collect_samples = collect;
        config.software = format!("microimu (Python) {}", env!("CARGO_PKG_VERSION"));
        if let Some(r) = record {
            config.record = Some(path_arg(r, "record")?);
        }
        if let Some(c) = calibration {
            config.calibration = Some(if let Ok(c) = c.cast::<Calibration>() {
                let c = c.try_borrow()?;
                let text = c
                    .file()
                    .to_toml()
                    .map_err(|e| error(format!("calibration: {e}")))?;
                daemon::Calibration::from_text(text, c.path_name()).map_err(|e| library(&e))?
            } else {
                let p = path_arg(c, "calibration")?;
                daemon::Calibration::load(&p).map_err(|e| library(&e))?
            });
        }
        if track {
            let f: FilterKind = filter.parse().map_err(|_| {
                error(format!(
                    "filter: unknown {filter:?}; use \"eskf\" or \"paper\""
                ))
            })?;
            let d: Option<DetectorKind> = detector
                .map(|d| {
                    d.parse().map_err(|_| {
                        error(format!(
                            "detector: unknown {d:?}; use adaptive, shoe, are, mv or gyro"
                        ))
                    })
                })
                .transpose()?;
            config.track = Some(offline::track::config_for(f, d).map_err(|e| library(&e))?);
        } else if detector.is_some() || filter != "eskf" {
            return Err(error("filter and detector apply with track=True only"));
        }
        Ok(Self {
            config: Some(config),
            running: None,
            sub: Some(sub),
            pending: VecDeque::new(),
            summary: None,
        })
    }

    /// Starts the run (sources, processing, recording); `with` and iteration start it too.
    /// Raises microimu.Error for a source that cannot start (unknown scenario, missing file),
    /// a recording that cannot be created or a calibration that cannot be inverted.
    fn start(&mut self) -> PyResult<()> {
        self.start_if_needed()
    }

    fn __enter__(slf: Bound<'_, Self>) -> PyResult<Bound<'_, Self>> {
        slf.borrow_mut().start_if_needed()?;
        Ok(slf)
    }

    /// Stops the run (if still running) and waits for its end; the summary is then ready.
    #[pyo3(signature = (*_args))]
    fn __exit__(
        &mut self,
        py: Python<'_>,
        _args: &Bound<'_, pyo3::types::PyTuple>,
    ) -> PyResult<bool> {
        self.stop();
        self.finish(py)?;
        Ok(false)
    }

    fn __iter__(slf: Bound<'_, Self>) -> PyResult<Bound<'_, Self>> {
        slf.borrow_mut().start_if_needed()?;
        Ok(slf)
    }

    fn __next__(&mut self, py: Python<'_>) -> PyResult<DeviceBatch> {
        self.start_if_needed()?;
        loop {
            if let Some(b) = self.pending.pop_front() {
                return Ok(b);
            }
            let Some(sub) = &self.sub else {
                self.finish(py)?;
                return Err(PyStopIteration::new_err(()));
            };
            let got: Option<Arc<TapUpdate>> = detached(py, |cp| {
                loop {
                    match sub.recv_timeout(WAIT) {
                        Ok(u) => return Ok(Some(u)),
                        Err(daemon::RecvError::Ended) => return Ok(None),
                        Err(daemon::RecvError::Empty) => {
                            if cp.stop() {
                                return Ok(None);
                            }
                        }
                    }
                }
            })?;
            match got {
                Some(u) => self.pending.extend(batches(py, &u)?),
                None => {
                    self.finish(py)?;
                    return Err(PyStopIteration::new_err(()));
                }
            }
        }
    }

    /// Asks every source and the processing to stop; what was read is still processed, and
    /// the iteration ends after the last update.
    fn stop(&self) {
        if let Some(d) = &self.running {
            d.stop();
        }
    }

    /// Waits for the end of the run (sources ended, duration passed or stop()) and returns
    /// the summary. Ctrl-C stops the run.
    fn join<'py>(&mut self, py: Python<'py>) -> PyResult<Py<PyDict>> {
        self.start_if_needed()?;
        self.finish(py)?;
        self.summary
            .as_ref()
            .map(|s| s.clone_ref(py))
            .ok_or_else(|| error("the daemon has no summary"))
    }

    /// Whether the run has ended.
    #[getter]
    fn finished(&self) -> bool {
        self.config.is_none() && self.running.as_ref().is_none_or(|d| d.is_finished())
    }

    /// The run's summary once it has ended (None before): streams (bytes, frames, devices
    /// with samples, samples_missing, gaps, packets_lost, duplicates, drift_ppm), live
    /// (calibration counters, tracking: poses, path_xy_m in m, last_position in m), recording
    /// (path, messages, failure, dropped), notices, tap (updates, samples, poses, samples_cut,
    /// poses_cut), collected (with collect=True: receiver, address, recording).
    #[getter]
    fn summary(&self, py: Python<'_>) -> Option<Py<PyDict>> {
        self.summary.as_ref().map(|s| s.clone_ref(py))
    }

    /// Tap updates the iterator lost because its queue was full.
    #[getter]
    fn lost(&self) -> u64 {
        self.sub.as_ref().map_or(0, Subscription::lost)
    }

    /// Samples in the updates it lost.
    #[getter]
    fn lost_samples(&self) -> u64 {
        self.sub.as_ref().map_or(0, Subscription::lost_samples)
    }

    fn __repr__(&self) -> String {
        let state = if self.config.is_some() {
            "not started"
        } else if self.finished() {
            "finished"
        } else {
            "running"
        };
        format!("Daemon({state})")
    }
}
