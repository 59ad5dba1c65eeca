//! A simulated Pepper that differs from the controller's model.
//!
//! The controller builds its two-mass model from the built-in URDF; a real
//! robot never matches it exactly (a tablet or a payload on the torso, worn
//! parts, calibration). A [`PlantVariant`] rewrites the URDF the *simulator*
//! is built from (link masses scaled, centres of mass shifted) while the
//! controller keeps the nominal model, so that closed-loop tests can show the
//! controller is robust to a robot it was not tuned on.

use omnimpc_model::PEPPER_URDF;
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
}

impl Default for PlantVariant {
    fn default() -> Self {
        Self {
            upper_body_mass_scale: 1.0,
            upper_body_com_shift_m: [0.0; 3],
            base_mass_scale: 1.0,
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
    /// The built-in URDF does not hold a link the variant changes.
    #[error("plant variant: the built-in URDF has no link named {0:?}")]
    MissingLink(&'static str),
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
        urdf_rs::write_to_string(&robot).map_err(|e| PlantVariantError::Urdf(e.to_string()))
    }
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
}
