//! builtin_interfaces: the ROS time stamp.

use serde::{Deserialize, Serialize};

/// `builtin_interfaces/msg/Time`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub struct Time {
    pub sec: i32,
    pub nanosec: u32,
}

impl Time {
    /// Nanoseconds since the epoch, the unit of MCAP log times.
    pub fn to_ns(&self) -> i64 {
        i64::from(self.sec) * 1_000_000_000 + i64::from(self.nanosec)
    }

    /// The stamp of a nanosecond time (negative times floor towards minus infinity, so that
    /// `nanosec` stays in `0..1e9` as ROS requires). Seconds beyond `i32` saturate.
    pub fn from_ns(ns: i64) -> Self {
        let sec = ns.div_euclid(1_000_000_000);
        let nanosec = ns.rem_euclid(1_000_000_000) as u32;
        let sec = sec.clamp(i64::from(i32::MIN), i64::from(i32::MAX)) as i32;
        Self { sec, nanosec }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ns_round_trip() {
        for ns in [0_i64, 1, 999_999_999, 1_000_000_000, 1_700_000_000_123_456_789, -1, -1_500_000_000] {
            let t = Time::from_ns(ns);
            assert!(t.nanosec < 1_000_000_000);
            assert_eq!(t.to_ns(), ns, "{t:?}");
        }
        assert_eq!(Time { sec: 2, nanosec: 5 }.to_ns(), 2_000_000_005);
    }
}
