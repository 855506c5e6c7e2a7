//! PNG output of a rendered view, written atomically (temporary file, then rename).

use std::path::Path;

/// Writes `rgba` (`width × height` RGBA8 sRGB, top row first) as a PNG at `path`.
pub fn write_png(
    path: &Path,
    width: u32,
    height: u32,
    rgba: &[u8],
) -> Result<(), crate::RenderError> {
    if rgba.len() != (width * height * 4) as usize {
        return Err(crate::RenderError::Image(format!(
            "{} bytes is not a {width}×{height} RGBA image",
            rgba.len()
        )));
    }
    isoscope_mesh::io::atomic_write(path, |w| {
        let mut enc = png::Encoder::new(w, width, height);
        enc.set_color(png::ColorType::Rgba);
        enc.set_depth(png::BitDepth::Eight);
        enc.set_source_srgb(png::SrgbRenderingIntent::Perceptual);
        let mut writer = enc.write_header().map_err(std::io::Error::other)?;
        writer
            .write_image_data(rgba)
            .map_err(std::io::Error::other)?;
        writer.finish().map_err(std::io::Error::other)
    })
    .map_err(|e| crate::RenderError::Image(e.to_string()))
}

/// An image size written `WIDTHxHEIGHT` (`x` or `X`), each side 16 to 8192 pixels.
pub fn parse_size(s: &str) -> Option<(u32, u32)> {
    let (w, h) = s.split_once(['x', 'X'])?;
    let side = |v: &str| {
        v.trim()
            .parse::<u32>()
            .ok()
            .filter(|v| (16..=8192).contains(v))
    };
    Some((side(w)?, side(h)?))
}

/// Fraction of pixels that differ from the top-left pixel: 0 for a blank image.
pub fn non_blank_fraction(rgba: &[u8]) -> f64 {
    let Some(first) = rgba.get(..4) else {
        return 0.0;
    };
    let px = rgba.len() / 4;
    let differ = rgba.chunks_exact(4).filter(|p| *p != first).count();
    differ as f64 / px.max(1) as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes() {
        assert_eq!(parse_size("1280x800"), Some((1280, 800)));
        assert_eq!(parse_size(" 64 X 32"), Some((64, 32)));
        for bad in ["1280", "8x800", "100x9000", "axb", ""] {
            assert_eq!(parse_size(bad), None, "{bad}");
        }
    }
}
