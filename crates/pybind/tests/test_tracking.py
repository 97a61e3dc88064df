"""orientation, OnlineTracker and the trajectory metrics: known answers on simulated motion, the
online tracker equal to the whole-record run, and refusals."""

import math

import numpy as np
import pytest

import microimu

G = 9.80665
RATE = 200.0


def rot_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrices of quaternions (w, x, y, z), shape (N, 3, 3)."""
    w, x, y, z = q.T
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        -2,
    )


def static(n: int, roll: float, pitch: float):
    """At rest with the given tilt (rad): gravity seen in the sensor frame, no rotation."""
    cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
    # Specific force of a sensor rotated by R = Ry(pitch)·Rx(roll): Rᵀ·(0, 0, g).
    up = np.array([-sp, sr * cp, cr * cp]) * G
    t = np.arange(n) / RATE
    return t, np.tile(up, (n, 1)), np.zeros((n, 3))


def turning(rest_s=1.0, turn_s=2.0, rate_z=1.0):
    """Level, at rest, then turning about the vertical at rate_z rad/s, then at rest."""
    n = int((2 * rest_s + turn_s) * RATE)
    t = np.arange(n) / RATE
    gyro = np.zeros((n, 3))
    gyro[(t >= rest_s) & (t < rest_s + turn_s), 2] = rate_z
    accel = np.tile([0.0, 0.0, G], (n, 1))
    return t, accel, gyro


def walk(n=4000, seed=1):
    """Rest, then a foot-like motion with rests in between (values only need to be plausible)."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) / RATE
    phase = (t % 1.0) > 0.6  # moving 40 % of each second
    phase[: int(0.5 * RATE)] = False
    gyro = rng.normal(0, 0.002, (n, 3))
    accel = np.tile([0.0, 0.0, G], (n, 1)) + rng.normal(0, 0.02, (n, 3))
    swing = np.sin(2 * np.pi * 2.5 * t)[:, None]
    gyro[phase] += swing[phase] * np.array([0.2, 3.0, 0.4])
    accel[phase] += swing[phase] * np.array([4.0, 0.5, 3.0])
    return t, accel, gyro


def test_static_tilt_is_gravity_aligned_and_steady() -> None:
    for roll, pitch in [(0.0, 0.0), (0.3, -0.2), (-1.0, 0.7)]:
        t, accel, gyro = static(1000, roll, pitch)
        for f in ("paper", "eskf"):
            q = microimu.orientation(t, accel, gyro, filter=f)
            assert q.shape == (1000, 4) and q.dtype == np.float64
            np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-12)
            up = np.einsum("nij,nj->ni", rot_matrix(q), accel)
            np.testing.assert_allclose(up, np.tile([0, 0, G], (1000, 1)), atol=1e-6 * G)
            assert np.max(np.abs(q - q[0])) < 1e-9


def test_turn_about_the_vertical_integrates_the_rate() -> None:
    t, accel, gyro = turning()
    q = microimu.orientation(t, accel, gyro)
    yaw = 2 * np.arctan2(q[:, 3], q[:, 0])
    # The filter integrates the mean rate over each step: the trapezoid rule over the samples.
    want = np.concatenate([[0.0], np.cumsum(0.5 * (gyro[1:, 2] + gyro[:-1, 2]) * np.diff(t))])
    np.testing.assert_allclose(yaw, want, atol=1e-9)
    assert yaw[-1] == pytest.approx(2.0, abs=1e-2)
    np.testing.assert_allclose(q[:, 1:3], 0.0, atol=1e-9)  # no tilt appears
    # Heading goes with the sensor: the ESKF gives the same turn.
    qe = microimu.orientation(t, accel, gyro, filter="eskf")
    assert 2 * math.atan2(qe[-1, 3], qe[-1, 0]) == pytest.approx(want[-1], abs=1e-3)


def test_magnetometer_rows_with_nan_are_no_reading() -> None:
    t, accel, gyro = walk(1500)
    plain = microimu.orientation(t, accel, gyro)
    none = microimu.orientation(t, accel, gyro, mag=np.full((len(t), 3), np.nan))
    np.testing.assert_array_equal(none, plain)
    field = np.tile([20.0, 0.0, -45.0], (len(t), 1))  # µT, constant in the sensor frame
    with_mag = microimu.orientation(t, accel, gyro, mag=field)
    assert with_mag.shape == plain.shape and np.all(np.isfinite(with_mag))


def test_inputs_of_any_array_like() -> None:
    t, accel, gyro = walk(800)
    ref = microimu.orientation(t, accel, gyro)
    np.testing.assert_array_equal(microimu.orientation(list(t), accel.tolist(), gyro.tolist()), ref)
    wide = np.concatenate([accel, gyro], axis=1)  # strided column views
    np.testing.assert_array_equal(microimu.orientation(t, wide[:, :3], wide[:, 3:]), ref)
    q32 = microimu.orientation(t.astype(np.float64), accel.astype(np.float32), gyro.astype(np.float32))
    np.testing.assert_allclose(q32, ref, atol=1e-4)


def test_online_tracker_equals_the_whole_record_in_any_chunking() -> None:
    t, accel, gyro = walk()
    n = len(t)
    for f in ("eskf", "paper"):
        q_all = microimu.orientation(t, accel, gyro, filter=f, detector="adaptive")
        trk = microimu.OnlineTracker(RATE, filter=f, detector="adaptive")
        lat = trk.latency_samples
        assert lat > 0 and trk.latency_s == pytest.approx(lat / RATE)
        first = trk.push(t[: lat // 2], accel[: lat // 2], gyro[: lat // 2])
        assert len(first) == 0
        parts = [first]
        rng = np.random.default_rng(2)
        i = lat // 2
        while i < n:
            k = int(rng.integers(1, 500))
            parts.append(trk.push(t[i : i + k], accel[i : i + k], gyro[i : i + k]))
            i += k
        assert trk.samples_in == n and trk.samples_out == n - lat
        parts.append(trk.finish())
        assert trk.samples_out == n
        q = np.concatenate([p.quaternion for p in parts])
        np.testing.assert_array_equal(q, q_all)  # same arithmetic, identical values
        tt = np.concatenate([p.t for p in parts])
        np.testing.assert_array_equal(tt, t)
        rep = trk.report()
        assert rep["rate_hz"] == RATE and rep["gravity"] == pytest.approx(G, rel=0.01)
        assert 0.0 < rep["stance_fraction"] < 1.0 and rep["gaps"] == 0


def test_one_sample_at_a_time_and_trajectory_contents() -> None:
    t, accel, gyro = walk(600)
    trk = microimu.OnlineTracker(RATE)
    out = []
    for i in range(len(t)):
        out.append(trk.push(float(t[i]), accel[i], gyro[i]))
    out.append(trk.finish())
    pos = np.concatenate([o.position for o in out])
    vel = np.concatenate([o.velocity for o in out])
    stance = np.concatenate([o.stance for o in out])
    assert pos.shape == vel.shape == (600, 3) and stance.dtype == np.bool_
    assert np.all(pos[0] == 0.0) and stance[:50].all()
    last = out[-1]
    assert last.metrics(last.position).armse_2d == 0.0
    assert "samples" in repr(last)


def test_a_bad_sample_in_a_push_is_named_and_the_good_ones_are_kept() -> None:
    t, accel, gyro = walk(1200)
    clean = microimu.OnlineTracker(RATE)
    want = np.concatenate([clean.push(t, accel, gyro).quaternion, clean.finish().quaternion])
    bad_gyro = gyro.copy()
    bad_gyro[700, 1] = np.nan
    trk = microimu.OnlineTracker(RATE)
    got = [trk.push(t[:600], accel[:600], gyro[:600])]
    with pytest.raises(microimu.Error, match=r"row 100 of this push.*gy"):
        trk.push(t[600:], accel[600:], bad_gyro[600:])
    # Rows 600..699 were accepted; the rest is pushed again from the bad row on, repaired.
    got.append(trk.push(t[700:], accel[700:], gyro[700:]))
    got.append(trk.finish())
    np.testing.assert_array_equal(np.concatenate([g.quaternion for g in got]), want)
    with pytest.raises(microimu.Error, match="after finish"):
        trk.push(t[-1] + 1.0, accel[0], gyro[0])


def error_of(call, *args, **kwargs) -> str:
    with pytest.raises(microimu.Error) as e:
        call(*args, **kwargs)
    text = str(e.value)
    assert "panicked" not in text and "src/" not in text
    return text


def test_orientation_refuses_bad_input() -> None:
    t, accel, gyro = walk(300)
    o = microimu.orientation
    assert "accel" in error_of(o, t, accel[:, :2], gyro)
    assert "gyro" in error_of(o, t, accel, gyro[:-1])
    assert "(N, 3)" in error_of(o, t, accel[0], gyro)
    assert "t:" in error_of(o, t[:, None], accel, gyro)
    assert "mag" in error_of(o, t, accel, gyro, mag=np.zeros((300, 2)))
    nan = gyro.copy()
    nan[5, 2] = np.nan
    assert "sample 5" in error_of(o, t, accel, nan) and "gz" in error_of(o, t, accel, nan)
    back = t.copy()
    back[10] = back[9] - 0.001
    assert "sample 10" in error_of(o, back, accel, gyro)
    assert "no samples" in error_of(o, [], np.zeros((0, 3)), np.zeros((0, 3)))
    assert "filter" in error_of(o, t, accel, gyro, filter="madgwick")
    assert "unknown option" in error_of(o, t, accel, gyro, beta=0.1)
    assert "detector" in error_of(o, t, accel, gyro, detector="magic")
    assert "threshold" in error_of(o, t, accel, gyro, filter="eskf", threshold=1.0)
    assert "adaptive" in error_of(o, t, accel, gyro, detector="adaptive", threshold=1.0)
    assert "eskf" in error_of(o, t, accel, gyro, filter="paper", zaru=0.01)
    assert "align_window" in error_of(o, t, accel, gyro, align_window="long")
    assert "max_step" in error_of(o, t, accel, gyro, max_step=-1.0)
    assert "gravity" in error_of(o, t, accel, gyro, gravity=-9.8)
    assert "threshold -1" in error_of(o, t, accel, gyro, detector="shoe", threshold=-1.0)
    assert "zero" in error_of(o, t, np.zeros((300, 3)), gyro)


def test_online_tracker_refuses_bad_input() -> None:
    for rate in (0.0, -5.0, float("nan")):
        assert "rate" in error_of(microimu.OnlineTracker, rate)
    assert "unknown option" in error_of(microimu.OnlineTracker, RATE, smooth=True)
    assert "filter" in error_of(microimu.OnlineTracker, RATE, filter="ukf")
    trk = microimu.OnlineTracker(RATE)
    assert "accel" in error_of(trk.push, [0.0, 0.01], np.zeros((3, 3)), np.zeros((2, 3)))
    assert "gyro" in error_of(trk.push, 0.0, [0, 0, G], [0, 0])


def test_metrics_of_known_trajectories() -> None:
    n = 400
    s = np.arange(n) * 0.01
    ref = np.stack([s, np.zeros(n), np.zeros(n)], axis=1)
    est = ref.copy()
    est[200:, 1] += 1.0
    assert microimu.armse_2d(est, ref) == pytest.approx(0.5 / math.sqrt(2), abs=1e-12)
    assert microimu.armse_2d(est[:, :2], ref[:, :2]) == microimu.armse_2d(est, ref)
    # A rotated, shifted copy has no error after pyshoe's alignment.
    curve = np.stack([s, np.sin(2 * s), np.full(n, 0.1)], axis=1)
    c, sn = math.cos(1.0), math.sin(1.0)
    rz = np.array([[c, -sn, 0], [sn, c, 0], [0, 0, 1]])
    moved = curve @ rz.T + [5.0, 1.0, 0.0]
    assert microimu.armse_2d(moved, curve) < 1e-9
    e, r, angle = microimu.align_pyshoe(moved, curve)
    assert angle == pytest.approx(-1.0, abs=1e-9)
    np.testing.assert_allclose(e, r, atol=1e-9)
    m = microimu.evaluate(s, moved, np.zeros((n, 3)), curve)
    assert m.armse_2d < 1e-9 and m.final_error_3d < 1e-9
    assert m.path_length_2d == pytest.approx(microimu.path_length_2d(curve))
    assert set(m.as_dict()) >= {"armse_2d", "vel_rms_2d", "final_error_pct"}
    assert microimu.path_length_2d([[0, 0], [3, 4], [3, 0]]) == pytest.approx(9.0)
    assert microimu.closure([[0, 0, 0], [3, 4, 12]]) == pytest.approx((5.0, 13.0))


def test_metrics_refuse_bad_input() -> None:
    a = np.zeros((10, 3))
    assert "rows" in error_of(microimu.armse_2d, a, a[:5])
    assert "(N, 3)" in error_of(microimu.armse_2d, np.zeros((10, 4)), a)
    bad = a.copy()
    bad[3, 0] = np.nan
    assert "row 3" in error_of(microimu.armse_2d, bad, a)
    assert "empty" in error_of(microimu.armse_2d, np.zeros((0, 2)), np.zeros((0, 2)))
    t = np.arange(10.0)
    assert "velocity" in error_of(microimu.evaluate, t, a, a[:, :2], a)
    assert "reference" in error_of(microimu.evaluate, t, a, a, a[:4])
    tn = t.copy()
    tn[2] = np.inf
    assert "t: row 2" in error_of(microimu.evaluate, tn, a, a, a)
    assert "positions" in error_of(microimu.path_length_2d, "path")
    assert "positions" in error_of(microimu.closure, np.zeros(3))
