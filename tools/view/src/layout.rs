//! What the viewer shows and where: entity paths, the static entities (walls, periodic edges,
//! colour legend, series styles, the scene as a text document) and the blueprint.

use crate::colour::{self, EnergyScale};
use crate::error::ViewError;
use crate::stream::BoxSpec;
use rerun::components::Radius;
use rerun::{
    Color, LineStrips2D, Points2D, RecordingStream, SeriesLines, TextDocument, Transform3D,
};
use vibrobox::model::event::CollisionKind;
use vibrobox::model::restitution::Restitution;
use vibrobox::model::scene::{Guard, Scene, Walls};

/// The simulated-time timeline (a duration timeline, seconds).
pub const SIM_TIME: &str = "sim_time";
/// The drive-cycle timeline (sequence): ⌊t·f⌋, or ⌊t/Δt⌋ in periodic boxes.
pub const CYCLE: &str = "cycle";
/// Application id of every recording the tool writes.
pub const APP_ID: &str = "vibrobox";

/// Entity paths.
pub mod paths {
    /// The 2-D view's origin.
    pub const WORLD: &str = "world";
    /// The box frame: a static transform mirrors y, since Rerun's 2-D views draw +y downwards.
    pub const BOX: &str = "world/box";
    pub const DISKS: &str = "world/box/disks";
    pub const LID: &str = "world/box/lid";
    pub const PISTON: &str = "world/box/piston";
    pub const EDGES: &str = "world/box/periodic_edges";
    pub const LEGEND: &str = "world/box/legend";
    pub const MARKERS_DISK: &str = "world/box/collisions/disk_disk";
    pub const MARKERS_LID: &str = "world/box/collisions/disk_lid";
    pub const MARKERS_PISTON: &str = "world/box/collisions/disk_piston";
    pub const KINETIC: &str = "plots/kinetic_energy";
    pub const PRESSURE: &str = "plots/pressure";
    pub const PRESSURE_LID: &str = "plots/pressure/lid";
    pub const PRESSURE_PISTON: &str = "plots/pressure/piston";
    pub const RATE: &str = "plots/rate";
    pub const RATE_LID: &str = "plots/rate/lid";
    pub const RATE_PISTON: &str = "plots/rate/piston";
    pub const ENERGY: &str = "plots/energy";
    pub const ENERGY_INJECTED: &str = "plots/energy/injected";
    pub const ENERGY_DISSIPATED: &str = "plots/energy/dissipated";
    pub const PHASE: &str = "plots/phase";
    pub const SCENE: &str = "scene";
}

pub fn marker_path(kind: CollisionKind) -> &'static str {
    match kind {
        CollisionKind::Disk => paths::MARKERS_DISK,
        CollisionKind::Lid => paths::MARKERS_LID,
        CollisionKind::Piston => paths::MARKERS_PISTON,
    }
}

/// Colours (0xRRGGBBAA).
pub mod colours {
    pub const LID: u32 = 0x8c8c8cff;
    pub const PISTON: u32 = 0xff9a3cff;
    pub const EDGES: u32 = 0x8c8c8cff;
    pub const MARKER_DISK: u32 = 0x101010ff;
    pub const MARKER_LID: u32 = 0xff3cffff;
    pub const MARKER_PISTON: u32 = 0x8a2be2ff;
    pub const SERIES_LID: u32 = 0xff3cffff;
    pub const SERIES_PISTON: u32 = 0xff9a3cff;
    pub const SERIES_KINETIC: u32 = 0x5ad7ffff;
    pub const SERIES_INJECTED: u32 = 0xff9a3cff;
    pub const SERIES_DISSIPATED: u32 = 0x7a9cffff;
    pub const SERIES_PHASE: u32 = 0xc8c8c8ff;
}

/// The reference speed of the default colour scale: the piston's top speed V, or the initial
/// rms speed in periodic boxes.
pub fn reference_speed(scene: &Scene) -> (f64, &'static str) {
    match scene.drive() {
        Some(d) => (d.top_speed(), "V, the piston's top speed"),
        None => (scene.init_speed, "the initial rms speed"),
    }
}

fn col(c: u32) -> Color {
    Color::from_u32(c)
}

/// Log the static entities. They go out row by row; the caller flushes before sending frames.
pub fn log_static(
    rec: &RecordingStream,
    scene: &Scene,
    spec: &BoxSpec,
    scale: &EnergyScale,
    collisions: bool,
    fps: f64,
    title: &str,
) -> Result<(), ViewError> {
    let g = &spec.geometry;
    let w = g.width as f32;
    let r = 0.5 * g.diameter;
    rec.log_static(paths::BOX, &Transform3D::from_scale([1.0f32, -1.0, 1.0]))?;
    rec.log_static(
        paths::DISKS,
        &Points2D::update_fields()
            .with_radii([r as f32])
            .with_draw_order(30.0),
    )?;
    // The vertical extent the walls and edges span.
    let (y0, y1) = match scene.walls {
        Walls::Vibrated { lid, drive } => (-drive.amplitude, lid),
        Walls::Periodic { height } => (0.0, height),
    };
    if let Some(lid) = spec.lid {
        rec.log_static(
            paths::LID,
            &LineStrips2D::new([[[0.0, lid as f32], [w, lid as f32]]])
                .with_colors([col(colours::LID)])
                .with_radii([Radius::new_ui_points(1.5)])
                .with_draw_order(20.0),
        )?;
    }
    if spec.drive.is_some() {
        rec.log_static(
            paths::PISTON,
            &LineStrips2D::update_fields()
                .with_colors([col(colours::PISTON)])
                .with_radii([Radius::new_ui_points(2.0)])
                .with_draw_order(20.0),
        )?;
    }
    // Periodic edges, dotted: dashes one diameter long, one diameter apart.
    let mut dashes: Vec<[[f32; 2]; 2]> = Vec::new();
    let dash = g.diameter;
    let xs: Vec<f32> = vec![0.0, w];
    let mut y = y0;
    while y < y1 {
        let ya = y as f32;
        let yb = (y + dash).min(y1) as f32;
        for &x in &xs {
            dashes.push([[x, ya], [x, yb]]);
        }
        y += 2.0 * dash;
    }
    if let Some(h) = g.periodic_height {
        let mut x = 0.0;
        while x < g.width {
            let xa = x as f32;
            let xb = (x + dash).min(g.width) as f32;
            for yy in [0.0f32, h as f32] {
                dashes.push([[xa, yy], [xb, yy]]);
            }
            x += 2.0 * dash;
        }
    }
    rec.log_static(
        paths::EDGES,
        &LineStrips2D::new(dashes)
            .with_colors([col(colours::EDGES)])
            .with_radii([Radius::new_ui_points(0.75)])
            .with_draw_order(10.0),
    )?;
    // The colour legend: five disks under the box, labelled with their energies.
    let ly = (y0 - 4.0 * g.diameter) as f32;
    let stops = colour::STOPS.len();
    let mut pos = Vec::new();
    let mut cols = Vec::new();
    let mut labels = Vec::new();
    for k in 0..stops {
        let s = k as f64 / (stops - 1) as f64;
        pos.push([(0.1 + 0.8 * s) as f32 * w, ly]);
        let e = scale.energy_at(s);
        cols.push(col(colour::ramp(s)));
        labels.push(format!("{} J", sig(e, 2)));
    }
    rec.log_static(
        paths::LEGEND,
        &Points2D::new(pos)
            .with_colors(cols)
            .with_radii([(1.5 * r) as f32])
            .with_labels(labels)
            .with_show_labels(true),
    )?;
    if collisions {
        for (kind, c) in [
            (CollisionKind::Disk, colours::MARKER_DISK),
            (CollisionKind::Lid, colours::MARKER_LID),
            (CollisionKind::Piston, colours::MARKER_PISTON),
        ] {
            rec.log_static(
                marker_path(kind),
                &Points2D::update_fields()
                    .with_colors([col(c)])
                    .with_radii([(0.3 * g.diameter) as f32])
                    .with_draw_order(40.0),
            )?;
        }
    }
    let line = |name: &str, c: u32| SeriesLines::new().with_names([name]).with_colors([col(c)]);
    rec.log_static(
        paths::KINETIC,
        &line("total kinetic energy [J]", colours::SERIES_KINETIC),
    )?;
    if spec.drive.is_some() {
        rec.log_static(paths::PHASE, &line("drive phase φ", colours::SERIES_PHASE))?;
        for (path, name, c) in [
            (paths::PRESSURE_LID, "lid [N/m]", colours::SERIES_LID),
            (
                paths::PRESSURE_PISTON,
                "piston [N/m]",
                colours::SERIES_PISTON,
            ),
            (paths::RATE_LID, "lid hits C_up [1/s]", colours::SERIES_LID),
            (
                paths::RATE_PISTON,
                "piston hits C_low [1/s]",
                colours::SERIES_PISTON,
            ),
            (
                paths::ENERGY_INJECTED,
                "injected by the piston [J]",
                colours::SERIES_INJECTED,
            ),
            (
                paths::ENERGY_DISSIPATED,
                "dissipated [J]",
                colours::SERIES_DISSIPATED,
            ),
        ] {
            rec.log_static(path, &line(name, c))?;
        }
    }
    rec.log_static(
        paths::SCENE,
        &TextDocument::from_markdown(scene_markdown(scene, scale, fps, title)),
    )?;
    Ok(())
}

/// `x` to `digits` significant digits, in exponent notation when small or large.
pub fn sig(x: f64, digits: usize) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let e = x.abs().log10().floor() as i32;
    if (-2..4).contains(&e) {
        let decimals = (digits as i32 - 1 - e).max(0) as usize;
        format!("{x:.decimals$}")
    } else {
        format!("{x:.prec$e}", prec = digits.saturating_sub(1))
    }
}

/// The scene's parameters, the colour scale and a map of the entities, as Markdown.
pub fn scene_markdown(scene: &Scene, scale: &EnergyScale, fps: f64, title: &str) -> String {
    let mut s = String::new();
    s.push_str(&format!("# {title}\n\n"));
    s.push_str("| parameter | value |\n|---|---|\n");
    match scene.walls {
        Walls::Vibrated { lid, drive } => {
            s.push_str(&format!(
                "| box | L = {} m wide, periodic in x; lid at h = {} m (h − h0 = {} m) |\n",
                sig(scene.width, 4),
                sig(lid, 4),
                sig(lid - scene.layers() * scene.diameter, 3)
            ));
            s.push_str(&format!(
                "| piston | A = {} m, f = {} Hz, V = 4Af = {} m/s; y = 0 at its top, −A at its bottom |\n",
                sig(drive.amplitude, 4),
                sig(drive.frequency, 4),
                sig(drive.top_speed(), 4)
            ));
        }
        Walls::Periodic { height } => {
            s.push_str(&format!(
                "| box | {} m × {} m, periodic in x and y |\n",
                sig(scene.width, 4),
                sig(height, 4)
            ));
        }
    }
    let layers = match scene.walls {
        Walls::Vibrated { .. } => format!(" (n = {} layers)", sig(scene.layers(), 4)),
        Walls::Periodic { .. } => String::new(),
    };
    s.push_str(&format!(
        "| disks | N = {}{layers}, d = {} m, m = {} kg; area fraction {} |\n",
        scene.count,
        sig(scene.diameter, 3),
        sig(scene.mass, 3),
        sig(scene.area_fraction(), 3)
    ));
    let law = match scene.restitution {
        Restitution::Elastic => "elastic (r = 1)".to_string(),
        Restitution::Constant(r) => format!("constant r = {r}"),
        Restitution::Velocity { r0, v0 } => format!("r(v), r0 = {r0}, v0 = {v0} m/s"),
    };
    s.push_str(&format!("| restitution | {law} |\n"));
    let guard = match scene.guard {
        Guard::Off => "off".to_string(),
        Guard::Tc { contact_time } => format!("TC, t_c = {contact_time:e} s"),
    };
    s.push_str(&format!("| collapse guard | {guard} |\n"));
    s.push_str(&format!("| gravity | g = {} m/s² |\n", scene.gravity));
    s.push_str(&format!(
        "| run | {} s, samples every {} s; seed {} |\n\n",
        sig(scene.duration, 4),
        sig(scene.sample_interval, 3),
        scene.seed
    ));
    let (v, what) = reference_speed(scene);
    s.push_str(&format!(
        "## Colour: kinetic energy ½mv² of each disk\n\n\
         Logarithmic, fixed for the whole recording: **blue {} J** (|v| = {} m/s) → cyan → \
         green {} J → yellow → **red {} J** (|v| = {} m/s); beyond the ends, the end colours. \
         By default the ends are ½m(V/100)² and ½m(2V)², V = {} m/s ({what}). The legend under \
         the box shows the five stops.\n\n",
        sig(scale.low, 2),
        sig((2.0 * scale.low / scene.mass).sqrt(), 2),
        sig(scale.energy_at(0.5), 2),
        sig(scale.high, 2),
        sig((2.0 * scale.high / scene.mass).sqrt(), 2),
        sig(v, 3),
    ));
    s.push_str(
        "## What is drawn\n\n\
         - `world/box/disks`: every disk at its true radius, the exact state at the frame time \
           (rebuilt from the events, not interpolated). x, y in metres.\n",
    );
    match scene.drive() {
        Some(d) => s.push_str(&format!(
            "- `world/box/lid` (grey line) at y = h; `world/box/piston` (orange line), y = 0 at its \
             top; `world/box/periodic_edges` dotted (x = 0 and x = L).\n\
             - `world/box/collisions/*`: a dot at the contact point of every collision since the \
             previous frame: disk–disk black, lid magenta, piston violet. A dot is where the \
             collision happened, up to one frame earlier: the piston may have moved on since (by \
             up to V/fps = {} m at {} frames/s).\n\n",
            sig(d.top_speed() / fps, 2),
            sig(fps, 4)
        )),
        None => s.push_str(
            "- `world/box/periodic_edges` dotted: the box is periodic in x and y.\n\
             - `world/box/collisions/disk_disk`: a black dot at the contact point of every \
             collision since the previous frame.\n\n",
        ),
    }
    s.push_str(
        "## Time series\n\n- `plots/kinetic_energy`: total kinetic energy at each frame (J).\n",
    );
    if scene.drive().is_some() {
        s.push_str(
            "- `plots/pressure/{lid,piston}`: momentum per unit time and wall length, per drive \
             cycle (N/m), at the cycle's end.\n\
             - `plots/rate/{lid,piston}`: wall hits per second in each cycle (1/s).\n\
             - `plots/energy/{injected,dissipated}`: per cycle (J).\n\
             - `plots/phase`: drive phase φ = f·t mod 1.\n\n\
             Timelines: `sim_time` (simulated seconds) and `cycle` (drive cycle ⌊f·t⌋).\n\n",
        );
    } else {
        s.push_str(
            "\nTimelines: `sim_time` (simulated seconds) and `cycle` (sample interval ⌊t/Δt⌋).\n\n",
        );
    }
    s.push_str("## Scene (TOML, resolved)\n\n```toml\n");
    s.push_str(&scene.to_toml());
    s.push_str("```\n");
    s
}
