//! The blueprint: what a user sees on first open.
//!
//! The Rust SDK's `rerun::blueprint` builder (0.36.3) lays out containers and views but cannot
//! set view properties (a time series' legend corner and x-axis window, a 2-D view's visual
//! bounds), and gives views random ids. This module logs the same blueprint archetypes the
//! builder logs (`viewport`, `container/<id>`, `view/<id>`, `view/<id>/ViewContents`, the panels)
//! plus those properties (`view/<id>/PlotLegend`, `view/<id>/TimeAxis`,
//! `view/<id>/VisualBounds2D`) into a blueprint store, with ids derived from the view names, and
//! sends it with [`RecordingStream::send_blueprint`], as the builder does.
//!
//! Layout: the box (2-D view) above the scene text on the left; on the right the time series:
//! kinetic energy and drive phase over the last four cycles before the time cursor, and the
//! per-cycle pressures, wall rates and energies over the whole run (periodic boxes: the
//! kinetic energy over the whole run).

use crate::error::ViewError;
use crate::layout::{paths, SIM_TIME};
use crate::stream::BoxSpec;
use rerun::external::re_log_types::BlueprintActivationCommand;
use rerun::external::re_sdk_types::blueprint::archetypes::{
    ContainerBlueprint, PanelBlueprint, PlotLegend, TimeAxis, TimePanelBlueprint, ViewBlueprint,
    ViewContents, ViewportBlueprint, VisualBounds2D,
};
use rerun::external::re_sdk_types::blueprint::components::{
    AutoLayout, AutoViews, ColumnShare, ContainerKind, Corner2D, IncludedContent, LoopMode,
    PanelState, PlayState, PlaybackSpeed, QueryExpression, RootContainer, RowShare, TimeRange,
    TimelineName, ViewClass,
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
    /// x axis from `before` seconds before the cursor to the cursor.
    Window(f64),
    Bounds([f64; 2], [f64; 2]),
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
                        Property::Window(before) => bp.log(
                            format!("{path}/TimeAxis"),
                            &TimeAxis::new().with_view_range(TimeRange(
                                rerun::external::re_sdk_types::datatypes::TimeRange {
                                    start: TimeRangeBoundary::CursorRelative(TimeInt(
                                        -(before * 1e9).round() as i64,
                                    )),
                                    end: TimeRangeBoundary::CursorRelative(TimeInt(0)),
                                },
                            )),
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
    let d = g.diameter;
    // Bounds in the view's frame, where y is mirrored (see `paths::BOX`): the box from the
    // piston's lowest point (or 0) to the lid (or the periodic height), the legend below it.
    let (y_low, y_high) = match (spec.drive, spec.lid, g.periodic_height) {
        (Some(drive), Some(lid), _) => (-drive.amplitude, lid),
        (_, _, Some(h)) => (0.0, h),
        _ => (0.0, g.width / 4.0),
    };
    let margin = 3.0 * d;
    let bounds = Property::Bounds(
        [-margin, g.width + margin],
        [-(y_high + margin), -(y_low - 9.0 * d)],
    );
    let box_view = view(
        "box: x, y in m; colour: kinetic energy",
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
    let window = WINDOW_CYCLES * spec.block;
    let legend = || Property::Legend(Corner2D::RightTop);
    // Periodic boxes have no cycles: their kinetic energy is shown over the whole run.
    let mut right = vec![match spec.drive {
        Some(_) => view(
            &format!("kinetic energy [J], last {WINDOW_CYCLES} cycles"),
            "TimeSeries",
            paths::KINETIC,
            vec![legend(), Property::Window(window)],
        ),
        None => view(
            "kinetic energy [J]",
            "TimeSeries",
            paths::KINETIC,
            vec![legend()],
        ),
    }];
    let mut shares = vec![1.0];
    if spec.drive.is_some() {
        right.push(view(
            &format!("drive phase, last {WINDOW_CYCLES} cycles"),
            "TimeSeries",
            paths::PHASE,
            vec![legend(), Property::Window(window)],
        ));
        right.push(view(
            "pressure per cycle [N/m]",
            "TimeSeries",
            paths::PRESSURE,
            vec![legend()],
        ));
        right.push(view(
            "wall hits per second, per cycle [1/s]",
            "TimeSeries",
            paths::RATE,
            vec![legend()],
        ));
        right.push(view(
            "energy per cycle [J]",
            "TimeSeries",
            paths::ENERGY,
            vec![legend()],
        ));
        shares = vec![1.2, 0.7, 1.0, 1.0, 1.0];
    }
    let right = Node::Container {
        name: "time series".into(),
        kind: ContainerKind::Vertical,
        shares,
        children: right,
    };
    Node::Container {
        name: "root".into(),
        kind: ContainerKind::Horizontal,
        shares: vec![3.0, 2.0],
        children: vec![left, right],
    }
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
            .with_timeline(TimelineName::from(SIM_TIME))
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
