//! The no-argument run (`cargo run --release`): the paper's experiment end to end on the
//! built-in device model, through the same byte path a serial receiver uses.
//!
//! 1. Calibration: the model's cube and mag-rotation experiments are simulated, decoded and fed
//!    to the accelerometer, gyroscope (imu_tk method on the cube poses) and magnetometer fits
//!    of `offline::calibrate`, giving `out/calibration.toml`.
//! 2. The walk (three round trips, ~60 m) streams through a lossy radio channel with bit errors
//!    into the daemon: pipeline, MCAP recording, sample collection.
//! 3. ZUPT tracking with the calibration, and the error against the ground truth.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use std::sync::{Arc, Mutex, PoisonError};

use anyhow::{Context, Result, bail};
use daemon::{DaemonConfig, SimProgress, SimProgressFn, SourceSpec, simsource};
use nalgebra::Vector3;
use offline::calibrate::{CalibrateOptions, GyroMethod, Kind};
use offline::track::TrackOptions;
use recording::{ReadOptions, Recording};

/// Channel settings of the default walk: 1 % independent loss, Gilbert–Elliott bursts and a
/// bit-error rate that corrupts about 1 % of packets (rejected by the radio CRC).
const WALK_CHANNEL: [&str; 5] = [
    "channel.loss=0.01",
    "channel.ge_p_good_bad=0.002",
    "channel.ge_p_bad_good=0.25",
    "channel.ge_loss_bad=0.8",
    "channel.ber=2e-5",
];

fn simulate_to_csv(scenario: &str, path: &Path) -> Result<()> {
    let exp = simsource::experiment(scenario, &[])?;
    let (_, bytes) = exp
        .run(Vec::new(), |_, _| {})
        .with_context(|| format!("simulating {scenario}"))?;
    let (rec, _) = pipeline::decode_to_recording(&bytes, None);
    rec.write_csv(path)?;
    Ok(())
}

/// `basestation calibrate KIND INPUT --out OUT` with the default options.
fn calibrate(kind: Kind, input: &Path, out: &Path, gyro_method: GyroMethod) -> Result<()> {
    let opts = CalibrateOptions {
        gyro_method,
        tool: super::calibrate::tool(),
        ..Default::default()
    };
    let c = offline::calibrate::calibrate_file(kind, input, out, &opts, &mut |n| eprintln!("{n}"))?;
    super::calibrate::report(&c, out, None)
}

fn s(p: &Path) -> String {
    p.display().to_string()
}

/// `basestation` with no arguments.
pub fn run() -> Result<ExitCode> {
    let out = PathBuf::from("out");
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    println!(
        "microimu {}: the paper's experiment on the built-in device model (files in {}/)",
        env!("CARGO_PKG_VERSION"),
        out.display()
    );

    println!("\n[1/3] calibration runs on the model (cube, mag-rotation)");
    let cube = out.join("cal_cube.csv");
    let magr = out.join("cal_mag_rotation.csv");
    let cal = out.join("calibration.toml");
    let _ = std::fs::remove_file(&cal);
    simulate_to_csv("cube", &cube)?;
    simulate_to_csv("mag-rotation", &magr)?;
    calibrate(Kind::Accel, &cube, &cal, GyroMethod::Auto)?;
    calibrate(Kind::Gyro, &cube, &cal, GyroMethod::ImuTk)?;
    calibrate(Kind::Mag, &magr, &cal, GyroMethod::Auto)?;
    let cal_text =
        std::fs::read_to_string(&cal).with_context(|| format!("reading {}", cal.display()))?;

    println!("\n[2/3] the walk through the radio link into the daemon");
    let mcap = out.join("walk.mcap");
    // The daemon also calibrates and tracks live, as `run --calibration --track` does; the
    // poses go into the recording and are checked against the offline track below.
    let calibration = daemon::Calibration::from_text(cal_text, Some(s(&cal)))
        .with_context(|| format!("{}", cal.display()))?;
    let sets: Vec<String> = WALK_CHANNEL.iter().map(|s| s.to_string()).collect();
    let config = DaemonConfig {
        record: Some(mcap.clone()),
        collect_samples: true,
        calibration: Some(calibration),
        track: Some(ekf::track::TrackConfig::default()),
        pose_every: 10,
        session_label: Some("sim:walk (default run)".into()),
        on_notice: Some(super::run::notice_printer(true)),
        sim_truth: true,
        sim_progress: Some(progress_bar()),
        ..DaemonConfig::new(vec![SourceSpec::Sim {
            scenario: "walk".into(),
            sets,
        }])
    };
    let mut summary = daemon::run(config, super::run::stop_flag())?;
    let simres = summary.sims.pop().unwrap_or_default();
    if let Some(e) = &simres.error {
        bail!("the device model failed: {e}");
    }
    let Some(stats) = simres.stats else {
        bail!("the device model did not finish");
    };

    // The one device's samples, with the true position at each sample beside them.
    if summary.collected.is_empty() {
        bail!("no samples arrived");
    }
    let collected = summary.collected.remove(0);
    let live_poses = summary.link.poses;
    let dstats = summary
        .stream(collected.stream)
        .context("stream vanished")?
        .devices
        .iter()
        .find(|d| d.address == collected.address)
        .cloned()
        .unwrap_or_default();
    let mut rec = collected.recording;
    add_truth(
        &mut rec,
        &simres.truth,
        dstats.first_index.unwrap_or(0),
        dstats.sample_period_s,
    )?;
    let walk_csv = out.join("walk.csv");
    rec.write_csv(&walk_csv)?;

    println!("\n[3/3] ZUPT tracking (error-state EKF, calibrated)");
    let traj = out.join("trajectory.csv");
    let plot = out.join("trajectory.png");
    let notify = &mut |n: offline::Notice| eprintln!("{n}");
    let walk = offline::input::read(&walk_csv, &Default::default(), notify)?;
    let calibration = offline::calfile::read(&cal)?;
    let tracked = offline::track::track(
        &walk,
        &walk_csv,
        Some(&calibration),
        &TrackOptions::default(),
        notify,
    )?;
    offline::track::write_trajectory(&traj, &tracked)?;
    super::track::present(&tracked, &walk, &walk_csv, &traj, None, Some(&plot))?;
    let metrics = trajectory_error(&traj, &walk_csv)?;
    let live_trajectory = summary
        .live
        .first()
        .map(|l| l.tracking.as_ref().map_or(&[][..], |t| &t.trajectory[..]));
    let live_vs_offline = live_difference(live_trajectory, &traj)?;

    println!("\n== summary ==");
    let ch = stats.channel;
    let rx = stats.receiver;
    println!(
        "radio: {} packets sent, {} lost on the air, {} corrupted (bit errors); receiver rejected {} for a bad CRC, {} for bad format, forwarded {}",
        ch.sent, ch.lost, ch.corrupted, rx.crc_failures, rx.format_failures, rx.forwarded
    );
    let expected_lost = ch.lost + rx.crc_failures + rx.format_failures;
    let decoder_dropped: u64 = summary
        .streams
        .iter()
        .map(|s| s.decoder.frames_dropped())
        .sum();
    println!(
        "daemon: {} packets missing by sequence number (expected {} = lost + rejected: {}), {} USB frames dropped by the decoder",
        dstats.packets_lost,
        expected_lost,
        if dstats.packets_lost == expected_lost {
            "match"
        } else {
            "MISMATCH"
        },
        decoder_dropped
    );
    let dur = dstats
        .last_index
        .unwrap_or(0)
        .saturating_sub(dstats.first_index.unwrap_or(0))
        + 1;
    println!(
        "samples: {} of {} sent ({} missing in {} gaps, kept as gaps), {:.1} s at {:.0} Hz, clock drift {}",
        dstats.samples,
        stats.samples,
        dstats.samples_missing,
        dstats.gaps,
        dur as f64 * dstats.sample_period_s,
        1.0 / dstats.sample_period_s,
        dstats
            .drift_ppm
            .map_or("n/a".into(), |p| format!("{p:+.1} ppm vs receiver"))
    );
    if let Some(m) = metrics {
        println!(
            "trajectory: position error std at 4 Hz {:.3} m (paper Fig. 35: 0.45 m), final error {:.3} m over {:.1} m walked, ARMSE-2D {:.3} m",
            m.error_std_4hz, m.final_error_2d, m.path_length_2d, m.armse_2d
        );
    }
    if let Some((n, d)) = live_vs_offline {
        println!(
            "live tracking in the daemon: {live_poses} poses ({n} recorded on /imu/<addr>/pose); largest difference from the offline trajectory at the same samples {d:.1e} m{}",
            summary.latency.p99_s.map_or(String::new(), |p| format!(
                ", processing latency p99 {:.3} ms",
                p * 1e3
            ))
        );
    }
    println!("files:");
    for (what, p) in [
        ("recording (MCAP)", &mcap),
        ("decoded walk (CSV)", &walk_csv),
        ("calibration", &cal),
        ("trajectory (CSV)", &traj),
        ("trajectory plot", &plot),
    ] {
        println!("  {what}: {}", p.display());
    }
    Ok(ExitCode::SUCCESS)
}

/// The simulated walk's progress bar (drawn only on a terminal).
fn progress_bar() -> SimProgressFn {
    let bar: Mutex<Option<indicatif::ProgressBar>> = Mutex::new(None);
    Arc::new(move |p: &SimProgress<'_>| {
        let mut bar = bar.lock().unwrap_or_else(PoisonError::into_inner);
        if p.finished {
            if let Some(b) = bar.take() {
                b.finish_and_clear();
            }
            return;
        }
        let b = bar.get_or_insert_with(|| {
            let b = indicatif::ProgressBar::new((p.duration_s * 10.0) as u64);
            b.set_style(
                indicatif::ProgressStyle::with_template(
                    "{prefix} [{bar:40}] {msg} ({elapsed}, eta {eta})",
                )
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
            );
            b.set_prefix(p.label.to_string());
            b
        });
        b.set_position((p.simulated_s * 10.0) as u64);
        b.set_message(format!("{:.0} s simulated", p.simulated_s));
    })
}

/// Adds the true position (`x y z`) of each row's sample to `rec`.
fn add_truth(
    rec: &mut Recording,
    truth: &[simsource::TruthPoint],
    first_index: u64,
    period: f64,
) -> Result<()> {
    let t = rec.require("t")?.to_vec();
    let mut cols = [
        Vec::with_capacity(t.len()),
        Vec::with_capacity(t.len()),
        Vec::with_capacity(t.len()),
    ];
    for ti in &t {
        let k = (ti / period).round() as u64 + first_index;
        let p = truth
            .get(k as usize)
            .filter(|p| p.k == k)
            .or_else(|| truth.iter().find(|p| p.k == k))
            .map_or(Vector3::repeat(f64::NAN), |p| p.pos);
        for (c, v) in cols.iter_mut().zip(p.iter()) {
            c.push(*v);
        }
    }
    let [x, y, z] = cols;
    rec.push_column("x", x)?;
    rec.push_column("y", y)?;
    rec.push_column("z", z)?;
    Ok(())
}

/// Error of the trajectory file against the reference columns of the walk file.
/// Poses kept by the live tracker and their largest position difference from the offline
/// trajectory at the same sample times (m).
fn live_difference(live: Option<&[ekf::NavState]>, traj: &Path) -> Result<Option<(usize, f64)>> {
    let Some(trajectory) = live else {
        return Ok(None);
    };
    let tr = Recording::read_csv(traj, &ReadOptions::default())?;
    let (t, x, y, z) = (
        tr.require("t")?,
        tr.require("x")?,
        tr.require("y")?,
        tr.require("z")?,
    );
    let mut worst: f64 = 0.0;
    let mut j = 0;
    for p in trajectory {
        while j + 1 < t.len() && t[j] < p.t - 1e-9 {
            j += 1;
        }
        if (t[j] - p.t).abs() > 1e-9 {
            bail!("live pose at t = {} s has no offline sample", p.t);
        }
        worst = worst.max((p.pos - Vector3::new(x[j], y[j], z[j])).norm());
    }
    Ok(Some((trajectory.len(), worst)))
}

fn trajectory_error(traj: &Path, walk: &Path) -> Result<Option<ekf::metrics::Metrics>> {
    let tr = Recording::read_csv(traj, &ReadOptions::default())?;
    let wk = Recording::read_csv(walk, &ReadOptions::default())?;
    let v3 = |r: &Recording, n: [&str; 3]| -> Result<Vec<Vector3<f64>>> {
        let [a, b, c] = r.require3(n)?;
        Ok((0..a.len())
            .map(|i| Vector3::new(a[i], b[i], c[i]))
            .collect())
    };
    let est = v3(&tr, ["x", "y", "z"])?;
    let vel = v3(&tr, ["vx", "vy", "vz"])?;
    let reference = v3(&wk, ["x", "y", "z"])?;
    let t = tr.require("t")?;
    if reference.iter().any(|p| !p.iter().all(|v| v.is_finite())) || est.len() != reference.len() {
        return Ok(None);
    }
    Ok(Some(ekf::metrics::evaluate(t, &est, &vel, &reference)?))
}
