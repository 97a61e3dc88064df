//! One simulated micro-IMU: per-unit parameters drawn from a seed, the sensors on their bus, the
//! CC430 ADC, the ACLK crystal and the real firmware, stepped sample by sample.

use firmware::{Config as FwConfig, Firmware, Radio};
use firmware_proto::RADIO_CRC;
use firmware_proto::radio::{MAX_RADIO_FRAME_LEN, RADIO_CRC_LEN};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use crate::clock::CrystalClock;
use crate::errors::{ErrorSpread, InertialErrors, default_accel_spread, default_gyro_spread};
use crate::sensors::Stimulus;
use crate::sensors::bus::{CountingDelay, SensorBus};
use crate::sensors::cc430_temp::{Cc430TempAdc, DiodeParams, DiodeSpread};
use crate::sensors::hmc6343::{Hmc6343, MagErrors, MagSpread};
use crate::sensors::itg3200::Itg3200;
use crate::sensors::mma8451q::Mma8451q;

/// Streams of the per-seed random generator, one per independent use.
mod stream {
    pub const ACCEL_PARAMS: u64 = 1;
    pub const GYRO_PARAMS: u64 = 2;
    pub const MAG_PARAMS: u64 = 3;
    pub const DIODE_PARAMS: u64 = 4;
    pub const ACCEL_NOISE: u64 = 5;
    pub const GYRO_NOISE: u64 = 6;
    pub const MAG_NOISE: u64 = 7;
    pub const ADC_NOISE: u64 = 8;
    pub const CHANNEL: u64 = 9;
    pub const RECEIVER: u64 = 10;
    pub const GYRO_TEMP: u64 = 11;
}

/// Generator for stream `s` of `seed` (independent, reproducible).
pub fn rng_for(seed: u64, s: u64) -> ChaCha8Rng {
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    r.set_stream(s);
    r
}

/// Generator of the radio channel for `seed`.
pub fn channel_rng(seed: u64) -> ChaCha8Rng {
    rng_for(seed, stream::CHANNEL)
}

/// Generator of the receiver for `seed`.
pub fn receiver_rng(seed: u64) -> ChaCha8Rng {
    rng_for(seed, stream::RECEIVER)
}

/// How units are drawn: the spread of every error term (TOML `[device]`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DeviceConfig {
    /// Radio address.
    pub address: u8,
    /// Sample rate, Hz.
    pub rate_hz: u16,
    /// ACLK crystal error, ppm.
    pub clock_ppm: f64,
    /// 1σ of the ITG-3200 die-temperature sensor offset, °C.
    pub gyro_temp_error_sigma_c: f64,
    /// Accelerometer spread.
    pub accel: ErrorSpread,
    /// Gyroscope spread.
    pub gyro: ErrorSpread,
    /// Magnetometer spread.
    pub mag: MagSpread,
    /// CC430 diode spread.
    pub diode: DiodeSpread,
}

impl Default for DeviceConfig {
    fn default() -> Self {
        Self {
            address: 0x01,
            rate_hz: 640,
            clock_ppm: 20.0,
            gyro_temp_error_sigma_c: 0.5,
            accel: default_accel_spread(),
            gyro: default_gyro_spread(),
            mag: MagSpread::default(),
            diode: DiodeSpread::default(),
        }
    }
}

/// The true parameters of one unit (exported as `FILE.params.toml`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UnitParams {
    /// Seed the unit was drawn from.
    pub seed: u64,
    /// Sample rate, Hz (nominal, of the crystal).
    pub rate_hz: u16,
    /// ACLK crystal error, ppm.
    pub clock_ppm: f64,
    /// ITG-3200 die-temperature sensor offset, °C.
    pub gyro_temp_error_c: f64,
    /// Accelerometer errors (u = m/s²).
    pub accel: InertialErrors,
    /// Gyroscope errors (u = rad/s).
    pub gyro: InertialErrors,
    /// Magnetometer errors.
    pub mag: MagErrors,
    /// CC430 diode.
    pub diode: DiodeParams,
}

impl UnitParams {
    /// Draw a unit from `cfg` with `seed`.
    pub fn draw(cfg: &DeviceConfig, seed: u64) -> Self {
        let gyro_temp_error_c = cfg.gyro_temp_error_sigma_c
            * Distribution::<f64>::sample(&StandardNormal, &mut rng_for(seed, stream::GYRO_TEMP));
        Self {
            seed,
            rate_hz: cfg.rate_hz,
            clock_ppm: cfg.clock_ppm,
            gyro_temp_error_c,
            accel: cfg.accel.draw(&mut rng_for(seed, stream::ACCEL_PARAMS)),
            gyro: cfg.gyro.draw(&mut rng_for(seed, stream::GYRO_PARAMS)),
            mag: cfg.mag.draw(&mut rng_for(seed, stream::MAG_PARAMS)),
            diode: cfg.diode.draw(&mut rng_for(seed, stream::DIODE_PARAMS)),
        }
    }
}

/// Errors building or stepping a device.
#[derive(Debug, thiserror::Error)]
pub enum DeviceError {
    /// Configuration rejected by the firmware.
    #[error("invalid device configuration: {}", describe(.0))]
    Config(firmware::ConfigError),
    /// The firmware's initialisation failed against the simulated sensors.
    #[error("firmware initialisation failed: {0}")]
    Init(String),
    /// A sample step failed.
    #[error("firmware sample step failed: {0}")]
    Sample(String),
}

fn describe(e: &firmware::ConfigError) -> String {
    match e {
        firmware::ConfigError::BroadcastAddress => {
            "device.address must be 1..=254 (0 and 255 are broadcast)".into()
        }
        firmware::ConfigError::SampleRate(r) => {
            format!(
                "rate_hz = {r}: the firmware supports 10..=1000 Hz in multiples of 10 (AUX runs at 10 Hz)"
            )
        }
    }
}

/// Frames the firmware handed to the radio in one step, with the CRC the CC1101 appends.
#[derive(Clone, Debug)]
pub struct TxQueue {
    frames: [[u8; MAX_RADIO_FRAME_LEN]; 4],
    lens: [usize; 4],
    n: usize,
}

/// More than four frames in one sample step (cannot happen with this firmware).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TxOverflow;

impl Radio for TxQueue {
    type Error = TxOverflow;
    fn transmit(&mut self, frame: &[u8]) -> Result<(), TxOverflow> {
        if self.n == self.frames.len() || frame.len() + RADIO_CRC_LEN > MAX_RADIO_FRAME_LEN {
            return Err(TxOverflow);
        }
        let buf = &mut self.frames[self.n];
        buf[..frame.len()].copy_from_slice(frame);
        let crc = RADIO_CRC.checksum(frame);
        buf[frame.len()..frame.len() + RADIO_CRC_LEN].copy_from_slice(&crc.to_be_bytes());
        self.lens[self.n] = frame.len() + RADIO_CRC_LEN;
        self.n += 1;
        Ok(())
    }
}

impl TxQueue {
    fn new() -> Self {
        Self {
            frames: [[0; MAX_RADIO_FRAME_LEN]; 4],
            lens: [0; 4],
            n: 0,
        }
    }

    /// Number of queued frames.
    pub fn len(&self) -> usize {
        self.n
    }

    /// True when nothing is queued.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// Over-air frame `i` (length byte .. CRC), mutable so the channel can corrupt it.
    pub fn frame_mut(&mut self, i: usize) -> &mut [u8] {
        let l = self.lens[i];
        &mut self.frames[i][..l]
    }
}

/// Bytes on air before the FIFO bytes: 8 preamble + 4 sync (500 kbaud recommendation).
pub const AIR_OVERHEAD_BYTES: usize = 12;
/// Air time per byte at 500 kbaud, s.
pub const BYTE_TIME_S: f64 = 16e-6;
/// IDLE → TX turnaround, s (CC1101 Table 34).
pub const TX_TURNAROUND_S: f64 = 75.2e-6;

/// The simulated device.
pub struct Device {
    firmware: Firmware,
    /// The sensor bus (public for inspection in tests).
    pub bus: SensorBus,
    /// The temperature ADC.
    pub adc: Cc430TempAdc,
    clock: CrystalClock,
    tx: TxQueue,
    tick: u64,
    fw_tick: u32,
    samples: u64,
}

impl Device {
    /// Build the unit `params` and run the firmware initialisation; sample 0 fires at true
    /// time 0 (initialisation happens before).
    pub fn new(params: &UnitParams, address: u8) -> Result<Self, DeviceError> {
        let fw_cfg = FwConfig {
            device_address: address,
            sample_rate_hz: params.rate_hz,
        };
        fw_cfg.validate().map_err(DeviceError::Config)?;
        let dt = 1.0 / f64::from(params.rate_hz);
        let seed = params.seed;
        let accel = Mma8451q::new(params.accel.clone(), dt, rng_for(seed, stream::ACCEL_NOISE));
        let gyro = Itg3200::new(
            params.gyro.clone(),
            dt,
            params.gyro_temp_error_c,
            rng_for(seed, stream::GYRO_NOISE),
        );
        let mag = Hmc6343::new(params.mag.clone(), rng_for(seed, stream::MAG_NOISE));
        let mut bus = SensorBus::new(accel, gyro, mag);
        let mut adc = Cc430TempAdc::new(params.diode.clone(), rng_for(seed, stream::ADC_NOISE));
        // the init sequence runs at t = −1 s so its waits (≈ 0.6 s) end before sample 0
        bus.set_stimulus(&Stimulus {
            t: -1.0,
            ..Stimulus::default()
        });
        let mut delay = CountingDelay::default();
        let firmware = Firmware::init(fw_cfg, &mut bus, &mut delay, &mut adc, 0)
            .map_err(|e| DeviceError::Init(format!("{e:?}")))?;
        Ok(Self {
            firmware,
            bus,
            adc,
            clock: CrystalClock::aclk(params.clock_ppm, 0.0),
            tx: TxQueue::new(),
            tick: 0,
            fw_tick: 0,
            samples: 0,
        })
    }

    /// True time of the next sample, s.
    pub fn next_sample_time(&self) -> f64 {
        let next = self.firmware.next_sample_tick();
        self.clock
            .time_of_tick(self.tick + u64::from(next.wrapping_sub(self.fw_tick)))
    }

    /// Samples taken so far.
    pub fn samples(&self) -> u64 {
        self.samples
    }

    /// The crystal.
    pub fn clock(&self) -> &CrystalClock {
        &self.clock
    }

    /// Take the next sample with the true input `stim` (its `t` should be
    /// [`next_sample_time`](Self::next_sample_time)); the frames sent are in the returned queue.
    pub fn step(&mut self, stim: &Stimulus) -> Result<&mut TxQueue, DeviceError> {
        let next = self.firmware.next_sample_tick();
        self.tick += u64::from(next.wrapping_sub(self.fw_tick));
        self.fw_tick = next;
        self.bus.set_stimulus(stim);
        self.adc.set_stimulus(stim);
        self.tx.n = 0;
        self.firmware
            .sample(&mut self.bus, &mut self.tx, &mut self.adc)
            .map_err(|e| DeviceError::Sample(format!("{e:?}")))?;
        self.samples += 1;
        Ok(&mut self.tx)
    }
}
