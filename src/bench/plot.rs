//! Log-log plots of error against time, drawn once as a list of shapes and
//! written both as SVG and as PNG (a small built-in bitmap font, so a user
//! without an SVG viewer sees the same figure). No plotting dependency.
//!
//! Axes fit the data (padded, not rounded out to whole decades), with
//! labelled ticks at decades or, over short ranges, at 1-2-5 steps; each
//! point can carry a short label (its setting), placed where it overlaps no
//! other label or marker, or left out.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::{Context, Result};
use hair_shade::Image;

/// One labelled line of points `(x, y)`; points with a non-positive or
/// non-finite coordinate cannot sit on log axes and are skipped.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend text.
    pub label: String,
    /// The points, drawn joined in order.
    pub points: Vec<(f64, f64)>,
}

/// A log-log figure: title, axis labels, series and optional point labels.
#[derive(Debug, Clone, Default)]
pub struct Figure {
    /// Title above the plot.
    pub title: String,
    /// Horizontal axis label.
    pub x_label: String,
    /// Vertical axis label.
    pub y_label: String,
    /// The lines, one colour each.
    pub series: Vec<Series>,
    /// Per series, one label per point (empty: none). Series whose name
    /// ends in a dashed-guide marker are not labelled.
    pub point_labels: Vec<Vec<String>>,
    /// Series (by index) drawn as dashed guides without markers.
    pub guides: Vec<usize>,
}

const W: f64 = 640.0;
const H: f64 = 440.0;
const LEFT: f64 = 74.0;
const TOP: f64 = 36.0;
const BOTTOM: f64 = 52.0;
/// Text size of tick labels, legend and axis labels (px).
const TEXT: f64 = 11.0;
/// Text size of point labels (px).
const SMALL: f64 = 10.0;
/// Width of one character of the monospace font, per px of size (DejaVu
/// Sans Mono is 0.602 em; the bitmap font advances 7 px at 11 px).
const CHAR_EM: f64 = 0.64;
const COLOURS: [[u8; 3]; 6] = [
    [0x1f, 0x77, 0xb4],
    [0xd6, 0x27, 0x28],
    [0x2c, 0xa0, 0x2c],
    [0xff, 0x7f, 0x0e],
    [0x94, 0x67, 0xbd],
    [0x8c, 0x56, 0x4b],
];
const INK: [u8; 3] = [0x22, 0x22, 0x22];
const FRAME: [u8; 3] = [0x44, 0x44, 0x44];
const GRID: [u8; 3] = [0xdd, 0xdd, 0xdd];
const FAINT: [u8; 3] = [0x99, 0x99, 0x99];

/// Horizontal anchoring of a text.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Anchor {
    Start,
    Middle,
    End,
}

/// One drawn shape, in pixels of the `W` x `H` canvas.
#[derive(Debug, Clone)]
enum Shape {
    Line {
        a: (f64, f64),
        b: (f64, f64),
        colour: [u8; 3],
        width: f64,
        dashed: bool,
    },
    Dot {
        c: (f64, f64),
        r: f64,
        colour: [u8; 3],
    },
    Text {
        at: (f64, f64),
        text: String,
        size: f64,
        anchor: Anchor,
        /// Rotated 90 degrees counter-clockwise about `at`.
        vertical: bool,
        colour: [u8; 3],
    },
}

fn usable(p: &(f64, f64)) -> bool {
    p.0.is_finite() && p.1.is_finite() && p.0 > 0.0 && p.1 > 0.0
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

fn text_width(text: &str, size: f64) -> f64 {
    text.chars().count() as f64 * size * CHAR_EM
}

/// A log axis: the visible range of log10 values and its labelled and
/// unlabelled ticks.
#[derive(Debug, Clone, PartialEq)]
struct Axis {
    lo: f64,
    hi: f64,
    /// Labelled tick values.
    major: Vec<f64>,
    /// Unlabelled tick values.
    minor: Vec<f64>,
}

impl Axis {
    /// Fits `[min, max]` (positive) with a margin; at least 0.6 decade.
    fn fit(min: f64, max: f64) -> Self {
        let (a, b) = (min.log10(), max.log10());
        let span = (b - a).max(0.0);
        let pad = 0.06 * span + 0.08;
        let (mut lo, mut hi) = (a - pad, b + pad);
        if hi - lo < 0.6 {
            let mid = 0.5 * (lo + hi);
            (lo, hi) = (mid - 0.3, mid + 0.3);
        }
        let inside = |v: f64| (lo..=hi).contains(&v.log10());
        let candidates = |mantissas: &[f64]| -> Vec<f64> {
            let mut out = Vec::new();
            for d in (lo.floor() as i32)..=(hi.ceil() as i32) {
                for &m in mantissas {
                    let v = m * 10f64.powi(d);
                    if inside(v) {
                        out.push(v);
                    }
                }
            }
            out
        };
        let decades = candidates(&[1.0]);
        let major = if decades.len() >= 3 {
            decades
        } else if candidates(&[1.0, 2.0, 5.0]).len() >= 3 {
            candidates(&[1.0, 2.0, 5.0])
        } else {
            candidates(&[1.0, 1.5, 2.0, 3.0, 5.0, 7.0])
        };
        let minor = if hi - lo <= 5.0 {
            candidates(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0])
                .into_iter()
                .filter(|v| !major.iter().any(|m| (m / v - 1.0).abs() < 1e-9))
                .collect()
        } else {
            Vec::new()
        };
        Self { lo, hi, major, minor }
    }

    /// Position of `v` in `[0, 1]` along the axis.
    fn frac(&self, v: f64) -> f64 {
        (v.log10() - self.lo) / (self.hi - self.lo)
    }
}

/// A tick value in few characters: plain between 0.0001 and 99999, else
/// `2e-5` style.
fn tick_label(v: f64) -> String {
    let d = v.log10().floor();
    let m = v / 10f64.powf(d);
    let (m, d) = if m >= 9.95 { (1.0, d + 1.0) } else { (m, d) };
    let mant = if (m - m.round()).abs() < 0.05 {
        format!("{}", m.round())
    } else {
        format!("{m:.1}")
    };
    if (-4.0..5.0).contains(&d) {
        let digits = (usize::from(mant.contains('.')) as i64 - d as i64).max(0) as usize;
        let s = format!("{:.*}", digits, v);
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    } else {
        format!("{mant}e{d}")
    }
}

/// Axis-aligned box `(x0, y0, x1, y1)`.
type Rect = (f64, f64, f64, f64);

fn overlap(a: &Rect, b: &Rect) -> bool {
    a.0 < b.2 && b.0 < a.2 && a.1 < b.3 && b.1 < a.3
}

/// Whether segment `s` passes through `r` (sampled every 2 px).
fn crosses(s: &((f64, f64), (f64, f64)), r: &Rect) -> bool {
    let ((ax, ay), (bx, by)) = *s;
    let n = ((bx - ax).hypot(by - ay) / 2.0).ceil().max(1.0) as usize;
    (0..=n).any(|k| {
        let t = k as f64 / n as f64;
        let (x, y) = (ax + t * (bx - ax), ay + t * (by - ay));
        x > r.0 && x < r.2 && y > r.1 && y < r.3
    })
}

impl Figure {
    /// A figure without point labels.
    pub fn new(title: &str, x_label: &str, y_label: &str, series: Vec<Series>) -> Self {
        Self {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            series,
            ..Self::default()
        }
    }

    /// Lays the figure out as shapes.
    fn shapes(&self) -> Vec<Shape> {
        let mut out = Vec::new();
        let text = |out: &mut Vec<Shape>, at, s: &str, size, anchor, colour| {
            out.push(Shape::Text {
                at,
                text: s.to_string(),
                size,
                anchor,
                vertical: false,
                colour,
            });
        };
        let legend_w = self
            .series
            .iter()
            .map(|s| text_width(&s.label, TEXT))
            .fold(60.0, f64::max)
            .min(230.0);
        let right = legend_w + 50.0;
        let (pw, ph) = (W - LEFT - right, H - TOP - BOTTOM);
        text(
            &mut out,
            (LEFT + pw / 2.0, 22.0),
            &self.title,
            13.0,
            Anchor::Middle,
            INK,
        );
        let all: Vec<(f64, f64)> = self
            .series
            .iter()
            .flat_map(|s| s.points.iter().copied())
            .filter(usable)
            .collect();
        let frame = [
            ((LEFT, TOP), (LEFT + pw, TOP)),
            ((LEFT + pw, TOP), (LEFT + pw, TOP + ph)),
            ((LEFT + pw, TOP + ph), (LEFT, TOP + ph)),
            ((LEFT, TOP + ph), (LEFT, TOP)),
        ];
        if all.is_empty() {
            text(
                &mut out,
                (LEFT + pw / 2.0, TOP + ph / 2.0),
                "no data",
                TEXT,
                Anchor::Middle,
                INK,
            );
            return out;
        }
        let fold = |pick: fn(&(f64, f64)) -> f64| {
            all.iter()
                .map(pick)
                .fold((f64::INFINITY, 0.0f64), |(lo, hi), v| (lo.min(v), hi.max(v)))
        };
        let ((x0, x1), (y0, y1)) = (fold(|p| p.0), fold(|p| p.1));
        let (xa, ya) = (Axis::fit(x0, x1), Axis::fit(y0, y1));
        let px = |x: f64| LEFT + xa.frac(x) * pw;
        let py = |y: f64| TOP + ph - ya.frac(y) * ph;
        for (v, major) in xa
            .major
            .iter()
            .map(|v| (v, true))
            .chain(xa.minor.iter().map(|v| (v, false)))
        {
            let x = px(*v);
            if major {
                out.push(Shape::Line {
                    a: (x, TOP),
                    b: (x, TOP + ph),
                    colour: GRID,
                    width: 1.0,
                    dashed: false,
                });
                text(
                    &mut out,
                    (x, TOP + ph + 16.0),
                    &tick_label(*v),
                    TEXT,
                    Anchor::Middle,
                    INK,
                );
            }
            out.push(Shape::Line {
                a: (x, TOP + ph),
                b: (x, TOP + ph - if major { 6.0 } else { 3.0 }),
                colour: FRAME,
                width: 1.0,
                dashed: false,
            });
        }
        let mut widest_y = 0.0f64;
        for (v, major) in ya
            .major
            .iter()
            .map(|v| (v, true))
            .chain(ya.minor.iter().map(|v| (v, false)))
        {
            let y = py(*v);
            if major {
                out.push(Shape::Line {
                    a: (LEFT, y),
                    b: (LEFT + pw, y),
                    colour: GRID,
                    width: 1.0,
                    dashed: false,
                });
                let label = tick_label(*v);
                widest_y = widest_y.max(text_width(&label, TEXT));
                text(&mut out, (LEFT - 6.0, y + 4.0), &label, TEXT, Anchor::End, INK);
            }
            out.push(Shape::Line {
                a: (LEFT, y),
                b: (LEFT + if major { 6.0 } else { 3.0 }, y),
                colour: FRAME,
                width: 1.0,
                dashed: false,
            });
        }
        for (a, b) in frame {
            out.push(Shape::Line {
                a,
                b,
                colour: FRAME,
                width: 1.0,
                dashed: false,
            });
        }
        text(
            &mut out,
            (LEFT + pw / 2.0, H - 14.0),
            &self.x_label,
            TEXT,
            Anchor::Middle,
            INK,
        );
        let yl = (LEFT - 14.0 - widest_y).max(12.0);
        out.push(Shape::Text {
            at: (yl, TOP + ph / 2.0),
            text: self.y_label.clone(),
            size: TEXT,
            anchor: Anchor::Middle,
            vertical: true,
            colour: INK,
        });
        // Lines, then markers, then point labels clear of every marker and
        // label (and of the lines when possible).
        let mut markers: Vec<Rect> = Vec::new();
        let mut segments: Vec<((f64, f64), (f64, f64))> = Vec::new();
        let mut labelled: Vec<(f64, f64, String, [u8; 3])> = Vec::new();
        for (i, ser) in self.series.iter().enumerate() {
            let colour = COLOURS[i % COLOURS.len()];
            let guide = self.guides.contains(&i);
            let pts: Vec<(usize, (f64, f64))> = ser
                .points
                .iter()
                .copied()
                .enumerate()
                .filter(|(_, p)| usable(p))
                .collect();
            for w in pts.windows(2) {
                let (a, b) = ((px(w[0].1.0), py(w[0].1.1)), (px(w[1].1.0), py(w[1].1.1)));
                segments.push((a, b));
                out.push(Shape::Line {
                    a,
                    b,
                    colour: if guide { FAINT } else { colour },
                    width: if guide { 1.0 } else { 1.5 },
                    dashed: guide,
                });
            }
            if guide {
                continue;
            }
            for &(k, (x, y)) in &pts {
                let c = (px(x), py(y));
                out.push(Shape::Dot { c, r: 3.5, colour });
                markers.push((c.0 - 6.0, c.1 - 6.0, c.0 + 6.0, c.1 + 6.0));
                if let Some(l) = self.point_labels.get(i).and_then(|l| l.get(k)) {
                    labelled.push((c.0, c.1, l.clone(), colour));
                }
            }
        }
        let plot_box = (LEFT + 2.0, TOP + 2.0, LEFT + pw - 2.0, TOP + ph - 2.0);
        let mut taken: Vec<Rect> = markers.clone();
        for (x, y, label, colour) in labelled {
            let w = text_width(&label, SMALL);
            let h = SMALL;
            // Right-above, right-below, left-above, left-below, above, below.
            let spots = [
                (x + 6.0, y - 5.0, Anchor::Start),
                (x + 6.0, y + 5.0 + h, Anchor::Start),
                (x - 6.0, y - 5.0, Anchor::End),
                (x - 6.0, y + 5.0 + h, Anchor::End),
                (x, y - 7.0, Anchor::Middle),
                (x, y + 7.0 + h, Anchor::Middle),
            ];
            let fits = |avoid_lines: bool| {
                spots.iter().find_map(|&(tx, ty, anchor)| {
                    let x0 = match anchor {
                        Anchor::Start => tx,
                        Anchor::Middle => tx - w / 2.0,
                        Anchor::End => tx - w,
                    };
                    let r = (x0, ty - h + 1.0, x0 + w, ty + 2.0);
                    let inside =
                        r.0 >= plot_box.0 && r.1 >= plot_box.1 && r.2 <= plot_box.2 && r.3 <= plot_box.3;
                    let on_label = taken.iter().any(|t| overlap(t, &r));
                    let on_line = avoid_lines && segments.iter().any(|s| crosses(s, &r));
                    let clear = !on_label && !on_line;
                    (inside && clear).then_some((tx, ty, anchor, r))
                })
            };
            let placed = fits(true).or_else(|| fits(false));
            if let Some((tx, ty, anchor, r)) = placed {
                taken.push(r);
                text(&mut out, (tx, ty), &label, SMALL, anchor, colour);
            }
        }
        // Legend, right of the plot.
        let lx = LEFT + pw + 14.0;
        for (i, ser) in self.series.iter().enumerate() {
            let colour = COLOURS[i % COLOURS.len()];
            let ly = TOP + 10.0 + 18.0 * i as f64;
            if self.guides.contains(&i) {
                out.push(Shape::Line {
                    a: (lx - 6.0, ly),
                    b: (lx + 6.0, ly),
                    colour: FAINT,
                    width: 1.0,
                    dashed: true,
                });
            } else {
                out.push(Shape::Dot {
                    c: (lx, ly),
                    r: 4.0,
                    colour,
                });
            }
            text(
                &mut out,
                (lx + 10.0, ly + 4.0),
                &ser.label,
                TEXT,
                Anchor::Start,
                INK,
            );
        }
        out
    }

    /// The figure as SVG text. An empty figure (no usable point) is still
    /// a valid SVG that says so.
    pub fn to_svg(&self) -> String {
        let hex = |c: [u8; 3]| format!("#{:02x}{:02x}{:02x}", c[0], c[1], c[2]);
        let mut s = String::new();
        let _ = writeln!(
            s,
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" viewBox="0 0 {W} {H}" font-family="DejaVu Sans Mono, Menlo, Consolas, monospace">"#
        );
        let _ = writeln!(s, r#"<rect width="{W}" height="{H}" fill="white"/>"#);
        for shape in self.shapes() {
            match shape {
                Shape::Line {
                    a,
                    b,
                    colour,
                    width,
                    dashed,
                } => {
                    let _ = writeln!(
                        s,
                        r#"<line x1="{:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}" stroke="{}" stroke-width="{width}"{}/>"#,
                        a.0,
                        a.1,
                        b.0,
                        b.1,
                        hex(colour),
                        if dashed { r#" stroke-dasharray="5 4""# } else { "" }
                    );
                }
                Shape::Dot { c, r, colour } => {
                    let _ = writeln!(
                        s,
                        r#"<circle cx="{:.1}" cy="{:.1}" r="{r}" fill="{}"/>"#,
                        c.0,
                        c.1,
                        hex(colour)
                    );
                }
                Shape::Text {
                    at,
                    text,
                    size,
                    anchor,
                    vertical,
                    colour,
                } => {
                    let anchor = match anchor {
                        Anchor::Start => "start",
                        Anchor::Middle => "middle",
                        Anchor::End => "end",
                    };
                    let rotate = if vertical {
                        format!(r#" transform="rotate(-90 {:.1} {:.1})""#, at.0, at.1)
                    } else {
                        String::new()
                    };
                    let _ = writeln!(
                        s,
                        r#"<text x="{:.1}" y="{:.1}" font-size="{size}" text-anchor="{anchor}" fill="{}"{rotate}>{}</text>"#,
                        at.0,
                        at.1,
                        hex(colour),
                        escape(&text)
                    );
                }
            }
        }
        s += "</svg>\n";
        s
    }

    /// The figure as an image (same layout as the SVG; text in the
    /// built-in bitmap font, one size).
    pub fn to_image(&self) -> Image {
        let mut canvas = Canvas::new(W as usize, H as usize);
        for shape in self.shapes() {
            match shape {
                Shape::Line {
                    a,
                    b,
                    colour,
                    width,
                    dashed,
                } => {
                    if dashed {
                        let len = ((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt();
                        let n = (len / 9.0).ceil().max(1.0) as usize;
                        for k in 0..n {
                            let t0 = k as f64 / n as f64;
                            let t1 = t0 + 5.0 / 9.0 / n as f64;
                            let at = |t: f64| (a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1));
                            canvas.line(at(t0), at(t1), width, colour);
                        }
                    } else {
                        canvas.line(a, b, width, colour);
                    }
                }
                Shape::Dot { c, r, colour } => canvas.dot(c, r, colour),
                Shape::Text {
                    at,
                    text,
                    anchor,
                    vertical,
                    colour,
                    ..
                } => canvas.text(at, &text, anchor, vertical, colour),
            }
        }
        canvas.image
    }

    /// Writes `stem.svg` and `stem.png`; returns their paths.
    pub fn write(&self, stem: &Path) -> Result<[std::path::PathBuf; 2]> {
        let svg = stem.with_extension("svg");
        std::fs::write(&svg, self.to_svg()).with_context(|| format!("{}: cannot write", svg.display()))?;
        let png = stem.with_extension("png");
        self.to_image()
            .write_png(&png)
            .with_context(|| format!("{}: cannot write", png.display()))?;
        Ok([svg, png])
    }
}

/// The plot as SVG text (no point labels): see [`Figure::to_svg`].
pub fn loglog_svg(title: &str, x_label: &str, y_label: &str, series: &[Series]) -> String {
    Figure::new(title, x_label, y_label, series.to_vec()).to_svg()
}

/// An anti-aliased raster canvas (linear RGB, white background).
struct Canvas {
    image: Image,
}

fn linear(c: [u8; 3]) -> [f32; 3] {
    c.map(|v| {
        let s = f32::from(v) / 255.0;
        if s <= 0.040_45 {
            s / 12.92
        } else {
            ((s + 0.055) / 1.055).powf(2.4)
        }
    })
}

impl Canvas {
    fn new(w: usize, h: usize) -> Self {
        Self {
            image: Image::filled(w as u32, h as u32, [1.0; 3]),
        }
    }

    /// Blends `colour` at pixel `(x, y)` with coverage `a` in `[0, 1]`.
    fn blend(&mut self, x: i64, y: i64, colour: [f32; 3], a: f64) {
        let (w, h) = (i64::from(self.image.width), i64::from(self.image.height));
        if a <= 0.0 || x < 0 || y < 0 || x >= w || y >= h {
            return;
        }
        let a = a.min(1.0) as f32;
        let p = &mut self.image.pixels[(y * w + x) as usize];
        for k in 0..3 {
            p[k] += (colour[k] - p[k]) * a;
        }
    }

    /// A segment of `width` px, coverage from the distance to the segment.
    fn line(&mut self, a: (f64, f64), b: (f64, f64), width: f64, colour: [u8; 3]) {
        let c = linear(colour);
        let r = width / 2.0;
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let len2 = (dx * dx + dy * dy).max(1e-12);
        let (x0, x1) = (
            (a.0.min(b.0) - r - 1.0).floor() as i64,
            (a.0.max(b.0) + r + 1.0).ceil() as i64,
        );
        let (y0, y1) = (
            (a.1.min(b.1) - r - 1.0).floor() as i64,
            (a.1.max(b.1) + r + 1.0).ceil() as i64,
        );
        for y in y0..=y1 {
            for x in x0..=x1 {
                // Pixel centres at +0.5 (SVG convention).
                let (qx, qy) = (x as f64 + 0.5, y as f64 + 0.5);
                let t = (((qx - a.0) * dx + (qy - a.1) * dy) / len2).clamp(0.0, 1.0);
                let d = ((qx - a.0 - t * dx).powi(2) + (qy - a.1 - t * dy).powi(2)).sqrt();
                self.blend(x, y, c, r + 0.5 - d);
            }
        }
    }

    fn dot(&mut self, centre: (f64, f64), r: f64, colour: [u8; 3]) {
        let c = linear(colour);
        for y in (centre.1 - r - 1.0).floor() as i64..=(centre.1 + r + 1.0).ceil() as i64 {
            for x in (centre.0 - r - 1.0).floor() as i64..=(centre.0 + r + 1.0).ceil() as i64 {
                let d = ((x as f64 + 0.5 - centre.0).powi(2) + (y as f64 + 0.5 - centre.1).powi(2)).sqrt();
                self.blend(x, y, c, r + 0.5 - d);
            }
        }
    }

    /// Text on baseline `at` (horizontal) or rotated 90 degrees
    /// counter-clockwise about `at` (vertical, reading bottom to top).
    fn text(&mut self, at: (f64, f64), text: &str, anchor: Anchor, vertical: bool, colour: [u8; 3]) {
        let c = linear(colour);
        let n = text.chars().count() as f64;
        let width = n * ADVANCE as f64;
        let start = match anchor {
            Anchor::Start => 0.0,
            Anchor::Middle => -width / 2.0,
            Anchor::End => -width,
        };
        let (ox, oy) = (at.0.round() as i64, at.1.round() as i64);
        for (i, ch) in text.chars().enumerate() {
            let code = ch as usize;
            let glyph = if (32..127).contains(&code) {
                &GLYPHS[code - 32]
            } else {
                &GLYPHS['?' as usize - 32]
            };
            let along = (start + i as f64 * ADVANCE as f64).round() as i64;
            for (row, bits) in glyph.iter().enumerate() {
                let up = BASELINE_ROW - row as i64;
                for col in 0..7 {
                    if bits >> col & 1 == 1 {
                        let u = along + col;
                        let (x, y) = if vertical {
                            (ox - up, oy - u)
                        } else {
                            (ox + u, oy - up)
                        };
                        self.blend(x, y, c, 1.0);
                    }
                }
            }
        }
    }
}

/// Advance of one bitmap glyph, px.
const ADVANCE: i64 = 7;
/// The glyph row just above the baseline.
const BASELINE_ROW: i64 = 9;

/// DejaVu Sans Mono at 11 px (rasterised once, thresholded to one bit;
/// `-` redrawn, the threshold thinned it to a dot),
/// printable ASCII from `' '`: 12 rows per glyph, top row first, bit `k` =
/// column `k`; row 8 is the last row above the baseline.
#[rustfmt::skip]
const GLYPHS: [[u8; 12]; 95] = [
    [0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00], // ' '
    [0x00, 0x08, 0x08, 0x08, 0x08, 0x08, 0x00, 0x00, 0x08, 0x00, 0x00, 0x00], // '!'
    [0x00, 0x14, 0x14, 0x14, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00], // '"'
    [0x00, 0x28, 0x24, 0x3e, 0x14, 0x14, 0x3f, 0x0a, 0x0a, 0x00, 0x00, 0x00], // '#'
    [0x00, 0x08, 0x1c, 0x0a, 0x0e, 0x1c, 0x28, 0x28, 0x1e, 0x08, 0x00, 0x00], // '$'
    [0x00, 0x06, 0x09, 0x09, 0x36, 0x0e, 0x28, 0x08, 0x38, 0x00, 0x00, 0x00], // '%'
    [0x00, 0x1c, 0x02, 0x06, 0x06, 0x2b, 0x39, 0x33, 0x3e, 0x00, 0x00, 0x00], // '&'
    [0x00, 0x08, 0x08, 0x08, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00], // "'"
    [0x00, 0x08, 0x08, 0x0c, 0x04, 0x04, 0x04, 0x0c, 0x08, 0x08, 0x00, 0x00], // '('
    [0x00, 0x04, 0x08, 0x08, 0x08, 0x08, 0x08, 0x08, 0x08, 0x04, 0x00, 0x00], // ')'
    [0x00, 0x08, 0x1e, 0x0c, 0x0a, 0x08, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00], // '*'
    [0x00, 0x00, 0x00, 0x08, 0x08, 0x3f, 0x08, 0x08, 0x00, 0x00, 0x00, 0x00], // '+'
    [0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x08, 0x08, 0x0c, 0x00, 0x00], // ','
    [0x00, 0x00, 0x00, 0x00, 0x00, 0x1e, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00], // '-'
    [0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x08, 0x08, 0x00, 0x00, 0x00], // '.'
    [0x00, 0x30, 0x10, 0x10, 0x08, 0x08, 0x04, 0x04, 0x02, 0x02, 0x00, 0x00], // '/'
    [0x00, 0x1c, 0x32, 0x22, 0x2a, 0x2a, 0x22, 0x32, 0x1c, 0x00, 0x00, 0x00], // '0'
    [0x00, 0x0e, 0x08, 0x08, 0x08, 0x08, 0x08, 0x08, 0x3e, 0x00, 0x00, 0x00], // '1'
    [0x00, 0x1e, 0x30, 0x30, 0x10, 0x08, 0x0c, 0x06, 0x3e, 0x00, 0x00, 0x00], // '2'
    [0x00, 0x1e, 0x30, 0x30, 0x1c, 0x10, 0x20, 0x30, 0x1e, 0x00, 0x00, 0x00], // '3'
    [0x00, 0x18, 0x18, 0x14, 0x16, 0x12, 0x3f, 0x10, 0x10, 0x00, 0x00, 0x00], // '4'
    [0x00, 0x1e, 0x02, 0x02, 0x1e, 0x30, 0x20, 0x30, 0x1e, 0x00, 0x00, 0x00], // '5'
    [0x00, 0x1c, 0x02, 0x02, 0x1e, 0x22, 0x22, 0x22, 0x1c, 0x00, 0x00, 0x00], // '6'
    [0x00, 0x3e, 0x10, 0x10, 0x18, 0x08, 0x08, 0x0c, 0x04, 0x00, 0x00, 0x00], // '7'
    [0x00, 0x1e, 0x32, 0x32, 0x1c, 0x36, 0x22, 0x22, 0x1e, 0x00, 0x00, 0x00], // '8'
    [0x00, 0x1e, 0x32, 0x22, 0x32, 0x3e, 0x20, 0x10, 0x1e, 0x00, 0x00, 0x00], // '9'
    [0x00, 0x00, 0x00, 0x08, 0x08, 0x00, 0x00, 0x08, 0x08, 0x00, 0x00, 0x00], // ':'
    [0x00, 0x00, 0x00, 0x08, 0x08, 0x00, 0x00, 0x08, 0x08, 0x0c, 0x00, 0x00], // ';'
    [0x00, 0x00, 0x00, 0x30, 0x1c, 0x03, 0x0c, 0x30, 0x00, 0x00, 0x00, 0x00], // '<'
    [0x00, 0x00, 0x00, 0x00, 0x3f, 0x00, 0x3f, 0x00, 0x00, 0x00, 0x00, 0x00], // '='
    [0x00, 0x00, 0x00, 0x03, 0x1c, 0x30, 0x1c, 0x07, 0x00, 0x00, 0x00, 0x00], // '>'
    [0x00, 0x1e, 0x30, 0x10, 0x18, 0x08, 0x08, 0x00, 0x08, 0x00, 0x00, 0x00], // '?'
    [0x00, 0x08, 0x36, 0x22, 0x39, 0x25, 0x25, 0x39, 0x02, 0x06, 0x18, 0x00], // '@'
    [0x00, 0x0c, 0x1c, 0x14, 0x16, 0x12, 0x3e, 0x22, 0x23, 0x00, 0x00, 0x00], // 'A'
    [0x00, 0x1e, 0x32, 0x22, 0x1e, 0x32, 0x22, 0x22, 0x1e, 0x00, 0x00, 0x00], // 'B'
    [0x00, 0x3c, 0x06, 0x02, 0x02, 0x02, 0x02, 0x06, 0x3c, 0x00, 0x00, 0x00], // 'C'
    [0x00, 0x1e, 0x12, 0x22, 0x22, 0x22, 0x22, 0x12, 0x1e, 0x00, 0x00, 0x00], // 'D'
    [0x00, 0x3e, 0x02, 0x02, 0x3e, 0x02, 0x02, 0x02, 0x3e, 0x00, 0x00, 0x00], // 'E'
    [0x00, 0x3e, 0x02, 0x02, 0x3e, 0x06, 0x02, 0x02, 0x02, 0x00, 0x00, 0x00], // 'F'
    [0x00, 0x3c, 0x02, 0x02, 0x02, 0x32, 0x22, 0x22, 0x3c, 0x00, 0x00, 0x00], // 'G'
    [0x00, 0x22, 0x22, 0x22, 0x3e, 0x22, 0x22, 0x22, 0x22, 0x00, 0x00, 0x00], // 'H'
    [0x00, 0x3e, 0x08, 0x08, 0x08, 0x08, 0x08, 0x08, 0x3e, 0x00, 0x00, 0x00], // 'I'
    [0x00, 0x1c, 0x10, 0x10, 0x10, 0x10, 0x10, 0x10, 0x1e, 0x00, 0x00, 0x00], // 'J'
    [0x00, 0x22, 0x12, 0x0a, 0x0e, 0x0a, 0x12, 0x32, 0x22, 0x00, 0x00, 0x00], // 'K'
    [0x00, 0x02, 0x02, 0x02, 0x02, 0x02, 0x02, 0x02, 0x3e, 0x00, 0x00, 0x00], // 'L'
    [0x00, 0x33, 0x37, 0x37, 0x2f, 0x2b, 0x23, 0x23, 0x23, 0x00, 0x00, 0x00], // 'M'
    [0x00, 0x22, 0x26, 0x26, 0x2a, 0x2a, 0x3a, 0x32, 0x32, 0x00, 0x00, 0x00], // 'N'
    [0x00, 0x1c, 0x32, 0x22, 0x22, 0x22, 0x22, 0x32, 0x1c, 0x00, 0x00, 0x00], // 'O'
    [0x00, 0x1e, 0x22, 0x22, 0x32, 0x1e, 0x02, 0x02, 0x02, 0x00, 0x00, 0x00], // 'P'
    [0x00, 0x1c, 0x32, 0x22, 0x22, 0x22, 0x22, 0x32, 0x1c, 0x10, 0x00, 0x00], // 'Q'
    [0x00, 0x1e, 0x32, 0x32, 0x12, 0x1e, 0x12, 0x22, 0x22, 0x00, 0x00, 0x00], // 'R'
    [0x00, 0x1e, 0x02, 0x02, 0x0e, 0x38, 0x20, 0x20, 0x1e, 0x00, 0x00, 0x00], // 'S'
    [0x00, 0x3f, 0x08, 0x08, 0x08, 0x08, 0x08, 0x08, 0x08, 0x00, 0x00, 0x00], // 'T'
    [0x00, 0x22, 0x22, 0x22, 0x22, 0x22, 0x22, 0x32, 0x1e, 0x00, 0x00, 0x00], // 'U'
    [0x00, 0x23, 0x22, 0x32, 0x12, 0x14, 0x14, 0x0c, 0x0c, 0x00, 0x00, 0x00], // 'V'
    [0x00, 0x61, 0x21, 0x29, 0x2f, 0x2e, 0x36, 0x36, 0x32, 0x00, 0x00, 0x00], // 'W'
    [0x00, 0x22, 0x16, 0x1c, 0x08, 0x0c, 0x14, 0x32, 0x23, 0x00, 0x00, 0x00], // 'X'
    [0x00, 0x23, 0x32, 0x14, 0x0c, 0x08, 0x08, 0x08, 0x08, 0x00, 0x00, 0x00], // 'Y'
    [0x00, 0x3e, 0x30, 0x10, 0x08, 0x0c, 0x04, 0x02, 0x3e, 0x00, 0x00, 0x00], // 'Z'
    [0x00, 0x0c, 0x0c, 0x0c, 0x0c, 0x0c, 0x0c, 0x0c, 0x0c, 0x0c, 0x08, 0x00], // '['
    [0x00, 0x02, 0x02, 0x04, 0x04, 0x08, 0x08, 0x10, 0x10, 0x30, 0x00, 0x00], // '\\'
    [0x00, 0x08, 0x08, 0x08, 0x08, 0x08, 0x08, 0x08, 0x08, 0x08, 0x0c, 0x00], // ']'
    [0x00, 0x0c, 0x14, 0x22, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00], // '^'
    [0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x3f], // '_'
    [0x04, 0x08, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00], // '`'
    [0x00, 0x00, 0x00, 0x1e, 0x30, 0x3c, 0x22, 0x32, 0x3e, 0x00, 0x00, 0x00], // 'a'
    [0x00, 0x02, 0x02, 0x1e, 0x22, 0x22, 0x22, 0x22, 0x1e, 0x00, 0x00, 0x00], // 'b'
    [0x00, 0x00, 0x00, 0x3c, 0x06, 0x02, 0x02, 0x06, 0x3c, 0x00, 0x00, 0x00], // 'c'
    [0x00, 0x20, 0x20, 0x3e, 0x32, 0x32, 0x32, 0x32, 0x3e, 0x00, 0x00, 0x00], // 'd'
    [0x00, 0x00, 0x00, 0x1c, 0x22, 0x3e, 0x02, 0x02, 0x3c, 0x00, 0x00, 0x00], // 'e'
    [0x00, 0x18, 0x08, 0x3e, 0x08, 0x08, 0x08, 0x08, 0x08, 0x00, 0x00, 0x00], // 'f'
    [0x00, 0x00, 0x00, 0x3e, 0x32, 0x32, 0x32, 0x32, 0x3c, 0x30, 0x1e, 0x00], // 'g'
    [0x00, 0x02, 0x02, 0x1e, 0x32, 0x22, 0x22, 0x22, 0x22, 0x00, 0x00, 0x00], // 'h'
    [0x00, 0x08, 0x00, 0x0e, 0x08, 0x08, 0x08, 0x08, 0x3e, 0x00, 0x00, 0x00], // 'i'
    [0x00, 0x08, 0x00, 0x0c, 0x08, 0x08, 0x08, 0x08, 0x08, 0x08, 0x0e, 0x00], // 'j'
    [0x00, 0x02, 0x02, 0x32, 0x1a, 0x0e, 0x1e, 0x12, 0x22, 0x00, 0x00, 0x00], // 'k'
    [0x00, 0x0c, 0x0c, 0x0c, 0x0c, 0x0c, 0x0c, 0x0c, 0x38, 0x00, 0x00, 0x00], // 'l'
    [0x00, 0x00, 0x00, 0x3f, 0x2b, 0x2b, 0x2b, 0x2b, 0x2b, 0x00, 0x00, 0x00], // 'm'
    [0x00, 0x00, 0x00, 0x1e, 0x32, 0x22, 0x22, 0x22, 0x22, 0x00, 0x00, 0x00], // 'n'
    [0x00, 0x00, 0x00, 0x1c, 0x32, 0x22, 0x22, 0x32, 0x1c, 0x00, 0x00, 0x00], // 'o'
    [0x00, 0x00, 0x00, 0x1e, 0x22, 0x22, 0x22, 0x22, 0x1e, 0x02, 0x02, 0x00], // 'p'
    [0x00, 0x00, 0x00, 0x3c, 0x32, 0x22, 0x22, 0x32, 0x3e, 0x20, 0x20, 0x00], // 'q'
    [0x00, 0x00, 0x00, 0x3c, 0x04, 0x04, 0x04, 0x04, 0x04, 0x00, 0x00, 0x00], // 'r'
    [0x00, 0x00, 0x00, 0x1c, 0x02, 0x0e, 0x18, 0x30, 0x1e, 0x00, 0x00, 0x00], // 's'
    [0x00, 0x04, 0x04, 0x1e, 0x04, 0x04, 0x04, 0x04, 0x38, 0x00, 0x00, 0x00], // 't'
    [0x00, 0x00, 0x00, 0x22, 0x22, 0x22, 0x22, 0x32, 0x3e, 0x00, 0x00, 0x00], // 'u'
    [0x00, 0x00, 0x00, 0x22, 0x32, 0x16, 0x14, 0x1c, 0x0c, 0x00, 0x00, 0x00], // 'v'
    [0x00, 0x00, 0x00, 0x61, 0x21, 0x2a, 0x2e, 0x36, 0x16, 0x00, 0x00, 0x00], // 'w'
    [0x00, 0x00, 0x00, 0x32, 0x14, 0x0c, 0x0c, 0x16, 0x22, 0x00, 0x00, 0x00], // 'x'
    [0x00, 0x00, 0x00, 0x22, 0x32, 0x16, 0x14, 0x1c, 0x08, 0x08, 0x06, 0x00], // 'y'
    [0x00, 0x00, 0x00, 0x3e, 0x10, 0x08, 0x0c, 0x06, 0x3e, 0x00, 0x00, 0x00], // 'z'
    [0x00, 0x18, 0x08, 0x08, 0x08, 0x06, 0x0c, 0x08, 0x08, 0x08, 0x18, 0x00], // '{'
    [0x00, 0x08, 0x08, 0x08, 0x08, 0x08, 0x08, 0x08, 0x08, 0x08, 0x08, 0x08], // '|'
    [0x00, 0x0c, 0x08, 0x08, 0x08, 0x18, 0x08, 0x08, 0x08, 0x08, 0x06, 0x00], // '}'
    [0x00, 0x00, 0x00, 0x00, 0x00, 0x3e, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00], // '~'
];

#[cfg(test)]
mod tests {
    use super::*;

    fn figure() -> Figure {
        Figure {
            point_labels: vec![vec!["a".into(), "b".into()]],
            ..Figure::new(
                "t <1>",
                "time s",
                "error",
                vec![Series {
                    label: "a&b".into(),
                    points: vec![(1e-3, 0.5), (1e-2, 0.05), (0.0, 1.0), (1.0, f64::NAN)],
                }],
            )
        }
    }

    #[test]
    fn plots_points_inside_the_frame_and_skips_non_positive() {
        let svg = figure().to_svg();
        assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
        assert!(svg.contains("t &lt;1&gt;") && svg.contains("a&amp;b"));
        // Two usable points plus one legend marker.
        assert_eq!(svg.matches("<circle").count(), 3);
        for c in svg.split("<circle cx=\"").skip(1) {
            let x: f64 = c.split('"').next().and_then(|v| v.parse().ok()).unwrap_or(-1.0);
            assert!((LEFT..=W).contains(&x), "{x}");
        }
        // Both point labels found a place.
        assert!(svg.contains(">a</text>") && svg.contains(">b</text>"), "{svg}");
    }

    #[test]
    fn axes_fit_the_data_with_readable_ticks() {
        let a = Axis::fit(0.3, 0.8);
        assert!(a.lo < 0.3f64.log10() && a.hi > 0.8f64.log10());
        assert!(a.hi - a.lo < 1.0, "{a:?}");
        // Less than a decade: 1-2-5 or finer steps, at least three labels.
        assert!(a.major.len() >= 3, "{a:?}");
        let wide = Axis::fit(1e-4, 10.0);
        assert_eq!(wide.major.len(), 6, "{wide:?}");
        for v in wide.major.iter().chain(&wide.minor) {
            assert!((wide.lo..=wide.hi).contains(&v.log10()));
        }
        assert_eq!(tick_label(0.001), "0.001");
        assert_eq!(tick_label(0.02), "0.02");
        assert_eq!(tick_label(1.5), "1.5");
        assert_eq!(tick_label(500.0), "500");
        assert_eq!(tick_label(5e-4), "0.0005");
        assert_eq!(tick_label(1e-5), "1e-5");
        assert_eq!(tick_label(2e6), "2e6");
    }

    #[test]
    fn point_labels_that_cannot_be_placed_are_dropped() {
        // Many points on top of each other: one label at most per free spot.
        let f = Figure {
            point_labels: vec![(0..20).map(|i| format!("p{i}")).collect()],
            ..Figure::new(
                "t",
                "x",
                "y",
                vec![Series {
                    label: "s".into(),
                    points: (0..20).map(|i| (1.0 + 1e-3 * f64::from(i), 1.0)).collect(),
                }],
            )
        };
        let placed = f
            .shapes()
            .iter()
            .filter(|s| matches!(s, Shape::Text { text, .. } if text.starts_with('p')))
            .count();
        assert!((1..=6).contains(&placed), "{placed}");
    }

    #[test]
    fn image_draws_the_markers_in_their_colour() {
        let f = figure();
        let img = f.to_image();
        assert_eq!((img.width, img.height), (W as u32, H as u32));
        let blue = linear(COLOURS[0]);
        for s in f.shapes() {
            if let Shape::Dot { c, .. } = s {
                let p = img.pixel(c.0 as u32, c.1 as u32);
                assert!(
                    (0..3).all(|k| (p[k] - blue[k]).abs() < 0.02),
                    "marker at {c:?} is {p:?}"
                );
            }
        }
        // Text is drawn: some dark pixels in the title row.
        let dark = (0..img.width).filter(|&x| img.pixel(x, 18)[0] < 0.1).count();
        assert!(dark > 5, "{dark}");
    }

    #[test]
    fn empty_plot_is_valid() {
        let svg = loglog_svg("t", "x", "y", &[]);
        assert!(svg.contains("no data") && svg.trim_end().ends_with("</svg>"));
        let img = Figure::new("t", "x", "y", Vec::new()).to_image();
        assert_eq!(img.width, W as u32);
    }
}
