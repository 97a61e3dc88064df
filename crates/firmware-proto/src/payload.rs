//! Payloads of the three packet types, in wire representation (register bytes as read).
//!
//! All multi-byte protocol fields are little-endian; sensor words are kept exactly as the
//! sensors' registers deliver them (big-endian) so the firmware copies them without
//! touching them. Each payload has a fixed size, so `from_bytes` cannot fail.

/// Samples per IMU packet.
pub const RECORDS_PER_IMU_PACKET: usize = 4;
/// Bytes of one IMU record: accelerometer 6 + gyroscope 6.
pub const IMU_RECORD_LEN: usize = 12;
/// IMU payload bytes: `u16` sample counter + 4 records.
pub const IMU_PAYLOAD_LEN: usize = 2 + RECORDS_PER_IMU_PACKET * IMU_RECORD_LEN;
/// AUX payload bytes.
pub const AUX_PAYLOAD_LEN: usize = 13;
/// INFO payload bytes.
pub const INFO_PAYLOAD_LEN: usize = 20;

fn le16(b: &[u8], at: usize) -> u16 {
    u16::from_le_bytes([b[at], b[at + 1]])
}
fn le32(b: &[u8], at: usize) -> u32 {
    u32::from_le_bytes([b[at], b[at + 1], b[at + 2], b[at + 3]])
}
fn be_words(b: &[u8; 6]) -> [i16; 3] {
    [
        i16::from_be_bytes([b[0], b[1]]),
        i16::from_be_bytes([b[2], b[3]]),
        i16::from_be_bytes([b[4], b[5]]),
    ]
}

/// One sample's sensor registers, exactly as read over I²C.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct ImuSample {
    /// MMA8451Q OUT_X_MSB..OUT_Z_LSB (0x01..0x06): three big-endian 14-bit left-justified words.
    pub accel: [u8; 6],
    /// ITG-3200 GYRO_XOUT_H..GYRO_ZOUT_L (0x1D..0x22): three big-endian `i16`.
    pub gyro: [u8; 6],
}

impl ImuSample {
    /// The register bytes the sensors would deliver for these counts.
    ///
    /// `accel_raw` are 14-bit accelerometer counts (−8192..=8191; values outside wrap to
    /// 14 bits), `gyro_raw` the gyroscope counts.
    pub fn from_raw(accel_raw: [i16; 3], gyro_raw: [i16; 3]) -> Self {
        let mut s = Self::default();
        for axis in 0..3 {
            // Left-justify: the MMA8451Q puts bits 13..0 into bits 15..2, bits 1..0 read 0.
            let a = accel_raw[axis].wrapping_shl(2).to_be_bytes();
            s.accel[2 * axis..2 * axis + 2].copy_from_slice(&a);
            s.gyro[2 * axis..2 * axis + 2].copy_from_slice(&gyro_raw[axis].to_be_bytes());
        }
        s
    }

    /// Accelerometer counts X, Y, Z, 14-bit sign-extended (−8192..=8191).
    pub fn accel_raw(&self) -> [i16; 3] {
        be_words(&self.accel).map(|w| w >> 2)
    }

    /// Gyroscope counts X, Y, Z (14.375 LSB per °/s at FS_SEL = 3).
    pub fn gyro_raw(&self) -> [i16; 3] {
        be_words(&self.gyro)
    }
}

/// One IMU sample with its sample counter, in sensor counts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct ImuRecord {
    /// Sample counter (640 Hz, wraps at 2^16 after 102.4 s).
    pub counter: u16,
    /// Accelerometer counts X, Y, Z, 14-bit sign-extended (see [`crate::nominal`] for m/s²).
    pub accel_raw: [i16; 3],
    /// Gyroscope counts X, Y, Z (see [`crate::nominal`] for rad/s).
    pub gyro_raw: [i16; 3],
}

/// IMU packet payload (type 1): 4 consecutive samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct ImuPayload {
    /// Sample counter of `samples[0]`; sample k has `first_counter + k` (mod 2^16).
    pub first_counter: u16,
    /// The samples' register bytes, oldest first.
    pub samples: [ImuSample; RECORDS_PER_IMU_PACKET],
}

impl ImuPayload {
    /// Parses the 50 payload bytes.
    pub fn from_bytes(b: &[u8; IMU_PAYLOAD_LEN]) -> Self {
        let mut p = Self {
            first_counter: le16(b, 0),
            ..Self::default()
        };
        for (k, s) in p.samples.iter_mut().enumerate() {
            let at = 2 + k * IMU_RECORD_LEN;
            s.accel.copy_from_slice(&b[at..at + 6]);
            s.gyro.copy_from_slice(&b[at + 6..at + 12]);
        }
        p
    }

    /// Writes the 50 payload bytes.
    pub fn write_bytes(&self, b: &mut [u8; IMU_PAYLOAD_LEN]) {
        b[0..2].copy_from_slice(&self.first_counter.to_le_bytes());
        for (k, s) in self.samples.iter().enumerate() {
            let at = 2 + k * IMU_RECORD_LEN;
            b[at..at + 6].copy_from_slice(&s.accel);
            b[at + 6..at + 12].copy_from_slice(&s.gyro);
        }
    }

    /// The samples as counts with their sample counters.
    pub fn records(&self) -> [ImuRecord; RECORDS_PER_IMU_PACKET] {
        let mut out = [ImuRecord::default(); RECORDS_PER_IMU_PACKET];
        for (k, (r, s)) in out.iter_mut().zip(&self.samples).enumerate() {
            *r = ImuRecord {
                // k < 4, so the cast is exact.
                counter: self.first_counter.wrapping_add(k as u16),
                accel_raw: s.accel_raw(),
                gyro_raw: s.gyro_raw(),
            };
        }
        out
    }
}

/// AUX packet payload (type 2), 10 Hz: magnetometer and both temperatures.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct AuxPayload {
    /// Sample counter at the magnetometer read (same clock as [`ImuRecord::counter`]).
    pub counter: u16,
    /// Bit 0 [`AuxPayload::FLAG_MAG_VALID`], bit 1 [`AuxPayload::FLAG_TEMPS_VALID`]; the
    /// other bits are reserved (sent as 0, kept as received).
    pub flags: u8,
    /// HMC6343 answer to command 0x45: MxMSB MxLSB MyMSB MyLSB MzMSB MzLSB.
    pub mag: [u8; 6],
    /// ITG-3200 TEMP_OUT_H, TEMP_OUT_L as read (big-endian `i16`).
    pub gyro_temp: [u8; 2],
    /// CC430 ADC12 reading of the temperature diode, 12-bit counts (1.5 V reference).
    pub mcu_temp_adc: u16,
}

impl AuxPayload {
    /// `flags` bit: `mag` holds a fresh reading.
    pub const FLAG_MAG_VALID: u8 = 0x01;
    /// `flags` bit: `gyro_temp` and `mcu_temp_adc` hold fresh readings.
    pub const FLAG_TEMPS_VALID: u8 = 0x02;

    /// Parses the 13 payload bytes.
    pub fn from_bytes(b: &[u8; AUX_PAYLOAD_LEN]) -> Self {
        let mut p = Self {
            counter: le16(b, 0),
            flags: b[2],
            mcu_temp_adc: le16(b, 11),
            ..Self::default()
        };
        p.mag.copy_from_slice(&b[3..9]);
        p.gyro_temp.copy_from_slice(&b[9..11]);
        p
    }

    /// Writes the 13 payload bytes.
    pub fn write_bytes(&self, b: &mut [u8; AUX_PAYLOAD_LEN]) {
        b[0..2].copy_from_slice(&self.counter.to_le_bytes());
        b[2] = self.flags;
        b[3..9].copy_from_slice(&self.mag);
        b[9..11].copy_from_slice(&self.gyro_temp);
        b[11..13].copy_from_slice(&self.mcu_temp_adc.to_le_bytes());
    }

    /// The payload the firmware sends for these counts: `mag_raw` the magnetometer counts X, Y,
    /// Z, `temps` the ITG-3200 temperature counts and the CC430 ADC12 reading; each `None`
    /// clears its valid flag and sends zeros.
    pub fn from_raw(counter: u16, mag_raw: Option<[i16; 3]>, temps: Option<(i16, u16)>) -> Self {
        let mut p = Self {
            counter,
            ..Self::default()
        };
        if let Some(m) = mag_raw {
            p.flags |= Self::FLAG_MAG_VALID;
            for (axis, w) in m.iter().enumerate() {
                p.mag[2 * axis..2 * axis + 2].copy_from_slice(&w.to_be_bytes());
            }
        }
        if let Some((gyro_temp, adc)) = temps {
            p.flags |= Self::FLAG_TEMPS_VALID;
            p.gyro_temp = gyro_temp.to_be_bytes();
            p.mcu_temp_adc = adc;
        }
        p
    }

    /// Whether `mag` is valid.
    pub fn mag_valid(&self) -> bool {
        self.flags & Self::FLAG_MAG_VALID != 0
    }

    /// Whether both temperatures are valid.
    pub fn temps_valid(&self) -> bool {
        self.flags & Self::FLAG_TEMPS_VALID != 0
    }

    /// Magnetometer counts X, Y, Z (big-endian `i16`; ±1 Gs spans −2048..=2047).
    pub fn mag_raw(&self) -> [i16; 3] {
        be_words(&self.mag)
    }

    /// ITG-3200 temperature counts (see [`crate::nominal::gyro_temp_c`]).
    pub fn gyro_temp_raw(&self) -> i16 {
        i16::from_be_bytes(self.gyro_temp)
    }
}

/// INFO packet payload (type 3), 1 Hz: configuration and calibration constants.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct InfoPayload {
    /// Firmware version (opaque number chosen by the firmware).
    pub firmware_version: u16,
    /// MMA8451Q XYZ_DATA_CFG as written (FS bits 1..0 give the range).
    pub accel_xyz_data_cfg: u8,
    /// ITG-3200 DLPF_FS as written (FS_SEL bits 4..3, DLPF_CFG bits 2..0).
    pub gyro_dlpf_fs: u8,
    /// Nominal sample rate, Hz (640).
    pub sample_rate_hz: u16,
    /// Frequency of the clock the sample timer runs on, Hz (32768, the ACLK crystal).
    pub sample_clock_hz: u32,
    /// Sample timer period in clock ticks × 256 (51.2 ticks = 13107).
    pub sample_period_ticks_x256: u16,
    /// CC430 TLV `CAL_ADC_15T30`: ADC12 counts at 30 °C, 1.5 V reference.
    pub cal_adc_15t30: u16,
    /// CC430 TLV `CAL_ADC_15T85`: ADC12 counts at 85 °C, 1.5 V reference.
    pub cal_adc_15t85: u16,
    /// Time since reset in sample-clock ticks (wraps at 2^32).
    pub uptime_ticks: u32,
}

impl InfoPayload {
    /// Parses the 20 payload bytes.
    pub fn from_bytes(b: &[u8; INFO_PAYLOAD_LEN]) -> Self {
        Self {
            firmware_version: le16(b, 0),
            accel_xyz_data_cfg: b[2],
            gyro_dlpf_fs: b[3],
            sample_rate_hz: le16(b, 4),
            sample_clock_hz: le32(b, 6),
            sample_period_ticks_x256: le16(b, 10),
            cal_adc_15t30: le16(b, 12),
            cal_adc_15t85: le16(b, 14),
            uptime_ticks: le32(b, 16),
        }
    }

    /// Writes the 20 payload bytes.
    pub fn write_bytes(&self, b: &mut [u8; INFO_PAYLOAD_LEN]) {
        b[0..2].copy_from_slice(&self.firmware_version.to_le_bytes());
        b[2] = self.accel_xyz_data_cfg;
        b[3] = self.gyro_dlpf_fs;
        b[4..6].copy_from_slice(&self.sample_rate_hz.to_le_bytes());
        b[6..10].copy_from_slice(&self.sample_clock_hz.to_le_bytes());
        b[10..12].copy_from_slice(&self.sample_period_ticks_x256.to_le_bytes());
        b[12..14].copy_from_slice(&self.cal_adc_15t30.to_le_bytes());
        b[14..16].copy_from_slice(&self.cal_adc_15t85.to_le_bytes());
        b[16..20].copy_from_slice(&self.uptime_ticks.to_le_bytes());
    }

    /// Sample timer period, s, as the firmware programmed it (`None` if the clock is 0 Hz).
    pub fn sample_period_s(&self) -> Option<f64> {
        if self.sample_clock_hz == 0 {
            return None;
        }
        Some(f64::from(self.sample_period_ticks_x256) / 256.0 / f64::from(self.sample_clock_hz))
    }

    /// Uptime, s (`None` if the clock is 0 Hz).
    pub fn uptime_s(&self) -> Option<f64> {
        if self.sample_clock_hz == 0 {
            return None;
        }
        Some(f64::from(self.uptime_ticks) / f64::from(self.sample_clock_hz))
    }
}

/// Packet type, the low nibble of the header byte.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum PacketType {
    /// 4 accelerometer + gyroscope samples, 160 packets/s.
    Imu = 1,
    /// Magnetometer and temperatures, 10 packets/s.
    Aux = 2,
    /// Configuration and calibration constants, 1 packet/s.
    Info = 3,
}

impl PacketType {
    /// The type for a header nibble, if known.
    pub const fn from_nibble(n: u8) -> Option<Self> {
        match n {
            1 => Some(Self::Imu),
            2 => Some(Self::Aux),
            3 => Some(Self::Info),
            _ => None,
        }
    }

    /// Payload bytes of this type.
    pub const fn payload_len(self) -> usize {
        match self {
            Self::Imu => IMU_PAYLOAD_LEN,
            Self::Aux => AUX_PAYLOAD_LEN,
            Self::Info => INFO_PAYLOAD_LEN,
        }
    }
}

/// The decoded payload of a radio packet.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Payload {
    /// Type 1.
    Imu(ImuPayload),
    /// Type 2.
    Aux(AuxPayload),
    /// Type 3.
    Info(InfoPayload),
}

impl Payload {
    /// The packet type of this payload.
    pub const fn packet_type(&self) -> PacketType {
        match self {
            Self::Imu(_) => PacketType::Imu,
            Self::Aux(_) => PacketType::Aux,
            Self::Info(_) => PacketType::Info,
        }
    }
}
