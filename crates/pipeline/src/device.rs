//! Per-device state: time line, configuration, counters.

use firmware_proto::RadioPacket;
use firmware_proto::nominal;
use firmware_proto::payload::{AuxPayload, ImuPayload, InfoPayload, Payload};

use crate::PipelineConfig;
use crate::drift::DriftEstimator;
use crate::event::{AuxSample, Event, ImuSample};
use crate::unwrap::{CounterUnwrapper, Step};

/// Counters and estimates of one device.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct DeviceStats {
    /// Radio address.
    pub address: u8,
    /// IMU packets accepted.
    pub imu_packets: u64,
    /// AUX packets accepted.
    pub aux_packets: u64,
    /// INFO packets accepted.
    pub info_packets: u64,
    /// IMU samples delivered.
    pub samples: u64,
    /// IMU samples missing from the time line (lost packets).
    pub samples_missing: u64,
    /// Number of gaps.
    pub gaps: u64,
    /// Packets missing from the sequence numbers, all types.
    pub packets_lost: u64,
    /// Packets dropped as duplicates.
    pub duplicates: u64,
    /// AUX readings received before any IMU packet fixed the time line (dropped).
    pub aux_unplaced: u64,
    /// First sample index delivered.
    pub first_index: Option<u64>,
    /// Last sample index delivered.
    pub last_index: Option<u64>,
    /// Sample period in use, s (from INFO, else the configured default).
    pub sample_period_s: f64,
    /// Device clock error against the receiver clock, ppm (positive = device fast).
    pub drift_ppm: Option<f64>,
    /// RSSI of the last packet, dBm.
    pub last_rssi_dbm: Option<f64>,
    /// Link quality indicator of the last packet (CC1101 LQI, 0–127, lower is better).
    pub last_lqi: Option<u8>,
    /// Firmware version from INFO.
    pub firmware_version: Option<u16>,
}

pub(crate) struct DeviceState {
    pub stats: DeviceStats,
    counts_per_g: f64,
    cal_adc: Option<(u16, u16)>,
    unwrapper: CounterUnwrapper,
    next_expected: Option<u64>,
    last_seq: Option<u8>,
    drift: DriftEstimator,
}

const ACCEL_MIN: i16 = -8192;
const ACCEL_MAX: i16 = 8191;

impl DeviceState {
    pub fn new(address: u8, cfg: &PipelineConfig) -> Self {
        Self {
            stats: DeviceStats {
                address,
                sample_period_s: cfg.default_sample_period_s,
                ..DeviceStats::default()
            },
            counts_per_g: nominal::accel_counts_per_g(cfg.default_accel_cfg).unwrap_or(2048.0),
            cal_adc: None,
            unwrapper: CounterUnwrapper::default(),
            next_expected: None,
            last_seq: None,
            drift: DriftEstimator::default(),
        }
    }

    fn t_of(&self, index: u64) -> f64 {
        let first = self.stats.first_index.unwrap_or(index);
        (index as f64 - first as f64) * self.stats.sample_period_s
    }

    pub fn on_packet(
        &mut self,
        packet: &RadioPacket,
        rx_time_s: f64,
        host_time_s: f64,
        rssi_dbm: f64,
        lqi: u8,
        on_event: &mut impl FnMut(Event),
    ) {
        let device = self.stats.address;
        self.stats.last_rssi_dbm = Some(rssi_dbm);
        self.stats.last_lqi = Some(lqi);
        let seq_lost = match self.last_seq {
            Some(last) if packet.sequence == last => {
                self.stats.duplicates += 1;
                on_event(Event::Duplicate { device });
                return;
            }
            Some(last) => u64::from(packet.sequence.wrapping_sub(last).wrapping_sub(1)),
            None => 0,
        };
        self.last_seq = Some(packet.sequence);
        let mut lost = seq_lost;
        match &packet.payload {
            Payload::Imu(p) => {
                if let Some(missing) = self.on_imu(p, rx_time_s, host_time_s, on_event) {
                    // The 8-bit sequence cannot count more than 255 lost packets; a sample gap
                    // that long says how many times it wrapped (4 samples per IMU packet, plus
                    // AUX at 1/64 and INFO at 1/640 of the sample rate).
                    let estimate = missing as f64 * (0.25 + 1.0 / 64.0 + 1.0 / 640.0);
                    let wraps = ((estimate - seq_lost as f64) / 256.0).round();
                    if wraps >= 1.0 {
                        lost += (wraps as u64) * 256;
                    }
                }
            }
            Payload::Aux(a) => self.on_aux(a, on_event),
            Payload::Info(i) => self.on_info(i, on_event),
        }
        if lost > 0 {
            self.stats.packets_lost += lost;
            on_event(Event::PacketsLost {
                device,
                count: lost,
            });
        }
    }

    /// Returns the number of missing samples when this packet closed a gap.
    fn on_imu(
        &mut self,
        p: &ImuPayload,
        rx_time_s: f64,
        host_time_s: f64,
        on_event: &mut impl FnMut(Event),
    ) -> Option<u64> {
        let device = self.stats.address;
        let first =
            match self
                .unwrapper
                .unwrap(p.first_counter, rx_time_s, self.stats.sample_period_s)
            {
                Step::First(i) => {
                    self.stats.first_index = Some(i);
                    i
                }
                Step::Forward(i) => i,
                Step::Behind(_) => {
                    self.stats.duplicates += 1;
                    on_event(Event::Duplicate { device });
                    return None;
                }
            };
        self.stats.imu_packets += 1;
        let records = p.records();
        let n = records.len() as u64;
        self.drift.add(first + n - 1, rx_time_s);
        self.stats.drift_ppm = self.drift.drift_ppm(self.stats.sample_period_s);
        let mut gap = None;
        let expected = self.next_expected.unwrap_or(first);
        if first > expected {
            let missing = first - expected;
            self.stats.samples_missing += missing;
            self.stats.gaps += 1;
            on_event(Event::Gap {
                device,
                first_missing: expected,
                missing,
            });
            gap = Some(missing);
        }
        for (k, r) in records.iter().enumerate() {
            let index = first + k as u64;
            if index < expected {
                continue;
            }
            let saturated = r
                .accel_raw
                .iter()
                .any(|&a| a <= ACCEL_MIN || a >= ACCEL_MAX)
                || r.gyro_raw.iter().any(|&g| g == i16::MIN || g == i16::MAX);
            let sample = ImuSample {
                device,
                index,
                t_s: self.t_of(index),
                rx_time_s,
                host_time_s,
                accel_mps2: r
                    .accel_raw
                    .map(|a| nominal::accel_mps2(a, self.counts_per_g)),
                gyro_radps: r.gyro_raw.map(nominal::gyro_radps),
                accel_lsb: r.accel_raw,
                gyro_lsb: r.gyro_raw,
                saturated,
            };
            self.stats.samples += 1;
            self.stats.last_index = Some(index);
            on_event(Event::Imu(sample));
        }
        self.next_expected = Some(expected.max(first + n));
        gap
    }

    fn on_aux(&mut self, a: &AuxPayload, on_event: &mut impl FnMut(Event)) {
        let Some(last) = self.unwrapper.last() else {
            self.stats.aux_unplaced += 1;
            return;
        };
        self.stats.aux_packets += 1;
        // The AUX counter lies within ±half a wrap of the latest IMU index.
        let delta = i64::from(a.counter.wrapping_sub((last & 0xFFFF) as u16) as i16);
        let index = last.saturating_add_signed(delta);
        let mag_ut = a.mag_valid().then(|| a.mag_raw().map(nominal::mag_ut));
        let temps = a.temps_valid();
        let temp_mcu_c = match (temps, self.cal_adc) {
            (true, Some((c30, c85))) => nominal::mcu_temp_c(a.mcu_temp_adc, c30, c85),
            _ => None,
        };
        let temp_gyro_c = temps.then(|| nominal::gyro_temp_c(a.gyro_temp_raw()));
        on_event(Event::Aux(AuxSample {
            device: self.stats.address,
            index,
            t_s: self.t_of(index),
            mag_ut,
            temp_mcu_c,
            temp_gyro_c,
        }));
    }

    fn on_info(&mut self, i: &InfoPayload, on_event: &mut impl FnMut(Event)) {
        self.stats.info_packets += 1;
        self.stats.firmware_version = Some(i.firmware_version);
        // The nominal rate, not the timer's fixed-point tick count (13107/256 ticks is 15 ppm
        // off 51.2): the firmware's timer averages exactly the nominal rate.
        let period = (i.sample_rate_hz > 0).then(|| 1.0 / f64::from(i.sample_rate_hz));
        if let Some(period) = period {
            // The time line keeps one period from its start; a firmware that changes its rate
            // mid-stream would need a new segment, which this firmware never does.
            if self.stats.first_index.is_none() {
                self.stats.sample_period_s = period;
            }
        }
        if let Some(cpg) = nominal::accel_counts_per_g(i.accel_xyz_data_cfg) {
            self.counts_per_g = cpg;
        }
        if i.cal_adc_15t85 != i.cal_adc_15t30 {
            self.cal_adc = Some((i.cal_adc_15t30, i.cal_adc_15t85));
        }
        on_event(Event::Info {
            device: self.stats.address,
            info: *i,
        });
    }
}
