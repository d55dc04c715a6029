//! What the two command lines, `vibrobox` and `vibrobox-view` (`tools/view`), share: the
//! arguments that name a scene and a run, so that both read a scene the same way and say the
//! same thing about it in `--help`,.
//!
//! [`SceneInput`] is a scene file (or the built-in paper scene) with `--set` overrides;
//! [`RunInput`] the run's length, transient and seed, which are scene keys too
//! (`run.cycles`, `run.time`, `run.skip_cycles`, `seed`) and are applied as overrides after
//! the `--set`s.

use crate::model::scene::{Scene, SceneError, DEFAULT_SCENE_TOML};
use std::path::PathBuf;

/// A scene file and its overrides.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct SceneInput {
    /// Scene file (TOML). Without it, the built-in paper scene.
    pub scene: Option<PathBuf>,
    /// Override a scene key, e.g. --set drive.velocity=2.5 (repeatable; `key=` removes a key).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
}

/// The run's length, transient and seed.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct RunInput {
    /// Drive cycles to run (vibrated boxes).
    #[arg(long, conflicts_with = "time")]
    pub cycles: Option<f64>,
    /// Simulated time to run (s).
    #[arg(long)]
    pub time: Option<f64>,
    /// Transient cycles left out of the averages.
    #[arg(long)]
    pub skip_cycles: Option<f64>,
    /// Seed of the initial state.
    #[arg(long)]
    pub seed: Option<u64>,
}

impl RunInput {
    /// These arguments as scene overrides (`key=value`).
    pub fn sets(&self) -> Vec<String> {
        let mut v = Vec::new();
        if let Some(c) = self.cycles {
            v.push(format!("run.cycles={c}"));
        }
        if let Some(t) = self.time {
            v.push(format!("run.time={t}"));
        }
        if let Some(k) = self.skip_cycles {
            v.push(format!("run.skip_cycles={k}"));
        }
        if let Some(s) = self.seed {
            v.push(format!("seed={s}"));
        }
        v
    }
}

/// Why a scene named on the command line could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum LoadError {
    /// The scene file could not be read.
    #[error("cannot read scene file {}", path.display())]
    Read {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// The scene is invalid (in the file named, or in the built-in scene with the overrides).
    #[error("{}{source}", path.as_ref().map(|p| format!("{}: ", p.display())).unwrap_or_default())]
    Scene {
        path: Option<PathBuf>,
        #[source]
        source: SceneError,
    },
}

impl LoadError {
    /// The scene error, if the scene (not the file) was at fault.
    pub fn scene_error(&self) -> Option<&SceneError> {
        match self {
            LoadError::Scene { source, .. } => Some(source),
            LoadError::Read { .. } => None,
        }
    }
}

impl SceneInput {
    /// The scene's TOML text: the file's, or the built-in paper scene.
    pub fn text(&self) -> Result<String, LoadError> {
        match &self.scene {
            Some(p) => std::fs::read_to_string(p).map_err(|source| LoadError::Read {
                path: p.clone(),
                source,
            }),
            None => Ok(DEFAULT_SCENE_TOML.to_string()),
        }
    }

    /// The scene, with the `--set`s and then `extra` applied, validated.
    pub fn load(&self, extra: &[String]) -> Result<Scene, LoadError> {
        let text = self.text()?;
        let mut sets = self.sets.clone();
        sets.extend_from_slice(extra);
        Scene::from_toml_with(&text, &sets).map_err(|source| LoadError::Scene {
            path: self.scene.clone(),
            source,
        })
    }
}
