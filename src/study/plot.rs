//! Figures: small, dependency-free SVG line plots and box snapshots, rasterised to PNG by resvg
//! with the bundled DejaVu Sans (so no system fonts are needed, and PNGs are the same on every
//! machine).

use std::fmt::Write as _;
use std::path::Path;

/// The bundled font (DejaVu Sans; licence in `assets/fonts/DejaVu-LICENSE.txt`).
pub const FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

const W: f64 = 800.0;
const H: f64 = 560.0;
const LEFT: f64 = 100.0;
const RIGHT: f64 = 30.0;
const TOP: f64 = 50.0;
const BOTTOM: f64 = 80.0;
/// Colour-blind-safe palette (Okabe–Ito).
pub const PALETTE: [&str; 7] = [
    "#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#000000",
];

/// One curve.
#[derive(Debug, Clone)]
pub struct Series {
    pub label: String,
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub color: String,
    pub dashed: bool,
    pub markers: bool,
    /// A standard error for each point: drawn as a band of ±1 error around the curve.
    pub err: Option<Vec<f64>>,
}

/// A vertical mark on a plot: a line at `x` labelled at the top, or with `to` a shaded band
/// from `x` to `to` (the piston's travel, the lid).
#[derive(Debug, Clone)]
pub struct Mark {
    pub x: f64,
    pub to: Option<f64>,
    pub label: String,
}

/// A line plot.
#[derive(Debug, Clone, Default)]
pub struct Plot {
    pub title: String,
    pub xlabel: String,
    pub ylabel: String,
    pub series: Vec<Series>,
    pub xrange: Option<(f64, f64)>,
    /// Logarithmic axes (decade ticks; non-positive values are not drawn).
    pub xlog: bool,
    pub ylog: bool,
    /// Vertical marks (linear x axes only).
    pub marks: Vec<Mark>,
}

/// How figures are drawn. `Screen`, the default: a title, 800 × 560 px PNGs. `Paper`: no
/// baked-in title (the caption says it), PNGs at 3× (2400 px wide: 300 dpi at 20 cm).
/// `Talk`: fonts ×1.4 and lines ×1.5 for a projector, the title kept, PNGs at 2×. The SVGs
/// are the same size in every style. Chosen once per process ([`set_style`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Style {
    #[default]
    Screen,
    Paper,
    Talk,
}

static STYLE: std::sync::atomic::AtomicU8 = std::sync::atomic::AtomicU8::new(0);

/// Draw every figure of this process in `style`.
pub fn set_style(style: Style) {
    STYLE.store(style as u8, std::sync::atomic::Ordering::Relaxed);
}

/// The style figures are drawn in.
pub fn style() -> Style {
    match STYLE.load(std::sync::atomic::Ordering::Relaxed) {
        1 => Style::Paper,
        2 => Style::Talk,
        _ => Style::Screen,
    }
}

impl Style {
    /// Font scale, line-width scale, whether the title is drawn, PNG pixels per SVG unit.
    fn scales(self) -> (f64, f64, bool, f32) {
        match self {
            Style::Screen => (1.0, 1.0, true, 1.0),
            Style::Paper => (1.0, 1.0, false, 3.0),
            Style::Talk => (1.4, 1.5, true, 2.0),
        }
    }
}

/// Superscript digits for an exponent (`-4` → `⁻⁴`).
fn superscript(e: i32) -> String {
    e.to_string()
        .chars()
        .map(|c| match c {
            '-' => '⁻',
            '0' => '⁰',
            '1' => '¹',
            '2' => '²',
            '3' => '³',
            '4' => '⁴',
            '5' => '⁵',
            '6' => '⁶',
            '7' => '⁷',
            '8' => '⁸',
            _ => '⁹',
        })
        .collect()
}

/// The labels of a linear axis' ticks in one format: plain decimals, as many as the step
/// needs, when the largest tick lies in [10⁻³, 10⁴); otherwise every tick divided by one
/// power of ten, which the axis names (`×10⁻⁴`). Returns the labels and that power.
pub fn axis_labels(ticks: &[f64]) -> (Vec<String>, Option<i32>) {
    let step = if ticks.len() > 1 {
        ticks[1] - ticks[0]
    } else {
        1.0
    };
    let m = ticks.iter().fold(0.0f64, |m, t| m.max(t.abs()));
    let (scale, e) = if m == 0.0 || (1e-3..1e4).contains(&m) {
        (1.0, None)
    } else {
        let e = m.log10().floor() as i32;
        (10f64.powi(e), Some(e))
    };
    // The fewest decimals that write every tick exactly (a step of 2.5 needs one; the step's
    // magnitude alone gave "2" for 2.5).
    let decimals = (0..=9usize)
        .find(|&d| {
            ticks.iter().all(|t| {
                let v = t / scale * 10f64.powi(d as i32);
                (v - v.round()).abs() < 1e-6 * (step / scale * 10f64.powi(d as i32)).abs()
            })
        })
        .unwrap_or((-(step / scale).log10().floor()).max(0.0) as usize);
    let labels = ticks
        .iter()
        .map(|t| {
            let v = t / scale;
            // No "-0.0".
            let v = if v.abs() < 0.5 * 10f64.powi(-(decimals as i32)) {
                0.0
            } else {
                v
            };
            format!("{v:.decimals$}")
        })
        .collect();
    (labels, e)
}

/// "Nice" tick positions covering [lo, hi].
pub fn ticks(lo: f64, hi: f64, target: usize) -> Vec<f64> {
    if !(hi > lo) {
        return vec![lo];
    }
    let raw = (hi - lo) / target as f64;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 2.5, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * mag);
    let start = (lo / step).ceil() as i64;
    let end = (hi / step).floor() as i64;
    (start..=end).map(|k| k as f64 * step).collect()
}

/// Tick label: plain for moderate magnitudes, scientific otherwise.
pub fn label(v: f64, step: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if (1e-3..1e4).contains(&a) {
        let decimals = (-step.log10().floor()).max(0.0) as usize;
        format!("{v:.decimals$}")
    } else {
        let e = a.log10().floor() as i32;
        let m = v / 10f64.powi(e);
        format!("{m:.1}e{e}")
    }
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

fn header(out: &mut String, w: f64, h: f64) {
    let _ = write!(
        out,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="DejaVu Sans, Verdana, sans-serif"><rect width="100%" height="100%" fill="white"/>"#
    );
}

/// Ticks of an axis: decades (in log10 units) on a log axis, "nice" steps otherwise.
fn axis_ticks(lo: f64, hi: f64, log: bool) -> Vec<f64> {
    if log {
        let t: Vec<f64> = ((lo.ceil() as i64)..=(hi.floor() as i64))
            .map(|k| k as f64)
            .collect();
        if t.len() >= 2 {
            return t;
        }
    }
    ticks(lo, hi, 6)
}

/// A tick's label: 10^t on a log axis.
fn axis_label(t: f64, step: f64, log: bool) -> String {
    if log {
        let v = 10f64.powf(t);
        if (t - t.round()).abs() < 1e-9 {
            return label(v, v);
        }
        return format!("{v:.2e}");
    }
    label(t, step)
}

impl Plot {
    /// The figure as SVG.
    pub fn svg(&self) -> String {
        if self.xlog || self.ylog {
            // Draw the log10 of the data on linear axes, labelled in the data's units.
            let tf = |v: f64, log: bool| {
                if !log {
                    v
                } else if v > 0.0 {
                    v.log10()
                } else {
                    f64::NAN
                }
            };
            let mut p = self.clone();
            for s in &mut p.series {
                s.x = s.x.iter().map(|&x| tf(x, self.xlog)).collect();
                s.y = s.y.iter().map(|&y| tf(y, self.ylog)).collect();
            }
            p.xrange = self
                .xrange
                .map(|(a, b)| (tf(a, self.xlog), tf(b, self.xlog)));
            return p.svg_axes(self.xlog, self.ylog);
        }
        self.svg_axes(false, false)
    }

    /// Width added right of the plot for the legend (px): the longest label at about 0.57 em
    /// a character (DejaVu Sans at 15 px), its line sample and margins; none without series.
    fn legend_width(&self) -> f64 {
        let chars = self.series.iter().map(|s| s.label.chars().count()).max();
        chars.map_or(0.0, |c| 16.0 + 36.0 + 8.5 * c as f64 + 10.0)
    }

    fn svg_axes(&self, xlog: bool, ylog: bool) -> String {
        let (fs, lw, titled, _) = style().scales();
        // The data's range, error bands included.
        let (mut x0, mut x1, mut y0, mut y1) = (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        );
        for s in &self.series {
            for (k, (&x, &y)) in s.x.iter().zip(&s.y).enumerate() {
                if !(x.is_finite() && y.is_finite()) {
                    continue;
                }
                let e = s
                    .err
                    .as_ref()
                    .and_then(|e| e.get(k).copied())
                    .filter(|e| e.is_finite())
                    .unwrap_or(0.0);
                x0 = x0.min(x);
                x1 = x1.max(x);
                y0 = y0.min(y - e);
                y1 = y1.max(y + e);
            }
        }
        if let Some((a, b)) = self.xrange {
            x0 = a;
            x1 = b;
        }
        if !x0.is_finite() {
            (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
        }
        if !ylog && y0 > 0.0 && y0 < 0.5 * y1 {
            y0 = 0.0;
        }
        if xlog && x1 <= x0 {
            (x0, x1) = (x0 - 0.5, x0 + 0.5);
        }
        if y1 <= y0 {
            y1 = y0 + 1.0;
        }
        let pad = 0.05 * (y1 - y0);
        let (y0, y1) = (if y0 == 0.0 && !ylog { 0.0 } else { y0 - pad }, y1 + pad);
        let top = if titled { TOP } else { 20.0 };
        let pw = W - LEFT - RIGHT;
        let ph = H - top - BOTTOM;
        let sx = |x: f64| LEFT + (x - x0) / (x1 - x0) * pw;
        let sy = |y: f64| top + ph - (y - y0) / (y1 - y0) * ph;
        let mut o = String::new();
        header(&mut o, W + self.legend_width() * fs, H);
        if titled {
            let _ = write!(
                o,
                r#"<text x="{}" y="30" font-size="{}" text-anchor="middle">{}</text>"#,
                LEFT + pw / 2.0,
                16.0 * fs,
                esc(&self.title)
            );
        }
        // Marks behind everything: the piston's travel shaded, walls as lines.
        if !xlog {
            for m in &self.marks {
                let xa = sx(m.x.clamp(x0, x1));
                match m.to {
                    Some(to) => {
                        let xb = sx(to.clamp(x0, x1));
                        let _ = write!(
                            o,
                            r##"<rect x="{:.2}" y="{top}" width="{:.2}" height="{ph}" fill="#000000" fill-opacity="0.07"/>"##,
                            xa.min(xb),
                            (xb - xa).abs()
                        );
                        let _ = write!(
                            o,
                            r##"<text x="{:.2}" y="{}" font-size="{}" text-anchor="middle" fill="#555555">{}</text>"##,
                            0.5 * (xa + xb),
                            top + 16.0 * fs,
                            13.0 * fs,
                            esc(&m.label)
                        );
                    }
                    None => {
                        let _ = write!(
                            o,
                            r##"<line x1="{xa:.2}" y1="{top}" x2="{xa:.2}" y2="{}" stroke="#555555" stroke-width="{}" stroke-dasharray="2,3"/>"##,
                            top + ph,
                            1.5 * lw
                        );
                        let _ = write!(
                            o,
                            r##"<text x="{:.2}" y="{}" font-size="{}" text-anchor="end" fill="#555555">{}</text>"##,
                            xa - 4.0,
                            top + 16.0 * fs,
                            13.0 * fs,
                            esc(&m.label)
                        );
                    }
                }
            }
        }
        // Grid and ticks, one label format an axis.
        let xt = axis_ticks(x0, x1, xlog);
        let (xl, xe) = if xlog {
            let xs = if xt.len() > 1 { xt[1] - xt[0] } else { 1.0 };
            (xt.iter().map(|&t| axis_label(t, xs, true)).collect(), None)
        } else {
            axis_labels(&xt)
        };
        for (&t, l) in xt.iter().zip(&xl) {
            let x = sx(t);
            let _ = write!(
                o,
                r##"<line x1="{x}" y1="{top}" x2="{x}" y2="{}" stroke="#e0e0e0"/>"##,
                top + ph
            );
            let _ = write!(
                o,
                r#"<text x="{x}" y="{}" font-size="{}" text-anchor="middle">{l}</text>"#,
                top + ph + 22.0 * fs.sqrt(),
                15.0 * fs
            );
        }
        let yt = axis_ticks(y0, y1, ylog);
        let (yl, ye) = if ylog {
            let ys = if yt.len() > 1 { yt[1] - yt[0] } else { 1.0 };
            (yt.iter().map(|&t| axis_label(t, ys, true)).collect(), None)
        } else {
            axis_labels(&yt)
        };
        for (&t, l) in yt.iter().zip(&yl) {
            let y = sy(t);
            let _ = write!(
                o,
                r##"<line x1="{LEFT}" y1="{y}" x2="{}" y2="{y}" stroke="#e0e0e0"/>"##,
                LEFT + pw
            );
            let _ = write!(
                o,
                r#"<text x="{}" y="{}" font-size="{}" text-anchor="end">{l}</text>"#,
                LEFT - 8.0,
                y + 5.0,
                15.0 * fs
            );
        }
        let _ = write!(
            o,
            r#"<rect x="{LEFT}" y="{top}" width="{pw}" height="{ph}" fill="none" stroke="black"/>"#
        );
        let scaled = |label: &str, e: Option<i32>| match e {
            Some(e) => format!("{label}, ×10{}", superscript(e)),
            None => label.to_string(),
        };
        let _ = write!(
            o,
            r#"<text x="{}" y="{}" font-size="{}" text-anchor="middle">{}</text>"#,
            LEFT + pw / 2.0,
            H - 25.0,
            17.0 * fs,
            esc(&scaled(&self.xlabel, xe))
        );
        let _ = write!(
            o,
            r#"<text x="25" y="{}" font-size="{}" text-anchor="middle" transform="rotate(-90 25 {})">{}</text>"#,
            top + ph / 2.0,
            17.0 * fs,
            top + ph / 2.0,
            esc(&scaled(&self.ylabel, ye))
        );
        let inside = |x: f64, y: f64| x.is_finite() && y.is_finite() && x >= x0 && x <= x1;
        // Error bands (±1 standard error), under the curves.
        for s in &self.series {
            let Some(err) = &s.err else { continue };
            let mut run: Vec<(f64, f64, f64)> = Vec::new();
            let flush = |run: &mut Vec<(f64, f64, f64)>, o: &mut String| {
                if run.len() >= 2 {
                    let mut d = String::new();
                    for (k, &(x, y, e)) in run.iter().enumerate() {
                        let _ = write!(
                            d,
                            "{}{:.2},{:.2} ",
                            if k == 0 { "M" } else { "L" },
                            sx(x),
                            sy(y + e)
                        );
                    }
                    for &(x, y, e) in run.iter().rev() {
                        let _ = write!(d, "L{:.2},{:.2} ", sx(x), sy(y - e));
                    }
                    let _ = write!(
                        o,
                        r#"<path class="err" d="{d}Z" fill="{}" fill-opacity="0.22" stroke="none"/>"#,
                        s.color
                    );
                }
                run.clear();
            };
            for (k, (&x, &y)) in s.x.iter().zip(&s.y).enumerate() {
                match err.get(k) {
                    Some(&e) if e.is_finite() && inside(x, y) => run.push((x, y, e)),
                    _ => flush(&mut run, &mut o),
                }
            }
            flush(&mut run, &mut o);
        }
        // Curves.
        for s in &self.series {
            let mut d = String::new();
            let mut pen = false;
            for (&x, &y) in s.x.iter().zip(&s.y) {
                if !inside(x, y) {
                    pen = false;
                    continue;
                }
                let _ = write!(
                    d,
                    "{}{:.2},{:.2} ",
                    if pen { "L" } else { "M" },
                    sx(x),
                    sy(y)
                );
                pen = true;
            }
            let dash = if s.dashed {
                r#" stroke-dasharray="7,5""#
            } else {
                ""
            };
            let _ = write!(
                o,
                r#"<path d="{d}" fill="none" stroke="{}" stroke-width="{}"{dash}/>"#,
                s.color,
                2.2 * lw
            );
            if s.markers {
                for (&x, &y) in s.x.iter().zip(&s.y) {
                    if inside(x, y) {
                        let _ = write!(
                            o,
                            r#"<circle cx="{:.2}" cy="{:.2}" r="{}" fill="{}"/>"#,
                            sx(x),
                            sy(y),
                            3.5 * lw,
                            s.color
                        );
                    }
                }
            }
        }
        // Legend: a column right of the plot area, so it never covers a curve; rows shrink
        // when many series would not fit the plot's height.
        let lx = LEFT + pw + 16.0;
        let rows = self.series.len().max(1) as f64;
        let (step, size) = if 24.0 * fs * rows <= ph {
            (24.0 * fs, 15.0 * fs)
        } else {
            ((ph / rows).max(10.0), 12.0)
        };
        for (k, s) in self.series.iter().enumerate() {
            let y = top + 12.0 + step * k as f64;
            let dash = if s.dashed {
                r#" stroke-dasharray="7,5""#
            } else {
                ""
            };
            let _ = write!(
                o,
                r#"<line x1="{lx}" y1="{y}" x2="{}" y2="{y}" stroke="{}" stroke-width="{}"{dash}/>"#,
                lx + 28.0,
                s.color,
                2.5 * lw
            );
            let _ = write!(
                o,
                r#"<text x="{}" y="{}" font-size="{size}">{}</text>"#,
                lx + 36.0,
                y + 5.0,
                esc(&s.label)
            );
        }
        o.push_str("</svg>");
        o
    }
}

/// A snapshot of the box: disks, the piston and lid as solid lines, periodic edges dotted
/// (the paper's Fig. 4). Lengths in metres; `y` in the piston frame (top position y = 0).
#[allow(clippy::too_many_arguments)] // the drawing's inputs, each plain data
pub fn snapshot_svg(
    title: &str,
    width: f64,
    lid: f64,
    piston_y: f64,
    amplitude: f64,
    diameter: f64,
    x: &[f64],
    y: &[f64],
) -> String {
    let (fs, _, titled, _) = style().scales();
    let y_lo = -amplitude;
    let box_h = lid - y_lo;
    let scale = ((W - 40.0) / width).min(1600.0 / box_h.max(1e-9));
    let top = if titled { 50.0 } else { 15.0 };
    let w = width * scale + 40.0;
    let h = box_h * scale + top + 50.0;
    let px = |v: f64| 20.0 + v * scale;
    let py = |v: f64| top + (lid - v) * scale;
    let mut o = String::new();
    header(&mut o, w, h);
    if titled {
        let _ = write!(
            o,
            r#"<text x="{}" y="30" font-size="{}" text-anchor="middle">{}</text>"#,
            w / 2.0,
            18.0 * fs,
            esc(title)
        );
    }
    // A scale bar below the box: 1 cm (10 cm for a box wider than a metre).
    let bar = if width > 1.0 { 0.1 } else { 0.01 };
    let yb = py(y_lo) + 25.0;
    let _ = write!(
        o,
        r#"<line class="scale" x1="{:.2}" y1="{yb:.2}" x2="{:.2}" y2="{yb:.2}" stroke="black" stroke-width="3"/><text x="{:.2}" y="{:.2}" font-size="{}">{} cm</text>"#,
        px(0.0),
        px(bar),
        px(bar) + 8.0,
        yb + 5.0,
        14.0 * fs,
        if bar < 0.05 { 1 } else { 10 }
    );
    let _ = write!(
        o,
        r##"<line x1="{}" y1="{}" x2="{}" y2="{}" stroke="#888" stroke-dasharray="3,4"/>"##,
        px(0.0),
        py(lid),
        px(0.0),
        py(y_lo)
    );
    let _ = write!(
        o,
        r##"<line x1="{}" y1="{}" x2="{}" y2="{}" stroke="#888" stroke-dasharray="3,4"/>"##,
        px(width),
        py(lid),
        px(width),
        py(y_lo)
    );
    let _ = write!(
        o,
        r#"<line x1="{}" y1="{}" x2="{}" y2="{}" stroke="black" stroke-width="3"/>"#,
        px(0.0),
        py(lid),
        px(width),
        py(lid)
    );
    let _ = write!(
        o,
        r##"<line x1="{}" y1="{}" x2="{}" y2="{}" stroke="#D55E00" stroke-width="3"/>"##,
        px(0.0),
        py(piston_y),
        px(width),
        py(piston_y)
    );
    let r = 0.5 * diameter * scale;
    for (&cx, &cy) in x.iter().zip(y) {
        let _ = write!(
            o,
            r##"<circle cx="{:.2}" cy="{:.2}" r="{r:.2}" fill="#0072B2" fill-opacity="0.85"/>"##,
            px(cx),
            py(cy)
        );
    }
    o.push_str("</svg>");
    o
}

/// Errors writing a figure.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    #[error("{path}: {why}")]
    Write { path: String, why: String },
}

/// Write `stem.svg` and `stem.png` (rasterised with the bundled font).
pub fn save(svg: &str, dir: &Path, stem: &str) -> Result<(), PlotError> {
    let err = |p: &Path, why: String| PlotError::Write {
        path: p.display().to_string(),
        why,
    };
    let svg_path = dir.join(format!("{stem}.svg"));
    std::fs::write(&svg_path, svg).map_err(|e| err(&svg_path, e.to_string()))?;
    let png_path = dir.join(format!("{stem}.png"));
    let mut opt = resvg::usvg::Options::default();
    opt.fontdb_mut().load_font_data(FONT.to_vec());
    opt.font_family = "DejaVu Sans".into();
    let tree = resvg::usvg::Tree::from_str(svg, &opt).map_err(|e| err(&svg_path, e.to_string()))?;
    let (_, _, _, k) = style().scales();
    let size = tree.size().to_int_size();
    let (pw, ph) = (
        (size.width() as f32 * k).round() as u32,
        (size.height() as f32 * k).round() as u32,
    );
    let mut pixmap = resvg::tiny_skia::Pixmap::new(pw, ph)
        .ok_or_else(|| err(&png_path, "empty figure".into()))?;
    resvg::render(
        &tree,
        resvg::tiny_skia::Transform::from_scale(k, k),
        &mut pixmap.as_mut(),
    );
    pixmap
        .save_png(&png_path)
        .map_err(|e| err(&png_path, e.to_string()))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One label format an axis (issue 31, item 6): small values share one power of ten,
    /// moderate ones the decimals their step needs, and zero is written like the others.
    #[test]
    fn an_axis_has_one_tick_format() {
        let (l, e) = axis_labels(&[0.0, 2e-4, 4e-4, 6e-4, 8e-4]);
        assert_eq!(
            (l, e),
            (
                vec!["0", "2", "4", "6", "8"]
                    .into_iter()
                    .map(String::from)
                    .collect(),
                Some(-4)
            )
        );
        let (l, e) = axis_labels(&[0.0, 0.2, 0.4]);
        assert_eq!(l, ["0.0", "0.2", "0.4"]);
        assert_eq!(e, None);
        let (l, _) = axis_labels(&[-20.0, -10.0, 0.0, 10.0, 20.0]);
        assert_eq!(l, ["-20", "-10", "0", "10", "20"]);
        let (l, e) = axis_labels(&[0.0, 2.5e4, 5e4]);
        assert_eq!(
            (l, e),
            (vec!["0.0".into(), "2.5".into(), "5.0".into()], Some(4))
        );
        assert_eq!(superscript(-12), "⁻¹²");
    }

    #[test]
    fn ticks_are_nice_and_cover_the_range() {
        assert_eq!(
            ticks(0.0, 1.0, 5),
            vec![0.0, 0.2, 0.4, 0.6000000000000001, 0.8, 1.0]
        );
        let t = ticks(-0.025, 0.025, 6);
        assert!(t.first().unwrap() >= &-0.025 && t.last().unwrap() <= &0.025 && t.len() >= 4);
    }

    /// A PNG is produced with text drawn from the bundled font: some dark pixels exist in the
    /// title band (text), with no system fonts involved.
    #[test]
    fn png_renders_text_with_the_bundled_font() {
        let p = Plot {
            title: "Kinetic energy".into(),
            xlabel: "phase".into(),
            ylabel: "E (J)".into(),
            series: vec![Series {
                label: "a".into(),
                x: vec![0.0, 1.0],
                y: vec![1.0, 2.0],
                color: PALETTE[0].into(),
                dashed: false,
                markers: true,
                err: None,
            }],
            xrange: None,
            ..Default::default()
        };
        let dir = std::env::temp_dir().join(format!("vibrobox-plot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        save(&p.svg(), &dir, "t").unwrap();
        let png = std::fs::read(dir.join("t.png")).unwrap();
        assert_eq!(&png[1..4], b"PNG");
        let mut opt = resvg::usvg::Options::default();
        opt.fontdb_mut().load_font_data(FONT.to_vec());
        let tree = resvg::usvg::Tree::from_str(&p.svg(), &opt).unwrap();
        let size = tree.size();
        let mut pm =
            resvg::tiny_skia::Pixmap::new(size.width() as u32, size.height() as u32).unwrap();
        resvg::render(
            &tree,
            resvg::tiny_skia::Transform::default(),
            &mut pm.as_mut(),
        );
        let dark = (10..40)
            .flat_map(|y| (300..500).map(move |x| (x, y)))
            .filter(|&(x, y)| pm.pixel(x, y).unwrap().red() < 100)
            .count();
        assert!(dark > 50, "title text rendered ({dark} dark pixels)");
    }

    /// The legend sits right of the plot area (so it covers no curve), and the canvas widens
    /// to hold its longest label.
    #[test]
    fn the_legend_is_outside_the_plot_area() {
        let series = |label: &str| Series {
            label: label.into(),
            x: vec![0.0, 1.0],
            y: vec![1.0, 2.0],
            color: PALETTE[0].into(),
            dashed: false,
            markers: false,
            err: None,
        };
        let p = Plot {
            title: "t".into(),
            series: (0..12).map(|k| series(&format!("V = {k} m/s"))).collect(),
            ..Default::default()
        };
        let svg = p.svg();
        let right = W - RIGHT;
        let width: f64 = svg
            .split("width=\"")
            .nth(1)
            .and_then(|s| s.split('"').next())
            .unwrap()
            .parse()
            .unwrap();
        assert!(width > W + 8.5 * 10.0, "canvas {width}");
        let legend: Vec<f64> = svg
            .split("<text x=\"")
            .skip(1)
            .filter(|t| t.contains("m/s</text>"))
            .map(|t| t.split('"').next().unwrap().parse().unwrap())
            .collect();
        assert_eq!(legend.len(), 12);
        assert!(legend.iter().all(|&x| x > right && x < width), "{legend:?}");
    }

    /// Log axes: decade ticks labelled in the data's units, the data placed by its log10, and
    /// non-positive values left out.
    #[test]
    fn log_axes_have_decade_ticks() {
        let p = Plot {
            title: "t".into(),
            series: vec![Series {
                label: "a".into(),
                x: vec![1e-3, 1e-2, 1e-1, 0.0],
                y: vec![1e-6, 1e-4, 1e-2, 1.0],
                color: PALETTE[0].into(),
                dashed: false,
                markers: true,
                err: None,
            }],
            xlog: true,
            ylog: true,
            ..Default::default()
        };
        let svg = p.svg();
        for label in [
            ">0.001<", ">0.01<", ">0.1<", ">1.0e-6<", ">1.0e-4<", ">0.01<",
        ] {
            assert!(svg.contains(label), "{label} missing");
        }
        // Three markers: the point at x = 0 has no logarithm.
        assert_eq!(svg.matches("<circle").count(), 3);
    }
}
