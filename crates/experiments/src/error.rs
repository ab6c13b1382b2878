//! Typed errors of the experiments crate: its own (config files, presets, run folders, suites)
//! and those of the libraries it drives, passed through unchanged.

/// Everything that can go wrong in a run file, a preset, a run folder or a suite.
#[derive(Debug, thiserror::Error)]
pub enum ExpError {
    /// A config field is out of its valid range.
    #[error("invalid config: {field} = {value}: {why}")]
    InvalidConfig {
        /// Dotted field name, e.g. `seeds`.
        field: String,
        /// The offending value, as text.
        value: String,
        /// What the valid range is.
        why: String,
    },
    /// A TOML config could not be parsed (unknown keys land here, with the key named by `toml`).
    #[error("config parse error: {0}")]
    ConfigParse(String),
    /// Unknown preset name.
    #[error("unknown preset '{name}' (known: {known})")]
    UnknownPreset {
        /// What was asked for.
        name: String,
        /// Comma-separated list of presets.
        known: String,
    },
    /// A results directory is not usable (exists and is not empty, is not a run, ...).
    #[error("run directory {path}: {why}")]
    RunDir {
        /// The path.
        path: String,
        /// What is wrong.
        why: String,
    },
    /// A run's `checkpoint.json` cannot be loaded (truncated, of another agent kind, invalid
    /// normalisation statistics, not matching the config).
    #[error("checkpoint {path}: {why}")]
    Checkpoint {
        /// The checkpoint file.
        path: String,
        /// What is wrong (the field, where one is at fault).
        why: String,
    },
    /// File system error.
    #[error("i/o error at {path}: {source}")]
    Io {
        /// The path involved.
        path: String,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// A sweep file (`configs/sweeps/*.toml`) cannot be parsed or is inconsistent (a key it does
    /// not know, a preset table of a preset it does not list, a path set twice).
    #[error("sweep file: {0}")]
    SweepParse(String),
    /// A sweep sets a config field that the preset's config does not have (or does not keep).
    #[error("sweep: unknown config path `{path}` for preset {preset}: {why}")]
    UnknownConfigPath {
        /// The preset.
        preset: String,
        /// The dotted path, e.g. `agent.learnin_rate`.
        path: String,
        /// What is wrong.
        why: String,
    },
    /// A sweep that plans no run (no presets, no seeds, a grid axis without values).
    #[error("sweep plans no run: {0}")]
    EmptySweep(String),
    /// A sweep's output folder cannot be used for this sweep (another sweep's, a changed sweep
    /// file, not a sweep folder).
    #[error("sweep folder {path}: {why}")]
    SweepDir {
        /// The folder.
        path: String,
        /// What is wrong.
        why: String,
    },
    /// JSON (de)serialisation.
    #[error("json: {0}")]
    Json(#[from] serde_json::Error),
    /// From the RL crate (agents, the training loop).
    #[error(transparent)]
    Rl(#[from] gprl_rl::RlError),
    /// From the imitation crate (demonstrations, the imitation agents).
    #[error(transparent)]
    Imitation(#[from] gprl_imitation::ImitationError),
    /// From the control crate (planners, MPC, black-box optimisation).
    #[error(transparent)]
    Control(#[from] gprl_control::ControlError),
    /// From the Gaussian-process crate.
    #[error(transparent)]
    Gp(#[from] gprl_gp::GpError),
    /// From the environments crate.
    #[error(transparent)]
    Env(#[from] gprl_envs::EnvError),
    /// From the dynamics-model crate.
    #[error(transparent)]
    Model(#[from] gprl_models::ModelError),
    /// From the model-based RL crate.
    #[error(transparent)]
    Mbrl(#[from] gprl_mbrl::MbrlError),
}

/// Result alias.
pub type Result<T> = std::result::Result<T, ExpError>;

impl ExpError {
    /// Shorthand for [`ExpError::InvalidConfig`].
    pub fn invalid(
        field: impl Into<String>,
        value: impl std::fmt::Display,
        why: impl Into<String>,
    ) -> Self {
        ExpError::InvalidConfig {
            field: field.into(),
            value: value.to_string(),
            why: why.into(),
        }
    }

    /// Shorthand for [`ExpError::Io`].
    pub fn io(path: &std::path::Path, source: std::io::Error) -> Self {
        ExpError::Io {
            path: path.display().to_string(),
            source,
        }
    }

    /// The dotted field name of an invalid-config error, whichever crate raised it (run files
    /// validate here, agents' hyperparameters in `gprl-rl`, planners' in `gprl-control`).
    pub fn invalid_field(&self) -> Option<&str> {
        match self {
            ExpError::InvalidConfig { field, .. }
            | ExpError::Rl(gprl_rl::RlError::InvalidConfig { field, .. }) => Some(field),
            ExpError::Control(gprl_control::ControlError::InvalidConfig { field, .. }) => {
                Some(*field)
            }
            _ => None,
        }
    }
}
