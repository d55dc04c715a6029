//! Stage 2: each section of a [`SceneFile`] validated into typed settings, in the order the
//! sections depend on each other (the box needs the particles, the run needs the drive), so
//! that the first fault in a scene is the one reported.

use super::default::{
    defaults, given_or, CLUSTER_GAP_FRACTION, PERIODIC_SAMPLES, PERIODIC_SKIP_TIME,
    PERIODIC_TIME_UNITS, TC_CONTACT_FRACTION,
};
use super::file::{
    BoxFile, BoxKind, DriveFile, GravityFile, GuardFile, GuardRule, Law, ParticlesFile,
    RestitutionFile, RunFile, SceneFile, Switch,
};
use super::{invalid, num, Guard, Placement, Scene, SceneError, Walls, MAX_AREA_FRACTION};
use crate::math::Real;
use crate::model::drive::Drive;
use crate::model::restitution::Restitution;
use std::f64::consts::PI;

/// Most disks a scene may hold.
const MAX_COUNT: u64 = 50_000_000;

/// The range of magnitudes every positive value of a scene must lie in (SI units, or a count
/// of cycles or layers). 10⁻⁴⁰ to 10⁴⁰ holds every physical system from atoms (argon:
/// 6.6·10⁻²⁶ kg, 3.4·10⁻¹⁰ m) to planetary rings, and keeps every product and quotient of a few
/// scene values (an energy N·m·v², a time d/v, a frequency V/4A) inside the range of f64
/// (10⁻³⁰⁸ to 10³⁰⁸), so no derived quantity overflows to inf or underflows to 0.
pub const MAGNITUDE: (Real, Real) = (1e-40, 1e40);

/// Most state samples one run may take. Each sample synchronises every disk and adds its
/// kinetic energy (and, when recording, writes a snapshot), so samples cost time whatever the
/// collisions do; see [`MAX_DISK_SAMPLES`].
pub const MAX_SAMPLES: Real = 1e9;

/// Most samples × disks one run may take: the time budget of the sampling. One disk-sample
/// costs about 5 ns (measured: 2·10⁵ samples of 500 disks in 0.47 s on the 2-core Xeon of
/// `docs/performance/`), so this bound is about eight minutes of sampling alone; the paper's
/// longest run (6400 cycles, 20 samples a cycle, N = 1200) is 1.5·10⁸.
pub const MAX_DISK_SAMPLES: Real = 1e11;

/// Most samples one drive cycle may take (a sample interval at least period / 10⁶).
pub const MAX_SAMPLES_PER_CYCLE: Real = 1e6;

/// Most collisions a run may be estimated to take, N·v·t/d (each disk crossing its diameter
/// once per collision, at the larger of the initial and the piston's speed): about 40 days at
/// 3·10⁶ collisions a second. The estimate is within a factor of a few of the measured count
/// for the paper's scene (2.5·10⁶ against 1.6·10⁶ for 100 cycles) and below it in dense
/// clusters; it exists to refuse scenes that would never end (`init_speed = 1e40`), not to
/// bound real runs, of which the paper's longest is 6·10⁸ by this estimate.
pub const MAX_COLLISIONS_ESTIMATE: Real = 1e13;

fn in_range(v: Real) -> bool {
    v.is_finite() && v >= MAGNITUDE.0 && v <= MAGNITUDE.1
}

fn positive(field: &str, v: Real) -> Result<Real, SceneError> {
    if in_range(v) {
        Ok(v)
    } else {
        Err(invalid(field, "a number in [1e-40, 1e40]", num(v)))
    }
}

fn non_negative(field: &str, v: Real) -> Result<Real, SceneError> {
    if v == 0.0 || in_range(v) {
        Ok(v)
    } else {
        Err(invalid(field, "0 or a number in [1e-40, 1e40]", num(v)))
    }
}

/// A number in [10⁻⁴⁰, 1] (a restitution coefficient).
fn coefficient(field: &str, v: Real) -> Result<Real, SceneError> {
    if v >= MAGNITUDE.0 && v <= 1.0 {
        Ok(v)
    } else {
        Err(invalid(field, "a number in [1e-40, 1]", num(v)))
    }
}

fn one_of<T>(a: (&str, Option<T>), b: (&str, Option<T>), why: &str) -> Result<(), SceneError> {
    if a.1.is_some() && b.1.is_some() {
        return Err(SceneError::Conflict {
            a: a.0.into(),
            b: b.0.into(),
            why: why.into(),
        });
    }
    Ok(())
}

/// Keys that must be absent (`expected` says why), each named with the value found.
fn absent(keys: &[(&str, Option<Real>)], expected: &str) -> Result<(), SceneError> {
    match keys.iter().find_map(|(f, v)| v.map(|v| (f, v))) {
        Some((f, v)) => Err(invalid(f, expected, num(v))),
        None => Ok(()),
    }
}

impl SceneFile {
    /// Validate into a [`Scene`].
    pub fn validate(&self) -> Result<Scene, SceneError> {
        let particles = self.particles.validate()?;
        let gravity = self.gravity.validate()?;
        let (width, count, walls) = self.box_.validate(&particles, &self.drive, gravity)?;
        let diameter = particles.diameter;
        if width < 3.0 * diameter * (1.0 + 1e-6) {
            return Err(invalid(
                "box.width",
                &format!("at least 3 diameters ({} m)", num(3.0 * diameter)),
                num(width),
            ));
        }
        let restitution = self.restitution.validate()?;
        let drive = match walls {
            Walls::Vibrated { drive, .. } => Some(drive),
            Walls::Periodic { .. } => None,
        };
        let time_unit = drive.map_or(diameter / particles.init_speed, |d| d.period());
        let speed_unit = drive.map_or(particles.init_speed, |d| d.top_speed());
        let guard = self
            .collapse_guard
            .validate(&restitution, time_unit, speed_unit, diameter)?;
        let run = self.run.validate(drive, diameter / particles.init_speed)?;
        let scene = Scene {
            seed: given_or(&self.seed, &defaults().seed, "seed"),
            count,
            diameter,
            mass: particles.mass,
            init_speed: particles.init_speed,
            placement: particles.placement,
            width,
            walls,
            restitution,
            guard,
            gravity,
            duration: run.duration,
            skip: run.skip,
            sample_interval: run.sample_interval,
            form: Default::default(),
        };
        // More disks than fit: the tightest the box gets (piston at its top).
        let phi = scene.area_fraction();
        if phi > MAX_AREA_FRACTION {
            let field = if particles.count.is_some() {
                "particles.count"
            } else {
                "particles.layers"
            };
            return Err(invalid(
                field,
                &format!("disks covering at most {MAX_AREA_FRACTION} of the box"),
                format!("{count} disks covering {phi:.3}"),
            ));
        }
        self.run.check_samples(&scene)?;
        check_collisions(&scene, self)?;
        Ok(scene)
    }
}

/// Refuse a run estimated at more than [`MAX_COLLISIONS_ESTIMATE`] collisions
/// ([`Scene::collision_estimate`]), naming the scene value furthest from the paper's (the one
/// that made the estimate large).
fn check_collisions(scene: &Scene, file: &SceneFile) -> Result<(), SceneError> {
    let estimate = scene.collision_estimate();
    if estimate <= MAX_COLLISIONS_ESTIMATE {
        return Ok(());
    }
    let (v, period) = scene
        .drive()
        .map_or((0.0, 1.0), |d| (d.top_speed(), d.period()));
    // The drive key that set a long period: the frequency, or the amplitude or speed (4A/V).
    let period_key = match (file.drive.frequency, scene.drive()) {
        (Some(_), _) => "drive.frequency",
        (None, Some(d)) if d.amplitude / 0.025 > 2.0 / v => "drive.amplitude",
        _ => "drive.velocity",
    };
    // Each factor against the paper's scene (N = 500, init_speed 1 m/s, V = 2 m/s, 100
    // cycles of 0.05 s, d = 2 mm).
    let mut factors = vec![
        ("particles.init_speed", scene.init_speed / 1.0),
        ("drive.velocity", v / 2.0),
        ("gravity.g", scene.free_fall_speed() / 2.0),
        ("particles.diameter", 0.002 / scene.diameter),
        ("particles.count", scene.count as Real / 500.0),
    ];
    match scene.drive() {
        Some(_) if file.run.time.is_none() => {
            factors.push(("run.cycles", scene.duration / period / 100.0));
            factors.push((period_key, period / 0.05));
        }
        _ => factors.push(("run.time", scene.duration / 5.0)),
    }
    let (field, _) = factors
        .iter()
        .fold(factors[0], |a, &b| if b.1 > a.1 { b } else { a });
    Err(invalid(
        field,
        "a run of at most 1e13 collisions by the estimate N·v·t/d (about 40 days of computing)",
        format!(
            "a run of about {:.1e} collisions (N = {}, v = {} m/s, t = {} s, d = {} m)",
            estimate,
            scene.count,
            num(scene.speed_scale()),
            num(scene.duration),
            num(scene.diameter)
        ),
    ))
}

/// `[particles]`, validated except for the count, which needs the box's width.
struct Particles {
    diameter: Real,
    mass: Real,
    init_speed: Real,
    placement: Placement,
    /// `count` as given.
    count: Option<u64>,
    /// `layers` as given or by default (used when `count` is not given).
    layers: Real,
}

impl ParticlesFile {
    fn validate(&self) -> Result<Particles, SceneError> {
        let d = &defaults().particles;
        let diameter = positive(
            "particles.diameter",
            given_or(&self.diameter, &d.diameter, "particles.diameter"),
        )?;
        let mass = positive(
            "particles.mass",
            given_or(&self.mass, &d.mass, "particles.mass"),
        )?;
        let init_speed = positive(
            "particles.init_speed",
            given_or(&self.init_speed, &d.init_speed, "particles.init_speed"),
        )?;
        let placement = given_or(&self.placement, &d.placement, "particles.placement")
            .get("particles.placement")?;
        one_of(
            ("particles.layers", self.layers),
            ("particles.count", self.count.map(|c| c as Real)),
            "give one",
        )?;
        Ok(Particles {
            diameter,
            mass,
            init_speed,
            placement,
            count: self.count,
            layers: given_or(&self.layers, &d.layers, "particles.layers"),
        })
    }
}

impl Particles {
    /// The disk count: as given, or n·L/d for a box `width` wide (n = N·d/L).
    fn count(&self, width: Real) -> Result<usize, SceneError> {
        if let Some(c) = self.count {
            if c == 0 || c > MAX_COUNT {
                return Err(invalid(
                    "particles.count",
                    &format!("an integer in 1..={MAX_COUNT}"),
                    c,
                ));
            }
            Ok(c as usize)
        } else {
            let n = positive("particles.layers", self.layers)?;
            let c = (n * width / self.diameter).round();
            if !(1.0..=MAX_COUNT as Real).contains(&c) {
                return Err(invalid(
                    "particles.layers",
                    &format!("a value giving 1..={MAX_COUNT} disks (N = n·L/d)"),
                    format!(
                        "{}, which gives N = {c:.3e} with box.width L = {} m and particles.diameter d = {} m",
                        num(n),
                        num(width),
                        num(self.diameter)
                    ),
                ));
            }
            Ok(c as usize)
        }
    }

    fn disk_area(&self) -> Real {
        PI * self.diameter * self.diameter / 4.0
    }
}

impl GravityFile {
    fn validate(&self) -> Result<Real, SceneError> {
        let g = given_or(&self.g, &defaults().gravity.g, "gravity.g");
        non_negative("gravity.g", g)
    }
}

impl BoxFile {
    /// The width, the disk count and the walls.
    fn validate(
        &self,
        p: &Particles,
        drive: &DriveFile,
        gravity: Real,
    ) -> Result<(Real, usize, Walls), SceneError> {
        let kind = given_or(&self.kind, &defaults().box_.kind, "box.kind").get("box.kind")?;
        match kind {
            BoxKind::Vibrated => self.vibrated(p, drive),
            BoxKind::Periodic => self.periodic(p, gravity),
        }
    }

    fn vibrated(
        &self,
        p: &Particles,
        drive: &DriveFile,
    ) -> Result<(Real, usize, Walls), SceneError> {
        absent(
            &[
                ("box.height", self.height),
                ("box.area_fraction", self.area_fraction),
            ],
            "no value in a vibrated box (use box.gap or box.lid_height)",
        )?;
        let d = &defaults().box_;
        let width = positive("box.width", given_or(&self.width, &d.width, "box.width"))?;
        let count = p.count(width)?;
        let h0 = count as Real * p.diameter * p.diameter / width;
        one_of(
            ("box.gap", self.gap),
            ("box.lid_height", self.lid_height),
            "the lid height is h = h0 + gap",
        )?;
        let lid = match self.lid_height {
            Some(h) => {
                if !(in_range(h) && h > h0 && h >= p.diameter) {
                    return Err(invalid(
                        "box.lid_height",
                        &format!("h > h0 = n·d = {h0:.6} m and h ≥ d"),
                        num(h),
                    ));
                }
                h
            }
            None => {
                let gap = positive("box.gap", given_or(&self.gap, &d.gap, "box.gap"))?;
                (h0 + gap).max(p.diameter)
            }
        };
        let drive = drive.validate()?;
        Ok((width, count, Walls::Vibrated { lid, drive }))
    }

    fn periodic(&self, p: &Particles, gravity: Real) -> Result<(Real, usize, Walls), SceneError> {
        absent(
            &[("box.gap", self.gap), ("box.lid_height", self.lid_height)],
            "no value in a periodic box (use box.height or box.area_fraction)",
        )?;
        if gravity != 0.0 {
            return Err(invalid(
                "gravity.g",
                "0 in a periodic box (gravity needs walls)",
                num(gravity),
            ));
        }
        let (width, height, count) = self.periodic_size(p)?;
        let margin = 3.0 * p.diameter * (1.0 + 1e-6);
        if width < margin || height < margin {
            // Name the short side (derived from box.area_fraction when not given).
            let field = match (self.width, self.height) {
                (Some(_), Some(_)) if width < margin => "box.width",
                (Some(_), Some(_)) => "box.height",
                (Some(_), None) => "box.width",
                (None, Some(_)) => "box.height",
                (None, None) => "box.area_fraction",
            };
            return Err(invalid(
                field,
                "a periodic box at least 3 diameters wide and high",
                format!("{} × {} m", num(width), num(height)),
            ));
        }
        Ok((width, count, Walls::Periodic { height }))
    }

    /// A periodic box's width, height and disk count, from two of width, height and area
    /// fraction (or the area fraction alone, for a square).
    fn periodic_size(&self, p: &Particles) -> Result<(Real, Real, usize), SceneError> {
        let needs_count = |why: &str| SceneError::Missing {
            field: "particles.count".into(),
            why: why.into(),
        };
        match (self.width, self.height, self.area_fraction) {
            (Some(w), Some(h), None) => {
                let w = positive("box.width", w)?;
                let h = positive("box.height", h)?;
                Ok((w, h, p.count(w)?))
            }
            (w, None, Some(phi)) => {
                let phi = area_fraction(phi)?;
                match w {
                    Some(w) => {
                        let w = positive("box.width", w)?;
                        let c = p.count(w)?;
                        Ok((w, c as Real * p.disk_area() / (phi * w), c))
                    }
                    None => {
                        if p.count.is_none() {
                            return Err(needs_count(
                                "a square periodic box from box.area_fraction needs the disk count",
                            ));
                        }
                        let c = p.count(1.0)?;
                        let side = (c as Real * p.disk_area() / phi).sqrt();
                        Ok((side, side, c))
                    }
                }
            }
            (None, Some(h), Some(phi)) => {
                let h = positive("box.height", h)?;
                if p.count.is_none() {
                    return Err(needs_count("box.height with box.area_fraction needs the disk count"));
                }
                let c = p.count(1.0)?;
                Ok((c as Real * p.disk_area() / (phi * h), h, c))
            }
            (Some(_), Some(_), Some(_)) => Err(SceneError::Conflict {
                a: "box.height".into(),
                b: "box.area_fraction".into(),
                why: "give two of width, height, area_fraction".into(),
            }),
            _ => Err(SceneError::Missing {
                field: "box.area_fraction".into(),
                why: "a periodic box needs two of box.width, box.height, box.area_fraction (or area_fraction alone for a square)".into(),
            }),
        }
    }
}

fn area_fraction(phi: Real) -> Result<Real, SceneError> {
    if phi >= MAGNITUDE.0 && phi <= MAX_AREA_FRACTION {
        Ok(phi)
    } else {
        Err(invalid(
            "box.area_fraction",
            &format!("a number in [1e-40, {MAX_AREA_FRACTION}]"),
            num(phi),
        ))
    }
}

impl DriveFile {
    fn validate(&self) -> Result<Drive, SceneError> {
        let d = &defaults().drive;
        let amplitude = non_negative(
            "drive.amplitude",
            given_or(&self.amplitude, &d.amplitude, "drive.amplitude"),
        )?;
        one_of(
            ("drive.velocity", self.velocity),
            ("drive.frequency", self.frequency),
            "V = 4·A·f",
        )?;
        let frequency = match self.frequency {
            Some(f) => positive("drive.frequency", f)?,
            None => {
                let v = given_or(&self.velocity, &d.velocity, "drive.velocity");
                let v = positive("drive.velocity", v)?;
                if amplitude == 0.0 {
                    return Err(SceneError::Missing {
                        field: "drive.frequency".into(),
                        why: "with drive.amplitude = 0 the velocity cannot set the frequency"
                            .into(),
                    });
                }
                v / (4.0 * amplitude)
            }
        };
        Ok(Drive {
            amplitude,
            frequency,
        })
    }
}

impl RestitutionFile {
    fn validate(&self) -> Result<Restitution, SceneError> {
        let d = &defaults().restitution;
        let law = given_or(&self.law, &d.law, "restitution.law").get("restitution.law")?;
        match law {
            Law::Velocity => {
                absent(
                    &[("restitution.r", self.r)],
                    "no value with law = \"velocity\" (use r0, v0)",
                )?;
                let r0 = given_or(&self.r0, &d.r0, "restitution.r0");
                let r0 = coefficient("restitution.r0", r0)?;
                let v0 = positive(
                    "restitution.v0",
                    given_or(&self.v0, &d.v0, "restitution.v0"),
                )?;
                Ok(Restitution::Velocity { r0, v0 })
            }
            Law::Constant => {
                absent(
                    &[("restitution.r0", self.r0), ("restitution.v0", self.v0)],
                    "no value with law = \"constant\" (use r)",
                )?;
                let r = self.r.ok_or_else(|| SceneError::Missing {
                    field: "restitution.r".into(),
                    why: "law = \"constant\" needs r in (0, 1]".into(),
                })?;
                Ok(Restitution::Constant(coefficient("restitution.r", r)?))
            }
            Law::Elastic => {
                absent(
                    &[
                        ("restitution.r", self.r),
                        ("restitution.r0", self.r0),
                        ("restitution.v0", self.v0),
                    ],
                    "no value with law = \"elastic\"",
                )?;
                Ok(Restitution::Elastic)
            }
        }
    }
}

impl GuardFile {
    /// The guard for `law`. `time_unit` (the drive period, or d / init_speed) scales
    /// `contact_fraction` into t_c, and `speed_unit` (V, or init_speed) scales
    /// `speed_fraction` into the threshold, so that both follow the scene's own scales.
    fn validate(
        &self,
        law: &Restitution,
        time_unit: Real,
        speed_unit: Real,
        diameter: Real,
    ) -> Result<Guard, SceneError> {
        let d = &defaults().collapse_guard;
        let on = match given_or(&self.enabled, &d.enabled, "collapse_guard.enabled") {
            Switch::On => true,
            Switch::Off => false,
            Switch::Auto => law.can_collapse(),
            Switch::Unknown(name) => {
                return Err(invalid(
                    "collapse_guard.enabled",
                    r#"true, false or "auto""#,
                    format!("{name:?}"),
                ))
            }
        };
        one_of(
            ("collapse_guard.contact_time", self.contact_time),
            ("collapse_guard.contact_fraction", self.contact_fraction),
            "t_c = contact_fraction × the scene's time unit",
        )?;
        one_of(
            ("collapse_guard.threshold", self.threshold),
            ("collapse_guard.speed_fraction", self.speed_fraction),
            "threshold = speed_fraction × the scene's speed unit",
        )?;
        let tc_keys = self.contact_time.is_some() || self.contact_fraction.is_some();
        let speed_keys = self.threshold.is_some() || self.speed_fraction.is_some();
        let cluster_keys = self.cluster_gap.is_some();
        // The rule: as given, else the one whose keys are given, else the default.
        let rule = match &self.rule {
            Some(r) => r.get("collapse_guard.rule")?,
            None if tc_keys && !speed_keys && !cluster_keys => GuardRule::Tc,
            None if speed_keys && !tc_keys && !cluster_keys => GuardRule::Speed,
            None if cluster_keys && !tc_keys => GuardRule::Cluster,
            None => given_or(&None, &d.rule, "collapse_guard.rule").get("collapse_guard.rule")?,
        };
        let (wrong, key) = match rule {
            GuardRule::Tc if cluster_keys => (true, "collapse_guard.cluster_gap"),
            GuardRule::Tc => (speed_keys, "collapse_guard.threshold or speed_fraction"),
            GuardRule::Speed if cluster_keys => (true, "collapse_guard.cluster_gap"),
            GuardRule::Speed => (tc_keys, "collapse_guard.contact_time or contact_fraction"),
            GuardRule::Cluster => (tc_keys, "collapse_guard.contact_time or contact_fraction"),
        };
        if wrong {
            return Err(invalid(
                key,
                &format!(
                    "no value with rule = {:?}",
                    format!("{rule:?}").to_lowercase()
                ),
                "a value",
            ));
        }
        // Values given are checked even when the guard is off, so a bad one is never ignored.
        for (key, v) in [
            ("collapse_guard.contact_time", self.contact_time),
            ("collapse_guard.contact_fraction", self.contact_fraction),
            ("collapse_guard.threshold", self.threshold),
            ("collapse_guard.speed_fraction", self.speed_fraction),
        ] {
            if let Some(v) = v {
                positive(key, v)?;
            }
        }
        if let Some(g) = self.cluster_gap {
            if !(g > 0.0 && g <= 0.5) {
                return Err(invalid(
                    "collapse_guard.cluster_gap",
                    "a fraction of the diameter in (0, 0.5]",
                    num(g),
                ));
            }
        }
        if !on {
            return Ok(Guard::Off);
        }
        let scaled = |given: Option<Real>,
                      given_key: &str,
                      fraction: Option<Real>,
                      default: &Option<Real>,
                      key: &str,
                      unit: Real|
         -> Result<Real, SceneError> {
            if let Some(v) = given {
                return positive(given_key, v);
            }
            let k = positive(key, given_or(&fraction, default, key))?;
            let v = k * unit;
            if !(v > 0.0 && v.is_finite()) {
                return Err(invalid(
                    key,
                    &format!(
                        "a fraction whose product with the scene's unit ({}) is positive and \
                         finite (give {given_key} instead)",
                        num(unit)
                    ),
                    num(k),
                ));
            }
            Ok(v)
        };
        let threshold = || {
            scaled(
                self.threshold,
                "collapse_guard.threshold",
                self.speed_fraction,
                &d.speed_fraction,
                "collapse_guard.speed_fraction",
                speed_unit,
            )
        };
        let guard = match rule {
            GuardRule::Tc => Guard::Tc {
                contact_time: scaled(
                    self.contact_time,
                    "collapse_guard.contact_time",
                    self.contact_fraction,
                    &d.contact_fraction.or(Some(TC_CONTACT_FRACTION)),
                    "collapse_guard.contact_fraction",
                    time_unit,
                )?,
            },
            GuardRule::Cluster => Guard::Cluster {
                gap: self.cluster_gap.unwrap_or(CLUSTER_GAP_FRACTION) * diameter,
                threshold: threshold()?,
            },
            GuardRule::Speed => Guard::Speed {
                threshold: threshold()?,
            },
        };
        Ok(guard)
    }
}

/// `[run]`, in seconds.
struct Run {
    duration: Real,
    skip: Real,
    sample_interval: Real,
}

impl RunFile {
    /// The run of a vibrated box (`drive`) or of a periodic one, whose time unit is `unit`.
    fn validate(&self, drive: Option<Drive>, unit: Real) -> Result<Run, SceneError> {
        one_of(
            ("run.cycles", self.cycles),
            ("run.time", self.time),
            "give one duration",
        )?;
        one_of(
            ("run.skip_cycles", self.skip_cycles),
            ("run.skip_time", self.skip_time),
            "give one",
        )?;
        one_of(
            (
                "run.samples_per_cycle",
                self.samples_per_cycle.map(|s| s as Real),
            ),
            ("run.sample_interval", self.sample_interval),
            "give one",
        )?;
        let run = match drive {
            Some(d) => self.vibrated(d.period())?,
            None => self.periodic(unit)?,
        };
        if !(run.duration.is_finite() && run.skip.is_finite()) {
            let field = match (drive, self.time.is_some()) {
                (Some(_), false) => "run.cycles",
                _ => "run.time",
            };
            return Err(invalid(field, "a run of finite length", "an infinite one"));
        }
        if run.skip >= run.duration {
            let run_key = if self.time.is_some() {
                "run.time"
            } else {
                "run.cycles"
            };
            return Err(match drive {
                Some(d) => SceneError::SkipTooLong {
                    field: if self.skip_time.is_some() {
                        "run.skip_time"
                    } else {
                        "run.skip_cycles"
                    }
                    .into(),
                    skip: format!("{} cycles", num(run.skip * d.frequency)),
                    run: format!("{run_key}: {} cycles", num(run.duration * d.frequency)),
                },
                None => SceneError::SkipTooLong {
                    field: "run.skip_time".into(),
                    skip: format!("{} s", num(run.skip)),
                    run: format!("run.time: {} s", num(run.duration)),
                },
            });
        }
        Ok(run)
    }

    /// The sampling's budget ([`MAX_SAMPLES_PER_CYCLE`], [`MAX_SAMPLES`],
    /// [`MAX_DISK_SAMPLES`]), checked before the run starts, so that a scene asking for
    /// 10⁹ samples a cycle is refused instead of running for days.
    fn check_samples(&self, scene: &Scene) -> Result<(), SceneError> {
        let rate_field = if self.sample_interval.is_some() {
            "run.sample_interval"
        } else {
            "run.samples_per_cycle"
        };
        let samples = scene.duration / scene.sample_interval;
        if let Some(d) = scene.drive() {
            let per_cycle = d.period() / scene.sample_interval;
            if per_cycle > MAX_SAMPLES_PER_CYCLE * (1.0 + 1e-9) {
                return Err(invalid(
                    rate_field,
                    "at most 1e6 samples a drive cycle",
                    format!("{} samples a cycle", num(per_cycle)),
                ));
            }
        }
        let disk_samples = samples * scene.count as Real;
        if samples > MAX_SAMPLES || disk_samples > MAX_DISK_SAMPLES {
            let field = match scene.drive() {
                Some(_) if self.time.is_some() => "run.time",
                Some(_) => "run.cycles",
                None if self.sample_interval.is_some() => "run.sample_interval",
                None => "run.time",
            };
            return Err(invalid(
                field,
                "a run of at most 1e9 samples and 1e11 samples × disks (the sampling's time budget; lower the run's length or its sampling rate)",
                format!(
                    "{} samples of {} disks ({} sample-disks)",
                    num(samples),
                    scene.count,
                    num(disk_samples)
                ),
            ));
        }
        Ok(())
    }

    /// Times given in s or in drive cycles of `period`.
    fn vibrated(&self, period: Real) -> Result<Run, SceneError> {
        let d = &defaults().run;
        let duration = match self.time {
            Some(t) => positive("run.time", t)?,
            None => {
                let c = given_or(&self.cycles, &d.cycles, "run.cycles");
                positive("run.cycles", c)? * period
            }
        };
        let skip = match self.skip_time {
            Some(t) => non_negative("run.skip_time", t)?,
            None => {
                let c = given_or(&self.skip_cycles, &d.skip_cycles, "run.skip_cycles");
                non_negative("run.skip_cycles", c)? * period
            }
        };
        let sample_interval = match self.sample_interval {
            Some(dt) => positive("run.sample_interval", dt)?,
            None => {
                let s = given_or(
                    &self.samples_per_cycle,
                    &d.samples_per_cycle,
                    "run.samples_per_cycle",
                );
                if s == 0 {
                    return Err(invalid("run.samples_per_cycle", "an integer ≥ 1", s));
                }
                period / s as Real
            }
        };
        Ok(Run {
            duration,
            skip,
            sample_interval,
        })
    }

    /// Times in s only; by default `PERIODIC_TIME_UNITS` of `unit`, sampled
    /// `PERIODIC_SAMPLES` times.
    fn periodic(&self, unit: Real) -> Result<Run, SceneError> {
        if let Some(c) = self.cycles {
            return Err(invalid(
                "run.cycles",
                "no value in a periodic box (use run.time)",
                c,
            ));
        }
        if let Some(c) = self.skip_cycles {
            return Err(invalid(
                "run.skip_cycles",
                "no value in a periodic box (use run.skip_time)",
                c,
            ));
        }
        if let Some(s) = self.samples_per_cycle {
            return Err(invalid(
                "run.samples_per_cycle",
                "no value in a periodic box (use run.sample_interval)",
                s,
            ));
        }
        let duration = positive("run.time", self.time.unwrap_or(PERIODIC_TIME_UNITS * unit))?;
        let skip = non_negative(
            "run.skip_time",
            self.skip_time.unwrap_or(PERIODIC_SKIP_TIME),
        )?;
        // By default the interval follows the run's length, which is then what is named.
        let sample_interval = positive(
            if self.sample_interval.is_some() {
                "run.sample_interval"
            } else {
                "run.time"
            },
            self.sample_interval.unwrap_or(duration / PERIODIC_SAMPLES),
        )?;
        Ok(Run {
            duration,
            skip,
            sample_interval,
        })
    }
}
