//! `basestation run`: the daemon. Maps the arguments to a [`daemon::DaemonConfig`], runs the
//! daemon library and prints its summary.

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::{Context, Result, anyhow};
use daemon::{
    Calibration, DaemonConfig, LatencySummary, NoticeFn, NoticeKind, SourceSpec, Summary,
};
use recording::Recording;
use recording::mcap::RecorderOptions;

/// Arguments of `basestation run`.
#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// Byte source, repeatable: serial:/dev/ttyACM0[,BAUD], tcp:HOST:PORT,
    /// tcp-listen:[ADDR:]PORT, udp:[ADDR:]PORT, file:REC.bin|REC.mcap, sim:SCENARIO[,key=value…].
    #[arg(long = "source", required = true)]
    pub sources: Vec<SourceSpec>,
    /// Record everything (raw USB bytes and decoded samples) to this MCAP file.
    #[arg(long)]
    pub record: Option<PathBuf>,
    /// zstd level of the recording's chunks, −7 … 19. Negative levels are zstd's fast modes:
    /// the default −3 took about a tenth off the CPU of a 1000-device replay with tracking and
    /// recording, against level 1, for a 3 % larger file. Higher levels give smaller files for
    /// more CPU. Any zstd reader reads them all.
    #[arg(long, default_value_t = RecorderOptions::default().compression_level,
          value_parser = clap::value_parser!(i32).range(-7..=19), allow_hyphen_values = true)]
    pub zstd_level: i32,
    /// Uncompressed size at which a recording chunk is closed, KiB (64 … 65536). Each chunk
    /// carries a message index record per channel in it and an entry per channel in the
    /// summary's chunk index, so with many devices larger chunks make the file and the memory the
    /// summary needs until the end smaller; chunks are still closed and flushed at least once per
    /// second.
    #[arg(long, default_value_t = RecorderOptions::default().chunk_size / 1024,
          value_parser = clap::value_parser!(u64).range(64..=65536))]
    pub chunk_kib: u64,
    /// Write each device's decoded samples as CSV into this directory at the end.
    #[arg(long)]
    pub csv_dir: Option<PathBuf>,
    /// Stop after this many seconds of host time (live sources run until Ctrl-C otherwise).
    #[arg(long, value_parser = positive_seconds)]
    pub duration: Option<f64>,
    /// Wait for sources that cannot be opened yet (a receiver not plugged in, a server not up)
    /// and retry them with backoff; without it, such a source fails the start (exit 1).
    #[arg(long)]
    pub wait: bool,
    /// Print no notices while running (the summary is still printed).
    #[arg(long)]
    pub quiet: bool,
    /// Pace simulated sources to real time (default: as fast as possible).
    #[arg(long)]
    pub realtime: bool,
    /// Calibration file (`basestation calibrate`) applied live to every device's samples before
    /// tracking; recorded as the `calibration` metadata (the recorded IMU messages stay at the
    /// nominal scale so that a recording can be re-calibrated).
    #[arg(long)]
    pub calibration: Option<PathBuf>,
    /// Run the ZUPT tracker live on every device; poses go to `/imu/<addr>/pose`.
    #[arg(long)]
    pub track: bool,
    /// Live tracker: filter.
    #[arg(long, value_enum, default_value_t = crate::cli::track::FilterArg::Eskf, requires = "track")]
    pub track_filter: crate::cli::track::FilterArg,
    /// Live tracker: stance detector. `shoe` (fixed threshold) delays poses by 0.1 s, the
    /// adaptive default by 0.64 s (its look-ahead window).
    #[arg(long, value_enum, requires = "track")]
    pub track_detector: Option<crate::cli::track::DetectorArg>,
    /// Record every k-th pose (1 = one per sample; default 10 = 64 Hz at 640 samples/s).
    #[arg(long, default_value_t = 10, value_parser = clap::value_parser!(u32).range(1..))]
    pub pose_every: u32,
    /// Benchmark only (`TAP=1 benches/daemon_load.sh`, docs/daemon.md): attach ACTIVE live-tap
    /// subscribers that read every update and STALLED ones that never read.
    #[arg(long, hide = true, value_name = "ACTIVE,STALLED")]
    pub bench_tap: Option<BenchTap>,
}

/// Tap subscribers a benchmark attaches: `--bench-tap ACTIVE,STALLED`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BenchTap {
    /// Subscribers that read every update as it comes.
    pub active: usize,
    /// Subscribers that never read (their queues stay full).
    pub stalled: usize,
}

impl std::str::FromStr for BenchTap {
    type Err = anyhow::Error;

    fn from_str(s: &str) -> Result<Self> {
        let (a, b) = s
            .split_once(',')
            .ok_or_else(|| anyhow!("{s:?}: expected ACTIVE,STALLED (two counts)"))?;
        Ok(Self {
            active: a
                .trim()
                .parse()
                .with_context(|| format!("{a:?} in {s:?}"))?,
            stalled: b
                .trim()
                .parse()
                .with_context(|| format!("{b:?} in {s:?}"))?,
        })
    }
}

/// Installs Ctrl-C / SIGTERM handling once; the flag asks every reader to stop.
pub fn stop_flag() -> Arc<AtomicBool> {
    static FLAG: std::sync::OnceLock<Arc<AtomicBool>> = std::sync::OnceLock::new();
    FLAG.get_or_init(|| {
        let flag = Arc::new(AtomicBool::new(false));
        let f = flag.clone();
        // Without a handler Ctrl-C would kill the process before the recording is finished;
        // if installing fails the run still works, it just cannot finish cleanly on a signal.
        if let Err(e) = ctrlc::set_handler(move || f.store(true, Ordering::SeqCst)) {
            eprintln!("basestation: warning: cannot handle Ctrl-C ({e}); recordings may be left unfinished");
        }
        flag
    })
    .clone()
}

/// Prints notices on stderr as they come: all of them, or with `quiet` only a recording that
/// stopped early.
pub fn notice_printer(quiet: bool) -> NoticeFn {
    Arc::new(move |n| {
        if !quiet || n.kind == NoticeKind::RecordingStopped {
            eprintln!("basestation: {}", n.text);
        }
    })
}

/// The daemon's configuration for `args`.
pub fn config(args: &Args) -> Result<DaemonConfig> {
    let calibration = args
        .calibration
        .as_deref()
        .map(Calibration::load)
        .transpose()?;
    let track = args
        .track
        .then(|| crate::cli::track::config_for(args.track_filter, args.track_detector))
        .transpose()?;
    Ok(DaemonConfig {
        record: args.record.clone(),
        recorder: RecorderOptions {
            compression_level: args.zstd_level,
            chunk_size: args.chunk_kib * 1024,
            ..RecorderOptions::default()
        },
        collect_samples: args.csv_dir.is_some(),
        duration_s: args.duration,
        realtime: args.realtime,
        calibration,
        track,
        pose_every: args.pose_every,
        on_notice: Some(notice_printer(args.quiet)),
        wait_for_sources: args.wait,
        ..DaemonConfig::new(args.sources.clone())
    })
}

/// A duration option: a finite number of seconds above zero.
fn positive_seconds(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
        Ok(v) => Err(format!(
            "{v} is not a duration: give a number of seconds above 0"
        )),
        Err(e) => Err(format!("{s:?} is not a number of seconds: {e}")),
    }
}

/// One latency line of the summary (nothing when no pose was timed).
fn print_latency(what: &str, l: &LatencySummary) {
    if let (Some(p50), Some(p99), Some(max)) = (l.p50_s, l.p99_s, l.max_s) {
        println!(
            "  {what}: p50 {:.3} ms, p99 {:.3} ms, max {:.3} ms over {} poses",
            p50 * 1e3,
            p99 * 1e3,
            max * 1e3,
            l.count
        );
    }
}

/// Prints the link part of the summary; `notices_printed`: they were shown as they came.
pub fn print_link_summary(s: &Summary, notices_printed: bool) {
    println!("streams:");
    for st in &s.streams {
        let d = &st.decoder;
        println!(
            "  {}: {} bytes, {} frames ok, {} frames dropped by the decoder",
            st.label,
            d.bytes_received,
            d.frames_ok,
            d.frames_dropped()
        );
        if let Some(r) = st.receiver_status {
            println!(
                "    receiver: {} packets forwarded, {} rejected for a bad radio CRC, {} bad format, {} FIFO overflows",
                r.packets_forwarded,
                r.radio_crc_failures,
                r.radio_format_failures,
                r.rx_fifo_overflows
            );
        }
        for dev in &st.devices {
            let dur = dev
                .first_index
                .zip(dev.last_index)
                .map_or(0.0, |(a, b)| (b - a + 1) as f64 * dev.sample_period_s);
            println!(
                "    device {}: {} samples ({:.1} s), {} missing in {} gaps, {} packets lost, {} duplicates, clock drift {}",
                dev.address,
                dev.samples,
                dur,
                dev.samples_missing,
                dev.gaps,
                dev.packets_lost,
                dev.duplicates,
                dev.drift_ppm
                    .map_or("n/a".into(), |p| format!("{p:+.1} ppm")),
            );
        }
    }
    if !s.notices.is_empty() {
        if notices_printed {
            println!(
                "  {} notices during the run (shown above as they came)",
                s.notices.len()
            );
        } else {
            println!("  {} notices during the run:", s.notices.len());
            for n in &s.notices {
                println!("    {n}");
            }
        }
    }
    if s.dropped_bytes > 0 {
        println!(
            "  WARNING: {} bytes dropped inside the daemon (processing fell behind)",
            s.dropped_bytes
        );
    }
}

/// Prints what the live calibration and trackers did.
pub fn print_live_summary(s: &Summary) {
    if s.live.is_empty() {
        return;
    }
    println!("live processing:");
    for live in &s.live {
        let mut line = String::new();
        if let Some(c) = &live.calibration {
            line += "calibrated";
            if c.samples_without_temperature > 0 {
                line += &format!(
                    " ({} samples before the first temperature, no drift removed)",
                    c.samples_without_temperature
                );
            }
            if c.clamped_temperatures > 0 {
                line += &format!(
                    " ({} temperatures outside the calibrated range, drift clamped)",
                    c.clamped_temperatures
                );
            }
        }
        if let Some(t) = &live.tracking {
            let end = t.last_pose.map(|p| p.pos);
            if !line.is_empty() {
                line += "; ";
            }
            line += &format!(
                "tracked {} poses (pose delay {:.2} s from the detector's look-ahead), path {:.1} m{}",
                t.poses,
                t.pose_delay_s,
                t.path_xy_m,
                end.map_or(String::new(), |p| format!(
                    ", end at ({:.2}, {:.2}, {:.2}) m",
                    p.x, p.y, p.z
                )),
            );
            if t.rejected > 0 {
                line += &format!(
                    "; {} samples refused by the tracker (last: {})",
                    t.rejected,
                    t.last_rejection.as_deref().unwrap_or("?")
                );
            }
        }
        println!("  stream {} device {}: {line}", live.receiver, live.address);
    }
    print_latency("processing latency, frame arrival → pose", &s.latency);
    print_latency(
        &format!("after the first {:.0} s", s.steady_after_s),
        &s.latency_steady,
    );
    for n in &s.live_notes {
        println!("  note: {n}");
    }
}

/// Prints the recording part of the summary.
fn print_recording_summary(s: &Summary) {
    let Some(r) = &s.recording else {
        return;
    };
    match &r.failure {
        Some(e) => println!("recording: {} STOPPED EARLY: {e}", r.path.display()),
        None => println!("recording: {} ({} messages)", r.path.display(), r.messages),
    }
    if r.unindexed_chunks > 0 {
        println!(
            "  note: the last {} chunks have no message indexes (the summary's chunk index reached its memory limit); readers scan them instead",
            r.unindexed_chunks
        );
    }
    if r.peak_backlog > 0 {
        println!(
            "  recording backlog: peak {} messages ({:.0} % of the queue's room)",
            r.peak_backlog,
            r.peak_backlog as f64 * 100.0 / r.queue_room as f64
        );
    }
    if r.dropped > 0 {
        println!(
            "  WARNING: {} messages not recorded: the recording thread fell behind (the live pipeline kept them)",
            r.dropped
        );
    }
}

/// Writes each device's samples and live trajectory into `dir`.
fn write_csv_dir(dir: &std::path::Path, s: &Summary) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    for c in &s.collected {
        let path = dir.join(format!("stream{}-device{}.csv", c.receiver, c.address));
        c.recording.write_csv(&path)?;
        println!("wrote {}", path.display());
    }
    for live in &s.live {
        let Some(t) = live.tracking.as_ref().filter(|t| !t.trajectory.is_empty()) else {
            continue;
        };
        let path = dir.join(format!(
            "stream{}-device{}-trajectory.csv",
            live.receiver, live.address
        ));
        let mut meta = Recording::new();
        meta.set_meta(
            "frame",
            "navigation, right-handed, z up, origin at the start",
        );
        meta.set_meta("live", "true (causal tracker of `basestation run --track`)");
        meta.set_meta("pose_every", s.pose_every.to_string());
        meta.set_meta(
            "rate_hz",
            format!("{:.3}", t.rate_hz / f64::from(s.pose_every)),
        );
        crate::cli::track::write_states(meta, &t.trajectory, &path)?;
        println!("wrote {}", path.display());
    }
    Ok(())
}

/// Subscribers of `--bench-tap`: the active ones read on their own threads until the run ends.
fn bench_subscribers(
    config: &DaemonConfig,
    b: BenchTap,
) -> (
    Vec<std::thread::JoinHandle<(u64, u64)>>,
    Vec<daemon::Subscription>,
) {
    let active = (0..b.active)
        .map(|_| {
            let sub = config.tap.subscribe();
            std::thread::spawn(move || {
                let samples = sub.iter().map(|u| u.samples.len() as u64).sum();
                (samples, sub.lost())
            })
        })
        .collect();
    let stalled = (0..b.stalled).map(|_| config.tap.subscribe()).collect();
    (active, stalled)
}

/// `basestation run`.
pub fn run(args: Args) -> Result<ExitCode> {
    let config = config(&args)?;
    let bench = args.bench_tap.map(|b| bench_subscribers(&config, b));
    let summary = daemon::run(config, stop_flag())?;
    print_link_summary(&summary, !args.quiet);
    print_live_summary(&summary);
    let slow = summary.slow_inputs;
    if summary.latency.count > 0 {
        // With the latency: a high p99 without slow inputs was time spent waiting for the core
        // or in the input queue, not in decoding, calibration or tracking.
        println!(
            "  inputs taking over {:.0} ms to process after the first {:.0} s: {}{}",
            daemon::SLOW_INPUT_S * 1e3,
            summary.steady_after_s,
            slow.count,
            if slow.count > 0 {
                format!(
                    " (longest {:.1} ms, at {:.1} s)",
                    slow.longest_s * 1e3,
                    slow.longest_at_s
                )
            } else {
                String::new()
            }
        );
    }
    if let Some(dir) = &args.csv_dir {
        write_csv_dir(dir, &summary)?;
    }
    print_recording_summary(&summary);
    if let Some((active, stalled)) = bench {
        let t = summary.tap;
        println!(
            "bench-tap: {} updates, {} samples and {} poses published, {} samples cut",
            t.updates, t.samples, t.poses, t.samples_cut
        );
        for (i, h) in active.into_iter().enumerate() {
            let (samples, lost) = h.join().unwrap_or_default();
            println!("  active subscriber {i}: {samples} samples received, {lost} updates lost");
        }
        for (i, s) in stalled.iter().enumerate() {
            println!(
                "  stalled subscriber {i}: {} updates queued, {} lost",
                s.queued(),
                s.lost()
            );
        }
    }
    // The summary said so; the exit status must too, or a script keeps a broken recording.
    if let Some(e) = summary.recording.as_ref().and_then(|r| r.failure.as_ref()) {
        eprintln!("error: the recording stopped early: {e}");
        return Ok(ExitCode::FAILURE);
    }
    Ok(ExitCode::SUCCESS)
}

#[cfg(test)]
mod tests {
    use calib::file::{CalibrationFile, TriadSection};
    use nalgebra::{Matrix3, Vector3};

    /// The live correction is `apply`'s arithmetic, bit for bit (the daemon library cannot
    /// see `apply`, so the face that has both checks it).
    #[test]
    fn live_correction_is_apply_bit_for_bit() {
        let t = calib::triad::Triad {
            s: Matrix3::new(1.02, 0.01, -0.003, 0.0, 0.98, 0.004, 0.0, 0.0, 1.01),
            b: Vector3::new(0.1, -0.2, 0.05),
        };
        let section = TriadSection::from_triad(&t);
        let cal = CalibrationFile {
            accel: Some(section.clone()),
            gyro: Some(section.clone()),
            ..Default::default()
        };
        let mut c = daemon::Corrector::new(&cal).unwrap();
        let raw: [f64; 3] = t.measure(&Vector3::new(0.3, -9.7, 1.2)).into();
        let (a, g) = c.imu(raw, raw);
        let mut offline = vec![raw];
        crate::cli::apply::correct(&section, &mut offline).unwrap();
        assert_eq!(a, offline[0]);
        assert_eq!(g, offline[0]);
    }
}
