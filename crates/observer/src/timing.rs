//! The frames' time base and its resynchronisation policy (docs/observer.md,
//! "Time faults").
//!
//! Each frame's timestamp is judged against the last accepted frame's (the
//! reference). An implausible timestamp (backwards, repeated, too soon, or
//! ahead by more than `max_time_jump_s`) is rejected and does not become the
//! reference. The rejected frames are watched as a timeline of their own: once
//! `resync_regular_frames` consecutive intervals between them are regular (a
//! driver restart, a clock stepped back or forward), or once
//! `max_rejected_frames` frames in a row were rejected, the next frame with a
//! timestamp other than the reference's is accepted as a new start (the
//! observer re-initialises from it). A frozen clock (the reference's timestamp
//! again and again) is never accepted: the safety stage's fallback stops.

use serde::{Deserialize, Serialize};

use crate::error::ObserverError;
use crate::settings::ObserverSettings;

/// How the observer judged a frame's timestamp.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FrameTime {
    /// Accepted: within `[min_frame_interval_s, max_frame_interval_s]` of the reference.
    #[default]
    Regular,
    /// Accepted, re-initialising: the first frame after construction or a reset.
    First,
    /// Accepted, re-initialising: after a gap longer than `max_frame_interval_s`
    /// but not beyond `max_time_jump_s` (a sensor dropout).
    Gap,
    /// Rejected: before the reference.
    Backwards,
    /// Rejected: the reference's timestamp again.
    Repeated,
    /// Rejected: less than `min_frame_interval_s` after the reference.
    TooSoon,
    /// Rejected: more than `max_time_jump_s` after the reference (a clock glitch).
    Jump,
    /// Accepted, re-initialising: the frames rejected before it advanced
    /// regularly among themselves for `resync_regular_frames` intervals (a
    /// driver restart or a stepped clock): their time base is the new one.
    ResyncTimeline,
    /// Accepted, re-initialising: `max_rejected_frames` frames in a row had
    /// been rejected (and this one does not repeat the reference's timestamp).
    ResyncLimit,
}

impl FrameTime {
    /// Every value, in declaration order.
    pub const ALL: [Self; 9] = [
        Self::Regular,
        Self::First,
        Self::Gap,
        Self::Backwards,
        Self::Repeated,
        Self::TooSoon,
        Self::Jump,
        Self::ResyncTimeline,
        Self::ResyncLimit,
    ];

    /// Short name as in the diagnostics (`"regular"`, `"first"`, `"gap"`,
    /// `"backwards"`, `"repeated"`, `"too_soon"`, `"jump"`,
    /// `"resync_timeline"`, `"resync_limit"`).
    pub fn name(&self) -> &'static str {
        match self {
            Self::Regular => "regular",
            Self::First => "first",
            Self::Gap => "gap",
            Self::Backwards => "backwards",
            Self::Repeated => "repeated",
            Self::TooSoon => "too_soon",
            Self::Jump => "jump",
            Self::ResyncTimeline => "resync_timeline",
            Self::ResyncLimit => "resync_limit",
        }
    }

    /// Whether the frame was rejected (it is not the reference of the next one).
    pub fn is_rejected(&self) -> bool {
        matches!(
            self,
            Self::Backwards | Self::Repeated | Self::TooSoon | Self::Jump
        )
    }

    /// Whether the frame was accepted as a new start (the observer
    /// re-initialised from its measurements).
    pub fn restarts(&self) -> bool {
        matches!(
            self,
            Self::First | Self::Gap | Self::ResyncTimeline | Self::ResyncLimit
        )
    }

    /// Whether the frame ended a run of rejected frames by resynchronising.
    pub fn is_resync(&self) -> bool {
        matches!(self, Self::ResyncTimeline | Self::ResyncLimit)
    }
}

/// The verdict on one timestamp.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Verdict {
    /// Accepted: the interval since the reference, s, for a regular frame
    /// (`None`: re-initialise).
    Accept(FrameTime, Option<f64>),
    /// Rejected, with the error to return.
    Reject(FrameTime, ObserverError),
}

/// The time base: the reference and the run of rejected frames.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct FrameClock {
    /// The last accepted frame's timestamp (`None` before the first).
    reference_ns: Option<u64>,
    /// Frames rejected in a row since the last accepted one.
    rejected: u32,
    /// The last rejected frame's timestamp, while `rejected > 0`.
    last_rejected_ns: Option<u64>,
    /// Regular intervals in a row between the rejected frames.
    regular_run: u32,
    /// How the last judged frame was classified.
    last: FrameTime,
}

fn regular(interval_ns: u64, settings: &ObserverSettings) -> bool {
    let dt = interval_ns as f64 * 1e-9;
    dt >= settings.min_frame_interval_s && dt <= settings.max_frame_interval_s
}

impl FrameClock {
    /// Forget the reference: the next frame is a first frame.
    pub fn reset(&mut self) {
        *self = Self::default();
    }

    /// The classification of the last judged frame.
    pub fn last(&self) -> FrameTime {
        self.last
    }

    /// Frames rejected in a row up to the last judged one (0 after an accepted frame).
    pub fn rejected(&self) -> u32 {
        self.rejected
    }

    /// `timestamp_ns` against the reference alone.
    fn classify(&self, timestamp_ns: u64, settings: &ObserverSettings) -> Verdict {
        let Some(previous_ns) = self.reference_ns else {
            return Verdict::Accept(FrameTime::First, None);
        };
        if timestamp_ns <= previous_ns {
            let time = if timestamp_ns == previous_ns {
                FrameTime::Repeated
            } else {
                FrameTime::Backwards
            };
            let error = ObserverError::NonIncreasingTimestamp {
                previous_ns,
                current_ns: timestamp_ns,
            };
            return Verdict::Reject(time, error);
        }
        let interval_ns = timestamp_ns - previous_ns;
        let dt = interval_ns as f64 * 1e-9;
        if dt < settings.min_frame_interval_s {
            let error = ObserverError::FrameIntervalTooShort {
                interval_ns,
                minimum_ns: (settings.min_frame_interval_s * 1e9).round() as u64,
            };
            return Verdict::Reject(FrameTime::TooSoon, error);
        }
        if dt > settings.max_time_jump_s {
            let error = ObserverError::TimeJump {
                previous_ns,
                current_ns: timestamp_ns,
                maximum_ns: (settings.max_time_jump_s * 1e9).round() as u64,
            };
            return Verdict::Reject(FrameTime::Jump, error);
        }
        if dt <= settings.max_frame_interval_s {
            Verdict::Accept(FrameTime::Regular, Some(dt))
        } else {
            Verdict::Accept(FrameTime::Gap, None)
        }
    }

    /// Judge `timestamp_ns` and record the verdict: an accepted frame becomes
    /// the reference, a rejected one extends the run of rejected frames.
    pub fn judge(&mut self, timestamp_ns: u64, settings: &ObserverSettings) -> Verdict {
        let mut verdict = self.classify(timestamp_ns, settings);
        let mut run = 0;
        if let Verdict::Reject(..) = verdict {
            run = match self.last_rejected_ns {
                Some(last) if timestamp_ns > last && regular(timestamp_ns - last, settings) => {
                    self.regular_run + 1
                }
                _ => 0,
            };
            if run >= settings.resync_regular_frames {
                verdict = Verdict::Accept(FrameTime::ResyncTimeline, None);
            } else if self.rejected >= settings.max_rejected_frames
                && !matches!(verdict, Verdict::Reject(FrameTime::Repeated, _))
            {
                verdict = Verdict::Accept(FrameTime::ResyncLimit, None);
            }
        }
        match verdict {
            Verdict::Accept(time, _) => {
                self.reference_ns = Some(timestamp_ns);
                self.rejected = 0;
                self.last_rejected_ns = None;
                self.regular_run = 0;
                self.last = time;
            }
            Verdict::Reject(time, _) => {
                self.rejected = self.rejected.saturating_add(1);
                self.last_rejected_ns = Some(timestamp_ns);
                self.regular_run = run;
                self.last = time;
            }
        }
        verdict
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    fn judge_all(clock: &mut FrameClock, stamps: &[u64]) -> Vec<FrameTime> {
        let settings = ObserverSettings::default();
        stamps
            .iter()
            .map(|&t| match clock.judge(t, &settings) {
                Verdict::Accept(time, _) | Verdict::Reject(time, _) => time,
            })
            .collect()
    }

    #[test]
    fn a_single_glitch_is_rejected_and_the_next_frame_is_regular() {
        let mut clock = FrameClock::default();
        let got = judge_all(&mut clock, &[0, 10 * MS, 10_020 * MS, 20 * MS, 30 * MS]);
        use FrameTime::*;
        assert_eq!(got, [First, Regular, Jump, Regular, Regular]);
        assert_eq!(clock.rejected(), 0);
    }

    #[test]
    fn a_restart_is_followed_after_the_regular_intervals() {
        let mut clock = FrameClock::default();
        let n = ObserverSettings::default().resync_regular_frames as usize;
        let mut stamps: Vec<u64> = (100..110).map(|k| k * 10 * MS).collect();
        stamps.extend((0..=n as u64).map(|k| 3 * MS + k * 10 * MS));
        let got = judge_all(&mut clock, &stamps);
        assert!(got[10..10 + n].iter().all(|t| *t == FrameTime::Backwards));
        assert_eq!(got[10 + n], FrameTime::ResyncTimeline);
        assert_eq!(clock.reference_ns, Some(3 * MS + n as u64 * 10 * MS));
    }

    #[test]
    fn irregular_rejections_end_at_the_limit_but_a_frozen_clock_never_does() {
        let settings = ObserverSettings::default();
        let mut clock = FrameClock::default();
        judge_all(&mut clock, &[500 * MS]);
        // Timestamps in the past jumping to and fro: no regular timeline.
        let n = settings.max_rejected_frames as u64;
        let stamps: Vec<u64> = (0..=n).map(|k| (1 + (k % 2) * 200 + k) * MS).collect();
        let got = judge_all(&mut clock, &stamps);
        let last = got.len() - 1;
        assert!(got[..last].iter().all(|t| *t == FrameTime::Backwards));
        assert_eq!(got[last], FrameTime::ResyncLimit);
        // The reference's timestamp again and again stays rejected.
        let frozen = vec![stamps[last]; 3 * n as usize];
        let got = judge_all(&mut clock, &frozen);
        assert!(got.iter().all(|t| *t == FrameTime::Repeated));
        assert_eq!(clock.rejected(), 3 * n as u32);
    }

    #[test]
    fn a_dropout_within_the_jump_limit_is_a_gap() {
        let mut clock = FrameClock::default();
        let got = judge_all(&mut clock, &[0, 10 * MS, 4_010 * MS, 4_020 * MS]);
        use FrameTime::*;
        assert_eq!(got, [First, Regular, Gap, Regular]);
    }

    #[test]
    fn names_are_the_serde_names() {
        for t in FrameTime::ALL {
            let json = serde_json_like(t);
            assert_eq!(json, t.name());
        }
    }

    /// The serde name through a minimal serializer (the TOML crate writes a
    /// bare enum as its string).
    fn serde_json_like(t: FrameTime) -> String {
        #[derive(Serialize)]
        struct Wrap {
            t: FrameTime,
        }
        let text = toml::to_string(&Wrap { t }).expect("toml");
        text.trim()
            .trim_start_matches("t = \"")
            .trim_end_matches('"')
            .to_owned()
    }
}
