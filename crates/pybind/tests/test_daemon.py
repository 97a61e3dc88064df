"""microimu.Daemon: the daemon library's run with its live tap as per-device batches. Every
sample the daemon decoded reaches the iterator (when its queue and batches have room), equal to
what it collected and recorded; poses come with track=True; bad configurations are refused."""

import _thread
import threading

import numpy as np
import pytest

import microimu

# Room for every update and sample of a fast simulation (it produces seconds per interval).
ALL = {"max_samples_per_device": 1_000_000, "queue": 100_000}


def gather(d):
    batches = list(d)
    assert batches, "no batch"
    return batches


def test_every_sample_reaches_the_iterator_as_collected_and_recorded(tmp_path):
    mcap = tmp_path / "run.mcap"
    with microimu.Daemon(["sim:static,duration_s=2,seed=5"], record=mcap, collect=True,
                         **ALL) as d:
        batches = gather(d)
    s = d.summary
    assert d.finished and d.lost == 0 and d.lost_samples == 0
    (stream,) = s["streams"]
    (dev,) = stream["devices"]
    assert {b.address for b in batches} == {dev["address"]}
    assert all(b.receiver == 0 and b.stream == "sim:static,duration_s=2,seed=5" for b in batches)
    seqs = [b.seq for b in batches]
    assert seqs == sorted(seqs) and batches[-1].last
    t = np.concatenate([b.t for b in batches])
    acc = np.concatenate([b.accel for b in batches])
    gyr = np.concatenate([b.gyro for b in batches])
    idx = np.concatenate([b.index for b in batches])
    assert len(t) == dev["samples"] == s["tap"]["samples"] > 1200
    assert s["tap"]["samples_cut"] == 0 and all(b.samples_cut == 0 for b in batches)
    assert np.all(np.diff(idx) > 0)
    assert batches[-1].state["samples"] == dev["samples"]
    # 160 IMU packets (4 samples each) and 10 AUX packets a second of the device's time line.
    assert 150 < batches[-1].state["packets_per_s"] < 190
    # The collected recording: the same samples in SI units.
    (col,) = s["collected"]
    rec = col["recording"]
    np.testing.assert_array_equal(rec.t, t)
    np.testing.assert_array_equal(rec.accel, acc)
    np.testing.assert_array_equal(rec.gyro, gyr)
    # The recording reads back (through the same receive path) with the same samples.
    assert s["recording"]["path"] == str(mcap) and s["recording"]["failure"] is None
    back = microimu.read(mcap)
    np.testing.assert_array_equal(back.accel, acc)
    np.testing.assert_array_equal(back.gyro, gyr)
    # The simulation at rest: gravity, and a constant gyro offset (uncalibrated) with noise.
    assert np.linalg.norm(acc.mean(axis=0)) == pytest.approx(9.81, abs=0.2)
    assert gyr.std(axis=0).max() < 0.01


def test_a_simulation_gives_the_recording_of_simulate(tmp_path):
    with microimu.Daemon("sim:static,duration_s=2,seed=5", **ALL) as d:
        acc = np.concatenate([b.accel for b in d])
    rec, _ = microimu.simulate("static", seed=5, duration_s=2)
    np.testing.assert_array_equal(acc, rec.accel)


def test_tracking_gives_poses_in_the_batches(tmp_path):
    with microimu.Daemon(["sim:walk,duration_s=8,seed=2"], track=True, pose_every=5,
                         **ALL) as d:
        batches = gather(d)
    s = d.summary
    (live,) = s["live"]
    poses_t = np.concatenate([b.poses.t for b in batches])
    pos = np.concatenate([b.poses.position for b in batches])
    assert len(poses_t) == s["tap"]["poses"] > 0
    assert np.all(np.diff(poses_t) > 0)
    assert live["poses"] // 5 <= len(poses_t) <= live["poses"] // 5 + 1
    np.testing.assert_array_equal(pos[-1], live["last_position"])
    assert all(b.state["tracking"] for b in batches)
    assert batches[0].poses.quaternion.shape[1] == 4


def test_a_calibration_is_applied_live(tmp_path, calib_data):
    # The accelerometer section of another unit: the batches carry the corrected samples.
    xsens = microimu.read(calib_data / "xsens_imu_tk_50hz.csv")
    cal = microimu.Calibration(accel=microimu.calibrate_accel(xsens))
    path = tmp_path / "cal.toml"
    cal.save(path)
    for given in (cal, path):
        with microimu.Daemon(["sim:static,duration_s=1,seed=3"], calibration=given,
                             collect=True, **ALL) as d:
            batches = gather(d)
        raw = d.summary["collected"][0]["recording"]
        acc = np.concatenate([b.accel for b in batches])
        np.testing.assert_allclose(acc, cal.accel.apply(raw.accel), rtol=0, atol=1e-12)
        assert batches[0].state["calibrated"]
        assert d.summary["live"][0]["calibrated"]


def test_stop_ends_the_iteration_with_a_summary():
    d = microimu.Daemon(["sim:static,duration_s=600"], realtime=True)
    with d:
        for b in d:
            d.stop()
    assert d.finished and d.summary is not None
    assert 0 < d.summary["streams"][0]["devices"][0]["samples"] < 600 * 640
    # Joining again gives the same summary.
    assert d.join() is not None


def test_ctrl_c_stops_the_run_and_leaves_its_summary():
    d = microimu.Daemon(["sim:static,duration_s=600"], realtime=True)
    # Ctrl-C once samples flow, while the iterator waits for the next update.
    timer = threading.Timer(0.2, _thread.interrupt_main)
    with pytest.raises(KeyboardInterrupt):
        with d:
            for _ in d:
                if not timer.is_alive() and not timer.finished.is_set():
                    timer.start()
    timer.join()
    assert d.finished and d.summary["streams"][0]["failure"] is None
    assert 0 < d.summary["streams"][0]["devices"][0]["samples"] < 600 * 640


def test_without_a_with_block_join_runs_to_the_end():
    d = microimu.Daemon(["sim:static,duration_s=1"])
    assert repr(d) == "Daemon(not started)" and d.summary is None
    s = d.join()
    assert s["streams"][0]["devices"][0]["samples"] > 600
    assert repr(d) == "Daemon(finished)"


def test_bad_configurations_are_refused_naming_what_is_wrong(tmp_path):
    with pytest.raises(microimu.Error, match="sources: give at least one source"):
        microimu.Daemon([])
    with pytest.raises(microimu.Error, match='"pigeon:1".*no kind|pigeon'):
        microimu.Daemon(["pigeon:1"])
    with pytest.raises(microimu.Error, match="expected a list of source strings"):
        microimu.Daemon(42)
    with pytest.raises(microimu.Error, match="unknown scenario|nosuch"):
        microimu.Daemon(["sim:nosuch"]).start()
    with pytest.raises(microimu.Error, match="no such file"):
        with microimu.Daemon([f"file:{tmp_path / 'missing.bin'}"]):
            pass
    with pytest.raises(microimu.FileError, match="missing.toml"):
        microimu.Daemon(["sim:static"], calibration=tmp_path / "missing.toml")
    with pytest.raises(microimu.Error, match="filter and detector apply with track=True"):
        microimu.Daemon(["sim:static"], detector="shoe")
    with pytest.raises(microimu.Error, match='detector: unknown "magic"'):
        microimu.Daemon(["sim:static"], track=True, detector="magic")
    with pytest.raises(microimu.Error, match="duration_s: expected a positive"):
        microimu.Daemon(["sim:static"], duration_s=-1)
    with pytest.raises(microimu.Error, match="pose_every: expected at least 1"):
        microimu.Daemon(["sim:static"], pose_every=0)
    with pytest.raises(microimu.Error, match=r"x.mcap: the directory .* does not exist"):
        microimu.Daemon(["sim:static,duration_s=1"], record=tmp_path / "no" / "dir" / "x.mcap").start()
