//! The drawing backend of the figures: plotters' RGB bitmap backend, with text laid out by
//! `ab_glyph` from the embedded DejaVu Sans.
//!
//! Plotters' own `ab_glyph` text path (0.3.7) ignores each glyph's side bearing and places
//! glyphs vertically by their own bounding boxes (subscripts come out as superscripts), so
//! this backend lays out text itself: glyphs on a common baseline at their advances plus
//! kerning, rasterised by `ab_glyph`, blended into the bitmap.

use std::sync::OnceLock;

use ab_glyph::{Font, FontRef, PxScale, ScaleFont};
use plotters::prelude::{BitMapBackend, DrawingBackend};
use plotters_backend::text_anchor::{HPos, VPos};
use plotters_backend::{
    BackendColor, BackendCoord, BackendStyle, BackendTextStyle, DrawingErrorKind,
};

/// DejaVu Sans (Bitstream Vera license, `assets/fonts/DejaVuSans-LICENSE.txt`).
static DEJAVU_SANS: &[u8] = include_bytes!("../../../assets/fonts/DejaVuSans.ttf");

/// The embedded font, parsed once; `None` if it does not parse.
pub(super) fn font() -> Option<&'static FontRef<'static>> {
    static FONT: OnceLock<Option<FontRef<'static>>> = OnceLock::new();
    FONT.get_or_init(|| FontRef::try_from_slice(DEJAVU_SANS).ok())
        .as_ref()
}

type BitmapError = <BitMapBackend<'static> as DrawingBackend>::ErrorType;
type Result<T = ()> = std::result::Result<T, DrawingErrorKind<BitmapError>>;

/// A bitmap backend that draws its text with the embedded font.
pub(super) struct Canvas<'a> {
    bitmap: BitMapBackend<'a>,
    font: &'static FontRef<'static>,
}

impl<'a> Canvas<'a> {
    /// Draws into `buf` (RGB, `w·h·3` bytes).
    pub fn new(buf: &'a mut [u8], size: (u32, u32), font: &'static FontRef<'static>) -> Self {
        Self {
            bitmap: BitMapBackend::with_buffer(buf, size),
            font,
        }
    }

    /// Glyphs of `text` at pixel height `size`: (glyph, pen x) on a baseline at the ascent;
    /// and the advance width and line height of the whole string.
    fn layout(&self, text: &str, size: f64) -> (Vec<ab_glyph::Glyph>, f32, f32) {
        let scale = PxScale::from(size.max(1.0) as f32);
        let font = self.font.as_scaled(scale);
        let mut glyphs = Vec::with_capacity(text.len());
        let mut caret = 0.0f32;
        let mut prev = None;
        for c in text.chars() {
            let id = font.glyph_id(c);
            if let Some(p) = prev {
                caret += font.kern(p, id);
            }
            glyphs.push(id.with_scale_and_position(scale, ab_glyph::point(caret, font.ascent())));
            caret += font.h_advance(id);
            prev = Some(id);
        }
        (glyphs, caret, font.height())
    }
}

impl DrawingBackend for Canvas<'_> {
    type ErrorType = BitmapError;

    fn get_size(&self) -> (u32, u32) {
        self.bitmap.get_size()
    }

    fn ensure_prepared(&mut self) -> Result {
        self.bitmap.ensure_prepared()
    }

    fn present(&mut self) -> Result {
        self.bitmap.present()
    }

    fn draw_pixel(&mut self, point: BackendCoord, color: BackendColor) -> Result {
        self.bitmap.draw_pixel(point, color)
    }

    fn draw_line<S: BackendStyle>(
        &mut self,
        from: BackendCoord,
        to: BackendCoord,
        style: &S,
    ) -> Result {
        self.bitmap.draw_line(from, to, style)
    }

    fn draw_rect<S: BackendStyle>(
        &mut self,
        upper_left: BackendCoord,
        bottom_right: BackendCoord,
        style: &S,
        fill: bool,
    ) -> Result {
        self.bitmap.draw_rect(upper_left, bottom_right, style, fill)
    }

    /// A wide path as one polygon per segment and a disc at each joint. Plotters strokes a
    /// wide path as a single polygon whose edges meet at mitres; where the path turns back
    /// on itself (a one-sample spike, 0 → 1 → 0 within a pixel column) the inner mitre
    /// lies far along the segments, and the figure showed thin lines of the series' colour
    /// across the panels and the title where the data had none (docs/img/
    /// limits_case2_compare_limits.png before session 16; `tests/plot.rs`,
    /// `a_spike_stays_inside_its_panel`). Segments alone have no mitres.
    fn draw_path<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        path: I,
        style: &S,
    ) -> Result {
        let width = style.stroke_width();
        if width <= 1 {
            return self.bitmap.draw_path(path, style);
        }
        let mut prev: Option<BackendCoord> = None;
        for p in path {
            match prev {
                Some(a) if a == p => continue,
                Some(a) => self.bitmap.draw_path([a, p], style)?,
                None => {}
            }
            self.bitmap.draw_circle(p, width / 2, style, true)?;
            prev = Some(p);
        }
        Ok(())
    }

    fn draw_circle<S: BackendStyle>(
        &mut self,
        center: BackendCoord,
        radius: u32,
        style: &S,
        fill: bool,
    ) -> Result {
        self.bitmap.draw_circle(center, radius, style, fill)
    }

    fn fill_polygon<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        vert: I,
        style: &S,
    ) -> Result {
        self.bitmap.fill_polygon(vert, style)
    }

    fn blit_bitmap(&mut self, pos: BackendCoord, size: (u32, u32), src: &[u8]) -> Result {
        self.bitmap.blit_bitmap(pos, size, src)
    }

    fn estimate_text_size<S: BackendTextStyle>(&self, text: &str, style: &S) -> Result<(u32, u32)> {
        let (_, w, h) = self.layout(text, style.size());
        Ok((w.ceil() as u32, h.ceil() as u32))
    }

    fn draw_text<S: BackendTextStyle>(
        &mut self,
        text: &str,
        style: &S,
        pos: BackendCoord,
    ) -> Result {
        let color = style.color();
        if color.alpha == 0.0 {
            return Ok(());
        }
        let (glyphs, w, h) = self.layout(text, style.size());
        let (w, h) = (w.round() as i32, h.round() as i32);
        let anchor = style.anchor();
        let dx = match anchor.h_pos {
            HPos::Left => 0,
            HPos::Center => -w / 2,
            HPos::Right => -w,
        };
        let dy = match anchor.v_pos {
            VPos::Top => 0,
            VPos::Center => -h / 2,
            VPos::Bottom => -h,
        };
        let trans = style.transform();
        for glyph in glyphs {
            let Some(outline) = self.font.outline_glyph(glyph) else {
                continue; // a space
            };
            let b = outline.px_bounds();
            let (x0, y0) = (b.min.x as i32 + dx, b.min.y as i32 + dy);
            let mut result = Ok(());
            outline.draw(|x, y, coverage| {
                if result.is_err() || coverage <= 0.0 {
                    return;
                }
                let (tx, ty) = trans.transform(x0 + x as i32, y0 + y as i32);
                let c = BackendColor {
                    alpha: color.alpha * f64::from(coverage.min(1.0)),
                    rgb: color.rgb,
                };
                result = self.bitmap.draw_pixel((pos.0 + tx, pos.1 + ty), c);
            });
            result?;
        }
        Ok(())
    }
}
