//! Honeywell HMC6343 compass register/command model (protocol-facts §3) with hard and soft iron.
//!
//! The device answers the last command: a "Post Mag" (0x45) latches the current field, and a read
//! at least 1 ms later returns it; a read sooner returns the previous answer (like the real part,
//! which is still busy). Field model: `M = S_m (M' + B_m) + n`, eq. 9, in µT before quantisation.

use embedded_hal::i2c::{ErrorType, I2c, Operation};
use nalgebra::{Matrix3, Vector3};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

use super::{I2cError, NACK_ADDR, NACK_DATA, Stimulus, quantise};

/// 7-bit I2C address (0x32/0x33 in 8-bit form).
pub const ADDRESS: u8 = 0x19;
/// Command: post accelerometer data.
pub const CMD_POST_ACCEL: u8 = 0x40;
/// Command: post magnetometer data.
pub const CMD_POST_MAG: u8 = 0x45;
/// Command: post heading.
pub const CMD_POST_HEADING: u8 = 0x50;
/// Command: post OP mode register 1.
pub const CMD_POST_OPMODE1: u8 = 0x65;
/// Command: read EEPROM (followed by the address).
pub const CMD_READ_EEPROM: u8 = 0xE1;
/// Command: write EEPROM (followed by address and data).
pub const CMD_WRITE_EEPROM: u8 = 0xF1;
/// EEPROM address of OP mode register 2 (measurement rate bits 1:0).
pub const EEPROM_OM2: u8 = 0x05;
/// Counts per µT (paper: ±1 Gs over 12 bits, 2048 LSB/Gs).
pub const LSB_PER_UT: f64 = firmware_proto::nominal::MAG_LSB_PER_GAUSS / 100.0;

/// True magnetometer errors of one unit.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MagErrors {
    /// Hard-iron offset B_m, µT.
    pub hard_iron_ut: [f64; 3],
    /// Soft-iron/scale/misalignment matrix S_m (rows = output axes).
    pub soft_iron: [[f64; 3]; 3],
    /// White noise per sample, µT (1σ).
    pub noise_ut: f64,
}

impl MagErrors {
    /// A perfect magnetometer.
    pub fn ideal() -> Self {
        Self {
            hard_iron_ut: [0.0; 3],
            soft_iron: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            noise_ut: 0.0,
        }
    }

    /// S_m as a matrix.
    pub fn s_matrix(&self) -> Matrix3<f64> {
        Matrix3::from_fn(|r, c| self.soft_iron[r][c])
    }
}

/// Per-unit spread of the magnetometer errors.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MagSpread {
    /// 1σ of each hard-iron component, µT.
    pub hard_iron_sigma_ut: f64,
    /// 1σ of the diagonal scale error of S_m (fraction).
    pub scale_sigma: f64,
    /// 1σ of each off-diagonal element of S_m (symmetric soft iron), dimensionless.
    pub cross_sigma: f64,
    /// White noise per sample, µT (1σ).
    pub noise_ut: f64,
}

impl Default for MagSpread {
    fn default() -> Self {
        Self {
            hard_iron_sigma_ut: 5.0,
            scale_sigma: 0.03,
            cross_sigma: 0.01,
            noise_ut: 0.2,
        }
    }
}

impl MagSpread {
    /// Draw one unit (symmetric soft-iron matrix, as a physical soft-iron tensor is).
    pub fn draw<R: Rng>(&self, rng: &mut R) -> MagErrors {
        let mut n = || rng.sample::<f64, _>(StandardNormal);
        let hard_iron_ut = [0; 3].map(|_| self.hard_iron_sigma_ut * n());
        let mut s = [[0.0; 3]; 3];
        for (i, row) in s.iter_mut().enumerate() {
            row[i] = 1.0 + self.scale_sigma * n();
        }
        for (r, c) in [(0, 1), (0, 2), (1, 2)] {
            let v = self.cross_sigma * n();
            s[r][c] = v;
            s[c][r] = v;
        }
        MagErrors {
            hard_iron_ut,
            soft_iron: s,
            noise_ut: self.noise_ut,
        }
    }
}

/// Command-level HMC6343.
#[derive(Clone, Debug)]
pub struct Hmc6343 {
    errors: MagErrors,
    s: Matrix3<f64>,
    rng: ChaCha8Rng,
    stimulus: Stimulus,
    eeprom: [u8; 0x20],
    response: [u8; 6],
    pending: [u8; 6],
    pending_len: usize,
    response_len: usize,
    ready_at: f64,
    samples: u64,
}

impl Hmc6343 {
    /// A powered-up device (EEPROM defaults: OM1 0x11, 5 Hz).
    pub fn new(errors: MagErrors, rng: ChaCha8Rng) -> Self {
        let mut eeprom = [0u8; 0x20];
        eeprom[0x00] = ADDRESS << 1;
        eeprom[0x04] = 0x11;
        eeprom[EEPROM_OM2 as usize] = 0x01;
        let s = errors.s_matrix();
        Self {
            errors,
            s,
            rng,
            stimulus: Stimulus::default(),
            eeprom,
            response: [0; 6],
            pending: [0; 6],
            pending_len: 0,
            response_len: 0,
            ready_at: f64::NEG_INFINITY,
            samples: 0,
        }
    }

    /// EEPROM byte (for tests and inspection).
    pub fn eeprom(&self, addr: u8) -> u8 {
        self.eeprom.get(addr as usize).copied().unwrap_or(0)
    }

    /// Set the true input.
    pub fn set_stimulus(&mut self, s: &Stimulus) {
        self.stimulus = *s;
    }

    /// The unit's true errors.
    pub fn errors(&self) -> &MagErrors {
        &self.errors
    }

    /// Configured measurement rate from EEPROM OM2, Hz.
    pub fn rate_hz(&self) -> f64 {
        match self.eeprom[EEPROM_OM2 as usize] & 0x03 {
            0 => 1.0,
            1 => 5.0,
            _ => 10.0,
        }
    }

    /// Number of field measurements latched.
    pub fn samples(&self) -> u64 {
        self.samples
    }

    /// Code of one axis for a field value, µT (12-bit signed, saturating).
    pub fn field_code(ut: f64) -> i16 {
        quantise(ut * LSB_PER_UT, -2048, 2047) as i16
    }

    fn post(&mut self, bytes: [u8; 6], len: usize, delay_s: f64) {
        self.pending = bytes;
        self.pending_len = len;
        self.ready_at = self.stimulus.t + delay_s;
    }

    fn command(&mut self, cmd: &[u8]) -> Result<(), I2cError> {
        match cmd {
            [CMD_POST_MAG] => {
                self.samples += 1;
                let m = self.s * (self.stimulus.m_b + Vector3::from(self.errors.hard_iron_ut));
                let mut out = [0u8; 6];
                for i in 0..3 {
                    let v = m[i] + self.errors.noise_ut * self.rng.sample::<f64, _>(StandardNormal);
                    out[2 * i..2 * i + 2].copy_from_slice(&Self::field_code(v).to_be_bytes());
                }
                self.post(out, 6, 1e-3);
            }
            [CMD_POST_OPMODE1] => self.post([self.eeprom[0x04], 0, 0, 0, 0, 0], 1, 1e-3),
            [CMD_READ_EEPROM, a] => {
                let v = *self.eeprom.get(*a as usize).ok_or(NACK_DATA)?;
                self.post([v, 0, 0, 0, 0, 0], 1, 10e-3);
            }
            [CMD_WRITE_EEPROM, a, d] => {
                let slot = self.eeprom.get_mut(*a as usize).ok_or(NACK_DATA)?;
                *slot = *d;
                self.ready_at = self.stimulus.t + 10e-3;
            }
            // accel/heading/tilt posts, run/standby/sleep/reset and calibration modes are
            // accepted; their answers are not modelled (the firmware does not use them)
            [
                CMD_POST_ACCEL | CMD_POST_HEADING | 0x55 | 0x71..=0x76 | 0x7E | 0x7F | 0x82..=0x84,
            ] => self.post([0; 6], 6, 1e-3),
            _ => return Err(NACK_DATA),
        }
        Ok(())
    }

    fn read(&mut self, buf: &mut [u8]) {
        if self.pending_len > 0 && self.stimulus.t >= self.ready_at {
            self.response = self.pending;
            self.response_len = self.pending_len;
            self.pending_len = 0;
        }
        for (i, b) in buf.iter_mut().enumerate() {
            *b = if i < self.response_len {
                self.response[i]
            } else {
                0
            };
        }
    }
}

impl ErrorType for Hmc6343 {
    type Error = I2cError;
}

impl I2c for Hmc6343 {
    fn transaction(&mut self, address: u8, ops: &mut [Operation<'_>]) -> Result<(), I2cError> {
        if address != ADDRESS {
            return Err(NACK_ADDR);
        }
        for op in ops.iter_mut() {
            match op {
                Operation::Write(bytes) => self.command(bytes)?,
                Operation::Read(buf) => self.read(buf),
            }
        }
        Ok(())
    }
}
