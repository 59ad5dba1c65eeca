//! What happens during a run besides the control: the velocity references
//! over time, the pushes on the robot, and how long it lasts.

use omnimpc_controller::Course;
use omnimpc_hw_interface::SensorFrame;
use omnimpc_hw_interface::log::ReferenceMessage;
use omnimpc_sim::{Push, SimSettings};

/// Where the velocity references of a run come from.
#[derive(Clone, Debug, Default, PartialEq)]
pub enum References {
    /// None: the pilot keeps its own (zero for a fresh controller).
    #[default]
    None,
    /// A course, set at the start of every cycle (`reference_at(index * dt)`).
    Course(Course),
    /// Recorded references (a log's `/reference` topic), each set before the
    /// first cycle whose sensor timestamp is at or after its own; sorted by
    /// timestamp.
    Recorded(Vec<ReferenceMessage>),
}

impl References {
    /// A cursor over the references, for one run.
    pub(crate) fn cursor(&self) -> ReferenceCursor<'_> {
        ReferenceCursor {
            references: self,
            next: 0,
            target: [0.0; 3],
        }
    }
}

/// The references of one run, as it goes.
pub(crate) struct ReferenceCursor<'a> {
    references: &'a References,
    next: usize,
    target: [f64; 3],
}

impl ReferenceCursor<'_> {
    /// The reference to set for the cycle starting at `time_s` with
    /// `sensors`, if any.
    pub(crate) fn advance(&mut self, time_s: f64, sensors: &SensorFrame) -> Option<[f64; 3]> {
        match self.references {
            References::None => None,
            References::Course(course) => {
                self.target = course.reference_at(time_s);
                Some(self.target)
            }
            References::Recorded(list) => {
                let mut set = None;
                while let Some(r) = list.get(self.next) {
                    if r.timestamp_ns > sensors.timestamp_ns {
                        break;
                    }
                    self.target = [r.vx_m_s, r.vy_m_s, r.wz_rad_s];
                    set = Some(self.target);
                    self.next += 1;
                }
                set
            }
        }
    }

    /// The reference in effect (zero before the first).
    pub(crate) fn target(&self) -> [f64; 3] {
        self.target
    }
}

/// A run's script: references, pushes and duration.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Script {
    /// The velocity references. Default: none.
    pub references: References,
    /// Pushes on the simulated robot; they act through the plant's settings
    /// ([`Script::plant_settings`]). Default: none.
    pub pushes: Vec<Push>,
    /// Length of the run, s (`round(duration / dt)` cycles); `None`: until
    /// the driver has no more data (a log). Default: `None`.
    pub duration_s: Option<f64>,
}

impl Script {
    /// A course: its references over its duration.
    pub fn course(course: &Course) -> Self {
        Self {
            duration_s: Some(course.duration_s),
            references: References::Course(course.clone()),
            pushes: Vec::new(),
        }
    }

    /// `settings` with the script's pushes added to its own.
    pub fn plant_settings(&self, settings: &SimSettings) -> SimSettings {
        let mut settings = settings.clone();
        settings.pushes.extend(self.pushes.iter().cloned());
        settings
    }

    /// The number of cycles of period `dt_s`, if the script has a duration.
    pub fn cycles(&self, dt_s: f64) -> Option<u64> {
        self.duration_s.map(|d| (d / dt_s).round() as u64)
    }
}
