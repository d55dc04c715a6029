//! What the viewer shows and where: entity paths, the static entities (walls, periodic edges,
//! colour legend, series styles, the scene as a text document) and the blueprint.

use crate::colour::{self, EnergyScale};
use crate::error::ViewError;
use crate::stream::BoxSpec;
use rerun::components::{AggregationPolicy, Radius};
use rerun::{
    Color, Image, LineStrips2D, Points2D, RecordingStream, SeriesLines, TextDocument, Transform3D,
};
use vibrobox::model::event::CollisionKind;
use vibrobox::model::restitution::Restitution;
use vibrobox::model::scene::{Scene, Walls};

/// The simulated-time timeline (a duration timeline, seconds).
pub const SIM_TIME: &str = "sim_time";
/// Simulated time in whole milliseconds, round(10³·t) (sequence; vibrated boxes). Rerun labels
/// the ticks of a duration timeline relative to the last whole second ("+800 ms" at 1.8 s,
/// `re_log_types::Duration::format_subsecond_as_relative`); a sequence's ticks are absolute.
pub const TIME_MS: &str = "time_ms";

/// `t` (s) on the `time_ms` timeline.
pub fn millis(t: f64) -> i64 {
    (t * 1e3).round() as i64
}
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
    /// The frame's clock above the box (a label: t, and cycle, phase and piston height).
    pub const CLOCK: &str = "world/box/clock";
    pub const PISTON: &str = "world/box/piston";
    pub const EDGES: &str = "world/box/periodic_edges";
    /// The colour bar (an image) under the box, and its ticks and labels.
    pub const COLOUR_BAR: &str = "world/box/legend/colour_bar";
    pub const COLOUR_TICKS: &str = "world/box/legend/ticks";
    pub const COLOUR_LABELS: &str = "world/box/legend/labels";
    /// Axes in metres: lines and ticks, and their labels.
    pub const AXES: &str = "world/box/axes/lines";
    pub const AXES_LABELS: &str = "world/box/axes/labels";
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
    pub const ENERGY_BALANCE: &str = "plots/energy_balance";
    /// Per cycle: the granular temperature T = E/N (µJ), E the cycle's mean kinetic energy.
    pub const TEMPERATURE: &str = "plots/temperature";
    /// Per cycle: injected − dissipated (J), the cycle's energy balance.
    pub const ENERGY_NET: &str = "plots/energy_balance/net";
    pub const PHASE: &str = "plots/phase";
    /// The piston's height y(t) (m).
    pub const HEIGHT: &str = "plots/piston_height";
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
    pub const CLOCK: u32 = 0x202020ff;
    pub const PISTON: u32 = 0xff9a3cff;
    pub const EDGES: u32 = 0x8c8c8cff;
    pub const MARKER_DISK: u32 = 0x101010ff;
    pub const MARKER_LID: u32 = 0xff3cffff;
    pub const MARKER_PISTON: u32 = 0x8a2be2ff;
    /// Series colours: saturated, readable on the light and the dark theme.
    pub const SERIES_LID: u32 = 0xd62be0ff;
    pub const SERIES_PISTON: u32 = 0xf07800ff;
    pub const SERIES_KINETIC: u32 = 0x1f77b4ff;
    pub const SERIES_INJECTED: u32 = 0xf07800ff;
    pub const SERIES_DISSIPATED: u32 = 0x1f77b4ff;
    pub const SERIES_NET: u32 = 0x2ca02cff;
    pub const SERIES_PHASE: u32 = 0x7b4fd6ff;
    pub const SERIES_HEIGHT: u32 = 0xf07800ff;
    /// Axes, ticks and their labels: a mid grey on both themes.
    pub const AXES: u32 = 0x8c8c8cff;
    pub const LABELS: u32 = 0x5a5a5aff;
}

/// The reference speed of the default colour scale: the piston's top speed V, or the initial
/// rms speed in periodic boxes.
pub fn reference_speed(scene: &Scene) -> (f64, &'static str) {
    match scene.drive() {
        Some(d) => (d.top_speed(), "V, the piston's top speed"),
        None => (scene.init_speed, "the initial rms speed"),
    }
}

/// Where the frame's clock is drawn: centred above the box, 4 d over the lid (or the periodic
/// box's top), clear of the lid's markers and inside the view's bounds (6 d above the box).
pub fn clock_position(spec: &BoxSpec) -> [f32; 2] {
    let g = &spec.geometry;
    let top = spec.lid.or(g.periodic_height).unwrap_or(g.width / 4.0);
    [(0.5 * g.width) as f32, (top + 4.0 * g.diameter) as f32]
}

fn col(c: u32) -> Color {
    Color::from_u32(c)
}

/// Log the static entities. They go out row by row; the caller flushes before sending frames.
#[allow(clippy::too_many_arguments)] // what the static rows show, each plain data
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
    // The clock: one small dark point whose label is the frame's time (and cycle and phase).
    rec.log_static(
        paths::CLOCK,
        &Points2D::update_fields()
            .with_colors([col(colours::CLOCK)])
            .with_radii([Radius::new_ui_points(0.5)])
            .with_draw_order(50.0),
    )?;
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
    let legend = Legend::new(spec, y0);
    log_axes(rec, &legend, g.width, y0, y1)?;
    log_colour_bar(rec, &legend, scale, g.width)?;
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
    let line = |name: &str, c: u32| {
        SeriesLines::new()
            .with_names([name])
            .with_colors([col(c)])
            .with_widths([2.0f32])
    };
    // Where several samples share a pixel column (zoomed out), draw their range, not their
    // mean: the peaks stay.
    let ranged =
        |name: &str, c: u32| line(name, c).with_aggregation_policy(AggregationPolicy::MinMax);
    rec.log_static(
        paths::KINETIC,
        &ranged("total kinetic energy [J]", colours::SERIES_KINETIC),
    )?;
    if spec.drive.is_some() {
        rec.log_static(
            paths::PHASE,
            &ranged("drive phase φ", colours::SERIES_PHASE),
        )?;
        rec.log_static(
            paths::HEIGHT,
            &ranged("piston height y [m]", colours::SERIES_HEIGHT),
        )?;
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
            (
                paths::ENERGY_NET,
                "injected − dissipated [J]",
                colours::SERIES_NET,
            ),
            (paths::TEMPERATURE, "T = E/N [µJ]", colours::SERIES_KINETIC),
        ] {
            rec.log_static(path, &line(name, c))?;
        }
    }
    log_scene_panel(rec, scene, scale, fps, title, None)
}

/// Log the scene panel: the parameters first, and again with what the run measured once it is
/// known (at the end of a live run or a replay, so a live run and the replay of its recording
/// log the same rows in the same order).
pub fn log_scene_panel(
    rec: &RecordingStream,
    scene: &Scene,
    scale: &EnergyScale,
    fps: f64,
    title: &str,
    measured: Option<&str>,
) -> Result<(), ViewError> {
    rec.log_static(
        paths::SCENE,
        &TextDocument::from_markdown(scene_markdown(scene, scale, fps, title, measured)),
    )?;
    Ok(())
}

/// Where the axes and the colour bar go, in the box frame (m, y up): below the lowest point
/// of the box (y0), in units of the disk diameter d.
#[derive(Debug, Clone, Copy)]
pub struct Legend {
    pub d: f64,
    /// The x axis line (below the box) and its tick labels.
    pub x_axis: f64,
    pub x_labels: f64,
    /// The y axis line (left of the box) and its tick labels.
    pub y_axis: f64,
    pub y_labels: f64,
    /// The colour bar: top and bottom edges, and its tick labels.
    pub bar_top: f64,
    pub bar_bottom: f64,
    pub bar_labels: f64,
    /// The lowest and leftmost extent of everything drawn.
    pub bottom: f64,
    pub left: f64,
}

impl Legend {
    pub fn new(spec: &BoxSpec, y0: f64) -> Legend {
        let d = spec.geometry.diameter.max(spec.geometry.width / 400.0);
        Legend {
            d,
            x_axis: y0 - 1.0 * d,
            x_labels: y0 - 3.2 * d,
            y_axis: -d,
            y_labels: -5.0 * d,
            bar_top: y0 - 5.5 * d,
            bar_bottom: y0 - 7.5 * d,
            bar_labels: y0 - 9.7 * d,
            bottom: y0 - 12.0 * d,
            left: -9.0 * d,
        }
    }
}

/// A round tick step (1, 2 or 5 × 10^k) giving about `ticks` intervals over `span`.
pub fn nice_step(span: f64, ticks: f64) -> f64 {
    if !(span.is_finite() && span > 0.0) {
        return 1.0;
    }
    let raw = span / ticks;
    let p = 10f64.powf(raw.log10().floor());
    let m = raw / p;
    let k = if m < 1.5 {
        1.0
    } else if m < 3.5 {
        2.0
    } else if m < 7.5 {
        5.0
    } else {
        10.0
    };
    k * p
}

/// Multiples of `step` in [lo, hi] (with a little slack for round-off).
pub fn ticks(lo: f64, hi: f64, step: f64) -> Vec<f64> {
    let eps = 1e-9 * step;
    let first = ((lo - eps) / step).ceil() as i64;
    let last = ((hi + eps) / step).floor() as i64;
    (first..=last).map(|k| k as f64 * step).collect()
}

fn tick_label(v: f64, step: f64) -> String {
    let decimals = (-step.log10().floor()).max(0.0) as usize;
    let v = if v.abs() < 0.5 * step { 0.0 } else { v };
    format!("{v:.decimals$}")
}

/// Axes in metres: x below the box from 0 to L, y left of it from y0 to y1, with ticks at
/// round steps and labels (the last of each says "m").
fn log_axes(
    rec: &RecordingStream,
    l: &Legend,
    width: f64,
    y0: f64,
    y1: f64,
) -> Result<(), ViewError> {
    let d = l.d;
    let mut lines: Vec<Vec<[f32; 2]>> = vec![
        vec![[0.0, l.x_axis as f32], [width as f32, l.x_axis as f32]],
        vec![[l.y_axis as f32, y0 as f32], [l.y_axis as f32, y1 as f32]],
    ];
    let mut pos = Vec::new();
    let mut labels = Vec::new();
    let sx = nice_step(width, 4.0);
    let xs = ticks(0.0, width, sx);
    for (k, &x) in xs.iter().enumerate() {
        lines.push(vec![
            [x as f32, l.x_axis as f32],
            [x as f32, (l.x_axis - 0.8 * d) as f32],
        ]);
        pos.push([x as f32, l.x_labels as f32]);
        let unit = if k + 1 == xs.len() { " m" } else { "" };
        labels.push(format!("{}{unit}", tick_label(x, sx)));
    }
    let sy = nice_step(y1 - y0, 4.0);
    let ys = ticks(y0, y1, sy);
    for (k, &y) in ys.iter().enumerate() {
        lines.push(vec![
            [l.y_axis as f32, y as f32],
            [(l.y_axis - 0.8 * d) as f32, y as f32],
        ]);
        pos.push([l.y_labels as f32, y as f32]);
        let unit = if k + 1 == ys.len() { " m" } else { "" };
        labels.push(format!("{}{unit}", tick_label(y, sy)));
    }
    rec.log_static(
        paths::AXES,
        &LineStrips2D::new(lines)
            .with_colors([col(colours::AXES)])
            .with_radii([Radius::new_ui_points(0.75)])
            .with_draw_order(15.0),
    )?;
    rec.log_static(paths::AXES_LABELS, &text_points(pos, labels))?;
    Ok(())
}

/// Invisible anchors (radius 0) for text labels in the neutral label colour.
fn text_points(pos: Vec<[f32; 2]>, labels: Vec<String>) -> Points2D {
    Points2D::new(pos)
        .with_colors([col(colours::LABELS)])
        .with_radii([0.0f32])
        .with_labels(labels)
        .with_show_labels(true)
}

/// Pixels along the colour bar image.
pub const BAR_PIXELS: u32 = 128;

/// The colour bar: a continuous image of the ramp from `low` (left, x = 0.1 L) to `high`
/// (right, x = 0.9 L) under the box, ticks at every decade of energy and at the ends, labelled
/// in J.
fn log_colour_bar(
    rec: &RecordingStream,
    l: &Legend,
    scale: &EnergyScale,
    width: f64,
) -> Result<(), ViewError> {
    let (x0, x1) = (0.1 * width, 0.9 * width);
    let mut rgb = Vec::with_capacity(3 * BAR_PIXELS as usize);
    for k in 0..BAR_PIXELS {
        let c = colour::ramp((k as f64 + 0.5) / BAR_PIXELS as f64);
        rgb.extend_from_slice(&[(c >> 24) as u8, (c >> 16) as u8, (c >> 8) as u8]);
    }
    rec.log_static(
        paths::COLOUR_BAR,
        &Transform3D::from_translation_scale(
            [x0 as f32, l.bar_bottom as f32, 0.0],
            [
                ((x1 - x0) / BAR_PIXELS as f64) as f32,
                (l.bar_top - l.bar_bottom) as f32,
                1.0,
            ],
        ),
    )?;
    rec.log_static(
        paths::COLOUR_BAR,
        &Image::from_rgb24(rgb, [BAR_PIXELS, 1]).with_draw_order(5.0),
    )?;
    let mut lines = Vec::new();
    let mut pos = Vec::new();
    let mut labels = Vec::new();
    for (s, e) in colour_ticks(scale) {
        let x = (x0 + (x1 - x0) * s) as f32;
        lines.push([
            [x, l.bar_bottom as f32],
            [x, (l.bar_bottom - 0.8 * l.d) as f32],
        ]);
        pos.push([x, l.bar_labels as f32]);
        labels.push(format!("{} J", sig(e, 2)));
    }
    rec.log_static(
        paths::COLOUR_TICKS,
        &LineStrips2D::new(lines)
            .with_colors([col(colours::AXES)])
            .with_radii([Radius::new_ui_points(0.75)])
            .with_draw_order(15.0),
    )?;
    rec.log_static(paths::COLOUR_LABELS, &text_points(pos, labels))?;
    Ok(())
}

/// The colour bar's ticks: (position on the bar in [0, 1], energy in J) at both ends and at
/// every power of ten between them not closer than 0.08 of the bar to an end.
pub fn colour_ticks(scale: &EnergyScale) -> Vec<(f64, f64)> {
    let mut out = vec![(0.0, scale.low)];
    let (a, b) = (
        scale.low.log10().ceil() as i32,
        scale.high.log10().floor() as i32,
    );
    for k in a..=b {
        let e = 10f64.powi(k);
        let s = scale.position(e);
        if s > 0.08 && s < 0.92 {
            out.push((s, e));
        }
    }
    out.push((1.0, scale.high));
    out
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

/// What a recording measured, as `vibrobox simulate` prints it, as Markdown: the pressures,
/// wall rates and temperature from its per-cycle records (`/stats`, the run's own sums), the
/// transient left out, and the impacts the collapse guard made elastic after it (counted from
/// the collisions, when the file holds them).
pub fn measured_markdown(
    scene: &Scene,
    m: &vibrobox::observe::Measurements,
    guarded: Option<u64>,
) -> String {
    let pm = |v: f64, e: f64, unit: &str| format!("{} ± {} {unit}", sig(v, 5), sig(e, 2));
    let mut s = String::from("## Measured\n\n| quantity | value |\n|---|---|\n");
    let transient = match scene.drive() {
        Some(d) => format!(
            "{} cycles ({} s) left out; {} cycles measured",
            vibrobox::model::scene::num(scene.skip * d.frequency),
            sig(scene.skip, 4),
            vibrobox::model::scene::num(m.measured_cycles)
        ),
        None => format!("{} s left out", vibrobox::model::scene::num(scene.skip)),
    };
    s.push_str(&format!("| transient | {transient} |\n"));
    for (what, v, e, unit) in [
        (
            "pressure on the lid P",
            m.pressure_lid,
            m.pressure_lid_err,
            "N/m",
        ),
        (
            "pressure on the piston",
            m.pressure_piston,
            m.pressure_piston_err,
            "N/m",
        ),
        ("lid hits C_up", m.rate_lid, m.rate_lid_err, "1/s"),
        ("piston hits C_low", m.rate_piston, m.rate_piston_err, "1/s"),
        (
            "granular temperature T",
            m.temperature,
            m.temperature_err,
            "J",
        ),
    ] {
        s.push_str(&format!("| {what} | {} |\n", pm(v, e, unit)));
    }
    s.push_str(&format!(
        "| impacts the collapse guard made elastic | {} |\n\n",
        guarded.map_or("not recorded (a snapshots-only file)".to_string(), |g| g
            .to_string())
    ));
    s
}

/// The scene's parameters, the colour scale and a map of the entities, as Markdown.
pub fn scene_markdown(
    scene: &Scene,
    scale: &EnergyScale,
    fps: f64,
    title: &str,
    measured: Option<&str>,
) -> String {
    let mut s = String::new();
    s.push_str(&format!("# {title}\n\n"));
    if let Some(m) = measured {
        s.push_str(m);
    }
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
    s.push_str(&format!("| collapse guard | {} |\n", scene.guard_note()));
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
         Logarithmic, fixed for the whole recording, shown by the colour bar under the box: \
         **blue {} J** (|v| = {} m/s) → cyan → green {} J → yellow → **red {} J** (|v| = {} \
         m/s); beyond the ends, the end colours. By default the ends are ½m(V/{})² and \
         ½m(V/{})², V = {} m/s ({what}); `--ke-range LOW:HIGH` (J) sets them when the view is \
         made (Rerun 0.36 cannot recolour points in the viewer). Click a disk for its number, \
         velocity (m/s) and ½mv² (J) in the selection panel: `vibrobox.Disk:*`.\n\n",
        sig(scale.low, 2),
        sig((2.0 * scale.low / scene.mass).sqrt(), 2),
        sig(scale.energy_at(0.5), 2),
        sig(scale.high, 2),
        sig((2.0 * scale.high / scene.mass).sqrt(), 2),
        colour::LOW_DIVISOR,
        colour::HIGH_DIVISOR,
        sig(v, 3),
    ));
    s.push_str(
        "## What is drawn\n\n\
         - `world/box/disks`: every disk at its true radius, the exact state at the frame time \
           (rebuilt from the events, not interpolated). Axes in metres (`world/box/axes`).\n",
    );
    match scene.drive() {
        Some(d) => s.push_str(&format!(
            "- `world/box/lid` (grey line) at y = h; `world/box/piston` (orange line), y = 0 at its \
             top; `world/box/periodic_edges` dotted (x = 0 and x = L).\n\
             - `world/box/collisions/*`: a dot at the contact point of every collision since the \
             previous frame ({} s at {} frames/s): disk–disk black, lid magenta, piston violet. \
             A piston hit is drawn on the piston line of the frame (at the hit's x): the piston \
             moves up to V/fps = {} m between the hit and the frame; a disk–disk hit between \
             the pair's centres in the frame.\n\n",
            sig(1.0 / fps, 3),
            sig(fps, 4),
            sig(d.top_speed() / fps, 2),
        )),
        None => s.push_str(
            "- `world/box/periodic_edges` dotted: the box is periodic in x and y.\n\
             - `world/box/collisions/disk_disk`: a black dot at the contact point of every \
             collision since the previous frame.\n\n",
        ),
    }
    let rate = fps.max(crate::stream::SERIES_RATE);
    s.push_str(&format!(
        "## Time series\n\n- `plots/kinetic_energy`: total kinetic energy (J), {} samples per \
         simulated second (exact states, like the frames).\n",
        sig(rate, 4)
    ));
    if let Some(d) = scene.drive() {
        let k = (scene.skip * d.frequency).round();
        s.push_str(&format!(
            "- `plots/piston_height`: the piston's height y(t) (m). These two show the last 4 \
             cycles before the time cursor. `plots/phase` (drive phase φ = f·t mod 1) is a \
             stream to drag into a view; the box's clock gives t, the cycle ⌊f·t⌋, φ and the \
             piston's height of the frame shown.\n\
             - `plots/pressure/{{lid,piston}}`: momentum per unit time and wall length, per drive \
             cycle (N/m), at the cycle's end.\n\
             - `plots/rate/{{lid,piston}}`: wall hits per second in each cycle (1/s), C_up and \
             C_low in views of their own (their ratio reaches 16 in a dense box).\n\
             - `plots/temperature`: T = E/N per cycle (µJ), E the cycle's mean kinetic energy.\n\
             - `plots/energy/{{injected,dissipated}}`: per cycle (J); \
             `plots/energy_balance/net`: injected − dissipated per cycle (J), the change of the \
             kinetic energy over the cycle.\n\n\
             The per-cycle plots start after the transient the scene leaves out of its averages \
             ({} of {} cycles; `run.skip_cycles`), so it does not set their scale; select a \
             plot and clear its visible time range to see it.\n\n\
             Timelines: `time_ms` (simulated time in whole milliseconds, round(10³·t): its tick \
             labels are absolute, unlike a duration timeline's) and `sim_time` (simulated \
             seconds, exact to the nanosecond). A per-cycle row sits at its cycle's end.\n\n",
            if k >= 1.0 {
                format!("cycles 0–{}", k - 1.0)
            } else {
                "none".to_string()
            },
            sig(scene.duration * d.frequency, 4),
        ));
    } else {
        s.push_str("\nTimeline: `sim_time` (simulated seconds).\n\n");
    }
    s.push_str("## Scene (TOML, resolved)\n\n```toml\n");
    s.push_str(&scene.to_toml());
    s.push_str("```\n");
    s
}
