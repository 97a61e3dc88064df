//! `microimu.allan`: the Allan-deviation family and IEEE 952 noise parameters, through the same
//! `allan` calls as `basestation allan` (a curve per column by `analysis::analyse`, the noise
//! parameters by `params::extract` of the overlapping-ADEV curve).

use std::collections::BTreeSet;
use std::ops::ControlFlow;

use ::allan::analysis::{Curve, NoiseModel, Options, Point, analyse_interruptible};
use ::allan::{Deviation, NoiseParams, Phase, TauGrid, params};
use numpy::ndarray::{Array1, Array2, Axis, Ix1, Ix2};
use numpy::{IntoPyArray, PyArray1, PyArrayDyn, PyUntypedArrayMethods};
use pyo3::prelude::*;

use crate::convert::{input, view1};
use crate::detach::detached;
use crate::error::error;

/// Turns a caller's `taus` into a grid: text as the CLI's `--taus`, or averaging times in s.
fn grid(taus: Option<&Bound<'_, PyAny>>) -> PyResult<TauGrid> {
    let Some(taus) = taus else {
        return Ok(TauGrid::Octave);
    };
    if let Ok(text) = taus.extract::<String>() {
        return TauGrid::parse(&text).map_err(|e| {
            error(format!(
                "taus: {e} (give \"octave\", \"decade\", \"all\", \"N/decade\" or an array of τ in s)"
            ))
        });
    }
    let a = input(taus, "taus")?;
    let v = view1(&a, "taus", "averaging time τ in s")?;
    if v.is_empty() {
        return Err(error(
            "taus: the array of τ is empty; give at least one τ in s",
        ));
    }
    if let Some((i, t)) = v
        .iter()
        .enumerate()
        .find(|(_, t)| !(t.is_finite() && **t > 0.0))
    {
        return Err(error(format!(
            "taus[{i}] = {t}: every τ must be a positive number of seconds"
        )));
    }
    Ok(TauGrid::Explicit(v.to_vec()))
}

/// The samples of `x` as one owned series per column (copied with the GIL held, so the
/// detached analysis never reads memory that Python code could change meanwhile).
fn columns(x: &Bound<'_, PyAny>) -> PyResult<(Vec<Vec<f64>>, bool)> {
    let a = input(x, "x")?;
    let v = a.as_array();
    match v.ndim() {
        1 => Ok((
            vec![collect(v.into_dimensionality::<Ix1>().map_err(shape_err)?)],
            false,
        )),
        2 => {
            let v = v.into_dimensionality::<Ix2>().map_err(shape_err)?;
            Ok((v.axis_iter(Axis(1)).map(collect).collect(), true))
        }
        d => Err(error(format!(
            "x: expected shape (N,) or (N, k), one row per sample, got {d} dimensions"
        ))),
    }
}

fn shape_err(_: numpy::ndarray::ShapeError) -> PyErr {
    error("x: expected shape (N,) or (N, k), one row per sample")
}

/// One column with room for the extra phase point, so the in-place conversion does not
/// reallocate.
fn collect(c: numpy::ndarray::ArrayView1<'_, f64>) -> Vec<f64> {
    let mut out = Vec::with_capacity(c.len() + 1);
    match c.as_slice() {
        Some(s) => out.extend_from_slice(s),
        None => out.extend(c.iter().copied()),
    }
    out
}

/// The curve of one column and its noise parameters.
struct Column {
    curve: Curve,
    params: Option<NoiseParams>,
}

fn analyse_column(
    samples: Vec<f64>,
    tau0: f64,
    phase_data: bool,
    grid: &TauGrid,
    opts: &Options,
    stop: &mut dyn FnMut() -> bool,
) -> Result<Option<Column>, ::allan::Error> {
    let phase = if phase_data {
        Phase::from_phase(samples, tau0)?
    } else {
        Phase::from_rate_vec(samples, tau0)?
    };
    let mut progress = |_: u64, _: u64| {
        if stop() {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    };
    let ControlFlow::Continue(curve) = analyse_interruptible(&phase, grid, opts, &mut progress)
    else {
        return Ok(None);
    };
    // The noise parameters are read from the overlapping ADEV, whatever the table shows.
    let oadev = if opts.deviation == Deviation::Oadev {
        None
    } else {
        let o = Options {
            deviation: Deviation::Oadev,
            ..*opts
        };
        match analyse_interruptible(&phase, grid, &o, &mut progress) {
            ControlFlow::Continue(c) => Some(c),
            ControlFlow::Break(()) => return Ok(None),
        }
    };
    let params = params::extract(oadev.as_ref().unwrap_or(&curve));
    Ok(Some(Column { curve, params }))
}

/// Deviations of a record over averaging times τ, with confidence bounds; see `allan()`.
///
/// Arrays have one entry per τ (shape (M,)), or one column per input column (shape (M, k)) when
/// `x` had shape (N, k). Values are in the units of `x` per second for phase data, in the
/// units of `x` for frequency (rate) data (rad/s, m/s², …). A bound or noise exponent that
/// could not be computed is NaN.
#[pyclass(module = "microimu", frozen)]
pub struct AllanResult {
    /// Averaging times τ (s), shape (M,).
    #[pyo3(get)]
    taus: Py<PyArray1<f64>>,
    /// Averaging factors m = τ·rate, shape (M,).
    #[pyo3(get)]
    m: Py<PyArray1<i64>>,
    /// The deviation, shape (M,) or (M, k), in the units of the rate samples.
    #[pyo3(get)]
    deviation: Py<PyArrayDyn<f64>>,
    /// Lower confidence bound of the deviation (NaN where none), same shape and units.
    #[pyo3(get)]
    lo: Py<PyArrayDyn<f64>>,
    /// Upper confidence bound of the deviation (NaN where none), same shape and units.
    #[pyo3(get)]
    hi: Py<PyArrayDyn<f64>>,
    /// Number of terms in the estimator sum at each τ (0 where no value), same shape.
    #[pyo3(get)]
    n: Py<PyArrayDyn<i64>>,
    /// Noise exponent α (S_y ∝ f^α) used for the confidence bounds (NaN where none).
    #[pyo3(get)]
    alpha: Py<PyArrayDyn<f64>>,
    /// Equivalent degrees of freedom of each value (NaN where none).
    #[pyo3(get)]
    edf: Py<PyArrayDyn<f64>>,
    /// The deviation computed: "adev", "oadev", "mdev", "hdev", "ohdev" or "totdev".
    #[pyo3(get)]
    kind: &'static str,
    /// Sample rate of the input (Hz).
    #[pyo3(get)]
    rate: f64,
    /// Two-sided confidence level of `lo` and `hi` (None: no bounds were computed).
    #[pyo3(get)]
    confidence: Option<f64>,
    /// Whether `x` was "frequency" (rate samples) or "phase" data.
    #[pyo3(get)]
    data: &'static str,
    params: Vec<Option<NoiseParams>>,
}

#[pymethods]
impl AllanResult {
    /// IEEE 952 noise parameters of input column `column` (0 for a 1-D input), read from the
    /// overlapping Allan deviation of that column (whatever `kind` is), as `basestation allan`
    /// reports them in its summary.
    #[pyo3(signature = (column=0))]
    fn noise(&self, column: usize) -> PyResult<NoiseParameters> {
        let k = self.params.len();
        let p = self.params.get(column).ok_or_else(|| {
            error(format!(
                "column {column} out of range: the input had {k} column(s), 0..{k}"
            ))
        })?;
        let p = p.as_ref().ok_or_else(|| {
            error("no deviation could be computed at any τ, so there are no noise parameters")
        })?;
        Ok(NoiseParameters::from(p))
    }

    fn __len__(&self, py: Python<'_>) -> usize {
        self.taus.bind(py).len()
    }

    fn __repr__(&self, py: Python<'_>) -> String {
        format!(
            "AllanResult(kind={:?}, data={:?}, rate={} Hz, {} τ, {} column(s))",
            self.kind,
            self.data,
            self.rate,
            self.taus.bind(py).len(),
            self.params.len()
        )
    }
}

/// IEEE Std 952 noise parameters of a rate record (Annex C slope lines and a weighted fit).
///
/// For rate samples in u (rad/s, m/s²): N in u/√Hz (= u·√s), B in u, K in u/√s, Q in u·s,
/// R in u/s; every τ in s. A term whose slope does not appear on the curve is None.
#[pyclass(module = "microimu", frozen, get_all)]
pub struct NoiseParameters {
    /// White-noise density N (angle/velocity random walk), u/√Hz: the −½ line read at τ = 1 s.
    #[pyo3(name = "N")]
    n: Option<f64>,
    /// τ (s) of the curve point the −½ line passes through.
    #[pyo3(name = "tau_N")]
    tau_n: Option<f64>,
    /// Bias instability B = min / 0.6643, u.
    #[pyo3(name = "B")]
    b: f64,
    /// τ (s) of the minimum of the deviation.
    #[pyo3(name = "tau_B")]
    tau_b: f64,
    /// The minimum of the deviation itself (the paper's "drift"), u.
    min_deviation: f64,
    /// Rate random walk K, u/√s: the +½ line read at τ = 3 s.
    #[pyo3(name = "K")]
    k: Option<f64>,
    /// τ (s) of the curve point the +½ line passes through.
    #[pyo3(name = "tau_K")]
    tau_k: Option<f64>,
    /// Quantisation noise Q, u·s: the −1 line read at τ = √3 s.
    #[pyo3(name = "Q")]
    q: Option<f64>,
    /// τ (s) of the curve point the −1 line passes through.
    #[pyo3(name = "tau_Q")]
    tau_q: Option<f64>,
    /// Rate ramp R, u/s: the +1 line read at τ = √2 s.
    #[pyo3(name = "R")]
    r: Option<f64>,
    /// τ (s) of the curve point the +1 line passes through.
    #[pyo3(name = "tau_R")]
    tau_r: Option<f64>,
    /// Allan deviation at τ = 1 s (grid point or log-log interpolation), u.
    adev_1s: Option<f64>,
    /// The flat region: the first local minimum with a slope within ±0.2 of zero, u.
    floor: Option<f64>,
    /// τ (s) of the flat region.
    tau_floor: Option<f64>,
    /// Weighted least-squares fit of Q, N, B, K, R with 1-σ uncertainties (None when too few
    /// points carry an EDF): keys "Q", "N", "B", "K", "R", "sigma_Q", …, "sigma_R",
    /// "reduced_chi2".
    fit: Option<std::collections::BTreeMap<&'static str, f64>>,
}

impl From<&NoiseParams> for NoiseParameters {
    fn from(p: &NoiseParams) -> Self {
        let value = |l: Option<params::LineRead>| l.map(|l| l.value);
        let tau = |l: Option<params::LineRead>| l.map(|l| l.tau_point);
        Self {
            n: value(p.white),
            tau_n: tau(p.white),
            b: p.bias_instability,
            tau_b: p.tau_min,
            min_deviation: p.min_dev,
            k: value(p.random_walk),
            tau_k: tau(p.random_walk),
            q: value(p.quantisation),
            tau_q: tau(p.quantisation),
            r: value(p.rate_ramp),
            tau_r: tau(p.rate_ramp),
            adev_1s: p.adev_1s,
            floor: value(p.floor),
            tau_floor: tau(p.floor),
            fit: p.fit.as_ref().map(|f| {
                [
                    ("Q", f.q.value),
                    ("N", f.n.value),
                    ("B", f.b.value),
                    ("K", f.k.value),
                    ("R", f.r.value),
                    ("sigma_Q", f.q.sigma),
                    ("sigma_N", f.n.sigma),
                    ("sigma_B", f.b.sigma),
                    ("sigma_K", f.k.sigma),
                    ("sigma_R", f.r.sigma),
                    ("reduced_chi2", f.reduced_chi2),
                ]
                .into_iter()
                .collect()
            }),
        }
    }
}

#[pymethods]
impl NoiseParameters {
    fn __repr__(&self) -> String {
        let f = |v: Option<f64>| v.map_or("None".to_string(), |x| format!("{x:.4e}"));
        format!(
            "NoiseParameters(N={}, B={:.4e}, K={}, tau_B={} s)",
            f(self.n),
            self.b,
            f(self.k),
            self.tau_b
        )
    }
}

/// One table per quantity: rows = the union of the columns' averaging factors, columns = the
/// input's columns (a 1-D input gives 1-D arrays).
fn assemble(py: Python<'_>, cols: &[Column], two_d: bool, meta: Meta) -> AllanResult {
    let ms: BTreeSet<usize> = cols
        .iter()
        .flat_map(|c| c.curve.points.iter().map(|p| p.m))
        .collect();
    let ms: Vec<usize> = ms.into_iter().collect();
    let tau0 = 1.0 / meta.rate;
    let k = cols.len();
    let table = |f: &dyn Fn(&Point) -> f64| {
        let mut a = Array2::from_elem((ms.len(), k), f64::NAN);
        for (j, c) in cols.iter().enumerate() {
            for p in &c.curve.points {
                if let Ok(i) = ms.binary_search(&p.m) {
                    a[(i, j)] = f(p);
                }
            }
        }
        a
    };
    let shape = |a: Array2<f64>| {
        if two_d {
            a.into_dyn().into_pyarray(py).unbind()
        } else {
            a.column(0).to_owned().into_dyn().into_pyarray(py).unbind()
        }
    };
    let nan = f64::NAN;
    let counts = table(&|p| p.n as f64).mapv(|v| if v.is_nan() { 0 } else { v as i64 });
    let counts = if two_d {
        counts.into_dyn().into_pyarray(py).unbind()
    } else {
        counts
            .column(0)
            .to_owned()
            .into_dyn()
            .into_pyarray(py)
            .unbind()
    };
    AllanResult {
        taus: Array1::from_iter(ms.iter().map(|&m| m as f64 * tau0))
            .into_pyarray(py)
            .unbind(),
        m: Array1::from_iter(ms.iter().map(|&m| m as i64))
            .into_pyarray(py)
            .unbind(),
        deviation: shape(table(&|p| p.dev)),
        lo: shape(table(&|p| p.lo.unwrap_or(nan))),
        hi: shape(table(&|p| p.hi.unwrap_or(nan))),
        n: counts,
        alpha: shape(table(&|p| p.alpha.map_or(nan, f64::from))),
        edf: shape(table(&|p| p.edf.unwrap_or(nan))),
        kind: meta.kind,
        rate: meta.rate,
        confidence: meta.confidence,
        data: meta.data,
        params: cols.iter().map(|c| c.params.clone()).collect(),
    }
}

struct Meta {
    kind: &'static str,
    rate: f64,
    confidence: Option<f64>,
    data: &'static str,
}

/// Allan deviation (or a relative) of `x` sampled at `rate` Hz, with confidence bounds and the
/// IEEE 952 noise parameters; the computation of `basestation allan`.
///
/// x: samples, shape (N,) or (N, k) (one column per sensor axis). With data="frequency"
///     (default) these are rate samples in SI units (rad/s, m/s², µT, or fractional
///     frequency); with data="phase" they are phase samples (rad, s).
/// rate: sample rate in Hz (τ₀ = 1/rate s).
/// taus: "octave" (m = 1, 2, 4, …, default), "decade" (1, 2, 5, 10, …), "all", "N/decade",
///     or an array of averaging times in s (each rounded to a whole number of samples).
/// deviation: "oadev" (overlapping Allan, default), "adev", "mdev", "hdev", "ohdev", "totdev".
/// confidence: two-sided confidence level of `lo`/`hi` (0.683 = 1 σ), or None for the
///     deviations alone (no noise identification, no bounds: the least work).
/// data: "frequency" (rate samples; "freq" also accepted) or "phase".
/// alpha: None to identify the noise type at each τ from the data (lag-1 autocorrelation),
///     or a fixed noise exponent α (−4..2) for the equivalent degrees of freedom (e.g. to
///     reproduce a published table).
///
/// Runs without the GIL; Ctrl-C interrupts it between averaging times.
/// Raises microimu.Error for a wrong shape, a NaN or infinite sample, a bad option.
#[pyfunction]
#[pyo3(
    signature = (x, rate, taus=None, deviation="oadev", confidence=Some(0.683), data="frequency", alpha=None),
    text_signature = "(x, rate, taus='octave', deviation='oadev', confidence=0.683, data='frequency', alpha=None)"
)]
#[allow(clippy::too_many_arguments)]
pub fn allan(
    py: Python<'_>,
    x: &Bound<'_, PyAny>,
    rate: f64,
    taus: Option<&Bound<'_, PyAny>>,
    deviation: &str,
    confidence: Option<f64>,
    data: &str,
    alpha: Option<i32>,
) -> PyResult<AllanResult> {
    let dev = Deviation::from_name(deviation).ok_or_else(|| {
        error(format!(
            "deviation: unknown {deviation:?}; use one of adev, oadev, mdev, hdev, ohdev, totdev"
        ))
    })?;
    if !(rate.is_finite() && rate > 0.0) {
        return Err(error(format!(
            "rate: the sample rate must be a positive number of Hz, got {rate}"
        )));
    }
    if let Some(c) = confidence
        && !(c > 0.0 && c < 1.0)
    {
        return Err(error(format!(
            "confidence: {c} must be between 0 and 1 (0.683 for 1 σ), or None for no bounds"
        )));
    }
    let (phase_data, data) = match data {
        "frequency" | "freq" => (false, "frequency"),
        "phase" => (true, "phase"),
        other => {
            return Err(error(format!(
                "data: unknown {other:?}; use \"frequency\" (rate samples) or \"phase\""
            )));
        }
    };
    let noise = match (confidence, alpha) {
        (None, None) => NoiseModel::None,
        (None, Some(_)) => {
            return Err(error(
                "alpha sets the noise type of the confidence bounds; give a confidence level too",
            ));
        }
        (Some(_), None) => NoiseModel::Identify,
        (Some(_), Some(a)) if (-4..=2).contains(&a) => NoiseModel::Fixed(a),
        (Some(_), Some(a)) => {
            return Err(error(format!(
                "alpha: noise exponent {a} is outside -4..2 (or None to identify it)"
            )));
        }
    };
    let grid = grid(taus)?;
    let (series, two_d) = columns(x)?;
    let opts = Options {
        deviation: dev,
        confidence: confidence.unwrap_or(::allan::edf::ONE_SIGMA),
        noise,
    };
    let tau0 = 1.0 / rate;
    let ncols = series.len();
    let cols = detached(py, move |cp| {
        let mut out = Vec::with_capacity(series.len());
        for (j, s) in series.into_iter().enumerate() {
            let name = if two_d {
                format!("x[:, {j}]")
            } else {
                "x".to_string()
            };
            match analyse_column(s, tau0, phase_data, &grid, &opts, &mut || cp.stop()) {
                Ok(Some(c)) => out.push(c),
                Ok(None) => return Ok(None),
                Err(e) => return Err(error(format!("{name}: {e}"))),
            }
        }
        Ok(Some(out))
    })?;
    // `None` only when a signal handler raised, and then `detached` returned its error.
    let cols = cols.ok_or_else(|| error("interrupted"))?;
    if ncols == 0 || cols.iter().all(|c| c.curve.points.is_empty()) {
        return Err(error(format!(
            "x: no {} value at any τ of the grid; the record is too short for it (give more \
             samples, or τ shorter than the record)",
            dev.name()
        )));
    }
    Ok(assemble(
        py,
        &cols,
        two_d,
        Meta {
            kind: dev.name(),
            rate,
            confidence,
            data,
        },
    ))
}
