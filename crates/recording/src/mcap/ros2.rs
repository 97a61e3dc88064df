//! ROS 2 messages written to MCAP: their CDR encoding (via the `cdr` crate) and their `ros2msg`
//! schema texts, so Foxglove, Rerun and the ROS 2 decoders read them without our code.
//!
//! Field order and types follow the `.msg` definitions exactly: CDR has no field names, so the
//! struct layout *is* the wire format. Units are ROS's (REP 103): m/s², rad/s, tesla, °C, m.

use serde::{Deserialize, Serialize};

/// `builtin_interfaces/msg/Time`: seconds and nanoseconds since the Unix epoch.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Time {
    /// Whole seconds.
    pub sec: i32,
    /// Nanoseconds, 0..1e9.
    pub nanosec: u32,
}

impl Time {
    /// From nanoseconds since the Unix epoch (saturates past 2038 since `sec` is `i32` in ROS 2).
    pub fn from_ns(ns: u64) -> Self {
        let sec = (ns / 1_000_000_000).min(i32::MAX as u64) as i32;
        Self {
            sec,
            nanosec: (ns % 1_000_000_000) as u32,
        }
    }

    /// Nanoseconds since the Unix epoch (negative seconds clamp to 0).
    pub fn to_ns(self) -> u64 {
        u64::try_from(self.sec).unwrap_or(0) * 1_000_000_000 + u64::from(self.nanosec)
    }
}

/// `std_msgs/msg/Header`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Header {
    /// Time of the measurement.
    pub stamp: Time,
    /// Coordinate frame of the data (`imu_<addr>` for our sensors).
    pub frame_id: String,
}

/// `geometry_msgs/msg/Vector3`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Vector3 {
    /// x component.
    pub x: f64,
    /// y component.
    pub y: f64,
    /// z component.
    pub z: f64,
}

impl From<[f64; 3]> for Vector3 {
    fn from(v: [f64; 3]) -> Self {
        Self {
            x: v[0],
            y: v[1],
            z: v[2],
        }
    }
}

/// `geometry_msgs/msg/Point`, m.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Point {
    /// x, m.
    pub x: f64,
    /// y, m.
    pub y: f64,
    /// z, m.
    pub z: f64,
}

/// `geometry_msgs/msg/Quaternion` (ROS order x, y, z, w).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Quaternion {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
    /// w (scalar part).
    pub w: f64,
}

impl Default for Quaternion {
    fn default() -> Self {
        Self {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        }
    }
}

/// `geometry_msgs/msg/Pose`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Pose {
    /// Position, m.
    pub position: Point,
    /// Attitude, body to navigation frame.
    pub orientation: Quaternion,
}

/// `sensor_msgs/msg/Imu`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Imu {
    /// Stamp and frame.
    pub header: Header,
    /// Attitude; meaningless when `orientation_covariance[0] == -1`.
    pub orientation: Quaternion,
    /// Row-major 3×3, rad²; `[-1, 0, …]` = no orientation estimate (ROS convention).
    pub orientation_covariance: [f64; 9],
    /// Angular rate, rad/s.
    pub angular_velocity: Vector3,
    /// Row-major 3×3, (rad/s)²; all zero = unknown.
    pub angular_velocity_covariance: [f64; 9],
    /// Specific force, m/s² (includes gravity, as ROS expects).
    pub linear_acceleration: Vector3,
    /// Row-major 3×3, (m/s²)²; all zero = unknown.
    pub linear_acceleration_covariance: [f64; 9],
}

impl Imu {
    /// A message with rates and accelerations only: orientation marked unknown, covariances
    /// unknown.
    pub fn without_orientation(header: Header, gyro_radps: [f64; 3], accel_mps2: [f64; 3]) -> Self {
        let mut orientation_covariance = [0.0; 9];
        orientation_covariance[0] = -1.0;
        Self {
            header,
            orientation: Quaternion::default(),
            orientation_covariance,
            angular_velocity: gyro_radps.into(),
            angular_velocity_covariance: [0.0; 9],
            linear_acceleration: accel_mps2.into(),
            linear_acceleration_covariance: [0.0; 9],
        }
    }
}

/// `sensor_msgs/msg/MagneticField`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MagneticField {
    /// Stamp and frame.
    pub header: Header,
    /// Field, **tesla** (1 µT = 1e-6 T).
    pub magnetic_field: Vector3,
    /// Row-major 3×3, T²; all zero = unknown.
    pub magnetic_field_covariance: [f64; 9],
}

/// `sensor_msgs/msg/Temperature`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Temperature {
    /// Stamp and frame.
    pub header: Header,
    /// Temperature, °C.
    pub temperature: f64,
    /// Variance, °C²; 0 = unknown.
    pub variance: f64,
}

/// `geometry_msgs/msg/PoseStamped`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PoseStamped {
    /// Stamp and the frame the pose is expressed in.
    pub header: Header,
    /// Position (m) and attitude.
    pub pose: Pose,
}

/// Encodes `msg` as ROS 2 CDR (little-endian, with the 4-byte encapsulation header) into `out`,
/// which is cleared first so the caller can reuse one buffer.
pub fn encode<T: Serialize>(msg: &T, out: &mut Vec<u8>) -> Result<(), cdr::Error> {
    out.clear();
    cdr::serialize_into::<_, _, _, cdr::CdrLe>(&mut *out, msg, cdr::Infinite)
}

/// The values of a `sensor_msgs/Imu` without orientation: what the daemon has per sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImuValues<'a> {
    /// Time of the sample.
    pub stamp: Time,
    /// Coordinate frame.
    pub frame_id: &'a str,
    /// Angular rate, rad/s.
    pub gyro_radps: [f64; 3],
    /// Specific force, m/s².
    pub accel_mps2: [f64; 3],
}

/// Appends the encapsulation and a `std_msgs/Header` to `out`, padded to the 8-byte alignment
/// (counted from the message's start) of the doubles that follow (`body` bytes of them,
/// reserved).
fn encode_header(stamp: Time, frame_id: &str, body: usize, out: &mut Vec<u8>) {
    out.reserve(len_bound(frame_id, body));
    // Encapsulation header: CDR little-endian, options 0. Alignment counts from after it.
    let start = out.len() + 4;
    out.extend_from_slice(&[0x00, 0x01, 0x00, 0x00]);
    out.extend_from_slice(&stamp.sec.to_le_bytes());
    out.extend_from_slice(&stamp.nanosec.to_le_bytes());
    let len = u32::try_from(frame_id.len() + 1).unwrap_or(u32::MAX);
    out.extend_from_slice(&len.to_le_bytes());
    out.extend_from_slice(frame_id.as_bytes());
    out.push(0);
    while !(out.len() - start).is_multiple_of(8) {
        out.push(0);
    }
}

/// At least the CDR length of a message with a header of `frame_id` and `body` bytes of
/// doubles (the encapsulation, stamp, string length, string with its NUL and up to 7 bytes of
/// padding).
fn len_bound(frame_id: &str, body: usize) -> usize {
    4 + 8 + 4 + frame_id.len() + 8 + body
}

/// At least the length [`encode_imu_without_orientation`] appends for `v`.
pub(crate) fn imu_len_bound(v: &ImuValues<'_>) -> usize {
    len_bound(v.frame_id, 37 * 8)
}

/// At least the length [`encode_pose`] appends for `v`.
pub(crate) fn pose_len_bound(v: &PoseValues<'_>) -> usize {
    len_bound(v.frame_id, 7 * 8)
}

/// The values of a `geometry_msgs/msg/PoseStamped`, for [`encode_pose`].
#[derive(Debug, Clone, Copy)]
pub struct PoseValues<'a> {
    /// Time of the pose.
    pub stamp: Time,
    /// Coordinate frame.
    pub frame_id: &'a str,
    /// Position, m.
    pub position_m: [f64; 3],
    /// Attitude quaternion in ROS order (x, y, z, w).
    pub orientation_xyzw: [f64; 4],
}

/// Appends the CDR `PoseStamped` of `v` to `out`, the same bytes as [`encode`] gives: the
/// daemon writes one per tracked device every `pose_every` samples. Appending lets the
/// recorder encode straight into its chunk.
pub fn encode_pose(v: &PoseValues<'_>, out: &mut Vec<u8>) {
    encode_header(v.stamp, v.frame_id, 7 * 8, out);
    for x in v.position_m.into_iter().chain(v.orientation_xyzw) {
        out.extend_from_slice(&x.to_le_bytes());
    }
}

/// Appends the CDR `Imu::without_orientation` of `v` to `out`, the same bytes as [`encode`]
/// gives, without building the message: the daemon writes one per sample, and the generic
/// serializer plus the `String` it needs cost more than the rest of the recording path.
/// Appending lets the recorder encode straight into its chunk.
pub fn encode_imu_without_orientation(v: &ImuValues<'_>, out: &mut Vec<u8>) {
    let (gyro_radps, accel_mps2) = (v.gyro_radps, v.accel_mps2);
    encode_header(v.stamp, v.frame_id, 37 * 8, out);
    // The 37 doubles after the header, in one stack buffer and one copy: orientation (x, y, z,
    // w) = identity, marked unknown by covariance[0] = −1, the rate, its covariance (zeros =
    // unknown), the specific force and its covariance.
    let mut body = [0u8; 37 * 8];
    let mut put = |i: usize, v: f64| body[i * 8..i * 8 + 8].copy_from_slice(&v.to_le_bytes());
    put(3, 1.0);
    put(4, -1.0);
    for (k, v) in gyro_radps.into_iter().enumerate() {
        put(13 + k, v);
    }
    for (k, v) in accel_mps2.into_iter().enumerate() {
        put(25 + k, v);
    }
    out.extend_from_slice(&body);
}

/// Decodes a ROS 2 CDR message (either byte order) written by any ROS 2 tool.
pub fn decode<'de, T: Deserialize<'de>>(bytes: &[u8]) -> Result<T, cdr::Error> {
    cdr::deserialize_from::<_, T, _>(bytes, cdr::Bounded(bytes.len() as u64))
}

/// The separator between a message definition and its dependencies in the concatenated
/// `ros2msg` schema format (as rosbag2 writes it).
const SEP: &str =
    "================================================================================\nMSG: ";

const TIME: &str = "builtin_interfaces/Time\n\
int32 sec\n\
uint32 nanosec\n";

const HEADER: &str = "std_msgs/Header\n\
builtin_interfaces/Time stamp\n\
string frame_id\n";

const VECTOR3: &str = "geometry_msgs/Vector3\n\
float64 x\n\
float64 y\n\
float64 z\n";

const QUATERNION: &str = "geometry_msgs/Quaternion\n\
float64 x\n\
float64 y\n\
float64 z\n\
float64 w\n";

const POINT: &str = "geometry_msgs/Point\n\
float64 x\n\
float64 y\n\
float64 z\n";

const POSE: &str = "geometry_msgs/Pose\n\
geometry_msgs/Point position\n\
geometry_msgs/Quaternion orientation\n";

/// A ROS 2 message type as written to MCAP: schema name and `ros2msg` text.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MsgType {
    /// Schema name, e.g. `sensor_msgs/msg/Imu`.
    pub name: &'static str,
    /// The top-level definition.
    main: &'static str,
    /// Dependencies, each starting with its `pkg/Type` line.
    deps: &'static [&'static str],
}

impl MsgType {
    /// The concatenated `ros2msg` schema text (top-level definition, then each dependency after
    /// a `====…\nMSG: pkg/Type` separator).
    pub fn schema_text(&self) -> String {
        let mut s = String::from(self.main);
        for d in self.deps {
            s.push_str(SEP);
            s.push_str(d);
        }
        s
    }
}

/// `sensor_msgs/msg/Imu`.
pub const IMU: MsgType = MsgType {
    name: "sensor_msgs/msg/Imu",
    main: "std_msgs/Header header\n\
geometry_msgs/Quaternion orientation\n\
float64[9] orientation_covariance\n\
geometry_msgs/Vector3 angular_velocity\n\
float64[9] angular_velocity_covariance\n\
geometry_msgs/Vector3 linear_acceleration\n\
float64[9] linear_acceleration_covariance\n",
    deps: &[HEADER, TIME, QUATERNION, VECTOR3],
};

/// `sensor_msgs/msg/MagneticField`.
pub const MAGNETIC_FIELD: MsgType = MsgType {
    name: "sensor_msgs/msg/MagneticField",
    main: "std_msgs/Header header\n\
geometry_msgs/Vector3 magnetic_field\n\
float64[9] magnetic_field_covariance\n",
    deps: &[HEADER, TIME, VECTOR3],
};

/// `sensor_msgs/msg/Temperature`.
pub const TEMPERATURE: MsgType = MsgType {
    name: "sensor_msgs/msg/Temperature",
    main: "std_msgs/Header header\n\
float64 temperature\n\
float64 variance\n",
    deps: &[HEADER, TIME],
};

/// `geometry_msgs/msg/PoseStamped`.
pub const POSE_STAMPED: MsgType = MsgType {
    name: "geometry_msgs/msg/PoseStamped",
    main: "std_msgs/Header header\n\
geometry_msgs/Pose pose\n",
    deps: &[HEADER, TIME, POSE, POINT, QUATERNION],
};

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn direct_imu_encoding_is_the_serializers_byte_for_byte() {
        let mut fast = Vec::new();
        let mut slow = Vec::new();
        for frame_id in [
            "",
            "a",
            "imu",
            "imu_12",
            "abcdefg",
            "abcdefgh",
            "nav-frame-123",
        ] {
            let stamp = Time {
                sec: 1_700_000_123,
                nanosec: 987_654_321,
            };
            let (g, a) = ([0.1, -2.5e-3, 7.0], [-9.81, 1e-300, f64::MAX]);
            let v = ImuValues {
                stamp,
                frame_id,
                gyro_radps: g,
                accel_mps2: a,
            };
            // After unrelated bytes: alignment counts from the message's own start.
            fast.clear();
            fast.extend_from_slice(b"xyz");
            encode_imu_without_orientation(&v, &mut fast);
            let h = Header {
                stamp,
                frame_id: frame_id.into(),
            };
            encode(&Imu::without_orientation(h, g, a), &mut slow).unwrap();
            assert_eq!(&fast[3..], &slow[..], "frame_id {frame_id:?}");
        }
    }

    #[test]
    fn direct_pose_encoding_is_byte_identical_to_serde() {
        let (mut fast, mut slow) = (Vec::new(), Vec::new());
        for frame_id in ["", "a", "nav", "abcdefg", "abcdefgh", "nav-frame-123"] {
            let stamp = Time {
                sec: 1_700_000_123,
                nanosec: 987_654_321,
            };
            let v = PoseValues {
                stamp,
                frame_id,
                position_m: [1.5, -2.25, 1e-300],
                orientation_xyzw: [0.1, -0.2, 0.3, 0.927],
            };
            fast.clear();
            fast.extend_from_slice(b"xyzuvw");
            encode_pose(&v, &mut fast);
            let msg = PoseStamped {
                header: Header {
                    stamp,
                    frame_id: frame_id.into(),
                },
                pose: Pose {
                    position: Point {
                        x: 1.5,
                        y: -2.25,
                        z: 1e-300,
                    },
                    orientation: Quaternion {
                        x: 0.1,
                        y: -0.2,
                        z: 0.3,
                        w: 0.927,
                    },
                },
            };
            encode(&msg, &mut slow).unwrap();
            assert_eq!(&fast[6..], &slow[..], "frame_id {frame_id:?}");
        }
    }

    fn header() -> Header {
        Header {
            stamp: Time { sec: 1, nanosec: 2 },
            frame_id: "imu_17".into(),
        }
    }

    /// The byte layout a ROS 2 node (Fast DDS) produces for a Temperature message, worked out by
    /// hand from the XCDR1 rules: encapsulation `00 01 00 00`, alignment counted from after it.
    #[test]
    fn temperature_matches_the_ros2_cdr_layout() {
        let msg = Temperature {
            header: header(),
            temperature: 21.5,
            variance: 0.0,
        };
        let mut out = Vec::new();
        encode(&msg, &mut out).unwrap();
        let mut want = vec![0x00, 0x01, 0x00, 0x00];
        want.extend_from_slice(&1i32.to_le_bytes()); // sec @0
        want.extend_from_slice(&2u32.to_le_bytes()); // nanosec @4
        want.extend_from_slice(&7u32.to_le_bytes()); // frame_id length incl. NUL @8
        want.extend_from_slice(b"imu_17\0"); // @12..19
        want.extend_from_slice(&[0; 5]); // pad to 24 for the f64
        want.extend_from_slice(&21.5f64.to_le_bytes());
        want.extend_from_slice(&0.0f64.to_le_bytes());
        assert_eq!(out, want);
    }

    #[test]
    fn imu_round_trips_and_has_the_ros2_size() {
        let msg = Imu::without_orientation(header(), [0.1, -0.2, 0.3], [0.0, 0.0, 9.81]);
        let mut out = Vec::new();
        encode(&msg, &mut out).unwrap();
        // 4 encapsulation + header (8 + 4 + 7 = 19, padded to 24) + 4 + 9 + 3 + 9 + 3 + 9 doubles.
        assert_eq!(out.len(), 4 + 24 + (4 + 9 + 3 + 9 + 3 + 9) * 8);
        let back: Imu = decode(&out).unwrap();
        assert_eq!(back, msg);
        assert_eq!(back.orientation_covariance[0], -1.0);
    }

    #[test]
    fn decode_rejects_truncated_bytes_without_panicking() {
        let msg = Imu::without_orientation(header(), [0.1, -0.2, 0.3], [0.0, 0.0, 9.81]);
        let mut out = Vec::new();
        encode(&msg, &mut out).unwrap();
        for n in 0..out.len() {
            assert!(decode::<Imu>(&out[..n]).is_err(), "{n} bytes decoded");
        }
    }

    #[test]
    fn schema_texts_name_every_dependency_once() {
        for t in [IMU, MAGNETIC_FIELD, TEMPERATURE, POSE_STAMPED] {
            let s = t.schema_text();
            for line in s.lines().filter_map(|l| l.strip_prefix("MSG: ")) {
                assert_eq!(s.matches(&format!("MSG: {line}\n")).count(), 1, "{line}");
            }
            assert!(s.contains("MSG: builtin_interfaces/Time\n"));
        }
    }

    #[test]
    fn time_converts_both_ways() {
        let t = Time::from_ns(1_700_000_000_123_456_789);
        assert_eq!(t.sec, 1_700_000_000);
        assert_eq!(t.nanosec, 123_456_789);
        assert_eq!(t.to_ns(), 1_700_000_000_123_456_789);
    }
}
