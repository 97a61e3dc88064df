//! The wire protocol of `firmware-proto`: packets and USB frames built and parsed in Python,
//! and the streaming decoder of a receiver's USB byte stream.
//!
//! Everything is the protocol crate's own encoding and decoding; this module only moves
//! values between Python and its types. Counts are raw sensor counts (the SI scale needs the
//! device's INFO packet, which the receive pipeline applies).

use firmware_proto::radio::{MAX_RADIO_FRAME_LEN, RadioFrame};
use firmware_proto::usb::MAX_USB_ENCODED_LEN;
use firmware_proto::{self as proto, DecodeError, Payload, UsbFrame};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::pybacked::PyBackedBytes;
use pyo3::types::{PyBytes, PyDict, PyList};

use crate::error::error;

fn encode_error(e: proto::EncodeError) -> PyErr {
    error(format!("cannot encode: {e}"))
}

fn decode_error(e: DecodeError) -> PyErr {
    error(format!("cannot decode ({}): {e}", e.code()))
}

fn counts<const R: usize>(
    obj: &Bound<'_, PyAny>,
    name: &str,
    lo: i32,
    hi: i32,
) -> PyResult<[[i16; 3]; R]> {
    let bad = || {
        error(format!(
            "{name}: expected {R} rows of 3 integer counts in {lo}..={hi} (shape ({R}, 3))"
        ))
    };
    let rows: Vec<Vec<i64>> = obj.extract().map_err(|_| bad())?;
    if rows.len() != R {
        return Err(bad());
    }
    let mut out = [[0i16; 3]; R];
    for (o, r) in out.iter_mut().zip(&rows) {
        if r.len() != 3 {
            return Err(bad());
        }
        for (x, &v) in o.iter_mut().zip(r) {
            if v < i64::from(lo) || v > i64::from(hi) {
                return Err(bad());
            }
            // In range by the check above.
            *x = v as i16;
        }
    }
    Ok(out)
}

fn i16_table<'py>(py: Python<'py>, rows: &[[i16; 3]]) -> Bound<'py, PyArray2<i16>> {
    let flat: Vec<i16> = rows.iter().flatten().copied().collect();
    match Array2::from_shape_vec((rows.len(), 3), flat) {
        Ok(a) => a.into_pyarray(py),
        Err(_) => Array2::zeros((0, 3)).into_pyarray(py),
    }
}

/// IMU packet payload: 4 consecutive samples of accelerometer and gyroscope counts.
///
/// first_counter: sample counter of the first sample (0..65535; sample k has
///     first_counter + k mod 2^16).
/// accel_raw: accelerometer counts, shape (4, 3), 14-bit (−8192..8191); m/s² = counts ×
///     g / counts_per_g of the configured range (4096 per g at ±2 g, 2048 at ±4 g).
/// gyro_raw: gyroscope counts, shape (4, 3) (14.375 counts per °/s).
#[pyclass(module = "microimu", frozen, eq)]
#[derive(PartialEq)]
pub struct ImuPayload {
    inner: proto::ImuPayload,
}

#[pymethods]
impl ImuPayload {
    #[new]
    fn new(
        first_counter: u16,
        accel_raw: &Bound<'_, PyAny>,
        gyro_raw: &Bound<'_, PyAny>,
    ) -> PyResult<Self> {
        let a = counts::<4>(accel_raw, "accel_raw", -8192, 8191)?;
        let g = counts::<4>(gyro_raw, "gyro_raw", -32768, 32767)?;
        Ok(Self {
            inner: proto::ImuPayload {
                first_counter,
                samples: std::array::from_fn(|k| proto::ImuSample::from_raw(a[k], g[k])),
            },
        })
    }

    /// Sample counter of the first sample.
    #[getter]
    fn first_counter(&self) -> u16 {
        self.inner.first_counter
    }

    /// Sample counters of the 4 samples, shape (4,), uint16 (wrapping).
    #[getter]
    fn counters<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<u16>> {
        PyArray1::from_vec(py, self.inner.records().iter().map(|r| r.counter).collect())
    }

    /// Accelerometer counts, shape (4, 3), int16.
    #[getter]
    fn accel_raw<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<i16>> {
        i16_table(py, &self.inner.records().map(|r| r.accel_raw))
    }

    /// Gyroscope counts, shape (4, 3), int16.
    #[getter]
    fn gyro_raw<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<i16>> {
        i16_table(py, &self.inner.records().map(|r| r.gyro_raw))
    }

    fn __repr__(&self) -> String {
        format!("ImuPayload(first_counter={})", self.inner.first_counter)
    }
}

/// AUX packet payload (10 Hz): magnetometer and temperature counts.
///
/// counter: sample counter at the magnetometer read.
/// mag_raw: magnetometer counts x, y, z (±2048 per gauss = 100 µT), or None (no valid reading).
/// gyro_temp_raw, mcu_temp_adc: gyroscope die temperature counts and the CC430 ADC12 reading
///     of its temperature diode, both or neither (None: no valid reading).
#[pyclass(module = "microimu", frozen, eq)]
#[derive(PartialEq)]
pub struct AuxPayload {
    inner: proto::AuxPayload,
}

#[pymethods]
impl AuxPayload {
    #[new]
    #[pyo3(signature = (counter, mag_raw=None, gyro_temp_raw=None, mcu_temp_adc=None))]
    fn new(
        counter: u16,
        mag_raw: Option<[i16; 3]>,
        gyro_temp_raw: Option<i16>,
        mcu_temp_adc: Option<u16>,
    ) -> PyResult<Self> {
        let temps = match (gyro_temp_raw, mcu_temp_adc) {
            (Some(g), Some(a)) => Some((g, a)),
            (None, None) => None,
            _ => {
                return Err(error(
                    "gyro_temp_raw and mcu_temp_adc travel together: give both or neither",
                ));
            }
        };
        Ok(Self {
            inner: proto::AuxPayload::from_raw(counter, mag_raw, temps),
        })
    }

    /// Sample counter at the magnetometer read.
    #[getter]
    fn counter(&self) -> u16 {
        self.inner.counter
    }

    /// Flag byte as sent (bit 0: magnetometer valid, bit 1: temperatures valid).
    #[getter]
    fn flags(&self) -> u8 {
        self.inner.flags
    }

    /// Magnetometer counts (x, y, z), or None when the reading is flagged invalid.
    #[getter]
    fn mag_raw(&self) -> Option<[i16; 3]> {
        self.inner.mag_valid().then(|| self.inner.mag_raw())
    }

    /// Gyroscope temperature counts, or None when flagged invalid.
    #[getter]
    fn gyro_temp_raw(&self) -> Option<i16> {
        self.inner.temps_valid().then(|| self.inner.gyro_temp_raw())
    }

    /// CC430 temperature-diode ADC12 counts, or None when flagged invalid.
    #[getter]
    fn mcu_temp_adc(&self) -> Option<u16> {
        self.inner.temps_valid().then_some(self.inner.mcu_temp_adc)
    }

    fn __repr__(&self) -> String {
        format!(
            "AuxPayload(counter={}, flags=0x{:02X})",
            self.inner.counter, self.inner.flags
        )
    }
}

/// INFO packet payload (1 Hz): the device's configuration and calibration constants.
/// Defaults are the firmware's configuration (±4 g, 2000 °/s, 640 Hz on a 32768 Hz clock).
#[pyclass(module = "microimu", frozen, eq, get_all)]
#[derive(PartialEq)]
pub struct InfoPayload {
    /// Firmware version number.
    firmware_version: u16,
    /// Accelerometer XYZ_DATA_CFG register (range bits 1..0).
    accel_xyz_data_cfg: u8,
    /// Gyroscope DLPF_FS register.
    gyro_dlpf_fs: u8,
    /// Nominal sample rate (Hz).
    sample_rate_hz: u16,
    /// Frequency of the sample timer's clock (Hz).
    sample_clock_hz: u32,
    /// Sample timer period in clock ticks × 256.
    sample_period_ticks_x256: u16,
    /// CC430 ADC12 counts of the temperature diode at 30 °C.
    cal_adc_15t30: u16,
    /// CC430 ADC12 counts of the temperature diode at 85 °C.
    cal_adc_15t85: u16,
    /// Time since reset in sample-clock ticks (wraps at 2^32).
    uptime_ticks: u32,
}

impl InfoPayload {
    fn to_proto(&self) -> proto::InfoPayload {
        proto::InfoPayload {
            firmware_version: self.firmware_version,
            accel_xyz_data_cfg: self.accel_xyz_data_cfg,
            gyro_dlpf_fs: self.gyro_dlpf_fs,
            sample_rate_hz: self.sample_rate_hz,
            sample_clock_hz: self.sample_clock_hz,
            sample_period_ticks_x256: self.sample_period_ticks_x256,
            cal_adc_15t30: self.cal_adc_15t30,
            cal_adc_15t85: self.cal_adc_15t85,
            uptime_ticks: self.uptime_ticks,
        }
    }

    fn from_proto(p: &proto::InfoPayload) -> Self {
        Self {
            firmware_version: p.firmware_version,
            accel_xyz_data_cfg: p.accel_xyz_data_cfg,
            gyro_dlpf_fs: p.gyro_dlpf_fs,
            sample_rate_hz: p.sample_rate_hz,
            sample_clock_hz: p.sample_clock_hz,
            sample_period_ticks_x256: p.sample_period_ticks_x256,
            cal_adc_15t30: p.cal_adc_15t30,
            cal_adc_15t85: p.cal_adc_15t85,
            uptime_ticks: p.uptime_ticks,
        }
    }
}

#[pymethods]
impl InfoPayload {
    #[new]
    #[pyo3(signature = (firmware_version=1, accel_xyz_data_cfg=0x01, gyro_dlpf_fs=0x19, sample_rate_hz=640, sample_clock_hz=32768, sample_period_ticks_x256=13107, cal_adc_15t30=0, cal_adc_15t85=0, uptime_ticks=0))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        firmware_version: u16,
        accel_xyz_data_cfg: u8,
        gyro_dlpf_fs: u8,
        sample_rate_hz: u16,
        sample_clock_hz: u32,
        sample_period_ticks_x256: u16,
        cal_adc_15t30: u16,
        cal_adc_15t85: u16,
        uptime_ticks: u32,
    ) -> Self {
        Self {
            firmware_version,
            accel_xyz_data_cfg,
            gyro_dlpf_fs,
            sample_rate_hz,
            sample_clock_hz,
            sample_period_ticks_x256,
            cal_adc_15t30,
            cal_adc_15t85,
            uptime_ticks,
        }
    }

    /// Sample timer period (s) as programmed, or None when the clock is 0 Hz.
    #[getter]
    fn sample_period_s(&self) -> Option<f64> {
        self.to_proto().sample_period_s()
    }

    /// Uptime (s), or None when the clock is 0 Hz.
    #[getter]
    fn uptime_s(&self) -> Option<f64> {
        self.to_proto().uptime_s()
    }

    fn __repr__(&self) -> String {
        format!(
            "InfoPayload(firmware_version={}, sample_rate_hz={})",
            self.firmware_version, self.sample_rate_hz
        )
    }
}

fn payload_object(py: Python<'_>, p: &Payload) -> PyResult<Py<PyAny>> {
    Ok(match p {
        Payload::Imu(p) => Py::new(py, ImuPayload { inner: *p })?.into_any(),
        Payload::Aux(p) => Py::new(py, AuxPayload { inner: *p })?.into_any(),
        Payload::Info(p) => Py::new(py, InfoPayload::from_proto(p))?.into_any(),
    })
}

fn payload_of(obj: &Bound<'_, PyAny>) -> PyResult<Payload> {
    if let Ok(p) = obj.cast::<ImuPayload>() {
        return Ok(Payload::Imu(p.get().inner));
    }
    if let Ok(p) = obj.cast::<AuxPayload>() {
        return Ok(Payload::Aux(p.get().inner));
    }
    if let Ok(p) = obj.cast::<InfoPayload>() {
        return Ok(Payload::Info(p.get().to_proto()));
    }
    Err(error(
        "payload: expected an ImuPayload, AuxPayload or InfoPayload",
    ))
}

/// A radio packet as a device sends it.
///
/// address: device address 1..254 (0 and 255 are broadcast addresses).
/// sequence: packet sequence number 0..255 (wraps).
/// payload: an ImuPayload, AuxPayload or InfoPayload (it sets the packet type).
#[pyclass(module = "microimu", frozen, eq)]
#[derive(PartialEq)]
pub struct RadioPacket {
    inner: proto::RadioPacket,
}

#[pymethods]
impl RadioPacket {
    #[new]
    fn new(address: u8, sequence: u8, payload: &Bound<'_, PyAny>) -> PyResult<Self> {
        if !firmware_proto::radio::is_device_address(address) {
            return Err(error(format!(
                "address: 0x{address:02X} is a broadcast address; devices have 0x01..=0xFE"
            )));
        }
        Ok(Self {
            inner: proto::RadioPacket {
                address,
                sequence,
                payload: payload_of(payload)?,
            },
        })
    }

    /// Parses an over-air radio frame with its CRC-16/CMS (as `encode()` returns it).
    #[staticmethod]
    fn decode(data: PyBackedBytes) -> PyResult<Self> {
        let frame = RadioFrame::parse_with_crc(&data).map_err(decode_error)?;
        Ok(Self {
            inner: frame.to_packet(),
        })
    }

    /// Device address.
    #[getter]
    fn address(&self) -> u8 {
        self.inner.address
    }

    /// Packet sequence number.
    #[getter]
    fn sequence(&self) -> u8 {
        self.inner.sequence
    }

    /// "imu", "aux" or "info".
    #[getter]
    fn packet_type(&self) -> &'static str {
        match self.inner.payload {
            Payload::Imu(_) => "imu",
            Payload::Aux(_) => "aux",
            Payload::Info(_) => "info",
        }
    }

    /// The payload object.
    #[getter]
    fn payload(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        payload_object(py, &self.inner.payload)
    }

    /// The over-air frame: length, address, header, sequence, payload, CRC-16/CMS.
    fn encode<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyBytes>> {
        let mut buf = [0u8; MAX_RADIO_FRAME_LEN];
        let n = self.inner.encode(&mut buf).map_err(encode_error)?;
        Ok(PyBytes::new(py, &buf[..n]))
    }

    /// The frame without its CRC, as the receiver forwards it over USB.
    fn encode_without_crc<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyBytes>> {
        let mut buf = [0u8; MAX_RADIO_FRAME_LEN];
        let n = self
            .inner
            .encode_without_crc(&mut buf)
            .map_err(encode_error)?;
        Ok(PyBytes::new(py, &buf[..n]))
    }

    fn __repr__(&self) -> String {
        format!(
            "RadioPacket(address=0x{:02X}, sequence={}, type={})",
            self.inner.address,
            self.inner.sequence,
            self.packet_type()
        )
    }
}

/// A radio packet as the receiver heard it and forwards it over USB (frame kind 0x01).
///
/// packet: the RadioPacket.
/// timestamp_us: receive time on the receiver's clock, µs (wraps at 2^32).
/// rssi_raw: CC1101 RSSI byte (dBm = raw/2 − 74).
/// lqi_status: CC1101 LQI/CRC byte: bit 7 CRC_OK, bits 6..0 link quality.
#[pyclass(module = "microimu", frozen, eq)]
#[derive(PartialEq)]
pub struct Reception {
    packet: proto::RadioPacket,
    timestamp_us: u32,
    rssi_raw: i8,
    lqi_status: u8,
}

impl Reception {
    fn wire(&self) -> PyResult<Vec<u8>> {
        let mut frame = [0u8; MAX_RADIO_FRAME_LEN];
        let n = self
            .packet
            .encode_without_crc(&mut frame)
            .map_err(encode_error)?;
        let frame = RadioFrame::parse(&frame[..n]).map_err(decode_error)?;
        let usb = UsbFrame::Radio(proto::RadioReception {
            timestamp_us: self.timestamp_us,
            rssi_raw: self.rssi_raw,
            lqi_status: self.lqi_status,
            frame,
        });
        let mut out = [0u8; MAX_USB_ENCODED_LEN];
        let m = usb.encode(&mut out).map_err(encode_error)?;
        Ok(out[..m].to_vec())
    }
}

#[pymethods]
impl Reception {
    #[new]
    #[pyo3(signature = (packet, timestamp_us=0, rssi_raw=0, lqi_status=0x80))]
    fn new(
        packet: &Bound<'_, RadioPacket>,
        timestamp_us: u32,
        rssi_raw: i8,
        lqi_status: u8,
    ) -> Self {
        Self {
            packet: packet.get().inner,
            timestamp_us,
            rssi_raw,
            lqi_status,
        }
    }

    /// The radio packet.
    #[getter]
    fn packet(&self) -> RadioPacket {
        RadioPacket { inner: self.packet }
    }

    /// Receive time on the receiver's clock (µs, wraps at 2^32).
    #[getter]
    fn timestamp_us(&self) -> u32 {
        self.timestamp_us
    }

    /// CC1101 RSSI byte as sent.
    #[getter]
    fn rssi_raw(&self) -> i8 {
        self.rssi_raw
    }

    /// Received signal strength (dBm).
    #[getter]
    fn rssi_dbm(&self) -> f64 {
        proto::nominal::rssi_dbm(self.rssi_raw)
    }

    /// CC1101 LQI/CRC byte as sent.
    #[getter]
    fn lqi_status(&self) -> u8 {
        self.lqi_status
    }

    /// Link quality indicator 0..127 (lower is better).
    #[getter]
    fn lqi(&self) -> u8 {
        self.lqi_status & 0x7F
    }

    /// The radio's CRC_OK bit (a correct receiver forwards only CRC_OK packets).
    #[getter]
    fn crc_ok(&self) -> bool {
        self.lqi_status & 0x80 != 0
    }

    /// The USB frame on the wire: COBS-encoded, ending in one 0x00 byte.
    fn encode<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyBytes>> {
        Ok(PyBytes::new(py, &self.wire()?))
    }

    fn __repr__(&self) -> String {
        format!(
            "Reception(timestamp_us={}, address=0x{:02X}, sequence={})",
            self.timestamp_us, self.packet.address, self.packet.sequence
        )
    }
}

/// The receiver's once-per-second status (USB frame kind 0x02); counters since its start.
#[pyclass(module = "microimu", frozen, eq, get_all)]
#[derive(PartialEq)]
pub struct ReceiverStatus {
    /// Time on the receiver's clock (µs, wraps at 2^32).
    timestamp_us: u32,
    /// Radio packets forwarded over USB.
    packets_forwarded: u32,
    /// Radio packets dropped for a failed radio CRC.
    radio_crc_failures: u32,
    /// Radio packets dropped for a bad length or format.
    radio_format_failures: u32,
    /// Receive FIFO overflows.
    rx_fifo_overflows: u32,
}

impl ReceiverStatus {
    fn to_proto(&self) -> proto::ReceiverStatus {
        proto::ReceiverStatus {
            timestamp_us: self.timestamp_us,
            packets_forwarded: self.packets_forwarded,
            radio_crc_failures: self.radio_crc_failures,
            radio_format_failures: self.radio_format_failures,
            rx_fifo_overflows: self.rx_fifo_overflows,
        }
    }
}

#[pymethods]
impl ReceiverStatus {
    #[new]
    #[pyo3(signature = (timestamp_us=0, packets_forwarded=0, radio_crc_failures=0, radio_format_failures=0, rx_fifo_overflows=0))]
    fn new(
        timestamp_us: u32,
        packets_forwarded: u32,
        radio_crc_failures: u32,
        radio_format_failures: u32,
        rx_fifo_overflows: u32,
    ) -> Self {
        Self {
            timestamp_us,
            packets_forwarded,
            radio_crc_failures,
            radio_format_failures,
            rx_fifo_overflows,
        }
    }

    /// The USB frame on the wire: COBS-encoded, ending in one 0x00 byte.
    fn encode<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyBytes>> {
        let mut out = [0u8; MAX_USB_ENCODED_LEN];
        let m = UsbFrame::Status(self.to_proto())
            .encode(&mut out)
            .map_err(encode_error)?;
        Ok(PyBytes::new(py, &out[..m]))
    }

    fn __repr__(&self) -> String {
        format!(
            "ReceiverStatus(timestamp_us={}, packets_forwarded={})",
            self.timestamp_us, self.packets_forwarded
        )
    }
}

/// A stretch of the byte stream the decoder rejected (listed by feed(errors=True)).
#[pyclass(module = "microimu", frozen, get_all)]
pub struct FrameError {
    /// Stable identifier: "bad_cobs", "bad_usb_crc", "bad_length", "unknown_kind",
    /// "unknown_version", "unknown_packet_type", "bad_address", "frame_too_long".
    code: &'static str,
    /// Human-readable reason.
    message: String,
}

#[pymethods]
impl FrameError {
    fn __repr__(&self) -> String {
        format!("FrameError({:?}: {})", self.code, self.message)
    }
}

/// Incremental decoder of a receiver's USB byte stream, fed in whatever chunks the serial
/// port delivers; a bad frame costs only itself.
#[pyclass(module = "microimu")]
pub struct StreamDecoder {
    inner: proto::StreamDecoder,
}

#[pymethods]
impl StreamDecoder {
    #[new]
    fn new() -> Self {
        Self {
            inner: proto::StreamDecoder::new(),
        }
    }

    /// Feeds bytes (bytes or bytearray); returns the frames they completed, in order: a
    /// Reception per radio packet, a ReceiverStatus per status frame, and with errors=True
    /// also a FrameError per rejected stretch (always counted in stats).
    #[pyo3(signature = (data, errors=false))]
    fn feed<'py>(
        &mut self,
        py: Python<'py>,
        data: PyBackedBytes,
        errors: bool,
    ) -> PyResult<Bound<'py, PyList>> {
        let out = PyList::empty(py);
        let mut input: &[u8] = &data;
        while let Some(result) = self.inner.feed(&mut input) {
            match result {
                Ok(UsbFrame::Radio(rx)) => out.append(Reception {
                    packet: rx.frame.to_packet(),
                    timestamp_us: rx.timestamp_us,
                    rssi_raw: rx.rssi_raw,
                    lqi_status: rx.lqi_status,
                })?,
                Ok(UsbFrame::Status(s)) => out.append(ReceiverStatus {
                    timestamp_us: s.timestamp_us,
                    packets_forwarded: s.packets_forwarded,
                    radio_crc_failures: s.radio_crc_failures,
                    radio_format_failures: s.radio_format_failures,
                    rx_fifo_overflows: s.rx_fifo_overflows,
                })?,
                Err(e) if errors => out.append(FrameError {
                    code: e.code(),
                    message: e.to_string(),
                })?,
                Err(_) => {}
            }
        }
        Ok(out)
    }

    /// Counters since creation: bytes_received = bytes_accepted + bytes_discarded +
    /// pending_len; frames_ok; frames_dropped and one counter per reason.
    #[getter]
    fn stats<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = self.inner.stats();
        let d = PyDict::new(py);
        for (k, v) in [
            ("bytes_received", s.bytes_received),
            ("bytes_accepted", s.bytes_accepted),
            ("bytes_discarded", s.bytes_discarded),
            ("frames_ok", s.frames_ok),
            ("frames_dropped", s.frames_dropped()),
            ("frames_too_long", s.frames_too_long),
            ("bad_cobs", s.bad_cobs),
            ("bad_usb_crc", s.bad_usb_crc),
            ("bad_length", s.bad_length),
            ("unknown_kind", s.unknown_kind),
            ("unknown_version", s.unknown_version),
            ("unknown_packet_type", s.unknown_packet_type),
            ("bad_address", s.bad_address),
            ("other_errors", s.other_errors),
        ] {
            d.set_item(k, v)?;
        }
        Ok(d)
    }

    /// Bytes of an incomplete frame held for the next feed.
    #[getter]
    fn pending_len(&self) -> usize {
        self.inner.pending_len()
    }

    /// Drops an incomplete frame (counted as discarded), e.g. after reopening the port.
    fn reset(&mut self) {
        self.inner.reset();
    }
}
