//! Text for plotters' bitmap backend, drawn glyph by glyph with ab_glyph
//! from the embedded font. plotters' own ab_glyph path puts each glyph's
//! outline at the pen position without the glyph's left side bearing, so
//! in a monospace font the narrow glyphs (`.`, `,`, `1`) sit at the left of
//! their cell and numbers read `0. 01`; this wrapper draws every glyph
//! where the font places it and leaves all other drawing to the wrapped
//! backend.

use ab_glyph::{Font, FontRef, PxScale, ScaleFont, point};
use plotters_backend::text_anchor::{HPos, VPos};
use plotters_backend::{
    BackendColor, BackendCoord, BackendStyle, BackendTextStyle, DrawingBackend, DrawingErrorKind,
};

/// Where the baseline sits in plotters' layout box (its height is the font
/// size / 1.24), as a fraction of that height from the top: capitals then
/// fill the box and descenders reach just below it, as in the SVG.
const BASELINE: f32 = 0.87;

/// A backend that draws text with `font` and everything else with `inner`.
pub(super) struct GlyphText<'f, B> {
    inner: B,
    font: &'f FontRef<'f>,
}

impl<'f, B> GlyphText<'f, B> {
    pub(super) fn new(inner: B, font: &'f FontRef<'f>) -> Self {
        Self { inner, font }
    }
}

// Forwards what BitMapBackend implements itself; paths, circles and
// polygons keep the trait's defaults, which draw through these.
impl<B: DrawingBackend> DrawingBackend for GlyphText<'_, B> {
    type ErrorType = B::ErrorType;

    fn get_size(&self) -> (u32, u32) {
        self.inner.get_size()
    }

    fn ensure_prepared(&mut self) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.ensure_prepared()
    }

    fn present(&mut self) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.present()
    }

    fn draw_pixel(
        &mut self,
        point: BackendCoord,
        color: BackendColor,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.draw_pixel(point, color)
    }

    fn draw_line<S: BackendStyle>(
        &mut self,
        from: BackendCoord,
        to: BackendCoord,
        style: &S,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.draw_line(from, to, style)
    }

    fn draw_rect<S: BackendStyle>(
        &mut self,
        upper_left: BackendCoord,
        bottom_right: BackendCoord,
        style: &S,
        fill: bool,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.draw_rect(upper_left, bottom_right, style, fill)
    }

    fn blit_bitmap(
        &mut self,
        pos: BackendCoord,
        size: (u32, u32),
        src: &[u8],
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.blit_bitmap(pos, size, src)
    }

    /// `text` anchored at `pos` as plotters lays it out (the same box as
    /// the SVG's), rotated by the style's transform, each pixel blended by
    /// its glyph coverage.
    fn draw_text<S: BackendTextStyle>(
        &mut self,
        text: &str,
        style: &S,
        pos: BackendCoord,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        let colour = style.color();
        if colour.alpha == 0.0 {
            return Ok(());
        }
        let ((x0, y0), (x1, y1)) = style
            .layout_box(text)
            .map_err(|e| DrawingErrorKind::FontError(Box::new(e)))?;
        let (width, height) = ((x1 - x0) as f32, (y1 - y0) as f32);
        let anchor = style.anchor();
        let dx = match anchor.h_pos {
            HPos::Left => 0.0,
            HPos::Center => -width / 2.0,
            HPos::Right => -width,
        };
        let dy = match anchor.v_pos {
            VPos::Top => 0.0,
            VPos::Center => -height / 2.0,
            VPos::Bottom => -height,
        };
        let scale = PxScale::from(style.size() as f32);
        let scaled = self.font.as_scaled(scale);
        let transform = style.transform();
        let (w, h) = self.inner.get_size();
        let mut pen = dx;
        let mut result = Ok(());
        for c in text.chars() {
            let id = scaled.glyph_id(c);
            let glyph = id.with_scale_and_position(scale, point(pen, dy + BASELINE * height));
            pen += scaled.h_advance(id);
            let Some(outline) = self.font.outline_glyph(glyph) else {
                continue;
            };
            let bounds = outline.px_bounds();
            outline.draw(|x, y, coverage| {
                let local = (bounds.min.x as i32 + x as i32, bounds.min.y as i32 + y as i32);
                let (tx, ty) = transform.transform(local.0, local.1);
                let (px, py) = (pos.0 + tx, pos.1 + ty);
                let inside = px >= 0 && py >= 0 && (px as u32) < w && (py as u32) < h;
                if inside && result.is_ok() {
                    let alpha = colour.alpha * f64::from(coverage.min(1.0));
                    result = self.inner.draw_pixel(
                        (px, py),
                        BackendColor {
                            alpha,
                            rgb: colour.rgb,
                        },
                    );
                }
            });
            result
                .as_ref()
                .map_err(|_| DrawingErrorKind::FontError("cannot draw a glyph".into()))?;
        }
        Ok(())
    }
}
