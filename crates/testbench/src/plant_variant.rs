//! A simulated Pepper that differs from the controller's model.
//!
//! The controller builds its two-mass model from the built-in URDF; a real
//! robot never matches it exactly (a tablet or a payload on the torso, worn
//! parts, calibration). A [`PlantVariant`] rewrites the URDF the *simulator*
//! is built from (link masses scaled, centres of mass shifted) while the
//! controller keeps the nominal model, so that closed-loop tests can show the
//! controller is robust to a robot it was not tuned on. It also sets the
//! wheels' torque limit (the URDF's effort of the wheel joints).
//!
//! [`NamedVariant`] pairs such a robot with changed simulator settings (grip,
//! servo gains, sensors) under a name; [`sweep_variants`] lists the plants of
//! issue 19's push sweep.

use omnimpc_model::PEPPER_URDF;
use omnimpc_sim::{SensorNoise, SimSettings};
use serde::Serialize;

/// The links of the upper body (above the leg's hip joint) in the built-in URDF.
pub const UPPER_BODY_LINKS: [&str; 4] = ["torso", "Head", "LArm", "RArm"];
/// The links of the mobile base (below the knee) in the built-in URDF.
pub const BASE_LINKS: [&str; 4] = ["Tibia", "WheelFL_link", "WheelFR_link", "WheelB_link"];

/// How the simulated robot differs from the built-in model.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct PlantVariant {
    /// Factor on the masses (and inertias) of [`UPPER_BODY_LINKS`], > 0. Default `1`.
    pub upper_body_mass_scale: f64,
    /// Shift of the centres of mass of [`UPPER_BODY_LINKS`] in each link's
    /// frame (x forward, z up at the default posture), m. Default `[0, 0, 0]`.
    pub upper_body_com_shift_m: [f64; 3],
    /// Factor on the masses (and inertias) of [`BASE_LINKS`], > 0. Default `1`.
    pub base_mass_scale: f64,
    /// Torque limit of each wheel at the wheel, N·m, > 0 (the effort of the
    /// joints of [`WHEEL_LINKS`]). Default `None`: the URDF's (3.25).
    pub wheel_torque_n_m: Option<f64>,
}

/// The wheel links of the built-in URDF (children of the wheel joints).
pub const WHEEL_LINKS: [&str; 3] = ["WheelFL_link", "WheelFR_link", "WheelB_link"];

impl Default for PlantVariant {
    fn default() -> Self {
        Self {
            upper_body_mass_scale: 1.0,
            upper_body_com_shift_m: [0.0; 3],
            base_mass_scale: 1.0,
            wheel_torque_n_m: None,
        }
    }
}

/// What went wrong while writing a variant's URDF.
#[derive(Debug, thiserror::Error)]
pub enum PlantVariantError {
    /// A scale is not a positive finite number.
    #[error("plant variant: {field} = {value} must be a finite number > 0")]
    InvalidScale {
        /// The field.
        field: &'static str,
        /// Its value.
        value: f64,
    },
    /// A shift is not finite.
    #[error("plant variant: upper_body_com_shift_m = {0:?} must be finite")]
    InvalidShift([f64; 3]),
    /// The built-in URDF has no joint driving a wheel link.
    #[error("plant variant: the built-in URDF has no joint whose child is {0:?}")]
    MissingWheelJoint(&'static str),
    /// The built-in URDF does not hold a link the variant changes.
    #[error("plant variant: the built-in URDF has no link named {0:?}")]
    MissingLink(&'static str),
    /// `--variants` names a plant the sweep does not know.
    #[error("plant variant {name:?}: unknown; known: {known} (or all)")]
    UnknownVariant {
        /// The name given.
        name: String,
        /// The known names.
        known: String,
    },
    /// The URDF could not be read or written.
    #[error("plant variant: the built-in URDF: {0}")]
    Urdf(String),
}

impl PlantVariant {
    /// Checks the fields.
    pub fn validate(&self) -> Result<(), PlantVariantError> {
        for (field, value) in [
            ("upper_body_mass_scale", self.upper_body_mass_scale),
            ("base_mass_scale", self.base_mass_scale),
            ("wheel_torque_n_m", self.wheel_torque_n_m.unwrap_or(1.0)),
        ] {
            if !(value > 0.0 && value.is_finite()) {
                return Err(PlantVariantError::InvalidScale { field, value });
            }
        }
        if self.upper_body_com_shift_m.iter().any(|v| !v.is_finite()) {
            return Err(PlantVariantError::InvalidShift(self.upper_body_com_shift_m));
        }
        Ok(())
    }

    /// The built-in URDF with the variant applied.
    pub fn urdf(&self) -> Result<String, PlantVariantError> {
        self.validate()?;
        let mut robot = urdf_rs::read_from_string(PEPPER_URDF)
            .map_err(|e| PlantVariantError::Urdf(e.to_string()))?;
        let mut change = |names: &[&'static str], scale: f64, shift: [f64; 3]| {
            for &name in names {
                let link = robot
                    .links
                    .iter_mut()
                    .find(|l| l.name == name)
                    .ok_or(PlantVariantError::MissingLink(name))?;
                let inertial = &mut link.inertial;
                inertial.mass.value *= scale;
                let i = &mut inertial.inertia;
                for v in [
                    &mut i.ixx, &mut i.ixy, &mut i.ixz, &mut i.iyy, &mut i.iyz, &mut i.izz,
                ] {
                    *v *= scale;
                }
                let xyz = &mut inertial.origin.xyz.0;
                for (x, s) in xyz.iter_mut().zip(shift) {
                    *x += s;
                }
            }
            Ok::<(), PlantVariantError>(())
        };
        change(
            &UPPER_BODY_LINKS,
            self.upper_body_mass_scale,
            self.upper_body_com_shift_m,
        )?;
        change(&BASE_LINKS, self.base_mass_scale, [0.0; 3])?;
        if let Some(torque) = self.wheel_torque_n_m {
            for name in WHEEL_LINKS {
                let joint = robot
                    .joints
                    .iter_mut()
                    .find(|j| j.child.link == name)
                    .ok_or(PlantVariantError::MissingWheelJoint(name))?;
                joint.limit.effort = torque;
            }
        }
        urdf_rs::write_to_string(&robot).map_err(|e| PlantVariantError::Urdf(e.to_string()))
    }
}

/// A plant of the push sweep: a robot ([`PlantVariant`]) and the simulator's
/// settings it runs with (no pushes: the sweep adds its own), under a name.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct NamedVariant {
    /// Name, as `--variants` takes it (letters, digits, `-`, `.`).
    pub name: &'static str,
    /// How it differs, in words.
    pub description: &'static str,
    /// The simulated robot.
    pub plant: PlantVariant,
    /// The simulator's settings.
    pub sim: SimSettings,
}

impl NamedVariant {
    fn new(name: &'static str, description: &'static str) -> Self {
        Self {
            name,
            description,
            plant: PlantVariant::default(),
            sim: SimSettings::default(),
        }
    }

    fn with_plant(mut self, plant: PlantVariant) -> Self {
        self.plant = plant;
        self
    }

    fn with_sim(mut self, change: impl FnOnce(&mut SimSettings)) -> Self {
        change(&mut self.sim);
        self
    }

    /// The wheels' torque limit, N·m at the wheel (the URDF's 3.25 unless set).
    pub fn wheel_torque_n_m(&self) -> f64 {
        self.plant
            .wheel_torque_n_m
            .unwrap_or(NOMINAL_WHEEL_TORQUE_N_M)
    }
}

/// The effort of the built-in URDF's wheel joints, N·m.
pub const NOMINAL_WHEEL_TORQUE_N_M: f64 = 3.25;

fn scale_servos(s: &mut SimSettings, k: f64) {
    s.wheel_servo_stiffness_n_m *= k;
    s.wheel_servo_damping_n_s_m *= k;
    s.leg_servo_stiffness_n_m_rad *= k;
    s.leg_servo_damping_n_m_s_rad *= k;
}

fn masses(scale: f64) -> PlantVariant {
    PlantVariant {
        upper_body_mass_scale: scale,
        base_mass_scale: scale,
        ..PlantVariant::default()
    }
}

fn com_shift(shift: [f64; 3]) -> PlantVariant {
    PlantVariant {
        upper_body_com_shift_m: shift,
        ..PlantVariant::default()
    }
}

/// The plants of issue 19's push sweep, `nominal` first: the ways another
/// physics engine or the real robot differ from the simulated Pepper the
/// controller is tuned on. The controller keeps the nominal model and its
/// defaults on every one.
pub fn sweep_variants() -> Vec<NamedVariant> {
    let v = NamedVariant::new;
    vec![
        v("nominal", "the simulated Pepper (3.25 N·m wheels, μ 0.8)"),
        v("torque-6", "wheel torque 6 N·m at the wheel").with_plant(PlantVariant {
            wheel_torque_n_m: Some(6.0),
            ..PlantVariant::default()
        }),
        v("mu-0.5", "wheel friction μ 0.5").with_sim(|s| s.wheel_friction_mu = 0.5),
        v("mu-1.0", "wheel friction μ 1.0").with_sim(|s| s.wheel_friction_mu = 1.0),
        v(
            "roller-friction",
            "rollers resisting sideways sliding, 50 N/(m/s)",
        )
        .with_sim(|s| s.wheel_roller_friction_n_s_m = 50.0),
        v("tyre", "compliant tyre: traction lags by 20 ms")
            .with_sim(|s| s.wheel_tyre_relaxation_s = 0.02),
        v("servo-x1.5", "wheel and leg servo gains +50 %").with_sim(|s| scale_servos(s, 1.5)),
        v("servo-x0.5", "wheel and leg servo gains -50 %").with_sim(|s| scale_servos(s, 0.5)),
        v(
            "leg-sag",
            "soft leg servos that sag under the upper body (stiffness /4, damping /2)",
        )
        .with_sim(|s| {
            s.leg_servo_stiffness_n_m_rad *= 0.25;
            s.leg_servo_damping_n_m_s_rad *= 0.5;
        }),
        v(
            "mass-x1.15",
            "the base's, torso's, head's and arms' links 15 % heavier (hip and pelvis not)",
        )
        .with_plant(masses(1.15)),
        v(
            "mass-x0.85",
            "the base's, torso's, head's and arms' links 15 % lighter (hip and pelvis not)",
        )
        .with_plant(masses(0.85)),
        v("com-fwd-3cm", "upper-body CoM 3 cm forward").with_plant(com_shift([0.03, 0.0, 0.0])),
        v("com-back-3cm", "upper-body CoM 3 cm back").with_plant(com_shift([-0.03, 0.0, 0.0])),
        v("com-left-3cm", "upper-body CoM 3 cm left").with_plant(com_shift([0.0, 0.03, 0.0])),
        v(
            "noise",
            "sensor noise (SensorNoise::assumed_pepper, seed 1)",
        )
        .with_sim(|s| s.noise = SensorNoise::assumed_pepper(1)),
        v("latency-20ms", "20 ms sensor latency").with_sim(|s| s.sensor_latency_ns = 20_000_000),
        v(
            "rims-slide",
            "friction-limited wheels slide and their encoders read the rims",
        )
        .with_sim(|s| s.wheel_rim_slides = true),
    ]
}

/// The sweep variants named in `list` (comma-separated; `all` for every one).
pub fn select_variants(list: &str) -> Result<Vec<NamedVariant>, PlantVariantError> {
    let all = sweep_variants();
    if list.trim() == "all" {
        return Ok(all);
    }
    list.split(',')
        .map(str::trim)
        .filter(|n| !n.is_empty())
        .map(|name| {
            all.iter().find(|v| v.name == name).cloned().ok_or_else(|| {
                PlantVariantError::UnknownVariant {
                    name: name.to_string(),
                    known: all.iter().map(|v| v.name).collect::<Vec<_>>().join(", "),
                }
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use omnimpc_sim::{PepperSim, SimSettings};

    fn mass_of(urdf: &str) -> f64 {
        PepperSim::from_urdf_str(urdf, "variant.urdf", SimSettings::default())
            .expect("variant plant")
            .total_mass_kg()
    }

    #[test]
    fn the_default_variant_is_the_built_in_robot() {
        let nominal = PepperSim::from_urdf_str(
            PEPPER_URDF,
            omnimpc_model::BUILTIN_SOURCE,
            SimSettings::default(),
        )
        .unwrap()
        .total_mass_kg();
        let same = mass_of(&PlantVariant::default().urdf().unwrap());
        assert!((same - nominal).abs() < 1e-9, "{same} vs {nominal}");
    }

    #[test]
    fn scaling_adds_exactly_the_scaled_links_mass() {
        let robot = urdf_rs::read_from_string(PEPPER_URDF).unwrap();
        let upper: f64 = robot
            .links
            .iter()
            .filter(|l| UPPER_BODY_LINKS.contains(&l.name.as_str()))
            .map(|l| l.inertial.mass.value)
            .sum();
        let nominal = mass_of(&PlantVariant::default().urdf().unwrap());
        let heavier = mass_of(
            &PlantVariant {
                upper_body_mass_scale: 1.2,
                ..PlantVariant::default()
            }
            .urdf()
            .unwrap(),
        );
        assert!(
            (heavier - nominal - 0.2 * upper).abs() < 1e-9,
            "{heavier} - {nominal} vs 0.2 x {upper}"
        );
    }

    #[test]
    fn bad_fields_are_named() {
        let e = PlantVariant {
            base_mass_scale: -1.0,
            ..PlantVariant::default()
        }
        .urdf()
        .unwrap_err();
        assert!(e.to_string().contains("base_mass_scale"), "{e}");
        let e = PlantVariant {
            upper_body_com_shift_m: [f64::NAN, 0.0, 0.0],
            ..PlantVariant::default()
        }
        .validate()
        .unwrap_err();
        assert!(e.to_string().contains("upper_body_com_shift_m"), "{e}");
    }

    #[test]
    fn sweep_variants_are_unique_valid_and_nominal_first() {
        let all = sweep_variants();
        assert_eq!(all[0].plant, PlantVariant::default());
        assert_eq!(all[0].sim, SimSettings::default());
        for (i, v) in all.iter().enumerate() {
            v.plant.validate().unwrap();
            v.sim.validate().unwrap();
            assert!(all[..i].iter().all(|w| w.name != v.name), "{}", v.name);
            if i > 0 {
                assert!(
                    v.plant != PlantVariant::default() || v.sim != SimSettings::default(),
                    "{} is the nominal plant",
                    v.name
                );
            }
        }
        assert_eq!(select_variants("all").unwrap().len(), all.len());
        let two = select_variants("mu-0.5, torque-6").unwrap();
        assert_eq!(two[0].sim.wheel_friction_mu, 0.5);
        assert_eq!(two[1].wheel_torque_n_m(), 6.0);
        let e = select_variants("nominal,bogus").unwrap_err().to_string();
        assert!(e.contains("bogus") && e.contains("torque-6"), "{e}");
    }

    #[test]
    fn the_wheel_torque_is_written_into_the_wheel_joints() {
        let urdf = PlantVariant {
            wheel_torque_n_m: Some(6.0),
            ..PlantVariant::default()
        }
        .urdf()
        .unwrap();
        let robot = urdf_rs::read_from_string(&urdf).unwrap();
        for name in WHEEL_LINKS {
            let joint = robot.joints.iter().find(|j| j.child.link == name).unwrap();
            assert_eq!(joint.limit.effort, 6.0, "{name}");
        }
        let nominal = urdf_rs::read_from_string(PEPPER_URDF).unwrap();
        let joint = nominal
            .joints
            .iter()
            .find(|j| j.child.link == WHEEL_LINKS[0])
            .unwrap();
        assert_eq!(joint.limit.effort, NOMINAL_WHEEL_TORQUE_N_M);
    }
}
