//! Log-log plots of error against time, drawn with plotters once per
//! backend: SVG, and a PNG twin from plotters' bitmap backend for a reader
//! without an SVG viewer.
//!
//! Text has one font, Hack Regular (a DejaVu Sans Mono derivative), from
//! the bytes that `epaint_default_fonts` embeds: plotters lays text out with
//! it through its `ab_glyph` feature, and the PNG draws it glyph by glyph
//! (module `bitmap_text`), so the PNG never depends on the fonts of the machine
//! and nothing is loaded at run time. The SVG names the generic `monospace`
//! family; monospace fonts advance about 0.6 em, as Hack does, so the layout
//! measured with Hack holds in any viewer.
//!
//! Axes fit the data (padded, not rounded out to whole decades), with
//! labelled ticks at decades or, over short ranges, at 1-2-5 steps; each
//! point can carry a short label (its setting), placed where it overlaps no
//! other label or marker, or left out.

mod bitmap_text;

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use ab_glyph::FontRef;
use anyhow::{Context, Result, anyhow};
use bitmap_text::GlyphText;
use plotters::coord::Shift;
use plotters::coord::combinators::WithKeyPoints;
use plotters::prelude::*;
use plotters::style::register_font;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// One labelled line of points `(x, y)`; points with a non-positive or
/// non-finite coordinate cannot sit on log axes and are skipped.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Series {
    /// Legend text.
    pub label: String,
    /// The points, drawn joined in order.
    pub points: Vec<(f64, f64)>,
    /// One label per point (the setting it was measured at), or none.
    pub point_labels: Vec<String>,
    /// Drawn as a faint dashed guide without markers or point labels (a
    /// reference slope, not a measurement).
    pub guide: bool,
}

impl Series {
    /// A measured series without point labels.
    pub fn new(label: &str, points: Vec<(f64, f64)>) -> Self {
        Self {
            label: label.into(),
            points,
            ..Self::default()
        }
    }

    /// The same series with one label per point.
    pub fn labelled(self, point_labels: Vec<String>) -> Self {
        Self { point_labels, ..self }
    }

    /// A dashed guide through `points`.
    pub fn guide(label: &str, points: Vec<(f64, f64)>) -> Self {
        Self {
            guide: true,
            ..Self::new(label, points)
        }
    }
}

/// A log-log figure: file name, title, axis labels and series.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Figure {
    /// File stem: [`Figure::write`] writes `NAME.svg` and `NAME.png`.
    pub name: String,
    /// Title above the plot.
    pub title: String,
    /// Horizontal axis label.
    pub x_label: String,
    /// Vertical axis label.
    pub y_label: String,
    /// The lines, one colour each.
    pub series: Vec<Series>,
}

/// Canvas size, pixels (both backends).
pub const SIZE: (u32, u32) = (640, 440);
/// The family the embedded font is registered under.
const FONT: &str = "monospace";
/// Text size of tick labels, legend and axis labels (px).
const TEXT: u32 = 12;
/// Text size of point labels (px).
const SMALL: u32 = 11;
/// Space left of the plot for tick labels and the vertical axis label.
const Y_LABEL_AREA: u32 = 70;
/// Space below the plot for tick labels and the horizontal axis label.
const X_LABEL_AREA: u32 = 44;
/// Margin around the chart, pixels.
const MARGIN: u32 = 10;
const COLOURS: [RGBColor; 6] = [
    RGBColor(0x1f, 0x77, 0xb4),
    RGBColor(0xd6, 0x27, 0x28),
    RGBColor(0x2c, 0xa0, 0x2c),
    RGBColor(0xff, 0x7f, 0x0e),
    RGBColor(0x94, 0x67, 0xbd),
    RGBColor(0x8c, 0x56, 0x4b),
];
const INK: RGBColor = RGBColor(0x22, 0x22, 0x22);
const FRAME: RGBColor = RGBColor(0x44, 0x44, 0x44);
const GRID: RGBColor = RGBColor(0xdd, 0xdd, 0xdd);
const MINOR_GRID: RGBColor = RGBColor(0xf2, 0xf2, 0xf2);
const FAINT: RGBColor = RGBColor(0x99, 0x99, 0x99);

/// The embedded font, registered with plotters once (plotters keeps a
/// global table of fonts by family).
fn font() -> Result<&'static FontRef<'static>> {
    static FONT_REF: OnceLock<Option<FontRef<'static>>> = OnceLock::new();
    FONT_REF
        .get_or_init(|| {
            let bytes = epaint_default_fonts::HACK_REGULAR;
            register_font(FONT, FontStyle::Normal, bytes).ok()?;
            FontRef::try_from_slice(bytes).ok()
        })
        .as_ref()
        .ok_or_else(|| anyhow!("the embedded plot font (Hack Regular) does not parse"))
}

fn text_style(size: u32, colour: RGBColor) -> TextStyle<'static> {
    (FONT, size).into_font().color(&colour)
}

fn usable(p: &(f64, f64)) -> bool {
    p.0.is_finite() && p.1.is_finite() && p.0 > 0.0 && p.1 > 0.0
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
    /// Fits `[min, max]` (positive) with a margin; at least 0.6 decade, so
    /// that a flat series still shows ticks either side.
    fn fit(min: f64, max: f64) -> Self {
        let (a, b) = (min.log10(), max.log10());
        let span = (b - a).max(0.0);
        let pad = 0.06 * span + 0.08;
        let (mut lo, mut hi) = (a - pad, b + pad);
        if hi - lo < 0.6 {
            let mid = 0.5 * (lo + hi);
            (lo, hi) = (mid - 0.3, mid + 0.3);
        }
        let candidates = |mantissas: &[f64]| -> Vec<f64> {
            let mut out = Vec::new();
            for d in (lo.floor() as i32)..=(hi.ceil() as i32) {
                for &m in mantissas {
                    let v = m * 10f64.powi(d);
                    if (lo..=hi).contains(&v.log10()) {
                        out.push(v);
                    }
                }
            }
            out
        };
        // Decades when three fit, else 1-2-5, else finer steps: always at
        // least three labels.
        let major = [&[1.0][..], &[1.0, 2.0, 5.0], &[1.0, 1.5, 2.0, 3.0, 5.0, 7.0]]
            .iter()
            .map(|m| candidates(m))
            .find(|c| c.len() >= 3)
            .unwrap_or_else(|| candidates(&[1.0, 1.5, 2.0, 3.0, 5.0, 7.0]));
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

    /// The axis as a plotters coordinate: log scale with our ticks.
    fn coord(&self) -> WithKeyPoints<LogCoord<f64>> {
        (10f64.powf(self.lo)..10f64.powf(self.hi))
            .log_scale()
            .with_key_points(self.major.clone())
            .with_light_points(self.minor.clone())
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
        let s = format!("{v:.digits$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    } else {
        format!("{mant}e{d}")
    }
}

/// Axis-aligned box `(x0, y0, x1, y1)`, pixels.
type Rect = (i32, i32, i32, i32);
/// A drawn segment, pixels.
type Segment = ((i32, i32), (i32, i32));

fn overlap(a: &Rect, b: &Rect) -> bool {
    a.0 < b.2 && b.0 < a.2 && a.1 < b.3 && b.1 < a.3
}

/// Whether segment `s` passes through `r` (sampled every 2 px).
fn crosses(s: &Segment, r: &Rect) -> bool {
    let ((ax, ay), (bx, by)) = (
        (f64::from(s.0.0), f64::from(s.0.1)),
        (f64::from(s.1.0), f64::from(s.1.1)),
    );
    let n = ((bx - ax).hypot(by - ay) / 2.0).ceil().max(1.0) as usize;
    (0..=n).any(|k| {
        let t = k as f64 / n as f64;
        let (x, y) = (ax + t * (bx - ax), ay + t * (by - ay));
        x > f64::from(r.0) && x < f64::from(r.2) && y > f64::from(r.1) && y < f64::from(r.3)
    })
}

/// Where point labels may go: inside the plot, off every marker, label
/// and (when possible) line.
#[derive(Debug, Clone, Default)]
struct Placement {
    inside: Rect,
    taken: Vec<Rect>,
    segments: Vec<Segment>,
}

impl Placement {
    /// The top-left corner of a `size` label for the marker at `at`: the
    /// first free spot of right-above, right-below, left-above, left-below,
    /// above and below, clear of the lines if any spot is; `None` (the
    /// label is left out) when none is free. A placed label is taken.
    fn place(&mut self, at: (i32, i32), size: (i32, i32)) -> Option<(i32, i32)> {
        let ((x, y), (w, h)) = (at, size);
        let spots = [
            (x + 6, y - 5 - h),
            (x + 6, y + 5),
            (x - 6 - w, y - 5 - h),
            (x - 6 - w, y + 5),
            (x - w / 2, y - 7 - h),
            (x - w / 2, y + 7),
        ];
        let free = |avoid_lines: bool| {
            spots.iter().copied().find(|&(x0, y0)| {
                let r = (x0, y0, x0 + w, y0 + h);
                let i = &self.inside;
                r.0 >= i.0
                    && r.1 >= i.1
                    && r.2 <= i.2
                    && r.3 <= i.3
                    && !self.taken.iter().any(|t| overlap(t, &r))
                    && !(avoid_lines && self.segments.iter().any(|s| crosses(s, &r)))
            })
        };
        let spot = free(true).or_else(|| free(false))?;
        self.taken.push((spot.0, spot.1, spot.0 + w, spot.1 + h));
        Some(spot)
    }
}

/// The result of a drawing call on backend `DB`.
type Drawn<DB> = Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;
/// The chart of a figure: log-log with our ticks.
type Chart<'a, DB> =
    ChartContext<'a, DB, Cartesian2d<WithKeyPoints<LogCoord<f64>>, WithKeyPoints<LogCoord<f64>>>>;

impl Figure {
    /// A figure written as `name.svg` and `name.png`.
    pub fn new(name: &str, title: &str, x_label: &str, y_label: &str, series: Vec<Series>) -> Self {
        Self {
            name: name.into(),
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            series,
        }
    }

    fn usable_points(&self) -> Vec<(f64, f64)> {
        self.series
            .iter()
            .flat_map(|s| s.points.iter().copied())
            .filter(usable)
            .collect()
    }

    /// Draws the figure on `root` (any plotters backend of [`SIZE`]).
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Drawn<DB> {
        root.fill(&WHITE)?;
        let all = self.usable_points();
        if all.is_empty() {
            return self.draw_empty(root);
        }
        let fold = |pick: fn(&(f64, f64)) -> f64| {
            all.iter()
                .map(pick)
                .fold((f64::INFINITY, 0.0f64), |(lo, hi), v| (lo.min(v), hi.max(v)))
        };
        let ((x0, x1), (y0, y1)) = (fold(|p| p.0), fold(|p| p.1));
        let (plot, legend) = root.split_horizontally(SIZE.0 - self.legend_width(root)?);
        let mut chart = ChartBuilder::on(&plot)
            .caption(&self.title, text_style(15, INK))
            .margin(MARGIN)
            .x_label_area_size(X_LABEL_AREA)
            .y_label_area_size(Y_LABEL_AREA)
            .build_cartesian_2d(Axis::fit(x0, x1).coord(), Axis::fit(y0, y1).coord())?;
        let ticks = |v: &f64| tick_label(*v);
        chart
            .configure_mesh()
            .x_desc(&self.x_label)
            .y_desc(&self.y_label)
            .x_label_formatter(&ticks)
            .y_label_formatter(&ticks)
            .label_style(text_style(TEXT, INK))
            .axis_desc_style(text_style(TEXT, INK))
            .bold_line_style(GRID)
            .light_line_style(MINOR_GRID)
            .axis_style(FRAME)
            .draw()?;
        let (xs, ys) = chart.plotting_area().get_pixel_range();
        root.draw(&Rectangle::new([(xs.start, ys.start), (xs.end, ys.end)], FRAME))?;
        let mut placement = self.draw_series(&mut chart)?;
        placement.inside = (xs.start + 2, ys.start + 2, xs.end - 2, ys.end - 2);
        self.draw_point_labels(root, &chart, placement)?;
        self.draw_legend(&legend, ys.start)
    }

    /// The title and "no data": a figure without a usable point is still a
    /// valid picture that says so.
    fn draw_empty<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Drawn<DB> {
        let centre = |size, colour| text_style(size, colour).pos(Pos::new(HPos::Center, VPos::Center));
        let mid = (SIZE.0 as i32 / 2, SIZE.1 as i32 / 2);
        root.draw(&Text::new(self.title.clone(), (mid.0, 20), centre(15, INK)))?;
        root.draw(&Text::new("no data", mid, centre(TEXT, INK)))
    }

    /// Width of the legend column right of the plot: the longest series
    /// label, within bounds.
    fn legend_width<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
    ) -> Result<u32, DrawingAreaErrorKind<DB::ErrorType>> {
        let mut widest = 60;
        for s in &self.series {
            widest = widest.max(root.estimate_text_size(&s.label, &text_style(TEXT, INK))?.0);
        }
        Ok(widest.min(230) + 40)
    }

    /// Lines, then markers (guides dashed, without markers); returns the
    /// markers and segments that point labels must avoid.
    fn draw_series<DB: DrawingBackend>(
        &self,
        chart: &mut Chart<'_, DB>,
    ) -> Result<Placement, DrawingAreaErrorKind<DB::ErrorType>> {
        let mut placement = Placement::default();
        for (i, s) in self.series.iter().enumerate() {
            let colour = COLOURS[i % COLOURS.len()];
            let pts: Vec<(f64, f64)> = s.points.iter().copied().filter(usable).collect();
            let pixels: Vec<(i32, i32)> = pts.iter().map(|p| chart.backend_coord(p)).collect();
            placement.segments.extend(pixels.windows(2).map(|w| (w[0], w[1])));
            if s.guide {
                chart.draw_series(DashedLineSeries::new(pts, 5, 4, FAINT.stroke_width(1)))?;
                continue;
            }
            chart.draw_series(LineSeries::new(pts.iter().copied(), colour.stroke_width(1)))?;
            chart.draw_series(pts.iter().map(|p| Circle::new(*p, 4, colour.filled())))?;
            placement
                .taken
                .extend(pixels.iter().map(|&(x, y)| (x - 6, y - 6, x + 6, y + 6)));
        }
        Ok(placement)
    }

    /// Each point's label where [`Placement`] finds room, in its series'
    /// colour; the rest are left out.
    fn draw_point_labels<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        chart: &Chart<'_, DB>,
        mut placement: Placement,
    ) -> Drawn<DB> {
        for (i, s) in self.series.iter().enumerate().filter(|(_, s)| !s.guide) {
            let style = text_style(SMALL, COLOURS[i % COLOURS.len()]);
            let labelled = s.points.iter().zip(&s.point_labels).filter(|(p, _)| usable(p));
            for (p, label) in labelled {
                let (w, h) = root.estimate_text_size(label, &style)?;
                if let Some(at) = placement.place(chart.backend_coord(p), (w as i32, h as i32)) {
                    root.draw(&Text::new(label.clone(), at, style.clone()))?;
                }
            }
        }
        Ok(())
    }

    /// The legend, right of the plot from its top edge `top`: a marker (or
    /// a dashed stroke for a guide) and the label of each series.
    fn draw_legend<DB: DrawingBackend>(&self, legend: &DrawingArea<DB, Shift>, top: i32) -> Drawn<DB> {
        let left = text_style(TEXT, INK).pos(Pos::new(HPos::Left, VPos::Center));
        for (i, s) in self.series.iter().enumerate() {
            let colour = COLOURS[i % COLOURS.len()];
            let (x, y) = (12, top + 10 + 18 * i as i32);
            if s.guide {
                legend.draw(&PathElement::new([(x - 7, y), (x - 2, y)], FAINT))?;
                legend.draw(&PathElement::new([(x + 2, y), (x + 7, y)], FAINT))?;
            } else {
                legend.draw(&Circle::new((x, y), 4, colour.filled()))?;
            }
            legend.draw(&Text::new(s.label.clone(), (x + 12, y), left.clone()))?;
        }
        Ok(())
    }

    /// The figure as SVG text.
    pub fn to_svg(&self) -> Result<String> {
        font()?;
        let mut svg = String::new();
        {
            let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
            self.draw(&root)
                .map_err(|e| anyhow!("{}: cannot draw the SVG: {e}", self.name))?;
            root.present()
                .map_err(|e| anyhow!("{}: cannot draw the SVG: {e}", self.name))?;
        }
        Ok(svg)
    }

    /// The figure as 8-bit sRGB pixels, row by row, `SIZE.0 * SIZE.1 * 3` bytes.
    pub fn to_rgb(&self) -> Result<Vec<u8>> {
        let font = font()?;
        let mut rgb = vec![0u8; (SIZE.0 * SIZE.1 * 3) as usize];
        {
            let bitmap = BitMapBackend::with_buffer(&mut rgb, SIZE);
            let root = GlyphText::new(bitmap, font).into_drawing_area();
            self.draw(&root)
                .map_err(|e| anyhow!("{}: cannot draw the PNG: {e}", self.name))?;
            root.present()
                .map_err(|e| anyhow!("{}: cannot draw the PNG: {e}", self.name))?;
        }
        Ok(rgb)
    }

    /// Writes `dir/NAME.svg` and `dir/NAME.png`; returns their paths.
    pub fn write(&self, dir: &Path) -> Result<[PathBuf; 2]> {
        let svg = dir.join(format!("{}.svg", self.name));
        std::fs::write(&svg, self.to_svg()?).with_context(|| format!("{}: cannot write", svg.display()))?;
        let png = dir.join(format!("{}.png", self.name));
        write_png(&png, &self.to_rgb()?).with_context(|| format!("{}: cannot write", png.display()))?;
        Ok([svg, png])
    }
}

/// Encodes `rgb` (a [`SIZE`] canvas) as an 8-bit RGB PNG at `path`.
fn write_png(path: &Path, rgb: &[u8]) -> Result<()> {
    let file = std::io::BufWriter::new(std::fs::File::create(path)?);
    let mut encoder = png::Encoder::new(file, SIZE.0, SIZE.1);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header()?;
    writer.write_image_data(rgb)?;
    writer.finish()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn figure() -> Figure {
        Figure::new(
            "t",
            "Error vs time",
            "time, s",
            "error",
            vec![
                Series::new("a", vec![(1e-3, 0.5), (1e-2, 0.05), (0.1, 0.004)]).labelled(vec![
                    "n=1".into(),
                    "n=2".into(),
                    "n=4".into(),
                ]),
                Series::new("b", vec![(2e-3, 0.3), (2e-2, 0.02), (-1.0, 1.0)]),
                Series::guide("slope 1", vec![(1e-3, 1e-3), (1e-2, 1e-2)]),
            ],
        )
    }

    #[test]
    fn svg_has_title_axes_legend_markers_and_point_labels() {
        let svg = figure().to_svg().unwrap();
        assert!(svg.starts_with("<svg"), "{svg}");
        for text in [
            "Error vs time",
            "time, s",
            "error",
            "\na\n",
            "\nb\n",
            "slope 1",
            "n=1",
        ] {
            assert!(svg.contains(text), "no {text:?} in the SVG");
        }
        // Five usable markers plus two legend markers; the guide has none.
        assert_eq!(svg.matches("<circle").count(), 7, "{svg}");
    }

    #[test]
    fn png_draws_markers_in_their_colour_and_text() {
        let f = figure();
        let rgb = f.to_rgb().unwrap();
        let pixel = |x: u32, y: u32| {
            let i = 3 * (y * SIZE.0 + x) as usize;
            RGBColor(rgb[i], rgb[i + 1], rgb[i + 2])
        };
        let blue = COLOURS[0];
        let blues = (0..SIZE.1)
            .flat_map(|y| (0..SIZE.0).map(move |x| (x, y)))
            .filter(|&(x, y)| pixel(x, y) == blue)
            .count();
        // Three filled markers of radius 4, a legend marker and a line.
        assert!(blues > 100, "{blues} blue pixels");
        // The title is drawn: dark pixels in its rows.
        let dark = (0..SIZE.0)
            .flat_map(|x| (8..24).map(move |y| (x, y)))
            .filter(|&(x, y)| pixel(x, y).0 < 0x80)
            .count();
        assert!(dark > 20, "{dark}");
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
    fn point_labels_that_cannot_be_placed_are_left_out() {
        // Twenty markers on one spot: at most one label per free spot.
        let mut p = Placement {
            inside: (0, 0, 400, 300),
            taken: vec![(194, 144, 206, 156)],
            segments: Vec::new(),
        };
        let placed = (0..20)
            .filter(|_| p.place((200, 150), (30, 10)).is_some())
            .count();
        assert!((1..=6).contains(&placed), "{placed}");
        // A label prefers a spot off the lines.
        let mut p = Placement {
            inside: (0, 0, 400, 300),
            taken: Vec::new(),
            segments: vec![((200, 150), (300, 50))],
        };
        let (x, y) = p.place((200, 150), (30, 10)).unwrap();
        assert!(!crosses(&p.segments[0], &(x, y, x + 30, y + 10)));
    }

    #[test]
    fn empty_figure_is_valid_and_says_so() {
        let f = Figure::new("t", "t", "x", "y", Vec::new());
        let svg = f.to_svg().unwrap();
        assert!(svg.contains("no data") && svg.trim_end().ends_with("</svg>"));
        assert_eq!(f.to_rgb().unwrap().len(), (SIZE.0 * SIZE.1 * 3) as usize);
    }
}
