//! `cargo xtask model [--urdf PATH] [--config FILE] [--json]`: print the reduced
//! model derived from the URDF.

use omnimpc_controller::Config;
use omnimpc_model::{RobotModel, TiltModel};
use serde::Serialize;

/// Arguments of `cargo xtask model`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// URDF to read instead of the built-in `data/pepper.urdf`.
    #[arg(long)]
    urdf: Option<String>,
    /// Controller configuration (TOML) whose `[robot]` and `[support]` sections apply.
    #[arg(long)]
    config: Option<String>,
    /// Print one JSON object instead of tables.
    #[arg(long)]
    json: bool,
}

#[derive(Serialize)]
struct WheelOut {
    name: String,
    x: f64,
    y: f64,
    theta: f64,
    d: f64,
    axle_yaw: f64,
}

#[derive(Serialize)]
struct EdgeOut {
    wheels: [String; 2],
    lifted_wheel: String,
    omega: f64,
    tip_angle_deg: f64,
    margin_m: f64,
}

#[derive(Serialize)]
struct MassOut {
    name: String,
    mass: f64,
    height: f64,
    x: f64,
    y: f64,
}

#[derive(Serialize)]
struct ModelOut {
    source: String,
    total_mass: f64,
    com_height: f64,
    com_x: f64,
    com_y: f64,
    m_b: f64,
    h_b: f64,
    m_c: f64,
    h_c: f64,
    masses: Vec<MassOut>,
    wheel_radius: f64,
    wheels: Vec<WheelOut>,
    edges: Vec<EdgeOut>,
}

/// Run the task.
pub fn run(args: &Args) -> Result<(), crate::TaskError> {
    let mut config = match &args.config {
        Some(path) => Config::from_toml_file(path)?,
        None => Config::default(),
    };
    if let Some(urdf) = &args.urdf {
        config.robot.urdf = Some(urdf.clone());
    }
    let model = RobotModel::new(&config.robot, &config.support)?;
    let out = describe(&model);
    if args.json {
        println!("{}", serde_json::to_string(&out)?);
        return Ok(());
    }
    println!("robot model from {}", out.source);
    println!("  total mass        {:8.4} kg", out.total_mass);
    println!(
        "  CoM               ({:.4}, {:.4}, {:.4}) m",
        out.com_x, out.com_y, out.com_height
    );
    println!("  wheel radius      {:8.4} m", out.wheel_radius);
    println!("\n  point masses          mass (kg)  height (m)   x (m)     y (m)");
    for m in &out.masses {
        println!(
            "  {:<20} {:9.4}  {:9.4}  {:8.4}  {:8.4}",
            m.name, m.mass, m.height, m.x, m.y
        );
    }
    println!("\n  wheel      x (m)     y (m)   theta (deg)  d (m)   axle yaw (deg)");
    for w in &out.wheels {
        println!(
            "  {:<8} {:8.4}  {:8.4}  {:10.2}  {:7.4}  {:10.2}",
            w.name,
            w.x,
            w.y,
            w.theta.to_degrees(),
            w.d,
            w.axle_yaw.to_degrees()
        );
    }
    println!("\n  edge (wheels on ground)  lifts    omega (rad/s)  static tip (deg)  margin (m)");
    for e in &out.edges {
        println!(
            "  {:<24} {:<8} {:12.4}  {:14.2}  {:9.3}",
            format!("{}-{}", e.wheels[0], e.wheels[1]),
            e.lifted_wheel,
            e.omega,
            e.tip_angle_deg,
            e.margin_m
        );
    }
    Ok(())
}

fn describe(model: &RobotModel) -> ModelOut {
    let masses = &model.reduced.masses;
    let (m_b, h_b) = (masses[0].mass_kg, masses[0].height_m);
    let (m_c, h_c) = if masses.len() > 1 {
        let upper: f64 = masses[1..].iter().map(|m| m.mass_kg).sum();
        let moment: f64 = masses[1..].iter().map(|m| m.mass_kg * m.height_m).sum();
        (upper, moment / upper)
    } else {
        (0.0, 0.0)
    };
    let offsets = model.reference_offsets_m();
    let gravity = model.flat_gravity();
    let edges = model
        .support_triangle()
        .edges()
        .iter()
        .map(|e| {
            let tilt = TiltModel::new(&model.reduced, e, &offsets, gravity, model.tilt_inertia);
            EdgeOut {
                wheels: [
                    model.wheels[e.wheels[0]].name.clone(),
                    model.wheels[e.wheels[1]].name.clone(),
                ],
                lifted_wheel: model.wheels[e.lifted_wheel].name.clone(),
                omega: tilt.omega_rad_s(),
                tip_angle_deg: TiltModel::static_tip_angle_rad(&model.reduced, e, &offsets)
                    .to_degrees(),
                margin_m: e.margin_m,
            }
        })
        .collect();
    ModelOut {
        source: model.description.source_name.clone(),
        total_mass: model.total_mass_kg,
        com_height: model.com_m[2],
        com_x: model.com_m[0],
        com_y: model.com_m[1],
        m_b,
        h_b,
        m_c,
        h_c,
        masses: masses
            .iter()
            .map(|m| MassOut {
                name: m.name.clone(),
                mass: m.mass_kg,
                height: m.height_m,
                x: m.reference_position_m[0],
                y: m.reference_position_m[1],
            })
            .collect(),
        wheel_radius: model.omniwheel.radius_m,
        wheels: model
            .wheels
            .iter()
            .map(|w| WheelOut {
                name: w.name.clone(),
                x: w.contact_m[0],
                y: w.contact_m[1],
                theta: w.contact_angle_rad,
                d: w.contact_distance_m,
                axle_yaw: w.axle_yaw_rad,
            })
            .collect(),
        edges,
    }
}
