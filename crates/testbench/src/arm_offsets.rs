//! The arms' planned offsets told to the controller during a run
//! ([`omnimpc_controller::Controller::set_arm_offsets`]): none, the plant's
//! scripted gesture known ahead, or a log's `/arm_offset` channel.

use omnimpc_hw_interface::SensorFrame;
use omnimpc_hw_interface::log::ArmOffsetMessage;
use omnimpc_sim::ArmGesture;

/// Where the arm offsets of a run come from.
#[derive(Clone, Debug, Default, PartialEq)]
pub enum ArmOffsets {
    /// None: the controller is not told of any arm motion.
    #[default]
    None,
    /// A gesture known ahead: at the start of every cycle at time `t`, the
    /// offsets over the controller's horizon, sample `k` the upper body's
    /// CoM offset `share * a(t + (k + 1) T)` where `a` is the gestures' arm
    /// displacement ([`ArmGesture::displacement_at`]) and `share` the arms'
    /// part of the upper body's mass (`m_arms / m_c`).
    Planned {
        /// The gestures (those the plant runs, for an honest plan).
        gestures: Vec<ArmGesture>,
        /// `m_arms / m_c`.
        share: f64,
    },
    /// Recorded offsets (a log's `/arm_offset` topic), sorted by timestamp:
    /// each cycle gets the message of its sensor timestamp, or none.
    Recorded(Vec<ArmOffsetMessage>),
}

impl ArmOffsets {
    /// A cursor for one run of a controller whose horizon has `steps`
    /// samples of `period_s` (room reserved here, before the loop).
    pub(crate) fn cursor(&self, steps: usize, period_s: f64) -> ArmOffsetCursor<'_> {
        ArmOffsetCursor {
            offsets: self,
            next: 0,
            samples: Vec::with_capacity(steps),
            steps,
            period_s,
        }
    }
}

/// The arm offsets of one run, as it goes.
pub(crate) struct ArmOffsetCursor<'a> {
    offsets: &'a ArmOffsets,
    next: usize,
    samples: Vec<[f64; 2]>,
    steps: usize,
    period_s: f64,
}

impl ArmOffsetCursor<'_> {
    /// The offsets to set for the cycle starting at `time_s` with
    /// `sensors` (`None`: leave the controller's as they are).
    pub(crate) fn advance(&mut self, time_s: f64, sensors: &SensorFrame) -> Option<&[[f64; 2]]> {
        match self.offsets {
            ArmOffsets::None => None,
            ArmOffsets::Planned { gestures, share } => {
                self.samples.clear();
                for k in 0..self.steps {
                    let t = time_s + (k + 1) as f64 * self.period_s;
                    let a = gestures
                        .iter()
                        .map(|g| g.displacement_at(t).0)
                        .fold([0.0; 2], |s, d| [s[0] + d[0], s[1] + d[1]]);
                    self.samples.push([share * a[0], share * a[1]]);
                }
                Some(&self.samples)
            }
            ArmOffsets::Recorded(list) => {
                self.samples.clear();
                while let Some(m) = list.get(self.next) {
                    if m.timestamp_ns > sensors.timestamp_ns {
                        break;
                    }
                    if m.timestamp_ns == sensors.timestamp_ns {
                        self.samples.extend_from_slice(&m.offsets_m);
                    }
                    self.next += 1;
                }
                Some(&self.samples)
            }
        }
    }
}
