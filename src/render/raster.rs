//! SVG to PNG with resvg, using only the DejaVu Sans faces embedded by the `dejavu` crate: no system
//! fonts and no files are read (image references other than `data:` URLs are ignored).

use std::sync::{Arc, OnceLock};

use resvg::tiny_skia::{Pixmap, Transform};
use resvg::usvg::{self, fontdb, ImageHrefResolver};

use super::{RenderError, Size};

/// The font family every renderer here names first.
pub(crate) const FONT_FAMILY: &str = "DejaVu Sans";

/// The font database, built once: DejaVu Sans regular and bold, also answering for `sans-serif`.
fn fonts() -> Arc<fontdb::Database> {
    static DB: OnceLock<Arc<fontdb::Database>> = OnceLock::new();
    DB.get_or_init(|| {
        let mut db = fontdb::Database::new();
        db.load_font_data(dejavu::sans::regular().to_vec());
        db.load_font_data(dejavu::sans::bold().to_vec());
        db.set_sans_serif_family(FONT_FAMILY);
        Arc::new(db)
    })
    .clone()
}

/// Rasterises `svg` to a PNG of exactly `size`, scaling the SVG's own canvas to fit.
pub(crate) fn svg_to_png(svg: &str, size: Size) -> Result<Vec<u8>, RenderError> {
    let opt = usvg::Options {
        font_family: FONT_FAMILY.to_owned(),
        fontdb: fonts(),
        image_href_resolver: ImageHrefResolver {
            resolve_data: ImageHrefResolver::default_data_resolver(),
            // Keep rasterising pure: never read a file an SVG names.
            resolve_string: Box::new(|_, _| None),
        },
        ..usvg::Options::default()
    };
    let tree = usvg::Tree::from_str(svg, &opt).map_err(|e| RenderError::Svg(e.to_string()))?;
    let mut pixmap = Pixmap::new(size.width_px, size.height_px).ok_or(RenderError::Size {
        width_px: size.width_px,
        height_px: size.height_px,
    })?;
    pixmap.fill(resvg::tiny_skia::Color::WHITE);
    let t = tree.size();
    let transform = Transform::from_scale(
        size.width_px as f32 / t.width(),
        size.height_px as f32 / t.height(),
    );
    resvg::render(&tree, transform, &mut pixmap.as_mut());
    // The background is opaque white, so premultiplied RGBA is plain RGBA with alpha 255.
    let rgb: Vec<u8> = pixmap
        .data()
        .chunks_exact(4)
        .flat_map(|p| [p[0], p[1], p[2]])
        .collect();
    encode_rgb(size.width_px, size.height_px, &rgb)
}

/// Encodes 8-bit RGB pixels, row-major, as a compact PNG (adaptive filters, best compression: the
/// README's pictures are committed, so bytes matter more than milliseconds).
fn encode_rgb(width_px: u32, height_px: u32, rgb: &[u8]) -> Result<Vec<u8>, RenderError> {
    let mut out = Vec::new();
    let mut enc = png::Encoder::new(&mut out, width_px, height_px);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    enc.set_compression(png::Compression::Best);
    enc.set_adaptive_filter(png::AdaptiveFilterType::Adaptive);
    let mut w = enc
        .write_header()
        .map_err(|e| RenderError::Png(e.to_string()))?;
    w.write_image_data(rgb)
        .map_err(|e| RenderError::Png(e.to_string()))?;
    w.finish().map_err(|e| RenderError::Png(e.to_string()))?;
    Ok(out)
}

/// Encodes opaque RGBA pixels, row-major, as an RGB PNG (the alpha channel is dropped).
pub(crate) fn rgba_to_png(
    width_px: u32,
    height_px: u32,
    rgba: &[u8],
) -> Result<Vec<u8>, RenderError> {
    if rgba.len() != width_px as usize * height_px as usize * 4 {
        return Err(RenderError::Png(
            "pixel buffer does not match its size".into(),
        ));
    }
    let rgb: Vec<u8> = rgba
        .chunks_exact(4)
        .flat_map(|p| [p[0], p[1], p[2]])
        .collect();
    encode_rgb(width_px, height_px, &rgb)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_is_drawn_with_the_embedded_font() {
        let size = Size::new(240, 200).unwrap();
        let blank = r#"<svg xmlns="http://www.w3.org/2000/svg" width="240" height="200"></svg>"#;
        let text = r#"<svg xmlns="http://www.w3.org/2000/svg" width="240" height="200">
            <text x="10" y="100" font-family="sans-serif" font-size="40">Antplan</text></svg>"#;
        let a = svg_to_png(blank, size).unwrap();
        let b = svg_to_png(text, size).unwrap();
        let decode = |bytes: &[u8]| Pixmap::decode_png(bytes).unwrap();
        let dark = |p: &Pixmap| p.pixels().iter().filter(|c| c.red() < 128).count();
        assert_eq!(dark(&decode(&a)), 0);
        assert!(dark(&decode(&b)) > 200, "the text left no ink");
    }

    #[test]
    fn file_references_are_not_read() {
        let size = Size::new(240, 200).unwrap();
        let svg = r#"<svg xmlns="http://www.w3.org/2000/svg" xmlns:xlink="http://www.w3.org/1999/xlink" width="240" height="200">
            <image href="/etc/passwd" width="240" height="200"/></svg>"#;
        assert!(svg_to_png(svg, size).is_ok());
    }
}
