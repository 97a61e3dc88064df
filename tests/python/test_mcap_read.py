"""Reads MCAP files written by our recorder with the reference Python readers (PyPI `mcap` and
`mcap-ros2-support`, the ROS 2 CDR decoder Foxglove's tooling uses), so the files are checked
against an implementation that is not ours.

The files come from the Rust example `crates/recording/examples/mcap_sample.rs` (its doc comment
states the content checked here); the killed-writer case also runs `basestation mcap recover`.
Run: `python -m pytest tests/python/test_mcap_read.py` from the repository root (needs cargo).
"""

import json
import os
import subprocess
from collections import Counter
from pathlib import Path

# Plain imports: a reader that cannot be imported is a failed check, never a skipped one.
import mcap.exceptions as mcap_exceptions
import mcap.reader as mcap_reader
import mcap.records as mcap_records
import mcap.stream_reader as mcap_stream
import mcap_ros2.decoder as ros2_decoder
import pytest

ROOT = Path(__file__).resolve().parents[2]
T0 = 1_700_000_000_000_000_000


def cargo(*args: str) -> subprocess.CompletedProcess:
    # The test profile is what `cargo test --all-targets` already built, so this reuses it.
    cmd = ["cargo", "run", "--quiet", "--profile", "test", *args]
    return subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=1800)


def sample(path: Path, *extra: str) -> Path:
    r = cargo("-p", "recording", "--example", "mcap_sample", "--", str(path), *extra)
    assert r.returncode == 0, r.stderr
    return path


@pytest.fixture(scope="module")
def finished(tmp_path_factory) -> Path:
    return sample(tmp_path_factory.mktemp("mcap") / "sample.mcap")


def decoded(path: Path):
    with open(path, "rb") as f:
        reader = mcap_reader.make_reader(f, decoder_factories=[ros2_decoder.DecoderFactory()])
        for schema, channel, message, msg in reader.iter_decoded_messages(
            topics=["/imu/7/imu", "/imu/7/mag", "/imu/7/temperature", "/imu/7/pose"]
        ):
            yield channel.topic, message, msg


def test_counts_per_topic(finished):
    with open(finished, "rb") as f:
        reader = mcap_reader.make_reader(f)
        summary = reader.get_summary()
        assert summary is not None, "the finished file must have a summary section"
        by_id = {c.id: c.topic for c in summary.channels.values()}
        counts = {by_id[i]: n for i, n in summary.statistics.channel_message_counts.items()}
    assert counts == {
        "/usb/raw": 1600,
        "/imu/7/imu": 6400,
        "/imu/7/mag": 100,
        "/imu/7/temperature": 100,
        "/imu/7/pose": 40,
        "/link/stats": 10,
    }
    # The index agrees with a full linear pass.
    with open(finished, "rb") as f:
        seen = Counter(ch.topic for _, ch, _ in mcap_reader.make_reader(f).iter_messages())
    assert dict(seen) == counts


def test_ros2_messages_decode_to_the_written_values(finished):
    imu = []
    mags, temps, poses = [], [], []
    for topic, message, msg in decoded(finished):
        if topic == "/imu/7/imu":
            imu.append((message, msg))
        elif topic == "/imu/7/mag":
            mags.append(msg)
        elif topic == "/imu/7/temperature":
            temps.append(msg)
        else:
            poses.append(msg)
    assert len(imu) == 6400
    for i, (message, msg) in enumerate(imu):
        assert msg.angular_velocity.x == pytest.approx(0.001 * i, abs=1e-12)
        assert msg.angular_velocity.y == -0.5 and msg.angular_velocity.z == 0.25
        assert msg.linear_acceleration.z == 9.81
        assert msg.orientation_covariance[0] == -1.0
        stamp = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
        assert stamp == T0 + i * 1_562_500
        assert msg.header.frame_id == "imu_7"
        assert message.sequence == (i // 4) % 256
    assert all(m.magnetic_field.x == pytest.approx(20e-6) for m in mags)
    assert all(m.magnetic_field.z == pytest.approx(-40e-6) for m in mags)
    assert [round(t.temperature, 6) for t in temps] == [round(25 + 0.01 * j, 6) for j in range(100)]
    assert [p.pose.position.x for p in poses] == pytest.approx([0.1 * j for j in range(40)])
    assert all(p.pose.orientation.w == 1.0 for p in poses)


def test_raw_bytes_and_metadata(finished):
    with open(finished, "rb") as f:
        reader = mcap_reader.make_reader(f)
        raw = [(m.log_time, m.data) for _, _, m in reader.iter_messages(topics=["/usb/raw"])]
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
        stats = [json.loads(m.data) for _, _, m in reader.iter_messages(topics=["/link/stats"])]
    assert len(raw) == 1600
    for k, (t, data) in enumerate(raw):
        assert t == T0 + k * 6_250_000
        assert data == bytes([k % 256, (k // 256) % 256, 0xA5])
    assert meta["session"]["start_time"] == "2023-11-14T22:13:20.000000000Z"
    assert meta["device/7"]["firmware_version"] == "1"
    assert "bias_radps" in meta["calibration"]["toml"]
    assert [s["packets_received"] for s in stats] == [160 * j for j in range(10)]


def test_killed_writer_file_streams_and_recovers(tmp_path):
    killed = sample(tmp_path / "killed.mcap", "--kill")
    # No summary or footer: a streaming reader still gets every flushed message.
    n = 0
    with open(killed, "rb") as f:
        try:
            for r in mcap_stream.StreamReader(f, skip_magic=False).records:
                n += isinstance(r, mcap_records.Message)
        except mcap_exceptions.EndOfFile:
            pass  # the file has no footer: that is where the stream ends
    assert n == 1600 + 6400 + 100 + 100 + 40 + 10
    fixed = tmp_path / "fixed.mcap"
    r = cargo("-p", "basestation", "--", "mcap", "recover", str(killed), "--out", str(fixed))
    # The writer flushed before it died, so nothing was lost: exit 0, not 3.
    assert r.returncode == 0, r.stderr
    with open(fixed, "rb") as f:
        reader = mcap_reader.make_reader(f)
        assert reader.get_summary().statistics.message_count == n
    # And truncating inside the last chunk makes recover report loss with exit code 3. Walk the
    # top-level records (opcode u8, length u64 LE) to find it; chunks have opcode 0x06.
    data = killed.read_bytes()
    pos, last_chunk = 8, None
    while pos + 9 <= len(data):
        opcode, length = data[pos], int.from_bytes(data[pos + 1 : pos + 9], "little")
        if opcode == 0x06:
            last_chunk = (pos, length)
        pos += 9 + length
    assert last_chunk is not None
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: last_chunk[0] + 9 + last_chunk[1] // 2])
    r = cargo("-p", "basestation", "--", "mcap", "recover", str(cut), "--out", str(tmp_path / "c.mcap"))
    assert r.returncode == 3, r.stderr
    r = cargo("-p", "basestation", "--", "mcap", "doctor", str(cut))
    assert r.returncode == 1
    assert "file ends inside a chunk" in r.stderr


def test_daemon_live_poses_and_receivers_decode(tmp_path):
    """A daemon recording of two receivers with live tracking: every topic decodes with the
    reference ROS 2 decoder, each receiver keeps its own topics, and the poses of a unit at rest
    stay at the origin with unit quaternions. Both receivers hear the same calibrated unit (seed 1,
    the calibration's own): which of two concurrent sources becomes receiver 0 depends on whose
    first frame is recorded first."""
    rec = tmp_path / "live.mcap"
    cal = ROOT / "crates/basestation/tests/data/model_calibration.toml"
    r = cargo(
        "-p", "basestation", "--bin", "basestation", "--", "run", "--quiet", "--track",
        "--calibration", str(cal),
        "--source", "sim:static,duration_s=4,seed=1",
        "--source", "sim:static,duration_s=4,seed=1",
        "--record", str(rec),
    )
    assert r.returncode == 0, r.stderr
    poses = Counter()
    with open(rec, "rb") as f:
        reader = mcap_reader.make_reader(f, decoder_factories=[ros2_decoder.DecoderFactory()])
        topics = {c.topic for c in reader.get_summary().channels.values()}
        assert {"/usb/raw", "/rx1/usb/raw", "/imu/1/imu", "/rx1/imu/1/imu",
                "/imu/1/pose", "/rx1/imu/1/pose"} <= topics, topics
        for _, channel, _, msg in reader.iter_decoded_messages(topics=["/imu/1/pose", "/rx1/imu/1/pose"]):
            poses[channel.topic] += 1
            p, q = msg.pose.position, msg.pose.orientation
            assert max(abs(p.x), abs(p.y), abs(p.z)) < 0.01, (channel.topic, p)
            assert abs(q.w**2 + q.x**2 + q.y**2 + q.z**2 - 1) < 1e-9
            assert msg.header.frame_id == "nav"
        # The daemon encodes IMU messages without the generic serializer: the reference decoder
        # must read them as sensor_msgs/Imu (a unit at rest: |a| ≈ g, orientation unknown).
        imu = 0
        for _, _, _, msg in reader.iter_decoded_messages(topics=["/imu/1/imu"]):
            a = msg.linear_acceleration
            assert abs((a.x**2 + a.y**2 + a.z**2) ** 0.5 - 9.81) < 0.3, a
            assert msg.orientation_covariance[0] == -1.0 and msg.header.frame_id == "imu"
            imu += 1
        assert imu > 2500, imu
    # 4 s at 640 Hz, every 10th pose recorded (the tracker's delay is flushed at the end).
    for t in ["/imu/1/pose", "/rx1/imu/1/pose"]:
        assert 250 <= poses[t] <= 257, poses
