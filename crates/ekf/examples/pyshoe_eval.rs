//! Runs the tracker with ONE fixed configuration over the 14 PyShoe VICON trials and the two
//! x-io closed-loop walks and prints per-trial ARMSE-2D beside the peers' results.
//!
//! Data: `../shared/data/zupt/` relative to the repository, or `--data`/`--xio` (see its README: PyShoe VICON trials from
//! mtahakoroglu/gait-driven-inertial-navigation-dataset, MIT; x-io Gait-Tracking walks, MIT).
//! Not part of the test suite (the data are not in the repository).
//!
//! ```text
//! cargo run --release -p ekf --example pyshoe_eval -- [--data DIR] [--xio DIR]
//!     [--filter eskf|paper] [--detector adaptive|shoe|are|gyro] [--threshold X]
//!     [--fraction F] [--span S] [--floor A] [--ceiling B] [--zaru STD] [--sweep] [--smooth]
//! ```
//! `--smooth` runs the offline RTS smoother after the ESKF (`track::track_smoothed`).
//! `--sweep` grid-searches the adaptive detector's global parameters on the 14 trials and
//! reports leave-one-out results (parameters chosen on 13 trials, scored on the 14th).

use ekf::detect::{
    AdaptiveConfig, Detector, ShoeWeights, adaptive_threshold, shoe_statistic, window_samples,
};
use ekf::metrics;
use ekf::track::{self, Filter, TrackConfig};
use ekf::{ImuSample, eskf::EskfConfig, paper::PaperConfig};
use nalgebra::Vector3;
use std::path::{Path, PathBuf};

/// Peers' ARMSE-2D per trial (m), from ../shared/data/zupt/README.md: pyshoe SHOE oracle,
/// pyshoe SHOE fixed G = 8.5e7, pyshoe LSTM, gaitmap RTS-Kalman 60 °/s.
const PEERS: [(&str, [f64; 4]); 14] = [
    ("2017-11-22-11-22-03", [0.030, 0.080, 0.044, 0.048]),
    ("2017-11-22-11-26-05", [0.033, 0.060, 0.041, 0.081]),
    ("2017-11-22-11-28-39", [0.014, 0.295, 0.032, 0.286]),
    ("2017-11-22-11-37-47", [0.041, 0.330, 0.048, 0.227]),
    ("2017-11-22-11-44-47", [0.050, 0.050, 0.050, 0.042]),
    ("2017-11-22-11-50-42", [0.038, 0.212, 0.043, 0.183]),
    ("2017-11-27-11-11-53", [0.065, 0.065, 0.066, 0.067]),
    ("2017-11-27-11-13-41", [0.104, 0.261, 0.208, 0.270]),
    ("2017-11-27-11-18-11", [0.132, 1.073, 0.185, 1.938]),
    ("2017-11-27-11-24-07", [0.085, 0.098, 0.094, 0.086]),
    ("2017-12-15-18-00-13", [0.027, 0.044, 0.036, 0.047]),
    ("2017-12-15-18-02-28", [0.054, 0.077, 0.046, 0.082]),
    ("2018-02-09-11-19-39", [0.033, 0.354, 0.131, 0.355]),
    ("2018-02-22-10-08-52", [0.064, 0.718, 0.090, 0.775]),
];

struct Trial {
    name: String,
    imu: Vec<ImuSample>,
    reference: Vec<Vector3<f64>>,
}

/// Reads the numeric columns of a CSV file (`#` comment lines, one header row).
///
/// The evaluation data are simple, trusted files; the `recording` crate is not a dependency of
/// `ekf` (the filter crate must not know file formats), so a minimal reader lives here.
type Columns = (Vec<String>, Vec<Vec<f64>>);

fn read_columns(path: &Path) -> Result<Columns, Box<dyn std::error::Error>> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.starts_with('#') && !l.trim().is_empty());
    let (_, header) = lines
        .next()
        .ok_or_else(|| format!("{}: no header", path.display()))?;
    let names: Vec<String> = header.split(',').map(|s| s.trim().to_string()).collect();
    let mut cols = vec![Vec::new(); names.len()];
    for (ln, line) in lines {
        for (c, cell) in cols.iter_mut().zip(line.split(',')) {
            c.push(
                cell.trim()
                    .parse::<f64>()
                    .map_err(|e| format!("{}:{}: {e}", path.display(), ln + 1))?,
            );
        }
    }
    Ok((names, cols))
}

fn load(path: &Path, with_ref: bool) -> Result<Trial, Box<dyn std::error::Error>> {
    let (names, cols) = read_columns(path)?;
    let col = |n: &str| -> Result<&Vec<f64>, String> {
        names
            .iter()
            .position(|x| x == n)
            .map(|i| &cols[i])
            .ok_or_else(|| format!("{}: no column {n}", path.display()))
    };
    let t = col("t")?;
    let a = [col("ax")?, col("ay")?, col("az")?];
    let g = [col("gx")?, col("gy")?, col("gz")?];
    let imu = (0..t.len())
        .map(|i| {
            ImuSample::new(
                t[i],
                Vector3::new(a[0][i], a[1][i], a[2][i]),
                Vector3::new(g[0][i], g[1][i], g[2][i]),
            )
        })
        .collect();
    let reference = if with_ref {
        let r = [col("x")?, col("y")?, col("z")?];
        (0..t.len())
            .map(|i| Vector3::new(r[0][i], r[1][i], r[2][i]))
            .collect()
    } else {
        Vec::new()
    };
    let name = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    Ok(Trial {
        name,
        imu,
        reference,
    })
}

struct Opts {
    data: PathBuf,
    xio: PathBuf,
    cfg: TrackConfig,
    sweep: bool,
    smooth: bool,
}

fn parse() -> Result<Opts, Box<dyn std::error::Error>> {
    // Relative to the repository (the example runs from there via `cargo run`).
    let shared = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/zupt");
    let mut data = shared.join("pyshoe-vicon");
    let mut xio = shared.join("xio-gait");
    let mut filter = "eskf".to_string();
    let mut detector = "adaptive".to_string();
    let mut threshold: Option<f64> = None;
    let mut ad = AdaptiveConfig::default();
    let mut eskf = EskfConfig::default();
    let mut sweep = false;
    let mut smooth = false;
    let mut rest_bias = false;
    let mut hold = false;
    let mut paper = PaperConfig::default();
    let mut gravity: Option<f64> = None;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let mut val = || args.next().ok_or_else(|| format!("{a} needs a value"));
        match a.as_str() {
            "--data" => data = val()?.into(),
            "--xio" => xio = val()?.into(),
            "--filter" => filter = val()?,
            "--detector" => detector = val()?,
            "--threshold" => threshold = Some(val()?.parse()?),
            "--fraction" => ad.fraction = val()?.parse()?,
            "--span" => ad.span = val()?.parse()?,
            "--floor" => ad.floor = val()?.parse()?,
            "--ceiling" => ad.ceiling = val()?.parse()?,
            "--zaru" => eskf.zaru_std = Some(val()?.parse()?),
            "--sweep" => sweep = true,
            "--smooth" => smooth = true,
            "--rest-bias" => rest_bias = true,
            "--hold" => hold = true,
            "--static-tol" => paper.static_tol = val()?.parse()?,
            "--tilt-std" => paper.tilt_std = val()?.parse()?,
            "--paper-any-static" => paper.reference_in_stance_only = false,
            "--init-ba" => eskf.init_acc_bias_std = val()?.parse()?,
            "--init-bg" => eskf.init_gyro_bias_std = val()?.parse()?,
            "--acc-noise" => eskf.acc_noise = val()?.parse()?,
            "--gyro-noise" => eskf.gyro_noise = val()?.parse()?,
            "--zupt-std" => eskf.zupt_std = val()?.parse()?,
            "--cov-step" => eskf.cov_step_max_s = val()?.parse()?,
            "--zupt-interval" => eskf.zupt_min_interval_s = val()?.parse()?,
            "--gravity" => gravity = Some(val()?.parse()?),
            other => return Err(format!("unknown argument {other}").into()),
        }
    }
    let mut cfg = TrackConfig {
        gyro_bias_from_rest: rest_bias,
        ..TrackConfig::default()
    };
    if hold {
        cfg.trapezoid = false;
    }
    if let Some(g) = gravity {
        cfg.gravity = track::Gravity::Fixed(g);
    }
    cfg.filter = match filter.as_str() {
        "eskf" => Filter::Eskf(eskf),
        "paper" => Filter::Paper(paper),
        f => return Err(format!("unknown filter {f}").into()),
    };
    cfg.detector = match detector.as_str() {
        "adaptive" => Detector::Adaptive(ad),
        "shoe" => Detector::Shoe {
            window: 0.025,
            weights: ShoeWeights::default(),
            threshold: threshold.unwrap_or(8.5e7),
        },
        "are" => Detector::Are {
            window: 0.025,
            threshold: threshold.unwrap_or(0.55),
        },
        "gyro" => Detector::GyroNorm {
            threshold: threshold.unwrap_or(0.6),
        },
        d => return Err(format!("unknown detector {d}").into()),
    };
    Ok(Opts {
        data,
        xio,
        cfg,
        sweep,
        smooth,
    })
}

fn armse(trial: &Trial, tr: &track::Track) -> Result<metrics::Metrics, ekf::Error> {
    let t: Vec<f64> = tr.states.iter().map(|s| s.t).collect();
    let p: Vec<Vector3<f64>> = tr.states.iter().map(|s| s.pos).collect();
    let v: Vec<Vector3<f64>> = tr.states.iter().map(|s| s.vel).collect();
    metrics::evaluate(&t, &p, &v, &trial.reference)
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let n = s.len();
    if n % 2 == 1 {
        s[n / 2]
    } else {
        0.5 * (s[n / 2 - 1] + s[n / 2])
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let o = parse()?;
    let mut trials = Vec::new();
    for (name, _) in PEERS {
        trials.push(load(&o.data.join(format!("{name}.csv")), true)?);
    }
    if o.sweep {
        return sweep(&trials, &o.cfg);
    }
    println!(
        "configuration: {:?}\n{:?}\nsmoothed: {}",
        o.cfg.filter, o.cfg.detector, o.smooth
    );
    let run = |imu: &[ImuSample]| {
        if o.smooth {
            track::track_smoothed(imu, &o.cfg)
        } else {
            track::track(imu, &o.cfg)
        }
    };
    println!(
        "\n| trial | samples | 2-D path (m) | ours ARMSE-2D | final 2-D (m) | stance % | pyshoe oracle | pyshoe fixed 8.5e7 | pyshoe LSTM | gaitmap 60°/s |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|");
    let start = std::time::Instant::now();
    let mut ours = Vec::new();
    let mut samples = 0usize;
    let mut cols: [Vec<f64>; 4] = Default::default();
    for (trial, (_, peers)) in trials.iter().zip(PEERS) {
        let tr = run(&trial.imu)?;
        samples += trial.imu.len();
        let m = armse(trial, &tr)?;
        ours.push(m.armse_2d);
        for (c, p) in cols.iter_mut().zip(peers) {
            c.push(p);
        }
        println!(
            "| {} | {} | {:.2} | **{:.3}** | {:.3} | {:.0} | {:.3} | {:.3} | {:.3} | {:.3} |",
            trial.name,
            trial.imu.len(),
            m.path_length_2d,
            m.armse_2d,
            m.final_error_2d,
            100.0 * tr.report.stance_fraction,
            peers[0],
            peers[1],
            peers[2],
            peers[3]
        );
    }
    let el = start.elapsed().as_secs_f64();
    println!(
        "| **mean** | | | **{:.3}** | | | {:.3} | {:.3} | {:.3} | {:.3} |",
        mean(&ours),
        mean(&cols[0]),
        mean(&cols[1]),
        mean(&cols[2]),
        mean(&cols[3])
    );
    println!(
        "| median | | | {:.3} | | | {:.3} | {:.3} | {:.3} | {:.3} |",
        median(&ours),
        median(&cols[0]),
        median(&cols[1]),
        median(&cols[2]),
        median(&cols[3])
    );
    println!(
        "\n{samples} samples in {el:.2} s ({:.0} samples/s incl. detection and metrics)",
        samples as f64 / el
    );

    for name in ["short_walk", "long_walk"] {
        let path = o.xio.join(format!("{name}.csv"));
        let Ok(trial) = load(&path, false) else {
            println!("{name}: not found at {}", path.display());
            continue;
        };
        let tr = run(&trial.imu)?;
        let p: Vec<Vector3<f64>> = tr.states.iter().map(|s| s.pos).collect();
        let (h, d3) = metrics::closure(&p);
        println!(
            "{name}: closure horizontal {h:.3} m, 3-D {d3:.3} m, estimated 2-D path {:.1} m, stance {:.0} %, {} duplicate rows, {} gaps",
            metrics::path_length_2d(&p),
            100.0 * tr.report.stance_fraction,
            tr.report.duplicates,
            tr.report.gaps
        );
    }
    Ok(())
}

/// Global grid search of the adaptive detector plus leave-one-out.
fn sweep(trials: &[Trial], base: &TrackConfig) -> Result<(), Box<dyn std::error::Error>> {
    let fractions = [0.05, 0.1, 0.15, 0.2, 0.3];
    let spans = [0.75, 1.0, 1.25, 1.5, 2.0];
    let floors = [1e6, 3e6, 1e7];
    let ceilings = [1e9];
    let base_ad = AdaptiveConfig::default();
    let mut stats = Vec::new();
    for tr in trials {
        let (rate, g) = track::rate_and_gravity(&tr.imu, base)?;
        let w = window_samples(base_ad.window, rate);
        stats.push((rate, shoe_statistic(&tr.imu, w, g, &base_ad.weights)));
    }
    let mut combos = Vec::new();
    for &fraction in &fractions {
        for &span in &spans {
            for &floor in &floors {
                for &ceiling in &ceilings {
                    combos.push(AdaptiveConfig {
                        fraction,
                        span,
                        floor,
                        ceiling,
                        ..base_ad
                    });
                }
            }
        }
    }
    // err[c][t]
    let mut err = vec![vec![0.0; trials.len()]; combos.len()];
    for (ci, c) in combos.iter().enumerate() {
        for (ti, tr) in trials.iter().enumerate() {
            let (rate, st) = &stats[ti];
            let th = adaptive_threshold(st, *rate, c);
            let stance: Vec<bool> = st.iter().zip(&th).map(|(a, b)| a < b).collect();
            let out = track::track_with_stance(&tr.imu, base, stance)?;
            err[ci][ti] = armse(tr, &out)?.armse_2d;
        }
        eprintln!(
            "{:?} mean {:.4}",
            (c.fraction, c.span, c.floor, c.ceiling),
            mean(&err[ci])
        );
    }
    let best = (0..combos.len())
        .min_by(|&a, &b| mean(&err[a]).total_cmp(&mean(&err[b])))
        .unwrap_or(0);
    let c = &combos[best];
    println!(
        "best global: fraction {} span {} floor {:e} ceiling {:e}: mean {:.4}, median {:.4}",
        c.fraction,
        c.span,
        c.floor,
        c.ceiling,
        mean(&err[best]),
        median(&err[best])
    );
    let mut loo = Vec::new();
    for held in 0..trials.len() {
        let pick = (0..combos.len())
            .min_by(|&a, &b| {
                let ma: f64 = (0..trials.len())
                    .filter(|&t| t != held)
                    .map(|t| err[a][t])
                    .sum();
                let mb: f64 = (0..trials.len())
                    .filter(|&t| t != held)
                    .map(|t| err[b][t])
                    .sum();
                ma.total_cmp(&mb)
            })
            .unwrap_or(0);
        let c = &combos[pick];
        println!(
            "LOO {}: picked ({}, {}, {:e}, {:e}) -> {:.3}",
            trials[held].name, c.fraction, c.span, c.floor, c.ceiling, err[pick][held]
        );
        loo.push(err[pick][held]);
    }
    println!(
        "leave-one-out mean {:.4}, median {:.4}",
        mean(&loo),
        median(&loo)
    );
    Ok(())
}
