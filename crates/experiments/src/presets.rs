//! Presets: the TOML files of `configs/`, embedded in the binary.

use crate::config::RunConfig;
use crate::error::{ExpError, Result};

macro_rules! presets {
    ($($name:literal),* $(,)?) => {
        /// (name, TOML text) of every preset.
        pub const PRESETS: &[(&str, &str)] = &[
            $(($name, include_str!(concat!("../configs/", $name, ".toml")))),*
        ];
    };
}

macro_rules! mbrl_preset {
    ($name:literal) => {
        (
            $name,
            include_str!(concat!("../configs/mbrl/", $name, ".toml")),
        )
    };
}

presets!(
    "cartpole-gpq-svgp",
    "cartpole-gpq-svgp-refit",
    "cartpole-gpq-dgp",
    "cartpole-gpq-dgp-refit",
    "cartpole-dqn-mlp",
    "cartpole-dqn-linear",
    "cartpole-random",
    "lunarlander-gpq-svgp",
    "lunarlander-gpq-svgp-refit",
    "lunarlander-gpq-dgp",
    "lunarlander-gpq-dgp-refit",
    "lunarlander-gpsarsa-dgp",
    "lunarlander-gpsarsa-dgp-refit",
    "lunarlander-dqn-mlp",
    "lunarlander-dqn-tuned",
    "lunarlander-dqn-linear",
    "lunarlander-random",
    "chain-gpq-exact",
    "pendulum-sac",
    "pendulum-random",
    "mountaincarcontinuous-sac",
    "mountaincarcontinuous-random",
    "lunarlandercontinuous-sac",
    "lunarlandercontinuous-random",
);

/// (name, TOML text) of every model-based preset (`configs/mbrl/`, `gprl mbrl --preset`).
pub const MBRL_PRESETS: &[(&str, &str)] = &[
    mbrl_preset!("cartpole-swingup-sim2gp"),
    mbrl_preset!("cartpole-swingup-sim2gp-nlm"),
    mbrl_preset!("cartpole-swingup-sim2gp-fsvi"),
    mbrl_preset!("cartpole-swingup-nlm"),
    mbrl_preset!("cartpole-swingup-nlm-fsvi"),
    mbrl_preset!("cartpole-swingup-gp"),
    mbrl_preset!("cartpole-swingup-ensemble"),
    mbrl_preset!("cartpole-swingup-nominal"),
    mbrl_preset!("pendulum-swingup-sim2gp"),
    mbrl_preset!("pendulum-swingup-sim2gp-nlm"),
    mbrl_preset!("pendulum-swingup-nlm"),
    mbrl_preset!("pendulum-swingup-gp"),
    mbrl_preset!("pendulum-swingup-ensemble"),
    mbrl_preset!("pendulum-swingup-nominal"),
    mbrl_preset!("qube-swingup-sim2gp"),
    mbrl_preset!("qube-swingup-sim2gp-nlm"),
    mbrl_preset!("qube-swingup-nlm"),
    mbrl_preset!("qube-swingup-gp"),
    mbrl_preset!("qube-swingup-ensemble"),
    mbrl_preset!("qube-swingup-nominal"),
];

/// The TOML text of preset `name`; [`ExpError::UnknownPreset`] lists the known ones.
pub fn preset(name: &str) -> Result<&'static str> {
    PRESETS
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, t)| *t)
        .ok_or_else(|| ExpError::UnknownPreset {
            name: name.to_string(),
            known: list_presets().join(", "),
        })
}

/// Names of all presets.
pub fn list_presets() -> Vec<&'static str> {
    PRESETS.iter().map(|(n, _)| *n).collect()
}

/// Parse and validate preset `name`; a name ending in `.toml` is read as a config file instead
/// (so experiments can be compared before they become presets).
pub fn preset_config(name: &str) -> Result<RunConfig> {
    if name.ends_with(".toml") {
        let text = std::fs::read_to_string(name)
            .map_err(|e| ExpError::io(std::path::Path::new(name), e))?;
        return RunConfig::from_toml(&text);
    }
    RunConfig::from_toml(preset(name)?)
}

/// Names of the model-based presets.
pub fn list_mbrl_presets() -> Vec<&'static str> {
    MBRL_PRESETS.iter().map(|(n, _)| *n).collect()
}

/// The TOML text of model-based preset `name` ([`crate::mbrl::MbrlRunConfig::from_preset`]
/// parses it); [`ExpError::UnknownPreset`] lists the known ones.
pub fn mbrl_preset(name: &str) -> Result<&'static str> {
    MBRL_PRESETS
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, t)| *t)
        .ok_or_else(|| ExpError::UnknownPreset {
            name: name.to_string(),
            known: list_mbrl_presets().join(", "),
        })
}

/// The first comment line of a preset (its one-line description, for `gprl presets`).
pub fn describe(name: &str) -> Result<&'static str> {
    let t = match MBRL_PRESETS.iter().find(|(n, _)| *n == name) {
        Some((_, t)) => *t,
        None => preset(name)?,
    };
    Ok(t.lines()
        .next()
        .and_then(|l| l.strip_prefix("# "))
        .unwrap_or(""))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_preset_parses_validates_and_is_named_after_its_file() {
        for name in list_presets() {
            let c = preset_config(name).unwrap_or_else(|e| panic!("{name}: {e}"));
            assert_eq!(c.name, name);
            assert!(!describe(name).unwrap().is_empty());
        }
        assert!(matches!(
            preset("nope"),
            Err(ExpError::UnknownPreset { .. })
        ));
    }

    #[test]
    fn a_toml_path_is_read_as_a_config_file() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/configs/cartpole-random.toml");
        assert_eq!(preset_config(path).unwrap().name, "cartpole-random");
        assert!(matches!(
            preset_config("/no/such/dir/x.toml"),
            Err(ExpError::Io { .. })
        ));
    }

    /// Every TOML file under `dir`, recursively.
    fn toml_files(dir: &std::path::Path, out: &mut Vec<std::path::PathBuf>) {
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            if p.ends_with("sweeps") || p.ends_with("mbrl") {
                continue; // sweep files and model-based run files (their own tests)
            }
            if p.is_dir() {
                toml_files(&p, out);
            } else if p.extension().is_some_and(|x| x == "toml") {
                out.push(p);
            }
        }
    }

    #[test]
    fn every_config_file_round_trips_through_toml() {
        // presets, experiments and probes: parse, validate, re-serialise, re-parse to the same
        let mut files = Vec::new();
        toml_files(
            &std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("configs"),
            &mut files,
        );
        assert!(files.len() >= list_presets().len(), "{files:?}");
        for f in &files {
            let text = std::fs::read_to_string(f).unwrap();
            let c = RunConfig::from_toml(&text).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
            let again = c.to_toml().unwrap();
            let c2 = RunConfig::from_toml(&again)
                .unwrap_or_else(|e| panic!("{}: re-parse: {e}\n{again}", f.display()));
            assert_eq!(c, c2, "{}", f.display());
        }
    }
}
