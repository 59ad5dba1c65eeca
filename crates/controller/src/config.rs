//! The whole configuration of the closed loop, read from one TOML file.
//!
//! It holds the model's sections (`[robot]`, `[horizon]`, `[limits]`,
//! `[weights]`, `[support]`, see `omnimpc_model::ControllerConfig`) and those
//! of the crates above it (`[observer]`, `[solver]`, `[safety]`).
//! `data/pepper.toml` writes every default out.

use omnimpc_model::{
    ControllerConfig, HorizonSettings, LimitSettings, RobotSettings, SupportSettings,
    WeightSettings,
};
use omnimpc_observer::ObserverSettings;
use omnimpc_qp_formulation::{ActiveSetSettings, ClarabelSettings};
use omnimpc_supervisor::SupervisorSettings;
use serde::{Deserialize, Serialize};

use crate::error::ControllerError;
use crate::safety::SafetySettings;

/// Which QP solver the controller uses.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SolverBackend {
    /// The real-time dense dual active-set solver (default).
    #[default]
    ActiveSet,
    /// clarabel's interior-point method (the reference; milliseconds per solve).
    Clarabel,
}

/// `[solver]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SolverSettings {
    /// Backend. Default `"active-set"`.
    pub backend: SolverBackend,
    /// Retry with clarabel when the active-set solver fails. Default true.
    pub clarabel_fallback: bool,
    /// `[solver.active_set]`: the active-set solver's settings. Defaults as in
    /// its docs except `max_iterations = 5000`: a cold solve from a strongly
    /// disturbed state can take over 1000 iterations (docs/solver.md), and the
    /// clarabel fallback costs milliseconds.
    pub active_set: ActiveSetSettings,
    /// `[solver.clarabel]`: clarabel's settings (defaults in its docs).
    pub clarabel: ClarabelSettings,
}

impl Default for SolverSettings {
    fn default() -> Self {
        Self {
            backend: SolverBackend::ActiveSet,
            clarabel_fallback: true,
            active_set: ActiveSetSettings {
                max_iterations: 5000,
                ..ActiveSetSettings::default()
            },
            clarabel: ClarabelSettings::default(),
        }
    }
}

/// The whole configuration.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Config {
    /// `[robot]`: URDF and its reduction.
    pub robot: RobotSettings,
    /// `[horizon]`: MPC time grid.
    pub horizon: HorizonSettings,
    /// `[limits]`: motion limits.
    pub limits: LimitSettings,
    /// `[weights]`: objective weights.
    pub weights: WeightSettings,
    /// `[support]`: support polygon margins.
    pub support: SupportSettings,
    /// `[observer]`: state estimation.
    pub observer: ObserverSettings,
    /// `[solver]`: QP backend.
    pub solver: SolverSettings,
    /// `[safety]`: behaviour without a fresh plan.
    pub safety: SafetySettings,
    /// `[supervisor]`: modes, tilt detection and the recovery strategy.
    pub supervisor: SupervisorSettings,
}

impl Config {
    /// The model's part of the configuration.
    pub fn model_config(&self) -> ControllerConfig {
        ControllerConfig {
            robot: self.robot.clone(),
            horizon: self.horizon.clone(),
            limits: self.limits.clone(),
            weights: self.weights.clone(),
            support: self.support.clone(),
        }
    }

    /// Check every section.
    pub fn validate(&self) -> Result<(), ControllerError> {
        self.model_config().validate()?;
        self.observer
            .validate()
            .map_err(|e| ControllerError::Config {
                key: "observer".into(),
                problem: e.to_string(),
            })?;
        self.solver
            .active_set
            .validate()
            .map_err(|e| ControllerError::Config {
                key: "solver.active_set".into(),
                problem: e.to_string(),
            })?;
        self.solver
            .clarabel
            .validate()
            .map_err(|e| ControllerError::Config {
                key: "solver.clarabel".into(),
                problem: e.to_string(),
            })?;
        self.supervisor
            .validate()
            .map_err(|e| ControllerError::Config {
                key: "supervisor".into(),
                problem: e.to_string(),
            })?;
        self.safety.validate()
    }

    /// Parse TOML text (`source_name` names it in errors) and validate it.
    pub fn from_toml_str(text: &str, source_name: &str) -> Result<Self, ControllerError> {
        let config: Self = toml::from_str(text).map_err(|e| ControllerError::ConfigParse {
            source_name: source_name.to_string(),
            reason: e.to_string().trim_end().to_string(),
        })?;
        config.validate()?;
        Ok(config)
    }

    /// Read, parse and validate a TOML file.
    pub fn from_toml_file(path: impl AsRef<std::path::Path>) -> Result<Self, ControllerError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|e| ControllerError::ConfigParse {
            source_name: path.display().to_string(),
            reason: e.to_string(),
        })?;
        Self::from_toml_str(&text, &path.display().to_string())
    }
}
