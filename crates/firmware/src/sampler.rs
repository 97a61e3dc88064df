//! The sampling loop: one call per sample-timer tick reads the sensors and emits packets.
//!
//! Per sample k (counter = k mod 2^16): read 6 accelerometer bytes from OUT_X_MSB and 6 gyro
//! bytes from GYRO_XOUT_H, exactly as the sensors answer, into the current IMU record; every
//! 4 records an IMU packet goes out. Every `rate/10` samples a "Post Mag" command is sent and,
//! one sample later (≥ 1 ms, the HMC6343's answer time, for rates ≤ 1000 Hz), the 6 mag bytes,
//! the ITG-3200 TEMP_OUT and one CC430 ADC conversion make an AUX packet. Every `rate` samples
//! (1 Hz) and at start an INFO packet describes the configuration.
//!
//! Failures are never hidden in the data: an I2C error drops the IMU records buffered so far
//! (the base station sees the gap in the counters as a loss) and an AUX read error clears the
//! AUX validity flags.

use embedded_hal::delay::DelayNs;
use embedded_hal::i2c::I2c;
use firmware_proto::{AuxPayload, ImuPayload, ImuSample, InfoPayload, Payload, RadioPacket};

use crate::hw::{Radio, SampleTimer, TempCalibration, TemperatureAdc};
use crate::init::{self, InitError};
use crate::regs::{hmc6343, itg3200, mma8451q};
use crate::schedule::{ACLK_HZ, SampleSchedule};

/// Firmware version sent in INFO packets (major << 8 | minor).
pub const FIRMWARE_VERSION: u16 = 0x0100;

/// Build-time configuration.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Config {
    /// Radio address of this device (0x01..=0xFE).
    pub device_address: u8,
    /// Sample rate, Hz (10..=1000, a multiple of 10 so that AUX runs at exactly 10 Hz).
    pub sample_rate_hz: u16,
}

impl Default for Config {
    fn default() -> Self {
        Self {
            device_address: 0x01,
            sample_rate_hz: 640,
        }
    }
}

/// An invalid [`Config`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ConfigError {
    /// Address 0x00 or 0xFF (broadcast).
    BroadcastAddress,
    /// Sample rate outside 10..=1000 Hz or not a multiple of 10.
    SampleRate(u16),
}

impl Config {
    /// Check the configuration.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if !firmware_proto::radio::is_device_address(self.device_address) {
            return Err(ConfigError::BroadcastAddress);
        }
        let r = self.sample_rate_hz;
        if !(10..=1000).contains(&r) || !r.is_multiple_of(10) {
            return Err(ConfigError::SampleRate(r));
        }
        Ok(())
    }
}

/// What one sample step did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SampleOutcome {
    /// Packets handed to the radio in this step.
    pub packets_sent: u8,
}

/// Result of one sample step with the error types of the bus, radio and ADC used.
pub type SampleResult<I, R, T> = Result<
    SampleOutcome,
    SampleError<
        <I as embedded_hal::i2c::ErrorType>::Error,
        <R as Radio>::Error,
        <T as TemperatureAdc>::Error,
    >,
>;

/// A sample step that hit a hardware error (the firmware state stays consistent).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SampleError<E, R, A> {
    /// I2C transfer failed.
    I2c(E),
    /// The radio refused a frame.
    Radio(R),
    /// The ADC failed.
    Adc(A),
}

/// The running firmware state. Fixed size; no allocation.
#[derive(Clone, Debug)]
pub struct Firmware {
    cfg: Config,
    schedule: SampleSchedule,
    counter: u16,
    sequence: u8,
    records: [ImuSample; 4],
    n_records: usize,
    first_counter: u16,
    aux_interval: u16,
    aux_phase: u16,
    info_phase: u16,
    mag_posted: bool,
    pending_aux: Option<AuxPayload>,
    accel_cfg: u8,
    gyro_dlpf_fs: u8,
    temp_cal: TempCalibration,
    start_tick: u32,
    last_tick: u32,
}

impl Firmware {
    /// Run the initialisation sequences and prepare the loop; the first sample fires at
    /// `start_tick` (ACLK ticks).
    pub fn init<I: I2c, D: DelayNs, T: TemperatureAdc>(
        cfg: Config,
        i2c: &mut I,
        delay: &mut D,
        adc: &mut T,
        start_tick: u32,
    ) -> Result<Self, InitError<I::Error, T::Error>> {
        // an invalid build configuration falls back to the defaults rather than trapping
        let cfg = if cfg.validate().is_ok() {
            cfg
        } else {
            Config::default()
        };
        // the HMC6343 needs 500 ms after power-up, so it goes first and the others overlap it
        init::hmc6343(i2c, delay)?;
        let accel_cfg = init::mma8451q(i2c, delay)?;
        let gyro_dlpf_fs = init::itg3200(i2c, delay)?;
        init::temperature_adc::<T, I::Error>(adc)?;
        Ok(Self {
            cfg,
            schedule: SampleSchedule::new(cfg.sample_rate_hz, start_tick),
            counter: 0,
            sequence: 0,
            records: [ImuSample::from_raw([0; 3], [0; 3]); 4],
            n_records: 0,
            first_counter: 0,
            aux_interval: cfg.sample_rate_hz / 10,
            aux_phase: 0,
            info_phase: 0,
            mag_posted: false,
            pending_aux: None,
            accel_cfg,
            gyro_dlpf_fs,
            temp_cal: adc.calibration(),
            start_tick,
            last_tick: start_tick,
        })
    }

    /// The configuration in use.
    pub fn config(&self) -> &Config {
        &self.cfg
    }

    /// ACLK tick at which the next sample must be taken.
    pub fn next_sample_tick(&self) -> u32 {
        self.schedule.next_tick()
    }

    /// Sample counter the next sample will carry.
    pub fn next_counter(&self) -> u16 {
        self.counter
    }

    fn send<R: Radio, E, A>(
        &mut self,
        radio: &mut R,
        payload: Payload,
    ) -> Result<(), SampleError<E, R::Error, A>> {
        let packet = RadioPacket {
            address: self.cfg.device_address,
            sequence: self.sequence,
            payload,
        };
        self.sequence = self.sequence.wrapping_add(1);
        let mut buf = [0u8; firmware_proto::radio::MAX_RADIO_FRAME_LEN];
        // the buffer fits the longest frame and the address was validated, so this cannot fail
        if let Ok(n) = packet.encode_without_crc(&mut buf) {
            radio.transmit(&buf[..n]).map_err(SampleError::Radio)?;
        }
        Ok(())
    }

    fn info(&self) -> InfoPayload {
        InfoPayload {
            firmware_version: FIRMWARE_VERSION,
            accel_xyz_data_cfg: self.accel_cfg,
            gyro_dlpf_fs: self.gyro_dlpf_fs,
            sample_rate_hz: self.cfg.sample_rate_hz,
            sample_clock_hz: ACLK_HZ,
            sample_period_ticks_x256: self.schedule.period_ticks_x256(),
            cal_adc_15t30: self.temp_cal.cal_15t30,
            cal_adc_15t85: self.temp_cal.cal_15t85,
            uptime_ticks: self.last_tick.wrapping_sub(self.start_tick),
        }
    }

    fn read_aux<I: I2c, T: TemperatureAdc>(&mut self, i2c: &mut I, adc: &mut T) -> AuxPayload {
        let mut aux = AuxPayload {
            counter: self.counter,
            flags: 0,
            mag: [0; 6],
            gyro_temp: [0; 2],
            mcu_temp_adc: 0,
        };
        if i2c.read(hmc6343::ADDRESS, &mut aux.mag).is_ok() {
            aux.flags |= AuxPayload::FLAG_MAG_VALID;
        } else {
            aux.mag = [0; 6];
        }
        let temp = i2c.write_read(itg3200::ADDRESS, &[itg3200::TEMP_OUT_H], &mut aux.gyro_temp);
        match (temp, adc.read_raw()) {
            (Ok(()), Ok(raw)) => {
                aux.mcu_temp_adc = raw;
                aux.flags |= AuxPayload::FLAG_TEMPS_VALID;
            }
            _ => aux.gyro_temp = [0; 2],
        }
        aux
    }

    /// Take one sample (call at [`next_sample_tick`](Self::next_sample_tick)) and send the
    /// packets that are due.
    pub fn sample<I: I2c, R: Radio, T: TemperatureAdc>(
        &mut self,
        i2c: &mut I,
        radio: &mut R,
        adc: &mut T,
    ) -> SampleResult<I, R, T> {
        let mut out = SampleOutcome::default();
        self.last_tick = self.schedule.advance();
        let counter = self.counter;
        self.counter = self.counter.wrapping_add(1);

        if self.info_phase == 0 {
            self.send(radio, Payload::Info(self.info()))?;
            out.packets_sent += 1;
        }
        self.info_phase += 1;
        if self.info_phase == self.cfg.sample_rate_hz {
            self.info_phase = 0;
        }

        if self.n_records == 0 {
            self.first_counter = counter;
        }
        let rec = &mut self.records[self.n_records];
        let read = i2c
            .write_read(mma8451q::ADDRESS, &[mma8451q::OUT_X_MSB], &mut rec.accel)
            .and_then(|()| {
                i2c.write_read(itg3200::ADDRESS, &[itg3200::GYRO_XOUT_H], &mut rec.gyro)
            });
        if let Err(e) = read {
            self.n_records = 0;
            return Err(SampleError::I2c(e));
        }
        self.n_records += 1;

        // AUX: post the mag command on phase 0, collect one sample later
        if self.aux_phase == 0 {
            self.mag_posted = i2c.write(hmc6343::ADDRESS, &[hmc6343::POST_MAG]).is_ok();
        } else if self.aux_phase == 1 {
            let mut aux = self.read_aux(i2c, adc);
            aux.counter = counter;
            if !self.mag_posted {
                aux.flags &= !AuxPayload::FLAG_MAG_VALID;
                aux.mag = [0; 6];
            }
            // sent right after the IMU packet that holds sample `counter`, so a receiver never
            // sees an AUX reading before the sample row it belongs to
            self.pending_aux = Some(aux);
        }
        self.aux_phase += 1;
        if self.aux_phase == self.aux_interval {
            self.aux_phase = 0;
        }

        if self.n_records == self.records.len() {
            self.n_records = 0;
            let imu = ImuPayload {
                first_counter: self.first_counter,
                samples: self.records,
            };
            self.send(radio, Payload::Imu(imu))?;
            out.packets_sent += 1;
            if let Some(aux) = self.pending_aux.take() {
                self.send(radio, Payload::Aux(aux))?;
                out.packets_sent += 1;
            }
        }
        Ok(out)
    }

    /// The firmware main loop on the MCU: sleep until each sample tick, sample, repeat.
    /// Hardware errors of one sample are dropped (see the module doc for how they show).
    pub fn run<I: I2c, R: Radio, T: TemperatureAdc, S: SampleTimer>(
        mut self,
        i2c: &mut I,
        radio: &mut R,
        adc: &mut T,
        timer: &mut S,
    ) -> ! {
        loop {
            timer.wait_until(self.next_sample_tick());
            let _ = self.sample(i2c, radio, adc);
        }
    }
}
