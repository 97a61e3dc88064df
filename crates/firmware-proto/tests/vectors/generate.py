#!/usr/bin/env python3
"""Writes protocol_v1.json, the byte-exact test vectors of the microimu wire protocol v1.

An implementation independent of the Rust crate: bitwise CRCs and a textbook COBS encoder,
both written from the specs (reveng catalogue; Cheshire & Baker 1999), so the Rust tests
compare two implementations rather than one with itself. Standard library only.

    python3 crates/firmware-proto/tests/vectors/generate.py   # rewrites the JSON beside it
"""
import json
import pathlib
import struct


def crc16(data: bytes, poly: int, init: int = 0xFFFF) -> int:
    """Unreflected CRC-16 with xorout 0, MSB first (CRC-16/CMS: 0x8005; IBM-3740: 0x1021)."""
    crc = init
    for byte in data:
        crc ^= byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ poly) & 0xFFFF if crc & 0x8000 else (crc << 1) & 0xFFFF
    return crc


def cms(data: bytes) -> int:
    return crc16(data, 0x8005)


def ibm3740(data: bytes) -> int:
    return crc16(data, 0x1021)


def cobs_encode(data: bytes) -> bytes:
    out = bytearray()
    block = bytearray()
    for byte in data:
        if byte == 0:
            out.append(len(block) + 1)
            out += block
            block.clear()
        else:
            block.append(byte)
            if len(block) == 254:
                out.append(255)
                out += block
                block.clear()
    out.append(len(block) + 1)
    out += block
    return bytes(out)


def cobs_decode(data: bytes):
    """The decoded bytes, or None if `data` (without delimiter) is not valid COBS."""
    out = bytearray()
    i = 0
    while i < len(data):
        code = data[i]
        if code == 0 or i + code > len(data):
            return None
        out += data[i + 1:i + code]
        i += code
        if code != 255 and i < len(data):
            out.append(0)
    return bytes(out)


def classify_bad_run(run: bytes) -> str:
    """Error code of a run that is not a valid frame: COBS first, then the USB CRC."""
    dec = cobs_decode(run)
    if dec is None:
        return "bad_cobs"
    assert ibm3740(dec) != 0, "vector run unexpectedly valid"
    return "bad_usb_crc"


def accel_word(count: int) -> bytes:
    return struct.pack(">h", count << 2)


def radio_frame(address: int, ptype: int, sequence: int, payload: bytes, version: int = 1) -> bytes:
    body = bytes([address, (version << 4) | ptype, sequence]) + payload
    return bytes([len(body)]) + body


def with_cms(frame: bytes) -> bytes:
    return frame + struct.pack(">H", cms(frame))


def imu_vector():
    samples = [
        ([0, 0, 2048], [0, 0, 0]),
        ([-8192, 8191, -1], [-32768, 32767, -1]),
        ([123, -456, 2047], [14, -144, 28750]),
        ([1, 2, 3], [1000, -1000, 0]),
    ]
    first = 0xFFFE
    payload = struct.pack("<H", first)
    js = []
    for accel, gyro in samples:
        a = b"".join(accel_word(c) for c in accel)
        g = struct.pack(">3h", *gyro)
        payload += a + g
        js.append({"accel_hex": a.hex(), "gyro_hex": g.hex(), "accel_raw": accel, "gyro_raw": gyro})
    frame = radio_frame(0x01, 1, 0xFF, payload)
    packet = {
        "address": 0x01,
        "sequence": 0xFF,
        "type": "imu",
        "first_counter": first,
        "counters": [0xFFFE, 0xFFFF, 0, 1],
        "samples": js,
    }
    return frame, packet


def aux_vector():
    mag = struct.pack(">3h", 2047, -2048, -1)
    gyro_temp = struct.pack(">h", -13200)
    payload = struct.pack("<HB", 1234, 0x03) + mag + gyro_temp + struct.pack("<H", 2400)
    frame = radio_frame(0xFE, 2, 0x00, payload)
    packet = {
        "address": 0xFE,
        "sequence": 0,
        "type": "aux",
        "counter": 1234,
        "flags": 3,
        "mag_hex": mag.hex(),
        "mag_raw": [2047, -2048, -1],
        "gyro_temp_hex": gyro_temp.hex(),
        "gyro_temp_raw": -13200,
        "mcu_temp_adc": 2400,
    }
    return frame, packet


def info_vector():
    fields = dict(
        firmware_version=0x0102,
        accel_xyz_data_cfg=0x01,
        gyro_dlpf_fs=0x19,
        sample_rate_hz=640,
        sample_clock_hz=32768,
        sample_period_ticks_x256=13107,
        cal_adc_15t30=2269,
        cal_adc_15t85=2650,
        uptime_ticks=0xDEADBEEF,
    )
    payload = struct.pack("<HBBHIHHHI", *fields.values())
    assert len(payload) == 20
    frame = radio_frame(0x42, 3, 0x07, payload)
    packet = {"address": 0x42, "sequence": 7, "type": "info", **fields}
    return frame, packet


def usb_radio(timestamp_us: int, rssi: int, lqi: int, frame: bytes) -> bytes:
    body = bytes([0x01]) + struct.pack("<IbB", timestamp_us, rssi, lqi) + frame
    return body + struct.pack(">H", ibm3740(body))


def usb_status(*words: int) -> bytes:
    body = bytes([0x02]) + struct.pack("<5I", *words)
    return body + struct.pack(">H", ibm3740(body))


def wire(decoded: bytes) -> bytes:
    return cobs_encode(decoded) + b"\x00"


def reseal_usb(body: bytes) -> bytes:
    return body + struct.pack(">H", ibm3740(body))


def main():
    imu, imu_p = imu_vector()
    aux, aux_p = aux_vector()
    info, info_p = info_vector()

    radio = [
        {"name": "imu", "hex": with_cms(imu).hex(), "packet": imu_p},
        {"name": "aux", "hex": with_cms(aux).hex(), "packet": aux_p},
        {"name": "info", "hex": with_cms(info).hex(), "packet": info_p},
    ]
    bad_crc = bytearray(with_cms(aux))
    bad_crc[5] ^= 0x10
    radio += [
        {"name": "flipped bit", "hex": bad_crc.hex(), "error": "bad_radio_crc"},
        {"name": "truncated", "hex": with_cms(aux)[:-1].hex(), "error": "bad_length"},
        {"name": "broadcast address 0xff",
         "hex": with_cms(radio_frame(0xFF, 2, 0, aux[4:])).hex(), "error": "bad_address"},
        {"name": "broadcast address 0x00",
         "hex": with_cms(radio_frame(0x00, 2, 0, aux[4:])).hex(), "error": "bad_address"},
        {"name": "version 2", "hex": with_cms(radio_frame(0x01, 2, 0, aux[4:], version=2)).hex(),
         "error": "unknown_version"},
        {"name": "type 4", "hex": with_cms(radio_frame(0x01, 4, 0, aux[4:])).hex(),
         "error": "unknown_packet_type"},
        {"name": "aux header on imu-sized payload",
         "hex": with_cms(radio_frame(0x01, 2, 0, imu[4:])).hex(), "error": "bad_length"},
        {"name": "empty", "hex": "", "error": "bad_length"},
    ]

    rx = [
        ("imu", usb_radio(0x12345678, -40, 0x80 | 0x21, imu), imu_p),
        ("aux", usb_radio(0xFFFFFFFF, 0x7F, 0x80, aux), aux_p),
        ("info", usb_radio(0, -128, 0xFF, info), info_p),
    ]
    usb = []
    for name, dec, packet in rx:
        ts, rssi, lqi = struct.unpack("<IbB", dec[1:7])
        usb.append({
            "name": f"radio {name}",
            "decoded_hex": dec.hex(),
            "encoded_hex": wire(dec).hex(),
            "frame": {"kind": "radio", "timestamp_us": ts, "rssi_raw": rssi,
                      "rssi_dbm": rssi / 2 - 74, "lqi_status": lqi, "packet": packet},
        })
    status_words = (1_000_000, 160, 3, 1, 0)
    st = usb_status(*status_words)
    usb.append({
        "name": "status",
        "decoded_hex": st.hex(),
        "encoded_hex": wire(st).hex(),
        "frame": {"kind": "status", **dict(zip(
            ["timestamp_us", "packets_forwarded", "radio_crc_failures",
             "radio_format_failures", "rx_fifo_overflows"], status_words))},
    })
    bad = bytearray(st)
    bad[6] ^= 0x01
    unknown_kind = reseal_usb(bytes([0x03]) + st[1:-2])
    short_status = reseal_usb(st[:-3])
    inner_version = reseal_usb(rx[1][1][:9] + bytes([0x21]) + rx[1][1][10:-2])
    inner_length = reseal_usb(rx[1][1][:-3])
    bad_cobs = bytearray(wire(st))
    bad_cobs[0] = 0x30  # first code points past the end of the frame
    usb += [
        {"name": "usb crc", "encoded_hex": wire(bytes(bad)).hex(), "error": "bad_usb_crc"},
        {"name": "unknown kind", "encoded_hex": wire(unknown_kind).hex(), "error": "unknown_kind"},
        {"name": "short status", "encoded_hex": wire(short_status).hex(), "error": "bad_length"},
        {"name": "radio frame version 2", "encoded_hex": wire(inner_version).hex(),
         "error": "unknown_version"},
        {"name": "radio frame truncated", "encoded_hex": wire(inner_length).hex(),
         "error": "bad_length"},
        {"name": "bad cobs", "encoded_hex": bytes(bad_cobs).hex(), "error": "bad_cobs"},
        {"name": "overlong", "encoded_hex": (b"\x11" * 100 + b"\x00").hex(),
         "error": "frame_too_long"},
    ]

    good = [wire(r[1]) for r in rx] + [wire(st)]
    stream_hex = (b"\x37\x99garbage" + b"\x00" + good[0] + b"\x00\x00" + good[1]
                  + good[2][:10] + good[3] + good[2])
    stream = [{
        "name": "garbage, empty frames, a cut frame",
        "hex": stream_hex.hex(),
        "results": ["bad_cobs", "ok:radio", "ok:radio",
                    classify_bad_run(good[2][:10] + good[3][:-1]), "ok:radio"],
        "note": "the cut INFO frame merges with the status frame after it into one bad run",
    }]

    doc = {
        "description": "microimu wire protocol v1 test vectors; hex strings are the bytes, "
                       "errors are DecodeError::code() names. Generated by generate.py.",
        "crc": [
            {"name": "CRC-16/CMS", "role": "radio", "input_ascii": "123456789",
             "check": cms(b"123456789")},
            {"name": "CRC-16/IBM-3740", "role": "usb", "input_ascii": "123456789",
             "check": ibm3740(b"123456789")},
        ],
        "radio": radio,
        "usb": usb,
        "stream": stream,
    }
    assert doc["crc"][0]["check"] == 0xAEE7 and doc["crc"][1]["check"] == 0x29B1
    out = pathlib.Path(__file__).with_name("protocol_v1.json")
    out.write_text(json.dumps(doc, indent=1) + "\n")


if __name__ == "__main__":
    main()
