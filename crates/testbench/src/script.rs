//! What happens during a run besides the control: the velocity references
//! over time, the pushes on the robot, and how long it lasts.

use omnimpc_controller::{Course, Reference};
use omnimpc_hw_interface::SensorFrame;
use omnimpc_hw_interface::log::ReferenceMessage;
use omnimpc_sim::{ArmGesture, Push, SimSettings};

use crate::arm_offsets::ArmOffsets;

/// Where the velocity references of a run come from.
#[derive(Clone, Debug, Default, PartialEq)]
pub enum References {
    /// None: the pilot keeps its own (zero for a fresh controller).
    #[default]
    None,
    /// A course, set at the start of every cycle (`reference_at(index * dt)`).
    Course(Course),
    /// A course known ahead: at the start of every cycle, the trajectory
    /// over the controller's horizon (sample `k`: `reference_at(t + (k + 1) T)`,
    /// `T` the sampling period; [`omnimpc_controller::Controller::set_trajectory`]).
    Previewed(Course),
    /// Recorded references (a log's `/reference` topic), each set before the
    /// first cycle whose sensor timestamp is at or after its own; sorted by
    /// timestamp.
    Recorded(Vec<ReferenceMessage>),
}

impl References {
    /// A cursor over the references, for one run of a controller whose
    /// horizon has `steps` samples of `period_s` (room for a preview of
    /// `steps` samples is reserved here, before the loop).
    pub(crate) fn cursor(&self, steps: usize, period_s: f64) -> ReferenceCursor<'_> {
        ReferenceCursor {
            references: self,
            next: 0,
            target: [0.0; 3],
            preview: Vec::with_capacity(steps),
            steps,
            period_s,
        }
    }
}

/// What to set before a cycle.
pub(crate) enum SetReference<'a> {
    /// A constant velocity reference `[vx, vy, wz]`.
    Constant([f64; 3]),
    /// A previewed reference.
    Trajectory(&'a [Reference]),
}

/// The references of one run, as it goes.
pub(crate) struct ReferenceCursor<'a> {
    references: &'a References,
    next: usize,
    target: [f64; 3],
    preview: Vec<Reference>,
    steps: usize,
    period_s: f64,
}

impl ReferenceCursor<'_> {
    /// The reference to set for the cycle starting at `time_s` with
    /// `sensors`, if any.
    pub(crate) fn advance(
        &mut self,
        time_s: f64,
        sensors: &SensorFrame,
    ) -> Option<SetReference<'_>> {
        match self.references {
            References::None => None,
            References::Course(course) => {
                self.target = course.reference_at(time_s);
                Some(SetReference::Constant(self.target))
            }
            References::Previewed(course) => {
                self.target = course.reference_at(time_s);
                self.preview.clear();
                for k in 0..self.steps {
                    let r = course.reference_at(time_s + (k + 1) as f64 * self.period_s);
                    self.preview.push(reference(r, None));
                }
                Some(SetReference::Trajectory(&self.preview))
            }
            References::Recorded(list) => {
                let mut set = None;
                while let Some(r) = list.get(self.next) {
                    if r.timestamp_ns > sensors.timestamp_ns {
                        break;
                    }
                    self.target = [r.vx_m_s, r.vy_m_s, r.wz_rad_s];
                    set = Some(r);
                    self.next += 1;
                }
                let r = set?;
                if r.preview.is_empty() {
                    return Some(SetReference::Constant(self.target));
                }
                self.preview.clear();
                self.preview.extend(
                    r.preview
                        .iter()
                        .map(|s| reference([s.vx_m_s, s.vy_m_s, s.wz_rad_s], s.position_m)),
                );
                Some(SetReference::Trajectory(&self.preview))
            }
        }
    }

    /// The reference in effect (zero before the first).
    pub(crate) fn target(&self) -> [f64; 3] {
        self.target
    }
}

/// The reference of `[vx, vy, wz]` and a position target.
fn reference(r: [f64; 3], position_m: Option<[f64; 2]>) -> Reference {
    Reference {
        velocity_m_s: [r[0], r[1]],
        yaw_rate_rad_s: r[2],
        position_m,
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
    /// Arm gestures of the simulated robot; they act through the plant's
    /// settings ([`Script::plant_settings`]). Default: none.
    pub arm_gestures: Vec<ArmGesture>,
    /// The arm offsets told to the controller. Default: none.
    pub arm_offsets: ArmOffsets,
}

impl Script {
    /// A course: its references over its duration.
    pub fn course(course: &Course) -> Self {
        Self {
            duration_s: Some(course.duration_s),
            references: References::Course(course.clone()),
            ..Self::default()
        }
    }

    /// A course known ahead ([`References::Previewed`]) over its duration.
    pub fn previewed_course(course: &Course) -> Self {
        Self {
            references: References::Previewed(course.clone()),
            ..Self::course(course)
        }
    }

    /// `settings` with the script's pushes and arm gestures added to its own.
    pub fn plant_settings(&self, settings: &SimSettings) -> SimSettings {
        let mut settings = settings.clone();
        settings.pushes.extend(self.pushes.iter().cloned());
        settings
            .arm_gestures
            .extend(self.arm_gestures.iter().cloned());
        settings
    }

    /// The number of cycles of period `dt_s`, if the script has a duration.
    pub fn cycles(&self, dt_s: f64) -> Option<u64> {
        self.duration_s.map(|d| (d / dt_s).round() as u64)
    }
}
