//! Calibrated uncertainty on the firmware model: over many seeds (one simulated unit each, its
//! true error parameters drawn from the seed), the recovered parameters lie within ±1 and ±2
//! reported standard errors as often as a normal distribution says (68.3 % / 95.4 %).
//!
//! Each run goes sensors → firmware → radio channel → receiver → receive pipeline, exactly as
//! `calib_on_model.rs`; the fit uses calib's public API. The truth is mapped into the fit's
//! parametrisation frame-free (see `accel_truth` and `mag_truth`): a norm criterion cannot see a
//! rotation of the sensor frame, so the true model is brought to the same canonical form first.
//!
//! Tolerances are three binomial standard deviations with the number of seeds as the sample size
//! (the nine parameters of one seed are correlated, so the seeds are the independent units), and
//! the mean of z² within three of its standard deviations √(2/seeds) of 1.

use nalgebra::{Matrix3, Vector3};
use sim::device::UnitParams;
use sim::scenario::{Experiment, ScenarioFile, builtin};

const P1: f64 = 0.6827;
const P2: f64 = 0.9545;

fn run(scenario: &str, sets: &[String]) -> (recording::Recording, UnitParams) {
    let file = ScenarioFile::resolve(builtin(scenario).unwrap(), scenario, sets).unwrap();
    let exp = Experiment::new(file, scenario).unwrap();
    let (_, bytes) = exp.run(Vec::new(), |_, _| {}).unwrap();
    (pipeline::decode_to_recording(&bytes, None).0, exp.params)
}

fn rows(rec: &recording::Recording, cols: [&str; 3]) -> Vec<[f64; 3]> {
    let [x, y, z] = rec.require3(cols).unwrap();
    (0..x.len())
        .map(|i| [x[i], y[i], z[i]])
        .filter(|v| v.iter().all(|c| c.is_finite()))
        .collect()
}

/// The true accelerometer model in the norm fit's frame. The simulator measures
/// `a_meas = S (a + B) + n` in m/s² (bias before the matrix, as calib's triad; the pipeline's
/// nominal count conversion uses the same 9.80665 m/s² as the sensor model). For any rotation Q,
/// `‖Q (S⁻¹ a_meas − B)‖ = ‖a‖`, so the fit finds `S Qᵀ` lower-triangular (x sensing axis on the
/// frame's x axis, y sensing axis in the x–y plane) and the rotated offset `Q B`. With the QR
/// decomposition `Sᵀ = Q₁ R` (positive diagonal), `S Q₁ = Rᵀ` and the offset is `Q₁ᵀ B`.
fn accel_truth(s: &Matrix3<f64>, b: &Vector3<f64>) -> (Matrix3<f64>, Vector3<f64>) {
    let qr = s.transpose().qr();
    let (mut q, mut r) = (qr.q(), qr.r());
    for i in 0..3 {
        if r[(i, i)] < 0.0 {
            r.row_mut(i).neg_mut();
            q.column_mut(i).neg_mut();
        }
    }
    (r.transpose(), q.transpose() * b)
}

/// The true magnetometer model in the ellipsoid fit's frame. The simulator measures
/// `m = S_m (m' + B_m) + n` in µT; the fit's correction `C = S⁻¹` is symmetric positive definite.
/// With the polar decomposition `S_m⁻¹ = Q P` (P symmetric positive definite), `‖Qᵀ(S_m⁻¹ m − B_m)‖
/// = ‖m'‖`, so the fit finds `S = P⁻¹` and `B = Qᵀ B_m` (the simulator draws a symmetric S_m, so
/// Q = I unless S_m were not positive definite).
fn mag_truth(s: &Matrix3<f64>, b: &Vector3<f64>) -> (Matrix3<f64>, Vector3<f64>) {
    let c = s.try_inverse().unwrap();
    let e = (c.transpose() * c).symmetric_eigen();
    let p = e.eigenvectors
        * Matrix3::from_diagonal(&e.eigenvalues.map(f64::sqrt))
        * e.eigenvectors.transpose();
    let q = c * p.try_inverse().unwrap();
    (p.try_inverse().unwrap(), q.transpose() * b)
}

/// z-scores of one seed's fit, grouped by parameter.
#[derive(Default)]
struct Coverage {
    /// One z list per parameter name.
    z: Vec<(&'static str, Vec<f64>)>,
    seeds: usize,
}

impl Coverage {
    fn push(&mut self, name: &'static str, est: f64, truth: f64, se: f64) {
        assert!(se > 0.0 && se.is_finite(), "{name}: standard error {se}");
        let z = (est - truth) / se;
        match self.z.iter_mut().find(|(n, _)| *n == name) {
            Some((_, v)) => v.push(z),
            None => self.z.push((name, vec![z])),
        }
    }

    fn all(&self, names: &[&str]) -> Vec<f64> {
        self.z
            .iter()
            .filter(|(n, _)| names.contains(n))
            .flat_map(|(_, v)| v.iter().copied())
            .collect()
    }

    /// (fraction within 1, fraction within 2, mean z², max |z|) over the parameters `names`.
    fn stats(&self, names: &[&str]) -> (f64, f64, f64, f64) {
        let z = self.all(names);
        let n = z.len() as f64;
        let p1 = z.iter().filter(|v| v.abs() <= 1.0).count() as f64 / n;
        let p2 = z.iter().filter(|v| v.abs() <= 2.0).count() as f64 / n;
        let z2 = z.iter().map(|v| v * v).sum::<f64>() / n;
        let max = z.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        (p1, p2, z2, max)
    }

    fn report(&self, what: &str) -> String {
        let mut s = format!("{what} ({} seeds):", self.seeds);
        for (n, v) in &self.z {
            let z2 = v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64;
            s += &format!(" {n} rms z {:.2};", z2.sqrt());
        }
        s
    }

    /// Asserts calibrated coverage over the parameters `names`.
    fn assert_calibrated(&self, what: &str, names: &[&str]) {
        let (p1, p2, z2, max) = self.stats(names);
        let n = self.seeds as f64;
        let tol = |p: f64| 3.0 * (p * (1.0 - p) / n).sqrt();
        let msg = format!(
            "{}\n{what}: within 1 SE {p1:.3}, within 2 SE {p2:.3}, mean z² {z2:.3}, max |z| {max:.2}",
            self.report(what)
        );
        eprintln!("{msg}");
        assert!((p1 - P1).abs() <= tol(P1), "1-SE coverage off: {msg}");
        assert!((p2 - P2).abs() <= tol(P2), "2-SE coverage off: {msg}");
        assert!(
            (z2 - 1.0).abs() <= 3.0 * (2.0 / n).sqrt(),
            "mean z² off: {msg}"
        );
        // P(|z| > 6) is 2e-9 per value: with a few thousand values, any such z is a wrong SE.
        assert!(max < 6.0, "absurd z: {msg}");
    }
}

const S_NAMES: [&str; 6] = ["S_xx", "S_yx", "S_yy", "S_zx", "S_zy", "S_zz"];
const B_NAMES: [&str; 3] = ["B_x", "B_y", "B_z"];
const LOWER: [(usize, usize); 6] = [(0, 0), (1, 0), (1, 1), (2, 0), (2, 1), (2, 2)];

fn accel_coverage(seeds: std::ops::Range<u64>, extra: &[String]) -> Coverage {
    let mut cov = Coverage::default();
    for seed in seeds {
        let mut sets = vec![format!("seed={seed}")];
        sets.extend(extra.iter().cloned());
        let (rec, unit) = run("cube", &sets);
        let acc = rows(&rec, recording::columns::ACCEL);
        let cal =
            calib::accel::calibrate(&acc, 640.0, None, &calib::accel::AccelOptions::default())
                .unwrap();
        assert_eq!(cal.intervals.len(), 12, "seed {seed}: the 12 poses");
        assert!(cal.fit.fixed.is_empty(), "seed {seed}: {:?}", cal.fit.fixed);
        // The cube runs at the drift polynomial's reference temperature: the offset is B.
        let (s, b) = accel_truth(&unit.accel.s_matrix(), &unit.accel.offset(25.0));
        let f = &cal.fit;
        for (k, &(i, j)) in LOWER.iter().enumerate() {
            cov.push(S_NAMES[k], f.triad.s[(i, j)], s[(i, j)], f.s_std[(i, j)]);
        }
        for i in 0..3 {
            cov.push(B_NAMES[i], f.triad.b[i], b[i], f.b_std[i]);
        }
        cov.seeds += 1;
    }
    cov
}

/// The model in which a standard error is exactly defined: white noise and quantisation (the
/// bias-instability processes switched off), everything else as shipped. All nine parameters.
#[test]
fn accel_standard_errors_are_calibrated_under_white_noise() {
    let extra: Vec<String> = (0..3)
        .map(|i| format!("device.accel.noise.{i}.bias_instability=0"))
        .collect();
    let cov = accel_coverage(1000..1100, &extra);
    let mut all = S_NAMES.to_vec();
    all.extend(B_NAMES);
    cov.assert_calibrated("accel, white noise", &all);
}

/// The shipped model, with the MMA8451Q's bias instability (Table IV): scale and misalignment are
/// calibrated. The offset is compared only for sanity: its truth here is the static bias, while
/// the unit's offset during the 156 s run also holds the slow bias-instability state (Gauss–Markov
/// poles up to 2000 s, ≈ 0.2 mg each), which no data of the run can separate from B.
#[test]
fn accel_scale_and_misalignment_errors_are_calibrated_with_bias_drift() {
    let cov = accel_coverage(2000..2100, &[]);
    cov.assert_calibrated("accel, shipped noise, S", &S_NAMES);
    let (p1, p2, z2, max) = cov.stats(&B_NAMES);
    eprintln!(
        "accel, shipped noise, B vs static bias: {p1:.3} {p2:.3} mean z² {z2:.3} max {max:.2}"
    );
    assert!(max < 8.0, "absurd offset z {max}");
}

const M_NAMES: [&str; 9] = [
    "S_xx", "S_xy", "S_xz", "S_yy", "S_yz", "S_zz", "B_x", "B_y", "B_z",
];
const UPPER: [(usize, usize); 6] = [(0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)];

/// The magnetometer's default fit (L1 start, Huber, then least squares on the inliers) with the
/// field strength given: soft iron (symmetric, six entries) and hard iron, µT.
#[test]
fn mag_standard_errors_are_calibrated() {
    let mut cov = Coverage::default();
    for seed in 3000..3060u64 {
        let (rec, unit) = run("mag-rotation", &[format!("seed={seed}")]);
        let m = rows(&rec, recording::columns::MAG);
        let f = calib::mag::fit_robust(&m, Some(49.0)).unwrap();
        let (s, b) = mag_truth(&unit.mag.s_matrix(), &Vector3::from(unit.mag.hard_iron_ut));
        for (k, &(i, j)) in UPPER.iter().enumerate() {
            cov.push(M_NAMES[k], f.triad.s[(i, j)], s[(i, j)], f.s_std[(i, j)]);
        }
        for i in 0..3 {
            cov.push(M_NAMES[6 + i], f.triad.b[i], b[i], f.b_std[i]);
        }
        cov.seeds += 1;
    }
    cov.assert_calibrated("mag", &M_NAMES);
}

const G_NAMES: [&str; 12] = [
    "S_xx", "S_xy", "S_xz", "S_yx", "S_yy", "S_yz", "S_zx", "S_zy", "S_zz", "B_x", "B_y", "B_z",
];

/// The turntable recording with the commanded rate of each decoded row (NaN during ramps), as
/// `basestation simulate` labels it: by the sample index of the row's time.
fn turntable(seed: u64, extra: &[String]) -> (Vec<[f64; 3]>, Vec<[f64; 3]>, UnitParams) {
    let scenario = "turntable";
    let mut sets = vec![format!("seed={seed}")];
    sets.extend(extra.iter().cloned());
    let file = ScenarioFile::resolve(builtin(scenario).unwrap(), scenario, &sets).unwrap();
    let exp = Experiment::new(file, scenario).unwrap();
    let mut labels = Vec::new();
    let (_, bytes) = exp
        .run(Vec::new(), |_, s| {
            labels.push(s.label.w_ref.map_or([f64::NAN; 3], |w| [w.x, w.y, w.z]))
        })
        .unwrap();
    let (rec, pipe) = pipeline::decode_to_recording(&bytes, None);
    let first = pipe
        .device(exp.file.device.address)
        .and_then(|d| d.first_index)
        .unwrap();
    let period = 1.0 / f64::from(exp.file.device.rate_hz);
    let t = rec.require("t").unwrap();
    let refs = t
        .iter()
        .map(|t| labels[((t / period).round() as u64 + first) as usize])
        .collect();
    let [x, y, z] = rec.require3(recording::columns::GYRO).unwrap();
    let gyro = (0..x.len()).map(|i| [x[i], y[i], z[i]]).collect();
    (gyro, refs, exp.params)
}

/// The rotation-table fit with the reference vector (full 3×3 S and B; the reference fixes the
/// frame, so the truth needs no canonical form), default loss, the CLI's segment rules, on the
/// built-in `turntable` (rates interleaved), over `seeds` with `extra` settings.
fn gyro_table_coverage(seeds: std::ops::Range<u64>, extra: &[String]) -> Coverage {
    let mut cov = Coverage::default();
    for seed in seeds {
        let (g, r, unit) = turntable(seed, extra);
        let segs = calib::gyro::reference_segments(&r, 320, 64);
        assert_eq!(segs.len(), 27, "seed {seed}: 9 rates × 3 axes");
        let means: Vec<[f64; 3]> = segs
            .iter()
            .map(|s| calib::detect::interval_mean(&g, s))
            .collect();
        let refs: Vec<[f64; 3]> = segs.iter().map(|s| r[s.start]).collect();
        let f = calib::gyro::fit_table_vector(&means, &refs, calib::Loss::default()).unwrap();
        let s = unit.gyro.s_matrix();
        let b = unit.gyro.offset(25.0);
        for i in 0..3 {
            for j in 0..3 {
                cov.push(
                    G_NAMES[3 * i + j],
                    f.triad.s[(i, j)],
                    s[(i, j)],
                    f.s_std[(i, j)],
                );
            }
            cov.push(G_NAMES[9 + i], f.triad.b[i], b[i], f.b_std[i]);
        }
        cov.seeds += 1;
    }
    cov
}

/// Under white noise and quantisation every parameter, offsets included, is calibrated.
#[test]
fn gyro_table_standard_errors_are_calibrated_under_white_noise() {
    let extra: Vec<String> = (0..3)
        .map(|i| format!("device.gyro.noise.{i}.bias_instability=0"))
        .collect();
    gyro_table_coverage(4000..4050, &extra).assert_calibrated("gyro table", &G_NAMES);
}

/// With the shipped ITG-3200 bias instability the scale and misalignment entries stay calibrated
/// because the table's rates are interleaved (a monotonic −400 → +400 °/s sweep turned the drift
/// into a scale error: within 1/2 SE 0.44/0.70). The offsets are printed, not asserted: the slow
/// bias processes act as a constant over the run, so B is the offset during the calibration, not
/// the turn-on bias the unit was drawn with (as for the accelerometer above).
#[test]
fn gyro_table_scale_errors_are_calibrated_with_bias_drift() {
    let cov = gyro_table_coverage(4100..4150, &[]);
    eprintln!("{}", cov.report("gyro table with bias drift"));
    cov.assert_calibrated("gyro table S with bias drift", &G_NAMES[..9]);
}
