"""microimu: a micro-IMU toolkit in Python, computed by the project's Rust libraries.

Arrays in and out are float64 numpy arrays in SI units: s, m/s², rad/s, µT, °C, m, m/s;
shape (N,) or (N, 3) with one row per sample; quaternions are (w, x, y, z). Inputs may be any
array-like of numbers (lists, float32, integer arrays, non-contiguous views).

- Allan deviation: allan(x, rate, ...) -> AllanResult (.noise() gives IEEE 952 N, B, K).
- Attitude and tracking: orientation(t, accel, gyro), OnlineTracker(rate_hz).push(...).
- Trajectory metrics: armse_2d, evaluate, align_pyshoe, path_length_2d, closure.
- Wire protocol: StreamDecoder().feed(bytes), RadioPacket, Reception, ReceiverStatus.

Bad input raises microimu.Error (a ValueError) whose message names the argument and the fix.
"""

from ._core import (
    AllanResult,
    AuxPayload,
    Error,
    FrameError,
    ImuPayload,
    InfoPayload,
    Metrics,
    NoiseParameters,
    OnlineTracker,
    RadioPacket,
    ReceiverStatus,
    Reception,
    StreamDecoder,
    Trajectory,
    __version__,
    align_pyshoe,
    allan,
    armse_2d,
    closure,
    evaluate,
    orientation,
    path_length_2d,
)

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
