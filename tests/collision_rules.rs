//! Collision rules and event prediction.
//!
//! References: `physics-reference.md` §5.2 (smooth equal disks: v_i' = v_i − ½(1 + r)g_n n̂,
//! momentum exact, tangential relative velocity unchanged, normal relative velocity −r·g_n,
//! energy loss (m/4)(1 − r²)g_n²), §6 item 3 (lid impulse m(1 + r)v), the paper's Eq. (1)
//! for r(v), and §2 for the piston waveform. Prediction properties: a predicted contact is at
//! distance d (relative 1e-9), never before the pair's later local time ("now"), and no
//! earlier contact exists (Bannerman, Lue & Woodcock 2014: the first root of the gap).

use proptest::prelude::*;
use vibrobox::engine::{predict_disk_disk, predict_disk_lid, predict_disk_piston, NeighbourSearch};
use vibrobox::math::{first_contact, Vec2};
use vibrobox::model::drive::Drive;
use vibrobox::model::event::{Collision, CollisionKind};
use vibrobox::model::state::{Disk, Geometry, State};
use vibrobox::{Engine, Flow, Scene, Sink};

const D: f64 = 0.002;
const M: f64 = 3e-5;

/// Two disks in a square periodic box of side ≈ 25 d, with the given restitution section.
fn pair_scene(restitution: &str) -> Scene {
    let toml = format!(
        "[particles]\ncount = 2\ndiameter = {D}\nmass = {M}\n\
         [box]\nkind = \"periodic\"\narea_fraction = 0.01\n\
         [restitution]\n{restitution}\n[collapse_guard]\nenabled = false\n[run]\ntime = 1.0\n"
    );
    Scene::from_toml(&toml).unwrap()
}

/// The paper's Eq. (1), written out independently of `src/model/restitution.rs`.
fn paper_r(v: f64, r0: f64, v0: f64) -> f64 {
    if v <= v0 {
        1.0 - (1.0 - r0) * (v / v0).powf(0.2)
    } else {
        r0 * (v / v0).powf(-0.25)
    }
}

/// Keeps the first `limit` collisions, then stops the run.
struct First {
    limit: usize,
    got: Vec<Collision>,
}
impl Sink for First {
    fn collision(&mut self, c: &Collision) -> Flow {
        self.got.push(*c);
        if self.got.len() >= self.limit {
            Flow::Stop
        } else {
            Flow::Continue
        }
    }
}

fn min_image(d: f64, l: f64) -> f64 {
    d - l * (d / l).round()
}

/// Run a two-disk engine from the given state to its first collision and check every rule of
/// §5.2 against the pre-collision velocities (free flight, g = 0, so they are the initial
/// ones). `r_expected` maps the impact speed to the coefficient the law should give.
fn check_binary(
    scene: &Scene,
    pos: [Vec2; 2],
    vel: [Vec2; 2],
    r_expected: impl Fn(f64) -> f64,
) -> Collision {
    let mut e = Engine::from_state(scene, pos.to_vec(), vel.to_vec(), NeighbourSearch::AllPairs);
    let mut s = First {
        limit: 1,
        got: vec![],
    };
    e.run(scene.duration, &mut s).unwrap();
    let c = *s.got.first().expect("the pair collides");
    assert_eq!(c.kind, CollisionKind::Disk);
    let (i, j) = (c.i as usize, c.j as usize);
    let height = match scene.walls {
        vibrobox::model::scene::Walls::Periodic { height } => height,
        _ => unreachable!(),
    };
    let rij = Vec2::new(
        min_image(c.pos_i.x - c.pos_j.x, scene.width),
        min_image(c.pos_i.y - c.pos_j.y, height),
    );
    // Contact at distance d.
    assert!(
        (rij.norm() / D - 1.0).abs() < 1e-9,
        "contact distance {} vs d = {D}",
        rij.norm()
    );
    // Positions at contact follow from free flight from t = 0.
    for (k, p) in [(i, c.pos_i), (j, c.pos_j)] {
        let q = pos[k] + vel[k] * c.time;
        assert!(
            min_image(q.x - p.x, scene.width).abs() < 1e-15
                && min_image(q.y - p.y, height).abs() < 1e-15
        );
    }
    let n = rij / rij.norm();
    let (vi, vj) = (vel[i], vel[j]);
    let g = vi - vj;
    let gn = g.dot(&n);
    assert!(gn < 0.0, "approaching at contact");
    let r = r_expected(-gn);
    let scale = vi.norm() + vj.norm();
    assert!(
        (c.impact_speed + gn).abs() < 1e-12 * scale,
        "impact speed {} vs |g_n| = {}",
        c.impact_speed,
        -gn
    );
    assert!(
        (c.restitution - r).abs() < 1e-12,
        "r = {} vs expected {r}",
        c.restitution
    );
    // Momentum: exact up to round-off.
    let dp = (c.vel_i + c.vel_j) - (vi + vj);
    assert!(dp.norm() < 1e-15 * scale, "momentum changed by {dp:?}");
    // Normal relative velocity → −r g_n; tangential unchanged.
    let g2 = c.vel_i - c.vel_j;
    assert!(
        (g2.dot(&n) + r * gn).abs() < 1e-12 * scale,
        "g_n' = {} vs −r g_n = {}",
        g2.dot(&n),
        -r * gn
    );
    let t = Vec2::new(-n.y, n.x);
    assert!(
        (g2.dot(&t) - g.dot(&t)).abs() < 1e-12 * scale,
        "tangential relative velocity changed"
    );
    // Energy loss (m/4)(1 − r²) g_n², also the reported delta_ke.
    let ke_before = 0.5 * M * (vi.norm_squared() + vj.norm_squared());
    let ke_after = 0.5 * M * (c.vel_i.norm_squared() + c.vel_j.norm_squared());
    let loss = 0.25 * M * (1.0 - r * r) * gn * gn;
    let tol = 1e-12 * ke_before;
    assert!(
        ((ke_before - ke_after) - loss).abs() < tol,
        "loss {} vs (m/4)(1-r^2)g_n^2 = {loss}",
        ke_before - ke_after
    );
    assert!(
        (c.delta_ke + loss).abs() < tol,
        "delta_ke {} vs -{loss}",
        c.delta_ke
    );
    // Impulse on i.
    let imp = (c.vel_i - vi) * M;
    assert!((c.impulse - imp).norm() < 1e-12 * M * scale);
    c
}

#[test]
fn binary_collision_constant_r() {
    let s = pair_scene("law = \"constant\"\nr = 0.7");
    let c = check_binary(
        &s,
        [Vec2::new(0.010, 0.010), Vec2::new(0.0155, 0.0108)],
        [Vec2::new(0.9, 0.1), Vec2::new(-0.4, -0.2)],
        |_| 0.7,
    );
    // An oblique (not head-on) impact (impact parameter ≈ 0.23 d), so the tangential check is
    // not trivial: |g_n| ≈ 0.97 |g|.
    let g = (Vec2::new(0.9, 0.1) - Vec2::new(-0.4, -0.2)).norm();
    assert!(c.impact_speed < 0.99 * g && c.impact_speed > 0.9 * g);
}

#[test]
fn binary_collision_elastic_conserves_energy() {
    let s = pair_scene("law = \"elastic\"");
    let c = check_binary(
        &s,
        [Vec2::new(0.010, 0.010), Vec2::new(0.0150, 0.0115)],
        [Vec2::new(0.3, 0.7), Vec2::new(-0.6, 0.1)],
        |_| 1.0,
    );
    assert_eq!(
        c.delta_ke, 0.0,
        "r = 1: no loss (exactly, since 1 − r² = 0)"
    );
}

#[test]
fn binary_collision_paper_law_both_branches() {
    // Eq. (1) of the paper; impact speeds below and above v0 = 0.3 m/s.
    let s = pair_scene("law = \"velocity\"\nr0 = 0.95\nv0 = 0.3");
    for (vi, vj) in [
        (Vec2::new(0.1, 0.0), Vec2::new(-0.05, 0.01)),
        (Vec2::new(1.5, 0.2), Vec2::new(-1.0, 0.0)),
    ] {
        let c = check_binary(
            &s,
            [Vec2::new(0.010, 0.010), Vec2::new(0.016, 0.0103)],
            [vi, vj],
            |v| paper_r(v, 0.95, 0.3),
        );
        assert!(c.restitution < 1.0);
    }
}

/// Vibrated scene with one disk (lid at 1 cm above the piston's top, piston 2.5 mm p-p at 20 Hz).
fn one_disk_vibrated(restitution: &str, extra: &str) -> Scene {
    let toml = format!(
        "[particles]\ncount = 1\ndiameter = {D}\nmass = {M}\n\
         [box]\nkind = \"vibrated\"\nwidth = 0.01\nlid_height = 0.01\n\
         [drive]\namplitude = 0.0025\nfrequency = 20.0\n\
         [restitution]\n{restitution}\n[collapse_guard]\nenabled = false\n{extra}\n[run]\ntime = 1.0\n"
    );
    Scene::from_toml(&toml).unwrap()
}

#[test]
fn lid_impulse_is_m_one_plus_r_v() {
    // §6 item 3: a disk hitting the fixed lid at normal speed v gets the impulse m(1 + r)v
    // downwards, leaves at −r v, and keeps its horizontal velocity.
    let r = 0.8;
    let s = one_disk_vibrated(&format!("law = \"constant\"\nr = {r}"), "");
    let (v, vx) = (0.7, 0.3);
    let mut e = Engine::from_state(
        &s,
        vec![Vec2::new(0.005, 0.008)],
        vec![Vec2::new(vx, v)],
        NeighbourSearch::Cells,
    );
    let mut sink = First {
        limit: 1,
        got: vec![],
    };
    e.run(1.0, &mut sink).unwrap();
    let c = sink.got[0];
    assert_eq!(c.kind, CollisionKind::Lid);
    assert!(
        (c.time - (0.01 - 0.001 - 0.008) / v).abs() < 1e-15,
        "contact when the top edge reaches the lid"
    );
    assert!((c.pos_i.y + 0.5 * D - 0.01).abs() < 1e-15);
    assert!(
        (c.impulse.y + M * (1.0 + r) * v).abs() < 1e-15 * M * v,
        "impulse {} vs -m(1+r)v",
        c.impulse.y
    );
    assert_eq!(c.impulse.x, 0.0);
    assert!((c.vel_i.y + r * v).abs() < 1e-15 && c.vel_i.x == vx);
    assert!((c.delta_ke + 0.5 * M * (1.0 - r * r) * v * v).abs() < 1e-15 * M);
}

/// Piston position and velocity from the waveform definition (§2): acceleration ±16Af²,
/// lowest −A at phase 0, highest 0 at phase 1/2. Independent of `src/model/drive.rs`.
fn piston(a: f64, f: f64, t: f64) -> (f64, f64) {
    let acc = 16.0 * a * f * f;
    let period = 1.0 / f;
    let tau = t - period * (t * f).floor(); // time since the last lowest point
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

#[test]
fn piston_rule_is_v_wall_plus_r_w() {
    // Infinite-mass wall moving at v_p: the normal relative velocity w = v_p − v_y reverses to
    // r·w, so v_y' = v_p + r·w (the moving-wall form of §5.2).
    let r = 0.6;
    let s = one_disk_vibrated(&format!("law = \"constant\"\nr = {r}"), "");
    let vy0 = -0.8;
    let mut e = Engine::from_state(
        &s,
        vec![Vec2::new(0.005, 0.0)],
        vec![Vec2::new(0.1, vy0)],
        NeighbourSearch::Cells,
    );
    let mut sink = First {
        limit: 1,
        got: vec![],
    };
    e.run(1.0, &mut sink).unwrap();
    let c = sink.got[0];
    assert_eq!(c.kind, CollisionKind::Piston);
    let (yp, vp) = piston(0.0025, 20.0, c.time);
    assert!(
        (c.pos_i.y - 0.5 * D - yp).abs() < 1e-14,
        "contact: lower edge on the piston"
    );
    assert!((c.pos_j.y - yp).abs() < 1e-14 && (c.vel_j.y - vp).abs() < 1e-12);
    let w = vp - vy0;
    assert!((c.impact_speed - w).abs() < 1e-12);
    assert!(
        (c.vel_i.y - (vp + r * w)).abs() < 1e-12,
        "v' = {} vs v_p + r w = {}",
        c.vel_i.y,
        vp + r * w
    );
    let dke = 0.5 * M * (c.vel_i.y * c.vel_i.y - vy0 * vy0);
    assert!((c.delta_ke - dke).abs() < 1e-12 * M);
}

// ---------------------------------------------------------------------------------------------
// Property tests.

fn geometry(width: f64, g: f64) -> Geometry {
    Geometry {
        width,
        periodic_height: Some(width),
        diameter: D,
        mass: M,
        gravity: g,
    }
}

/// Closest approach of a pair in its current image, over s ≥ 0 of straight-line relative motion.
fn closest_approach(r: Vec2, v: Vec2) -> f64 {
    let vv = v.norm_squared();
    if vv == 0.0 {
        return r.norm();
    }
    let s = (-r.dot(&v) / vv).max(0.0);
    (r + v * s).norm()
}

proptest! {
    // A fixed seed (the same cases on every machine and run), no regression files, and room
    // for the piston case's assumptions, which reject about a third of its draws: with the
    // default limit of 1024 rejects a run with an unlucky random seed aborted (CI, 2026-12-23).
    #![proptest_config(ProptestConfig {
        cases: 2000,
        max_global_rejects: 20_000,
        rng_seed: proptest::test_runner::RngSeed::Fixed(0x5eed_2026),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    /// predict_disk_disk: contact at distance d (relative 1e-9), not before the later local
    /// time, and no prediction only when the pair misses in the current image.
    #[test]
    fn disk_disk_prediction(
        xi in 0.0f64..0.05, yi in 0.0f64..0.05,
        dx in -0.02f64..0.02, dy in -0.02f64..0.02,
        vix in -2.0f64..2.0, viy in -2.0f64..2.0, vjx in -2.0f64..2.0, vjy in -2.0f64..2.0,
        ti in 0.0f64..0.01, tj in 0.0f64..0.01,
        grav in prop::bool::ANY,
    ) {
        let g = if grav { 9.81 } else { 0.0 };
        let width = 0.1;
        let geo = geometry(width, g);
        let pi = Vec2::new(xi, yi);
        let pj = Vec2::new(xi + dx, yi + dy);
        let mut state = State::new(geo, &[pi, pj], &[Vec2::new(vix, viy), Vec2::new(vjx, vjy)], 0.0);
        state.disks[0].t = ti;
        state.disks[1].t = tj;
        let now = ti.max(tj);
        // Both disks at `now`; they must not overlap there (a valid state).
        let (ai, ui) = state.at(0, now);
        let (aj, uj) = state.at(1, now);
        let r = ai - aj;
        prop_assume!(r.norm() > D * (1.0 + 1e-6));
        let di = state.disks[0];
        match predict_disk_disk(&state, D * D, &di, 1, now) {
            Some(t) => {
                prop_assert!(t >= now, "predicted {t} before now {now}");
                let (bi, _) = state.at(0, t);
                let (bj, _) = state.at(1, t);
                // Minimum image at contact: the prediction may meet a periodic copy.
                let sep = geo.separation(bi, bj);
                prop_assert!((sep.norm() / D - 1.0).abs() < 1e-9, "distance {} at contact", sep.norm());
                // It is the first contact: the relative motion is linear (same gravity), so
                // the pair is approaching at t.
                prop_assert!(sep.dot(&(ui - uj)) <= 1e-12 * sep.norm() * (ui - uj).norm());
            }
            None => {
                prop_assert!(closest_approach(r, ui - uj) >= D * (1.0 - 1e-9),
                    "no prediction but closest approach {} < d", closest_approach(r, ui - uj));
            }
        }
    }

    /// predict_disk_lid: top edge on the lid at the predicted time, not before the disk's local
    /// time, moving up into the lid; `None` only if the disk never reaches it.
    #[test]
    fn disk_lid_prediction(y in 0.0f64..0.008, vy in -3.0f64..3.0, t0 in 0.0f64..1.0, grav in prop::bool::ANY) {
        let g = if grav { 9.81 } else { 0.0 };
        let lid = 0.01;
        let di = Disk { pos: Vec2::new(0.0, y), vel: Vec2::new(0.2, vy), t: t0 };
        match predict_disk_lid(&di, g, lid, D) {
            Some(t) => {
                prop_assert!(t >= t0);
                let s = t - t0;
                let top = y + vy * s - 0.5 * g * s * s + 0.5 * D;
                prop_assert!((top - lid).abs() < 1e-9 * lid, "top edge {top} vs lid {lid}");
                prop_assert!(vy - g * s >= 0.0);
            }
            None => {
                // Apex of the top edge below the lid (or moving down for ever with g = 0).
                let apex = if vy <= 0.0 { y } else if g == 0.0 { f64::INFINITY } else { y + vy * vy / (2.0 * g) };
                prop_assert!(apex + 0.5 * D <= lid * (1.0 + 1e-12), "missed a lid contact (apex {apex})");
            }
        }
    }

    /// predict_disk_piston: the lower edge is on the piston (my waveform) at the predicted time,
    /// not before `now`, approaching it, and the gap is positive at 4000 earlier instants.
    #[test]
    fn disk_piston_prediction(
        gap in 1e-6f64..0.02, vy in -3.0f64..3.0, t0 in 0.0f64..0.2, wait in 0.0f64..0.02,
        amp in 0.0005f64..0.03, f in 5.0f64..60.0, grav in prop::bool::ANY,
    ) {
        let g = if grav { 9.81 } else { 0.0 };
        let drive = Drive { amplitude: amp, frequency: f };
        let (yp0, _) = piston(amp, f, t0);
        let y = yp0 + gap + 0.5 * D;
        let di = Disk { pos: Vec2::new(0.0, y), vel: Vec2::new(0.0, vy), t: t0 };
        let lower = |t: f64| { let s = t - t0; y + vy * s - 0.5 * g * s * s - 0.5 * D };
        // `now` after the local time, with the disk still above the piston then.
        let now = t0 + wait;
        prop_assume!(lower(now) - piston(amp, f, now).0 > 0.0);
        // No earlier root at a coarse level either (otherwise `now` is past a contact).
        prop_assume!((0..=200).all(|k| { let t = t0 + wait * k as f64 / 200.0; lower(t) > piston(amp, f, t).0 }));
        match predict_disk_piston(&di, g, &drive, D, now, f64::INFINITY) {
            Some((t, false)) => {
                prop_assert!(t >= now, "predicted {t} before now {now}");
                let (yp, vp) = piston(amp, f, t);
                prop_assert!((lower(t) - yp).abs() < 1e-9 * amp, "gap {} at predicted contact", lower(t) - yp);
                prop_assert!(vy - g * (t - t0) - vp <= 1e-9, "not approaching at contact");
                for k in 0..4000 {
                    let tk = now + (t - now) * k as f64 / 4000.0;
                    prop_assert!(lower(tk) - piston(amp, f, tk).0 > -1e-12 * amp, "earlier contact near {tk}");
                }
            }
            Some((_, true)) => {} // asked to look again later: allowed
            None => {
                // Only a disk that never comes down again (g = 0, not falling).
                prop_assert!(g == 0.0 && vy >= 0.0, "missed a piston contact");
            }
        }
    }

    /// first_contact: the first s ≥ 0 where c0 + c1 s + c2 s² reaches 0 from above.
    #[test]
    fn first_contact_root(c0 in 1e-12f64..1.0, c1 in -10.0f64..10.0, c2 in -10.0f64..10.0) {
        let f = |s: f64| c0 + c1 * s + c2 * s * s;
        match first_contact(c0, c1, c2) {
            Some(s) => {
                prop_assert!(s >= 0.0);
                let scale = c0.abs() + (c1 * s).abs() + (c2 * s * s).abs();
                prop_assert!(f(s).abs() <= 1e-12 * scale, "f({s}) = {}", f(s));
                prop_assert!(c1 + 2.0 * c2 * s <= 1e-9 * (c1.abs() + (c2 * s).abs()), "increasing at the root");
                for k in 0..200 {
                    let sk = s * k as f64 / 200.0;
                    prop_assert!(f(sk) >= -1e-12 * scale, "earlier root near {sk}");
                }
            }
            None => {
                // Never reaches zero: convex with no real root or no decreasing branch, or linear
                // non-decreasing.
                let disc = c1 * c1 - 4.0 * c2 * c0;
                prop_assert!(c2 >= 0.0 && (c1 >= 0.0 || disc < 0.0), "missed root: {c0} {c1} {c2}");
            }
        }
    }

    /// Resolution of random approaching pairs with random constant r: every rule of §5.2.
    #[test]
    fn disk_disk_resolution(
        theta in 0.0f64..std::f64::consts::TAU, dist in 1.05f64..3.0, u in 0.05f64..2.0,
        w in -0.3f64..0.3, cx in -1.0f64..1.0, cy in -1.0f64..1.0, r in 0.05f64..1.0,
    ) {
        let scene = pair_scene(&format!("law = \"constant\"\nr = {r}"));
        let e = Vec2::new(theta.cos(), theta.sin());
        let perp = Vec2::new(-e.y, e.x);
        let pi = Vec2::new(0.5 * scene.width, 0.5 * scene.width);
        let pj = pi + e * (dist * D);
        // Relative velocity of i towards j, with a small transverse part (impact parameter < d).
        let g = e * u + perp * (w * u);
        prop_assume!(closest_approach(pi - pj, g) < 0.99 * D);
        let cm = Vec2::new(cx, cy);
        check_binary(&scene, [pi, pj], [cm + g * 0.5, cm - g * 0.5], |_| r);
    }
}
