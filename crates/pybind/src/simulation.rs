//! `microimu.simulate` and `microimu.scenarios`: a scenario through the device model
//! (`offline::simulate`, what `basestation simulate` runs), decoded by the live pipeline.

use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyDictMethods, PyFloat, PyInt, PyString};
use recording::{ReadOptions, Recording as Rec};

use crate::error::{error, library, recording as rec_err};
use crate::rec::Recording;

/// A setting's value as the `key=value` text of `basestation simulate --set`.
fn setting(key: &str, v: &Bound<'_, PyAny>) -> PyResult<String> {
    if v.is_instance_of::<PyBool>() {
        let b: bool = v.extract()?;
        return Ok(b.to_string());
    }
    if v.is_instance_of::<PyInt>() || v.is_instance_of::<PyFloat>() {
        let r = v.repr()?.to_string();
        // TOML spells the special floats without Python's capitals.
        return Ok(match r.as_str() {
            "inf" => "inf".into(),
            "-inf" => "-inf".into(),
            "nan" => "nan".into(),
            _ => r,
        });
    }
    if v.is_instance_of::<PyString>() {
        return v.extract();
    }
    Err(error(format!(
        "{key}: expected a number, a bool or a str, got {}",
        v.repr().map_or_else(|_| "?".to_string(), |r| r.to_string())
    )))
}

/// The truth as a recording: the CSV `basestation simulate` writes beside its output
/// (`*.truth.csv`), made by the same writer and read back, so it equals that file.
fn truth_recording(
    exp: &sim::scenario::Experiment,
    truth: &[motion::TruthSample],
) -> PyResult<Rec> {
    let mut text = Vec::with_capacity(truth.len() * 200 + 512);
    offline::simulate::write_truth_header(&mut text, exp).map_err(|e| error(e.to_string()))?;
    for (k, s) in truth.iter().enumerate() {
        offline::simulate::write_truth_row(&mut text, k as u64, s)
            .map_err(|e| error(e.to_string()))?;
    }
    Rec::read_csv_from(
        std::io::Cursor::new(text),
        std::path::Path::new("simulated truth"),
        &ReadOptions::default(),
    )
    .map_err(rec_err)
}

/// Runs a scenario through the device model (sensors, firmware, radio channel, receiver) and
/// decodes the receiver's bytes with the live pipeline: the same run as `basestation simulate
/// SCENARIO --seed SEED --set key=value …`.
///
/// scenario: a built-in name (static, cube, turntable, mag-rotation, climate-chamber, walk; see
///     microimu.scenarios()) or the path of a scenario TOML file.
/// seed: seed of every random draw (the same seed gives the same recording).
/// **settings: scenario settings, e.g. duration_s=10, rate_hz=340; dotted keys as a dict:
///     **{"channel.loss": 0.01}.
///
/// Returns (recording, truth): the decoded samples (t s reconstructed from the sample counters,
/// ax..az m/s², gx..gz rad/s, mx..mz µT, temperatures °C; turntable and cube also wx_ref..,
/// pose) and the true state at every sample instant (columns sample, t (true time, s), x, y, z
/// (m), qw..qz, vx..vz (m/s), wx..wz (rad/s), fx..fz (m/s²), temp (°C), wx_ref.., pose,
/// stationary). The recording's row at time t is truth row round(t·rate_hz) +
/// int(truth.meta["first_index"]).
///
/// Runs without the GIL. Raises microimu.Error for an unknown scenario or setting.
#[pyfunction]
#[pyo3(signature = (scenario, seed=0, **settings))]
pub fn simulate(
    py: Python<'_>,
    scenario: &str,
    seed: u64,
    settings: Option<&Bound<'_, PyDict>>,
) -> PyResult<(Recording, Recording)> {
    let mut sets = Vec::new();
    if let Some(d) = settings {
        for (k, v) in d.iter() {
            let k: String = k.extract()?;
            sets.push(format!("{k}={}", setting(&k, &v)?));
        }
    }
    let sc = offline::simulate::scenario(scenario, Some(seed), &sets).map_err(|e| library(&e))?;
    let all = py
        .detach(|| offline::simulate::simulate(&sc))
        .map_err(|e| library(&e))?;
    let mut truth = truth_recording(&sc.experiment, &all.truth)?;
    truth.set_meta("first_index", all.simulated.first_index.to_string());
    Ok((
        Recording {
            inner: all.simulated.recording,
        },
        Recording { inner: truth },
    ))
}

/// The built-in scenarios: name → dict with "description", "duration_s" (s, the whole motion)
/// and "settings" (every settable key → its default, as text).
#[pyfunction]
pub fn scenarios<'py>(py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
    let out = PyDict::new(py);
    for s in offline::simulate::list(None).map_err(|e| library(&e))? {
        let d = PyDict::new(py);
        d.set_item("description", &s.description)?;
        d.set_item("duration_s", s.duration_s)?;
        let keys = PyDict::new(py);
        for (k, v) in &s.keys {
            keys.set_item(k, v)?;
        }
        d.set_item("settings", keys)?;
        out.set_item(&s.label, d)?;
    }
    Ok(out)
}
