//! What the controller reports about each cycle (recorded to MCAP as `/diagnostics`).

use serde::{Deserialize, Serialize};

/// Why the cycle did not use a fresh plan, if it did not.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CycleFault {
    /// A fresh plan was computed and applied.
    #[default]
    None,
    /// The observer rejected the frame (timestamp going backwards, too short an interval).
    ObserverRejected,
    /// The QP data could not be formed (non-finite state).
    FormulationFailed,
    /// The primary solver failed and the fallback solver too (or is disabled).
    SolverFailed,
    /// The plan could not be decoded or was not finite.
    PlanInvalid,
}

/// Diagnostics of one control cycle.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Diagnostics {
    /// Sensor frame timestamp, ns.
    pub timestamp_ns: u64,
    /// Mode the plan was computed in: `"balanced"`, `"tilting"`, `"landing"`
    /// or `"safe_stop"` (the supervisor's `Mode::name`).
    pub mode: &'static str,
    /// Recovery strategy in use (`[supervisor] strategy`).
    pub strategy: &'static str,
    /// While tilting: the lifted wheel the mode was entered for (-1 otherwise).
    pub mode_lifted_wheel: i32,
    /// While tilting: the planned impact sample `k*` (1..=N; 0 otherwise).
    pub impact_step: u32,
    /// While tilting: predicted time to the impact, s (0 otherwise).
    pub impact_time_s: f64,
    /// While tilting: predicted tilt rate just before the impact, rad/s (0 otherwise).
    pub impact_rate_rad_s: f64,
    /// While tilting: whether the chosen plan recovers within the tolerance.
    pub recovery_feasible: bool,
    /// QPs solved this cycle.
    pub qp_count: u32,
    /// Mode transitions since start.
    pub mode_transitions: u64,
    /// What went wrong this cycle.
    pub fault: CycleFault,
    /// Where the safe fallback is: `"nominal"`, `"holding"` or `"stopping"`.
    pub fallback: &'static str,
    /// Cycles since the last fresh plan (0 when nominal).
    pub fallback_cycles: u32,
    /// Whether any sensor group was rejected by the observer this cycle.
    pub sensor_rejected: bool,
    /// Estimated base-mass position (world), m.
    pub base_position_m: [f64; 2],
    /// Estimated base-mass velocity (world), m/s.
    pub base_velocity_m_s: [f64; 2],
    /// Estimated `c - b` (world), m.
    pub body_offset_m: [f64; 2],
    /// Estimated yaw, rad.
    pub yaw_rad: f64,
    /// Estimated ground inclination, rad.
    pub slope_rad: f64,
    /// Estimated downhill heading (world), rad.
    pub slope_heading_rad: f64,
    /// Estimated tilt angle about an edge (0 on three wheels), rad.
    pub tilt_angle_rad: f64,
    /// Lifted wheel of the estimated tilt (-1 on three wheels).
    pub tilt_lifted_wheel: i32,
    /// CoP of the model at the current state (world), m.
    pub cop_m: [f64; 2],
    /// Smallest distance of the planned CoP from the (unshrunk) triangle's edges over the horizon, m.
    pub min_planned_cop_margin_m: f64,
    /// Largest slack of the softened constraints, SI units of the constraint.
    pub max_slack: f64,
    /// QP solver used (`"active-set"` or `"clarabel"`).
    pub solver: &'static str,
    /// Solver iterations.
    pub qp_iterations: u32,
    /// Time of this cycle's QP solves, µs (measured by the injected clock; 0 without one).
    pub qp_time_us: f64,
    /// Commanded base twist (base frame): vx m/s, vy m/s, wz rad/s.
    pub commanded_twist: [f64; 3],
    /// Factor the wheel speeds were scaled by to respect the wheel limit.
    pub wheel_scale: f64,
    /// The leg IK failed and the previous joint targets were held.
    pub leg_ik_failed: bool,
}

/// The JSON schema of [`Diagnostics`] for the MCAP `/diagnostics` channel
/// (flat, versioned, so Foxglove plots every field).
pub const DIAGNOSTICS_SCHEMA_NAME: &str = "omnimpc.Diagnostics.v2";

/// The schema text.
pub fn diagnostics_json_schema() -> String {
    let number = r#"{"type":"number"}"#;
    let pair = r#"{"type":"array","items":{"type":"number"},"minItems":2,"maxItems":2}"#;
    let triple = r#"{"type":"array","items":{"type":"number"},"minItems":3,"maxItems":3}"#;
    let string = r#"{"type":"string"}"#;
    let boolean = r#"{"type":"boolean"}"#;
    let fields: &[(&str, &str)] = &[
        ("timestamp_ns", r#"{"type":"integer"}"#),
        ("mode", string),
        ("strategy", string),
        ("mode_lifted_wheel", r#"{"type":"integer"}"#),
        ("impact_step", r#"{"type":"integer"}"#),
        ("impact_time_s", number),
        ("impact_rate_rad_s", number),
        ("recovery_feasible", boolean),
        ("qp_count", r#"{"type":"integer"}"#),
        ("mode_transitions", r#"{"type":"integer"}"#),
        ("fault", string),
        ("fallback", string),
        ("fallback_cycles", r#"{"type":"integer"}"#),
        ("sensor_rejected", boolean),
        ("base_position_m", pair),
        ("base_velocity_m_s", pair),
        ("body_offset_m", pair),
        ("yaw_rad", number),
        ("slope_rad", number),
        ("slope_heading_rad", number),
        ("tilt_angle_rad", number),
        ("tilt_lifted_wheel", r#"{"type":"integer"}"#),
        ("cop_m", pair),
        ("min_planned_cop_margin_m", number),
        ("max_slack", number),
        ("solver", string),
        ("qp_iterations", r#"{"type":"integer"}"#),
        ("qp_time_us", number),
        ("commanded_twist", triple),
        ("wheel_scale", number),
        ("leg_ik_failed", boolean),
    ];
    let body: Vec<String> = fields.iter().map(|(k, v)| format!("\"{k}\":{v}")).collect();
    format!(
        "{{\"title\":\"{DIAGNOSTICS_SCHEMA_NAME}\",\"type\":\"object\",\"properties\":{{{}}}}}",
        body.join(",")
    )
}
