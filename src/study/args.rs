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
    /// The scene's TOML text itself, in place of a file (the Python package's dict); not a
    /// command-line argument.
    #[arg(skip)]
    pub text: Option<String>,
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
    /// Seed of the initial state (0 to 2⁶³ − 1: a scene file's integer).
    #[arg(long, value_parser = clap::value_parser!(u64).range(..=i64::MAX as u64))]
    pub seed: Option<u64>,
}

impl RunInput {
    /// These arguments as scene overrides (`key=value`).
    pub fn sets(&self) -> Vec<String> {
        let mut v = Vec::new();
        if let Some(c) = self.cycles {
            v.push(format!("run.cycles={}", toml_float(c)));
        }
        if let Some(t) = self.time {
            v.push(format!("run.time={}", toml_float(t)));
        }
        if let Some(k) = self.skip_cycles {
            v.push(format!("run.skip_cycles={}", toml_float(k)));
        }
        if let Some(s) = self.seed {
            v.push(format!("seed={s}"));
        }
        v
    }
}

/// A number as a TOML float, whatever its size: `1e19` (Display's twenty digits would read
/// as an integer too large for TOML, then as a string), `nan`, `inf`; so the scene's own
/// range check names the key and its range.
fn toml_float(x: f64) -> String {
    if x.is_nan() {
        "nan".into()
    } else if x.is_infinite() {
        if x > 0.0 { "inf" } else { "-inf" }.into()
    } else {
        format!("{x:?}")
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
        if let Some(t) = &self.text {
            return Ok(t.clone());
        }
        match &self.scene {
            Some(p) => crate::model::scene::read_input(p).map_err(|source| LoadError::Read {
                path: p.clone(),
                source,
            }),
            None => Ok(DEFAULT_SCENE_TOML.to_string()),
        }
    }

    /// The scene with the `--set`s and then the run's arguments applied, validated, and a note
    /// for the user when the transient was shortened.
    ///
    /// A `--cycles` or `--time` shorter than the scene's transient (the built-in scene skips 10
    /// cycles) would leave nothing to average. Unless `--skip-cycles` is also given, the
    /// transient then becomes half the run, and the note says so: `simulate --cycles 10` runs
    /// 10 cycles and averages the last 5. A scene file whose own run is shorter than its own
    /// transient is still an error: it was written so.
    pub fn load_run(&self, run: &RunInput) -> Result<(Scene, Option<String>), LoadError> {
        let sets = run.sets();
        // The override that halves the transient, and what the note says of it.
        let halved = match (run.cycles, run.time) {
            (Some(c), _) => Some((
                format!("run.skip_cycles={}", toml_float(c / 2.0)),
                format!("--cycles {c}: skipping {} cycles", c / 2.0),
            )),
            (None, Some(t)) => Some((
                format!("run.skip_time={}", toml_float(t / 2.0)),
                format!("--time {t}: skipping {} s", t / 2.0),
            )),
            (None, None) => None,
        };
        match (self.load(&sets), halved) {
            (
                Err(LoadError::Scene {
                    source: SceneError::SkipTooLong { skip, .. },
                    ..
                }),
                Some((set, what)),
            ) if run.skip_cycles.is_none() => {
                let mut sets = sets;
                sets.push(set);
                let scene = self.load(&sets)?;
                let note = format!(
                    "note: the scene's transient ({skip}) is not shorter than {what}, half the run (give --skip-cycles to choose)"
                );
                Ok((scene, Some(note)))
            }
            (r, _) => r.map(|s| (s, None)),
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
