//! Print the physical recovery limit of Pepper per push direction (0.15 s at
//! 0.9 m): passive (closed form and integrated), with the extreme base motion,
//! and with the base and a leg shift, at 3.25 N·m (the URDF's wheel torque)
//! and 6 N·m at the wheel, with the wheels rolling on their 0.07 m radius
//! (the default) and, for the passive limit, with a sharp contact.
//!
//! `cargo run --release -p omnimpc-model --example recovery_limit`

use omnimpc_model::{BaseMotion, PivotKind, RecoveryLimit, RecoveryLimitSettings, RobotModel};

fn main() -> Result<(), omnimpc_model::ModelError> {
    let robot = RobotModel::pepper()?;
    let defaults = RecoveryLimitSettings::default();
    println!(
        "push {} s at {} m, base acceleration <= {} m/s², wheel speed <= {} rad/s, fall at {:.1}°, leg reach x {} / y {} m at <= {} m/s²",
        defaults.push_duration_s,
        defaults.push_height_m,
        defaults.base_acceleration_m_s2,
        defaults.wheel_speed_rad_s,
        defaults.fall_tilt_rad.to_degrees(),
        defaults.body_offset_x_m,
        defaults.body_offset_y_m,
        defaults.body_acceleration_m_s2,
    );
    for torque in [3.25, 6.0] {
        let settings = RecoveryLimitSettings {
            wheel_torque_n_m: torque,
            ..defaults.clone()
        };
        let limit = RecoveryLimit::new(&robot, &settings)?;
        println!();
        println!("wheel torque {torque} N·m (impulses in N·s)");
        let sharp = RecoveryLimit::new(
            &robot,
            &RecoveryLimitSettings {
                wheel_rolling_radius_m: 0.0,
                ..settings.clone()
            },
        )?;
        println!(
            "| direction | pivot | traction N | speed m/s | passive, closed form | passive, held | passive, pinned | passive, sharp contact | base motion | base + leg | edge CoP margin, passive / base, mm |"
        );
        println!("|---|---|---|---|---|---|---|---|---|---|---|");
        for d in limit.table()? {
            let direction = d.direction_deg;
            let pivot = match d.axis.kind {
                PivotKind::Edge { lifted_wheel } => format!("edge, lifts {}", wheel(lifted_wheel)),
                PivotKind::Vertex { wheel: w } => format!("over {} or its edges", wheel(w)),
            };
            let margin = |j: f64, motion| -> Result<String, omnimpc_model::ModelError> {
                let m = limit.simulate(direction, j, motion)?.min_edge_cop_margin_m;
                Ok(if m.is_finite() {
                    format!("{:.0}", 1e3 * m)
                } else {
                    "-".into()
                })
            };
            let margins = format!(
                "{} / {}",
                margin(d.passive_n_s, BaseMotion::Held)?,
                margin(d.base_motion_n_s, BaseMotion::Extreme)?
            );
            println!(
                "| {:>3.0}° | {pivot} | {:.1} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {margins} |",
                direction,
                d.axis.traction_limit_n,
                d.axis.speed_limit_m_s,
                d.passive_closed_form_n_s,
                d.passive_n_s,
                limit.limit_n_s(direction, BaseMotion::Pinned)?,
                sharp.limit_n_s(direction, BaseMotion::Held)?,
                d.base_motion_n_s,
                d.base_and_leg_n_s,
            );
        }
        for direction in [0.0, 90.0] {
            let j = limit.limit_n_s(direction, BaseMotion::ExtremeWithLeg)?;
            let run = limit.simulate(direction, j, BaseMotion::ExtremeWithLeg)?;
            println!(
                "{direction}° at {j:.2} N s with base and leg: max tilt {:.1}°, landing at {:.2} s, peak traction {:.0} N, peak speed {:.2} m/s, leg {:?}",
                run.max_tilt_rad.to_degrees(),
                run.landing_s.unwrap_or(f64::NAN),
                run.peak_traction_n,
                run.peak_speed_m_s,
                run.leg,
            );
        }
    }
    Ok(())
}

fn wheel(index: usize) -> &'static str {
    ["WheelFL", "WheelFR", "WheelB"]
        .get(index)
        .copied()
        .unwrap_or("?")
}
