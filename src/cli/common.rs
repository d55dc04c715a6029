//! What the commands share: the scene arguments (a file and `--set` overrides), the run
//! control (Ctrl-C, SIGTERM and the progress bar) and the measurement table.

use std::io::{IsTerminal, Write};
use std::sync::atomic::Ordering;
use std::time::Instant;
use vibrobox::engine::EngineStats;
use vibrobox::model::restitution::Restitution;
use vibrobox::model::scene::{Scene, Walls};
use vibrobox::observe::Measurements;

pub(crate) use vibrobox::study::args::{RunInput, SceneInput};

pub(crate) fn describe(scene: &Scene) -> String {
    let law = match scene.restitution {
        Restitution::Elastic => "elastic".to_string(),
        Restitution::Constant(r) => format!("constant r = {r}"),
        Restitution::Velocity { r0, v0 } => format!("r(v), r0 = {r0}, v0 = {v0} m/s"),
    };
    let walls = match scene.walls {
        Walls::Vibrated { lid, drive } => format!(
            "vibrated box L = {} m, h = {:.4} m (h − h0 = {:.4} m); piston A = {} m, f = {:.4} Hz, V = {:.4} m/s",
            scene.width,
            lid,
            lid - scene.layers() * scene.diameter,
            drive.amplitude,
            drive.frequency,
            drive.top_speed()
        ),
        Walls::Periodic { height } => {
            format!("periodic box {} × {} m, area fraction {:.4}", scene.width, height, scene.area_fraction())
        }
    };
    format!(
        "{walls}\nN = {} disks (n = {:.3} layers), d = {} m, m = {} kg; restitution {law}; g = {} m/s²; seed {}\ncollapse guard: {}",
        scene.count,
        scene.layers(),
        scene.diameter,
        scene.mass,
        scene.gravity,
        scene.seed,
        scene.guard_note()
    )
}

pub(crate) fn print_table(
    scene: &Scene,
    m: &Measurements,
    s: &EngineStats,
    wall: f64,
    now: f64,
    stopped: bool,
) {
    println!("vibrobox simulate\n{}", describe(scene));
    let span = match scene.drive() {
        Some(_) => format!(
            "{:.2} cycles ({:.4} s) measured after skipping {:.4} s",
            m.measured_cycles,
            m.measured_time,
            scene.skip.min(now)
        ),
        None => format!(
            "{:.4e} s measured after skipping {:.4e} s",
            m.measured_time,
            scene.skip.min(now)
        ),
    };
    println!("{span}{}\n", if stopped { " — STOPPED EARLY" } else { "" });
    use vibrobox::observe::table;
    for r in table::measured_rows(m, scene.drive().is_some())
        .into_iter()
        .chain(table::check_rows(m))
    {
        println!("{r}");
    }
    let c = &m.collisions;
    println!(
        "\n  collisions (measured)   disk–disk {}   disk–lid {}   disk–piston {}   total {}   (guarded elastic {})",
        c.disk_disk, c.disk_lid, c.disk_piston, c.total, m.guarded_collisions
    );
    println!(
        "  whole run               {} collisions in {:.3} s wall: {:.3} M collisions/s",
        s.total_collisions(),
        wall,
        s.total_collisions() as f64 / wall.max(1e-12) / 1e6
    );
}

pub(crate) struct Progress {
    pub(crate) start: Instant,
    pub(crate) last: Instant,
    pub(crate) duration: f64,
    pub(crate) period: Option<f64>,
}

impl Progress {
    pub(crate) fn draw(&mut self, t: f64, collisions: u64, force: bool) {
        let now = Instant::now();
        if !force && now.duration_since(self.last).as_secs_f64() < 0.1 {
            return;
        }
        self.last = now;
        let frac = (t / self.duration).clamp(0.0, 1.0);
        let wall = now.duration_since(self.start).as_secs_f64().max(1e-9);
        let when = match self.period {
            Some(p) => format!("cycle {:.0}/{:.0}", t / p, self.duration / p),
            None => format!("t = {t:.3e}/{:.3e} s", self.duration),
        };
        draw_bar(
            "",
            frac,
            wall,
            &format!(
                "{when}  {:.2} M collisions/s",
                collisions as f64 / wall / 1e6
            ),
        );
    }
}

/// The one progress line of the command line (a run, a sweep): `prefix [####    ]  42.0%`,
/// `tail`, and the time left from the rate so far, redrawn in place on stderr.
///
/// Hand-written rather than `indicatif`: a single line, drawn only on a terminal, redrawn at
/// most ten times a second by the caller, is all a run or a sweep shows (a sweep's points in
/// flight are summed, not drawn a bar each); the crate's multi-bar and styling would be a
/// dependency for two call sites.
pub(crate) fn draw_bar(prefix: &str, frac: f64, wall: f64, tail: &str) {
    let width = 30;
    let frac = frac.clamp(0.0, 1.0);
    let filled = ((frac * width as f64).round() as usize).min(width);
    let eta = if frac > 0.01 && frac < 1.0 {
        format!("  {:.0} s left", wall * (1.0 - frac) / frac)
    } else {
        String::new()
    };
    eprint!(
        "\r{prefix}[{}{}] {:5.1}%  {tail}{eta}     ",
        "#".repeat(filled),
        " ".repeat(width - filled),
        100.0 * frac,
    );
    let _ = std::io::stderr().flush();
}

pub(crate) use vibrobox::study::par::jobs;

/// Ctrl-C / SIGTERM: stop the points in flight (their partial recordings stay readable).
pub(crate) use super::interrupt::stop_flag;

/// A one-line progress display for a sweep, on a terminal only.
pub(crate) fn progress_bar(
    label: String,
    quiet: bool,
) -> impl Fn(&vibrobox::study::sweep::Progress) + Sync {
    let show = !quiet && std::io::stderr().is_terminal();
    let start = Instant::now();
    move |p: &vibrobox::study::sweep::Progress| {
        if !show {
            return;
        }
        let done = p.finished.load(Ordering::Relaxed)
            + p.skipped.load(Ordering::Relaxed)
            + p.failed.load(Ordering::Relaxed);
        draw_bar(
            &format!("{label} "),
            p.fraction(),
            start.elapsed().as_secs_f64(),
            &format!(
                "{done}/{} points  {:.1} M collisions",
                p.total,
                p.collisions.load(Ordering::Relaxed) as f64 / 1e6
            ),
        );
    }
}

/// `--style`: how figures are drawn (`vibrobox::study::plot::Style`).
#[derive(Clone, Copy, PartialEq, Eq, Debug, clap::ValueEnum)]
pub(crate) enum FigureStyle {
    /// A title, 800 × 560 px PNGs.
    Screen,
    /// No baked-in title (the caption says it), PNGs at 3× (300 dpi at 20 cm).
    Paper,
    /// Fonts ×1.4 and lines ×1.5 for a projector, PNGs at 2×.
    Talk,
}

impl FigureStyle {
    /// Draw this process' figures in this style.
    pub(crate) fn apply(self) {
        use vibrobox::study::plot::{set_style, Style};
        set_style(match self {
            FigureStyle::Screen => Style::Screen,
            FigureStyle::Paper => Style::Paper,
            FigureStyle::Talk => Style::Talk,
        });
    }
}
