//! `vibrobox-view`: stream vibrobox recordings (MCAP) and live runs to the Rerun viewer.
//!
//! The core crate never links the Rerun SDK; this crate is its own Cargo workspace so the core
//! build never compiles it. Frames are the exact state at each frame time, rebuilt with the
//! core's reader ([`vibrobox::record::source::Rebuild`]) or mirrored from a live engine's
//! events; see [`stream`] for the rule and [`layout`] for what is shown where.
//!
//! Units: SI throughout (metres, seconds, joules); the `.rrd` stores positions as f32.

pub mod blueprint;
pub mod colour;
pub mod error;
pub mod layout;
pub mod live;
pub mod parts;
pub mod replay;
pub mod stream;

use colour::EnergyScale;
use error::ViewError;
use rerun::log::ChunkBatcherConfig;
use rerun::{RecordingStream, RecordingStreamBuilder};
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use stream::{BoxSpec, FrameOptions, Sent, Streamer};
use vibrobox::engine::{Engine, RunEnd};
use vibrobox::model::scene::Scene;
use vibrobox::observe::{Measurements, Observer};
use vibrobox::record::{source::geometry_of, Reader, RecordError, RecordMode, Recorder};
use vibrobox::sink::Fanout;

/// Where the stream goes.
#[derive(Debug, Clone, PartialEq)]
pub enum Target {
    /// Start a viewer (`rerun` from PATH) and stream to it.
    Spawn,
    /// A running viewer's gRPC proxy, e.g. `rerun+http://127.0.0.1:9876/proxy`.
    Connect(String),
    /// An `.rrd` file.
    Save(PathBuf),
}

/// Frame settings shared by replays and live runs.
#[derive(Debug, Clone, Copy)]
pub struct ViewSettings {
    pub fps: f64,
    pub from: f64,
    pub to: f64,
    pub collisions: bool,
    /// Kinetic-energy colour range (J); `None` for the scene's default.
    pub energy_range: Option<(f64, f64)>,
    /// Cores a replay is streamed on, in parts side by side (0: all; the same frames).
    pub jobs: usize,
}

impl Default for ViewSettings {
    fn default() -> Self {
        ViewSettings {
            fps: 200.0,
            from: 0.0,
            to: f64::INFINITY,
            collisions: true,
            energy_range: None,
            jobs: 0,
        }
    }
}

impl ViewSettings {
    /// Reject values that would make no frames or nonsense.
    pub fn validate(&self) -> Result<(), ViewError> {
        if !(self.fps.is_finite() && self.fps > 0.0 && self.fps <= 1e7) {
            return Err(ViewError::Usage(format!(
                "--fps: expected frames per simulated second in (0, 1e7], found {}",
                self.fps
            )));
        }
        if !(self.from.is_finite() && self.from >= 0.0) {
            return Err(ViewError::Usage(format!(
                "--from: expected a time ≥ 0 s, found {}",
                self.from
            )));
        }
        if self.to.is_nan() || self.to < self.from {
            return Err(ViewError::Usage(format!(
                "--to: expected a time ≥ --from ({} s), found {}",
                self.from, self.to
            )));
        }
        if let Some((lo, hi)) = self.energy_range {
            if !(lo.is_finite() && hi.is_finite() && lo > 0.0 && hi > lo) {
                return Err(ViewError::Usage(format!(
                    "--ke-range: expected 0 < LOW < HIGH (J), found {lo}:{hi}"
                )));
            }
        }
        Ok(())
    }

    fn scale(&self, scene: &Scene) -> EnergyScale {
        match self.energy_range {
            Some((low, high)) => EnergyScale { low, high },
            None => EnergyScale::for_speed(scene.mass, layout::reference_speed(scene).0),
        }
    }
}

/// What a stream sent, and what it read.
#[derive(Debug, Clone, Default)]
pub struct Report {
    pub sent: Sent,
    pub collisions: u64,
    /// Simulated time of the last event (s).
    pub end: f64,
    /// A damaged recording: where it broke (everything before was streamed).
    pub damage: Option<String>,
    /// The recording has its end-of-run snapshot (replays) / the run completed (live).
    pub complete: bool,
    /// Stopped by the user (Ctrl-C).
    pub interrupted: bool,
    /// Collisions are not in the recording (snapshot-only): frames at the snapshots only.
    pub snapshots_only: bool,
    /// Live runs: what the run measured after its transient, as `vibrobox simulate` prints it
    /// (the core's [`Observer`], on the same event stream).
    pub measured: Option<Measurements>,
    /// Replays: the parts the run was streamed in, side by side (1: one source; 0: live).
    pub parts: usize,
}

/// FNV-1a ([`vibrobox::hash`]) of the parts, each closed by a 0xff byte (which no UTF-8 text
/// holds), so that ("ab", "c") and ("a", "bc") differ.
fn fnv(parts: &[&[u8]]) -> u64 {
    let mut h = vibrobox::hash::Fnv1a::new();
    for p in parts {
        h.write(p);
        h.write_u8(0xff);
    }
    h.finish()
}

/// The recording id of the view of a recording: a hash of its scene, seed and the frame
/// options. A live run recorded to an MCAP file takes the id its replay will have, so that
/// `rerun rrd compare` of the two compares their data, not their identities.
fn replay_id(scene_toml: &str, seed: u64, settings: &ViewSettings) -> String {
    format!(
        "{:016x}",
        fnv(&[
            b"vibrobox-view replay 1",
            scene_toml.as_bytes(),
            &seed.to_le_bytes(),
            &settings.fps.to_bits().to_le_bytes(),
            &settings.from.to_bits().to_le_bytes(),
            &settings.to.to_bits().to_le_bytes(),
            &[settings.collisions as u8],
        ])
    )
}

/// The recording's name in the viewer: the MCAP file's name.
fn recording_name(path: &Path) -> String {
    path.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "recording".into())
}

/// The batcher: one chunk per row, never on a timer, so the `.rrd` does not depend on timing.
fn batcher() -> ChunkBatcherConfig {
    ChunkBatcherConfig {
        flush_tick: std::time::Duration::MAX,
        flush_num_bytes: 0,
        flush_num_rows: 0,
        ..ChunkBatcherConfig::DEFAULT
    }
}

/// Open a Rerun recording stream to `target`, with the blueprint.
pub fn open_stream(
    target: &Target,
    recording_id: &str,
    name: &str,
    spec: &BoxSpec,
    live: bool,
) -> Result<RecordingStream, ViewError> {
    let builder = RecordingStreamBuilder::new(layout::APP_ID)
        .recording_id(recording_id)
        .recording_name(name)
        .batcher_config(batcher());
    let rec = match target {
        Target::Save(p) => {
            if let Some(dir) = p.parent().filter(|d| !d.as_os_str().is_empty()) {
                std::fs::create_dir_all(dir).map_err(|e| {
                    ViewError::Rerun(format!("cannot create {}: {e}", dir.display()))
                })?;
            }
            builder
                .save(p)
                .map_err(|e| ViewError::Rerun(format!("cannot write {}: {e}", p.display())))?
        }
        Target::Spawn => builder.spawn().map_err(|e| {
            ViewError::Rerun(format!(
                "cannot start the Rerun viewer ({e}); install it with \
                 `pip install rerun-sdk==0.36.3` (or `cargo install rerun-cli@0.36.3 --locked`), \
                 or use --save FILE.rrd / --connect URL"
            ))
        })?,
        Target::Connect(url) => builder
            .connect_grpc_opts(url.clone())
            .map_err(|e| ViewError::Rerun(format!("cannot connect to {url}: {e}")))?,
    };
    blueprint::send(&rec, layout::APP_ID, spec, live)?;
    // With an explicit recording id the SDK sends no properties: name the recording here.
    rec.send_recording_name(name)?;
    Ok(rec)
}

fn close(rec: &RecordingStream) -> Result<(), ViewError> {
    rec.flush_blocking()
        .map_err(|e| ViewError::Rerun(format!("flushing the stream: {e}")))?;
    rec.disconnect();
    Ok(())
}

fn spec_of(scene: &Scene) -> BoxSpec {
    BoxSpec {
        geometry: scene.geometry(),
        drive: scene.drive(),
        lid: match scene.walls {
            vibrobox::model::scene::Walls::Vibrated { lid, .. } => Some(lid),
            vibrobox::model::scene::Walls::Periodic { .. } => None,
        },
        block: scene.drive().map_or(scene.sample_interval, |d| d.period()),
        transient: scene.skip,
    }
}

#[allow(clippy::too_many_arguments)] // the stream's inputs, each plain data
fn start(
    target: &Target,
    id: &str,
    name: &str,
    scene: &Scene,
    spec: BoxSpec,
    settings: &ViewSettings,
    live: bool,
) -> Result<Streamer, ViewError> {
    let scale = settings.scale(scene);
    let rec = open_stream(target, id, name, &spec, live)?;
    layout::log_static(
        &rec,
        scene,
        &spec,
        &scale,
        settings.collisions,
        settings.fps,
        name,
    )?;
    // Static rows are chunked on the batcher thread: let them out before the first frame chunk.
    rec.flush_blocking()
        .map_err(|e| ViewError::Rerun(format!("flushing the stream: {e}")))?;
    let opts = FrameOptions {
        fps: settings.fps,
        from: settings.from,
        to: settings.to,
        collisions: settings.collisions,
        scale,
        series_rate: settings.fps.max(stream::SERIES_RATE),
    };
    Ok(Streamer::new(rec, spec, opts, scene.count))
}

/// The scene panel again, now with what the run measured (`measured`, Markdown): at the end
/// of a replay and of a live run alike, so that the two streams match.
fn log_measured(
    streamer: &Streamer,
    scene: &Scene,
    settings: &ViewSettings,
    name: &str,
    measured: &str,
) -> Result<(), ViewError> {
    layout::log_scene_panel(
        streamer.recording(),
        scene,
        &settings.scale(scene),
        settings.fps,
        name,
        Some(measured),
    )
}

/// What the recording at `path` measured, for the scene panel: its `/stats` records and the
/// guard's count from its collisions, in one reading pass (no rebuild: about 0.5 s for a
/// paper-length file); `None` for a periodic box, whose walls there are none to measure, or a
/// file whose records cannot be read (the stream then says why).
fn recorded_measurements(paths: &[PathBuf], scene: &Scene, snapshots_only: bool) -> Option<String> {
    scene.drive()?;
    let m = vibrobox::observe::stats::measure_run_from_stats(paths, None).ok()?;
    let guarded = (!snapshots_only).then_some(m.guarded_collisions);
    Some(layout::measured_markdown(scene, &m, guarded))
}

/// Stream the recording at `path` to `target`.
/// `stop` ends the replay early (Ctrl-C); what was streamed is kept and the stream closed.
pub fn view_recording(
    path: &Path,
    target: &Target,
    settings: &ViewSettings,
    stop: &AtomicBool,
) -> Result<Report, ViewError> {
    view_run(&[path.to_path_buf()], target, settings, stop)
}

/// [`view_recording`] of a run recorded in several files, a recording and its continuations
/// in order (`simulate --continue`), streamed as one run; named after the last file, whose
/// scene is the whole run's.
pub fn view_run(
    paths: &[PathBuf],
    target: &Target,
    settings: &ViewSettings,
    stop: &AtomicBool,
) -> Result<Report, ViewError> {
    settings.validate()?;
    let path = paths
        .last()
        .ok_or_else(|| {
            ViewError::Record(RecordError::NotARecording {
                path: PathBuf::new(),
                why: "no file given".into(),
            })
        })?
        .as_path();
    let reader = Reader::open(path)?;
    let info = reader.info.clone();
    let scene = info.scene().map_err(|source| ViewError::Scene {
        what: format!("{}: recorded scene", path.display()),
        source,
    })?;
    let (geometry, drive) = geometry_of(&info);
    let mut spec = spec_of(&scene);
    // The recording's own geometry wins (it is what the file was made with).
    spec.geometry = geometry;
    spec.drive = drive;
    spec.lid = info.lid;
    let id = replay_id(&info.scene_toml, info.seed, settings);
    let name = recording_name(path);
    let mut streamer = start(target, &id, &name, &scene, spec, settings, false)?;
    drop(reader);
    let end = replay::stream(paths, info.record, &mut streamer, stop, settings.jobs)?;
    // What the recording measured, read once the frames are out (as a live run knows it
    // only at its end: the two log the same rows in the same order).
    if let Some(m) = recorded_measurements(paths, &scene, info.record != RecordMode::All) {
        log_measured(&streamer, &scene, settings, &name, &m)?;
    }
    close(streamer.recording())?;
    Ok(Report {
        sent: streamer.sent(),
        collisions: end.collisions,
        end: end.end,
        damage: end.damage,
        complete: end.complete,
        interrupted: end.interrupted,
        snapshots_only: info.record != RecordMode::All,
        measured: None,
        parts: end.parts,
    })
}

/// Run `scene` and stream it to `target` as it goes; also record it to `mcap` when given
/// (every collision; a snapshot at every `snapshot_every`-th sample, as `simulate` does).
/// `stop` ends the run early (Ctrl-C); what was streamed is kept.
pub fn view_live(
    scene: &Scene,
    target: &Target,
    settings: &ViewSettings,
    mcap: Option<&Path>,
    snapshot_every: u64,
    stop: &AtomicBool,
) -> Result<Report, ViewError> {
    settings.validate()?;
    let spec = spec_of(scene);
    let toml = scene.to_toml();
    // Recorded: the id and name of the recording's replay (the same data, so the same
    // identity). Not recorded: a live id and a name saying so.
    let (id, name) = match mcap {
        Some(p) => (replay_id(&toml, scene.seed, settings), recording_name(p)),
        None => (
            format!(
                "live-{:016x}",
                fnv(&[
                    b"vibrobox-view live 1",
                    toml.as_bytes(),
                    &settings.fps.to_bits().to_le_bytes(),
                    &[settings.collisions as u8],
                ])
            ),
            format!("live run, seed {}", scene.seed),
        ),
    };
    let mut engine = Engine::new(scene).map_err(ViewError::Init)?;
    // The viewer first: a failure to reach it leaves no half-made recording behind.
    let mut streamer = start(target, &id, &name, scene, spec, settings, true)?;
    let recorder = match mcap {
        Some(p) => Some(
            Recorder::create_with(p, scene, RecordMode::All, snapshot_every).map_err(|source| {
                ViewError::Recording {
                    path: p.into(),
                    source: Box::new(source),
                }
            })?,
        ),
        None => None,
    };
    let block = spec.block;
    let (end, collisions, t_end, error, recorded, measured) = {
        let live = live::LiveSink::new(&mut streamer, block, stop);
        let mut sink = Fanout(Fanout(live, Observer::new(scene)), recorder);
        let end = engine.run(scene.duration, &mut sink);
        // The first failure of either sink: the live stream's, then the recorder's.
        let ended = engine.finish(&mut sink);
        let Fanout(Fanout(live, observer), mut recorder) = sink;
        let recorded = recorder.as_mut().map(|r| r.finish());
        let measured = observer.measurements();
        (end, live.collisions, live.end, ended, recorded, measured)
    };
    // The scene panel with what the run measured: read back from its recording when there is
    // one (so the panel is the replay's, digit for digit), else the run's own measurements.
    let panel = match (mcap, &recorded) {
        _ if error.is_err() => None, // the stream failed: reported below
        (Some(p), Some(Ok(_))) => recorded_measurements(&[p.to_path_buf()], scene, false),
        (Some(_), _) => None,
        (None, _) => scene.drive().map(|_| {
            layout::measured_markdown(scene, &measured, Some(measured.guarded_collisions))
        }),
    };
    if let Some(m) = panel {
        log_measured(&streamer, scene, settings, &name, &m)?;
    }
    close(streamer.recording())?;
    // A failed stream is reported as itself; a failed recording below, with its file named.
    if let Err(e) = error {
        if e.inner().is::<ViewError>() {
            return Err(ViewError::Sink(e));
        }
    }
    let end = end.map_err(ViewError::Engine)?;
    if let (Some(Err(source)), Some(p)) = (recorded, mcap) {
        return Err(ViewError::Recording {
            path: p.into(),
            source: Box::new(source),
        });
    }
    Ok(Report {
        sent: streamer.sent(),
        collisions,
        end: t_end,
        damage: None,
        complete: end == RunEnd::Completed,
        interrupted: stop.load(std::sync::atomic::Ordering::Relaxed),
        snapshots_only: false,
        measured: Some(measured),
        parts: 0,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Issue 31, item 10: the scene panel gives what `vibrobox simulate` prints, for a
    /// recording: the transient, P, C_up, C_low and T from `/stats` (the core's estimator,
    /// digit for digit as printed), and the guard's count after the transient from the
    /// collisions (the live run's own count, here 0 < n under a coarse threshold).
    #[test]
    fn the_scene_panel_shows_what_the_recording_measured() {
        let scene = Scene::from_toml_with(
            vibrobox::model::scene::DEFAULT_SCENE_TOML,
            &[
                "particles.layers=1".into(),
                "run.cycles=6".into(),
                "run.skip_cycles=2".into(),
                // A threshold of V/10: many impacts made elastic, so the count is tested.
                "collapse_guard.speed_fraction=0.1".into(),
            ],
        )
        .unwrap();
        let dir = std::env::temp_dir().join(format!("vibrobox-view-panel-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("run.mcap");
        let mut engine = Engine::new(&scene).unwrap();
        let rec = Recorder::create(&path, &scene, RecordMode::All).unwrap();
        let mut sink = vibrobox::sink::Fanout(Observer::new(&scene), rec);
        engine.run(scene.duration, &mut sink).unwrap();
        engine.finish(&mut sink).unwrap();
        sink.1.finish().unwrap();
        let live = sink.0.measurements();
        let text = recorded_measurements(std::slice::from_ref(&path), &scene, false)
            .expect("a vibrated box");
        let m = vibrobox::observe::stats::measure_from_stats(&path, None).unwrap();
        assert!(text.contains(&format!(
            "| pressure on the lid P | {} ± {} N/m |",
            layout::sig(m.pressure_lid, 5),
            layout::sig(m.pressure_lid_err, 2)
        )));
        assert!((m.pressure_lid / live.pressure_lid - 1.0).abs() < 1e-9);
        assert!(text.contains("| lid hits C_up |") && text.contains("| granular temperature T |"));
        assert!(
            text.contains("2 cycles (0.1000 s) left out; 4 cycles measured"),
            "{text}"
        );
        assert!(live.guarded_collisions > 0);
        assert!(
            text.contains(&format!(
                "| impacts the collapse guard made elastic | {} |",
                live.guarded_collisions
            )),
            "{text}"
        );
        std::fs::remove_dir_all(&dir).ok();
    }
}
