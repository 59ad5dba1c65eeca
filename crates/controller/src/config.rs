//! The whole configuration of the closed loop, read from one TOML file.
//!
//! Each crate owns the settings it uses: the model's `[robot]` and
//! `[support]`, the MPC's `[horizon]`, `[limits]` and `[weights]`
//! (`omnimpc_qp_formulation::MpcSettings`), the observer's, the supervisor's,
//! and this crate's `[solver]` and `[safety]`. [`Config`] composes them; the
//! file keeps one table per section, in the order of `data/pepper.toml`, which
//! writes every default out. Unknown keys are errors.

use omnimpc_model::{RobotSettings, SupportSettings};
use omnimpc_observer::ObserverSettings;
use omnimpc_qp_formulation::{
    ActiveSetSettings, ClarabelSettings, HorizonSettings, LimitSettings, MpcSettings,
    WeightSettings,
};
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

impl SolverBackend {
    /// Short name (`"active-set"`, `"clarabel"`): the TOML value, and the
    /// solver's `QpSolver::name`.
    pub fn name(&self) -> &'static str {
        match self {
            Self::ActiveSet => "active-set",
            Self::Clarabel => "clarabel",
        }
    }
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
    /// clarabel fallback costs milliseconds. A key left out of the table
    /// takes this default too (`active_set_over_defaults`).
    #[serde(deserialize_with = "active_set_over_defaults")]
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

/// `[solver.active_set]` read over the controller's defaults: without this
/// a table holding some keys would give the others `ActiveSetSettings`'s
/// own defaults (its `max_iterations = 1000`, not the controller's 5000).
fn active_set_over_defaults<'de, D: serde::Deserializer<'de>>(
    deserializer: D,
) -> Result<ActiveSetSettings, D::Error> {
    use serde::de::Error;
    let given = toml::Table::deserialize(deserializer)?;
    let mut merged = toml::Table::try_from(SolverSettings::default().active_set)
        .map_err(|e| D::Error::custom(format!("the active-set defaults as TOML: {e}")))?;
    merged.extend(given);
    toml::Value::Table(merged)
        .try_into()
        .map_err(|e: toml::de::Error| D::Error::custom(e.message()))
}

/// The whole configuration.
///
/// In TOML the MPC's settings are the three top-level tables `[horizon]`,
/// `[limits]` and `[weights]` (not a `[mpc]` table), so that every existing
/// file parses unchanged; unknown keys and tables are rejected.
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(from = "ConfigFile")]
pub struct Config {
    /// `[robot]`: URDF and its reduction.
    pub robot: RobotSettings,
    /// `[support]`: support polygon margins.
    pub support: SupportSettings,
    /// `[horizon]`, `[limits]`, `[weights]`: the MPC problems' settings.
    pub mpc: MpcSettings,
    /// `[observer]`: state estimation.
    pub observer: ObserverSettings,
    /// `[solver]`: QP backend.
    pub solver: SolverSettings,
    /// `[safety]`: behaviour without a fresh plan.
    pub safety: SafetySettings,
    /// `[supervisor]`: modes, tilt detection and the recovery strategy.
    pub supervisor: SupervisorSettings,
}

/// The file's layout: one table per section (`serde`'s `flatten` does not
/// combine with `deny_unknown_fields`, so the MPC's three tables are spelled
/// out here and gathered into [`MpcSettings`]).
#[derive(Default, Deserialize)]
#[serde(default, deny_unknown_fields)]
struct ConfigFile {
    robot: RobotSettings,
    horizon: HorizonSettings,
    limits: LimitSettings,
    weights: WeightSettings,
    support: SupportSettings,
    observer: ObserverSettings,
    solver: SolverSettings,
    safety: SafetySettings,
    supervisor: SupervisorSettings,
}

/// [`ConfigFile`] borrowed from a [`Config`], for writing it out.
#[derive(Serialize)]
struct ConfigFileRef<'a> {
    robot: &'a RobotSettings,
    horizon: &'a HorizonSettings,
    limits: &'a LimitSettings,
    weights: &'a WeightSettings,
    support: &'a SupportSettings,
    observer: &'a ObserverSettings,
    solver: &'a SolverSettings,
    safety: &'a SafetySettings,
    supervisor: &'a SupervisorSettings,
}

impl From<ConfigFile> for Config {
    fn from(file: ConfigFile) -> Self {
        Self {
            robot: file.robot,
            support: file.support,
            mpc: MpcSettings {
                horizon: file.horizon,
                limits: file.limits,
                weights: file.weights,
            },
            observer: file.observer,
            solver: file.solver,
            safety: file.safety,
            supervisor: file.supervisor,
        }
    }
}

impl Serialize for Config {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        ConfigFileRef {
            robot: &self.robot,
            horizon: &self.mpc.horizon,
            limits: &self.mpc.limits,
            weights: &self.mpc.weights,
            support: &self.support,
            observer: &self.observer,
            solver: &self.solver,
            safety: &self.safety,
            supervisor: &self.supervisor,
        }
        .serialize(serializer)
    }
}

impl Config {
    /// Check every section.
    pub fn validate(&self) -> Result<(), ControllerError> {
        self.robot.validate()?;
        self.mpc
            .validate()
            .map_err(ControllerError::InvalidSettings)?;
        self.support.validate()?;
        self.observer.validate()?;
        self.solver
            .active_set
            .validate()
            .map_err(|source| ControllerError::Solver {
                key: "solver.active_set",
                source,
            })?;
        self.solver
            .clarabel
            .validate()
            .map_err(|source| ControllerError::Solver {
                key: "solver.clarabel",
                source,
            })?;
        self.supervisor.validate()?;
        self.safety.validate()
    }

    /// Parse TOML text (`source_name` names it in errors, validation errors
    /// included: [`ControllerError::InFile`]) and validate it.
    pub fn from_toml_str(text: &str, source_name: &str) -> Result<Self, ControllerError> {
        let config: Self = toml::from_str(text).map_err(|e| ControllerError::ConfigParse {
            source_name: source_name.to_string(),
            reason: printable(e.to_string().trim_end()),
        })?;
        config
            .validate()
            .map_err(|source| ControllerError::InFile {
                source_name: source_name.to_string(),
                source: Box::new(source),
            })?;
        Ok(config)
    }

    /// Read, parse and validate a TOML file.
    pub fn from_toml_file(path: impl AsRef<std::path::Path>) -> Result<Self, ControllerError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| ControllerError::Io {
            path: path.display().to_string(),
            source,
        })?;
        Self::from_toml_str(&text, &path.display().to_string())
    }
}

/// `text` with every control character other than a line break written as
/// its escape (`\u{1b}`): the parser quotes the offending line, and raw
/// control bytes from the input must not reach a terminal.
fn printable(text: &str) -> String {
    text.chars()
        .map(|c| {
            if c.is_control() && c != '\n' {
                c.escape_unicode().to_string()
            } else {
                c.to_string()
            }
        })
        .collect()
}
