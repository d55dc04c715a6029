//! Elastic hard disks in a periodic box: exact conservation, the collision-virial pressure
//! against Henderson's equation of state, the exact pressure / collision-rate identity, and
//! Maxwellian velocity statistics.
//!
//! References: `physics-reference.md` §5.3 (conservation), §5.4 (virial, Henderson 1975
//! Z = (1 + φ²/8)/(1 − φ)², the identity Z − 1 = (√π/4)·d·ω·√(m/T), ⟨v⁴⟩/⟨v²⟩² = 2 in 2-D).
//!
//! Every quantity is computed here, from the event stream, by the sinks below (not by
//! `src/observe/live.rs`).

use vibrobox::model::event::{Collision, CollisionKind, Sample};
use vibrobox::{Engine, Flow, RunEnd, Scene, Sink};

fn periodic_scene(count: usize, phi: f64, time: f64, skip: f64, dt: f64, seed: u64) -> Scene {
    let toml = format!(
        "seed = {seed}\n\
         [particles]\ncount = {count}\ndiameter = 0.002\nmass = 3e-5\ninit_speed = 1.0\n\
         [box]\nkind = \"periodic\"\narea_fraction = {phi}\n\
         [restitution]\nlaw = \"elastic\"\n\
         [run]\ntime = {time}\nskip_time = {skip}\nsample_interval = {dt}\n"
    );
    Scene::from_toml(&toml).expect("valid periodic scene")
}

fn henderson(phi: f64) -> f64 {
    (1.0 + phi * phi / 8.0) / ((1.0 - phi) * (1.0 - phi))
}

/// Minimum image on one periodic axis (written here, independent of `src/math.rs`).
fn min_image(d: f64, l: f64) -> f64 {
    d - l * (d / l).round()
}

/// Accumulates the collision virial Σ r_ij·Δp_i and the disk–disk collision count after
/// `skip`, in `nblocks` equal time blocks (for a block-average error estimate); checks energy
/// and momentum at every sample.
struct Virial {
    width: f64,
    height: f64,
    skip: f64,
    end: f64,
    nblocks: usize,
    block_virial: Vec<f64>,
    block_count: Vec<u64>,
    sum_gn: f64,
    wall_collisions: u64,
    // Conservation.
    ke0: Option<f64>,
    p0: Option<(f64, f64)>,
    max_rel_ke: f64,
    max_dp: f64,
    // Velocity moments over samples after skip.
    v2_sum: f64,
    v4_sum: f64,
    samples_used: u64,
}

impl Virial {
    fn new(scene: &Scene, nblocks: usize) -> Virial {
        let height = match scene.walls {
            vibrobox::model::scene::Walls::Periodic { height } => height,
            _ => panic!("periodic scene expected"),
        };
        Virial {
            width: scene.width,
            height,
            skip: scene.skip,
            end: scene.duration,
            nblocks,
            block_virial: vec![0.0; nblocks],
            block_count: vec![0; nblocks],
            sum_gn: 0.0,
            wall_collisions: 0,
            ke0: None,
            p0: None,
            max_rel_ke: 0.0,
            max_dp: 0.0,
            v2_sum: 0.0,
            v4_sum: 0.0,
            samples_used: 0,
        }
    }
    fn block(&self, t: f64) -> usize {
        (((t - self.skip) / (self.end - self.skip) * self.nblocks as f64) as usize)
            .min(self.nblocks - 1)
    }
}

impl Sink for Virial {
    fn collision(&mut self, c: &Collision) -> Flow {
        if c.kind != CollisionKind::Disk {
            self.wall_collisions += 1;
            return Flow::Continue;
        }
        if c.time < self.skip {
            return Flow::Continue;
        }
        let rx = min_image(c.pos_i.x - c.pos_j.x, self.width);
        let ry = min_image(c.pos_i.y - c.pos_j.y, self.height);
        let w = rx * c.impulse.x + ry * c.impulse.y;
        let b = self.block(c.time);
        self.block_virial[b] += w;
        self.block_count[b] += 1;
        self.sum_gn += c.impact_speed;
        Flow::Continue
    }
    fn sample(&mut self, s: &Sample) -> Flow {
        let ke = s.kinetic_energy();
        let p = s.state.momentum_at(s.time);
        let ke0 = *self.ke0.get_or_insert(ke);
        let p0 = *self.p0.get_or_insert((p.x, p.y));
        self.max_rel_ke = self.max_rel_ke.max(((ke - ke0) / ke0).abs());
        self.max_dp = self.max_dp.max((p.x - p0.0).abs()).max((p.y - p0.1).abs());
        if s.time >= self.skip {
            let n = s.state.len() as f64;
            let v2: f64 = s
                .state
                .disks
                .iter()
                .map(|d| d.vel.norm_squared())
                .sum::<f64>()
                / n;
            let v4: f64 = s
                .state
                .disks
                .iter()
                .map(|d| d.vel.norm_squared().powi(2))
                .sum::<f64>()
                / n;
            self.v2_sum += v2;
            self.v4_sum += v4 / (v2 * v2);
            self.samples_used += 1;
        }
        Flow::Continue
    }
}

struct Measured {
    z: f64,
    z_err: f64,
    z_from_rate: f64,
    collisions: u64,
    kurtosis: f64,
}

fn measure(phi: f64, count: usize, time: f64, skip: f64, seed: u64) -> Measured {
    let scene = periodic_scene(count, phi, time, skip, (time - skip) / 200.0, seed);
    let mut engine = Engine::new(&scene).unwrap();
    let mut v = Virial::new(&scene, 40);
    let end = engine.run(scene.duration, &mut v).unwrap();
    assert_eq!(end, RunEnd::Completed);
    assert_eq!(v.wall_collisions, 0, "a periodic box has no walls");
    let n = count as f64;
    let m = scene.mass;
    // T = mean kinetic energy per disk; exactly constant for r = 1 (checked below).
    let t_kin = v.ke0.unwrap() / n;
    let tau = scene.duration - scene.skip;
    let total_virial: f64 = v.block_virial.iter().sum();
    let collisions: u64 = v.block_count.iter().sum();
    // P A = N T + (1/(2τ)) Σ r_ij·Δp_i  (2-D collision virial)  ⇒  Z = P A/(N T).
    let z = 1.0 + total_virial / (2.0 * tau * n * t_kin);
    // Block-average standard error of Z.
    let nb = v.nblocks as f64;
    let zb: Vec<f64> = v
        .block_virial
        .iter()
        .map(|w| 1.0 + w / (2.0 * (tau / nb) * n * t_kin))
        .collect();
    let mean = zb.iter().sum::<f64>() / nb;
    let var = zb.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (nb - 1.0);
    let z_err = (var / nb).sqrt();
    // ω = 2 (disk–disk collisions)/(N t) per disk; Z − 1 = (√π/4) d ω √(m/T).
    let omega = 2.0 * collisions as f64 / (n * tau);
    let z_from_rate =
        1.0 + std::f64::consts::PI.sqrt() / 4.0 * scene.diameter * omega * (m / t_kin).sqrt();
    // Conservation on the same run (elastic, no walls): §5.3.
    assert!(
        v.max_rel_ke < 1e-10,
        "kinetic energy drifted by {:e} (relative)",
        v.max_rel_ke
    );
    let p_scale = n * m * scene.init_speed;
    assert!(
        v.max_dp < 1e-10 * p_scale,
        "momentum drifted by {:e} kg m/s",
        v.max_dp
    );
    let kurtosis = v.v4_sum / v.samples_used as f64;
    eprintln!(
        "phi = {phi}: N = {count}, {collisions} disk collisions after skip, Z = {z:.5} ± {z_err:.5} (Henderson {:.5}), \
         Z from rate = {z_from_rate:.5}, <v^4>/<v^2>^2 = {kurtosis:.4}, max |dKE|/KE = {:.2e}",
        henderson(phi),
        v.max_rel_ke
    );
    Measured {
        z,
        z_err,
        z_from_rate,
        collisions,
        kurtosis,
    }
}

/// Henderson (1975) EOS for hard disks, Z_H = (1 + φ²/8)/(1 − φ)², against the collision-virial
/// pressure; physics-reference.md §5.4 puts Henderson within ~0.1% of the Clisby–McCoy virial
/// series at φ ≤ 0.4 (1.5703 at 0.2, 2.8333 at 0.4), so a 0.5% tolerance tests the engine, not
/// the EOS. N = 1000 (finite-N corrections to Z are O(1/N) with a small prefactor); the run
/// gives several million collisions after ~70 collisions per disk of equilibration, and the
/// block-average standard error is asserted to be below a fifth of the tolerance.
fn check_henderson(phi: f64, time: f64, skip: f64, seed: u64) {
    let m = measure(phi, 1000, time, skip, seed);
    let zh = henderson(phi);
    let tol = 0.005 * zh;
    assert!(
        m.collisions > 2_000_000,
        "too few collisions for the statistics: {}",
        m.collisions
    );
    assert!(
        m.z_err < tol / 5.0,
        "statistical error {} not well below the tolerance {}",
        m.z_err,
        tol
    );
    assert!(
        (m.z - zh).abs() < tol,
        "phi = {phi}: Z = {} vs Henderson {zh} (tolerance {tol})",
        m.z
    );
    // The exact identity Z − 1 = (√π/4)·d·ω·√(m/T) (Enskog form of the virial, exact with the
    // true contact value; §5.4). Both sides from the same collisions: 0.5% of Z − 1.
    let rel = (m.z_from_rate - 1.0) / (m.z - 1.0) - 1.0;
    assert!(
        rel.abs() < 0.005,
        "phi = {phi}: (Z-1) from rate / (Z-1) from virial - 1 = {rel}"
    );
    // Maxwellian: ⟨v⁴⟩/⟨v²⟩² = 2 in 2-D (§5.4), 2% (microcanonical correction ~1/N).
    assert!(
        (m.kurtosis - 2.0).abs() < 0.04,
        "phi = {phi}: <v^4>/<v^2>^2 = {}",
        m.kurtosis
    );
}

#[test]
fn henderson_eos_phi_0_2() {
    // ω ≈ 455 /s per disk at φ = 0.2: 12.35 s after skip ≈ 2.8e6 collisions.
    check_henderson(0.2, 12.5, 0.15, 11);
}

#[test]
fn henderson_eos_phi_0_4() {
    // ω ≈ 1460 /s per disk at φ = 0.4: 4 s ≈ 2.9e6 collisions.
    check_henderson(0.4, 4.05, 0.05, 12);
}

/// §5.3: elastic disks in a periodic box conserve kinetic energy and momentum, to round-off,
/// over more than 10⁶ collisions. Each collision changes the pair energy by a few ulps, so a
/// random walk over 10⁶ collisions stays near 10⁻¹³; 10⁻¹⁰ leaves a margin and still catches
/// any systematic error (a 10⁻¹⁶ bias per collision would reach 10⁻¹⁰).
#[test]
fn elastic_conservation_over_a_million_collisions() {
    let scene = periodic_scene(1000, 0.3, 2.6, 0.0, 0.01, 5);
    let mut engine = Engine::new(&scene).unwrap();
    let mut v = Virial::new(&scene, 1);
    engine.run(scene.duration, &mut v).unwrap();
    let collisions = engine.stats().collisions[0];
    assert!(collisions >= 1_000_000, "only {collisions} collisions");
    let n = scene.count as f64;
    assert!(v.max_rel_ke < 1e-10, "KE drift {:e}", v.max_rel_ke);
    assert!(
        v.max_dp < 1e-10 * n * scene.mass * scene.init_speed,
        "momentum drift {:e}",
        v.max_dp
    );
    eprintln!(
        "{collisions} collisions: max |dKE|/KE = {:.2e}, max |dP| = {:.2e} kg m/s",
        v.max_rel_ke, v.max_dp
    );
}

/// §5.4, walls at equilibrium: for an elastic flat wall the mean impulse per wall collision is
/// ΔI = √(2π m T) exactly (the flux-weighted normal speed has density ∝ v·exp(−m v²/2T), so
/// ⟨2 m v⟩ = 2m·√(πT/2m)), whatever the density. Elastic disks between a resting piston
/// (A = 0) and the lid, T = KE/N (constant). About 40 000 wall collisions after 0.5 s of
/// equilibration: the relative standard error is ≈ 0.52/√40000 ≈ 0.3%; tolerance 1.5%.
#[test]
fn wall_impulse_equals_sqrt_2_pi_m_t() {
    let toml = "seed = 8\n[particles]\ncount = 200\ndiameter = 0.002\nmass = 3e-5\ninit_speed = 1.0\n\
                [box]\nkind = \"vibrated\"\nwidth = 0.1\ngap = 0.015\n[drive]\namplitude = 0.0\nfrequency = 10.0\n\
                [restitution]\nlaw = \"elastic\"\n[run]\ntime = 8.0\nskip_time = 0.5\nsample_interval = 1.0\n";
    let scene = Scene::from_toml(toml).unwrap();
    struct Walls {
        skip: f64,
        impulse: [f64; 2],
        count: [u64; 2],
    }
    impl Sink for Walls {
        fn collision(&mut self, c: &Collision) -> Flow {
            if c.time >= self.skip && c.kind != CollisionKind::Disk {
                let k = (c.kind == CollisionKind::Piston) as usize;
                self.impulse[k] += c.impulse.y.abs();
                self.count[k] += 1;
            }
            Flow::Continue
        }
    }
    let mut e = Engine::new(&scene).unwrap();
    let mut w = Walls {
        skip: scene.skip,
        impulse: [0.0; 2],
        count: [0; 2],
    };
    e.run(scene.duration, &mut w).unwrap();
    let t_kin = e.state().kinetic_energy_at(e.now()) / scene.count as f64;
    let expected = (2.0 * std::f64::consts::PI * scene.mass * t_kin).sqrt();
    for (k, name) in ["lid", "piston"].iter().enumerate() {
        let mean = w.impulse[k] / w.count[k] as f64;
        eprintln!(
            "{name}: {} collisions, mean impulse / sqrt(2 pi m T) = {:.4}",
            w.count[k],
            mean / expected
        );
        assert!(w.count[k] > 15_000);
        assert!(
            (mean / expected - 1.0).abs() < 0.015,
            "{name}: mean impulse {mean} vs sqrt(2 pi m T) = {expected}"
        );
    }
}
