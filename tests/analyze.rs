//! Replay analysis: the same numbers as the live run, and phase-resolved energies from the exact
//! state at those instants.

use vibrobox::engine::Engine;
use vibrobox::model::scene::{Scene, DEFAULT_SCENE_TOML};
use vibrobox::observe::profiles::{analyze, AnalyzeOptions};
use vibrobox::observe::Observer;
use vibrobox::record::{RecordMode, Recorder};
use vibrobox::sink::Fanout;

/// The paper's scene with 200 disks, 8 cycles, the first 2 the transient.
fn small_scene() -> Scene {
    Scene::from_toml_with(
        DEFAULT_SCENE_TOML,
        &[
            "particles.count=200".into(),
            "run.cycles=8".into(),
            "run.skip_cycles=2".into(),
        ],
    )
    .unwrap()
}

fn recorded(
    name: &str,
    every: u64,
) -> (Scene, std::path::PathBuf, vibrobox::observe::Measurements) {
    let scene = small_scene();
    let dir = std::env::temp_dir().join(format!("vibrobox-analyze-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    let mut engine = Engine::new(&scene).unwrap();
    let rec = Recorder::create_with(&path, &scene, RecordMode::All, every).unwrap();
    let mut sink = Fanout(Observer::new(&scene), rec);
    engine.run(scene.duration, &mut sink).unwrap();
    engine
        .finish(&mut sink)
        .expect("the sink reports no failure");
    sink.1.finish().unwrap();
    (scene, path, sink.0.measurements())
}

/// `analyze` reports the live run's numbers bit for bit (same observer, same stream), with
/// dense or sparse snapshots.
#[test]
fn analyze_equals_the_live_run_bit_for_bit() {
    for every in [1, 20] {
        let (_, path, live) = recorded(&format!("live-{every}.mcap"), every);
        let r = analyze(&path, &AnalyzeOptions::default()).unwrap();
        assert_eq!(r.measured, live, "snapshot_every = {every}");
        assert!(r.replay.mismatches.is_empty());
        // The impact-speed histograms hold every measured collision once, by kind.
        let h = r.impacts.as_ref().expect("a full recording has impacts");
        let n = |c: &[u64]| c.iter().sum::<u64>();
        let m = &r.measured.collisions;
        assert_eq!(
            (n(&h.lid), n(&h.piston), n(&h.disk), n(&h.arrival)),
            (m.disk_lid, m.disk_piston, m.disk_disk, m.disk_piston)
        );
    }
}

/// Kinetic energy against phase is computed from the exact state at each phase of each measured
/// cycle: it equals the engine's own state there (reference: an engine run stopped at exactly
/// those instants), averaged over the same cycles, to 1e-12 relative.
#[test]
fn kinetic_energy_against_phase_uses_the_exact_state_at_each_phase() {
    let (scene, path, _) = recorded("phase.mcap", 20);
    let opts = AnalyzeOptions {
        phase_bins: 10,
        profile_phases: vec![0.3],
        ..Default::default()
    };
    let r = analyze(&path, &opts).unwrap();
    let f = scene.drive().unwrap().frequency;
    let mut engine = Engine::new(&scene).unwrap();
    let mut sums = [0.0; 10];
    let mut times: Vec<(f64, usize)> = (2..8)
        .flat_map(|c| (0..10).map(move |k| ((c as f64 + k as f64 / 10.0) / f, k)))
        .collect();
    times.sort_by(|a, b| a.0.total_cmp(&b.0));
    for (t, k) in times {
        engine.run(t, &mut ()).unwrap();
        sums[k] += engine.state().kinetic_energy_at(t);
    }
    for (k, &sum) in sums.iter().enumerate() {
        let want = sum / 6.0;
        let got = r.kinetic_vs_phase[k];
        assert!(
            (got / want - 1.0).abs() < 1e-12,
            "phase {}: {got} vs {want}",
            k as f64 / 10.0
        );
    }
    // Every phase has a block-average error, positive and well below the value.
    for (k, e) in r.kinetic_vs_phase_err.iter().enumerate() {
        assert!(
            e.is_finite() && *e > 0.0 && *e < 0.5 * r.kinetic_vs_phase[k],
            "phase {k}: error {e}"
        );
    }
    // The strip shares of the profile add up to the total kinetic energy at that phase.
    let p = &r.profiles[0];
    assert_eq!(p.instants, 6);
    let total: f64 = p.kinetic.iter().sum();
    let want = r.kinetic_vs_phase[3];
    assert!(
        (total / want - 1.0).abs() < 1e-9,
        "profile sums to {total}, KE(0.3) = {want}"
    );
    let density: f64 = p.density.iter().sum();
    assert!((density - scene.count as f64).abs() < 1e-9);
}

/// Elastic disks in a periodic box: the temperature the replay computes from the snapshots
/// equals the conserved energy per disk (init_speed = 1 m/s, so E/N = m/2 exactly up to
/// round-off; reference: energy conservation), to 1e-12.
#[test]
fn periodic_elastic_temperature_from_snapshots_is_the_conserved_energy() {
    let scene = Scene::from_toml(
        "seed = 9\n[particles]\ncount = 300\ninit_speed = 1.0\n[box]\nkind = \"periodic\"\narea_fraction = 0.3\n\
         [restitution]\nlaw = \"elastic\"\n[run]\ntime = 0.2\nskip_time = 0.02\nsample_interval = 0.002\n",
    )
    .unwrap();
    let dir = std::env::temp_dir().join(format!("vibrobox-analyze-p-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("elastic.mcap");
    let mut engine = Engine::new(&scene).unwrap();
    let mut rec = Recorder::create(&path, &scene, RecordMode::All).unwrap();
    engine.run(scene.duration, &mut rec).unwrap();
    engine
        .finish(&mut rec)
        .expect("the sink reports no failure");
    rec.finish().unwrap();
    let mut obs = Observer::new(&scene);
    let r = vibrobox::record::replay(&path, &mut obs).unwrap();
    assert!(r.collisions > 20_000, "{} collisions", r.collisions);
    let m = obs.measurements();
    let want = 0.5 * scene.mass * 1.0;
    assert!(
        (m.temperature / want - 1.0).abs() < 1e-12,
        "T = {} vs E/N = {want}",
        m.temperature
    );
    assert!(m.samples >= 80);
}

/// Momentum balance from a recording: over 60 measured cycles the lid and piston pressures agree
/// within three combined standard errors (no gravity: what the piston gives, the lid receives).
#[test]
fn lid_and_piston_pressures_agree_within_their_error_bars() {
    let scene = Scene::from_toml_with(
        DEFAULT_SCENE_TOML,
        &[
            "particles.count=300".into(),
            "run.cycles=70".into(),
            "run.skip_cycles=10".into(),
        ],
    )
    .unwrap();
    let dir = std::env::temp_dir().join(format!("vibrobox-analyze-m-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("balance.mcap");
    let mut engine = Engine::new(&scene).unwrap();
    let mut rec = Recorder::create_with(&path, &scene, RecordMode::All, 20).unwrap();
    engine.run(scene.duration, &mut rec).unwrap();
    engine
        .finish(&mut rec)
        .expect("the sink reports no failure");
    rec.finish().unwrap();
    let r = analyze(&path, &AnalyzeOptions::default()).unwrap();
    let m = &r.measured;
    let err = (m.pressure_lid_err.powi(2) + m.pressure_piston_err.powi(2)).sqrt();
    assert!(
        err > 0.0 && err < 0.05 * m.pressure_lid,
        "error bar {err} for P = {}",
        m.pressure_lid
    );
    assert!(
        (m.pressure_lid - m.pressure_piston).abs() < 3.0 * err,
        "P_lid {} vs P_piston {} ± {err}",
        m.pressure_lid,
        m.pressure_piston
    );
    // ΔI = P·L / C_up.
    assert!((m.mean_impulse_lid / (m.pressure_lid * scene.width / m.rate_lid) - 1.0).abs() < 1e-12);
}

/// Issue 31, item 5: `analyze` refused a `--record snapshots` file ("needs every collision")
/// although every sample is stored. It now gives the wall quantities from `/stats` (the live
/// run's to 1e-9 relative: the per-cycle records are the run's own sums) and the kinetic
/// energy and profiles at the phases the stored samples hold (the full recording's, from the
/// same run and seed, to 1e-9: a stored sample's instant k·Δt and the full analysis' probe
/// (c + φ)/f can differ by an ulp), leaves out the rest and says which.
#[test]
fn a_snapshots_only_recording_is_analysed_as_far_as_its_samples_go() {
    let scene = small_scene();
    let dir = std::env::temp_dir().join(format!("vibrobox-analyze-snap-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let full = dir.join("full.mcap");
    let snap = dir.join("snap.mcap");
    for (path, mode, every) in [
        (&full, RecordMode::All, 0),
        (&snap, RecordMode::Snapshots, 4),
    ] {
        let mut engine = Engine::new(&scene).unwrap();
        let rec = Recorder::create_with(path, &scene, mode, every).unwrap();
        let mut sink = Fanout(Observer::new(&scene), rec);
        engine.run(scene.duration, &mut sink).unwrap();
        engine.finish(&mut sink).unwrap();
        sink.1.finish().unwrap();
    }
    // 20 samples a cycle, every 4th stored: phases 0, 0.2, 0.4, 0.6, 0.8; profiles asked at
    // 0.4 (held) and 0.3 (not).
    let opts = AnalyzeOptions {
        phase_bins: 10,
        profile_phases: vec![0.3, 0.4],
        ..Default::default()
    };
    let a = analyze(&full, &opts).unwrap();
    let b = analyze(&snap, &opts).unwrap();
    let close = |x: f64, y: f64| (x - y).abs() <= 1e-9 * x.abs().max(y.abs());
    for (x, y, what) in [
        (a.measured.pressure_lid, b.measured.pressure_lid, "P_lid"),
        (
            a.measured.pressure_piston,
            b.measured.pressure_piston,
            "P_piston",
        ),
        (a.measured.rate_lid, b.measured.rate_lid, "C_up"),
        (a.measured.rate_piston, b.measured.rate_piston, "C_low"),
        (a.measured.temperature, b.measured.temperature, "T"),
    ] {
        assert!(close(x, y), "{what}: {x} against {y}");
    }
    assert_eq!(b.phase, vec![0.0, 0.2, 0.4, 0.6, 0.8]);
    for (k, &p) in b.phase.iter().enumerate() {
        let j = a.phase.iter().position(|&q| q == p).unwrap();
        assert!(
            close(a.kinetic_vs_phase[j], b.kinetic_vs_phase[k]),
            "φ = {p}"
        );
    }
    assert_eq!(b.profiles.len(), 1);
    let (pa, pb) = (&a.profiles[1], &b.profiles[0]);
    assert_eq!((pa.phase, pb.phase), (0.4, 0.4));
    for (x, y) in pa.kinetic.iter().zip(&pb.kinetic) {
        assert!(close(*x, *y), "profile at 0.4: {x} against {y}");
    }
    assert!(a.notes.is_empty());
    let note = b.notes.join(" ");
    assert!(
        note.contains("at phase 0, 0.2, 0.4, 0.6, 0.8") && note.contains("no profile at φ = 0.3"),
        "{note}"
    );
    std::fs::remove_dir_all(&dir).ok();
}
