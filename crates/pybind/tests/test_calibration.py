"""Calibration: calibrate_accel/gyro/mag/temperature equal `basestation calibrate` on the same
files (parameters to 1e-12), Calibration files round-trip and apply like `basestation apply`,
bad input is refused naming the argument, column or row."""

import warnings

import numpy as np
import pytest

import microimu

TOL = 1e-12


def same_triad(a, b):
    for name in ["S", "B", "S_std", "B_std", "axis_scale", "nonorthogonality"]:
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=0, atol=TOL,
                                   err_msg=name)
    assert a.unit == b.unit and a.method == b.method and a.fixed == b.fixed
    assert a.table3["rms_after"] == pytest.approx(b.table3["rms_after"], abs=TOL)
    assert a.observability["unobservable"] == b.observability["unobservable"]


@pytest.fixture(scope="module")
def xsens(calib_data):
    return calib_data / "xsens_imu_tk_50hz.csv"


@pytest.fixture(scope="module")
def cli_imu(tmp_path_factory, basestation, xsens):
    """The CLI's accel, then imu_tk gyro calibration of the Xsens recording."""
    out = tmp_path_factory.mktemp("cli") / "cal.toml"
    basestation("calibrate", "accel", xsens, "--out", out)
    basestation("calibrate", "gyro", xsens, "--out", out)
    return out


@pytest.fixture(scope="module")
def mine_imu(xsens):
    rec = microimu.read(xsens)
    acc = microimu.calibrate_accel(rec)
    return rec, acc, microimu.calibrate_gyro(rec, accel=acc)


def test_accel_and_gyro_equal_the_cli(cli_imu, mine_imu):
    cli = microimu.Calibration.load(cli_imu)
    _, acc, gyr = mine_imu
    assert cli.sections == ["accel", "gyro"]
    same_triad(acc, cli.accel)
    same_triad(gyr, cli.gyro)
    # What the fit says about itself.
    assert acc.sensor == "accel" and acc.unit == "m/s^2"
    assert acc.S.shape == (3, 3) and acc.B.shape == (3,)
    assert acc.table3["rms_after"] < 0.01 * acc.table3["rms_before"]
    assert acc.summary.startswith("accel: 38 static poses")
    assert set(acc.report) == {"before", "after"} and acc.report["after"].shape == (38,)
    assert gyr.provenance["items_kind"] == "transitions"
    assert acc.provenance["tool"].startswith("microimu (Python)")
    assert cli.accel.summary is None and cli.accel.report is None


@pytest.mark.parametrize("method", ["table", "table-scalar"])
def test_gyro_rotation_table_equals_the_cli(tmp_path, basestation, method):
    rec, _ = microimu.simulate("turntable", seed=3)
    path = tmp_path / "turntable.csv"
    rec.write(path)
    out = tmp_path / "gyro.toml"
    cli_run = basestation("calibrate", "gyro", path, "--out", out, "--gyro-method", method)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        mine = microimu.calibrate_gyro(microimu.read(path), method=method)
    same_triad(mine, microimu.Calibration.load(out).gyro)
    assert mine.summary in cli_run.stdout
    # The same warnings as the CLI (the scalar criterion cannot see non-orthogonality).
    assert [str(w.message) for w in caught] == [f"warning: {n}" for n in mine.notices]
    assert all(f"warning: {n}" in cli_run.stderr for n in mine.notices)
    assert bool(mine.notices) == (method == "table-scalar")
    assert mine.report["reference"].shape == mine.report["after"].shape == (27,)
    assert mine.table3["rms_after"] < 0.01 * mine.table3["rms_before"]


def test_apply_equals_the_cli(tmp_path, basestation, cli_imu, xsens):
    out = tmp_path / "applied.csv"
    basestation("apply", cli_imu, xsens, "--out", out)
    cal = microimu.Calibration.load(cli_imu)
    got = cal.apply(microimu.read(xsens))
    want = microimu.read(out)
    assert got.columns == want.columns
    assert got.meta == want.meta and "(accel, gyro)" in got.meta["calibrated"]
    for c in want.columns:
        np.testing.assert_array_equal(got.column(c), want.column(c), err_msg=c)
    # A section's own apply is the same arithmetic on arrays.
    raw = microimu.read(xsens)
    np.testing.assert_array_equal(cal.accel.apply(raw.accel), got.accel)
    np.testing.assert_array_equal(cal.gyro.apply(raw.gyro), got.gyro)
    mine = tmp_path / "mine.csv"
    got.write(mine)
    assert mine.read_bytes() == out.read_bytes()


def test_calibration_file_round_trip(tmp_path, mine_imu, cli_imu):
    _, acc, gyr = mine_imu
    cal = microimu.Calibration(accel=acc, gyro=gyr)
    assert cal.path is None and repr(cal) == "Calibration(accel, gyro)"
    p = tmp_path / "cal.toml"
    cal.save(p)
    back = microimu.Calibration.load(p)
    assert back == cal and back.path == str(p)
    assert back.accel == acc and back.gyro == gyr
    np.testing.assert_array_equal(back.accel.S, acc.S)
    assert microimu.Calibration.from_toml(cal.to_toml()) == cal
    # The CLI's file reads and writes back unchanged.
    cli = microimu.Calibration.load(cli_imu)
    q = tmp_path / "copy.toml"
    cli.save(q)
    assert q.read_text() == cli_imu.read_text()
    # Sections can be replaced and removed.
    cal.gyro = None
    assert cal.sections == ["accel"]
    with pytest.raises(microimu.Error, match="expected a mag section, got a accel section"):
        cal.mag = acc


def test_mag_equals_the_cli_from_a_recording_or_an_array(tmp_path, basestation, calib_data):
    path = calib_data / "mag_icm20948.csv"
    for method, extra in [("robust", []), ("svd", []), ("l1", ["--field-ut", "49.9"])]:
        out = tmp_path / f"mag-{method}.toml"
        basestation("calibrate", "mag", path, "--out", out, "--mag-method", method, *extra)
        field = 49.9 if extra else None
        cli = microimu.Calibration.load(out).mag
        rec = microimu.read(path)
        mine = microimu.calibrate_mag(rec, method, field_ut=field)
        same_triad(mine, cli)
        arr = microimu.calibrate_mag(rec.mag.tolist(), method, field_ut=field)
        np.testing.assert_array_equal(arr.S, mine.S)
        np.testing.assert_array_equal(arr.B, mine.B)
        assert mine.field_ut == field
        # The report's calibrated samples are the section applied to the raw ones.
        np.testing.assert_allclose(mine.apply(mine.report["raw"]), mine.report["calibrated"],
                                   rtol=0, atol=1e-12)


@pytest.fixture(scope="module")
def chamber(tmp_path_factory):
    """A simulated climate-chamber run at 20 Hz without its first rows (no temperature yet)."""
    rec, _ = microimu.simulate("climate-chamber", seed=2, rate_hz=20)
    ok = np.isfinite(rec.temp)
    assert ok[10:].all()
    sub = microimu.Recording.from_arrays(t=rec.t[ok], accel=rec.accel[ok], gyro=rec.gyro[ok],
                                         temp=rec.temp[ok])
    path = tmp_path_factory.mktemp("chamber") / "chamber.csv"
    sub.write(path)
    return path


@pytest.mark.parametrize("sensor", ["gyro", "accel"])
def test_temperature_equals_the_cli(tmp_path, basestation, chamber, sensor):
    out = tmp_path / "t.toml"
    basestation("calibrate", "temp", chamber, "--sensor", sensor, "--out", out)
    cal = microimu.Calibration.load(out)
    cli = cal.temp_gyro if sensor == "gyro" else cal.temp_accel
    mine = microimu.calibrate_temperature(microimu.read(chamber), sensor)
    assert mine.sensor == cli.sensor == sensor and mine.unit == cli.unit
    assert mine.t_min == cli.t_min and mine.t_max == cli.t_max
    # The chamber ramps 5 → 55 °C; the readings are noisy.
    assert 4 < mine.t_min < 10 and 50 < mine.t_max < 57
    for a, b in zip(mine.coef + mine.knots, cli.coef + cli.knots):
        np.testing.assert_allclose(a, b, rtol=0, atol=TOL)
    temps = np.linspace(0, 60, 61)
    np.testing.assert_allclose(mine.bias(temps), cli.bias(temps), rtol=0, atol=TOL)
    # Clamped outside the calibrated range.
    np.testing.assert_array_equal(mine.bias([0.0]), mine.bias([mine.t_min]))
    assert set(mine.report) == {"temperature", "mean", "count"}
    # Applying the section removes the drift the way Calibration.apply does.
    rec = microimu.read(chamber)
    whole = microimu.Calibration(**{f"temp_{sensor}": mine}).apply(rec)
    col = rec.gyro if sensor == "gyro" else rec.accel
    got = whole.gyro if sensor == "gyro" else whole.accel
    np.testing.assert_array_equal(mine.apply(col, rec.temp), got)
    with pytest.raises(microimu.Error, match="temp has 2 rows but x has 3"):
        mine.apply(np.zeros((3, 3)), [20.0, 21.0])
    with pytest.raises(microimu.Error, match=r"temp: expected shape \(N,\)"):
        mine.bias(np.zeros((2, 2)))
    # The gyro fit removes the drift with the temperature section.
    if sensor == "gyro":
        resid = got - got.mean(axis=0)
        assert np.abs(resid).max() < np.abs(col - col.mean(axis=0)).max()


def test_bad_input_is_refused_naming_the_argument_column_or_row(tmp_path, calib_data, mine_imu):
    rec, acc, _ = mine_imu
    mag = microimu.read(calib_data / "mag_icm20948.csv")
    with pytest.raises(microimu.Error, match="required column 'ax' is missing"):
        microimu.calibrate_accel(mag)
    with pytest.raises(microimu.Error, match='loss: unknown "l3"'):
        microimu.calibrate_accel(rec, loss="l3")
    with pytest.raises(microimu.Error, match="gravity: expected a positive"):
        microimu.calibrate_accel(rec, gravity=-9.8)
    with pytest.raises(microimu.Error, match="window_s: expected a positive duration"):
        microimu.calibrate_accel(rec, window_s=0)
    holes = rec.accel.copy()
    holes[1234, 2] = np.nan
    bad = microimu.Recording.from_arrays(t=rec.t, accel=holes, gyro=rec.gyro)
    with pytest.raises(microimu.Error, match="data row 1235 has an empty or non-finite ax/ay/az"):
        microimu.calibrate_accel(bad)
    with pytest.raises(microimu.Error, match="accel=microimu.calibrate_accel"):
        microimu.calibrate_gyro(rec)
    with pytest.raises(microimu.Error, match="expected the accelerometer section"):
        microimu.calibrate_gyro(rec, accel=np.eye(3))
    with pytest.raises(microimu.Error, match='method: unknown "spin"'):
        microimu.calibrate_gyro(rec, accel=acc, method="spin")
    with pytest.raises(microimu.Error, match='method: unknown "fancy"'):
        microimu.calibrate_mag(mag, "fancy")
    with pytest.raises(microimu.Error, match=r"rec_or_array: expected shape \(N, 3\)"):
        microimu.calibrate_mag(np.zeros((10, 2)))
    with pytest.raises(microimu.Error, match="field_ut: expected a positive"):
        microimu.calibrate_mag(mag, field_ut=0)
    planar = np.c_[np.cos(np.arange(100) * 0.07), np.sin(np.arange(100) * 0.07), np.ones(100)]
    with pytest.raises(microimu.Error, match="plane"):
        microimu.calibrate_mag(planar * 40)
    with pytest.raises(microimu.Error, match='sensor: unknown "mag"'):
        microimu.calibrate_temperature(rec, "mag")
    with pytest.raises(microimu.Error, match="required column 'temp' is missing"):
        microimu.calibrate_temperature(rec)
    with pytest.raises(microimu.Error, match=r"x: expected shape \(N, 3\)"):
        acc.apply(np.zeros((4, 4)))
    with pytest.raises(microimu.FileError, match="missing.toml"):
        microimu.Calibration.load(tmp_path / "missing.toml")
    notcal = tmp_path / "not.toml"
    notcal.write_text("hello = 1\n")
    with pytest.raises(microimu.Error, match="not.toml"):
        microimu.Calibration.load(notcal)
    with pytest.raises(microimu.Error, match="not a calibration file"):
        microimu.Calibration.from_toml("[accel]\nS = 3\n")
    only_mag = microimu.Calibration(mag=microimu.calibrate_mag(mag))
    with pytest.warns(UserWarning, match=r"has a \[mag\] section but .* has no mx/my/mz"):
        with pytest.raises(microimu.Error, match="none of the calibration's sections matches"):
            only_mag.apply(rec)
