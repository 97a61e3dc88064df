"""microimu.read, Recording, Recording.from_arrays, Recording.write and microimu.simulate: the
same recordings as the CLI reads and writes (offline::input, recording, offline::simulate)."""

import numpy as np
import pytest

import microimu


def loadtxt(path):
    """The data rows of a CSV recording (header after the comment lines) as float columns."""
    lines = [ln for ln in open(path, encoding="utf-8") if not ln.startswith("#")]
    names = lines[0].strip().split(",")
    rows = [[float(c) if c else np.nan for c in ln.rstrip("\n").split(",")] for ln in lines[1:]]
    return names, np.array(rows)


def test_read_csv_gives_the_file_columns_in_si(calib_data):
    path = calib_data / "xsens_imu_tk_50hz.csv"
    rec = microimu.read(path)
    names, rows = loadtxt(path)
    assert rec.columns == names == ["t", "ax", "ay", "az", "gx", "gy", "gz"]
    assert len(rec) == rows.shape[0] == 25588
    np.testing.assert_array_equal(rec.t, rows[:, 0])
    np.testing.assert_array_equal(rec.accel, rows[:, 1:4])
    np.testing.assert_array_equal(rec.gyro, rows[:, 4:7])
    np.testing.assert_array_equal(rec.column("gz"), rows[:, 6])
    assert rec.accel.dtype == np.float64 and rec.accel.shape == (25588, 3)
    # No magnetometer or temperature columns: NaN rows.
    assert rec.mag.shape == (25588, 3) and np.isnan(rec.mag).all()
    assert np.isnan(rec.temp).all()
    assert rec.rate_hz == pytest.approx(50.0, rel=1e-9)
    assert rec.source == str(path)
    assert isinstance(rec.meta, dict)


def test_a_recording_without_time_or_imu_columns_names_what_it_has(calib_data):
    rec = microimu.read(calib_data / "mag_icm20948.csv")
    assert rec.columns == ["mx", "my", "mz"] and rec.rate_hz is None
    assert rec.mag.shape == (300, 3) and np.isfinite(rec.mag).all()
    with pytest.raises(microimu.Error, match="'t'.*columns are mx, my, mz"):
        rec.t
    with pytest.raises(microimu.Error, match="'ax'.*columns are mx, my, mz"):
        rec.accel
    with pytest.raises(microimu.Error, match='no column "nope"; its columns are mx, my, mz'):
        rec.column("nope")


def test_from_arrays_writes_and_reads_back_exactly(tmp_path):
    rng = np.random.default_rng(5)
    n = 500
    t = np.arange(n) / 640.0
    acc = rng.normal(size=(n, 3)) + [0.0, 0.0, 9.81]
    gyr = rng.normal(size=(n, 3)).astype(np.float32)  # converted
    mag = np.full((n, 3), np.nan)
    mag[::64] = rng.normal(size=(len(mag[::64]), 3)) * 40
    temp = 25 + rng.normal(size=n)
    ref = rng.normal(size=n)
    rec = microimu.Recording.from_arrays(
        t=t, accel=acc, gyro=gyr, mag=mag, temp=temp, meta={"rate_hz": 640, "note": "x"},
        columns={"x": ref},
    )
    assert rec.columns == ["t", "ax", "ay", "az", "gx", "gy", "gz", "mx", "my", "mz", "temp", "x"]
    assert rec.meta == {"rate_hz": "640", "note": "x"} and rec.rate_hz == 640.0
    assert rec.source is None
    out = tmp_path / "r.csv"
    rec.write(out)
    back = microimu.read(out)
    assert back.columns == rec.columns and back.meta == rec.meta
    np.testing.assert_array_equal(back.t, t)
    np.testing.assert_array_equal(back.accel, acc)
    np.testing.assert_array_equal(back.gyro, gyr.astype(np.float64))
    np.testing.assert_array_equal(back.mag, mag)  # NaN rows stay empty cells
    np.testing.assert_array_equal(back.temp, temp)
    np.testing.assert_array_equal(back.column("x"), ref)


def test_write_refuses_to_overwrite_the_input(tmp_path, calib_data):
    src = tmp_path / "in.csv"
    src.write_bytes((calib_data / "mag_icm20948.csv").read_bytes())
    rec = microimu.read(src)
    before = src.read_bytes()
    with pytest.raises(microimu.FileError, match="same file as the input"):
        rec.write(src)
    with pytest.raises(OSError):
        rec.write(tmp_path / "." / "in.csv")
    assert src.read_bytes() == before
    with pytest.raises(microimu.FileError, match="does not exist"):
        rec.write(tmp_path / "no" / "such" / "dir.csv")


def test_from_arrays_refuses_bad_input_naming_the_argument():
    t = np.arange(10) / 100
    a = np.zeros((10, 3))
    with pytest.raises(microimu.Error, match=r"accel: expected shape \(N, 3\).*got shape \(10, 2\)"):
        microimu.Recording.from_arrays(t=t, accel=np.zeros((10, 2)), gyro=a)
    with pytest.raises(microimu.Error, match="gyro has 9 rows but t has 10"):
        microimu.Recording.from_arrays(t=t, accel=a, gyro=a[:9])
    with pytest.raises(microimu.Error, match="t: row 3 .* non-decreasing"):
        microimu.Recording.from_arrays(t=t[[0, 1, 3, 2, 4, 5, 6, 7, 8, 9]], accel=a, gyro=a)
    bad = t.copy()
    bad[4] = np.nan
    with pytest.raises(microimu.Error, match="t: row 4 is NaN"):
        microimu.Recording.from_arrays(t=bad, accel=a, gyro=a)
    inf = a.copy()
    inf[7, 1] = np.inf
    with pytest.raises(microimu.Error, match="accel: row 7 column 1 is infinite"):
        microimu.Recording.from_arrays(t=t, accel=inf, gyro=a)
    with pytest.raises(microimu.Error, match="expected an array of numbers"):
        microimu.Recording.from_arrays(t=t, accel="abc", gyro=a)
    with pytest.raises(microimu.Error, match="cannot be a column name"):
        microimu.Recording.from_arrays(t=t, accel=a, gyro=a, columns={"a,b": t})
    with pytest.raises(microimu.Error, match="already given"):
        microimu.Recording.from_arrays(t=t, accel=a, gyro=a, columns={"ax": t})
    with pytest.raises(microimu.Error, match="metadata key"):
        microimu.Recording.from_arrays(t=t, accel=a, gyro=a, meta={"a=b": 1})


def test_read_refuses_missing_and_malformed_files(tmp_path):
    with pytest.raises(microimu.FileError, match="no such file") as e:
        microimu.read(tmp_path / "missing.csv")
    assert isinstance(e.value, OSError) and isinstance(e.value, ValueError)
    bad = tmp_path / "bad.csv"
    bad.write_text("t,ax\n0,1\n0.1,abc\n")
    with pytest.raises(microimu.Error, match=r"bad.csv:3 column 'ax'.*not a finite number"):
        microimu.read(bad)
    ragged = tmp_path / "ragged.csv"
    ragged.write_text("t,ax\n0,1\n0.1\n")
    with pytest.raises(microimu.Error, match=r"ragged.csv:3.*1 cells but the header has 2"):
        microimu.read(ragged)
    (tmp_path / "x.bin").write_bytes(b"\0" * 64)
    with pytest.raises(microimu.Error, match="--units applies to CSV"):
        microimu.read(tmp_path / "x.bin", units="g")
    with pytest.raises(microimu.Error, match="holds no IMU samples"):
        microimu.read(tmp_path / "x.bin")
    with pytest.raises(microimu.Error, match="path: expected a path"):
        microimu.read(42)


def test_simulate_equals_the_cli_run(tmp_path, basestation):
    out = tmp_path / "walk.csv"
    basestation("simulate", "walk", "--seed", "7", "--set", "duration_s=6",
                "--set", "channel.loss=0.02", "--out", out, "--raw", tmp_path / "walk.bin",
                "--quiet")
    rec, truth = microimu.simulate("walk", seed=7, duration_s=6, **{"channel.loss": 0.02})
    mine = tmp_path / "mine.csv"
    rec.write(mine)
    # The same samples and metadata, byte for byte.
    assert mine.read_bytes() == out.read_bytes()
    cli_truth = microimu.read(tmp_path / "walk.truth.csv")
    assert truth.columns == cli_truth.columns
    for c in truth.columns:
        np.testing.assert_array_equal(truth.column(c), cli_truth.column(c), err_msg=c)
    # The raw stream decodes to the same samples (the receive path of the live daemon).
    raw = microimu.read(tmp_path / "walk.bin")
    np.testing.assert_array_equal(raw.t, rec.t)
    np.testing.assert_array_equal(raw.accel, rec.accel)
    np.testing.assert_array_equal(raw.gyro, rec.gyro)
    # Lost packets are gaps in t; the truth has every sample.
    first = int(truth.meta["first_index"])
    k = np.round(rec.t * 640).astype(int) + first
    assert len(truth) > len(rec) and k[-1] < len(truth)
    np.testing.assert_array_equal(truth.column("sample")[k], k)


def test_simulate_is_reproducible_and_seeded():
    a, ta = microimu.simulate("static", seed=3, duration_s=1)
    b, tb = microimu.simulate("static", seed=3, duration_s=1)
    c, _ = microimu.simulate("static", seed=4, duration_s=1)
    np.testing.assert_array_equal(a.gyro, b.gyro)
    np.testing.assert_array_equal(ta.column("x"), tb.column("x"))
    assert not np.array_equal(a.gyro[:100], c.gyro[:100])
    assert a.meta["scenario"] == "static" and a.meta["seed"] == "3"
    assert set(microimu.scenarios()) >= {"static", "cube", "turntable", "mag-rotation",
                                          "climate-chamber", "walk"}


def test_simulate_refuses_unknown_scenarios_and_settings():
    with pytest.raises(microimu.Error, match="unknown scenario `nosuch`"):
        microimu.simulate("nosuch")
    with pytest.raises(microimu.Error, match="unknown key `channel.lossy`"):
        microimu.simulate("static", **{"channel.lossy": 0.1})
    with pytest.raises(microimu.Error, match="duration_s: expected a number, a bool or a str"):
        microimu.simulate("static", duration_s=[1])
