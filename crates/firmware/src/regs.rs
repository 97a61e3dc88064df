//! Register addresses and the values the firmware writes (protocol-facts §1–3, §5b).

/// MMA8451Q accelerometer.
pub mod mma8451q {
    /// 7-bit I2C address (SA0 = 0).
    pub const ADDRESS: u8 = 0x1C;
    /// First output register; 6 bytes X, Y, Z MSB/LSB.
    pub const OUT_X_MSB: u8 = 0x01;
    /// WHO_AM_I.
    pub const WHO_AM_I: u8 = 0x0D;
    /// Expected WHO_AM_I value.
    pub const WHO_AM_I_VALUE: u8 = 0x1A;
    /// XYZ_DATA_CFG (full scale).
    pub const XYZ_DATA_CFG: u8 = 0x0E;
    /// CTRL_REG1.
    pub const CTRL_REG1: u8 = 0x2A;
    /// CTRL_REG2.
    pub const CTRL_REG2: u8 = 0x2B;
    /// CTRL_REG2 software reset bit.
    pub const CTRL_REG2_RST: u8 = 0x40;
    /// XYZ_DATA_CFG value for ±4 g.
    pub const FS_4G: u8 = 0x01;
    /// CTRL_REG2 MODS = 10, high resolution.
    pub const MODS_HIGH_RES: u8 = 0x02;
    /// CTRL_REG1: DR = 000 (800 Hz), LNOISE (allowed up to ±4 g), ACTIVE.
    pub const CTRL1_800HZ_LNOISE_ACTIVE: u8 = 0x05;
}

/// ITG-3200 gyroscope.
pub mod itg3200 {
    /// 7-bit I2C address (AD0 = 0).
    pub const ADDRESS: u8 = 0x68;
    /// WHO_AM_I (bits 6:1 = 0x34).
    pub const WHO_AM_I: u8 = 0x00;
    /// SMPLRT_DIV.
    pub const SMPLRT_DIV: u8 = 0x15;
    /// DLPF_FS.
    pub const DLPF_FS: u8 = 0x16;
    /// TEMP_OUT_H.
    pub const TEMP_OUT_H: u8 = 0x1B;
    /// GYRO_XOUT_H; 6 bytes X, Y, Z H/L.
    pub const GYRO_XOUT_H: u8 = 0x1D;
    /// PWR_MGM.
    pub const PWR_MGM: u8 = 0x3E;
    /// PWR_MGM H_RESET.
    pub const H_RESET: u8 = 0x80;
    /// PWR_MGM CLK_SEL = 1: PLL with the X gyro reference (more stable than the internal
    /// oscillator; an "internal clock source" for this gyro means its own PLL).
    pub const CLK_PLL_X: u8 = 0x01;
    /// DLPF_FS: FS_SEL = 3 (±2000 °/s), DLPF_CFG = 1 (188 Hz, 1 kHz internal sampling).
    pub const FS_2000_DLPF_188: u8 = 0x19;
}

/// HMC6343 compass.
pub mod hmc6343 {
    /// 7-bit I2C address (0x32 write / 0x33 read).
    pub const ADDRESS: u8 = 0x19;
    /// Post magnetometer data.
    pub const POST_MAG: u8 = 0x45;
    /// Write EEPROM: command, address, value.
    pub const WRITE_EEPROM: u8 = 0xF1;
    /// EEPROM OP mode register 2.
    pub const EEPROM_OM2: u8 = 0x05;
    /// OM2 measurement rate 10 Hz.
    pub const OM2_10HZ: u8 = 0x02;
}
