//! Homogeneous cooling of inelastic disks with constant r (`physics-reference.md` §5.5):
//! Haff's law (Haff 1983) T(t) = T0/(1 + t/t0)², t0 = 4/((1 − r²)ω0), and the collision-count
//! form T = T0·exp(−(1 − r²)𝒩/2) (𝒩 = collisions per disk). Both follow from the mean loss
//! (1 − r²)T per collision of a Maxwellian gas; in 2-D the exponent carries 1/d = 1/2.
//!
//! Set-up: a dilute periodic box (φ = 0.1), small enough to stay homogeneous over the run
//! (L ≈ 56 d, well under the shear-instability length for r = 0.95; §5.5 advises small boxes
//! and r ≥ 0.9). The initial state is an *equilibrium* elastic state: the disks first run
//! elastically, which also measures ω0 (the equilibrium collision rate at T0), then the same
//! state restarts (Engine::from_state) with r = 0.95 and no collapse guard. Four seeds are
//! averaged to reduce the O(N^-1/2) fluctuations of the cooling rate.

use vibrobox::engine::NeighbourSearch;
use vibrobox::model::event::{Collision, CollisionKind, Sample};
use vibrobox::{Engine, Flow, Scene, Sink};

const N: usize = 400;
const PHI: f64 = 0.1;
const R: f64 = 0.95;

fn scene(law: &str, time: f64, dt: f64, seed: u64) -> Scene {
    let toml = format!(
        "seed = {seed}\n[particles]\ncount = {N}\ndiameter = 0.002\nmass = 3e-5\ninit_speed = 1.0\n\
         [box]\nkind = \"periodic\"\narea_fraction = {PHI}\n\
         [restitution]\n{law}\n[collapse_guard]\nenabled = false\n\
         [run]\ntime = {time}\nsample_interval = {dt}\n"
    );
    Scene::from_toml(&toml).unwrap()
}

/// Counts disk–disk collisions after `from`.
struct Count {
    from: f64,
    n: u64,
}
impl Sink for Count {
    fn collision(&mut self, c: &Collision) -> Flow {
        if c.kind == CollisionKind::Disk && c.time >= self.from {
            self.n += 1;
        }
        Flow::Continue
    }
}

/// Temperature (mean KE per disk) and the cumulative collision count at every sample.
struct Cooling {
    collisions: u64,
    rows: Vec<(f64, f64, u64)>,
}
impl Sink for Cooling {
    fn collision(&mut self, c: &Collision) -> Flow {
        assert!(!c.guarded);
        assert_eq!(c.restitution, R);
        self.collisions += 1;
        Flow::Continue
    }
    fn sample(&mut self, s: &Sample) -> Flow {
        let t = s.kinetic_energy() / s.state.len() as f64;
        self.rows.push((s.time, t, self.collisions));
        Flow::Continue
    }
}

struct Run {
    omega0: f64,
    t_kin0: f64,
    rows: Vec<(f64, f64, u64)>,
}

fn one_run(seed: u64, t_cool: f64, dt: f64) -> Run {
    // Elastic equilibration: 0.1 s ≈ 19 collisions per disk, then ω0 over 0.4 s more.
    let eq = scene("law = \"elastic\"", 0.5, 0.5, seed);
    let mut e = Engine::new(&eq).unwrap();
    let mut count = Count { from: 0.1, n: 0 };
    e.run(eq.duration, &mut count).unwrap();
    e.finish(&mut ()).expect("the unit sink never fails");
    let omega0 = 2.0 * count.n as f64 / (N as f64 * (eq.duration - 0.1));
    let pos: Vec<_> = e.state().disks.iter().map(|d| d.pos).collect();
    let vel: Vec<_> = e.state().disks.iter().map(|d| d.vel).collect();
    let cool = scene(&format!("law = \"constant\"\nr = {R}"), t_cool, dt, seed);
    assert_eq!((cool.width, cool.walls), (eq.width, eq.walls), "same box");
    let mut c = Engine::from_state(&cool, pos, vel, NeighbourSearch::Cells);
    let mut sink = Cooling {
        collisions: 0,
        rows: vec![],
    };
    c.run(cool.duration, &mut sink).unwrap();
    Run {
        omega0,
        t_kin0: sink.rows[0].1,
        rows: sink.rows,
    }
}

#[test]
fn haff_law_and_collision_count_law() {
    let m: f64 = 3e-5;
    let d: f64 = 0.002;
    // Enskog estimate of ω0 with Henderson's g2 (§5.4) to size the run; measured ω0 is used
    // in the test.
    let g2 = (1.0 - 7.0 * PHI / 16.0) / (1.0 - PHI).powi(2);
    let n_density = 4.0 * PHI / (std::f64::consts::PI * d * d);
    let t_kin = 0.5 * m; // v_rms = 1 m/s
    let omega_enskog = 2.0 * std::f64::consts::PI.sqrt() * n_density * d * g2 * (t_kin / m).sqrt();
    let t0_est = 4.0 / ((1.0 - R * R) * omega_enskog);
    // Cool to t = 2 t0 (T ≈ T0/9, about 45 collisions per disk), 40 samples.
    let t_end = 2.0 * t0_est;
    let dt = t_end / 40.0;
    let seeds = [21u64, 22, 23, 24];
    let runs: Vec<Run> = std::thread::scope(|s| {
        let hs: Vec<_> = seeds
            .chunks(2)
            .map(|ch| {
                s.spawn(move || {
                    ch.iter()
                        .map(|&sd| one_run(sd, t_end, dt))
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        hs.into_iter().flat_map(|h| h.join().unwrap()).collect()
    });
    let k = runs.len() as f64;
    let omega0 = runs.iter().map(|r| r.omega0).sum::<f64>() / k;
    let t0_kin = runs.iter().map(|r| r.t_kin0).sum::<f64>() / k;
    // The measured equilibrium rate agrees with Enskog–Henderson (Henderson's g2 is within
    // 0.1% of the virial series at φ = 0.1, §5.4; 2% leaves room for the sampling noise).
    eprintln!("omega0 measured {omega0:.2} /s, Enskog-Henderson {omega_enskog:.2} /s, T0 = {t0_kin:.4e} J");
    assert!(
        (omega0 / omega_enskog - 1.0).abs() < 0.02,
        "omega0 {omega0} vs Enskog {omega_enskog}"
    );
    let t0 = 4.0 / ((1.0 - R * R) * omega0);
    let mut worst_haff: f64 = 0.0;
    let mut worst_count: f64 = 0.0;
    for (idx, &(t, _, _)) in runs[0].rows.iter().enumerate() {
        let temp = runs.iter().map(|r| r.rows[idx].1).sum::<f64>() / k;
        let coll = runs.iter().map(|r| r.rows[idx].2 as f64).sum::<f64>() / k;
        let per_disk = 2.0 * coll / N as f64;
        let haff = t0_kin / (1.0 + t / t0).powi(2);
        let by_count = t0_kin * (-(1.0 - R * R) * per_disk / 2.0).exp();
        let e_haff = temp / haff - 1.0;
        let e_count = temp / by_count - 1.0;
        if idx % 5 == 0 || idx + 1 == runs[0].rows.len() {
            eprintln!(
                "t/t0 = {:.3}  T/T0 = {:.5}  Haff {:.5} ({:+.4})  collisions/disk {:.2}  exp-law {:.5} ({:+.4})",
                t / t0,
                temp / t0_kin,
                haff / t0_kin,
                e_haff,
                per_disk,
                by_count / t0_kin,
                e_count
            );
        }
        worst_haff = worst_haff.max(e_haff.abs());
        worst_count = worst_count.max(e_count.abs());
    }
    eprintln!("worst deviation: Haff {worst_haff:.4}, exp(-(1-r^2)N/2) {worst_count:.4}");
    // T must have fallen substantially for the test to mean anything.
    let last = runs.iter().map(|r| r.rows.last().unwrap().1).sum::<f64>() / k;
    assert!(last < 0.15 * t0_kin, "T fell only to {} T0", last / t0_kin);
    // Tolerance 3%: Sonine (a2) corrections to the cooling rate are ~0.1% at r = 0.95, the
    // remaining deviation is from velocity correlations and the finite system.
    assert!(worst_haff < 0.03, "Haff's law off by {worst_haff}");
    assert!(worst_count < 0.03, "T(𝒩) law off by {worst_count}");
}
