"""microimu: a micro-IMU toolkit in Python, computed by the project's Rust libraries.

Arrays in and out are float64 numpy arrays in SI units: s, m/s², rad/s, µT, °C, m, m/s;
shape (N,) or (N, 3) with one row per sample; quaternions are (w, x, y, z). Inputs may be any
array-like of numbers (lists, float32, integer arrays, non-contiguous views).

- Recordings: read(path) -> Recording (CSV, MCAP, raw .bin), Recording.from_arrays(...),
  simulate(scenario, seed, **settings) -> (Recording, truth).
- Calibration: calibrate_accel, calibrate_gyro, calibrate_mag, calibrate_temperature -> sections;
  Calibration (the calibration file: load, save, apply).
- Allan deviation: allan(x, rate, ...) -> AllanResult (.noise() gives IEEE 952 N, B, K).
- Attitude and tracking: track(rec) -> Trajectory, orientation(t, accel, gyro),
  OnlineTracker(rate_hz).push(...).
- Trajectory metrics: armse_2d, evaluate, align_pyshoe, path_length_2d, closure.
- Wire protocol: StreamDecoder().feed(bytes), RadioPacket, Reception, ReceiverStatus.
- Live: Daemon(sources=["sim:walk"], ...) as a context manager, iterated for DeviceBatch.

Bad input raises microimu.Error (a ValueError) whose message names the argument and the fix;
a file that cannot be read or written raises microimu.FileError (an Error and an OSError).
"""

from ._core import (
    AllanResult,
    AuxPayload,
    Calibration,
    Daemon,
    DeviceBatch,
    Error,
    FileError,
    FrameError,
    ImuPayload,
    InfoPayload,
    Metrics,
    NoiseParameters,
    OnlineTracker,
    RadioPacket,
    ReceiverStatus,
    Reception,
    Recording,
    StreamDecoder,
    TemperatureSection,
    Trajectory,
    TriadSection,
    __version__,
    align_pyshoe,
    allan,
    armse_2d,
    calibrate_accel,
    calibrate_gyro,
    calibrate_mag,
    calibrate_temperature,
    closure,
    evaluate,
    orientation,
    path_length_2d,
    read,
    scenarios,
    simulate,
    track,
)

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
