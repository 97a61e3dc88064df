"""microimu.track equals `basestation track` on the PyShoe trials (the trajectory file), with
and without a calibration; bad input is refused naming the row or the option."""

import numpy as np
import pytest

import microimu

TRIAL = "2017-11-22-11-28-39.csv"


def trajectory_file(path):
    r = microimu.read(path)
    pos = np.c_[r.column("x"), r.column("y"), r.column("z")]
    vel = np.c_[r.column("vx"), r.column("vy"), r.column("vz")]
    q = np.c_[r.column("qw"), r.column("qx"), r.column("qy"), r.column("qz")]
    return r.t, pos, vel, q, r.column("stance") == 1


@pytest.mark.parametrize(
    "cli, kwargs",
    [
        ([], {}),
        (["--filter", "paper"], {"filter": "paper"}),
        (["--detector", "shoe", "--threshold", "1e7", "--zaru", "0.01"],
         {"detector": "shoe", "threshold": 1e7, "zaru": 0.01}),
        (["--smooth", "--gyro-bias-from-rest"], {"smooth": True, "gyro_bias_from_rest": True}),
    ],
)
def test_track_equals_the_cli(tmp_path, basestation, ekf_data, cli, kwargs):
    out = tmp_path / "traj.csv"
    basestation("track", ekf_data / TRIAL, "--out", out, *cli)
    t, pos, vel, q, stance = trajectory_file(out)
    rec = microimu.read(ekf_data / TRIAL)
    tr = microimu.track(rec, **kwargs)
    assert len(tr) == len(rec) == len(t)
    np.testing.assert_array_equal(tr.t, t)
    np.testing.assert_array_equal(tr.position, pos)
    np.testing.assert_array_equal(tr.velocity, vel)
    np.testing.assert_array_equal(tr.quaternion, q)
    np.testing.assert_array_equal(tr.stance, stance)


def test_track_metrics_equal_the_cli_report(basestation, ekf_data, tmp_path):
    r = basestation("track", ekf_data / TRIAL, "--out", tmp_path / "t.csv")
    line = next(ln for ln in r.stdout.splitlines() if ln.startswith("ARMSE-2D"))
    rec = microimu.read(ekf_data / TRIAL)
    ref = np.c_[rec.column("x"), rec.column("y"), rec.column("z")]
    m = microimu.track(rec).metrics(ref)
    assert f"{m.armse_2d:.3f} m" in line
    assert m.armse_2d < 0.1  # the published configuration on this trial


def test_track_with_a_calibration_equals_the_cli(tmp_path, basestation, ekf_data, calib_data):
    # Another unit's calibration (imu_tk's Xsens): a small change of scale and offset.
    xsens = microimu.read(calib_data / "xsens_imu_tk_50hz.csv")
    cal = microimu.Calibration(accel=microimu.calibrate_accel(xsens))
    path = tmp_path / "cal.toml"
    cal.save(path)
    out = tmp_path / "traj.csv"
    basestation("track", ekf_data / TRIAL, "--calibration", path, "--out", out)
    _, pos, _, _, _ = trajectory_file(out)
    tr = microimu.track(microimu.read(ekf_data / TRIAL), calibration=cal)
    np.testing.assert_array_equal(tr.position, pos)
    plain = microimu.track(microimu.read(ekf_data / TRIAL))
    assert not np.array_equal(plain.position, pos)
    # The same as tracking the recording that Calibration.apply corrected.
    applied = microimu.track(cal.apply(microimu.read(ekf_data / TRIAL)))
    np.testing.assert_array_equal(applied.position, pos)


def test_track_refuses_bad_input(tmp_path, ekf_data):
    rec = microimu.read(ekf_data / TRIAL)
    gyro = rec.gyro
    gyro[200, 1] = np.nan
    holes = microimu.Recording.from_arrays(t=rec.t, accel=rec.accel, gyro=gyro)
    with pytest.raises(microimu.Error, match="data row 201"):
        microimu.track(holes)
    t = rec.t.copy()
    t[300] = t[299]
    same = microimu.Recording.from_arrays(t=t, accel=rec.accel, gyro=rec.gyro)
    with pytest.raises(microimu.Error, match="data row 301"):
        microimu.track(same)
    with pytest.raises(microimu.Error, match='filter: unknown "kalman"'):
        microimu.track(rec, filter="kalman")
    with pytest.raises(microimu.Error, match='detector: unknown "magic"'):
        microimu.track(rec, detector="magic")
    with pytest.raises(microimu.Error, match="threshold does not apply to the adaptive"):
        microimu.track(rec, detector="adaptive", threshold=3.0)
    with pytest.raises(microimu.Error, match="zaru and .*mag-heading apply to .*eskf only"):
        microimu.track(rec, filter="paper", zaru=0.1)
    no_gyro = tmp_path / "nogyro.csv"
    no_gyro.write_text("t,ax,ay,az\n" + "".join(f"{i / 100},0,0,9.8\n" for i in range(100)))
    with pytest.raises(microimu.Error, match="needs columns t, ax, ay, az, gx, gy, gz"):
        microimu.track(microimu.read(no_gyro))
