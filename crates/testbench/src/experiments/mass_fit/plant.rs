//! The plants annex B's fit is run against, the motions recorded on them and
//! the fitted model handed to the MPC.

use omnimpc_controller::{Config, Controller, ControllerError};
use omnimpc_hw_interface::{CommandFrame, SensorFrame};
use omnimpc_model::{PEPPER_URDF, RobotDescription, RobotModel};
use omnimpc_sim::{GroundTruth, PepperSim, SimSettings};

use super::fit::{Fit, Motion, Split, choose, fit, samples};
use crate::closed_loop::{CourseRun, run_course_on_plant};
use crate::courses::{limits_course, loose_configuration, loose_plant};
use crate::experiments::ExpError;
use crate::experiments::run::{Outcome, closed_loop_on_plant, named_course};
use crate::plant_variant::{NamedVariant, PlantVariant, select_variants};
use crate::run_loop::{Cycle, Observer, Pilot};
use crate::script::Script;

/// The base link whose CoM carries a fitted CoP offset into the model.
const BASE_LINK: &str = "Tibia";

/// The plants of the fit: the URDF itself, a payload on the torso (mass
/// distribution changed), the base's and the upper body's links lighter
/// (the hip and pelvis not: the upper-body share rises by 0.012) and the
/// upper body's CoM 3 cm forward.
pub fn plants(quick: bool) -> Vec<&'static str> {
    if quick {
        vec!["upper-x1.3"]
    } else {
        vec!["nominal", "upper-x1.3", "mass-x0.85", "com-fwd-3cm"]
    }
}

/// A plant by name: `upper-x1.3` (torso, head and arms 30 % heavier) or one
/// of [`crate::plant_variant::sweep_variants`].
pub fn plant(name: &str) -> Result<NamedVariant, ExpError> {
    if name == "upper-x1.3" {
        return Ok(NamedVariant {
            name: "upper-x1.3",
            description: "torso, head and arms 30 % heavier (a payload)",
            plant: PlantVariant {
                upper_body_mass_scale: 1.3,
                ..PlantVariant::default()
            },
            sim: SimSettings::default(),
        });
    }
    Ok(select_variants(name)?.remove(0))
}

/// The plant's own partition (its URDF split as `split`): what a perfect fit
/// would return, offset excepted.
pub fn plant_partition(variant: &NamedVariant, split: Split) -> Result<Fit, ExpError> {
    let description = RobotDescription::from_urdf_str(&variant.plant.urdf()?, variant.name)?;
    let model = RobotModel::from_description(
        description,
        &split.settings(),
        &omnimpc_model::SupportSettings::default(),
    )?;
    let total = model.reduced.total_mass_kg();
    Ok(Fit {
        split,
        shares: model
            .reduced
            .masses
            .iter()
            .map(|m| m.mass_kg / total)
            .collect(),
        heights: model.reduced.masses.iter().map(|m| m.height_m).collect(),
        offset_m: [0.0; 2],
    })
}

/// The horizontal CoM of the plant at the zero posture minus the model's
/// (base frame, m): the CoP offset a model with the right shares sees.
pub fn plant_com_shift(variant: &NamedVariant) -> Result<[f64; 2], ExpError> {
    let description = RobotDescription::from_urdf_str(&variant.plant.urdf()?, variant.name)?;
    let support = omnimpc_model::SupportSettings::default();
    let settings = Split::Two.settings();
    let plant = RobotModel::from_description(description, &settings, &support)?;
    let model = RobotModel::new(&settings, &support)?;
    Ok([
        plant.com_m[0] - model.com_m[0],
        plant.com_m[1] - model.com_m[1],
    ])
}

/// The identification motion: no controller, the wheels held, each leg
/// joint swept about the initial posture (`[KneePitch, HipPitch, HipRoll]`:
/// amplitudes [`SWEEP_AMPLITUDE_RAD`], incommensurate periods), so that the
/// masses' positions relative to the base vary independently of the base's
/// acceleration (in the driving motions the MPC leans the body in
/// proportion to the acceleration, which leaves the shares and the offset
/// barely separable).
pub const SWEEP: &str = "leg-sweep";

/// Amplitudes of the sweep, rad.
pub const SWEEP_AMPLITUDE_RAD: [f64; 3] = [0.08, 0.12, 0.15];
const SWEEP_PERIOD_S: [f64; 3] = [5.3, 3.7, 4.3];
const SWEEP_DURATION_S: f64 = 16.0;

struct LegSweep {
    posture_rad: [f64; 3],
}

impl Pilot for LegSweep {
    fn set_velocity_reference(&mut self, _: [f64; 3]) -> Result<(), ControllerError> {
        Ok(())
    }

    fn step(&mut self, time_s: f64, sensors: &SensorFrame) -> CommandFrame {
        // A 1 s fade-in, so that the servos start from rest.
        let fade = time_s.clamp(0.0, 1.0);
        let mut q = self.posture_rad;
        for (i, q) in q.iter_mut().enumerate() {
            let phase = std::f64::consts::TAU * time_s / SWEEP_PERIOD_S[i];
            *q += fade * SWEEP_AMPLITUDE_RAD[i] * phase.sin();
        }
        CommandFrame {
            timestamp_ns: sensors.timestamp_ns,
            wheel_speed_targets_rad_s: [0.0; 3],
            leg_joint_targets_rad: q,
        }
    }

    fn controller(&self) -> Option<&Controller> {
        None
    }
}

/// Drive `variant` through `course` with the default controller (nominal
/// model), or through the [`SWEEP`], and record the motion.
pub fn record_motion(variant: &NamedVariant, course: &str) -> Result<Motion, ExpError> {
    let mut m = Motion {
        dt: variant.sim.control_period_ns as f64 * 1e-9,
        ..Motion::default()
    };
    let urdf = variant.plant.urdf()?;
    let mut push = |truth: &GroundTruth| {
        let p = truth.base_position_m;
        m.yaw.push(truth.base_yaw_rad);
        m.base.push([p[0], p[1]]);
        m.joints.push(truth.leg_joint_positions_rad);
        m.cop.push(truth.cop_m.unwrap_or([f64::NAN; 2]));
        m.three_wheels
            .push(truth.wheels_touching.iter().all(|&w| w));
    };
    if course == SWEEP {
        let mut sim = PepperSim::from_urdf_str(&urdf, variant.name, variant.sim.clone())?;
        let mut pilot = LegSweep {
            posture_rad: variant.sim.initial_leg_joint_positions_rad,
        };
        let script = Script {
            duration_s: Some(SWEEP_DURATION_S),
            ..Script::default()
        };
        let mut observer = Observer(|cycle: &Cycle<'_>| {
            if let Some(truth) = cycle.truth {
                push(truth);
            }
        });
        crate::run(&mut pilot, &mut sim, &script, &mut [&mut observer])?;
    } else {
        let run = CourseRun {
            config: Config::default(),
            sim: variant.sim.clone(),
            course: named_course(course)?,
        };
        run_course_on_plant(&run, &urdf, variant.name, None, |_, _, truth| push(truth))?;
    }
    Ok(m)
}

/// A plant's fits: every candidate with its training and held-out CoP RMS.
#[derive(Clone, Debug)]
pub struct PlantFits {
    /// `(fit, training RMS, held-out RMS)` per candidate, fewest masses first.
    pub fits: Vec<(Fit, f64, f64)>,
    /// `(URDF values, training RMS, held-out RMS)` of the one- and two-mass models.
    pub urdf: Vec<(Fit, f64, f64)>,
    /// The candidate the parsimony rule chooses.
    pub chosen: Split,
}

/// Fit every candidate on `train`, validate on `test` and choose.
pub fn fit_plant(train: &[Motion], test: &[Motion]) -> Result<PlantFits, ExpError> {
    let mut fits = Vec::new();
    let mut urdf = Vec::new();
    for split in Split::ALL {
        let leg = split.urdf_model()?.leg;
        let set =
            |ms: &[Motion]| -> Vec<_> { ms.iter().flat_map(|m| samples(m, split, &leg)).collect() };
        let (tr, te) = (set(train), set(test));
        let f = fit(split, &tr)?;
        let (a, b) = (f.rms(&tr), f.rms(&te));
        fits.push((f, a, b));
        if matches!(split, Split::One | Split::Two) {
            let u = Fit::urdf(split)?;
            let (a, b) = (u.rms(&tr), u.rms(&te));
            urdf.push((u, a, b));
        }
    }
    // A fit with a mass or height not positive is no model: not eligible.
    let errors: Vec<_> = fits
        .iter()
        .map(|f| (f.0.split, if f.0.physical() { f.2 } else { f64::NAN }))
        .collect();
    let chosen = choose(&errors).ok_or("annex B: no candidate has a finite held-out error")?;
    Ok(PlantFits { fits, urdf, chosen })
}

/// The controller's model for `fit` under `config` (its robot settings are
/// replaced by the split's): the URDF's model of that split with the masses
/// and heights replaced by the fitted ones; the offset moves the one mass
/// (one-mass model) or the base's CoM (by `offset / w_0`: the CoP's offset
/// of a model whose base mass sits there), through the URDF's base link.
pub fn fitted_model(fit: &Fit, config: &mut Config) -> Result<RobotModel, ExpError> {
    if !fit.split.controller_model() {
        return Err(format!("{}: not a model the controller runs", fit.split.name()).into());
    }
    config.robot = fit.split.settings();
    let mut model = if fit.split == Split::One {
        RobotModel::new(&config.robot, &config.support)?
    } else {
        let shift = fit.offset_m.map(|o| o / fit.shares[0]);
        let urdf = shifted_base_urdf(shift)?;
        let description = RobotDescription::from_urdf_str(&urdf, "fitted base CoM")?;
        let model = RobotModel::from_description(description, &config.robot, &config.support)?;
        let nominal = RobotModel::new(&config.robot, &config.support)?
            .leg
            .base_com();
        let moved = model.leg.base_com();
        for i in 0..2 {
            if (moved[i] - nominal[i] - shift[i]).abs() > 1e-9 {
                return Err(format!(
                    "fitted model: the base CoM moved by {:?}, not {shift:?} (link {BASE_LINK} not aligned with the ground frame)",
                    [moved[0] - nominal[0], moved[1] - nominal[1]]
                )
                .into());
            }
        }
        model
    };
    let total = model.reduced.total_mass_kg();
    let base = model.leg.base_com();
    for (j, m) in model.reduced.masses.iter_mut().enumerate() {
        m.mass_kg = fit.shares[j] * total;
        m.height_m = fit.heights[j];
    }
    if fit.split == Split::One {
        model.reduced.masses[0].reference_position_m =
            [base[0] + fit.offset_m[0], base[1] + fit.offset_m[1]];
    }
    Ok(model)
}

/// The built-in URDF with the base's CoM moved by `shift` (ground frame, m)
/// through the CoM of [`BASE_LINK`].
fn shifted_base_urdf(shift: [f64; 2]) -> Result<String, ExpError> {
    let mut robot = urdf_rs::read_from_string(PEPPER_URDF)?;
    let nominal = Split::Two.urdf_model()?;
    let base_kg = nominal.leg.base_mass_kg();
    let link = robot
        .links
        .iter_mut()
        .find(|l| l.name == BASE_LINK)
        .ok_or_else(|| format!("the built-in URDF has no link {BASE_LINK:?}"))?;
    let scale = base_kg / link.inertial.mass.value;
    for (x, s) in link.inertial.origin.xyz.0.iter_mut().zip(shift) {
        *x += s * scale;
    }
    Ok(urdf_rs::write_to_string(&robot)?)
}

/// The closed-loop course and configuration the models are compared on:
/// the limits course at the looser limits, where the CoP constraints are
/// active ([`crate::courses::loose_configuration`]).
pub const CLOSED_COURSE: &str = "limits";

/// The closed loop on `variant` with the MPC built on `fit` (`None`: the
/// URDF's two-mass model) at the looser limits over the limits course.
pub fn closed_on_plant(variant: &NamedVariant, fit: Option<&Fit>) -> Result<Outcome, ExpError> {
    let mut config = loose_configuration(&Config::default());
    let model = match fit {
        Some(f) => fitted_model(f, &mut config)?,
        None => RobotModel::new(&config.robot, &config.support)?,
    };
    let controller = Controller::with_model(config, model)?;
    let urdf = variant.plant.urdf()?;
    closed_loop_on_plant(
        controller,
        (&urdf, variant.name),
        loose_plant(&variant.sim),
        limits_course(),
        None,
        None,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The fitted parameters land in the model the controller is built on.
    #[test]
    fn the_fitted_parameters_reach_the_model() {
        let fit = Fit {
            split: Split::Two,
            shares: vec![0.5, 0.5],
            heights: vec![0.08, 0.82],
            offset_m: [0.01, -0.005],
        };
        let mut config = Config::default();
        let model = fitted_model(&fit, &mut config).unwrap();
        let m = &model.reduced.masses;
        assert!((m[0].mass_kg / model.reduced.total_mass_kg() - 0.5).abs() < 1e-12);
        assert_eq!((m[0].height_m, m[1].height_m), (0.08, 0.82));
        let nominal = RobotModel::pepper().unwrap().leg.base_com();
        let b = model.leg.base_com();
        assert!((b[0] - nominal[0] - 0.02).abs() < 1e-9, "{b:?}");
        assert!((b[1] - nominal[1] + 0.01).abs() < 1e-9, "{b:?}");
        let three = Fit {
            split: Split::Three,
            shares: vec![0.5, 0.1, 0.4],
            heights: vec![0.1, 0.5, 0.9],
            offset_m: [0.0; 2],
        };
        let model = fitted_model(&three, &mut config).unwrap();
        assert_eq!(model.reduced.len(), 3);
        assert_eq!(model.reduced.masses[2].height_m, 0.9);
        Controller::with_model(config.clone(), model).unwrap();
        let one = Fit {
            split: Split::One,
            shares: vec![1.0],
            heights: vec![0.4],
            offset_m: [0.02, 0.0],
        };
        let model = fitted_model(&one, &mut config).unwrap();
        let r = model.reduced.masses[0].reference_position_m;
        assert!((r[0] - nominal[0] - 0.02).abs() < 1e-12, "{r:?}");
        assert_eq!(model.reduced.masses[0].height_m, 0.4);
        Controller::with_model(config, model).unwrap();
    }

    #[test]
    fn the_plants_are_known() {
        for name in plants(false) {
            plant(name).unwrap();
        }
        let heavy = plant_partition(&plant("upper-x1.3").unwrap(), Split::Two).unwrap();
        let urdf = Fit::urdf(Split::Two).unwrap();
        assert!(heavy.shares[1] > urdf.shares[1] + 0.03, "{heavy:?}");
        let shift = plant_com_shift(&plant("com-fwd-3cm").unwrap()).unwrap();
        assert!(shift[0] > 0.005 && shift[1].abs() < 1e-9, "{shift:?}");
    }
}
