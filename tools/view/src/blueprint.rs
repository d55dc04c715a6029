//! The blueprint: what a user sees on first open.
//!
//! The Rust SDK's `rerun::blueprint` builder (0.36.3) lays out containers and views but cannot
//! set view properties (a time series' legend corner and x-axis window, a 2-D view's visual
//! bounds), and gives views random ids. This module logs the same blueprint archetypes the
//! builder logs (`viewport`, `container/<id>`, `view/<id>`, `view/<id>/ViewContents`, the panels)
//! plus those properties (`view/<id>/PlotLegend`, `view/<id>/VisibleTimeRanges`,
//! `view/<id>/VisualBounds2D`) into a blueprint store, with ids derived from the view names, and
//! sends it with [`RecordingStream::send_blueprint`], as the builder does.
//!
//! Layout: the box (2-D view, with axes and a colour bar) above the scene text on the left; on
//! the right the time series: kinetic energy, piston height and drive phase over the last four
//! cycles before the time cursor (on every timeline: `VisibleTimeRanges`, one range per
//! timeline in its own unit), and the per-cycle pressures, wall rates, energies and energy
//! balance from the end of the transient on (periodic boxes: the kinetic energy over the whole
//! run). The x-axis window is a `VisibleTimeRanges` property rather than `TimeAxis.view_range`,
//! which has one range for whichever timeline is active, so its nanoseconds were applied to
//! the cycle count.

use crate::error::ViewError;
use crate::layout::TIME_MS;
use crate::layout::{paths, SIM_TIME};
use crate::stream::BoxSpec;
use rerun::external::re_log_types::BlueprintActivationCommand;
use rerun::external::re_sdk_types::blueprint::archetypes::{
    ContainerBlueprint, PanelBlueprint, PlotLegend, TimePanelBlueprint, ViewBlueprint,
    ViewContents, ViewportBlueprint, VisibleTimeRanges, VisualBounds2D,
};
use rerun::external::re_sdk_types::blueprint::components::{
    AutoLayout, AutoViews, ColumnShare, ContainerKind, Corner2D, GridColumns, IncludedContent,
    LoopMode, PanelState, PlayState, PlaybackSpeed, QueryExpression, RootContainer, RowShare,
    TimelineName, ViewClass, VisibleTimeRange,
};
use rerun::external::re_sdk_types::datatypes::{
    Bool, Float32, Float64, Range2D, TimeInt, TimeRangeBoundary, Uuid,
};
use rerun::{RecordingStream, RecordingStreamBuilder};

/// Playback speed on first open: 1/10 of real time, so a 20 Hz cycle takes half a second.
pub const PLAYBACK_SPEED: f64 = 0.1;
/// Cycles of kinetic energy and phase shown before the time cursor.
pub const WINDOW_CYCLES: f64 = 4.0;

/// A deterministic id (UUID layout, version 8 "custom") from a name.
fn id(name: &str) -> Uuid {
    // The first half is FNV-1a; the second an FNV-style hash with another basis and prime, so
    // that the 128 bits are not one hash repeated.
    let h1 = vibrobox::hash::fnv1a(name.as_bytes());
    let mut h2: u64 = 0x8422_2325_cbf2_9ce4;
    for b in name.bytes() {
        h2 = (h2 ^ b as u64).wrapping_mul(0x0000_0001_0000_0193 | 0x100_0000_0000);
    }
    let mut bytes = [0u8; 16];
    bytes[..8].copy_from_slice(&h1.to_be_bytes());
    bytes[8..].copy_from_slice(&h2.to_be_bytes());
    bytes[6] = (bytes[6] & 0x0f) | 0x80;
    bytes[8] = (bytes[8] & 0x3f) | 0x80;
    Uuid { bytes }
}

fn hex(u: &Uuid) -> String {
    let b = u.bytes;
    format!(
        "{:02x}{:02x}{:02x}{:02x}-{:02x}{:02x}-{:02x}{:02x}-{:02x}{:02x}-{:02x}{:02x}{:02x}{:02x}{:02x}{:02x}",
        b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7], b[8], b[9], b[10], b[11], b[12], b[13], b[14], b[15]
    )
}

enum Property {
    Legend(Corner2D),
    /// The data shown, per timeline (`VisibleTimeRanges`): (timeline, start, end), in the
    /// timeline's own unit (ns for `sim_time`, ms for `time_ms`, cycles for `cycle`).
    Ranges(Vec<(&'static str, TimeRangeBoundary, TimeRangeBoundary)>),
    Bounds([f64; 2], [f64; 2]),
}

/// The last `cycles` drive cycles before the time cursor, on each timeline.
fn window(spec: &BoxSpec, cycles: f64) -> Property {
    let before = cycles * spec.block;
    let rel = |x: f64| TimeRangeBoundary::CursorRelative(TimeInt(-(x.round() as i64)));
    let now = TimeRangeBoundary::CursorRelative(TimeInt(0));
    let mut r = vec![(SIM_TIME, rel(before * 1e9), now)];
    if spec.drive.is_some() {
        r.push((TIME_MS, rel(before * 1e3), now));
    }
    Property::Ranges(r)
}

/// From the end of the transient (the first measured cycle) to the end of the run.
fn after_transient(spec: &BoxSpec) -> Property {
    let t = spec.transient;
    let abs = |x: f64| TimeRangeBoundary::Absolute(TimeInt(x.round() as i64));
    // Per-cycle rows sit at their cycle's end: cycle k ≥ K (K = transient cycles) ends at
    // (k+1)·T > K·T.
    let end = TimeRangeBoundary::Infinite;
    Property::Ranges(vec![
        (SIM_TIME, abs((t + 0.5 * spec.block) * 1e9), end),
        (TIME_MS, abs((t + 0.5 * spec.block) * 1e3), end),
    ])
}

/// Transient cycles K (the first measured cycle's number).
pub fn transient_cycles(spec: &BoxSpec) -> u64 {
    (spec.transient / spec.block).round().max(0.0) as u64
}

struct View {
    name: String,
    class: &'static str,
    origin: String,
    properties: Vec<Property>,
}

enum Node {
    View(View),
    Container {
        name: String,
        kind: ContainerKind,
        shares: Vec<f32>,
        children: Vec<Node>,
    },
}

impl Node {
    fn path(&self) -> String {
        match self {
            Node::View(v) => format!("view/{}", hex(&id(&format!("view {}", v.name)))),
            Node::Container { name, .. } => {
                format!("container/{}", hex(&id(&format!("container {name}"))))
            }
        }
    }

    fn log(&self, bp: &RecordingStream) -> Result<(), ViewError> {
        let path = self.path();
        match self {
            Node::View(v) => {
                bp.log(
                    format!("{path}/ViewContents"),
                    &ViewContents::new([QueryExpression::from("$origin/**")]),
                )?;
                bp.log(
                    path.as_str(),
                    &ViewBlueprint::new(ViewClass::from(v.class))
                        .with_display_name(v.name.as_str())
                        .with_space_origin(v.origin.as_str()),
                )?;
                for p in &v.properties {
                    match p {
                        Property::Legend(c) => bp.log(
                            format!("{path}/PlotLegend"),
                            &PlotLegend::new().with_corner(*c),
                        )?,
                        Property::Ranges(ranges) => bp.log(
                            format!("{path}/VisibleTimeRanges"),
                            &VisibleTimeRanges::new(ranges.iter().map(|(tl, start, end)| {
                                VisibleTimeRange(
                                    rerun::external::re_sdk_types::datatypes::VisibleTimeRange {
                                        timeline: (*tl).into(),
                                        range:
                                            rerun::external::re_sdk_types::datatypes::TimeRange {
                                                start: *start,
                                                end: *end,
                                            },
                                    },
                                )
                            })),
                        )?,
                        Property::Bounds(x, y) => bp.log(
                            format!("{path}/VisualBounds2D"),
                            &VisualBounds2D::new(Range2D {
                                x_range: (*x).into(),
                                y_range: (*y).into(),
                            }),
                        )?,
                    }
                }
            }
            Node::Container {
                name,
                kind,
                shares,
                children,
            } => {
                for c in children {
                    c.log(bp)?;
                }
                let mut arch = ContainerBlueprint::new(*kind)
                    .with_display_name(name.as_str())
                    .with_contents(
                        children
                            .iter()
                            .map(|c| IncludedContent::from(c.path().as_str())),
                    );
                let s = shares.iter().map(|&s| Float32(s));
                arch = match kind {
                    ContainerKind::Horizontal => arch.with_col_shares(s.map(ColumnShare)),
                    // A grid: one share per column, filled row by row.
                    ContainerKind::Grid => arch
                        .with_grid_columns(GridColumns((shares.len() as u32).into()))
                        .with_col_shares(s.map(ColumnShare)),
                    _ => arch.with_row_shares(s.map(RowShare)),
                };
                bp.log(path.as_str(), &arch)?;
            }
        }
        Ok(())
    }
}

fn view(name: &str, class: &'static str, origin: &str, properties: Vec<Property>) -> Node {
    Node::View(View {
        name: name.into(),
        class,
        origin: format!("/{origin}"),
        properties,
    })
}

/// The layout for a box.
fn layout(spec: &BoxSpec) -> Node {
    let g = &spec.geometry;
    // Bounds in the view's frame, where y is mirrored (see `paths::BOX`): the box from the
    // piston's lowest point (or 0) to the lid (or the periodic height), the axes and the
    // colour bar below and left of it.
    let (y_low, y_high) = match (spec.drive, spec.lid, g.periodic_height) {
        (Some(drive), Some(lid), _) => (-drive.amplitude, lid),
        (_, _, Some(h)) => (0.0, h),
        _ => (0.0, g.width / 4.0),
    };
    let legend = crate::layout::Legend::new(spec, y_low);
    let margin = 3.0 * legend.d;
    let bounds = Property::Bounds(
        [legend.left, g.width + 2.0 * margin],
        // Above the lid: room for the frame's clock (`layout::clock_position`).
        [-(y_high + 2.0 * margin), -legend.bottom],
    );
    let box_view = view(
        "box: x, y [m]; colour: kinetic energy ½mv² [J], log scale (click a disk: its v [m/s] and ½mv² [J] in the selection panel)",
        "2D",
        paths::WORLD,
        vec![bounds],
    );
    let text = view("scene", "TextDocument", paths::SCENE, vec![]);
    let left = Node::Container {
        name: "box and scene".into(),
        kind: ContainerKind::Vertical,
        shares: vec![1.0, 1.0],
        children: vec![box_view, text],
    };
    // Legends at the top left: the newest data (at the cursor) is at the right edge.
    let legend = || Property::Legend(Corner2D::LeftTop);
    let n = WINDOW_CYCLES;
    let root = |right: Node| Node::Container {
        name: "root".into(),
        kind: ContainerKind::Horizontal,
        shares: vec![1.15, 1.0],
        children: vec![left, right],
    };
    // Periodic boxes have no cycles: their kinetic energy is shown over the whole run.
    if spec.drive.is_none() {
        let ke = view(
            "kinetic energy [J]",
            "TimeSeries",
            paths::KINETIC,
            vec![legend()],
        );
        return root(ke);
    }
    let k = transient_cycles(spec);
    let steady = if k > 0 {
        format!("cycles ≥ {k}")
    } else {
        "all cycles".to_string()
    };
    // Within the cycle: the last cycles before the cursor, two views one above the other (the
    // drive phase is on the box's clock; `plots/phase` is a stream to add). Per cycle, after
    // the transient: five views in a grid of three columns. Seven views stacked left each about 100 px,
    // and Rerun labels a y tick (at powers of ten only) when ticks are about 45 px apart, so
    // they had one label or none.
    let within = Node::Container {
        name: "within the cycle".into(),
        kind: ContainerKind::Vertical,
        shares: vec![1.0, 0.7],
        children: vec![
            view(
                &format!("kinetic energy [J], last {n} cycles"),
                "TimeSeries",
                paths::KINETIC,
                vec![legend(), window(spec, n)],
            ),
            view(
                &format!("piston height y [m], last {n} cycles"),
                "TimeSeries",
                paths::HEIGHT,
                vec![legend(), window(spec, n)],
            ),
        ],
    };
    let per_cycle = |title: &str, path: &str| {
        view(
            title,
            "TimeSeries",
            path,
            vec![legend(), after_transient(spec)],
        )
    };
    // C_up and C_low apart: C_up/C_low reaches 16 in a dense box, and on one linear axis C_low
    // was then a flat line under one labelled tick. Titles short enough for a third of the
    // width; which cycles they show is in the scene panel.
    let per_cycle = Node::Container {
        name: format!("per cycle, {steady}"),
        kind: ContainerKind::Grid,
        shares: vec![1.0, 1.0, 1.0],
        children: vec![
            per_cycle("pressure [N/m]", paths::PRESSURE),
            per_cycle("lid hits C_up [1/s]", paths::RATE_LID),
            per_cycle("piston hits C_low [1/s]", paths::RATE_PISTON),
            per_cycle("temperature T [µJ]", paths::TEMPERATURE),
            per_cycle("energy per cycle [J]", paths::ENERGY),
            per_cycle("energy balance [J]", paths::ENERGY_BALANCE),
        ],
    };
    root(Node::Container {
        name: "time series".into(),
        kind: ContainerKind::Vertical,
        shares: vec![1.0, 1.7],
        children: vec![within, per_cycle],
    })
}

/// Send the blueprint to `rec` and make it active (and the application's default).
/// A live stream follows the newest frame; a recording plays in a loop.
pub fn send(
    rec: &RecordingStream,
    app_id: &'static str,
    spec: &BoxSpec,
    live: bool,
) -> Result<(), ViewError> {
    let (bp, storage) = RecordingStreamBuilder::new(app_id)
        .recording_id(hex(&id("vibrobox-view blueprint 1")))
        .blueprint()
        .memory()?;
    bp.set_time_sequence("blueprint", 0);
    let root = layout(spec);
    root.log(&bp)?;
    let root_id = match &root {
        Node::Container { name, .. } => id(&format!("container {name}")),
        Node::View(_) => unreachable!("the root is a container"),
    };
    bp.log(
        "viewport",
        &ViewportBlueprint::new()
            .with_root_container(RootContainer(root_id))
            .with_auto_layout(AutoLayout(Bool(false)))
            .with_auto_views(AutoViews(Bool(false))),
    )?;
    bp.log(
        "blueprint_panel",
        &PanelBlueprint::new().with_state(PanelState::Collapsed),
    )?;
    bp.log(
        "selection_panel",
        &PanelBlueprint::new().with_state(PanelState::Collapsed),
    )?;
    bp.log(
        "time_panel",
        &TimePanelBlueprint::new()
            .with_state(PanelState::Expanded)
            // Vibrated boxes open on `time_ms`, whose tick labels are absolute.
            .with_timeline(TimelineName::from(if spec.drive.is_some() {
                TIME_MS
            } else {
                SIM_TIME
            }))
            .with_playback_speed(PlaybackSpeed(Float64(PLAYBACK_SPEED)))
            .with_play_state(if live {
                PlayState::Following
            } else {
                PlayState::Playing
            })
            .with_loop_mode(if live { LoopMode::Off } else { LoopMode::All }),
    )?;
    let msgs = storage.take();
    let Some(blueprint_id) = msgs.first().map(|m| m.store_id().clone()) else {
        return Err(ViewError::Rerun("the blueprint stream is empty".into()));
    };
    rec.send_blueprint(
        msgs,
        BlueprintActivationCommand {
            blueprint_id,
            make_active: true,
            make_default: true,
        },
    );
    Ok(())
}
