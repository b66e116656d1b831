//! Small helpers for writing SVG text.

use base64::Engine as _;

use super::raster::rgba_to_png;
use super::RenderError;

/// `s` escaped for XML text and attribute values.
pub(crate) fn esc(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for ch in s.chars() {
        match ch {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            // Control characters are not allowed in XML 1.0.
            c if (c as u32) < 0x20 && !matches!(c, '\t' | '\n' | '\r') => out.push(' '),
            c => out.push(c),
        }
    }
    out
}

/// A `data:image/png;base64,…` URL of straight RGBA pixels.
pub(crate) fn png_data_url(
    width_px: u32,
    height_px: u32,
    rgba: &[u8],
) -> Result<String, RenderError> {
    let png = rgba_to_png(width_px, height_px, rgba)?;
    Ok(format!(
        "data:image/png;base64,{}",
        base64::engine::general_purpose::STANDARD.encode(png)
    ))
}

/// Upscales straight RGBA pixels by an integer factor, nearest neighbour, so that small grids stay
/// crisp in every viewer (SVG viewers smooth embedded images otherwise).
pub(crate) fn upscale(width_px: u32, height_px: u32, rgba: &[u8], k: u32) -> Vec<u8> {
    let (w, h, k) = (width_px as usize, height_px as usize, k.max(1) as usize);
    let mut out = Vec::with_capacity(w * h * k * k * 4);
    for r in 0..h {
        let row = &rgba[r * w * 4..(r + 1) * w * 4];
        let mut line = Vec::with_capacity(w * k * 4);
        for px in row.chunks_exact(4) {
            for _ in 0..k {
                line.extend_from_slice(px);
            }
        }
        for _ in 0..k {
            out.extend_from_slice(&line);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn escapes_markup() {
        assert_eq!(esc("a<b & \"c\"\u{1}"), "a&lt;b &amp; &quot;c&quot; ");
    }

    #[test]
    fn upscaling_repeats_pixels() {
        let px = [1, 2, 3, 255, 4, 5, 6, 255];
        let up = upscale(2, 1, &px, 2);
        assert_eq!(up.len(), 2 * 2 * 2 * 4);
        assert_eq!(
            &up[0..16],
            &[1, 2, 3, 255, 1, 2, 3, 255, 4, 5, 6, 255, 4, 5, 6, 255]
        );
        assert_eq!(&up[0..16], &up[16..32]);
    }

    #[test]
    fn data_urls_hold_a_png() {
        let url = png_data_url(1, 1, &[9, 9, 9, 255]).unwrap();
        let b64 = url.strip_prefix("data:image/png;base64,").unwrap();
        let png = base64::engine::general_purpose::STANDARD
            .decode(b64)
            .unwrap();
        assert_eq!(&png[1..4], b"PNG");
    }
}
