//! The command line: the daemon's sources and live processing as in `basestation run`, and the
//! screenshot mode.

use std::path::PathBuf;

use anyhow::Result;
use daemon::{Calibration, DaemonConfig, SourceSpec};
use ekf::track::TrackConfig;

/// The source a newcomer sees without arguments: the built-in walk through the model radio
/// link and receiver, in real time.
pub const DEFAULT_SOURCE: &str = "sim:walk";

/// Live tracking filter.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Filter {
    /// 15-state zero-velocity-aided error-state EKF.
    Eskf,
    /// The paper's orientation Kalman filter with ZUPT velocity reset.
    Paper,
}

/// `microimu-dashboard`: the live dashboard.
#[derive(clap::Parser, Debug, Clone)]
#[command(name = "microimu-dashboard", version, about)]
pub struct Args {
    /// Byte source, repeatable: serial:/dev/ttyACM0[,BAUD], tcp:HOST:PORT,
    /// tcp-listen:[ADDR:]PORT, udp:[ADDR:]PORT, file:REC.bin|REC.mcap, sim:SCENARIO[,key=value…].
    /// Without any: sim:walk, tracked.
    #[arg(long = "source")]
    pub sources: Vec<SourceSpec>,
    /// Replay this recording (MCAP, raw .bin or CSV) with a time slider instead of running the
    /// daemon.
    #[arg(long, value_name = "REC.mcap", conflicts_with_all = ["sources", "record", "calibration", "track"])]
    pub open: Option<PathBuf>,
    /// With `--open`: the device to replay when the recording holds several (radio address).
    #[arg(long, requires = "open")]
    pub device: Option<u8>,
    /// Record everything to this MCAP file (as `basestation run --record`).
    #[arg(long)]
    pub record: Option<PathBuf>,
    /// Calibration file applied live to every device.
    #[arg(long)]
    pub calibration: Option<PathBuf>,
    /// Run the ZUPT tracker live on every device (on by default for the built-in walk).
    #[arg(long)]
    pub track: bool,
    /// Live tracker's filter.
    #[arg(long, value_enum, default_value_t = Filter::Eskf)]
    pub track_filter: Filter,
    /// Keep every k-th pose (1 = one per sample).
    #[arg(long, default_value_t = 10, value_parser = clap::value_parser!(u32).range(1..))]
    pub pose_every: u32,
    /// Simulated sources as fast as possible instead of in real time.
    #[arg(long)]
    pub fast: bool,
    /// Wait for sources that cannot be opened yet (a receiver not plugged in, a server not up)
    /// and retry them with backoff, shown in the window; without it such a source fails the start.
    #[arg(long)]
    pub wait: bool,
    /// Stop the daemon after this many seconds.
    #[arg(long)]
    pub duration: Option<f64>,
    /// Save a screenshot of the window to this PNG file after `--after` seconds, then exit.
    #[arg(long, value_name = "OUT.png")]
    pub screenshot: Option<PathBuf>,
    /// Seconds to run before the screenshot.
    #[arg(long, default_value_t = 5.0, value_name = "SECONDS")]
    pub after: f64,
    /// Window size, logical pixels (WIDTHxHEIGHT).
    #[arg(long, default_value = "1500x940", value_parser = parse_size)]
    pub size: (f32, f32),
    /// Start without the remembered layout and settings.
    #[arg(long)]
    pub reset_layout: bool,
}

fn parse_size(s: &str) -> Result<(f32, f32), String> {
    let (w, h) = s
        .split_once('x')
        .ok_or_else(|| format!("{s:?}: expected WIDTHxHEIGHT, e.g. 1500x940"))?;
    let p = |v: &str| {
        v.trim()
            .parse::<f32>()
            .ok()
            .filter(|x| *x >= 200.0 && *x <= 10_000.0)
            .ok_or_else(|| format!("{v:?} in {s:?}: a size of 200 to 10000 pixels"))
    };
    Ok((p(w)?, p(h)?))
}

/// The daemon's configuration for `args`.
pub fn config(args: &Args) -> Result<DaemonConfig> {
    let default = args.sources.is_empty();
    let sources = if default {
        vec![DEFAULT_SOURCE.parse()?]
    } else {
        args.sources.clone()
    };
    let calibration = args
        .calibration
        .as_deref()
        .map(Calibration::load)
        .transpose()?;
    let track = (args.track || default).then(|| match args.track_filter {
        Filter::Eskf => TrackConfig::default(),
        Filter::Paper => TrackConfig::paper(),
    });
    let sim_truth = sources.iter().any(|s| matches!(s, SourceSpec::Sim { .. }));
    Ok(DaemonConfig {
        record: args.record.clone(),
        duration_s: args.duration,
        realtime: !args.fast,
        calibration,
        track,
        pose_every: args.pose_every,
        sim_truth,
        wait_for_sources: args.wait,
        software: concat!("microimu-dashboard ", env!("CARGO_PKG_VERSION")).to_string(),
        ..DaemonConfig::new(sources)
    }
    .with_tap(crate::app::tap()))
}

#[cfg(test)]
mod tests {
    use clap::Parser;

    use super::*;

    #[test]
    fn no_arguments_mean_the_tracked_walk_in_real_time() {
        let args = Args::parse_from(["microimu-dashboard"]);
        let c = config(&args).unwrap();
        assert_eq!(
            c.sources,
            vec![DEFAULT_SOURCE.parse::<SourceSpec>().unwrap()]
        );
        assert!(c.realtime);
        assert!(c.track.is_some());
        assert!(c.sim_truth);
        assert!(c.record.is_none());
        assert_eq!(
            c.tap.options().max_samples_per_device,
            crate::app::TAP_MAX_SAMPLES_PER_DEVICE
        );
    }

    #[test]
    fn sources_parse_with_the_daemons_syntax_and_repeat() {
        let args = Args::parse_from([
            "microimu-dashboard",
            "--source",
            "tcp:127.0.0.1:5000",
            "--source",
            "udp:6000",
            "--record",
            "out.mcap",
        ]);
        let c = config(&args).unwrap();
        assert_eq!(c.sources.len(), 2);
        assert_eq!(c.sources[1].to_string(), "udp:127.0.0.1:6000");
        assert!(c.track.is_none(), "tracking only when asked for");
        assert!(!c.sim_truth);
        assert_eq!(c.record.as_deref(), Some(std::path::Path::new("out.mcap")));
        assert!(Args::try_parse_from(["microimu-dashboard", "--source", "bogus"]).is_err());
    }

    #[test]
    fn a_missing_calibration_names_the_file() {
        let args = Args::parse_from(["microimu-dashboard", "--calibration", "no/such.toml"]);
        let Err(e) = config(&args) else {
            panic!("a missing calibration file was accepted")
        };
        let e = format!("{e:#}");
        assert!(e.contains("no/such.toml"), "{e}");
    }

    #[test]
    fn open_replays_a_file_alone() {
        let args = Args::parse_from(["microimu-dashboard", "--open", "run.mcap", "--device", "3"]);
        assert_eq!(args.open.as_deref(), Some(std::path::Path::new("run.mcap")));
        assert_eq!(args.device, Some(3));
        for other in [
            &["--source", "sim:walk"][..],
            &["--record", "x.mcap"],
            &["--track"],
        ] {
            let mut v = vec!["microimu-dashboard", "--open", "run.mcap"];
            v.extend_from_slice(other);
            assert!(Args::try_parse_from(v).is_err(), "{other:?} with --open");
        }
        assert!(Args::try_parse_from(["microimu-dashboard", "--device", "3"]).is_err());
    }

    #[test]
    fn sizes_parse_and_bad_ones_say_why() {
        assert_eq!(parse_size("800x600"), Ok((800.0, 600.0)));
        assert!(parse_size("800").unwrap_err().contains("WIDTHxHEIGHT"));
        assert!(parse_size("8x600").is_err());
    }
}
