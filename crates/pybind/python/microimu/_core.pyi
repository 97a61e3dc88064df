# Type stubs of the compiled module microimu._core (checked against it by mypy.stubtest in
# crates/pybind/tests/test_stubs.py). Units are SI: s, m/s², rad/s, µT, m, m/s.

from collections.abc import Sequence
from typing import Any, final

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "AllanResult",
    "AuxPayload",
    "Error",
    "FrameError",
    "ImuPayload",
    "InfoPayload",
    "Metrics",
    "NoiseParameters",
    "OnlineTracker",
    "RadioPacket",
    "ReceiverStatus",
    "Reception",
    "StreamDecoder",
    "Trajectory",
    "__version__",
    "align_pyshoe",
    "allan",
    "armse_2d",
    "closure",
    "evaluate",
    "orientation",
    "path_length_2d",
]

__version__: str

class Error(ValueError):
    """Bad input: the message names the argument (and row) and the fix."""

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
