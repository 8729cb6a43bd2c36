//! `builtin_interfaces/Time`, `builtin_interfaces/Duration` and `std_msgs/Header`.

use super::RosMessage;
use serde::{Deserialize, Serialize};

const NANOS_PER_SEC: i64 = 1_000_000_000;

/// A time or duration that does not fit the ROS representation.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TimeError {
    #[error("time {value} is not finite")]
    NotFinite { value: f64 },
    #[error("time {value} s is outside the ROS range (seconds must fit in an int32)")]
    OutOfRange { value: f64 },
}

fn split_nanos(ns: i64) -> Result<(i32, u32), TimeError> {
    let sec = ns.div_euclid(NANOS_PER_SEC);
    let nanosec = ns.rem_euclid(NANOS_PER_SEC) as u32;
    let sec = i32::try_from(sec).map_err(|_| TimeError::OutOfRange {
        value: ns as f64 * 1e-9,
    })?;
    Ok((sec, nanosec))
}

fn secs_to_nanos(value: f64) -> Result<i64, TimeError> {
    if !value.is_finite() {
        return Err(TimeError::NotFinite { value });
    }
    let ns = (value * 1e9).round();
    // i32 seconds bound the result well inside i64.
    if ns.abs() > (i32::MAX as f64 + 1.0) * 1e9 {
        return Err(TimeError::OutOfRange { value });
    }
    Ok(ns as i64)
}

/// The conversions shared by [`Time`] and [`Duration`], which have the same layout.
macro_rules! sec_nanosec_conversions {
    ($ty:ident) => {
        impl $ty {
            /// From nanoseconds (e.g. an MCAP log time); errors when the seconds overflow `i32`.
            pub fn from_nanos(ns: i64) -> Result<Self, TimeError> {
                let (sec, nanosec) = split_nanos(ns)?;
                Ok(Self { sec, nanosec })
            }

            /// From seconds, rounded to the nearest nanosecond.
            pub fn from_secs_f64(value: f64) -> Result<Self, TimeError> {
                Self::from_nanos(secs_to_nanos(value)?)
            }

            /// Total nanoseconds (exact; also defined when `nanosec` is out of range).
            pub fn to_nanos(self) -> i64 {
                self.sec as i64 * NANOS_PER_SEC + self.nanosec as i64
            }

            /// Seconds as a float.
            pub fn as_secs_f64(self) -> f64 {
                self.sec as f64 + self.nanosec as f64 * 1e-9
            }

            /// Whether `nanosec` is below one second, as ROS requires.
            pub fn is_normalized(self) -> bool {
                (self.nanosec as i64) < NANOS_PER_SEC
            }
        }
    };
}

/// `builtin_interfaces/msg/Time`: seconds and nanoseconds since the epoch (or clock start).
#[derive(
    Debug, Clone, Copy, Default, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize,
)]
pub struct Time {
    pub sec: i32,
    /// In `[0, 1e9)` for a well-formed time.
    pub nanosec: u32,
}

sec_nanosec_conversions!(Time);

impl RosMessage for Time {
    const TYPE_NAME: &'static str = "builtin_interfaces/msg/Time";
    const MSG_TEXT: &'static str = "int32 sec\nuint32 nanosec\n";
    fn dependencies() -> Vec<(&'static str, &'static str)> {
        Vec::new()
    }
}
impl ros2_client::Message for Time {}

/// `builtin_interfaces/msg/Duration`: a signed span, `sec` may be negative.
#[derive(
    Debug, Clone, Copy, Default, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize,
)]
pub struct Duration {
    pub sec: i32,
    /// In `[0, 1e9)` for a well-formed duration.
    pub nanosec: u32,
}

sec_nanosec_conversions!(Duration);

impl RosMessage for Duration {
    const TYPE_NAME: &'static str = "builtin_interfaces/msg/Duration";
    const MSG_TEXT: &'static str = "int32 sec\nuint32 nanosec\n";
    fn dependencies() -> Vec<(&'static str, &'static str)> {
        Vec::new()
    }
}
impl ros2_client::Message for Duration {}

/// `std_msgs/msg/Header`: acquisition time and coordinate frame of a message.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Header {
    pub stamp: Time,
    pub frame_id: String,
}

impl Header {
    pub fn new(stamp: Time, frame_id: impl Into<String>) -> Self {
        Self {
            stamp,
            frame_id: frame_id.into(),
        }
    }
}

impl RosMessage for Header {
    const TYPE_NAME: &'static str = "std_msgs/msg/Header";
    const MSG_TEXT: &'static str = "builtin_interfaces/Time stamp\nstring frame_id\n";
    fn dependencies() -> Vec<(&'static str, &'static str)> {
        vec![(Time::TYPE_NAME, Time::MSG_TEXT)]
    }
}
impl ros2_client::Message for Header {}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nanos_round_trip_including_negative() {
        for ns in [
            0_i64,
            1,
            999_999_999,
            1_000_000_000,
            -1,
            -1_500_000_000,
            1_700_000_000_123_456_789,
        ] {
            let t = Time::from_nanos(ns).expect("in range");
            assert!(t.is_normalized());
            assert_eq!(t.to_nanos(), ns);
        }
        let t = Time::from_nanos(-1).expect("in range");
        assert_eq!((t.sec, t.nanosec), (-1, 999_999_999));
    }

    #[test]
    fn out_of_range_and_non_finite_are_errors() {
        assert!(matches!(
            Time::from_nanos(i64::MAX),
            Err(TimeError::OutOfRange { .. })
        ));
        assert!(matches!(
            Time::from_secs_f64(f64::NAN),
            Err(TimeError::NotFinite { .. })
        ));
        assert!(matches!(
            Duration::from_secs_f64(1e12),
            Err(TimeError::OutOfRange { .. })
        ));
    }

    #[test]
    fn seconds_conversion() {
        let t = Time::from_secs_f64(12.25).expect("in range");
        assert_eq!((t.sec, t.nanosec), (12, 250_000_000));
        assert!((t.as_secs_f64() - 12.25).abs() < 1e-12);
        let d = Duration::from_secs_f64(-0.5).expect("in range");
        assert_eq!((d.sec, d.nanosec), (-1, 500_000_000));
        assert!((d.as_secs_f64() + 0.5).abs() < 1e-12);
    }
}
