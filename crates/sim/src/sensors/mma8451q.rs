//! Freescale MMA8451Q accelerometer register model (protocol-facts §1).

use embedded_hal::i2c::{ErrorType, I2c, Operation};
use nalgebra::Vector3;
use rand_chacha::ChaCha8Rng;

use super::{G0, I2cError, NACK_ADDR, Stimulus, quantise};
use crate::errors::{CompiledErrors, InertialErrors};
use crate::noise::AxisNoiseState;

/// 7-bit I2C address with SA0 = 0.
pub const ADDRESS: u8 = 0x1C;
/// STATUS register.
pub const STATUS: u8 = 0x00;
/// First output register (X MSB).
pub const OUT_X_MSB: u8 = 0x01;
/// WHO_AM_I register.
pub const WHO_AM_I: u8 = 0x0D;
/// WHO_AM_I value.
pub const WHO_AM_I_VALUE: u8 = 0x1A;
/// XYZ_DATA_CFG register (full scale).
pub const XYZ_DATA_CFG: u8 = 0x0E;
/// CTRL_REG1 (ACTIVE, F_READ, LNOISE, DR).
pub const CTRL_REG1: u8 = 0x2A;
/// CTRL_REG2 (RST, MODS).
pub const CTRL_REG2: u8 = 0x2B;
/// OFF_X (user offset, then OFF_Y, OFF_Z).
pub const OFF_X: u8 = 0x2F;
const NREG: usize = 0x32;

/// Register-level MMA8451Q with its unit's error model.
#[derive(Clone, Debug)]
pub struct Mma8451q {
    regs: [u8; NREG],
    ptr: u8,
    errors: InertialErrors,
    model: CompiledErrors,
    noise: [AxisNoiseState; 3],
    rng: ChaCha8Rng,
    stimulus: Stimulus,
    samples: u64,
}

impl Mma8451q {
    /// A powered-up device (registers at reset values) for one unit whose output is read every
    /// `dt` seconds (sets the discrete noise variance), with its own noise stream.
    pub fn new(errors: InertialErrors, dt: f64, mut rng: ChaCha8Rng) -> Self {
        let noise = [0, 1, 2].map(|i| AxisNoiseState::new(&errors.noise[i], dt, &mut rng));
        let mut s = Self {
            regs: [0; NREG],
            ptr: 0,
            model: CompiledErrors::new(&errors),
            errors,
            noise,
            rng,
            stimulus: Stimulus::default(),
            samples: 0,
        };
        s.reset();
        s
    }

    fn reset(&mut self) {
        self.regs = [0; NREG];
        self.regs[WHO_AM_I as usize] = WHO_AM_I_VALUE;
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

    /// Number of output samples computed so far.
    pub fn samples(&self) -> u64 {
        self.samples
    }

    /// Counts per g for the configured full scale (XYZ_DATA_CFG FS bits).
    pub fn counts_per_g(&self) -> f64 {
        match self.regs[XYZ_DATA_CFG as usize] & 0x03 {
            0 => 4096.0,
            1 => 2048.0,
            _ => 1024.0,
        }
    }

    fn active(&self) -> bool {
        self.regs[CTRL_REG1 as usize] & 0x01 != 0
    }

    /// Encode a 14-bit count into the left-justified big-endian register pair.
    pub fn encode(count: i32) -> [u8; 2] {
        ((count.clamp(-8192, 8191) as i16) << 2).to_be_bytes()
    }

    /// The 14-bit counts for specific force `a` (m/s², sensor axes) with no error model.
    pub fn ideal_counts(&self, a: &Vector3<f64>) -> [i32; 3] {
        let k = self.counts_per_g() / G0;
        [0, 1, 2].map(|i| quantise(a[i] * k, -8192, 8191))
    }

    /// Compute one measurement into OUT_X_MSB..OUT_Z_LSB.
    fn convert(&mut self) {
        if !self.active() {
            return;
        }
        self.samples += 1;
        let s = &self.stimulus;
        let a = self.model.apply(&s.f_b, &Vector3::zeros(), s.temp_c);
        let k = self.counts_per_g() / G0;
        // user offset registers: 2 mg per LSB [U, datasheet]
        let off_counts = 2e-3 * self.counts_per_g();
        for i in 0..3 {
            let v = a[i] + self.noise[i].next(&mut self.rng);
            let off = self.regs[OFF_X as usize + i] as i8 as f64 * off_counts;
            let b = Self::encode(quantise(v * k + off, -8192, 8191));
            self.regs[OUT_X_MSB as usize + 2 * i] = b[0];
            self.regs[OUT_X_MSB as usize + 2 * i + 1] = b[1];
        }
        self.regs[STATUS as usize] = 0x0F;
    }

    fn write_reg(&mut self, reg: u8, v: u8) {
        let r = reg as usize;
        if r >= NREG || (STATUS..=0x06).contains(&reg) || reg == WHO_AM_I {
            return; // read-only
        }
        if reg == CTRL_REG2 && v & 0x40 != 0 {
            // software reset: registers back to defaults; RST self-clears
            self.reset();
            return;
        }
        if self.active() && reg != CTRL_REG1 {
            return; // configuration only in standby (datasheet)
        }
        self.regs[r] = v;
    }

    fn read(&mut self, buf: &mut [u8]) {
        if (STATUS..=0x06).contains(&self.ptr) {
            self.convert();
        }
        for b in buf.iter_mut() {
            *b = self.regs.get(self.ptr as usize).copied().unwrap_or(0);
            if self.ptr == STATUS {
                self.regs[STATUS as usize] = 0; // reading clears ZYXDR once data is read
            }
            self.ptr = self.ptr.wrapping_add(1);
        }
    }
}

impl ErrorType for Mma8451q {
    type Error = I2cError;
}

impl I2c for Mma8451q {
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
