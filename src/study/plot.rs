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
        let pts = self
            .series
            .iter()
            .flat_map(|s| s.x.iter().zip(&s.y))
            .filter(|(x, y)| x.is_finite() && y.is_finite());
        let (mut x0, mut x1, mut y0, mut y1) = (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        );
        for (&x, &y) in pts {
            x0 = x0.min(x);
            x1 = x1.max(x);
            y0 = y0.min(y);
            y1 = y1.max(y);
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
        let pw = W - LEFT - RIGHT;
        let ph = H - TOP - BOTTOM;
        let sx = |x: f64| LEFT + (x - x0) / (x1 - x0) * pw;
        let sy = |y: f64| TOP + ph - (y - y0) / (y1 - y0) * ph;
        let mut o = String::new();
        header(&mut o, W + self.legend_width(), H);
        let _ = write!(
            o,
            r#"<text x="{}" y="30" font-size="16" text-anchor="middle">{}</text>"#,
            LEFT + pw / 2.0,
            esc(&self.title)
        );
        // Grid and ticks.
        let xt = axis_ticks(x0, x1, xlog);
        let xs = if xt.len() > 1 { xt[1] - xt[0] } else { 1.0 };
        for &t in &xt {
            let x = sx(t);
            let _ = write!(
                o,
                r##"<line x1="{x}" y1="{TOP}" x2="{x}" y2="{}" stroke="#e0e0e0"/>"##,
                TOP + ph
            );
            let _ = write!(
                o,
                r#"<text x="{x}" y="{}" font-size="15" text-anchor="middle">{}</text>"#,
                TOP + ph + 22.0,
                axis_label(t, xs, xlog)
            );
        }
        let yt = axis_ticks(y0, y1, ylog);
        let ys = if yt.len() > 1 { yt[1] - yt[0] } else { 1.0 };
        for &t in &yt {
            let y = sy(t);
            let _ = write!(
                o,
                r##"<line x1="{LEFT}" y1="{y}" x2="{}" y2="{y}" stroke="#e0e0e0"/>"##,
                LEFT + pw
            );
            let _ = write!(
                o,
                r#"<text x="{}" y="{}" font-size="15" text-anchor="end">{}</text>"#,
                LEFT - 8.0,
                y + 5.0,
                axis_label(t, ys, ylog)
            );
        }
        let _ = write!(
            o,
            r#"<rect x="{LEFT}" y="{TOP}" width="{pw}" height="{ph}" fill="none" stroke="black"/>"#
        );
        let _ = write!(
            o,
            r#"<text x="{}" y="{}" font-size="17" text-anchor="middle">{}</text>"#,
            LEFT + pw / 2.0,
            H - 25.0,
            esc(&self.xlabel)
        );
        let _ = write!(
            o,
            r#"<text x="25" y="{}" font-size="17" text-anchor="middle" transform="rotate(-90 25 {})">{}</text>"#,
            TOP + ph / 2.0,
            TOP + ph / 2.0,
            esc(&self.ylabel)
        );
        // Curves.
        for s in &self.series {
            let mut d = String::new();
            let mut pen = false;
            for (&x, &y) in s.x.iter().zip(&s.y) {
                if !(x.is_finite() && y.is_finite()) || x < x0 || x > x1 {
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
                r#"<path d="{d}" fill="none" stroke="{}" stroke-width="2.2"{dash}/>"#,
                s.color
            );
            if s.markers {
                for (&x, &y) in s.x.iter().zip(&s.y) {
                    if x.is_finite() && y.is_finite() && x >= x0 && x <= x1 {
                        let _ = write!(
                            o,
                            r#"<circle cx="{:.2}" cy="{:.2}" r="3.5" fill="{}"/>"#,
                            sx(x),
                            sy(y),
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
        let (step, size) = if 24.0 * rows <= ph {
            (24.0, 15.0)
        } else {
            ((ph / rows).max(10.0), 12.0)
        };
        for (k, s) in self.series.iter().enumerate() {
            let y = TOP + 12.0 + step * k as f64;
            let dash = if s.dashed {
                r#" stroke-dasharray="7,5""#
            } else {
                ""
            };
            let _ = write!(
                o,
                r#"<line x1="{lx}" y1="{y}" x2="{}" y2="{y}" stroke="{}" stroke-width="2.5"{dash}/>"#,
                lx + 28.0,
                s.color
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
    let y_lo = -amplitude;
    let box_h = lid - y_lo;
    let scale = ((W - 40.0) / width).min(1600.0 / box_h.max(1e-9));
    let w = width * scale + 40.0;
    let h = box_h * scale + 70.0;
    let px = |v: f64| 20.0 + v * scale;
    let py = |v: f64| 50.0 + (lid - v) * scale;
    let mut o = String::new();
    header(&mut o, w, h);
    let _ = write!(
        o,
        r#"<text x="{}" y="30" font-size="18" text-anchor="middle">{}</text>"#,
        w / 2.0,
        esc(title)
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
    let size = tree.size().to_int_size();
    let mut pixmap = resvg::tiny_skia::Pixmap::new(size.width(), size.height())
        .ok_or_else(|| err(&png_path, "empty figure".into()))?;
    resvg::render(
        &tree,
        resvg::tiny_skia::Transform::default(),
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
