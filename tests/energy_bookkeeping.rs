//! Exact balance identities of a vibrated run (`physics-reference.md` §5.3):
//! 1. KE(t) − KE(0) = Σ piston ΔKE − Σ losses (disk–disk and lid), to round-off, with g = 0;
//! 2. Σ m v_x is conserved (frictionless walls with normals along y, periodic x);
//! 3. vertical momentum balance: P_y(t) − P_y(0) = Σ wall impulses (disk–disk pairs cancel);
//! 4. r = 1 with the piston at rest conserves KE.
//!
//! The sink tracks every disk's velocity from the t = 0 sample through the collision stream
//! and recomputes each collision's energy change itself (§5.2: disk–disk loss
//! (m/4)(1 − r²)g_n²; walls ½m(v'² − v²)), so the identities are not a restatement of the
//! engine's own `delta_ke` field (which is checked against the recomputation too). It also
//! checks the restitution law (paper Eq. 1) and the TC guard rule (Luding & McNamara 1998, §4 of
//! the reference: elastic when a participant collided less than t_c before).

use vibrobox::math::Vec2;
use vibrobox::model::event::{Collision, CollisionKind, Sample, WALL};
use vibrobox::{Engine, Flow, RunEnd, Scene, Sink};

fn paper_r(v: f64, r0: f64, v0: f64) -> f64 {
    if v <= v0 {
        1.0 - (1.0 - r0) * (v / v0).powf(0.2)
    } else {
        r0 * (v / v0).powf(-0.25)
    }
}

struct Books {
    m: f64,
    width: f64,
    tc: Option<f64>,
    /// The speed rule's threshold (m/s; 0 when off).
    threshold: f64,
    law: Option<(f64, f64)>,
    vel: Vec<Vec2>,
    last: Vec<f64>,
    ke0: f64,
    p0: Vec2,
    injected: f64,
    injected_abs: f64,
    lost: f64,
    wall_impulse_y: f64,
    // Worst residuals.
    worst_energy: f64,
    worst_px: f64,
    worst_py: f64,
    worst_event: f64,
    worst_law: f64,
    guard_mismatch: u64,
    guarded: u64,
    counts: [u64; 3],
    samples: u64,
}

impl Books {
    fn new(scene: &Scene) -> Books {
        use vibrobox::model::scene::Guard;
        let (tc, threshold) = match scene.guard {
            Guard::Tc { contact_time } => (Some(contact_time), 0.0),
            Guard::Speed { threshold } => (None, threshold),
            Guard::Off => (None, 0.0),
            // Its test needs every disk's position at each impact; the engine's unit test
            // checks it on an exact three-disk line.
            Guard::Cluster { .. } => panic!("the books do not model the cluster rule"),
        };
        let law = match scene.restitution {
            vibrobox::model::restitution::Restitution::Velocity { r0, v0 } => Some((r0, v0)),
            _ => None,
        };
        Books {
            m: scene.mass,
            width: scene.width,
            tc,
            threshold,
            law,
            vel: vec![],
            last: vec![f64::NEG_INFINITY; scene.count],
            ke0: 0.0,
            p0: Vec2::zeros(),
            injected: 0.0,
            injected_abs: 0.0,
            lost: 0.0,
            wall_impulse_y: 0.0,
            worst_energy: 0.0,
            worst_px: 0.0,
            worst_py: 0.0,
            worst_event: 0.0,
            worst_law: 0.0,
            guard_mismatch: 0,
            guarded: 0,
            counts: [0; 3],
            samples: 0,
        }
    }
    fn ke(&self, v: Vec2) -> f64 {
        0.5 * self.m * v.norm_squared()
    }
}

impl Sink for Books {
    fn collision(&mut self, c: &Collision) -> Flow {
        let (i, t) = (c.i as usize, c.time);
        self.counts[c.kind as usize] += 1;
        let vi = self.vel[i];
        let scale = self.ke(vi).max(1e-30);
        // TC guard: elastic exactly when a participant collided less than t_c ago; speed
        // guard: exactly when the impact is slower than the threshold.
        let recent = |k: usize| self.tc.is_some_and(|tc| t - self.last[k] < tc);
        let expect_guard =
            recent(i) || (c.j != WALL && recent(c.j as usize)) || c.impact_speed < self.threshold;
        if expect_guard != c.guarded {
            self.guard_mismatch += 1;
        }
        self.guarded += c.guarded as u64;
        if let Some((r0, v0)) = self.law {
            let r = if c.guarded {
                1.0
            } else {
                paper_r(c.impact_speed, r0, v0)
            };
            self.worst_law = self.worst_law.max((c.restitution - r).abs());
        }
        let r = c.restitution;
        let de = match c.kind {
            CollisionKind::Disk => {
                let j = c.j as usize;
                let vj = self.vel[j];
                let mut d = c.pos_i - c.pos_j;
                d.x -= self.width * (d.x / self.width).round();
                let n = d / d.norm();
                let gn = (vi - vj).dot(&n);
                let loss = 0.25 * self.m * (1.0 - r * r) * gn * gn;
                let de = self.ke(c.vel_i) + self.ke(c.vel_j) - self.ke(vi) - self.ke(vj);
                let sc = scale + self.ke(vj);
                self.worst_event = self.worst_event.max((de + loss).abs() / sc);
                // Pair momentum.
                let dp = (c.vel_i + c.vel_j - vi - vj).norm() * self.m;
                self.worst_event = self
                    .worst_event
                    .max(dp / (self.m * (vi.norm() + vj.norm())));
                self.vel[j] = c.vel_j;
                self.last[j] = t;
                self.lost += loss;
                -loss
            }
            CollisionKind::Lid | CollisionKind::Piston => {
                // Horizontal velocity untouched by a wall.
                self.worst_event = self.worst_event.max((c.vel_i.x - vi.x).abs() / vi.norm());
                let de = self.ke(c.vel_i) - self.ke(vi);
                self.wall_impulse_y += self.m * (c.vel_i.y - vi.y);
                if c.kind == CollisionKind::Lid {
                    self.lost -= de;
                } else {
                    self.injected += de;
                    self.injected_abs += de.abs();
                }
                de
            }
        };
        // The engine's own delta_ke agrees with the recomputation.
        self.worst_event = self
            .worst_event
            .max((c.delta_ke - de).abs() / scale.max(de.abs()));
        self.vel[i] = c.vel_i;
        self.last[i] = t;
        Flow::Continue
    }
    fn sample(&mut self, s: &Sample) -> Flow {
        self.samples += 1;
        let ke = s.kinetic_energy();
        let p = s.state.momentum_at(s.time);
        if self.vel.is_empty() {
            assert_eq!(s.time, 0.0, "the first sample is at t = 0");
            self.vel = s.state.disks.iter().map(|d| d.vel).collect();
            self.ke0 = ke;
            self.p0 = p;
            return Flow::Continue;
        }
        // Velocities reconstructed from the stream match the engine's (g = 0: constant in flight).
        for (k, d) in s.state.disks.iter().enumerate() {
            assert_eq!(
                d.vel, self.vel[k],
                "disk {k}: velocity at t = {} differs from the stream's",
                s.time
            );
        }
        let scale = self.injected_abs.max(self.ke0);
        self.worst_energy = self
            .worst_energy
            .max(((ke - self.ke0) - (self.injected - self.lost)).abs() / scale);
        let pscale = self.m
            * self.vel.len() as f64
            * (2.0 * self.ke0 / (self.m * self.vel.len() as f64)).sqrt();
        self.worst_px = self.worst_px.max((p.x - self.p0.x).abs() / pscale);
        self.worst_py = self
            .worst_py
            .max(((p.y - self.p0.y) - self.wall_impulse_y).abs() / pscale);
        Flow::Continue
    }
}

fn vibrated(extra_sections: &str, count: usize, cycles: f64) -> Scene {
    let toml = format!(
        "seed = 7\n[particles]\ncount = {count}\ndiameter = 0.002\nmass = 3e-5\ninit_speed = 1.0\n\
         [box]\nkind = \"vibrated\"\nwidth = 0.1\ngap = 0.015\n{extra_sections}\n\
         [run]\ncycles = {cycles}\nskip_cycles = 0\nsamples_per_cycle = 10\n"
    );
    Scene::from_toml(&toml).unwrap()
}

fn run_books(scene: &Scene) -> (Books, Engine) {
    let mut e = Engine::new(scene).unwrap();
    let mut b = Books::new(scene);
    assert_eq!(e.run(scene.duration, &mut b).unwrap(), RunEnd::Completed);
    (b, e)
}

/// The paper's drive and r(v) (A = 2.5 cm, V = 2 m/s, r0 = 0.95, v0 = 0.3 m/s, t_c = 10⁻⁵ s),
/// N = 200 in a 10 cm box (n = 4 layers), 100 cycles. Tolerances: energy identity 10⁻⁹ of the
/// energy injected (§5.3 #2, "to round-off"), per-event recomputation 10⁻¹⁰, momenta 10⁻¹⁰ of
/// N·m·v_rms.
#[test]
fn vibrated_energy_and_momentum_bookkeeping() {
    let scene = vibrated(
        "[drive]\namplitude = 0.025\nvelocity = 2.0\n[restitution]\nlaw = \"velocity\"\nr0 = 0.95\nv0 = 0.3\n\
         [collapse_guard]\nenabled = true\ncontact_time = 1e-5\n",
        200,
        100.0,
    );
    let (b, e) = run_books(&scene);
    eprintln!(
        "collisions {:?} (guarded {}), injected {:.4e} J (sum |dKE| {:.4e}), lost {:.4e} J, KE0 {:.4e} J; \
         worst: energy {:.2e}, event {:.2e}, law {:.2e}, px {:.2e}, py {:.2e}",
        b.counts, b.guarded, b.injected, b.injected_abs, b.lost, b.ke0, b.worst_energy, b.worst_event, b.worst_law, b.worst_px, b.worst_py
    );
    assert_eq!(e.stats().collisions, b.counts);
    assert!(
        b.counts.iter().all(|&c| c > 1000),
        "every kind of collision occurs: {:?}",
        b.counts
    );
    assert!(b.injected_abs > 10.0 * b.ke0, "the piston did real work");
    assert!(
        b.worst_energy < 1e-9,
        "energy identity off by {:e} of the injected energy",
        b.worst_energy
    );
    assert!(
        b.worst_event < 1e-10,
        "a collision's energy/momentum off by {:e}",
        b.worst_event
    );
    assert!(
        b.worst_law < 1e-12,
        "restitution differs from Eq. (1) by {:e}",
        b.worst_law
    );
    assert_eq!(
        b.guard_mismatch, 0,
        "TC guard applied where it should not be (or missed)"
    );
    assert!(
        b.worst_px < 1e-10,
        "horizontal momentum drifted by {:e}",
        b.worst_px
    );
    assert!(
        b.worst_py < 1e-10,
        "vertical momentum balance off by {:e}",
        b.worst_py
    );
}

/// Constant r = 0.95 with the default guard (the speed rule at 1e-4·V): every impact slower
/// than the threshold, and only those, is elastic; the energy identity and momenta hold as
/// with r(v). A dense 100-cycle run at n = 8 meets the threshold (a disk carried by the piston).
#[test]
fn constant_r_speed_guard_bookkeeping() {
    let scene = vibrated(
        "[drive]\namplitude = 0.025\nvelocity = 2.0\n[restitution]\nlaw = \"constant\"\nr = 0.95\n",
        400,
        100.0,
    );
    assert!(matches!(
        scene.guard,
        vibrobox::model::scene::Guard::Speed { .. }
    ));
    let (b, e) = run_books(&scene);
    eprintln!(
        "collisions {:?} (guarded {}), worst: energy {:.2e}, event {:.2e}, px {:.2e}, py {:.2e}",
        b.counts, b.guarded, b.worst_energy, b.worst_event, b.worst_px, b.worst_py
    );
    assert_eq!(e.stats().collisions, b.counts);
    assert_eq!(
        b.guard_mismatch, 0,
        "speed guard applied where it should not be (or missed)"
    );
    assert!(b.worst_energy < 1e-9, "{:e}", b.worst_energy);
    assert!(b.worst_event < 1e-10, "{:e}", b.worst_event);
    assert!(b.worst_px < 1e-10 && b.worst_py < 1e-10);
}

/// §5.3 #4: r = 1 and a piston at rest (A = 0, f = 10 Hz): KE constant to round-off
/// (10⁻¹² relative over ~10⁵ collisions) and the piston injects nothing.
#[test]
fn elastic_static_piston_conserves_energy() {
    let scene = vibrated(
        "[drive]\namplitude = 0.0\nfrequency = 10.0\n[restitution]\nlaw = \"elastic\"\n",
        200,
        15.0,
    );
    let (b, e) = run_books(&scene);
    let total: u64 = b.counts.iter().sum();
    eprintln!(
        "static piston: {:?} collisions, worst energy {:.2e}, injected {:e}",
        b.counts, b.worst_energy, b.injected_abs
    );
    assert!(total > 100_000, "{total} collisions");
    assert!(b.counts[2] > 1000);
    assert_eq!(b.injected_abs, 0.0, "a resting elastic wall does no work");
    assert_eq!(b.lost, 0.0);
    let ke = e.state().kinetic_energy_at(e.now());
    assert!(
        ((ke - b.ke0) / b.ke0).abs() < 1e-12,
        "KE changed by {:e}",
        (ke - b.ke0) / b.ke0
    );
    assert!(b.worst_energy < 1e-12);
    assert!(b.worst_px < 1e-10);
}
