# Type stubs of the compiled module microimu._core (checked against it by mypy.stubtest in
# crates/pybind/tests/test_package.py). Units are SI: s, m/s², rad/s, µT, °C, m, m/s.

import os
from collections.abc import Iterator, Sequence
from types import TracebackType
from typing import Any, final

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "AllanResult",
    "AuxPayload",
    "Calibration",
    "Daemon",
    "DeviceBatch",
    "Error",
    "FileError",
    "FrameError",
    "ImuPayload",
    "InfoPayload",
    "Metrics",
    "NoiseParameters",
    "OnlineTracker",
    "RadioPacket",
    "ReceiverStatus",
    "Reception",
    "Recording",
    "StreamDecoder",
    "TemperatureSection",
    "Trajectory",
    "TriadSection",
    "__version__",
    "align_pyshoe",
    "allan",
    "armse_2d",
    "calibrate_accel",
    "calibrate_gyro",
    "calibrate_mag",
    "calibrate_temperature",
    "closure",
    "evaluate",
    "orientation",
    "path_length_2d",
    "read",
    "scenarios",
    "simulate",
    "track",
]

__version__: str

class Error(ValueError):
    """Bad input: the message names the argument (and row) and the fix."""

class FileError(Error, OSError):
    """A file that cannot be read or written; the message names the file."""

_Path = str | os.PathLike[str]

# --- Recordings ------------------------------------------------------------------------------

@final
class Recording:
    """Named float64 columns in SI units (s, m/s², rad/s, µT, °C) and key=value metadata."""

    @property
    def t(self) -> NDArray[np.float64]:
        """Time stamps in s, shape (N,); microimu.Error without a t column."""
    @property
    def accel(self) -> NDArray[np.float64]:
        """Specific force in m/s², shape (N, 3) (ax, ay, az; NaN in empty cells)."""
    @property
    def gyro(self) -> NDArray[np.float64]:
        """Angular rate in rad/s, shape (N, 3) (gx, gy, gz)."""
    @property
    def mag(self) -> NDArray[np.float64]:
        """Magnetic field in µT, shape (N, 3); NaN rows where no reading."""
    @property
    def temp(self) -> NDArray[np.float64]:
        """Temperature in °C, shape (N,); NaN where no reading."""
    @property
    def columns(self) -> list[str]:
        """Column names in file order."""
    @property
    def meta(self) -> dict[str, str]:
        """Metadata (# key=value lines), a new dict."""
    @property
    def rate_hz(self) -> float | None:
        """Sample rate in Hz (rate_hz metadata, else 1 / median time step)."""
    @property
    def source(self) -> str | None:
        """The file it was read from."""
    def column(self, name: str) -> NDArray[np.float64]:
        """The column `name` in its SI unit, shape (N,)."""
    @staticmethod
    def from_arrays(
        t: ArrayLike,
        accel: ArrayLike,
        gyro: ArrayLike,
        mag: ArrayLike | None = None,
        temp: ArrayLike | None = None,
        meta: dict[str, Any] | None = None,
        columns: dict[str, ArrayLike] | None = None,
    ) -> Recording:
        """A recording from t in s, accel in m/s², gyro in rad/s, mag in µT, temp in °C."""
    def write(self, path: _Path) -> None:
        """Writes the recording as CSV; refuses the file it was read from."""
    def __len__(self) -> int: ...

def read(
    path: _Path, device: int | None = None, receiver: int = 0, units: str | None = None
) -> Recording:
    """Reads a CSV, MCAP or raw .bin recording in SI units (m/s², rad/s, µT, °C, s)."""

def simulate(scenario: str, seed: int = 0, **settings: Any) -> tuple[Recording, Recording]:
    """(decoded recording, truth) of a simulated scenario; SI units (s, m, m/s², rad/s)."""

def scenarios() -> dict[str, dict[str, Any]]:
    """Built-in scenarios: description, duration_s (s), settings with their defaults."""

# --- Calibration -----------------------------------------------------------------------------

@final
class TriadSection:
    """One sensor's model A = S (A' + B): S dimensionless, B in `unit` (m/s², rad/s, µT)."""

    @property
    def sensor(self) -> str:
        """"accel", "gyro" or "mag"."""
    @property
    def S(self) -> NDArray[np.float64]:
        """Scale and misalignment, shape (3, 3), dimensionless."""
    @property
    def B(self) -> NDArray[np.float64]:
        """Offset in `unit` (m/s², rad/s or the magnetometer's), shape (3,)."""
    @property
    def S_std(self) -> NDArray[np.float64]:
        """Standard errors of S, shape (3, 3)."""
    @property
    def B_std(self) -> NDArray[np.float64]:
        """Standard errors of B in `unit`, shape (3,)."""
    @property
    def axis_scale(self) -> NDArray[np.float64]:
        """Scale factor per axis, shape (3,), dimensionless."""
    @property
    def nonorthogonality(self) -> NDArray[np.float64]:
        """Non-orthogonality of the axis pairs xy, xz, yz in rad, shape (3,)."""
    @property
    def field_ut(self) -> float | None:
        """Field strength the magnetometer is scaled to, µT."""
    @property
    def unit(self) -> str:
        """Unit of B and of the corrected output."""
    @property
    def model(self) -> str: ...
    @property
    def method(self) -> str: ...
    @property
    def fixed(self) -> list[str]: ...
    @property
    def observability(self) -> dict[str, Any]:
        """condition_number, unobservable, poorly_conditioned."""
    @property
    def residuals(self) -> dict[str, Any]:
        """n, rms, mean, max_abs after the fit (unit of table3)."""
    @property
    def table3(self) -> dict[str, Any]:
        """Table III figure: metric, unit, rms_before, rms_after."""
    @property
    def provenance(self) -> dict[str, Any]: ...
    @property
    def summary(self) -> str | None: ...
    @property
    def notices(self) -> list[str]: ...
    @property
    def report(self) -> dict[str, NDArray[np.float64]] | None:
        """Report figure data: per-pose norm errors (m/s²), per-segment errors (rad/s), ..."""
    def apply(self, x: ArrayLike) -> NDArray[np.float64]:
        """Corrected samples S⁻¹ x − B, shape (N, 3), in `unit`."""

@final
class TemperatureSection:
    """Offset drift against temperature (°C): a cubic B-spline per axis in rad/s or m/s²."""

    @property
    def sensor(self) -> str: ...
    @property
    def unit(self) -> str: ...
    @property
    def t_min(self) -> float:
        """Lowest calibrated temperature, °C."""
    @property
    def t_max(self) -> float:
        """Highest calibrated temperature, °C."""
    @property
    def reference_c(self) -> float | None:
        """Reference temperature of an accelerometer drift, °C."""
    @property
    def knots(self) -> list[NDArray[np.float64]]:
        """Interior knots per axis, °C."""
    @property
    def coef(self) -> list[NDArray[np.float64]]:
        """Spline coefficients per axis, in `unit`."""
    @property
    def max_std_error(self) -> NDArray[np.float64]: ...
    @property
    def residuals(self) -> list[dict[str, Any]]: ...
    @property
    def table3(self) -> dict[str, Any]: ...
    @property
    def provenance(self) -> dict[str, Any]: ...
    @property
    def summary(self) -> str | None: ...
    @property
    def report(self) -> dict[str, NDArray[np.float64]] | None: ...
    def bias(self, temp: ArrayLike) -> NDArray[np.float64]:
        """The drift at temperatures in °C, shape (N, 3), in `unit`."""
    def apply(self, x: ArrayLike, temp: ArrayLike) -> NDArray[np.float64]:
        """x (in `unit`) minus the drift at temp (°C), shape (N, 3)."""

@final
class Calibration:
    """A calibration file (TOML): sections accel, gyro, mag (S, B), temp_gyro, temp_accel."""

    def __new__(
        cls,
        accel: TriadSection | None = None,
        gyro: TriadSection | None = None,
        mag: TriadSection | None = None,
        temp_gyro: TemperatureSection | None = None,
        temp_accel: TemperatureSection | None = None,
    ) -> Calibration: ...
    @staticmethod
    def load(path: _Path) -> Calibration:
        """Reads a calibration file."""
    @staticmethod
    def from_toml(text: str) -> Calibration: ...
    def to_toml(self) -> str: ...
    def save(self, path: _Path) -> None:
        """Writes the calibration file (validated, atomically)."""
    def apply(self, rec: Recording, temp_column: str = "temp") -> Recording:
        """rec corrected: drift at temp_column (°C) removed, then S⁻¹ A − B (m/s², rad/s)."""
    @property
    def accel(self) -> TriadSection | None: ...
    @accel.setter
    def accel(self, value: TriadSection | None) -> None: ...
    @property
    def gyro(self) -> TriadSection | None: ...
    @gyro.setter
    def gyro(self, value: TriadSection | None) -> None: ...
    @property
    def mag(self) -> TriadSection | None: ...
    @mag.setter
    def mag(self, value: TriadSection | None) -> None: ...
    @property
    def temp_gyro(self) -> TemperatureSection | None: ...
    @temp_gyro.setter
    def temp_gyro(self, value: TemperatureSection | None) -> None: ...
    @property
    def temp_accel(self) -> TemperatureSection | None: ...
    @temp_accel.setter
    def temp_accel(self, value: TemperatureSection | None) -> None: ...
    @property
    def sections(self) -> list[str]: ...
    @property
    def path(self) -> str | None: ...

def calibrate_accel(
    rec: Recording,
    *,
    gravity: float = 9.80665,
    loss: str = "huber",
    full_scale: float | None = None,
    window_s: float = 1.0,
    threshold: float = 6.0,
    init_rest_s: float | None = None,
    min_pose_s: float = 1.0,
) -> TriadSection:
    """Accelerometer multi-position fit (ax..az in m/s², gravity in m/s², windows in s)."""

def calibrate_gyro(
    rec: Recording,
    accel: TriadSection | Calibration | None = None,
    *,
    method: str = "auto",
    temperature: TemperatureSection | None = None,
    loss: str = "huber",
    full_scale: float | None = None,
    window_s: float = 1.0,
    threshold: float = 6.0,
    init_rest_s: float | None = None,
    min_pose_s: float = 1.0,
) -> TriadSection:
    """Gyroscope fit (gx..gz in rad/s): rotation table or imu_tk (needs accel)."""

def calibrate_mag(
    rec_or_array: Recording | ArrayLike,
    method: str = "robust",
    *,
    field_ut: float | None = None,
    full_scale: float | None = None,
) -> TriadSection:
    """Magnetometer ellipsoid fit (hard and soft iron); field_ut in µT."""

def calibrate_temperature(
    rec: Recording,
    sensor: str = "gyro",
    *,
    temp_column: str = "temp",
    full_scale: float | None = None,
) -> TemperatureSection:
    """Offset drift against temperature (°C) of the gyro (rad/s) or accel (m/s²)."""

# --- Allan deviation -------------------------------------------------------------------------

@final
class AllanResult:
    """Deviations over averaging times τ (s); one column per input column for (N, k) input."""

    @property
    def taus(self) -> NDArray[np.float64]:
        """Averaging times τ in s, shape (M,)."""
    @property
    def m(self) -> NDArray[np.int64]:
        """Averaging factors m = τ·rate, shape (M,)."""
    @property
    def deviation(self) -> NDArray[np.float64]:
        """The deviation, shape (M,) or (M, k), in the units of the rate samples."""
    @property
    def lo(self) -> NDArray[np.float64]:
        """Lower confidence bound (NaN where none), same shape and units."""
    @property
    def hi(self) -> NDArray[np.float64]:
        """Upper confidence bound (NaN where none), same shape and units."""
    @property
    def n(self) -> NDArray[np.int64]:
        """Terms in the estimator sum at each τ (0 where no value)."""
    @property
    def alpha(self) -> NDArray[np.float64]:
        """Noise exponent α used for the bounds (NaN where none)."""
    @property
    def edf(self) -> NDArray[np.float64]:
        """Equivalent degrees of freedom (NaN where none)."""
    @property
    def kind(self) -> str:
        """"adev", "oadev", "mdev", "hdev", "ohdev" or "totdev"."""
    @property
    def rate(self) -> float:
        """Sample rate of the input in Hz."""
    @property
    def confidence(self) -> float | None:
        """Two-sided confidence level of lo and hi."""
    @property
    def data(self) -> str:
        """"frequency" or "phase"."""
    def noise(self, column: int = 0) -> NoiseParameters:
        """IEEE 952 noise parameters of input column `column`, from its overlapping ADEV."""
    def __len__(self) -> int: ...

@final
class NoiseParameters:
    """IEEE 952 parameters; for rate in u: N u/√Hz, B u, K u/√s, Q u·s, R u/s, τ in s."""

    @property
    def N(self) -> float | None:
        """White-noise density (−½ line at τ = 1 s), u/√Hz."""
    @property
    def tau_N(self) -> float | None: ...
    @property
    def B(self) -> float:
        """Bias instability = minimum / 0.6643, u."""
    @property
    def tau_B(self) -> float:
        """τ of the minimum, s."""
    @property
    def min_deviation(self) -> float:
        """The minimum deviation, u."""
    @property
    def K(self) -> float | None:
        """Rate random walk (+½ line at τ = 3 s), u/√s."""
    @property
    def tau_K(self) -> float | None: ...
    @property
    def Q(self) -> float | None:
        """Quantisation noise (−1 line at τ = √3 s), u·s."""
    @property
    def tau_Q(self) -> float | None: ...
    @property
    def R(self) -> float | None:
        """Rate ramp (+1 line at τ = √2 s), u/s."""
    @property
    def tau_R(self) -> float | None: ...
    @property
    def adev_1s(self) -> float | None:
        """Allan deviation at τ = 1 s, u."""
    @property
    def floor(self) -> float | None:
        """Flat region (first local minimum with slope ≈ 0), u."""
    @property
    def tau_floor(self) -> float | None: ...
    @property
    def fit(self) -> dict[str, float] | None:
        """Weighted fit: Q, N, B, K, R, sigma_Q … sigma_R, reduced_chi2."""

def allan(
    x: ArrayLike,
    rate: float,
    taus: str | ArrayLike = "octave",
    deviation: str = "oadev",
    confidence: float | None = 0.683,
    data: str = "frequency",
    alpha: int | None = None,
) -> AllanResult:
    """Allan deviation family of x (rate samples in SI units, or phase) at `rate` Hz."""

# --- Attitude, tracking, metrics -------------------------------------------------------------

def track(
    rec: Recording,
    filter: str = "eskf",
    detector: str | None = None,
    *,
    calibration: Calibration | None = None,
    threshold: float | None = None,
    zaru: float | None = None,
    mag_heading: bool = False,
    gyro_bias_from_rest: bool = False,
    smooth: bool = False,
) -> Trajectory:
    """Zero-velocity-aided tracking of t (s), accel (m/s²), gyro (rad/s): positions in m."""

def orientation(
    t: ArrayLike,
    accel: ArrayLike,
    gyro: ArrayLike,
    mag: ArrayLike | None = None,
    filter: str = "paper",
    **options: Any,
) -> NDArray[np.float64]:
    """Attitude quaternions (w, x, y, z), shape (N, 4), from t s, accel m/s², gyro rad/s."""

@final
class Trajectory:
    """States, one row per sample, in a z-up navigation frame starting at the origin."""

    @property
    def t(self) -> NDArray[np.float64]:
        """Time stamps in s, shape (N,)."""
    @property
    def position(self) -> NDArray[np.float64]:
        """Positions in m, shape (N, 3)."""
    @property
    def velocity(self) -> NDArray[np.float64]:
        """Velocities in m/s, shape (N, 3)."""
    @property
    def quaternion(self) -> NDArray[np.float64]:
        """Attitude (w, x, y, z), shape (N, 4)."""
    @property
    def stance(self) -> NDArray[np.bool_]:
        """Zero-velocity flags, shape (N,)."""
    def metrics(self, reference: ArrayLike) -> Metrics:
        """Accuracy against reference positions in m, shape (N, 3) or (N, 2)."""
    def __len__(self) -> int: ...

@final
class OnlineTracker:
    """Per-sample zero-velocity-aided tracker; states come out latency_samples late."""

    def __new__(cls, rate_hz: float, filter: str = "eskf", **options: Any) -> OnlineTracker: ...
    def push(
        self,
        t: ArrayLike,
        accel: ArrayLike,
        gyro: ArrayLike,
        mag: ArrayLike | None = None,
    ) -> Trajectory:
        """Adds samples (t s, accel m/s², gyro rad/s, mag µT); returns finalised states."""
    def finish(self) -> Trajectory:
        """Ends the input and returns the states still held back."""
    @property
    def latency_samples(self) -> int: ...
    @property
    def latency_s(self) -> float: ...
    @property
    def rate_hz(self) -> float: ...
    @property
    def samples_in(self) -> int: ...
    @property
    def samples_out(self) -> int: ...
    def report(self) -> dict[str, float]:
        """rate_hz (Hz), gravity (m/s²), gaps, gap_time (s), duplicates, stance_fraction."""

@final
class Metrics:
    """Trajectory accuracy against a reference (m, m/s, %)."""

    @property
    def armse_2d(self) -> float: ...
    @property
    def mean_error_2d(self) -> float: ...
    @property
    def error_std_4hz(self) -> float: ...
    @property
    def final_error_2d(self) -> float: ...
    @property
    def final_error_3d(self) -> float: ...
    @property
    def final_error_pct(self) -> float: ...
    @property
    def path_length_2d(self) -> float: ...
    @property
    def vel_rms_2d(self) -> float: ...
    @property
    def vel_max_2d(self) -> float: ...
    def as_dict(self) -> dict[str, float]: ...

def armse_2d(estimate_xy: ArrayLike, reference_xy: ArrayLike) -> float:
    """pyshoe's ARMSE-2D in m of positions (N, 2) or (N, 3) in m."""

def evaluate(
    t: ArrayLike, position: ArrayLike, velocity: ArrayLike, reference: ArrayLike
) -> Metrics:
    """All metrics of positions (m) and velocities (m/s) against reference positions (m)."""

def align_pyshoe(
    estimate: ArrayLike, reference: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64], float]:
    """pyshoe's alignment: (estimate m, reference m, rotation about z in rad)."""

def path_length_2d(positions: ArrayLike) -> float:
    """Horizontal path length in m."""

def closure(positions: ArrayLike) -> tuple[float, float]:
    """|end − start| in m: (horizontal, 3-D)."""

# --- Wire protocol ---------------------------------------------------------------------------

@final
class ImuPayload:
    """IMU packet payload: 4 samples of accelerometer and gyroscope counts."""

    def __new__(
        cls, first_counter: int, accel_raw: ArrayLike, gyro_raw: ArrayLike
    ) -> ImuPayload: ...
    @property
    def first_counter(self) -> int: ...
    @property
    def counters(self) -> NDArray[np.uint16]: ...
    @property
    def accel_raw(self) -> NDArray[np.int16]: ...
    @property
    def gyro_raw(self) -> NDArray[np.int16]: ...

@final
class AuxPayload:
    """AUX packet payload: magnetometer and temperature counts."""

    def __new__(
        cls,
        counter: int,
        mag_raw: Sequence[int] | None = None,
        gyro_temp_raw: int | None = None,
        mcu_temp_adc: int | None = None,
    ) -> AuxPayload: ...
    @property
    def counter(self) -> int: ...
    @property
    def flags(self) -> int: ...
    @property
    def mag_raw(self) -> list[int] | None: ...
    @property
    def gyro_temp_raw(self) -> int | None: ...
    @property
    def mcu_temp_adc(self) -> int | None: ...

@final
class InfoPayload:
    """INFO packet payload: configuration and calibration constants."""

    def __new__(
        cls,
        firmware_version: int = 1,
        accel_xyz_data_cfg: int = 1,
        gyro_dlpf_fs: int = 25,
        sample_rate_hz: int = 640,
        sample_clock_hz: int = 32768,
        sample_period_ticks_x256: int = 13107,
        cal_adc_15t30: int = 0,
        cal_adc_15t85: int = 0,
        uptime_ticks: int = 0,
    ) -> InfoPayload: ...
    @property
    def firmware_version(self) -> int: ...
    @property
    def accel_xyz_data_cfg(self) -> int: ...
    @property
    def gyro_dlpf_fs(self) -> int: ...
    @property
    def sample_rate_hz(self) -> int: ...
    @property
    def sample_clock_hz(self) -> int: ...
    @property
    def sample_period_ticks_x256(self) -> int: ...
    @property
    def cal_adc_15t30(self) -> int: ...
    @property
    def cal_adc_15t85(self) -> int: ...
    @property
    def uptime_ticks(self) -> int: ...
    @property
    def sample_period_s(self) -> float | None: ...
    @property
    def uptime_s(self) -> float | None: ...

@final
class RadioPacket:
    """A device's radio packet (address 1..254, sequence 0..255, payload)."""

    def __new__(
        cls, address: int, sequence: int, payload: ImuPayload | AuxPayload | InfoPayload
    ) -> RadioPacket: ...
    @staticmethod
    def decode(data: bytes | bytearray) -> RadioPacket: ...
    @property
    def address(self) -> int: ...
    @property
    def sequence(self) -> int: ...
    @property
    def packet_type(self) -> str: ...
    @property
    def payload(self) -> ImuPayload | AuxPayload | InfoPayload: ...
    def encode(self) -> bytes: ...
    def encode_without_crc(self) -> bytes: ...

@final
class Reception:
    """A radio packet as the receiver forwards it over USB (timestamp in µs)."""

    def __new__(
        cls,
        packet: RadioPacket,
        timestamp_us: int = 0,
        rssi_raw: int = 0,
        lqi_status: int = 128,
    ) -> Reception: ...
    @property
    def packet(self) -> RadioPacket: ...
    @property
    def timestamp_us(self) -> int: ...
    @property
    def rssi_raw(self) -> int: ...
    @property
    def rssi_dbm(self) -> float: ...
    @property
    def lqi_status(self) -> int: ...
    @property
    def lqi(self) -> int: ...
    @property
    def crc_ok(self) -> bool: ...
    def encode(self) -> bytes: ...

@final
class ReceiverStatus:
    """The receiver's status frame (timestamp in µs, counters since its start)."""

    def __new__(
        cls,
        timestamp_us: int = 0,
        packets_forwarded: int = 0,
        radio_crc_failures: int = 0,
        radio_format_failures: int = 0,
        rx_fifo_overflows: int = 0,
    ) -> ReceiverStatus: ...
    @property
    def timestamp_us(self) -> int: ...
    @property
    def packets_forwarded(self) -> int: ...
    @property
    def radio_crc_failures(self) -> int: ...
    @property
    def radio_format_failures(self) -> int: ...
    @property
    def rx_fifo_overflows(self) -> int: ...
    def encode(self) -> bytes: ...

@final
class FrameError:
    """A rejected stretch of the byte stream."""

    @property
    def code(self) -> str: ...
    @property
    def message(self) -> str: ...

@final
class StreamDecoder:
    """Incremental decoder of a receiver's USB byte stream."""

    def __new__(cls) -> StreamDecoder: ...
    def feed(
        self, data: bytes | bytearray, errors: bool = False
    ) -> list[Reception | ReceiverStatus | FrameError]: ...
    @property
    def stats(self) -> dict[str, int]: ...
    @property
    def pending_len(self) -> int: ...
    def reset(self) -> None: ...

# --- Live ------------------------------------------------------------------------------------

@final
class DeviceBatch:
    """One device's samples (s, m/s², rad/s) and poses (m, m/s) in one tap update."""

    @property
    def receiver(self) -> int: ...
    @property
    def address(self) -> int: ...
    @property
    def stream(self) -> str: ...
    @property
    def seq(self) -> int: ...
    @property
    def last(self) -> bool: ...
    @property
    def t(self) -> NDArray[np.float64]:
        """Device time in s, shape (N,)."""
    @property
    def index(self) -> NDArray[np.uint64]: ...
    @property
    def host_time(self) -> NDArray[np.float64]:
        """Host receive time in s, shape (N,)."""
    @property
    def accel(self) -> NDArray[np.float64]:
        """Specific force in m/s², shape (N, 3)."""
    @property
    def gyro(self) -> NDArray[np.float64]:
        """Angular rate in rad/s, shape (N, 3)."""
    @property
    def poses(self) -> Trajectory:
        """Kept poses of the live tracker (positions in m)."""
    @property
    def samples_cut(self) -> int: ...
    @property
    def state(self) -> dict[str, Any]:
        """The device's counters, packet rate (1/s) and last readings (Hz, dBm, ppm, °C, µT)."""
    def __len__(self) -> int: ...

@final
class Daemon:
    """The base-station daemon as a context manager; iterate it for DeviceBatch (SI units)."""

    def __new__(
        cls,
        sources: str | Sequence[str],
        record: _Path | None = None,
        calibration: Calibration | _Path | None = None,
        track: bool = False,
        *,
        filter: str = "eskf",
        detector: str | None = None,
        duration_s: float | None = None,
        realtime: bool = False,
        pose_every: int = 10,
        collect: bool = False,
        tap_interval_s: float = 0.04,
        max_samples_per_device: int = 128,
        queue: int = 64,
    ) -> Daemon: ...
    def start(self) -> None: ...
    def __enter__(self) -> Daemon: ...
    def __exit__(
        self,
        *_args: type[BaseException] | BaseException | TracebackType | None,
    ) -> bool: ...
    def __iter__(self) -> Iterator[DeviceBatch]: ...
    def __next__(self) -> DeviceBatch: ...
    def stop(self) -> None: ...
    def join(self) -> dict[str, Any]:
        """Waits for the end; the summary (counts, m, s)."""
    @property
    def finished(self) -> bool: ...
    @property
    def summary(self) -> dict[str, Any] | None:
        """The run's summary once ended (positions in m, delays in s)."""
    @property
    def lost(self) -> int: ...
    @property
    def lost_samples(self) -> int: ...
