//! What the controller reports about each cycle (recorded to MCAP as `/diagnostics`).

use omnimpc_model::WheelId;
use omnimpc_observer::FrameTime;
use omnimpc_supervisor::{Mode, RecoveryStrategy};
use serde::{Deserialize, Serialize, Serializer};

use crate::config::SolverBackend;
use crate::safety::FallbackState;
use crate::tilt_decision::RecoveryDecision;

/// Why the cycle did not use a fresh plan, if it did not.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CycleFault {
    /// A fresh plan was computed and applied.
    #[default]
    None,
    /// The observer rejected the frame for its timestamp (backwards, repeated,
    /// too soon or too far ahead: [`Diagnostics::frame_time`]).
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
    /// Mode the plan was computed in; written as its name (`"balanced"`,
    /// `"tilting"`, `"landing"` or `"safe_stop"`, the supervisor's
    /// `Mode::name`), `""` before the first cycle (`None`).
    #[serde(serialize_with = "name_or_empty")]
    pub mode: Option<Mode>,
    /// Recovery strategy in use (`[supervisor] strategy`), written as its
    /// name; `""` before the first cycle.
    #[serde(serialize_with = "name_or_empty")]
    pub strategy: Option<RecoveryStrategy>,
    /// While tilting: the lifted wheel the mode was entered for (written as
    /// its driver index, -1 for none).
    #[serde(serialize_with = "wheel_or_minus_one")]
    pub mode_lifted_wheel: Option<WheelId>,
    /// While tilting: the planned impact sample `k*` (1..=N; 0 otherwise).
    pub impact_step: u32,
    /// While tilting: predicted time to the impact, s (0 otherwise).
    pub impact_time_s: f64,
    /// While tilting: predicted tilt rate just before the impact, rad/s (0 otherwise).
    pub impact_rate_rad_s: f64,
    /// While tilting: whether the chosen plan recovers within the tolerance.
    pub recovery_feasible: bool,
    /// Whether the tilt-recovery plan was used or declined for the balanced
    /// plan, and why, written as its name (`"not_tilting"`, `"used"`,
    /// `"declined_no_better"`, `"declined_infeasible"`,
    /// `"used_no_balanced_plan"`, `"declined_off_edge"`; [`RecoveryDecision`]).
    pub recovery_decision: RecoveryDecision,
    /// QPs solved this cycle.
    pub qp_count: u32,
    /// Mode transitions since start.
    pub mode_transitions: u64,
    /// What went wrong this cycle.
    pub fault: CycleFault,
    /// How the observer judged the frame's timestamp, written as its name
    /// (`"regular"`, `"first"`, `"gap"`, `"backwards"`, `"repeated"`,
    /// `"too_soon"`, `"jump"`, `"resync_timeline"`, `"resync_limit"`:
    /// [`FrameTime::name`]; docs/observer.md "Time faults").
    #[serde(serialize_with = "frame_time_name")]
    pub frame_time: FrameTime,
    /// Frames rejected in a row for their timestamps, up to this one (0 after
    /// an accepted frame).
    pub rejected_frames: u32,
    /// Where the safe fallback is, written as `"nominal"`, `"holding"` or
    /// `"stopping"` ([`FallbackState::name`]); `""` before the first cycle.
    #[serde(serialize_with = "name_or_empty")]
    pub fallback: Option<FallbackState>,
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
    /// Lifted wheel of the estimated tilt (written as its driver index, -1
    /// on three wheels).
    #[serde(serialize_with = "wheel_or_minus_one")]
    pub tilt_lifted_wheel: Option<WheelId>,
    /// CoP of the model at the current state (world), m.
    pub cop_m: [f64; 2],
    /// Smallest distance of the planned CoP from the (unshrunk) triangle's edges over the horizon, m.
    pub min_planned_cop_margin_m: f64,
    /// Largest slack of the softened constraints, SI units of the constraint.
    pub max_slack: f64,
    /// QP solver used, written as `"active-set"` or `"clarabel"`
    /// ([`SolverBackend::name`]); `""` before the first cycle.
    #[serde(serialize_with = "name_or_empty")]
    pub solver: Option<SolverBackend>,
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
    /// How far the planned body offset was moved into the leg's reach box
    /// before the IK, m (0 when the plan kept inside it).
    pub body_clamp_m: f64,
    /// While tilting: the time budget (`supervisor.tilting_budget_us`) cut
    /// the impact search, which kept the best plan of the candidates solved.
    pub search_budget_spent: bool,
    /// While tilting: the impact was predicted closer than one sampling
    /// period and the landing plan was used instead of the impact search
    /// (`impact_time_s` is that prediction, `impact_step` 0).
    pub landing_handover: bool,
    /// While tilting: the external tilt acceleration (a push still acting)
    /// the tilt recovery's tilt model assumed now, rad/s² (0: none;
    /// `supervisor.tilt_disturbance_persistence_s`).
    pub tilt_disturbance_rad_s2: f64,
    /// The observer's slip flag: the wheels' odometry disagrees with the IMU
    /// (docs/observer.md "Wheel slip"); a run of cycles with it set is a
    /// slip episode.
    pub wheel_slip: bool,
    /// The observer's slip score (the flag from 1 on).
    pub slip_score: f64,
}

impl Diagnostics {
    /// The mode's name as written to the JSON (`""` before the first cycle).
    pub fn mode_name(&self) -> &'static str {
        self.mode.map_or("", |m| m.name())
    }
}

/// What the diagnostics write for an enum: its short name.
trait Named {
    fn name(&self) -> &'static str;
}

/// Each enum's inherent `name` is what the diagnostics write.
macro_rules! named_by_inherent_name {
    ($($ty:ty),+) => {
        $(impl Named for $ty {
            fn name(&self) -> &'static str {
                <$ty>::name(self)
            }
        })+
    };
}

named_by_inherent_name!(Mode, RecoveryStrategy, FallbackState, SolverBackend);

fn name_or_empty<T: Named, S: Serializer>(value: &Option<T>, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(value.as_ref().map_or("", |v| v.name()))
}

fn frame_time_name<S: Serializer>(time: &FrameTime, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(time.name())
}

fn wheel_or_minus_one<S: Serializer>(wheel: &Option<WheelId>, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_i32(WheelId::index_or_minus_one(*wheel))
}

/// The JSON schema of [`Diagnostics`] for the MCAP `/diagnostics` channel
/// (flat, versioned, so Foxglove plots every field).
pub const DIAGNOSTICS_SCHEMA_NAME: &str = "omnimpc.Diagnostics.v5";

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
        ("recovery_decision", string),
        ("qp_count", r#"{"type":"integer"}"#),
        ("mode_transitions", r#"{"type":"integer"}"#),
        ("fault", string),
        ("frame_time", string),
        ("rejected_frames", r#"{"type":"integer"}"#),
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
        ("body_clamp_m", number),
        ("search_budget_spent", boolean),
        ("landing_handover", boolean),
        ("tilt_disturbance_rad_s2", number),
        ("wheel_slip", boolean),
        ("slip_score", number),
    ];
    let body: Vec<String> = fields.iter().map(|(k, v)| format!("\"{k}\":{v}")).collect();
    format!(
        "{{\"title\":\"{DIAGNOSTICS_SCHEMA_NAME}\",\"type\":\"object\",\"properties\":{{{}}}}}",
        body.join(",")
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::Value;

    fn sample() -> Diagnostics {
        Diagnostics {
            timestamp_ns: 7,
            mode: Some(Mode::Tilting {
                lifted_wheel: WheelId::Back,
            }),
            strategy: Some(RecoveryStrategy::UnifiedSearch),
            mode_lifted_wheel: Some(WheelId::Back),
            impact_step: 4,
            recovery_decision: RecoveryDecision::DeclinedNoBetter,
            qp_count: 16,
            fault: CycleFault::SolverFailed,
            fallback: Some(FallbackState::Holding(3)),
            fallback_cycles: 3,
            tilt_lifted_wheel: None,
            solver: Some(SolverBackend::ActiveSet),
            wheel_scale: 1.0,
            ..Diagnostics::default()
        }
    }

    /// The keys of `json` (one flat object) in the order they are written.
    fn keys_in_order(json: &str) -> Vec<String> {
        let object: serde_json::Map<String, Value> = serde_json::from_str(json).expect("object");
        let mut keys: Vec<(usize, String)> = object
            .keys()
            .map(|k| (json.find(&format!("\"{k}\":")).expect("key"), k.clone()))
            .collect();
        keys.sort();
        keys.into_iter().map(|(_, k)| k).collect()
    }

    #[test]
    fn enums_are_written_as_the_names_and_indices_of_the_v3_schema() {
        let v = serde_json::to_value(sample()).expect("json");
        assert_eq!(v["recovery_decision"], "declined_no_better");
        assert_eq!(
            serde_json::to_value(Diagnostics::default()).expect("json")["recovery_decision"],
            "not_tilting"
        );
        assert_eq!(v["mode"], "tilting");
        assert_eq!(v["strategy"], "unified_search");
        assert_eq!(v["mode_lifted_wheel"], 2);
        assert_eq!(v["fault"], "solver_failed");
        assert_eq!(v["fallback"], "holding");
        assert_eq!(v["tilt_lifted_wheel"], -1);
        assert_eq!(v["solver"], "active-set");
        let names = |d: &Diagnostics| {
            let v = serde_json::to_value(d).expect("json");
            [
                v["mode"].clone(),
                v["fallback"].clone(),
                v["solver"].clone(),
            ]
        };
        // Before the first cycle: empty names.
        assert_eq!(names(&Diagnostics::default()), ["", "", ""]);
        let d = Diagnostics {
            mode: Some(Mode::SafeStop),
            fallback: Some(FallbackState::Stopping),
            solver: Some(SolverBackend::Clarabel),
            ..Diagnostics::default()
        };
        assert_eq!(names(&d), ["safe_stop", "stopping", "clarabel"]);
    }

    #[test]
    fn the_schema_lists_exactly_the_written_keys_in_order_with_their_types() {
        let json = serde_json::to_string(&sample()).expect("json");
        let written = keys_in_order(&json);
        let schema_text = diagnostics_json_schema();
        let schema: Value = serde_json::from_str(&schema_text).expect("schema is JSON");
        assert_eq!(schema["title"], DIAGNOSTICS_SCHEMA_NAME);
        let properties_at = schema_text.find("\"properties\":").expect("properties");
        let properties = &schema_text[properties_at + "\"properties\":".len()..];
        let documented = keys_in_order(&properties[..properties.len() - 1]);
        assert_eq!(written, documented);
        let values: Value = serde_json::from_str(&json).expect("json");
        for key in &written {
            let value = &values[key.as_str()];
            let kind = &schema["properties"][key.as_str()];
            let ok = match kind["type"].as_str() {
                Some("integer") => value.is_i64() || value.is_u64(),
                Some("number") => value.is_number(),
                Some("string") => value.is_string(),
                Some("boolean") => value.is_boolean(),
                Some("array") => value
                    .as_array()
                    .is_some_and(|a| Some(a.len() as u64) == kind["minItems"].as_u64()),
                _ => false,
            };
            assert!(ok, "{key}: {value} does not match the schema's {kind}");
        }
    }

    #[test]
    fn solver_names_are_the_solvers_own() {
        use omnimpc_qp_formulation::{ActiveSetSolver, ClarabelSolver, QpSolver};
        assert_eq!(
            SolverBackend::ActiveSet.name(),
            ActiveSetSolver::default().name()
        );
        let clarabel = ClarabelSolver::new(Default::default()).expect("clarabel");
        assert_eq!(SolverBackend::Clarabel.name(), clarabel.name());
    }
}
