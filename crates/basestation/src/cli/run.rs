//! `basestation run`: the daemon. Reads sources, decodes, records, collects, summarises.

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::{Context, Result, bail};
use recording::Recording;
use recording::mcap::{RecorderOptions, SessionInfo};

use daemon::engine::{Engine, StreamState};
use daemon::feed::Feed;
use daemon::live::LiveOptions;
use daemon::source::SourceSpec;
use daemon::station::Station;
use daemon::{net, replay, serial};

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
    #[arg(long)]
    pub duration: Option<f64>,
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
}

/// What a finished run produced.
pub struct RunOutcome {
    /// Streams with their pipelines (counters).
    pub streams: std::collections::BTreeMap<u32, StreamState>,
    /// The station sink (recording path, collected samples, link counters).
    pub station: Station,
    /// Bytes live sources had to drop because processing fell behind.
    pub dropped_bytes: u64,
    /// Notices of the run.
    pub notices: Vec<String>,
    /// Whether they were printed as they came (not with `--quiet`).
    pub notices_printed: bool,
    /// Inputs the processing thread was slow to handle (steady state).
    pub slow_inputs: daemon::engine::SlowInputs,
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

/// Starts the reader threads of `sources`.
pub fn spawn_sources(
    feed: &Feed,
    sources: &[SourceSpec],
    realtime: bool,
) -> Result<Vec<std::thread::JoinHandle<()>>> {
    let mut handles = Vec::new();
    for spec in sources {
        let f = feed.clone();
        let h = match spec.clone() {
            SourceSpec::Serial { path, baud } => {
                std::thread::spawn(move || serial::run(f, path, baud))
            }
            SourceSpec::TcpConnect(addr) => std::thread::spawn(move || net::connect(f, addr)),
            SourceSpec::TcpListen(addr) => std::thread::spawn(move || net::listen(f, addr)),
            SourceSpec::Udp(addr) => std::thread::spawn(move || net::udp(f, addr)),
            SourceSpec::File(path) => {
                if !path.exists() {
                    bail!("source file:{}: no such file", path.display());
                }
                std::thread::spawn(move || replay::run(f, &path))
            }
            SourceSpec::Sim { scenario, sets } => {
                let opts = daemon::simsource::SimOptions {
                    realtime,
                    ..Default::default()
                };
                daemon::simsource::spawn_with(f, &scenario, &sets, opts)?.thread
            }
        };
        handles.push(h);
    }
    Ok(handles)
}

/// Runs the daemon with `station` as its sink until the sources end, the duration passes or
/// the user stops it.
pub fn run_sources(args: &Args, mut station: Station) -> Result<RunOutcome> {
    let (duration, quiet) = (args.duration, args.quiet);
    let (feed, rx) = Feed::new(4096, stop_flag());
    // Replayed files carry their original receive times: a latency against today's clock
    // would be meaningless.
    if !args
        .sources
        .iter()
        .any(|s| matches!(s, SourceSpec::File(_)))
    {
        station = station.with_latency_clock(Arc::new(feed.clock()));
    }
    // A device on the air cannot be paused: if the recording falls behind, what it cannot take
    // is dropped and counted rather than stalling decoding and tracking. Replays and fast
    // simulations wait instead, so their recordings are complete.
    let live = args.sources.iter().any(|s| match s {
        SourceSpec::File(_) => false,
        SourceSpec::Sim { .. } => args.realtime,
        _ => true,
    });
    if live {
        station = station.dropping_when_behind();
    }
    let handles = spawn_sources(&feed, &args.sources, args.realtime)?;
    run_with(feed, rx, handles, station, duration, quiet)
}

/// The live-processing options of `args`, with the calibration text (for the recording's
/// metadata).
pub fn live_options(args: &Args) -> Result<(LiveOptions, Option<String>)> {
    let (calibration, text) = match &args.calibration {
        Some(p) => {
            let text = std::fs::read_to_string(p)
                .with_context(|| format!("reading calibration {}", p.display()))?;
            let cal = calib::file::CalibrationFile::parse(&text)
                .with_context(|| format!("calibration {}", p.display()))?;
            (Some(cal), Some(text))
        }
        None => (None, None),
    };
    let track = args
        .track
        .then(|| crate::cli::track::config_for(args.track_filter, args.track_detector))
        .transpose()?;
    Ok((
        LiveOptions {
            calibration,
            track,
            pose_every: args.pose_every,
            keep_trajectory: args.csv_dir.is_some(),
        },
        text,
    ))
}

/// Runs the processing loop over readers already started on `feed`.
pub fn run_with(
    feed: Feed,
    rx: crossbeam_channel::Receiver<daemon::feed::Input>,
    handles: Vec<std::thread::JoinHandle<()>>,
    station: Station,
    duration: Option<f64>,
    quiet: bool,
) -> Result<RunOutcome> {
    let stop = stop_flag();
    let clock = feed.clock();
    let dropped = feed.dropped_bytes.clone();
    drop(feed);
    let mut engine = Engine::new(station);
    engine.print_notices = !quiet;
    let stop2 = stop.clone();
    let clock2 = clock.clone();
    engine.run(&rx, clock, move || {
        if duration.is_some_and(|d| clock2() >= d) {
            stop2.store(true, Ordering::SeqCst);
        }
        !stop2.load(Ordering::SeqCst)
    });
    stop.store(true, Ordering::SeqCst);
    // Readers see the stop flag within their read timeouts. A replaying reader may be blocked
    // on a full queue, so keep draining (and processing: it was received) until all have ended.
    while handles.iter().any(|h| !h.is_finished()) {
        if let Ok(input) = rx.recv_timeout(std::time::Duration::from_millis(20)) {
            engine.handle(input);
        }
    }
    for h in handles {
        let _ = h.join();
    }
    while let Ok(input) = rx.try_recv() {
        engine.handle(input);
    }
    let slow_inputs = engine.slow;
    let (streams, station, notices) = engine.finish();
    Ok(RunOutcome {
        slow_inputs,
        streams,
        station,
        dropped_bytes: dropped.load(Ordering::Relaxed),
        notices,
        notices_printed: !quiet,
    })
}

/// One latency line of the summary (nothing when no pose was timed).
fn print_latency(what: &str, l: &daemon::live::Latency) {
    if let (Some(p50), Some(p99), Some(max)) = (l.quantile_s(0.5), l.quantile_s(0.99), l.max_s()) {
        println!(
            "  {what}: p50 {:.3} ms, p99 {:.3} ms, max {:.3} ms over {} poses",
            p50 * 1e3,
            p99 * 1e3,
            max * 1e3,
            l.count()
        );
    }
}

/// Prints the link part of the summary.
pub fn print_link_summary(out: &RunOutcome) {
    println!("streams:");
    for st in out.streams.values() {
        let p = &st.pipeline;
        let d = &p.stats().decoder;
        println!(
            "  {}: {} bytes, {} frames ok, {} frames dropped by the decoder",
            st.label,
            d.bytes_received,
            d.frames_ok,
            d.frames_dropped()
        );
        if let Some(r) = p.stats().receiver {
            println!(
                "    receiver: {} packets forwarded, {} rejected for a bad radio CRC, {} bad format, {} FIFO overflows",
                r.packets_forwarded,
                r.radio_crc_failures,
                r.radio_format_failures,
                r.rx_fifo_overflows
            );
        }
        for dev in p.devices() {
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
    if !out.notices.is_empty() {
        if out.notices_printed {
            println!(
                "  {} notices during the run (shown above as they came)",
                out.notices.len()
            );
        } else {
            println!("  {} notices during the run:", out.notices.len());
            for n in &out.notices {
                println!("    {n}");
            }
        }
    }
    if out.dropped_bytes > 0 {
        println!(
            "  WARNING: {} bytes dropped inside the daemon (processing fell behind)",
            out.dropped_bytes
        );
    }
}

/// Prints what the live calibration and trackers did.
pub fn print_live_summary(st: &Station) {
    if st.live.is_empty() {
        return;
    }
    println!("live processing:");
    for ((stream, dev), live) in &st.live {
        let mut line = String::new();
        if let Some(c) = &live.corrector {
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
        if let Some(t) = &live.tracker {
            let path = live.path_xy_m;
            let end = live.last_pose.map(|p| p.pos);
            if !line.is_empty() {
                line += "; ";
            }
            line += &format!(
                "tracked {} poses (pose delay {:.2} s from the detector's look-ahead), path {:.1} m{}",
                live.poses,
                t.latency_s(),
                path,
                end.map_or(String::new(), |p| format!(
                    ", end at ({:.2}, {:.2}, {:.2}) m",
                    p.x, p.y, p.z
                )),
            );
            if live.tracker_rejected > 0 {
                line += &format!(
                    "; {} samples refused by the tracker (last: {})",
                    live.tracker_rejected,
                    live.last_rejection.as_deref().unwrap_or("?")
                );
            }
        }
        println!("  stream {} device {dev}: {line}", st.receiver_of(*stream));
    }
    print_latency("processing latency, frame arrival → pose", &st.latency);
    print_latency(
        &format!(
            "after the first {:.0} s",
            daemon::station::STEADY_AFTER_S
        ),
        &st.latency_steady,
    );
    for n in &st.notices {
        println!("  note: {n}");
    }
}

/// `basestation run`.
pub fn run(args: Args) -> Result<ExitCode> {
    let label = args
        .sources
        .iter()
        .map(ToString::to_string)
        .collect::<Vec<_>>()
        .join(" ");
    let session = SessionInfo::now(
        concat!("microimu-basestation ", env!("CARGO_PKG_VERSION")),
        label,
    );
    let (live, cal_text) = live_options(&args)?;
    let cal_meta = cal_text
        .as_deref()
        .zip(args.calibration.as_ref().and_then(|p| p.to_str()));
    let station = Station::new(
        args.record.clone(),
        RecorderOptions {
            compression_level: args.zstd_level,
            chunk_size: args.chunk_kib * 1024,
            ..RecorderOptions::default()
        },
        &session,
        args.csv_dir.is_some(),
        cal_meta,
    )?
    .with_live(live)?;
    let mut out = run_sources(&args, station)?;
    print_link_summary(&out);
    print_live_summary(&out.station);
    let slow = out.slow_inputs;
    if out.station.latency.count() > 0 {
        // With the latency: a high p99 without slow inputs was time spent waiting for the core
        // or in the input queue, not in decoding, calibration or tracking.
        println!(
            "  inputs taking over {:.0} ms to process after the first {:.0} s: {}{}",
            daemon::engine::SLOW_INPUT_S * 1e3,
            daemon::station::STEADY_AFTER_S,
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
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        for ((stream, dev), c) in std::mem::take(&mut out.station.collected) {
            let p = out.streams.get(&stream).map(|s| &s.pipeline);
            if let Some(p) = p {
                let path = dir.join(format!(
                    "stream{}-device{dev}.csv",
                    out.station.receiver_of(stream)
                ));
                c.builder.finish(p).write_csv(&path)?;
                println!("wrote {}", path.display());
            }
        }
        for ((stream, dev), live) in &out.station.live {
            if live.trajectory.is_empty() {
                continue;
            }
            let path = dir.join(format!(
                "stream{}-device{dev}-trajectory.csv",
                out.station.receiver_of(*stream)
            ));
            let mut meta = Recording::new();
            meta.set_meta(
                "frame",
                "navigation, right-handed, z up, origin at the start",
            );
            meta.set_meta("live", "true (causal tracker of `basestation run --track`)");
            meta.set_meta("pose_every", args.pose_every.to_string());
            meta.set_meta(
                "rate_hz",
                format!("{:.3}", live.rate_hz / f64::from(args.pose_every)),
            );
            crate::cli::track::write_states(meta, &live.trajectory, &path)?;
            println!("wrote {}", path.display());
        }
    }
    if let Some(p) = &out.station.record_path {
        match out.station.recording_failed() {
            Some(e) => println!("recording: {} STOPPED EARLY: {e}", p.display()),
            None => println!(
                "recording: {} ({} messages)",
                p.display(),
                out.station.recorded_messages
            ),
        }
        if out.station.unindexed_chunks > 0 {
            println!(
                "  note: the last {} chunks have no message indexes (the summary's chunk index reached its memory limit); readers scan them instead",
                out.station.unindexed_chunks
            );
        }
        let peak = out.station.recording_peak_backlog();
        if peak > 0 {
            println!(
                "  recording backlog: peak {peak} messages ({:.0} % of the queue's room)",
                peak as f64 * 100.0 / daemon::writer::QUEUE_ROOM_OPS as f64
            );
        }
        let dropped = out.station.recording_dropped();
        if dropped > 0 {
            println!(
                "  WARNING: {dropped} messages not recorded: the recording thread fell behind (the live pipeline kept them)"
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}
