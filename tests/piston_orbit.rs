//! One disk between the vibrating piston and the fixed lid (a Fermi–Ulam-type map,
//! `physics-reference.md` §5.7): every contact the engine predicts must be the first root of
//! the gap functions found by an independent brute-force search.
//!
//! The piston position is written here from the waveform definition (§2 of the reference and
//! the paper: two joined parabolas, acceleration ±16Af², velocity a triangle wave of amplitude
//! V = 4Af, lowest point −A at phase 0, highest 0 at phase 1/2), not taken from `src/model/drive.rs`.
//!
//! Brute force: from the disk state after its previous event, march along each gap function
//! G(t) (piston: lower edge − piston; lid: lid − upper edge) with steps h chosen so that a
//! root cannot hide between two samples: |G''| ≤ K (K = 16Af² + g for the piston, g for the
//! lid) gives G ≥ (chord) − K h²/8, so both end values above K h²/8 exclude a root; a sign
//! change is then refined by bisection. The earlier of the two roots is the next contact.

use vibrobox::engine::NeighbourSearch;
use vibrobox::math::Vec2;
use vibrobox::model::event::{Collision, CollisionKind};
use vibrobox::{Engine, Flow, RunEnd, Scene, Sink};

const D: f64 = 0.002;

/// Piston position and velocity at time t (independent of src/model/drive.rs).
fn piston(a: f64, f: f64, t: f64) -> (f64, f64) {
    let acc = 16.0 * a * f * f;
    let period = 1.0 / f;
    let tau = t - period * (t * f).floor(); // time since the last lowest point, in [0, T)
    if tau < 0.25 * period {
        (-a + 0.5 * acc * tau * tau, acc * tau)
    } else if tau < 0.75 * period {
        let s = tau - 0.5 * period;
        (-0.5 * acc * s * s, -acc * s)
    } else {
        let s = tau - period;
        (-a + 0.5 * acc * s * s, acc * s)
    }
}

/// First root of `gap` after `t0` (where gap(t0) > 0), before `t_max`, with |gap''| ≤ k.
fn first_root(gap: &dyn Fn(f64) -> f64, k: f64, t0: f64, t_max: f64, h_max: f64) -> Option<f64> {
    let mut t = t0;
    let mut g = gap(t);
    assert!(
        g > 0.0,
        "brute force must start from an open gap ({g:e} at {t0})"
    );
    let mut steps = 0u64;
    while t < t_max {
        let mut h = if k > 0.0 {
            (4.0 * g / k).sqrt().min(h_max)
        } else {
            h_max
        };
        loop {
            steps += 1;
            assert!(steps < 50_000_000, "brute force did not converge");
            let g1 = gap(t + h);
            if g1 <= 0.0 {
                // Bracketed: bisect.
                let (mut a, mut b) = (t, t + h);
                for _ in 0..200 {
                    let m = 0.5 * (a + b);
                    if m <= a || m >= b {
                        break;
                    }
                    if gap(m) > 0.0 {
                        a = m;
                    } else {
                        b = m;
                    }
                }
                return Some(0.5 * (a + b));
            }
            if g1.min(g) > 0.125 * k * h * h {
                t += h;
                g = g1;
                break;
            }
            h *= 0.5;
            if h < 1e-18 {
                // A tangency (double root) of the gap: the disk grazes the wall here.
                return Some(t);
            }
        }
    }
    None
}

/// Checks every collision of a single disk against the brute force.
struct Checker {
    amp: f64,
    freq: f64,
    g: f64,
    lid: f64,
    /// Disk state after its last event: time, y, v_y, and which wall it just left.
    t: f64,
    y: f64,
    vy: f64,
    left: Option<CollisionKind>,
    checked: u64,
    kinds: [u64; 3],
    max_dt: f64,
    max_contact_gap: f64,
    failures: Vec<String>,
}

impl Checker {
    fn new(scene: &Scene, y: f64, vy: f64) -> Checker {
        let drive = scene.drive().unwrap();
        let lid = match scene.walls {
            vibrobox::model::scene::Walls::Vibrated { lid, .. } => lid,
            _ => unreachable!(),
        };
        Checker {
            amp: drive.amplitude,
            freq: drive.frequency,
            g: scene.gravity,
            lid,
            t: 0.0,
            y,
            vy,
            left: None,
            checked: 0,
            kinds: [0; 3],
            max_dt: 0.0,
            max_contact_gap: 0.0,
            failures: vec![],
        }
    }
}

impl Sink for Checker {
    fn collision(&mut self, c: &Collision) -> Flow {
        let (t0, y0, v0, g) = (self.t, self.y, self.vy, self.g);
        let (a, f, lid) = (self.amp, self.freq, self.lid);
        let yc = move |t: f64| {
            let s = t - t0;
            y0 + v0 * s - 0.5 * g * s * s
        };
        let vc = move |t: f64| v0 - g * (t - t0);
        let gap_p = move |t: f64| yc(t) - 0.5 * D - piston(a, f, t).0;
        let gap_l = move |t: f64| lid - (yc(t) + 0.5 * D);
        let kp = 16.0 * a * f * f + g;
        let kl = g;
        let h_max = 1.0 / (400.0 * f);
        let horizon = c.time + 1e-3 / f;
        // Start just after a wall the disk has just left: the gap opens at rate w, and
        // G(s) ≥ w s − K s²/2 > 0 for s < 2w/K, so no root is skipped before s0 = 10⁻³·2w/K.
        let start = |rate: f64, k: f64, just_left: bool| -> f64 {
            if !just_left {
                return t0;
            }
            assert!(rate > 0.0, "disk leaves the wall it hit (rate {rate})");
            let s0 = if k > 0.0 {
                (2e-3 * rate / k).min(h_max)
            } else {
                h_max.min(1e-6)
            };
            t0 + s0
        };
        let wp = vc(t0) - piston(a, f, t0).1;
        let sp = start(wp, kp, self.left == Some(CollisionKind::Piston));
        let sl = start(-vc(t0), kl, self.left == Some(CollisionKind::Lid));
        let rp = if gap_p(sp) > 0.0 {
            first_root(&gap_p, kp, sp, horizon, h_max)
        } else {
            self.failures.push(format!(
                "piston gap not open after leaving at t = {t0}: w = {wp:e}"
            ));
            Some(t0)
        };
        let rl = first_root(&gap_l, kl, sl, horizon, h_max);
        let (t_ref, kind_ref) = match (rp, rl) {
            (Some(p), Some(l)) => {
                if p <= l {
                    (p, CollisionKind::Piston)
                } else {
                    (l, CollisionKind::Lid)
                }
            }
            (Some(p), None) => (p, CollisionKind::Piston),
            (None, Some(l)) => (l, CollisionKind::Lid),
            (None, None) => {
                self.failures.push(format!(
                    "event {} at t = {}: brute force finds no contact",
                    c.index, c.time
                ));
                return Flow::Stop;
            }
        };
        let dt = (c.time - t_ref).abs();
        self.max_dt = self.max_dt.max(dt);
        // Agreement to 1e-10 s (the drive period is 1/f ≥ 0.04 s; a wrong or skipped root is
        // off by ≫ 1e-6 s). Root conditioning: δt ≈ δG/w with δG ~ 1e-17 m.
        if c.kind != kind_ref || dt > 1e-10 {
            self.failures.push(format!(
                "event {}: engine {:?} at {:.15}, brute force {:?} at {:.15} (dt = {dt:e})",
                c.index, c.kind, c.time, kind_ref, t_ref
            ));
        }
        // The engine's contact point lies on the wall (my waveform / the lid).
        let contact_gap = match c.kind {
            CollisionKind::Piston => c.pos_i.y - 0.5 * D - piston(a, f, c.time).0,
            CollisionKind::Lid => lid - c.pos_i.y - 0.5 * D,
            CollisionKind::Disk => f64::NAN,
        };
        self.max_contact_gap = self.max_contact_gap.max(contact_gap.abs());
        // Negated on purpose: a NaN gap is a failure too.
        #[allow(clippy::neg_cmp_op_on_partial_ord)]
        let bad = !(contact_gap.abs() < 1e-12);
        if bad {
            self.failures
                .push(format!("event {}: gap {contact_gap:e} at contact", c.index));
        }
        self.kinds[c.kind as usize] += 1;
        self.checked += 1;
        self.t = c.time;
        self.y = c.pos_i.y;
        self.vy = c.vel_i.y;
        self.left = Some(c.kind);
        if self.failures.len() > 10 {
            Flow::Stop
        } else {
            Flow::Continue
        }
    }
}

fn run_orbit(toml: &str, y0: f64, v0: Vec2, min_events: u64) {
    let scene = Scene::from_toml(toml).unwrap();
    assert_eq!(scene.count, 1);
    let mut e = Engine::from_state(
        &scene,
        vec![Vec2::new(0.5 * scene.width, y0)],
        vec![v0],
        NeighbourSearch::Cells,
    );
    let mut ck = Checker::new(&scene, y0, v0.y);
    let end = e.run(scene.duration, &mut ck).expect("no engine error");
    eprintln!(
        "{} events checked (disk {}, lid {}, piston {}), max |t_engine - t_brute| = {:e} s, max contact gap = {:e} m, guarded = {}",
        ck.checked, ck.kinds[0], ck.kinds[1], ck.kinds[2], ck.max_dt, ck.max_contact_gap, e.stats().guarded
    );
    assert!(
        ck.failures.is_empty(),
        "{} disagreements:\n{}",
        ck.failures.len(),
        ck.failures.join("\n")
    );
    assert_eq!(end, RunEnd::Completed);
    assert!(ck.checked >= min_events, "only {} events", ck.checked);
    assert!(
        ck.kinds[1] > 100 && ck.kinds[2] > 100,
        "both walls visited: {:?}",
        ck.kinds
    );
}

/// The paper's drive (A = 2.5 cm, f = 20 Hz, V = 2 m/s), no gravity, the paper's r(v).
#[test]
fn single_disk_no_gravity_matches_brute_force() {
    let toml = "[particles]\ncount = 1\ndiameter = 0.002\nmass = 3e-5\n\
        [box]\nkind = \"vibrated\"\nwidth = 0.01\nlid_height = 0.02\n\
        [drive]\namplitude = 0.025\nfrequency = 20.0\n\
        [restitution]\nlaw = \"velocity\"\nr0 = 0.95\nv0 = 0.3\n\
        [gravity]\ng = 0.0\n[run]\ntime = 40.0\nsample_interval = 1.0\n";
    run_orbit(toml, 0.01, Vec2::new(0.37, -1.1), 2000);
}

/// With gravity (g = 9.81 m/s², Γ = 16Af²/g ≈ 5) and constant r = 0.9: curved flights, so
/// both gap functions are genuinely quadratic and the disk often meets the rising piston.
#[test]
fn single_disk_with_gravity_matches_brute_force() {
    let toml = "[particles]\ncount = 1\ndiameter = 0.002\nmass = 3e-5\n\
        [box]\nkind = \"vibrated\"\nwidth = 0.01\nlid_height = 0.012\n\
        [drive]\namplitude = 0.005\nfrequency = 25.0\n\
        [restitution]\nlaw = \"constant\"\nr = 0.9\n\
        [gravity]\ng = 9.81\n[run]\ntime = 60.0\nsample_interval = 1.0\n";
    run_orbit(toml, 0.005, Vec2::new(-0.2, 0.3), 2000);
}

/// Gravity again, in a box lower than two diameters (lid 2.5 mm above the piston's top,
/// A = 1 mm, f = 40 Hz, Γ ≈ 2.6), so the cell grid has a single row and no horizontal cell
/// boundary is ever crossed. This isolates the wall predictions from cell crossings. (History:
/// up to commit 661bdad, under gravity a disk that rose through a row boundary and fell back
/// through it with no collision in between ping-ponged between the two rows at one instant —
/// the crossing time was the first root from the disk's local time, already in the past, then
/// clamped to `now` — and `single_disk_with_gravity_matches_brute_force` stalled at
/// t = 0.0499 s; 8d7783c solves crossings from `now`.)
#[test]
fn single_disk_with_gravity_single_row_matches_brute_force() {
    let toml = "[particles]\ncount = 1\ndiameter = 0.002\nmass = 3e-5\n\
        [box]\nkind = \"vibrated\"\nwidth = 0.01\nlid_height = 0.0025\n\
        [drive]\namplitude = 0.001\nfrequency = 40.0\n\
        [restitution]\nlaw = \"constant\"\nr = 0.9\n\
        [gravity]\ng = 9.81\n[run]\ntime = 10.0\nsample_interval = 0.5\n";
    run_orbit(toml, 0.0012, Vec2::new(0.1, 0.2), 2000);
}
