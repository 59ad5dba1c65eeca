//! The reduced model's masses in the closed loop, for any mass count
//! (docs/controller.md, "Mass models in the loop").
//!
//! The observer estimates two bodies, the base mass `b` and the upper body's
//! CoM `c` (everything above `robot.base_joint`), from the wheels, the IMU and
//! the leg encoders; the MPC plans the point masses of the chosen reduced
//! model. [`MassMap`] translates between the two:
//!
//! - **one mass** (`mass_model = "one"`): the whole robot rigid with the base.
//!   Its state is the base's shifted by the constant offset from the base
//!   mass to the robot's CoM at the reference posture (velocity with the yaw
//!   rate's `w x r`; the acceleration the base's, the centripetal `w^2 r`,
//!   under 1 mm/s² at Pepper's yaw rates and a 2 cm offset, neglected). The
//!   plan moves the base only; the leg IK holds the reference posture.
//! - **two masses** (the default): the base and the upper body, as estimated.
//! - **three or more** (`mass_model = "custom"`): mass 0 is the base; each
//!   upper mass `j` is the estimated `c` plus its displacement from the upper
//!   body's CoM that the leg encoders give through the model's forward
//!   kinematics (`g_j(q) - g_c(q)`, base frame rotated by the yaw), moving
//!   with `c`'s velocity and acceleration (the masses' relative motion inside
//!   the upper body is read anew from the encoders every cycle). The masses'
//!   weighted mean is `c`. Towards the leg the plan's upper masses are
//!   lumped back into their weighted mean, the upper body's CoM target of
//!   the leg IK, and their jerks likewise into the upper body's jerk the
//!   observer is told.
//!
//! Everything is allocated at construction; the per-cycle methods allocate
//! nothing.

use omnimpc_hw_interface::SensorFrame;
use omnimpc_model::{LegAngles, LegKinematics, RobotModel};
use omnimpc_observer::EstimatedState;
use omnimpc_qp_formulation::MassState;

use crate::error::ControllerError;
use crate::safety::MotionSample;

/// How the model's masses relate to the observer's base and upper body.
#[derive(Clone, Debug)]
enum Layout {
    /// One mass rigid with the base.
    Rigid {
        /// Offset of the one mass from the observer's base mass (base frame), m.
        from_base_m: [f64; 2],
        /// The upper body's offset `c - b` at the reference posture (base frame), m.
        posture_offset_m: [f64; 2],
    },
    /// The base and the upper body.
    Two,
    /// The base and the upper body split into `upper_kg.len()` masses.
    Chain {
        /// The upper masses (model masses 1..), kg.
        upper_kg: Vec<f64>,
        /// Their sum, kg.
        upper_total_kg: f64,
    },
}

/// The translation between the observer's two bodies and the model's masses.
#[derive(Clone, Debug)]
pub(crate) struct MassMap {
    layout: Layout,
    leg: LegKinematics,
    /// The leg angles last accepted by the observer.
    angles: LegAngles,
    /// Scratch: every mass group's CoM (ground frame) at `angles`.
    group_coms: Vec<[f64; 3]>,
    /// The model's masses of the last [`load`](Self::load).
    states: Vec<MassState>,
    /// Scratch for the model's CoP: positions and accelerations.
    positions: Vec<[f64; 2]>,
    accelerations: Vec<[f64; 2]>,
}

fn rotate(v: [f64; 2], yaw_rad: f64) -> [f64; 2] {
    let (s, c) = yaw_rad.sin_cos();
    [c * v[0] - s * v[1], s * v[0] + c * v[1]]
}

impl MassMap {
    /// The map for `model`; an error when a model of three or more masses
    /// does not have one mass group per point mass (the custom mass model
    /// built by `RobotModel` has).
    pub fn new(model: &RobotModel) -> Result<Self, ControllerError> {
        let leg = &model.leg;
        let n = model.reduced.len();
        let base = leg.base_com();
        let layout = match n {
            0 => {
                return Err(ControllerError::Config {
                    key: "robot.mass_model".into(),
                    problem: "the reduced model has no mass".into(),
                });
            }
            1 => {
                let one = model.reduced.masses[0].reference_position_m;
                Layout::Rigid {
                    from_base_m: [one[0] - base[0], one[1] - base[1]],
                    posture_offset_m: leg.body_offset(&[0.0; 3]).0,
                }
            }
            2 => Layout::Two,
            _ => {
                let groups = leg.group_masses_kg();
                if groups.len() != n {
                    return Err(ControllerError::Config {
                        key: "robot.mass_groups".into(),
                        problem: format!(
                            "the reduced model has {n} masses but the leg kinematics {} mass groups; a model of three or more masses needs one group per mass (mass_model = \"custom\")",
                            groups.len()
                        ),
                    });
                }
                let upper_kg = groups[1..].to_vec();
                let upper_total_kg = upper_kg.iter().sum();
                Layout::Chain {
                    upper_kg,
                    upper_total_kg,
                }
            }
        };
        Ok(Self {
            layout,
            leg: leg.clone(),
            angles: [0.0; 3],
            group_coms: vec![[0.0; 3]; leg.group_masses_kg().len()],
            states: vec![MassState::default(); n],
            positions: vec![[0.0; 2]; n],
            accelerations: vec![[0.0; 2]; n],
        })
    }

    /// The upper body's offset `c - b` (base frame, m) the leg IK is
    /// centred on: the reference posture's.
    pub fn posture_offset_m(&self) -> [f64; 2] {
        self.leg.body_offset(&[0.0; 3]).0
    }

    /// The model's masses for the observer's estimate and this frame's leg
    /// encoders (used only with three or more masses, and only when the
    /// observer accepted them; otherwise the last accepted angles).
    pub fn load(&mut self, estimate: &EstimatedState, sensors: &SensorFrame) -> &[MassState] {
        if !estimate.flags.leg_joints_rejected {
            self.angles = sensors.leg_joint_positions_rad;
        }
        let (b, c) = (estimate.base, estimate.upper_body);
        match &self.layout {
            Layout::Rigid { from_base_m, .. } => {
                let r = rotate(*from_base_m, estimate.yaw_rad);
                let w = estimate.yaw_rate_rad_s;
                self.states[0] = MassState {
                    position_m: [b.position_m[0] + r[0], b.position_m[1] + r[1]],
                    velocity_m_s: [b.velocity_m_s[0] - w * r[1], b.velocity_m_s[1] + w * r[0]],
                    acceleration_m_s2: b.acceleration_m_s2,
                };
            }
            Layout::Two => {
                self.states[0] = b;
                self.states[1] = c;
            }
            Layout::Chain {
                upper_kg,
                upper_total_kg,
            } => {
                self.leg.group_coms(&self.angles, &mut self.group_coms);
                let mut mean = [0.0; 2];
                for (g, m) in self.group_coms[1..].iter().zip(upper_kg) {
                    mean[0] += m * g[0] / upper_total_kg;
                    mean[1] += m * g[1] / upper_total_kg;
                }
                self.states[0] = b;
                for (state, g) in self.states[1..].iter_mut().zip(&self.group_coms[1..]) {
                    let d = rotate([g[0] - mean[0], g[1] - mean[1]], estimate.yaw_rad);
                    *state = MassState {
                        position_m: [c.position_m[0] + d[0], c.position_m[1] + d[1]],
                        ..c
                    };
                }
            }
        }
        &self.states
    }

    /// The masses of the last [`load`](Self::load).
    pub fn states(&self) -> &[MassState] {
        &self.states
    }

    /// The model's CoP (world frame) at the masses of the last
    /// [`load`](Self::load) under `gravity_m_s2`, when defined.
    pub fn cop(&mut self, model: &RobotModel, gravity_m_s2: [f64; 3]) -> Option<[f64; 2]> {
        for ((p, a), s) in self
            .positions
            .iter_mut()
            .zip(self.accelerations.iter_mut())
            .zip(&self.states)
        {
            *p = s.position_m;
            *a = s.acceleration_m_s2;
        }
        model
            .reduced
            .cop(&self.positions, &self.accelerations, gravity_m_s2)
    }

    /// The motion the actuation needs from the model's masses `masses` at
    /// yaw `yaw_rad` and yaw rate `yaw_rate_rad_s`: the base mass's velocity
    /// and the upper body's offset (one mass: the reference posture's).
    pub fn motion(&self, masses: &[MassState], yaw_rad: f64, yaw_rate_rad_s: f64) -> MotionSample {
        match &self.layout {
            Layout::Two => MotionSample::at(masses, yaw_rad, yaw_rate_rad_s),
            Layout::Rigid {
                posture_offset_m, ..
            } => MotionSample {
                base_velocity_m_s: masses.first().map_or([0.0; 2], |m| m.velocity_m_s),
                body_offset_m: rotate(*posture_offset_m, yaw_rad),
                yaw_rad,
                yaw_rate_rad_s,
            },
            Layout::Chain {
                upper_kg,
                upper_total_kg,
            } => {
                let b = masses.first().map_or([0.0; 2], |m| m.position_m);
                let mut c = [0.0; 2];
                for (s, m) in masses.iter().skip(1).zip(upper_kg) {
                    c[0] += m * s.position_m[0] / upper_total_kg;
                    c[1] += m * s.position_m[1] / upper_total_kg;
                }
                MotionSample {
                    base_velocity_m_s: masses.first().map_or([0.0; 2], |m| m.velocity_m_s),
                    body_offset_m: [c[0] - b[0], c[1] - b[1]],
                    yaw_rad,
                    yaw_rate_rad_s,
                }
            }
        }
    }

    /// The first jerks of a plan (one per model mass) as the observer's base
    /// and upper-body jerks: one mass, the base's for both; three or more,
    /// the upper masses' weighted mean for the upper body.
    pub fn jerks(&self, first_jerks_m_s3: &[[f64; 2]]) -> [[f64; 2]; 2] {
        let base = first_jerks_m_s3.first().copied().unwrap_or([0.0; 2]);
        match &self.layout {
            Layout::Rigid { .. } => [base, base],
            Layout::Two => [base, first_jerks_m_s3.get(1).copied().unwrap_or([0.0; 2])],
            Layout::Chain {
                upper_kg,
                upper_total_kg,
            } => {
                let mut upper = [0.0; 2];
                for (j, m) in first_jerks_m_s3.iter().skip(1).zip(upper_kg) {
                    upper[0] += m * j[0] / upper_total_kg;
                    upper[1] += m * j[1] / upper_total_kg;
                }
                [base, upper]
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use omnimpc_model::{MassModel, RobotSettings, SupportSettings};

    fn model(settings: &RobotSettings) -> RobotModel {
        RobotModel::new(settings, &SupportSettings::default()).unwrap()
    }

    fn close(a: [f64; 2], b: [f64; 2]) -> bool {
        (a[0] - b[0]).abs() < 1e-12 && (a[1] - b[1]).abs() < 1e-12
    }

    /// An estimate of a moving, turning robot: base `b` and upper body `c`
    /// with `c - b` the offset `offset_base_m` (base frame) rotated by the yaw.
    fn estimate(offset_base_m: [f64; 2]) -> EstimatedState {
        let yaw = 0.7;
        let b = MassState {
            position_m: [1.2, -0.4],
            velocity_m_s: [0.3, 0.1],
            acceleration_m_s2: [0.2, -0.05],
        };
        let d = rotate(offset_base_m, yaw);
        let c = MassState {
            position_m: [b.position_m[0] + d[0], b.position_m[1] + d[1]],
            velocity_m_s: [0.28, 0.12],
            acceleration_m_s2: [0.5, 0.3],
        };
        EstimatedState {
            base: b,
            upper_body: c,
            yaw_rad: yaw,
            yaw_rate_rad_s: 0.4,
            ..EstimatedState::default()
        }
    }

    #[test]
    fn two_masses_are_the_estimate_and_its_motion_unchanged() {
        let model = model(&RobotSettings::default());
        let mut map = MassMap::new(&model).unwrap();
        let e = estimate([0.01, 0.0]);
        let states = map.load(&e, &SensorFrame::default()).to_vec();
        assert_eq!(states, vec![e.base, e.upper_body]);
        let motion = map.motion(&states, 0.7, 0.4);
        assert_eq!(motion, MotionSample::at(&states, 0.7, 0.4));
        assert_eq!(
            map.jerks(&[[1.0, 2.0], [3.0, 4.0]]),
            [[1.0, 2.0], [3.0, 4.0]]
        );
    }

    /// One mass: at the reference posture the rigid mass is the whole
    /// robot's CoM, `(m_b b + m_c c) / M`, moving with the base
    /// (`v_b + w x r`), and the leg is held at the reference posture.
    #[test]
    fn one_mass_is_the_whole_com_rigid_with_the_base() {
        let settings = RobotSettings {
            mass_model: MassModel::One,
            ..RobotSettings::default()
        };
        let model = model(&settings);
        let mut map = MassMap::new(&model).unwrap();
        let posture = model.leg.body_offset(&[0.0; 3]).0;
        let e = estimate(posture);
        let one = map.load(&e, &SensorFrame::default())[0];
        let (mb, mc) = (model.leg.base_mass_kg(), model.leg.upper_body_mass_kg());
        let com =
            |k: usize| (mb * e.base.position_m[k] + mc * e.upper_body.position_m[k]) / (mb + mc);
        assert!(close(one.position_m, [com(0), com(1)]), "{one:?}");
        let r = [
            one.position_m[0] - e.base.position_m[0],
            one.position_m[1] - e.base.position_m[1],
        ];
        let w = e.yaw_rate_rad_s;
        let v = e.base.velocity_m_s;
        assert!(close(one.velocity_m_s, [v[0] - w * r[1], v[1] + w * r[0]]));
        assert_eq!(one.acceleration_m_s2, e.base.acceleration_m_s2);
        let motion = map.motion(&[one], e.yaw_rad, w);
        assert!(close(motion.body_offset_m, rotate(posture, e.yaw_rad)));
        assert_eq!(motion.base_velocity_m_s, one.velocity_m_s);
        assert_eq!(map.jerks(&[[1.0, 2.0]]), [[1.0, 2.0], [1.0, 2.0]]);
        assert!(map.cop(&model, model.flat_gravity()).is_some());
    }

    /// Three masses: the base is the estimate's; the upper masses' weighted
    /// mean is the estimated upper body and, at the zero posture, their
    /// spacing the reduced model's reference spacing turned by the yaw; the
    /// motion lumps them back into `c - b`, the jerks into their mean.
    #[test]
    fn three_masses_spread_the_upper_body_by_the_leg_kinematics() {
        let model = model(&RobotSettings::pepper_three_masses());
        assert_eq!(model.reduced.len(), 3);
        let mut map = MassMap::new(&model).unwrap();
        let e = estimate([0.02, -0.01]);
        let states = map.load(&e, &SensorFrame::default()).to_vec();
        assert_eq!(states[0], e.base);
        let (m1, m2) = (
            model.reduced.masses[1].mass_kg,
            model.reduced.masses[2].mass_kg,
        );
        let mean =
            |k: usize| (m1 * states[1].position_m[k] + m2 * states[2].position_m[k]) / (m1 + m2);
        assert!(close([mean(0), mean(1)], e.upper_body.position_m));
        let reference = |j: usize| model.reduced.masses[j].reference_position_m;
        let spacing = rotate(
            [
                reference(2)[0] - reference(1)[0],
                reference(2)[1] - reference(1)[1],
            ],
            e.yaw_rad,
        );
        let planned = [
            states[2].position_m[0] - states[1].position_m[0],
            states[2].position_m[1] - states[1].position_m[1],
        ];
        assert!(close(planned, spacing), "{planned:?} against {spacing:?}");
        for s in &states[1..] {
            assert_eq!(s.velocity_m_s, e.upper_body.velocity_m_s);
            assert_eq!(s.acceleration_m_s2, e.upper_body.acceleration_m_s2);
        }
        let motion = map.motion(&states, e.yaw_rad, 0.0);
        let offset = [
            e.upper_body.position_m[0] - e.base.position_m[0],
            e.upper_body.position_m[1] - e.base.position_m[1],
        ];
        assert!(close(motion.body_offset_m, offset));
        let jerks = map.jerks(&[[1.0, 0.0], [2.0, 1.0], [4.0, -1.0]]);
        let expected = (2.0 * m1 + 4.0 * m2) / (m1 + m2);
        assert!((jerks[1][0] - expected).abs() < 1e-12 && jerks[0] == [1.0, 0.0]);
        // A bent leg moves the masses apart differently: the encoders count.
        let bent = SensorFrame {
            leg_joint_positions_rad: [0.2, -0.3, 0.05],
            ..SensorFrame::default()
        };
        let moved = map.load(&e, &bent).to_vec();
        assert!(!close(moved[2].position_m, states[2].position_m));
        // A rejected reading keeps the last accepted angles.
        let mut rejected = e;
        rejected.flags.leg_joints_rejected = true;
        let kept = map.load(&rejected, &SensorFrame::default()).to_vec();
        assert_eq!(kept, moved);
    }
}
