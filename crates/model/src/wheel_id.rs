//! Which of the three wheels: a driver-order index that cannot be out of range.

use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// One of the three wheels, in driver order (`robot.wheel_joints`:
/// `WheelFL`, `WheelFR`, `WheelB` on Pepper). Also names the support-triangle
/// edge that lifts it when the robot tilts about that edge.
///
/// Serialized as its driver index (0, 1, 2); where a wheel may be absent
/// (`Option<WheelId>`), the diagnostics write -1 for none
/// ([`WheelId::index_or_minus_one`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum WheelId {
    /// Driver index 0 (`WheelFL`).
    FrontLeft = 0,
    /// Driver index 1 (`WheelFR`).
    FrontRight = 1,
    /// Driver index 2 (`WheelB`).
    Back = 2,
}

impl WheelId {
    /// The three wheels in driver order.
    pub const ALL: [Self; 3] = [Self::FrontLeft, Self::FrontRight, Self::Back];

    /// The driver index (0, 1 or 2).
    pub fn index(self) -> usize {
        self as usize
    }

    /// The wheel of driver index `index`, `None` when it is not 0, 1 or 2.
    pub fn from_index(index: usize) -> Option<Self> {
        Self::ALL.get(index).copied()
    }

    /// The driver index of `wheel`, or -1 for none (the diagnostics' encoding).
    pub fn index_or_minus_one(wheel: Option<Self>) -> i32 {
        wheel.map_or(-1, |w| w.index() as i32)
    }
}

impl std::fmt::Display for WheelId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.index())
    }
}

impl Serialize for WheelId {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.serialize_u64(self.index() as u64)
    }
}

impl<'de> Deserialize<'de> for WheelId {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let index = u64::deserialize(deserializer)?;
        usize::try_from(index)
            .ok()
            .and_then(Self::from_index)
            .ok_or_else(|| {
                serde::de::Error::custom(format!("wheel index {index} is not 0, 1 or 2"))
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn indices_round_trip_and_out_of_range_is_none() {
        for (k, w) in WheelId::ALL.iter().enumerate() {
            assert_eq!(w.index(), k);
            assert_eq!(WheelId::from_index(k), Some(*w));
        }
        assert_eq!(WheelId::from_index(3), None);
        assert_eq!(WheelId::index_or_minus_one(None), -1);
        assert_eq!(WheelId::index_or_minus_one(Some(WheelId::Back)), 2);
    }
}
