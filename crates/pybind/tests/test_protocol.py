"""The wire protocol from Python: the committed byte-exact vectors, round trips through the
encoders and the stream decoder in any chunking, counters, refusals."""

import json
import random
from pathlib import Path

import numpy as np
import pytest

import microimu


def payload_from(p: dict):
    if p["type"] == "imu":
        return microimu.ImuPayload(
            p["first_counter"],
            [s["accel_raw"] for s in p["samples"]],
            [s["gyro_raw"] for s in p["samples"]],
        )
    if p["type"] == "aux":
        valid_mag = p["flags"] & 1
        valid_temps = p["flags"] & 2
        return microimu.AuxPayload(
            p["counter"],
            p["mag_raw"] if valid_mag else None,
            p["gyro_temp_raw"] if valid_temps else None,
            p["mcu_temp_adc"] if valid_temps else None,
        )
    fields = [
        "firmware_version",
        "accel_xyz_data_cfg",
        "gyro_dlpf_fs",
        "sample_rate_hz",
        "sample_clock_hz",
        "sample_period_ticks_x256",
        "cal_adc_15t30",
        "cal_adc_15t85",
        "uptime_ticks",
    ]
    return microimu.InfoPayload(**{f: p[f] for f in fields})


def packet_from(p: dict) -> microimu.RadioPacket:
    return microimu.RadioPacket(p["address"], p["sequence"], payload_from(p))


def check_packet(got: microimu.RadioPacket, p: dict) -> None:
    assert (got.address, got.sequence, got.packet_type) == (p["address"], p["sequence"], p["type"])
    pl = got.payload
    if p["type"] == "imu":
        assert isinstance(pl, microimu.ImuPayload)
        assert pl.first_counter == p["first_counter"]
        assert list(pl.counters) == p["counters"]
        np.testing.assert_array_equal(pl.accel_raw, [s["accel_raw"] for s in p["samples"]])
        np.testing.assert_array_equal(pl.gyro_raw, [s["gyro_raw"] for s in p["samples"]])
        assert pl.accel_raw.dtype == np.int16
    elif p["type"] == "aux":
        assert isinstance(pl, microimu.AuxPayload)
        assert (pl.counter, pl.flags) == (p["counter"], p["flags"])
        assert list(pl.mag_raw or []) == p["mag_raw"]
        assert (pl.gyro_temp_raw, pl.mcu_temp_adc) == (p["gyro_temp_raw"], p["mcu_temp_adc"])
    else:
        assert isinstance(pl, microimu.InfoPayload)
        for k, v in p.items():
            if k not in ("address", "sequence", "type"):
                assert getattr(pl, k) == v, k


def test_radio_vectors(proto_vectors: Path) -> None:
    vectors = json.loads(proto_vectors.read_text())["radio"]
    assert len(vectors) >= 10
    for v in vectors:
        data = bytes.fromhex(v["hex"])
        if "error" in v:
            with pytest.raises(microimu.Error, match=v["error"]):
                microimu.RadioPacket.decode(data)
            continue
        got = microimu.RadioPacket.decode(data)
        check_packet(got, v["packet"])
        built = packet_from(v["packet"])
        assert built == got
        assert built.encode() == data, v["name"]
        assert built.encode_without_crc() == data[:-2]


def test_usb_vectors(proto_vectors: Path) -> None:
    vectors = json.loads(proto_vectors.read_text())["usb"]
    assert len(vectors) >= 10
    for v in vectors:
        wire = bytes.fromhex(v["encoded_hex"])
        dec = microimu.StreamDecoder()
        out = dec.feed(wire, errors=True)
        assert len(out) == 1, v["name"]
        if "error" in v:
            assert isinstance(out[0], microimu.FrameError)
            assert out[0].code == v["error"], v["name"]
            assert dec.stats["frames_dropped"] == 1
            continue
        f = v["frame"]
        got = out[0]
        if f["kind"] == "status":
            assert isinstance(got, microimu.ReceiverStatus)
            want = microimu.ReceiverStatus(**{k: x for k, x in f.items() if k != "kind"})
        else:
            assert isinstance(got, microimu.Reception)
            assert (got.timestamp_us, got.rssi_raw, got.lqi_status) == (
                f["timestamp_us"],
                f["rssi_raw"],
                f["lqi_status"],
            )
            assert got.rssi_dbm == f["rssi_dbm"]
            assert got.crc_ok == bool(f["lqi_status"] & 0x80)
            assert got.lqi == f["lqi_status"] & 0x7F
            check_packet(got.packet, f["packet"])
            want = microimu.Reception(
                packet_from(f["packet"]), f["timestamp_us"], f["rssi_raw"], f["lqi_status"]
            )
        assert got == want
        assert want.encode() == wire, v["name"]
        assert dec.stats["frames_ok"] == 1


def test_stream_vector_in_every_chunking(proto_vectors: Path) -> None:
    v = json.loads(proto_vectors.read_text())["stream"][0]
    data = bytes.fromhex(v["hex"])

    def results(chunks) -> list[str]:
        dec = microimu.StreamDecoder()
        out = []
        for c in chunks:
            for f in dec.feed(c, errors=True):
                out.append(f.code if isinstance(f, microimu.FrameError) else "ok:radio")
        s = dec.stats
        assert s["bytes_received"] == len(data)
        assert s["bytes_received"] == s["bytes_accepted"] + s["bytes_discarded"] + dec.pending_len
        return out

    assert results([data]) == v["results"]
    assert results([data[i : i + 1] for i in range(len(data))]) == v["results"]
    rng = random.Random(3)
    for _ in range(20):
        cuts = sorted(rng.sample(range(1, len(data)), 5))
        parts = [data[a:b] for a, b in zip([0] + cuts, cuts + [len(data)])]
        assert results(parts) == v["results"]


def imu_packet(k: int) -> microimu.RadioPacket:
    accel = [[k % 100, -k % 50, 2048], [1, 2, 3], [-8192, 8191, 0], [k % 7, 0, -1]]
    gyro = [[-32768, 32767, k], [0, 0, 0], [10, -10, 5], [1, 1, 1]]
    return microimu.RadioPacket(1 + k % 3, k % 256, microimu.ImuPayload((4 * k) % 65536, accel, gyro))


def test_round_trip_of_a_long_stream_with_status_and_corruption() -> None:
    frames = []
    for k in range(300):
        frames.append(microimu.Reception(imu_packet(k), timestamp_us=1000 * k, rssi_raw=-40 + k % 5))
        if k % 50 == 0:
            frames.append(microimu.ReceiverStatus(timestamp_us=1000 * k, packets_forwarded=k))
        if k % 30 == 0:
            frames.append(
                microimu.Reception(
                    microimu.RadioPacket(2, k % 256, microimu.AuxPayload(k, [k, -k, 7], -13200, 2400))
                )
            )
        if k % 100 == 0:
            frames.append(microimu.Reception(microimu.RadioPacket(3, 0, microimu.InfoPayload(uptime_ticks=k))))
    wire = b"".join(f.encode() for f in frames)
    dec = microimu.StreamDecoder()
    got = []
    pos = 0
    rng = random.Random(5)
    while pos < len(wire):
        n = rng.randint(1, 200)
        got += dec.feed(bytearray(wire[pos : pos + n]))
        pos += n
    assert got == frames
    assert dec.stats["frames_ok"] == len(frames) and dec.stats["frames_dropped"] == 0
    # One flipped byte inside a frame costs that frame only.
    first = frames[0].encode()
    broken = bytearray(first)
    broken[5] ^= 0x10
    out = dec.feed(bytes(broken) + frames[1].encode(), errors=True)
    assert isinstance(out[0], microimu.FrameError) and out[1] == frames[1]
    assert dec.stats["frames_dropped"] == 1
    assert dec.feed(bytes(broken)) == []  # without errors=True, counted only
    assert dec.stats["frames_dropped"] == 2
    # An incomplete frame waits for its delimiter; reset() drops it.
    dec.feed(first[:10])
    assert dec.pending_len == 10
    dec.reset()
    assert dec.pending_len == 0 and dec.feed(first[10:], errors=True)[0].code != ""


def test_payload_accessors_and_defaults() -> None:
    info = microimu.InfoPayload()
    assert (info.sample_rate_hz, info.sample_clock_hz) == (640, 32768)
    assert info.sample_period_s == pytest.approx(1 / 640, rel=1e-3)
    assert microimu.InfoPayload(sample_clock_hz=0).sample_period_s is None
    aux = microimu.AuxPayload(5)
    assert aux.flags == 0 and aux.mag_raw is None and aux.gyro_temp_raw is None
    aux = microimu.AuxPayload(5, mag_raw=[1, 2, 3])
    assert aux.flags == 1 and aux.mag_raw == [1, 2, 3] and aux.mcu_temp_adc is None
    imu = microimu.ImuPayload(65534, np.zeros((4, 3), dtype=int), np.ones((4, 3), dtype=np.int16))
    assert list(imu.counters) == [65534, 65535, 0, 1]
    p = microimu.RadioPacket(9, 1, imu)
    assert p.packet_type == "imu" and p.payload == imu and "0x09" in repr(p)


def test_bad_input_is_refused() -> None:
    zeros = [[0, 0, 0]] * 4
    imu = microimu.ImuPayload(0, zeros, zeros)
    for address in (0, 255):
        with pytest.raises(microimu.Error, match="broadcast"):
            microimu.RadioPacket(address, 0, imu)
    with pytest.raises(microimu.Error, match="accel_raw"):
        microimu.ImuPayload(0, [[8192, 0, 0]] + zeros[:3], zeros)
    with pytest.raises(microimu.Error, match="accel_raw"):
        microimu.ImuPayload(0, zeros[:3], zeros)
    with pytest.raises(microimu.Error, match="gyro_raw"):
        microimu.ImuPayload(0, zeros, [[0, 0]] * 4)
    with pytest.raises(microimu.Error, match="gyro_raw"):
        microimu.ImuPayload(0, zeros, "abc")
    with pytest.raises(microimu.Error, match="both or neither"):
        microimu.AuxPayload(0, None, 100, None)
    with pytest.raises(microimu.Error, match="payload"):
        microimu.RadioPacket(1, 0, "imu")
    with pytest.raises(microimu.Error, match="bad_length"):
        microimu.RadioPacket.decode(b"\x01\x02")
    # Values that do not fit the field are Python's OverflowError; wrong types TypeError.
    with pytest.raises(OverflowError):
        microimu.ImuPayload(70000, zeros, zeros)
    with pytest.raises(OverflowError):
        microimu.RadioPacket(1, 256, imu)
    with pytest.raises(TypeError):
        microimu.StreamDecoder().feed("text")
