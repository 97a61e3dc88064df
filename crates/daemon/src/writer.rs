//! The recording thread: MCAP encoding, compression and file writes off the processing thread,
//! behind a bounded queue, so a slow or full disk never stalls decoding and live tracking.
//!
//! Live sources drop (and count) what the queue cannot take; replays and fast simulations wait,
//! so their recordings are complete. A write error ends the recording thread; the processing
//! thread learns of it at its next hand-over and goes on without recording.

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

use anyhow::{Context, Result, anyhow};
use crossbeam_channel::{Receiver, Sender, TrySendError, bounded};
use recording::mcap::ros2::{self, Header, Time};
use recording::mcap::{
    DeviceId, Recorder, RecorderOptions, RecorderStats, SessionInfo, TempSensor,
};

use super::station::LinkStats;

/// One thing to record; times are log times in ns since the Unix epoch.
pub enum Op {
    /// Raw USB frames of a receiver.
    Raw {
        /// Receiver number.
        receiver: u32,
        /// Log time, ns.
        ns: u64,
        /// Bytes (whole COBS frames).
        bytes: Vec<u8>,
    },
    /// An IMU sample (nominal SI units).
    Imu {
        /// Device.
        dev: DeviceId,
        /// Log time, ns.
        ns: u64,
        /// Sample index (low 32 bits).
        seq: u32,
        /// Device time, s.
        t_s: f64,
        /// Angular rate, rad/s.
        gyro_radps: [f64; 3],
        /// Specific force, m/s².
        accel_mps2: [f64; 3],
    },
    /// A magnetometer reading, µT.
    Mag {
        /// Device.
        dev: DeviceId,
        /// Log time, ns.
        ns: u64,
        /// Sample index.
        seq: u32,
        /// Device time, s.
        t_s: f64,
        /// Field, µT.
        mag_ut: [f64; 3],
    },
    /// A temperature, °C.
    Temp {
        /// Device.
        dev: DeviceId,
        /// Which sensor.
        sensor: TempSensor,
        /// Log time, ns.
        ns: u64,
        /// Sample index.
        seq: u32,
        /// Device time, s.
        t_s: f64,
        /// Temperature, °C.
        temp_c: f64,
    },
    /// A pose of the live tracker.
    Pose {
        /// Device.
        dev: DeviceId,
        /// Log time, ns.
        ns: u64,
        /// Sample index.
        seq: u32,
        /// The state (boxed: it is the largest op and one sample in `pose_every` has one, so
        /// boxing keeps every op, and the queue, at the IMU op's size).
        state: Box<ekf::NavState>,
    },
    /// Link statistics snapshot.
    Stats {
        /// Log time, ns.
        ns: u64,
        /// The counters.
        stats: Box<LinkStats>,
    },
    /// A device's INFO content as metadata.
    DeviceInfo {
        /// Device.
        dev: DeviceId,
        /// Keys and values.
        meta: BTreeMap<String, String>,
    },
    /// A receiver's source as metadata.
    ReceiverInfo {
        /// Receiver number.
        receiver: u32,
        /// Keys and values.
        meta: BTreeMap<String, String>,
    },
    /// Flush timer at log time `ns`.
    Tick(u64),
}

/// Handle of the recording thread.
pub struct Writer {
    tx: Option<Sender<Vec<Op>>>,
    /// Emptied batches coming back from the recording thread, to be filled again: a fresh
    /// 400 KB batch per hand-over meant page faults in one thread and a cross-arena free in the
    /// other (page faults and allocator work together were ≈ 3 % of the daemon's perf samples
    /// at a thousand devices, these batches part of it).
    spare: Receiver<Vec<Op>>,
    thread: Option<std::thread::JoinHandle<Result<RecorderStats>>>,
    batch: Vec<Op>,
    wait_when_full: bool,
    /// Ops dropped because the recording thread fell behind.
    pub dropped: u64,
    /// Ops handed over and not yet written, shared with the recording thread.
    backlog: Arc<AtomicU64>,
    /// The largest backlog seen at a hand-over, ops: how far behind the recording thread fell
    /// (a lossless run whose peak is a few batches keeps up for as long as the load lasts; one
    /// whose peak nears the queue's room only got through because it ended).
    pub peak_backlog: u64,
    /// Why the recording stopped early, once it did.
    pub failed: Option<String>,
}

/// Batches queued between the processing and the recording thread: at most about
/// `QUEUE_BATCHES × HAND_OVER_OPS` ops (≈ 80 B each, ≈ 230 MB), 4 s of a thousand devices.
/// The recording thread runs in the processing thread's idle time; when every device stands
/// still at once (ZUPT on every sample) processing can take the whole core for a few seconds,
/// and the queue is what carries the recording through such a peak without dropping. Memory is
/// only taken while a backlog lasts. At 1.5 s (256 batches) a thousand devices left messages
/// unrecorded in runs whose average load fitted the core (BENCHMARKS.md, history).
const QUEUE_BATCHES: usize = 640;

/// The queue's room, ops (approximate: a batch handed over at a tick may hold fewer).
pub const QUEUE_ROOM_OPS: u64 = (QUEUE_BATCHES * HAND_OVER_OPS) as u64;

/// Emptied batches kept for reuse; more than the hand-overs of a tick would only hold memory
/// after a backlog has cleared.
const SPARE_BATCHES: usize = 16;

/// Ops collected before a batch is handed over (the engine's 0.1 s tick hands over whatever
/// there is). Handing over every read woke the recording thread thousands of times a second;
/// on one core each wake-up is a context switch that delays the processing thread.
pub const HAND_OVER_OPS: usize = 4096;

impl Writer {
    /// Creates the recording at `path` (errors here stop the start) and starts its thread.
    /// `wait_when_full`: replays and fast simulations wait for the writer instead of dropping.
    pub fn start(
        path: &Path,
        opts: RecorderOptions,
        session: &SessionInfo,
        calibration: Option<(&str, &str)>,
        wait_when_full: bool,
    ) -> Result<Self> {
        let mut rec = Recorder::create(path, session, opts)
            .with_context(|| format!("creating recording {}", path.display()))?;
        if let Some((text, source)) = calibration {
            rec.write_calibration(text, Some(source))?;
        }
        let (tx, rx) = bounded(QUEUE_BATCHES);
        let (back, spare) = bounded(SPARE_BATCHES);
        let backlog = Arc::new(AtomicU64::new(0));
        let written = Arc::clone(&backlog);
        let thread = std::thread::Builder::new()
            .name("recorder".into())
            .spawn(move || record(rec, rx, back, &written))
            .context("starting the recording thread")?;
        Ok(Self {
            tx: Some(tx),
            spare,
            thread: Some(thread),
            batch: Vec::with_capacity(HAND_OVER_OPS + 1024),
            wait_when_full,
            dropped: 0,
            backlog,
            peak_backlog: 0,
            failed: None,
        })
    }

    /// Whether a full queue makes the processing thread wait (`true`) or drop and count.
    pub fn set_wait_when_full(&mut self, wait: bool) {
        self.wait_when_full = wait;
    }

    /// Queues one op (sent with the rest of the batch at [`Writer::hand_over`]).
    pub fn push(&mut self, op: Op) {
        if self.tx.is_some() {
            self.batch.push(op);
        }
    }

    /// Hands the batch to the recording thread once it holds [`HAND_OVER_OPS`] ops, or now if
    /// `force`. Returns the error message the first time the thread is found to have stopped.
    pub fn hand_over(&mut self, force: bool) -> Option<String> {
        if self.batch.is_empty() || (!force && self.batch.len() < HAND_OVER_OPS) {
            return None;
        }
        let tx = self.tx.as_ref()?;
        let next = self
            .spare
            .try_recv()
            .unwrap_or_else(|_| Vec::with_capacity(HAND_OVER_OPS + 1024));
        let batch = std::mem::replace(&mut self.batch, next);
        let n = batch.len() as u64;
        // Counted before the send: the recording thread may write the batch before `send`
        // returns, and subtracts it then.
        let behind = self.backlog.fetch_add(n, Ordering::Relaxed);
        let res = if self.wait_when_full {
            tx.send(batch).map_err(|_| ())
        } else {
            match tx.try_send(batch) {
                Ok(()) => Ok(()),
                Err(TrySendError::Full(_)) => {
                    self.backlog.fetch_sub(n, Ordering::Relaxed);
                    self.dropped += n;
                    return None;
                }
                Err(TrySendError::Disconnected(_)) => Err(()),
            }
        };
        match res {
            Ok(()) => {
                self.peak_backlog = self.peak_backlog.max(behind + n);
                None
            }
            Err(()) => {
                self.tx = None;
                let msg = self.join().err().map_or_else(
                    || "the recording thread ended".to_string(),
                    |e| format!("{e:#}"),
                );
                self.failed = Some(msg.clone());
                Some(msg)
            }
        }
    }

    fn join(&mut self) -> Result<RecorderStats> {
        match self.thread.take() {
            Some(t) => t
                .join()
                .map_err(|_| anyhow!("the recording thread panicked"))?,
            None => Err(anyhow!(
                "{}",
                self.failed
                    .clone()
                    .unwrap_or_else(|| "recording already finished".into())
            )),
        }
    }

    /// Sends what is left, closes the queue and waits for the file to be finished. A failure
    /// is also kept in [`Writer::failed`]: the recording thread may meet the full disk only
    /// while writing the last batches (or the final chunk), after every hand-over succeeded.
    pub fn finish(&mut self) -> Result<RecorderStats> {
        if let Some(msg) = self.hand_over(true) {
            return Err(anyhow!(msg));
        }
        self.tx = None;
        let res = self.join();
        if let Err(e) = &res {
            self.failed = Some(format!("{e:#}"));
        }
        res
    }
}

fn header(t_s: f64, frame_id: &str) -> Header {
    Header {
        stamp: Time::from_ns((t_s.max(0.0) * 1e9) as u64),
        frame_id: frame_id.into(),
    }
}

fn write(rec: &mut Recorder, op: Op) -> Result<()> {
    match op {
        Op::Raw {
            receiver,
            ns,
            bytes,
        } => rec.write_raw_from(receiver, ns, &bytes)?,
        Op::Imu {
            dev,
            ns,
            seq,
            t_s,
            gyro_radps,
            accel_mps2,
        } => {
            let values = ros2::ImuValues {
                stamp: Time::from_ns((t_s.max(0.0) * 1e9) as u64),
                frame_id: "imu",
                gyro_radps,
                accel_mps2,
            };
            rec.write_imu_values(dev, ns, seq, &values)?;
        }
        Op::Mag {
            dev,
            ns,
            seq,
            t_s,
            mag_ut,
        } => {
            let msg = ros2::MagneticField {
                header: header(t_s, "imu"),
                magnetic_field: ros2::Vector3 {
                    x: mag_ut[0] * 1e-6,
                    y: mag_ut[1] * 1e-6,
                    z: mag_ut[2] * 1e-6,
                },
                magnetic_field_covariance: [0.0; 9],
            };
            rec.write_mag(dev, ns, seq, &msg)?;
        }
        Op::Temp {
            dev,
            sensor,
            ns,
            seq,
            t_s,
            temp_c,
        } => {
            let msg = ros2::Temperature {
                header: header(t_s, "imu"),
                temperature: temp_c,
                variance: 0.0,
            };
            rec.write_temperature(dev, sensor, ns, seq, &msg)?;
        }
        Op::Pose {
            dev,
            ns,
            seq,
            state: p,
        } => {
            let q = p.q_nb.quaternion();
            let values = ros2::PoseValues {
                stamp: Time::from_ns((p.t.max(0.0) * 1e9) as u64),
                frame_id: "nav",
                position_m: [p.pos.x, p.pos.y, p.pos.z],
                orientation_xyzw: [q.i, q.j, q.k, q.w],
            };
            rec.write_pose_values(dev, ns, seq, &values)?;
        }
        Op::Stats { ns, stats } => rec.write_link_stats(ns, &*stats)?,
        Op::DeviceInfo { dev, meta } => rec.write_device_info(dev, meta)?,
        Op::ReceiverInfo { receiver, meta } => rec.write_receiver_info(receiver, meta)?,
        Op::Tick(ns) => {
            rec.maybe_flush(ns)?;
        }
    }
    Ok(())
}

/// Gives the recording thread the idle scheduling class: on a core it shares with the
/// processing thread it then runs only while that thread waits for input, never delaying a
/// pose. With equal priorities, one core at 600 devices: p99 latency 41 ms; the recorder at
/// nice 19: 6.5 ms; SCHED_IDLE: 2.6 ms (BENCHMARKS.md). It still gets every idle cycle, and a
/// queue that fills is counted (live) or waited for (replay), never lost silently.
fn lower_priority() {
    #[cfg(target_os = "linux")]
    {
        use thread_priority::{
            NormalThreadSchedulePolicy, ThreadPriority, ThreadSchedulePolicy,
            set_thread_priority_and_policy, thread_native_id,
        };
        // Lowering one's own priority needs no privilege; where it fails anyway, the thread
        // simply keeps the normal class.
        let _ = set_thread_priority_and_policy(
            thread_native_id(),
            ThreadPriority::Min,
            ThreadSchedulePolicy::Normal(NormalThreadSchedulePolicy::Idle),
        );
    }
}

fn record(
    mut rec: Recorder,
    rx: Receiver<Vec<Op>>,
    back: Sender<Vec<Op>>,
    backlog: &AtomicU64,
) -> Result<RecorderStats> {
    lower_priority();
    for mut batch in rx {
        let n = batch.len() as u64;
        for op in batch.drain(..) {
            write(&mut rec, op)?;
        }
        backlog.fetch_sub(n, Ordering::Relaxed);
        // A full or closed return queue only means this batch is freed instead.
        let _ = back.try_send(batch);
    }
    let (file, stats) = rec.finish()?;
    let file = file.into_inner().map_err(|e| e.into_error())?;
    file.sync_all().context("syncing the recording to disk")?;
    Ok(stats)
}
