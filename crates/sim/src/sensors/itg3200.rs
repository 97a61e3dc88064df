//! InvenSense ITG-3200 gyroscope register model (protocol-facts §2).

use embedded_hal::i2c::{ErrorType, I2c, Operation};
use rand_chacha::ChaCha8Rng;

use super::{I2cError, NACK_ADDR, Stimulus, quantise};
use crate::errors::{CompiledErrors, InertialErrors};
use crate::noise::AxisNoiseState;

/// 7-bit I2C address with AD0 = 0.
pub const ADDRESS: u8 = 0x68;
/// WHO_AM_I register (bits 6:1 = 0x34).
pub const WHO_AM_I: u8 = 0x00;
/// SMPLRT_DIV register.
pub const SMPLRT_DIV: u8 = 0x15;
/// DLPF_FS register (FS_SEL bits 4:3, DLPF_CFG bits 2:0).
pub const DLPF_FS: u8 = 0x16;
/// INT_CFG register.
pub const INT_CFG: u8 = 0x17;
/// INT_STATUS register.
pub const INT_STATUS: u8 = 0x1A;
/// TEMP_OUT_H register.
pub const TEMP_OUT_H: u8 = 0x1B;
/// GYRO_XOUT_H register.
pub const GYRO_XOUT_H: u8 = 0x1D;
/// Last output register (GYRO_ZOUT_L).
pub const GYRO_ZOUT_L: u8 = 0x22;
/// PWR_MGM register.
pub const PWR_MGM: u8 = 0x3E;
/// Sensitivity, LSB per °/s, with FS_SEL = 3.
pub const LSB_PER_DPS: f64 = 14.375;
/// Temperature sensitivity, LSB/°C.
pub const TEMP_LSB_PER_C: f64 = 280.0;
/// Temperature code offset: T[°C] = (raw + 23000)/280.
pub const TEMP_OFFSET_LSB: f64 = 23000.0;
const NREG: usize = 0x3F;

/// Register-level ITG-3200 with its unit's error model.
#[derive(Clone, Debug)]
pub struct Itg3200 {
    regs: [u8; NREG],
    ptr: u8,
    errors: InertialErrors,
    model: CompiledErrors,
    noise: [AxisNoiseState; 3],
    rng: ChaCha8Rng,
    stimulus: Stimulus,
    die_temp_error_c: f64,
    samples: u64,
}

impl Itg3200 {
    /// A powered-up device for one unit read every `dt` seconds. `die_temp_error_c` is the unit's
    /// temperature-sensor offset (the datasheet allows ±1 °C linearity).
    pub fn new(
        errors: InertialErrors,
        dt: f64,
        die_temp_error_c: f64,
        mut rng: ChaCha8Rng,
    ) -> Self {
        let noise = [0, 1, 2].map(|i| AxisNoiseState::new(&errors.noise[i], dt, &mut rng));
        let mut s = Self {
            regs: [0; NREG],
            ptr: 0,
            model: CompiledErrors::new(&errors),
            errors,
            noise,
            rng,
            stimulus: Stimulus::default(),
            die_temp_error_c,
            samples: 0,
        };
        s.reset();
        s
    }

    fn reset(&mut self) {
        self.regs = [0; NREG];
        self.regs[WHO_AM_I as usize] = ADDRESS;
    }

    /// Register value without side effects (for tests and inspection).
    pub fn register(&self, addr: u8) -> u8 {
        self.regs.get(addr as usize).copied().unwrap_or(0)
    }

    /// Set the true input for the next reads.
    pub fn set_stimulus(&mut self, s: &Stimulus) {
        self.stimulus = *s;
    }

    /// The unit's true error parameters.
    pub fn errors(&self) -> &InertialErrors {
        &self.errors
    }

    /// Number of gyro samples computed so far.
    pub fn samples(&self) -> u64 {
        self.samples
    }

    /// Temperature code for a die temperature, °C (saturating i16).
    pub fn temp_code(t_c: f64) -> i16 {
        quantise(t_c * TEMP_LSB_PER_C - TEMP_OFFSET_LSB, -32768, 32767) as i16
    }

    /// Gyro code for a rate, rad/s (saturating i16).
    pub fn rate_code(w: f64) -> i16 {
        quantise(w.to_degrees() * LSB_PER_DPS, -32768, 32767) as i16
    }

    fn sleeping(&self) -> bool {
        self.regs[PWR_MGM as usize] & 0x40 != 0
    }

    fn convert_temp(&mut self) {
        let c = Self::temp_code(self.stimulus.temp_c + self.die_temp_error_c).to_be_bytes();
        self.regs[TEMP_OUT_H as usize..TEMP_OUT_H as usize + 2].copy_from_slice(&c);
    }

    fn convert_gyro(&mut self) {
        self.samples += 1;
        let s = &self.stimulus;
        let w = self.model.apply(&s.omega_b, &s.f_b, s.temp_c);
        for i in 0..3 {
            let v = w[i] + self.noise[i].next(&mut self.rng);
            let c = Self::rate_code(v).to_be_bytes();
            let r = GYRO_XOUT_H as usize + 2 * i;
            self.regs[r..r + 2].copy_from_slice(&c);
        }
        self.regs[INT_STATUS as usize] |= 0x01;
    }

    fn write_reg(&mut self, reg: u8, v: u8) {
        match reg {
            SMPLRT_DIV | DLPF_FS | INT_CFG => self.regs[reg as usize] = v,
            PWR_MGM => {
                if v & 0x80 != 0 {
                    self.reset(); // H_RESET self-clears
                } else {
                    self.regs[PWR_MGM as usize] = v;
                    if v & 0x07 != 0 {
                        self.regs[INT_STATUS as usize] |= 0x04; // PLL ready
                    }
                }
            }
            _ => {} // read-only or reserved
        }
    }

    fn read(&mut self, buf: &mut [u8]) {
        let start = self.ptr as usize;
        let end = start + buf.len(); // exclusive
        // a burst sees one consistent snapshot of the data registers (shadow registers)
        if !self.sleeping() {
            if start <= TEMP_OUT_H as usize + 1 && end > TEMP_OUT_H as usize {
                self.convert_temp();
            }
            if start <= GYRO_ZOUT_L as usize && end > GYRO_XOUT_H as usize {
                self.convert_gyro();
            }
        }
        for b in buf.iter_mut() {
            *b = self.regs.get(self.ptr as usize).copied().unwrap_or(0);
            if self.ptr == INT_STATUS {
                self.regs[INT_STATUS as usize] &= !0x01;
            }
            self.ptr = self.ptr.wrapping_add(1);
        }
    }
}

impl ErrorType for Itg3200 {
    type Error = I2cError;
}

impl I2c for Itg3200 {
    fn transaction(&mut self, address: u8, ops: &mut [Operation<'_>]) -> Result<(), I2cError> {
        if address != ADDRESS {
            return Err(NACK_ADDR);
        }
        for op in ops.iter_mut() {
            match op {
                Operation::Write(bytes) => {
                    if let Some((&reg, data)) = bytes.split_first() {
                        self.ptr = reg;
                        for &v in data {
                            self.write_reg(self.ptr, v);
                            self.ptr = self.ptr.wrapping_add(1);
                        }
                    }
                }
                Operation::Read(buf) => self.read(buf),
            }
        }
        Ok(())
    }
}
