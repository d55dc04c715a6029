//! Sweeps: a grid of runs over scene keys, each an independent recording with its own result
//! record; run in parallel, resumable, splittable into shards, gathered into one table.
//!
//! A sweep file (TOML, unknown keys refused):
//!
//! ```toml
//! scene = "base.toml"          # optional; relative to the sweep file; default: the paper's scene
//! set = ["restitution.law=constant", "restitution.r=0.95"]   # fixed overrides, as --set
//! cycles = 400                 # drive cycles per point (default: the scene's)
//! skip_cycles = 40             # transient cycles (default: the scene's)
//! out = "runs/v-n"             # output folder, relative to the sweep file (default: its stem)
//! record = "all"               # "all" (every collision) or "snapshots" (snapshots and /stats)
//! snapshot_every = 20          # also store every K-th sample as a snapshot (default: 0, keyframes
//!                               # only, with record = "all"; 20 with record = "snapshots")
//! profile_phases = [0, 0.3]    # record = "all": the phases of the height profiles (default:
//!                               # 0, 0.3 and 2/3, as `analyze`)
//!
//! [[grid]]                     # axes of a Cartesian product, first axis slowest
//! key = "particles.layers"
//! values = [1, 3, 5, 10]
//! [[grid]]
//! key = "drive.velocity"
//! values = [1.0, 2.0, 3.0]
//! ```
//!
//! Layout of the output folder: `points/<name>/{scene.toml, recording.mcap, result.json}` and
//! the table `results.csv` / `results.json`. A point is *complete* when its `result.json` names
//! the same resolved scene and its recording has the size and checksum the result records; a
//! rerun skips complete points and redoes the others. Files are written under a `.part` name
//! and renamed when whole, so an interruption loses only the points in flight.
//!
//! Why results come from the recording rather than the live run: the table is then a pure
//! function of the recordings (a user can delete `result.json` files and get them back
//! bit-identical, on any machine), and every point's recording is verified (each snapshot
//! rebuilt bit for bit) before its result is accepted. Replays are about ten times faster
//! than the simulation, so this costs ~10%. One exception: a snapshots-only recording's
//! `/stats` records have no guard column, so its points take the count of guard-altered
//! impacts from the run itself (points written before that count was kept say 0).

use super::par;
use crate::engine::{Engine, RunEnd};
use crate::model::scene::{Scene, Walls, DEFAULT_SCENE_TOML};
use crate::observe::impacts::ImpactSpeeds;
use crate::observe::profiles::{analyze, AnalyzeOptions, Profile};
use crate::observe::Measurements;
use crate::record::{RecordMode, Recorder};
use crate::sink::{Flow, Sink};
use crate::{Collision, Sample};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

/// Version of `result.json`; a different version is not reused (3: the impact-speed
/// histograms, 2026-12-24).
pub const RESULT_FORMAT: u32 = 3;

/// How a `result.json` names its own checksum (format 2): the FNV-1a 64 of the file's text
/// with this value empty, as `fnv1a64:` and 16 hex digits. A result whose text was changed
/// (one digit of one number) no longer matches, and is run again on resume and refused by
/// `--collect`.
const SEAL_KEY: &str = "\"content_checksum\": \"";

/// A result's text with its checksum's value emptied, and that value; `None` without one.
fn unsealed(text: &str) -> Option<(String, &str)> {
    let start = text.find(SEAL_KEY)? + SEAL_KEY.len();
    let len = text[start..].find('"')?;
    let blank = format!("{}{}", &text[..start], &text[start + len..]);
    Some((blank, &text[start..start + len]))
}

fn checksum_of(blank: &str) -> String {
    format!("fnv1a64:{:016x}", crate::hash::fnv1a(blank.as_bytes()))
}

/// A result's JSON text with its `content_checksum` filled in (whatever it held before).
pub fn seal(text: &str) -> String {
    match unsealed(text) {
        Some((blank, _)) => {
            let empty = format!("{SEAL_KEY}\"");
            blank.replacen(&empty, &format!("{SEAL_KEY}{}\"", checksum_of(&blank)), 1)
        }
        None => text.to_string(),
    }
}

/// True when a result's text matches the checksum it carries.
pub fn sealed(text: &str) -> bool {
    unsealed(text).is_some_and(|(blank, value)| value == checksum_of(&blank))
}

/// Errors of a sweep, each naming what is wrong.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    #[error("{path}: cannot read the sweep file: {source}")]
    Read {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error(transparent)]
    Write(#[from] FileError),
    #[error("{path}: {source}")]
    Json {
        path: PathBuf,
        #[source]
        source: serde_json::Error,
    },
    #[error("sweep file {path}: {why}")]
    Invalid { path: PathBuf, why: String },
    #[error("sweep file {path}: point {index} ({params}): {why}")]
    Point {
        path: PathBuf,
        index: usize,
        params: String,
        why: String,
    },
    #[error("`--shard {0}`: expected K/M with 1 ≤ K ≤ M, e.g. --shard 1/4")]
    Shard(String),
    #[error("{missing} of {total} points have no result yet (first: {first}); run the sweep to finish them (every shard, if it is split), then --collect")]
    Incomplete {
        missing: usize,
        total: usize,
        first: String,
    },
    #[error("point {name}: {why}")]
    Run { name: String, why: String },
}

/// The sweep file as serde reads it.
#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SweepFile {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub scene: Option<PathBuf>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub set: Vec<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cycles: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub skip_cycles: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub out: Option<PathBuf>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub record: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub snapshot_every: Option<u64>,
    /// Phases of the height profiles of a point recorded with every collision.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub profile_phases: Option<Vec<f64>>,
    #[serde(default)]
    pub grid: Vec<Axis>,
}

/// One axis of the grid.
#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Axis {
    pub key: String,
    pub values: Vec<toml::Value>,
}

/// One grid point, resolved and validated.
#[derive(Debug, Clone)]
pub struct Point {
    pub index: usize,
    /// Folder name under `points/`.
    pub name: String,
    /// The grid values of this point, as `key=value` overrides (in axis order).
    pub params: Vec<(String, toml::Value)>,
    pub scene: Scene,
    /// FNV-1a of the resolved scene's TOML.
    pub scene_hash: String,
}

/// A validated sweep.
#[derive(Debug, Clone)]
pub struct Sweep {
    pub file: PathBuf,
    pub out: PathBuf,
    pub record: RecordMode,
    pub snapshot_every: u64,
    /// Phases of the height profiles (points recorded with every collision).
    pub profile_phases: Vec<f64>,
    pub keys: Vec<String>,
    pub points: Vec<Point>,
    /// Indices of the points whose recordings a consumer reads (Fig. 4 of `reproduce` reads
    /// its snapshots): these count as complete only with their recording. Every other point's
    /// sealed result stands without it, so a folder's recordings can be deleted, or never
    /// copied, once the results are made (empty for a sweep read from its file).
    pub recordings_needed: Vec<usize>,
}

/// FNV-1a (64-bit) of a file's bytes, as 16 hex digits.
pub fn file_checksum(path: &Path) -> std::io::Result<String> {
    use std::io::Read;
    let mut f = std::io::BufReader::with_capacity(1 << 20, std::fs::File::open(path)?);
    let mut h = crate::hash::Fnv1a::new();
    let mut buf = vec![0u8; 1 << 20];
    loop {
        let n = f.read(&mut buf)?;
        if n == 0 {
            break;
        }
        h.write(&buf[..n]);
    }
    let h = h.finish();
    Ok(format!("{h:016x}"))
}

fn value_text(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

/// A folder-name-safe label for one grid value: `layers5`, `velocity2.2`, `lawconstant`.
fn label(key: &str, v: &toml::Value) -> String {
    let last = key.rsplit('.').next().unwrap_or(key);
    let s: String = format!("{last}{}", value_text(v))
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '.' || c == '-' {
                c
            } else {
                '_'
            }
        })
        .collect();
    s
}

/// Most points a sweep may have. Every point's scene is resolved and validated before
/// anything runs (about 60 µs a point on the 2-core EPYC), so this bounds `--dry-run` to about
/// a second (issue 32, row 10: 10⁶ points took 60 s and 0.5 GB); the paper's full protocol
/// is 370 points.
pub const MAX_POINTS: usize = 20_000;
/// Height profiles a point may ask for (`profile_phases`).
pub const MAX_PROFILE_PHASES: usize = 200;

impl Sweep {
    /// Read and validate a sweep file: every point's scene is resolved and checked before
    /// anything runs.
    pub fn load(path: &Path) -> Result<Sweep, SweepError> {
        let text = crate::model::scene::read_input(path).map_err(|source| SweepError::Read {
            path: path.into(),
            source,
        })?;
        let file: SweepFile = toml::from_str(&text).map_err(|e| SweepError::Invalid {
            path: path.into(),
            why: match e.span() {
                Some(sp) => format!(
                    "line {}: {}",
                    text[..sp.start.min(text.len())].lines().count().max(1),
                    e.message()
                ),
                None => e.message().to_string(),
            },
        })?;
        Self::from_file(path, &file)
    }

    /// Validate a parsed sweep file (`path` locates relative paths).
    pub fn from_file(path: &Path, file: &SweepFile) -> Result<Sweep, SweepError> {
        let bad = |why: String| SweepError::Invalid {
            path: path.into(),
            why,
        };
        let dir = path.parent().unwrap_or(Path::new("."));
        let base = match &file.scene {
            Some(p) => {
                let p = dir.join(p);
                crate::model::scene::read_input(&p)
                    .map_err(|e| bad(format!("`scene`: cannot read {}: {e}", p.display())))?
            }
            None => DEFAULT_SCENE_TOML.to_string(),
        };
        if file.grid.is_empty() {
            return Err(bad(
                "`grid`: expected at least one axis ([[grid]] with `key` and `values`), found none"
                    .into(),
            ));
        }
        let mut keys: Vec<String> = Vec::new();
        for (k, a) in file.grid.iter().enumerate() {
            if a.key.trim().is_empty() {
                return Err(bad(format!("`grid[{k}].key`: expected a scene key such as \"drive.velocity\", found an empty string")));
            }
            if a.values.is_empty() {
                return Err(bad(format!(
                    "`grid[{k}].values` (key `{}`): expected at least one value, found an empty list",
                    a.key
                )));
            }
            if keys.contains(&a.key) {
                return Err(bad(format!(
                    "`grid[{k}].key`: `{}` appears twice in the grid",
                    a.key
                )));
            }
            // Setting one of a pair removes the other (`--set`'s rule), so a grid over both
            // would label points with a value that did not run.
            if let Some(other) = crate::model::scene::sets::alternative_of(a.key.trim()) {
                if let Some(j) = keys.iter().position(|x| x.trim() == other) {
                    return Err(bad(format!(
                        "`grid[{k}].key`: `{}` and `grid[{j}].key` `{other}` are two forms of one parameter (setting one replaces the other); keep one axis",
                        a.key
                    )));
                }
            }
            if a.values
                .iter()
                .any(|v| matches!(v, toml::Value::Table(_) | toml::Value::Array(_)))
            {
                return Err(bad(format!(
                    "`grid[{k}].values` (key `{}`): expected numbers, strings or booleans, found a table or an array",
                    a.key
                )));
            }
            keys.push(a.key.clone());
        }
        let record = match file.record.as_deref() {
            None | Some("all") => RecordMode::All,
            Some("snapshots") => RecordMode::Snapshots,
            Some(o) => {
                return Err(bad(format!(
                    "`record`: expected \"all\" or \"snapshots\", found \"{o}\""
                )))
            }
        };
        if let Some(c) = file.cycles {
            if !(c.is_finite() && c > 0.0) {
                return Err(bad(format!("`cycles`: expected a number > 0, found {c}")));
            }
        }
        if let Some(c) = file.skip_cycles {
            if !(c.is_finite() && c >= 0.0) {
                return Err(bad(format!(
                    "`skip_cycles`: expected a number ≥ 0, found {c}"
                )));
            }
        }
        let profile_phases = match &file.profile_phases {
            None => AnalyzeOptions::default().profile_phases,
            Some(v) => {
                if v.is_empty() || v.len() > MAX_PROFILE_PHASES {
                    return Err(bad(format!(
                        "`profile_phases`: expected 1 to {MAX_PROFILE_PHASES} phases, found {}",
                        v.len()
                    )));
                }
                if let Some(p) = v.iter().find(|p| !(0.0..1.0).contains(*p)) {
                    return Err(bad(format!(
                        "`profile_phases`: expected phases in [0, 1), found {p}"
                    )));
                }
                v.clone()
            }
        };
        // A full recording keeps its keyframes only unless told; snapshots alone, one in 20.
        let snapshot_every = file.snapshot_every.unwrap_or(match file.record.as_deref() {
            Some("snapshots") => 20,
            _ => 0,
        });
        let out = match &file.out {
            Some(o) => dir.join(o),
            None => dir.join(
                path.file_stem()
                    .map(|s| s.to_os_string())
                    .unwrap_or_else(|| "sweep".into()),
            ),
        };
        // The Cartesian product, first axis slowest.
        let total: usize = file.grid.iter().map(|a| a.values.len()).product();
        if total > MAX_POINTS {
            return Err(bad(format!(
                "`grid`: {total} points; expected at most {MAX_POINTS}"
            )));
        }
        let width = total.saturating_sub(1).to_string().len().max(3);
        let mut points = Vec::with_capacity(total);
        for index in 0..total {
            let mut rest = index;
            let mut params = vec![(String::new(), toml::Value::Boolean(false)); file.grid.len()];
            for (k, a) in file.grid.iter().enumerate().rev() {
                let n = a.values.len();
                params[k] = (a.key.clone(), a.values[rest % n].clone());
                rest /= n;
            }
            let mut sets = file.set.clone();
            if let Some(c) = file.cycles {
                sets.push(format!("run.cycles={c}"));
            }
            if let Some(c) = file.skip_cycles {
                sets.push(format!("run.skip_cycles={c}"));
            }
            for (k, v) in &params {
                sets.push(format!("{k}={v}"));
            }
            let describe = || {
                params
                    .iter()
                    .map(|(k, v)| format!("{k}={}", value_text(v)))
                    .collect::<Vec<_>>()
                    .join(", ")
            };
            let scene = Scene::from_toml_with(&base, &sets).map_err(|e| SweepError::Point {
                path: path.into(),
                index,
                params: describe(),
                why: e.to_string(),
            })?;
            if !matches!(scene.walls, Walls::Vibrated { .. }) {
                return Err(SweepError::Point {
                    path: path.into(),
                    index,
                    params: describe(),
                    why: "sweeps run vibrated boxes (box.kind = \"vibrated\"); this point is periodic".into(),
                });
            }
            // A point is its physics: the same hash however its scene was written.
            let toml = scene.canonical_toml();
            let name = std::iter::once(format!("p{index:0width$}"))
                .chain(params.iter().map(|(k, v)| label(k, v)))
                .collect::<Vec<_>>()
                .join("-");
            points.push(Point {
                index,
                name,
                params,
                scene_hash: format!("{:016x}", crate::hash::fnv1a(toml.as_bytes())),
                scene,
            });
        }
        Ok(Sweep {
            file: path.into(),
            out,
            record,
            snapshot_every,
            profile_phases,
            keys,
            points,
            recordings_needed: Vec::new(),
        })
    }

    /// The folder of one point.
    pub fn point_dir(&self, p: &Point) -> PathBuf {
        self.out.join("points").join(&p.name)
    }
}

/// `--shard K/M`: K in 1..=M.
pub fn parse_shard(s: &str) -> Result<(usize, usize), SweepError> {
    let bad = || SweepError::Shard(s.into());
    let (k, m) = s.split_once('/').ok_or_else(bad)?;
    let k: usize = k.trim().parse().map_err(|_| bad())?;
    let m: usize = m.trim().parse().map_err(|_| bad())?;
    if m == 0 || k == 0 || k > m {
        return Err(bad());
    }
    Ok((k, m))
}

/// The recording's identity, as a result records it.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct RecordingRef {
    pub file: String,
    pub bytes: u64,
    pub checksum: String,
    pub collisions: u64,
    pub snapshots: u64,
    /// Snapshots rebuilt bit for bit from their predecessor when the result was made.
    pub verified_snapshots: u64,
}

/// Kinetic energy against phase and the height profiles (record = "all" only).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PhaseData {
    #[serde(deserialize_with = "crate::observe::nan::vec")]
    pub phase: Vec<f64>,
    #[serde(deserialize_with = "crate::observe::nan::vec")]
    pub kinetic_vs_phase: Vec<f64>,
    #[serde(deserialize_with = "crate::observe::nan::vec")]
    pub kinetic_vs_phase_err: Vec<f64>,
    pub profiles: Vec<Profile>,
}

/// One point's result record (`result.json`).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PointResult {
    pub format: u32,
    /// Checksum of this file's own text (see `SEAL_KEY`); empty in memory.
    #[serde(default)]
    pub content_checksum: String,
    pub index: usize,
    pub name: String,
    /// Grid values, `[key, value]` in axis order (values as TOML text).
    pub params: Vec<(String, String)>,
    pub scene_hash: String,
    pub seed: u64,
    pub count: usize,
    pub layers: f64,
    /// Piston top speed V (m/s) and frequency f (Hz).
    pub velocity: f64,
    pub frequency: f64,
    /// h − h0 (m).
    pub gap: f64,
    /// "velocity", "constant r", or "elastic".
    pub restitution: String,
    /// The numerics of the restitution law (`/run`'s `restitution_numerics`): `portable-1`,
    /// or `platform-pow` for a point made before 2026-12-24 (which names none).
    #[serde(default = "crate::record::platform_pow")]
    pub restitution_numerics: String,
    pub measured: Measurements,
    pub phase_data: Option<PhaseData>,
    /// Histograms of the normal impact speeds on the lid, the piston and between disks after
    /// the transient, from the live run (format 3 on; `None` in older results).
    #[serde(default)]
    pub impacts: Option<ImpactSpeeds>,
    /// Wall time of the simulation and of the analysis (s).
    pub wall_seconds: f64,
    pub analysis_seconds: f64,
    pub recording: RecordingRef,
}

fn restitution_name(scene: &Scene) -> String {
    use crate::model::restitution::Restitution;
    match scene.restitution {
        Restitution::Elastic => "elastic".into(),
        Restitution::Constant(r) => format!("constant {r}"),
        Restitution::Velocity { .. } => "velocity".into(),
    }
}

/// Reads a complete point's result, or `None` when the point must be (re)run: a sealed
/// result of this format naming the same scene, and its recording unchanged or absent
/// ([`Sweep::recordings_needed`]).
pub fn completed(sweep: &Sweep, p: &Point) -> Option<PointResult> {
    let dir = sweep.point_dir(p);
    let text = std::fs::read_to_string(dir.join("result.json")).ok()?;
    if !sealed(&text) {
        return None;
    }
    let r: PointResult = serde_json::from_str(&text).ok()?;
    if r.format != RESULT_FORMAT || r.scene_hash != p.scene_hash || r.index != p.index {
        return None;
    }
    // Profiles at other phases than the sweep asks for: the point runs again.
    if let Some(pd) = &r.phase_data {
        let phases: Vec<f64> = pd.profiles.iter().map(|p| p.phase).collect();
        if sweep.record == RecordMode::All && phases != sweep.profile_phases {
            return None;
        }
    }
    // A recording that is there must be the one the result was made from (a damaged or
    // replaced one: the point runs again). One that is gone leaves the result standing (the
    // results of a long sweep are kept, the recordings need not be), unless a consumer
    // reads it.
    let rec = dir.join(&r.recording.file);
    match std::fs::metadata(&rec) {
        Ok(m) => {
            if m.len() != r.recording.bytes || file_checksum(&rec).ok()? != r.recording.checksum {
                return None;
            }
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            if sweep.recordings_needed.contains(&p.index) {
                return None;
            }
        }
        Err(_) => return None,
    }
    // The columns that are functions of the scene alone come from the scene, as the code
    // computes them now, not as an older version wrote them (`layers` was once N·d/L, which
    // printed 1.5 as 1.4999999999999998).
    let mut r = r;
    (r.layers, r.gap) = scene_columns(&p.scene);
    Some(r)
}

/// The layer count n and the gap h − h0 (m) of a point's scene, as its table shows them.
fn scene_columns(scene: &Scene) -> (f64, f64) {
    (scene.layers(), scene.gap().unwrap_or(f64::NAN))
}

/// Counts simulated time and collisions for the progress bar; stops on request.
struct Watch<'a, S> {
    inner: S,
    stop: &'a AtomicBool,
    done: &'a AtomicU64,
    collisions: &'a AtomicU64,
    pending: u64,
    /// Collisions the collapse guard made elastic after `skip` (s): the one count a
    /// snapshots-only recording does not carry (its `/stats` records have no guard column).
    guarded: u64,
    skip: f64,
    /// The impact speeds of the live run after the transient: what a snapshots-only recording
    /// cannot give back (it holds no collision).
    impacts: ImpactSpeeds,
}

impl<S: Sink> Sink for Watch<'_, S> {
    #[inline]
    fn collision(&mut self, c: &Collision) -> Flow {
        self.pending += 1;
        self.guarded += (c.guarded && c.time >= self.skip) as u64;
        self.impacts.collision(c);
        // The engine has applied the collision: every sink sees it before a stop, or the
        // recording would lack it and its final snapshot disagree with the rebuild.
        let flow = self.inner.collision(c);
        if self.pending == 4096 {
            self.collisions.fetch_add(self.pending, Ordering::Relaxed);
            self.pending = 0;
            if self.stop.load(Ordering::Relaxed) {
                return Flow::Stop;
            }
        }
        flow
    }
    fn sample(&mut self, s: &Sample) -> Flow {
        self.done.store(s.time.to_bits(), Ordering::Relaxed);
        let flow = self.inner.sample(s);
        if self.stop.load(Ordering::Relaxed) {
            return Flow::Stop;
        }
        flow
    }
    fn end(&mut self, s: &Sample) -> Result<(), crate::sink::SinkError> {
        self.collisions.fetch_add(self.pending, Ordering::Relaxed);
        self.pending = 0;
        self.inner.end(s)
    }
    fn checkpoint(
        &mut self,
        c: &crate::model::state::Checkpoint,
    ) -> Result<(), crate::sink::SinkError> {
        self.inner.checkpoint(c)
    }
}

/// A file operation that failed: what was being done, to which path, and the OS's reason.
#[derive(Debug, thiserror::Error)]
#[error("cannot {what} {}: {source}", path.display())]
pub struct FileError {
    pub what: &'static str,
    pub path: PathBuf,
    #[source]
    pub source: std::io::Error,
}

impl FileError {
    fn new<'a>(
        what: &'static str,
        path: &'a Path,
    ) -> impl FnOnce(std::io::Error) -> FileError + 'a {
        move |source| FileError {
            what,
            path: path.to_path_buf(),
            source,
        }
    }
}

/// Why one point of a sweep failed. Its message is what `sweep` prints after the point's name.
#[derive(Debug, thiserror::Error)]
pub enum PointError {
    #[error(transparent)]
    File(#[from] FileError),
    #[error("initial state: {0}")]
    Init(#[source] crate::engine::init::InitError),
    #[error("{0}")]
    Recorder(#[source] crate::record::RecordError),
    #[error("the run failed: {0}")]
    Run(#[source] crate::engine::EngineError),
    #[error("recording failed: {0}")]
    Recording(#[source] crate::record::RecordError),
    #[error("the recording did not verify: complete {complete}, damage {damage:?}, {mismatches} snapshot mismatches")]
    Unverified {
        complete: bool,
        damage: Option<String>,
        mismatches: usize,
    },
    #[error("analysis failed: {0}")]
    Analysis(#[source] crate::record::RecordError),
    /// Reading the `/stats` channel of a snapshots-only recording failed.
    #[error("{0}")]
    Stats(String),
    #[error("result: {0}")]
    Json(#[source] serde_json::Error),
}

/// Write `bytes` to `path` through a `.part` file and a rename, so that the file is either
/// whole or absent.
///
/// The `.part` name carries the file's whole name and the writing process's id
/// (`results.csv.4711.part`), so that two processes finishing at once on a shared file system
/// (the last shards of a sweep, each gathering the table) never write through the same
/// temporary file.
fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), FileError> {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let part = path.with_file_name(format!("{name}.{}.part", std::process::id()));
    std::fs::write(&part, bytes).map_err(|e| {
        let _ = std::fs::remove_file(&part);
        FileError::new("write", &part)(e)
    })?;
    std::fs::rename(&part, path).map_err(|e| {
        // No stray `.part` file is left behind (the path is a folder, say).
        let _ = std::fs::remove_file(&part);
        FileError::new("rename to", path)(e)
    })
}

/// What happened to one point.
#[derive(Debug)]
pub enum Outcome {
    Skipped(Box<PointResult>),
    Ran(Box<PointResult>),
    Interrupted,
    Failed(PointError),
}

/// Progress counters shared with a progress display.
#[derive(Debug, Default)]
pub struct Progress {
    /// Simulated time reached by each point of this run (f64 bits), and each point's duration.
    pub reached: Vec<AtomicU64>,
    pub duration: Vec<f64>,
    /// Estimated cost of each point (arbitrary units ∝ collisions).
    pub weight: Vec<f64>,
    pub collisions: AtomicU64,
    pub finished: AtomicU64,
    pub skipped: AtomicU64,
    pub failed: AtomicU64,
    pub total: u64,
}

impl Progress {
    /// Fraction of the estimated work done.
    pub fn fraction(&self) -> f64 {
        let mut done = 0.0;
        let mut all = 0.0;
        for ((r, d), w) in self.reached.iter().zip(&self.duration).zip(&self.weight) {
            let t = f64::from_bits(r.load(Ordering::Relaxed));
            done += w * (t / d).clamp(0.0, 1.0);
            all += w;
        }
        if all > 0.0 {
            done / all
        } else {
            1.0
        }
    }
}

/// Rough cost of a point: collisions grow about like N^1.5 per cycle in these boxes.
fn weight(scene: &Scene) -> f64 {
    (scene.count as f64).powf(1.5) * scene.duration * scene.drive().map_or(1.0, |d| d.frequency)
}

/// Run one point: simulate into `recording.mcap.part`, rename, analyse, write `result.json`.
fn run_point(
    sweep: &Sweep,
    p: &Point,
    stop: &AtomicBool,
    done: &AtomicU64,
    collisions: &AtomicU64,
    analysis_jobs: usize,
) -> Outcome {
    let dir = sweep.point_dir(p);
    let fail = |e: PointError| Outcome::Failed(e);
    if let Err(e) = std::fs::create_dir_all(&dir) {
        return fail(FileError::new("create", &dir)(e).into());
    }
    let _ = std::fs::remove_file(dir.join("result.json"));
    let scene_toml = dir.join("scene.toml");
    if let Err(e) = std::fs::write(&scene_toml, p.scene.to_toml()) {
        return fail(FileError::new("write", &scene_toml)(e).into());
    }
    let part = dir.join("recording.mcap.part");
    let rec = dir.join("recording.mcap");
    let _ = std::fs::remove_file(&rec);
    let start = std::time::Instant::now();
    let mut engine = match Engine::new(&p.scene) {
        Ok(e) => e,
        Err(e) => return fail(PointError::Init(e)),
    };
    let recorder = match Recorder::create_with(&part, &p.scene, sweep.record, sweep.snapshot_every)
    {
        Ok(r) => r,
        Err(e) => return fail(PointError::Recorder(e)),
    };
    let mut watch = Watch {
        inner: recorder,
        stop,
        done,
        collisions,
        pending: 0,
        guarded: 0,
        skip: p.scene.skip,
        impacts: ImpactSpeeds::new(p.scene.skip),
    };
    let end = engine.run(p.scene.duration, &mut watch);
    // A recorder failure is reported by its `finish` below, with the file named.
    let _ = engine.finish(&mut watch);
    let summary = watch.inner.finish();
    let wall = start.elapsed().as_secs_f64();
    match end {
        Err(e) => return fail(PointError::Run(e)),
        Ok(RunEnd::Stopped) => return Outcome::Interrupted,
        Ok(_) => {}
    }
    let summary = match summary {
        Ok(s) => s,
        Err(e) => return fail(PointError::Recording(e)),
    };
    if let Err(e) = std::fs::rename(&part, &rec) {
        return fail(FileError::new("rename", &part)(e).into());
    }
    let t_analysis = std::time::Instant::now();
    let (measured, phase_data, verified) = match sweep.record {
        RecordMode::All => match analyze(
            &rec,
            &AnalyzeOptions {
                jobs: analysis_jobs,
                profile_phases: sweep.profile_phases.clone(),
                ..AnalyzeOptions::default()
            },
        ) {
            Ok(a) => {
                if !a.replay.complete
                    || a.replay.damage.is_some()
                    || !a.replay.mismatches.is_empty()
                {
                    return fail(PointError::Unverified {
                        complete: a.replay.complete,
                        damage: a.replay.damage.clone(),
                        mismatches: a.replay.mismatches.len(),
                    });
                }
                let pd = PhaseData {
                    phase: a.phase.clone(),
                    kinetic_vs_phase: a.kinetic_vs_phase.clone(),
                    kinetic_vs_phase_err: a.kinetic_vs_phase_err.clone(),
                    profiles: a.profiles.clone(),
                };
                (a.measured, Some(pd), a.replay.verified)
            }
            Err(e) => return fail(PointError::Analysis(e)),
        },
        // The guard count is the live run's: `/stats` has no guard column (results written
        // before this count was kept say 0).
        RecordMode::Snapshots => match crate::observe::stats::measure_from_stats(&rec, None) {
            Ok(m) => (
                Measurements {
                    guarded_collisions: watch.guarded,
                    ..m
                },
                None,
                0,
            ),
            Err(e) => return fail(PointError::Stats(e)),
        },
    };
    let analysis_seconds = t_analysis.elapsed().as_secs_f64();
    let checksum = match file_checksum(&rec) {
        Ok(c) => c,
        Err(e) => return fail(FileError::new("read", &rec)(e).into()),
    };
    let drive = p.scene.drive().expect("sweeps are vibrated");
    let (layers, gap) = scene_columns(&p.scene);
    let result = PointResult {
        format: RESULT_FORMAT,
        content_checksum: String::new(),
        index: p.index,
        name: p.name.clone(),
        params: p
            .params
            .iter()
            .map(|(k, v)| (k.clone(), v.to_string()))
            .collect(),
        scene_hash: p.scene_hash.clone(),
        seed: p.scene.seed,
        count: p.scene.count,
        layers,
        velocity: drive.top_speed(),
        frequency: drive.frequency,
        gap,
        restitution: restitution_name(&p.scene),
        restitution_numerics: crate::model::restitution::Numerics::default().name().into(),
        measured,
        phase_data,
        impacts: Some(watch.impacts),
        wall_seconds: wall,
        analysis_seconds,
        recording: RecordingRef {
            file: "recording.mcap".into(),
            bytes: summary.bytes,
            checksum,
            collisions: summary.collisions,
            snapshots: summary.snapshots,
            verified_snapshots: verified,
        },
    };
    let json = match serde_json::to_string_pretty(&result) {
        Ok(j) => j,
        Err(e) => return fail(PointError::Json(e)),
    };
    if let Err(e) = write_atomic(&dir.join("result.json"), seal(&json).as_bytes()) {
        return fail(e.into());
    }
    Outcome::Ran(Box::new(result))
}

/// Options of a sweep run.
pub struct RunOptions<'a> {
    /// Worker threads.
    pub jobs: usize,
    /// `(K, M)`: run only the points with index ≡ K − 1 (mod M).
    pub shard: Option<(usize, usize)>,
    /// Set to stop: running points stop (their partial recordings stay readable), no new
    /// points start.
    pub stop: &'a AtomicBool,
}

/// What a sweep run did.
#[derive(Debug)]
pub struct RunReport {
    pub ran: Vec<String>,
    pub skipped: Vec<String>,
    pub failed: Vec<(String, PointError)>,
    pub interrupted: Vec<String>,
    /// The table, when every point of the sweep (all shards) is complete.
    pub table: Option<Table>,
    /// Why the table could not be written although every point was complete (its path is a
    /// folder, the disk is full, …).
    pub table_error: Option<SweepError>,
}

/// The points a shard owns.
pub fn shard_points(sweep: &Sweep, shard: Option<(usize, usize)>) -> Vec<&Point> {
    sweep
        .points
        .iter()
        .filter(|p| shard.is_none_or(|(k, m)| p.index % m == k - 1))
        .collect()
}

/// Run a sweep (or one shard of it): skip complete points, run the others in parallel, then
/// write the table if every point of the sweep is complete. `watch` is called with the
/// progress counters five times a second (e.g. to draw a progress bar) and once at the end.
pub fn run(sweep: &Sweep, opts: &RunOptions, watch: impl Fn(&Progress) + Sync) -> RunReport {
    run_points(sweep, shard_points(sweep, opts.shard), true, opts, watch)
}

/// Run the given points of a sweep (a shard's, or a Slurm task's from its plan) by the same
/// path as [`run`] (`opts.shard` is not consulted): skip complete points, run the others in
/// parallel, and, when `gather` is set, write the table if every point of the sweep is
/// complete. A Slurm task does not gather: its collect job does, once, after every task.
pub fn run_points(
    sweep: &Sweep,
    mine: Vec<&Point>,
    gather: bool,
    opts: &RunOptions,
    watch: impl Fn(&Progress) + Sync,
) -> RunReport {
    let progress = Progress {
        reached: mine.iter().map(|_| AtomicU64::new(0)).collect(),
        duration: mine.iter().map(|p| p.scene.duration).collect(),
        weight: mine.iter().map(|p| weight(&p.scene)).collect(),
        total: mine.len() as u64,
        ..Default::default()
    };
    // Longest points first, so the last ones to finish are short.
    let mut order: Vec<usize> = (0..mine.len()).collect();
    order.sort_by(|&a, &b| {
        progress.weight[b]
            .total_cmp(&progress.weight[a])
            .then(a.cmp(&b))
    });
    let finished = AtomicBool::new(false);
    let outcomes = std::thread::scope(|s| {
        s.spawn(|| {
            while !finished.load(Ordering::Relaxed) {
                watch(&progress);
                std::thread::sleep(std::time::Duration::from_millis(200));
            }
            watch(&progress);
        });
        let go = || !opts.stop.load(Ordering::Relaxed);
        // Points share the cores; each analysis takes its share (the bits do not depend on it).
        let analysis_jobs = (par::jobs(None) / opts.jobs.max(1)).max(1);
        let outcomes = par::map_in_order(&mine, &order, opts.jobs, go, |k, &p| {
            match completed(sweep, p) {
                Some(r) => {
                    progress.skipped.fetch_add(1, Ordering::Relaxed);
                    progress.reached[k].store(p.scene.duration.to_bits(), Ordering::Relaxed);
                    Outcome::Skipped(Box::new(r))
                }
                None => {
                    let o = run_point(
                        sweep,
                        p,
                        opts.stop,
                        &progress.reached[k],
                        &progress.collisions,
                        analysis_jobs,
                    );
                    match &o {
                        Outcome::Ran(_) => {
                            progress.reached[k]
                                .store(p.scene.duration.to_bits(), Ordering::Relaxed);
                            progress.finished.fetch_add(1, Ordering::Relaxed)
                        }
                        Outcome::Failed(_) => progress.failed.fetch_add(1, Ordering::Relaxed),
                        _ => 0,
                    };
                    o
                }
            }
        });
        finished.store(true, Ordering::Relaxed);
        outcomes
    });
    let mut report = RunReport {
        ran: vec![],
        skipped: vec![],
        failed: vec![],
        interrupted: vec![],
        table: None,
        table_error: None,
    };
    for (k, o) in outcomes {
        let name = mine[k].name.clone();
        match o {
            Outcome::Ran(_) => report.ran.push(name),
            Outcome::Skipped(_) => report.skipped.push(name),
            Outcome::Interrupted => report.interrupted.push(name),
            Outcome::Failed(why) => report.failed.push((name, why)),
        }
    }
    if gather && report.failed.is_empty() && !opts.stop.load(Ordering::Relaxed) {
        match collect(sweep) {
            Ok(t) => report.table = Some(t),
            // Other shards' points still to run: not an error of this run.
            Err(SweepError::Incomplete { .. }) => {}
            Err(e) => report.table_error = Some(e),
        }
    }
    report
}

/// The sweep's table: one row per point, in grid order.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Table {
    pub columns: Vec<String>,
    pub rows: Vec<Vec<serde_json::Value>>,
    /// The full result records, in grid order.
    #[serde(skip)]
    pub results: Vec<PointResult>,
}

/// Columns after the grid keys (a grid key of the same name, `seed`, takes its place).
pub const COLUMNS: [&str; 32] = [
    "seed",
    "count",
    "layers",
    "velocity",
    "frequency",
    "gap",
    "restitution_law",
    "restitution_r0",
    "restitution_v0",
    "restitution_r",
    "pressure_lid",
    "pressure_lid_err",
    "pressure_piston",
    "pressure_piston_err",
    "rate_lid",
    "rate_lid_err",
    "rate_piston",
    "rate_piston_err",
    "temperature",
    "temperature_err",
    "mean_impulse_lid",
    "energy_injected",
    "energy_dissipated",
    "collisions_disk_disk",
    "collisions_disk_lid",
    "collisions_disk_piston",
    "collisions_total",
    "guarded_collisions",
    "max_overlap",
    "measured_cycles",
    "wall_seconds",
    "collisions_per_second",
];

/// Columns that measure the machine, not the physics: they differ between runs of the same
/// point; every other column is a pure function of the recordings.
pub const TIMING_COLUMNS: [&str; 2] = ["wall_seconds", "collisions_per_second"];

fn num(v: f64) -> serde_json::Value {
    serde_json::Number::from_f64(v)
        .map(serde_json::Value::Number)
        .unwrap_or(serde_json::Value::Null)
}

/// The restitution law's name and its parameters r0, v0, r (m/s for v0), as numbers where
/// the law has them: the table's numeric columns (it said `constant 0.9` in one string).
fn restitution_columns(scene: &Scene) -> (&'static str, [Option<f64>; 3]) {
    use crate::model::restitution::Restitution;
    match scene.restitution {
        Restitution::Elastic => ("elastic", [None; 3]),
        Restitution::Constant(r) => ("constant", [None, None, Some(r)]),
        Restitution::Velocity { r0, v0 } => ("velocity", [Some(r0), Some(v0), None]),
    }
}

impl PointResult {
    /// The value of grid key `key` at this point (`params`), as a number; `None` when the key
    /// is not on the grid or its value is not a number.
    pub fn param(&self, key: &str) -> Option<f64> {
        self.params
            .iter()
            .find(|(k, _)| k == key)
            .and_then(|(_, v)| v.parse::<f64>().ok())
    }

    /// The point's row: its grid values, then [`COLUMNS`] but those a grid key already gives.
    fn row(&self, scene: &Scene, keys: &[String]) -> Vec<serde_json::Value> {
        use serde_json::Value as V;
        let m = &self.measured;
        let (law, [r0, v0, r]) = restitution_columns(scene);
        let opt = |x: Option<f64>| x.map_or(V::Null, num);
        let mut row: Vec<V> = self
            .params
            .iter()
            .map(|(_, v)| {
                toml::from_str::<toml::Table>(&format!("v = {v}"))
                    .ok()
                    .and_then(|mut t| t.remove("v"))
                    .and_then(|v| serde_json::to_value(v).ok())
                    .unwrap_or(V::String(v.clone()))
            })
            .collect();
        let fixed = [
            V::from(self.seed),
            V::from(self.count as u64),
            num(self.layers),
            num(self.velocity),
            num(self.frequency),
            num(self.gap),
            V::String(law.into()),
            opt(r0),
            opt(v0),
            opt(r),
            num(m.pressure_lid),
            num(m.pressure_lid_err),
            num(m.pressure_piston),
            num(m.pressure_piston_err),
            num(m.rate_lid),
            num(m.rate_lid_err),
            num(m.rate_piston),
            num(m.rate_piston_err),
            num(m.temperature),
            num(m.temperature_err),
            num(m.mean_impulse_lid),
            num(m.energy_injected),
            num(m.energy_dissipated),
            V::from(m.collisions.disk_disk),
            V::from(m.collisions.disk_lid),
            V::from(m.collisions.disk_piston),
            V::from(m.collisions.total),
            V::from(m.guarded_collisions),
            num(m.max_overlap),
            num(m.measured_cycles),
            num(self.wall_seconds),
            num(self.recording.collisions as f64 / self.wall_seconds.max(1e-12)),
        ];
        row.extend(
            COLUMNS
                .iter()
                .zip(fixed)
                .filter(|(c, _)| !keys.iter().any(|k| k == *c))
                .map(|(_, v)| v),
        );
        row
    }
}

/// Gather every point's result into the table (`results.csv`, `results.json` in the output
/// folder). Fails, naming the first, if any point is not complete.
pub fn collect(sweep: &Sweep) -> Result<Table, SweepError> {
    let mut results = Vec::with_capacity(sweep.points.len());
    let mut missing = Vec::new();
    for p in &sweep.points {
        match completed(sweep, p) {
            Some(r) => results.push(r),
            None => missing.push(p.name.clone()),
        }
    }
    if !missing.is_empty() {
        return Err(SweepError::Incomplete {
            missing: missing.len(),
            total: sweep.points.len(),
            first: missing[0].clone(),
        });
    }
    let columns: Vec<String> = sweep
        .keys
        .iter()
        .cloned()
        .chain(
            COLUMNS
                .iter()
                .filter(|c| !sweep.keys.iter().any(|k| k == *c))
                .map(|c| c.to_string()),
        )
        .collect();
    let rows: Vec<Vec<serde_json::Value>> = results
        .iter()
        .zip(&sweep.points)
        .map(|(r, p)| r.row(&p.scene, &sweep.keys))
        .collect();
    let table = Table {
        columns,
        rows,
        results,
    };
    write_table(sweep, &table, "results")?;
    if let Some(over) = over_seeds(sweep, &table) {
        write_table(sweep, &over, "results_over_seeds")?;
    }
    Ok(table)
}

fn write_table(sweep: &Sweep, table: &Table, stem: &str) -> Result<(), SweepError> {
    write_atomic(
        &sweep.out.join(format!("{stem}.csv")),
        table.csv().as_bytes(),
    )?;
    let json_path = sweep.out.join(format!("{stem}.json"));
    let json = serde_json::to_string_pretty(table).map_err(|source| SweepError::Json {
        path: json_path.clone(),
        source,
    })?;
    Ok(write_atomic(&json_path, json.as_bytes())?)
}

/// The quantities averaged over seeds in `results_over_seeds`.
pub const OVER_SEEDS: [&str; 8] = [
    "pressure_lid",
    "pressure_piston",
    "rate_lid",
    "rate_piston",
    "temperature",
    "mean_impulse_lid",
    "energy_injected",
    "energy_dissipated",
];

/// The mean of `x` and its standard error from the spread between the values, s/√k with the
/// sample standard deviation s (k − 1 in the denominator): unbiased for the variance, and for
/// independent runs (different seeds) the error of the mean whatever its source (the runs'
/// own noise and the seed-to-seed spread alike). `None` for the error with fewer than two
/// values. Its own uncertainty is large for few seeds: s/σ scatters by about 1/√(2(k − 1)),
/// 50 % at k = 3, 24 % at k = 10.
pub fn mean_and_error(x: &[f64]) -> (f64, Option<f64>) {
    let k = x.len() as f64;
    let mean = x.iter().sum::<f64>() / k;
    if x.len() < 2 {
        return (mean, None);
    }
    let var = x.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / (k - 1.0);
    (mean, Some((var / k).sqrt()))
}

/// With a `seed` axis in the grid: one row per value of the other axes, with the number of
/// seeds and, for each of [`OVER_SEEDS`], the mean over seeds and its standard error from the
/// spread between them ([`mean_and_error`]); rows in the grid's order.
fn over_seeds(sweep: &Sweep, table: &Table) -> Option<Table> {
    let seed_axis = sweep.keys.iter().position(|k| k == "seed")?;
    let others: Vec<usize> = (0..sweep.keys.len()).filter(|&k| k != seed_axis).collect();
    let mut columns: Vec<String> = others.iter().map(|&k| sweep.keys[k].clone()).collect();
    columns.push("seeds".into());
    for q in OVER_SEEDS {
        columns.push(q.into());
        columns.push(format!("{q}_err_over_seeds"));
    }
    let mut groups: Vec<(Vec<serde_json::Value>, Vec<&Vec<serde_json::Value>>)> = Vec::new();
    for row in &table.rows {
        let key: Vec<serde_json::Value> = others.iter().map(|&k| row[k].clone()).collect();
        match groups.iter_mut().find(|(k, _)| *k == key) {
            Some((_, rows)) => rows.push(row),
            None => groups.push((key, vec![row])),
        }
    }
    let rows = groups
        .into_iter()
        .map(|(key, rows)| {
            let mut out = key;
            out.push(serde_json::Value::from(rows.len() as u64));
            for q in OVER_SEEDS {
                let c = table.column(q).expect("a column of the table");
                let x: Vec<f64> = rows.iter().filter_map(|r| r[c].as_f64()).collect();
                let (mean, err) = mean_and_error(&x);
                out.push(num(mean));
                out.push(err.map_or(serde_json::Value::Null, num));
            }
            out
        })
        .collect();
    Some(Table {
        columns,
        rows,
        results: Vec::new(),
    })
}

impl Table {
    /// The table as CSV (RFC 4180 quoting; numbers in Rust's shortest round-trip form).
    pub fn csv(&self) -> String {
        let quote = |s: &str| {
            if s.contains([',', '"', '\n']) {
                format!("\"{}\"", s.replace('"', "\"\""))
            } else {
                s.to_string()
            }
        };
        let mut out = self
            .columns
            .iter()
            .map(|c| quote(c))
            .collect::<Vec<_>>()
            .join(",");
        out.push('\n');
        for r in &self.rows {
            let cells: Vec<String> = r
                .iter()
                .map(|v| match v {
                    serde_json::Value::String(s) => quote(s),
                    serde_json::Value::Null => String::new(),
                    other => other.to_string(),
                })
                .collect();
            out.push_str(&cells.join(","));
            out.push('\n');
        }
        out
    }

    /// Index of a column.
    pub fn column(&self, name: &str) -> Option<usize> {
        self.columns.iter().position(|c| c == name)
    }
}

#[cfg(test)]
mod tests {
    use super::mean_and_error;
    use rand::{Rng, SeedableRng};

    /// The estimator on data with a known answer: an exact small case, and over 20 000 draws
    /// of k = 5 Gaussian values (σ = 2, ChaCha8 seed 31) the mean squared error estimate equals
    /// σ²/k to 2 % (s² is unbiased; its own relative scatter over 20 000 draws is 0.5 %), and
    /// mean ± error covers the truth as often as Student's t with 4 degrees of freedom says
    /// (62.6 %, to ±1.5 %).
    #[test]
    fn the_error_over_seeds_is_unbiased_and_covers_as_student_says() {
        let (m, e) = mean_and_error(&[1.0, 2.0, 3.0, 4.0]);
        assert_eq!(m, 2.5);
        assert!((e.unwrap() - (5.0f64 / 3.0 / 4.0).sqrt()).abs() < 1e-15);
        assert_eq!(mean_and_error(&[7.0]), (7.0, None));
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(31);
        let mut gauss = || {
            let (u, v): (f64, f64) = (rng.random::<f64>().max(1e-300), rng.random());
            (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
        };
        let (sigma, k, trials) = (2.0, 5usize, 20_000);
        let (mut sum_e2, mut covered) = (0.0, 0);
        for _ in 0..trials {
            let x: Vec<f64> = (0..k).map(|_| 10.0 + sigma * gauss()).collect();
            let (m, e) = mean_and_error(&x);
            let e = e.unwrap();
            sum_e2 += e * e;
            covered += usize::from((m - 10.0).abs() <= e);
        }
        let mean_e2 = sum_e2 / trials as f64;
        let want = sigma * sigma / k as f64;
        assert!(
            (mean_e2 / want - 1.0).abs() < 0.02,
            "{mean_e2} against {want}"
        );
        let coverage = covered as f64 / trials as f64;
        assert!((coverage - 0.626).abs() < 0.015, "coverage {coverage}");
    }
}
