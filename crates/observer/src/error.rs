//! The observer crate's error type.

/// Everything the observer refuses.
///
/// Sensor values that are NaN, infinite or out of range are *not* errors: the
/// observer holds its prediction for the affected quantity and flags it in
/// [`crate::ObserverFlags`]. Errors are for what the observer cannot
/// interpret at all (an implausible timestamp, a non-finite command from the
/// controller itself) and for invalid settings; an error leaves the observer's
/// estimate unchanged (a rejected timestamp only advances the count of the
/// resynchronisation policy, see [`crate::FrameTime`]).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ObserverError {
    /// A setting is outside its valid range.
    #[error("observer setting `{field}` = {value}: {expected}")]
    InvalidSetting {
        /// The field of [`crate::ObserverSettings`], with the index for arrays (`dead_band_m[1]`).
        field: &'static str,
        /// The offending value.
        value: f64,
        /// What the field must be.
        expected: &'static str,
    },
    /// A sensor frame's timestamp is not after the previous frame's: the frame
    /// is rejected (a duplicated or reordered frame, or a clock reset, which
    /// the observer follows after `resync_regular_frames` regular frames).
    #[error(
        "sensor frame timestamp {current_ns} ns is not after the previous frame's {previous_ns} ns"
    )]
    NonIncreasingTimestamp {
        /// Timestamp of the last accepted frame, ns.
        previous_ns: u64,
        /// Timestamp of the rejected frame, ns.
        current_ns: u64,
    },
    /// A sensor frame arrived sooner after the previous one than
    /// [`crate::ObserverSettings::min_frame_interval_s`]: the frame is rejected
    /// (the corrections' `1/dt` and `1/dt^2` would amplify its noise without bound).
    #[error(
        "sensor frame {interval_ns} ns after the previous one, less than the minimum {minimum_ns} ns"
    )]
    FrameIntervalTooShort {
        /// Time since the last accepted frame, ns.
        interval_ns: u64,
        /// The configured minimum, ns.
        minimum_ns: u64,
    },
    /// A sensor frame's timestamp is further ahead of the previous accepted
    /// frame's than [`crate::ObserverSettings::max_time_jump_s`]: the frame is
    /// rejected as a clock glitch and is not the reference of the next one.
    #[error(
        "sensor frame timestamp {current_ns} ns is more than {maximum_ns} ns after the previous frame's {previous_ns} ns (a clock glitch)"
    )]
    TimeJump {
        /// Timestamp of the last accepted frame, ns.
        previous_ns: u64,
        /// Timestamp of the rejected frame, ns.
        current_ns: u64,
        /// The configured `max_time_jump_s`, ns.
        maximum_ns: u64,
    },
    /// The applied command handed to [`crate::Observer::update`] holds a NaN or
    /// infinite value: the frame is rejected (a bug upstream, not a sensor fault).
    #[error("applied command field `{field}[{index}]` is not finite ({value})")]
    NonFiniteCommand {
        /// The field of [`crate::AppliedCommand`].
        field: &'static str,
        /// The index within the field (0 = x / vx, 1 = y / vy, 2 = wz).
        index: usize,
        /// The offending value.
        value: f64,
    },
}
