//! Linear RGB images and PNG output.

use std::fs::File;
use std::io::BufWriter;
use std::path::Path;

use crate::ShadeError;

/// A linear-RGB `f32` image, row-major, top row first.
#[derive(Debug, Clone, PartialEq)]
pub struct Image {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `width * height` linear RGB pixels.
    pub pixels: Vec<[f32; 3]>,
}

impl Image {
    /// An image filled with one colour.
    pub fn filled(width: u32, height: u32, color: [f32; 3]) -> Self {
        Self {
            width,
            height,
            pixels: vec![color; width as usize * height as usize],
        }
    }

    /// The pixel at column `x`, row `y`. Panics out of range.
    pub fn pixel(&self, x: u32, y: u32) -> [f32; 3] {
        self.pixels[y as usize * self.width as usize + x as usize]
    }

    /// 8-bit sRGB bytes (RGB, row-major), values clamped to `[0, 1]`.
    pub fn to_srgb8(&self) -> Vec<u8> {
        self.pixels.iter().flat_map(|p| p.map(linear_to_srgb8)).collect()
    }

    /// Places `other` with its top-left corner at `(x0, y0)`, clipping.
    pub fn blit(&mut self, other: &Image, x0: u32, y0: u32) {
        for y in 0..other.height {
            let ty = y0 + y;
            if ty >= self.height {
                break;
            }
            for x in 0..other.width {
                let tx = x0 + x;
                if tx >= self.width {
                    break;
                }
                self.pixels[ty as usize * self.width as usize + tx as usize] = other.pixel(x, y);
            }
        }
    }

    /// Images side by side (top-aligned) on a background colour.
    pub fn side_by_side(images: &[Image], background: [f32; 3]) -> Image {
        let width = images.iter().map(|i| i.width).sum();
        let height = images.iter().map(|i| i.height).max().unwrap_or(0);
        let mut out = Image::filled(width, height, background);
        let mut x = 0;
        for i in images {
            out.blit(i, x, 0);
            x += i.width;
        }
        out
    }

    /// Writes an 8-bit sRGB PNG.
    pub fn write_png(&self, path: impl AsRef<Path>) -> Result<(), ShadeError> {
        let path = path.as_ref();
        let err = |reason: String| ShadeError::Write {
            path: path.to_path_buf(),
            reason,
        };
        let file = File::create(path).map_err(|e| err(e.to_string()))?;
        let mut enc = png::Encoder::new(BufWriter::new(file), self.width, self.height);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        enc.set_source_srgb(png::SrgbRenderingIntent::Perceptual);
        let mut w = enc.write_header().map_err(|e| err(e.to_string()))?;
        w.write_image_data(&self.to_srgb8())
            .map_err(|e| err(e.to_string()))?;
        w.finish().map_err(|e| err(e.to_string()))
    }
}

/// The sRGB transfer function, quantised to 8 bits.
fn linear_to_srgb8(v: f32) -> u8 {
    let v = if v.is_nan() { 0.0 } else { v.clamp(0.0, 1.0) };
    let s = if v <= 0.003_130_8 {
        12.92 * v
    } else {
        1.055 * v.powf(1.0 / 2.4) - 0.055
    };
    (s * 255.0 + 0.5) as u8
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn srgb_endpoints_and_midtone() {
        assert_eq!(linear_to_srgb8(0.0), 0);
        assert_eq!(linear_to_srgb8(1.0), 255);
        assert_eq!(linear_to_srgb8(f32::NAN), 0);
        assert_eq!(linear_to_srgb8(0.18), 118);
    }

    #[test]
    fn png_round_trip_writes_a_file() {
        let mut img = Image::filled(4, 3, [0.0, 0.5, 1.0]);
        img.pixels[5] = [1.0, 0.0, 0.0];
        let path = std::env::temp_dir().join(format!("hair-shade-test-{}.png", std::process::id()));
        img.write_png(&path).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        assert_eq!(&bytes[1..4], b"PNG");
        let _ = std::fs::remove_file(&path);
        let bad = img.write_png("/nonexistent-dir/x.png").unwrap_err();
        assert!(bad.to_string().contains("/nonexistent-dir/x.png"));
    }
}
