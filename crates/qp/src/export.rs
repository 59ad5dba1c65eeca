//! The QP export record: the JSON format of [`DenseQp::to_json_string`]
//! (`n`, `m`, `H` row-major, `g`, `C` row-major with the finite simple bounds
//! folded in as unit rows, `l`, `u`, infinities as `null`) plus the solution
//! `x`, its `objective` `1/2 x'Hx + g'x` and the `mode` that produced it.
//! Documented in `docs/qp-export.md`.

use serde_json::Value;

use crate::qp::{DenseQp, QpError};

/// One exported QP with its solution.
#[derive(Clone, Debug)]
pub struct QpRecord {
    /// The QP (simple bounds folded into `C` once written).
    pub qp: DenseQp,
    /// The solution, length `n`.
    pub x: Vec<f64>,
    /// Objective at `x`.
    pub objective: f64,
    /// Mode name (`"balanced"`, `"tilt_recovery"`, `"landing"`).
    pub mode: String,
}

fn json_error(detail: impl Into<String>) -> QpError {
    QpError::Json {
        detail: detail.into(),
    }
}

impl QpRecord {
    /// Serialize `qp` with its solution `x` (objective computed from `qp`).
    pub fn to_json_string(qp: &DenseQp, x: &[f64], mode: &str) -> Result<String, QpError> {
        if x.len() != qp.n() {
            return Err(json_error(format!(
                "solution has {} entries, the QP has {}",
                x.len(),
                qp.n()
            )));
        }
        if let Some(i) = x.iter().position(|v| !v.is_finite()) {
            return Err(json_error(format!("solution x[{i}] is not finite")));
        }
        let text = qp.to_json_string()?;
        let mut value: Value =
            serde_json::from_str(&text).map_err(|e| json_error(e.to_string()))?;
        let Value::Object(map) = &mut value else {
            return Err(json_error("the QP did not serialize to an object"));
        };
        map.insert("x".into(), Value::from(x.to_vec()));
        map.insert("objective".into(), Value::from(qp.objective(x)));
        map.insert("mode".into(), Value::from(mode));
        serde_json::to_string(&value).map_err(|e| json_error(e.to_string()))
    }

    /// Read a record written by [`to_json_string`](Self::to_json_string).
    pub fn from_json_str(text: &str) -> Result<Self, QpError> {
        let mut value: Value = serde_json::from_str(text).map_err(|e| json_error(e.to_string()))?;
        let Value::Object(map) = &mut value else {
            return Err(json_error("a QP record must be a JSON object"));
        };
        let x = map
            .remove("x")
            .ok_or_else(|| json_error("field \"x\" missing"))?;
        let objective = map
            .remove("objective")
            .ok_or_else(|| json_error("field \"objective\" missing"))?;
        let mode = map
            .remove("mode")
            .ok_or_else(|| json_error("field \"mode\" missing"))?;
        let x: Vec<f64> =
            serde_json::from_value(x).map_err(|e| json_error(format!("field \"x\": {e}")))?;
        let objective = objective
            .as_f64()
            .ok_or_else(|| json_error("field \"objective\" is not a number"))?;
        let mode = mode
            .as_str()
            .ok_or_else(|| json_error("field \"mode\" is not a string"))?
            .to_string();
        let qp = DenseQp::from_json_str(&value.to_string())?;
        if x.len() != qp.n() {
            return Err(json_error(format!(
                "field \"x\" has {} entries, n = {}",
                x.len(),
                qp.n()
            )));
        }
        Ok(Self {
            qp,
            x,
            objective,
            mode,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_keeps_bounds_as_rows() {
        let mut qp = DenseQp::zeros(2, 1);
        qp.hessian = faer::Mat::from_fn(2, 2, |i, j| if i == j { 2.0 } else { 0.5 });
        qp.gradient = vec![1.0, -1.0];
        qp.constraints = faer::Mat::from_fn(1, 2, |_, j| j as f64 + 1.0);
        qp.upper = vec![3.0];
        qp.bounds_lower = vec![0.0, f64::NEG_INFINITY];
        let text = QpRecord::to_json_string(&qp, &[0.25, 0.5], "balanced").unwrap();
        let back = QpRecord::from_json_str(&text).unwrap();
        assert_eq!(back.qp.m(), 2);
        assert_eq!(back.qp.lower[1], 0.0);
        assert!(back.qp.upper[1].is_infinite());
        assert_eq!(back.x, vec![0.25, 0.5]);
        assert_eq!(back.mode, "balanced");
        assert_eq!(back.objective, qp.objective(&[0.25, 0.5]));
        assert!(QpRecord::to_json_string(&qp, &[0.0], "balanced").is_err());
        assert!(QpRecord::from_json_str("[1]").is_err());
    }
}
