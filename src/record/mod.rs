//! MCAP recordings (format 2): every collision in columnar batches, keyframe snapshots, per-cycle
//! statistics as JSON, and the provenance to rerun it. The layouts are in `schemas/`; each
//! channel's schema record carries that text, so a file explains itself.
//!
//! | channel | message encoding | schema | rate |
//! |---|---|---|---|
//! | `/run` | json | `vibrobox.Run` (jsonschema) | once, first |
//! | `/collisions` | bincode-legacy | `vibrobox.CollisionBatch` v2 | one message per 8192 collisions (and before each keyframe) |
//! | `/snapshots` | bincode-legacy | `vibrobox.Snapshot` | keyframes: sample 0, then one when [`writer::Keyframes`] says (2¹⁸ units of work, and 128·N collisions where N > 2048), each opening a chunk; and the end |
//! | `/stats` | json | `vibrobox.CycleStats` (jsonschema) | one per completed cycle |
//! | `/checkpoint` | bincode-legacy | `vibrobox.Checkpoint` | at the end of a run (before the final snapshot), and first in a continuation: the engine's state to go on from |
//!
//! **Why a collision stores only its time, kind and disks.** Everything else follows from the
//! rebuilt states: the impact speed is the engine's own expression of the two states at the
//! contact, the restitution the scene's law there (the rule is in `schemas/collisions.md`), and
//! the outgoing velocities follow. The reader ([`source::Source`]) applies the engine's
//! arithmetic ([`crate::model::resolve`]), so replays are bit for bit, and each keyframe after
//! the first checks that. What is left is about 7 bytes a collision after zstd, where storing
//! the impact speed and restitution (format 1) cost 16 bytes raw and the 20 snapshots a cycle
//! two thirds of the file (`docs/recording.md` has the measurements).
//!
//! **Reading.** [`reader::Reader`] walks the MCAP records and checks each chunk's CRC before its
//! messages are used; [`source::Source`] turns them into the engine's event stream. Format-1
//! files are read as they are.

pub mod cycle;
pub mod parts;
pub mod reader;
pub mod schema;
pub mod source;
pub mod writer;

use crate::model::scene::{Scene, Walls};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::Arc;

pub use reader::{Item, Reader};
pub use source::{replay, state_at, state_at_run, Event, Replay, Source};
pub use writer::{default_path, RecordSummary, Recorder};

/// Message encoding of the binary channels: bincode's legacy wire format.
pub const MESSAGE_ENCODING: &str = "bincode-legacy";
/// Schema encoding of the binary channels: a text layout specification (`schemas/*.md`).
pub const SCHEMA_ENCODING: &str = "vibrobox-layout";
/// Target uncompressed chunk size.
pub const CHUNK_SIZE: u64 = 2 << 20;
/// Recording format version (the `/run` message).
pub const FORMAT_VERSION: u32 = 2;

pub const COLLISIONS_SCHEMA: &str = include_str!("../../schemas/collisions.md");
pub const SNAPSHOT_SCHEMA: &str = include_str!("../../schemas/snapshots.md");
pub const RUN_SCHEMA_TEXT: &str = include_str!("../../schemas/run.md");
pub const STATS_SCHEMA_TEXT: &str = include_str!("../../schemas/stats.md");
pub const CHECKPOINT_SCHEMA: &str = include_str!("../../schemas/checkpoint.md");

/// JSON Schema of the `/run` message.
pub const RUN_JSON_SCHEMA: &str = r#"{"$schema":"https://json-schema.org/draft/2020-12/schema","title":"vibrobox.Run","description":"Provenance of a vibrobox recording; see schemas/run.md","type":"object","required":["format","format_version","program_version","scene_toml","seed"],"properties":{"format":{"type":"string"},"format_version":{"type":"integer"},"program_version":{"type":"string"},"git_revision":{"type":"string"},"schemas":{"type":"object"},"record":{"type":"string","enum":["all","snapshots"]},"scene_toml":{"type":"string"},"seed":{"type":"integer"},"count":{"type":"integer"},"diameter":{"type":"number"},"mass":{"type":"number"},"width":{"type":"number"},"periodic_height":{"type":["number","null"]},"lid":{"type":["number","null"]},"amplitude":{"type":["number","null"]},"frequency":{"type":["number","null"]},"gravity":{"type":"number"},"sample_interval":{"type":"number"},"snapshot_every":{"type":"integer"},"keyframe_work":{"type":"integer"},"keyframe_collisions":{"type":"integer"},"time_unit":{"type":"string"},"continues":{"type":"object","description":"the run this one continues (simulate --continue)","properties":{"file":{"type":"string"},"time":{"type":"number"},"collisions":{"type":"integer"},"next_sample":{"type":"integer"},"checkpoint_fnv1a":{"type":"string"}}},"start":{"type":"object","description":"the configuration the run started from (simulate --start)","properties":{"source":{"type":"string"},"fnv1a":{"type":"string"}}}}}"#;

/// JSON Schema of the `/stats` messages.
pub const STATS_JSON_SCHEMA: &str = r#"{"$schema":"https://json-schema.org/draft/2020-12/schema","title":"vibrobox.CycleStats","description":"Per-cycle statistics; see schemas/stats.md","type":"object","properties":{"cycle":{"type":"integer"},"time":{"type":"number","description":"s"},"pressure_lid":{"type":"number","description":"N/m"},"pressure_piston":{"type":"number","description":"N/m"},"rate_lid":{"type":"number","description":"1/s"},"rate_piston":{"type":"number","description":"1/s"},"disk_collisions":{"type":"integer"},"kinetic_energy":{"type":"number","description":"J"},"energy_injected":{"type":"number","description":"J"},"energy_dissipated":{"type":"number","description":"J"}}}"#;

/// What to store.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RecordMode {
    /// Every collision and every snapshot.
    All,
    /// Snapshots (and statistics) only.
    Snapshots,
}

/// Recording errors. Cheap to clone (sources are shared), so that the writer thread, the
/// recorder's [`Sink::end`](crate::Sink::end) and its `finish` can all report the same failure.
#[derive(Debug, Clone, thiserror::Error)]
pub enum RecordError {
    /// The file or its folder could not be opened, created, written or flushed.
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: Arc<std::io::Error>,
    },
    /// The MCAP layer refused a write. The message spells out the whole source chain (MCAP's
    /// own message is only "I/O error from writing, or reading a file"), so that
    /// "No space left on device" reaches whoever prints just the message.
    #[error("{path}: {}", crate::error_chain(&**source))]
    Mcap {
        path: PathBuf,
        #[source]
        source: Arc<mcap::McapError>,
    },
    /// A payload could not be encoded.
    #[error("{path}: {source}")]
    Codec {
        path: PathBuf,
        #[source]
        source: Arc<schema::CodecError>,
    },
    /// The recorder's writer thread panicked.
    #[error("{path}: the recorder thread panicked")]
    WriterPanicked { path: PathBuf },
    #[error("{path}: not a vibrobox recording: {why}")]
    NotARecording { path: PathBuf, why: String },
    /// A damaged part of a file. The reader goes on after it where it can (see
    /// [`reader::Reader`]); `lost` is the simulated time span whose messages were lost, where
    /// the file says (the end is infinite when nothing after it could be read).
    #[error("{path}: damaged at byte {offset} of {size}: {why} ({messages} messages read intact before it){}", lost_text(lost))]
    Damaged {
        path: PathBuf,
        offset: u64,
        size: u64,
        messages: u64,
        why: String,
        lost: Option<(f64, f64)>,
        /// False for damage outside the messages (an attachment, bytes after the footer, a
        /// summary that fails its CRC): every message was still read.
        messages_lost: bool,
    },
    /// Another process holds the output file (it is recording into it).
    #[error("{}: another run is writing this file; choose another --out, or wait for that run to end", path.display())]
    Busy { path: PathBuf },
    #[error("{path}: inconsistent recording: {why}")]
    Inconsistent { path: PathBuf, why: String },
    /// An instant after the last one the recording covers (its final snapshot, or the last
    /// event read from a file cut short).
    #[error("{path}: t = {} s is past the end of the recording, which covers up to t = {} s", crate::model::scene::num(*.at), crate::model::scene::num(*.end))]
    PastTheEnd { path: PathBuf, at: f64, end: f64 },
    /// A sink fed by a replay failed.
    #[error(transparent)]
    Sink(#[from] crate::sink::SinkError),
}

fn lost_text(lost: &Option<(f64, f64)>) -> String {
    match lost {
        Some((a, b)) if b.is_finite() => format!("; lost t = {a:.6} … {b:.6} s"),
        Some((a, _)) => format!("; lost everything after t = {a:.6} s"),
        None => String::new(),
    }
}

impl RecordError {
    /// True for damage that cost messages (a replay cannot go on across it).
    pub fn loses_messages(&self) -> bool {
        matches!(
            self,
            RecordError::Damaged {
                messages_lost: true,
                ..
            }
        )
    }

    /// An I/O failure on `path`.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        RecordError::Io {
            path: path.into(),
            source: Arc::new(source),
        }
    }
}

/// The `/run` message: provenance and static data.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct RunInfo {
    pub format: String,
    pub format_version: u32,
    pub program_version: String,
    pub git_revision: String,
    pub schemas: BTreeMap<String, u32>,
    pub record: RecordMode,
    pub scene_toml: String,
    pub seed: u64,
    pub count: usize,
    pub diameter: f64,
    pub mass: f64,
    pub width: f64,
    pub periodic_height: Option<f64>,
    pub lid: Option<f64>,
    pub amplitude: Option<f64>,
    pub frequency: Option<f64>,
    pub gravity: f64,
    pub sample_interval: f64,
    /// Besides the keyframes, a snapshot is stored at every `snapshot_every`-th sample (0:
    /// none; format 1 stored every `snapshot_every`-th sample and nothing else); the samples in
    /// between are rebuilt exactly by the reader.
    #[serde(default = "one")]
    pub snapshot_every: u64,
    /// Format 2: a keyframe (a snapshot opening a chunk) at the first sample after this much
    /// work since the last one (collisions, plus N per sample; [`writer::Keyframes`]).
    /// Absent (0) in format 1, whose every sample was a snapshot.
    #[serde(default)]
    pub keyframe_work: u64,
    /// And at least this many collisions since the last one (0: no such condition; absent in
    /// files before 2026-12-24), unless the work reaches [`writer::KEYFRAME_WORK_CAP`] times
    /// the larger of the two ([`writer::Keyframes::due`]).
    #[serde(default)]
    pub keyframe_collisions: u64,
    pub time_unit: String,
    /// How the restitution law was evaluated, which decides the last bits of every inelastic
    /// collision: `portable-1` ([`crate::model::restitution::Numerics`]), or `platform-pow`
    /// (the C library's `pow`; what a file before 2026-12-24, which names none, used).
    #[serde(default = "platform_pow")]
    pub restitution_numerics: String,
    /// A continuation (`simulate --continue`): the run it continues, whose end checkpoint is
    /// this file's start. Absent in a run made from its scene (and in files before
    /// 2026-12-24).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub continues: Option<Continuation>,
    /// A run started from a given configuration (`simulate --start`) instead of the scene's
    /// placement: where it came from. The first snapshot holds it. Absent otherwise.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start: Option<StartInfo>,
}

/// Where a run's starting configuration came from (`/run`'s `start`, `schemas/run.md`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StartInfo {
    /// The `--start` argument: a CSV file, or `RUN.mcap@T`.
    pub source: String,
    /// FNV-1a (64 bits, hex) of the positions and velocities as given (x, y, vx, vy of each
    /// disk in order, their IEEE-754 bits little-endian).
    pub fnv1a: String,
}

/// What a continuation continues (`/run`'s `continues`, `schemas/run.md`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Continuation {
    /// The continued recording's file name (its last path component, as it was then).
    pub file: String,
    /// The instant it continues from (s), and the collisions and samples before it.
    pub time: f64,
    pub collisions: u64,
    pub next_sample: u64,
    /// FNV-1a (64 bits, hex) of the continued file's end checkpoint message: this file's start
    /// checkpoint is the same bytes, its role byte 1 instead of 0.
    pub checkpoint_fnv1a: String,
}

fn one() -> u64 {
    1
}

/// The `restitution_numerics` of a file (or a sweep's result) that names none: it was made
/// before 2026-12-24, with the platform's `pow`.
pub(crate) fn platform_pow() -> String {
    crate::model::restitution::Numerics::PlatformPow
        .name()
        .into()
}

impl RunInfo {
    /// The keyframe rule the file was written with (`keyframe_work`, at least 1, and
    /// `keyframe_collisions`), as [`Recorder::create_with_keyframes`] takes it.
    pub fn keyframes(&self) -> writer::Keyframes {
        writer::Keyframes {
            work: self.keyframe_work.max(1),
            collisions: self.keyframe_collisions,
        }
    }

    pub fn new(scene: &Scene, record: RecordMode) -> RunInfo {
        let (periodic_height, lid, amplitude, frequency) = match scene.walls {
            Walls::Periodic { height } => (Some(height), None, None, None),
            Walls::Vibrated { lid, drive } => (
                None,
                Some(lid),
                Some(drive.amplitude),
                Some(drive.frequency),
            ),
        };
        RunInfo {
            format: "vibrobox-recording".into(),
            format_version: FORMAT_VERSION,
            program_version: env!("CARGO_PKG_VERSION").into(),
            git_revision: env!("VIBROBOX_GIT_REV").into(),
            schemas: BTreeMap::from([
                (
                    "vibrobox.CollisionBatch".to_string(),
                    schema::COLLISIONS_VERSION as u32,
                ),
                (
                    "vibrobox.Snapshot".to_string(),
                    schema::SNAPSHOT_VERSION as u32,
                ),
                ("vibrobox.CycleStats".to_string(), 1),
                ("vibrobox.Run".to_string(), 1),
                (
                    "vibrobox.Checkpoint".to_string(),
                    schema::CHECKPOINT_VERSION as u32,
                ),
            ]),
            record,
            scene_toml: scene.to_toml(),
            seed: scene.seed,
            count: scene.count,
            diameter: scene.diameter,
            mass: scene.mass,
            width: scene.width,
            periodic_height,
            lid,
            amplitude,
            frequency,
            gravity: scene.gravity,
            sample_interval: scene.sample_interval,
            snapshot_every: match record {
                RecordMode::All => 0,
                RecordMode::Snapshots => 1,
            },
            keyframe_work: match record {
                RecordMode::All => writer::default_keyframes(scene.count).work,
                RecordMode::Snapshots => 0,
            },
            keyframe_collisions: match record {
                RecordMode::All => writer::default_keyframes(scene.count).collisions,
                RecordMode::Snapshots => 0,
            },
            time_unit: "log_time is simulated time in nanoseconds".into(),
            restitution_numerics: crate::model::restitution::Numerics::default().name().into(),
            continues: None,
            start: None,
        }
    }

    /// The numerics the file's restitutions were computed with; an error names one this
    /// build does not know (a file from a newer vibrobox).
    pub fn numerics(&self) -> Result<crate::model::restitution::Numerics, String> {
        use crate::model::restitution::Numerics;
        Numerics::from_name(&self.restitution_numerics).ok_or_else(|| {
            let known: Vec<String> = Numerics::ALL
                .iter()
                .map(|n| format!("\"{}\"", n.name()))
                .collect();
            format!(
                "its restitution numerics \"{}\" are unknown to vibrobox {} (it knows {}): read it with the vibrobox that wrote it ({})",
                self.restitution_numerics,
                env!("CARGO_PKG_VERSION"),
                known.join(" and "),
                self.program_version
            )
        })
    }

    /// The same facts as MCAP metadata (string map).
    pub fn metadata(&self) -> BTreeMap<String, String> {
        let mut m = BTreeMap::new();
        m.insert("format".into(), self.format.clone());
        m.insert("format_version".into(), self.format_version.to_string());
        m.insert("program_version".into(), self.program_version.clone());
        m.insert("git_revision".into(), self.git_revision.clone());
        m.insert("seed".into(), self.seed.to_string());
        m.insert("record".into(), format!("{:?}", self.record).to_lowercase());
        m.insert(
            "schemas".into(),
            serde_json::to_string(&self.schemas).unwrap_or_default(),
        );
        m.insert("scene_toml".into(), self.scene_toml.clone());
        m.insert("snapshot_every".into(), self.snapshot_every.to_string());
        m.insert("keyframe_work".into(), self.keyframe_work.to_string());
        m.insert(
            "restitution_numerics".into(),
            self.restitution_numerics.clone(),
        );
        m.insert(
            "keyframe_collisions".into(),
            self.keyframe_collisions.to_string(),
        );
        m.insert("time_unit".into(), self.time_unit.clone());
        if let Some(c) = &self.continues {
            m.insert(
                "continues".into(),
                serde_json::to_string(c).unwrap_or_default(),
            );
        }
        if let Some(s) = &self.start {
            m.insert("start".into(), serde_json::to_string(s).unwrap_or_default());
        }
        m
    }

    /// Why this description cannot be a run's, if it cannot: every number of `/run` is checked
    /// against the scene it carries (whose own fields are checked as a scene file's are), so a
    /// file another tool wrote with a NaN diameter or a count of 2⁶³ is refused before a reader
    /// uses it (issue 32: "never a number the reader did not check").
    pub fn fault(&self) -> Option<String> {
        if !(1..=FORMAT_VERSION).contains(&self.format_version) {
            return Some(format!(
                "format_version {} (this build reads 1 to {FORMAT_VERSION})",
                self.format_version
            ));
        }
        let scene = match self.scene() {
            Ok(s) => s,
            // Format 1 stored every restitution, so its scene is only a description, read
            // with today's rules (which may refuse what an old build accepted).
            Err(_) if self.format_version < 2 => return None,
            Err(e) => return Some(format!("its scene_toml is not a valid scene: {e}")),
        };
        let want = RunInfo::new(&scene, self.record);
        let same = |a: f64, b: f64| a.to_bits() == b.to_bits();
        let same_opt = |a: Option<f64>, b: Option<f64>| match (a, b) {
            (Some(a), Some(b)) => same(a, b),
            (None, None) => true,
            _ => false,
        };
        let fields: [(&str, bool); 11] = [
            ("seed", self.seed == want.seed),
            ("count", self.count == want.count),
            ("diameter", same(self.diameter, want.diameter)),
            ("mass", same(self.mass, want.mass)),
            ("width", same(self.width, want.width)),
            (
                "periodic_height",
                same_opt(self.periodic_height, want.periodic_height),
            ),
            ("lid", same_opt(self.lid, want.lid)),
            ("amplitude", same_opt(self.amplitude, want.amplitude)),
            ("frequency", same_opt(self.frequency, want.frequency)),
            ("gravity", same(self.gravity, want.gravity)),
            (
                "sample_interval",
                same(self.sample_interval, want.sample_interval),
            ),
        ];
        if let Some((name, _)) = fields.iter().find(|(_, ok)| !ok) {
            return Some(format!("its {name} disagrees with its scene_toml"));
        }
        None
    }

    /// The scene this recording was made from.
    pub fn scene(&self) -> Result<Scene, crate::model::scene::SceneError> {
        Scene::from_toml(&self.scene_toml)
    }
}
