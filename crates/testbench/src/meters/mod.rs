//! Meters: observers of the loop ([`crate::run_loop::Meter`]) that judge a
//! run, mostly from the simulator's ground truth.
//!
//! - [`CourseMeter`]: tracking against the reference as given and against
//!   its limit-respecting causal floor ([`CausalFloor`]), the true
//!   CoP margin, lifted wheels, tilt, falls ([`crate::closed_loop::CourseSummary`]);
//! - [`preview_floor`]: the floor of a reference known ahead (a QP over the course);
//! - [`PushMeter`]: what a push did ([`crate::push::PushSummary`]);
//! - [`TimingMeter`]: the planning time of the cycles (diagnostics `qp_time_us`);
//! - [`true_cop_margin`]: the one definition of the CoP margin from the ground truth.

mod course;
mod floor;
mod preview_floor;
mod push;
mod timing;

pub use course::CourseMeter;
pub use floor::{AxisLimits, CausalFloor, JerkLimitedAxis};
pub use preview_floor::{PreviewFloor, PreviewFloorLimits, preview_floor};
pub use push::PushMeter;
pub use timing::TimingMeter;

use omnimpc_model::SupportTriangle;
use omnimpc_sim::GroundTruth;

/// The distance of the true CoP (from the contact forces) inside the triangle
/// of the true wheel contacts, m (negative: outside); `-inf` when there is no
/// CoP (no wheel touches the ground) or no triangle: no support at all.
pub fn true_cop_margin(truth: &GroundTruth) -> f64 {
    let contacts = truth.wheel_contact_points_m.map(|p| [p[0], p[1]]);
    match (truth.cop_m, SupportTriangle::new(contacts, [0.0; 3])) {
        (Some(cop), Ok(triangle)) => triangle.margin_of(cop),
        _ => f64::NEG_INFINITY,
    }
}
