//! Pictures of missions and benchmarks: SVG written by this module, PNG rasterised from that SVG.
//!
//! * `map` draws a mission: the terrain as a shaded colour map with an elevation colour bar and a
//!   distance scale bar, obstacles, start and goal, one path per algorithm with a legend, and the
//!   mission's numbered waypoints ([`map_svg`]).
//! * `profile` draws a mission's elevation profile: terrain under the path, the band, the altitude
//!   flown ([`profile_svg`] of an [`ElevationProfile`]).
//! * `convergence` draws the paper's convergence figures (Figures 6-9 and 11-14) from
//!   `crate::planner::trials::TrialSummary::convergence`.
//! * `raster` turns any of these SVGs into a PNG with resvg and the DejaVu Sans font that the
//!   `dejavu` crate embeds, so pictures look the same on every machine and need no system font.
//!
//! Everything here is pure: renderers return strings or bytes and never touch the filesystem.

mod colour;
mod convergence;
mod error;
mod fence_layer;
mod map;
mod profile;
pub(crate) mod raster;
mod scale;
mod svg;

pub use convergence::{convergence_svg, Metric};
pub use error::RenderError;
pub use fence_layer::FenceLayer;
pub use map::{map_svg, MapScene, PathLayer, TrackLayer, WaypointMark};
pub use profile::{profile_svg, ElevationProfile};
pub(crate) use raster::svg_to_png;

/// The size of a picture in pixels (SVG user units are pixels too).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Size {
    /// Width, pixels.
    pub width_px: u32,
    /// Height, pixels.
    pub height_px: u32,
}

impl Size {
    /// The smallest picture the renderers lay out: smaller ones cannot hold the legend.
    const MIN: Size = Size {
        width_px: 240,
        height_px: 200,
    };
    /// The largest picture: 8192 × 8192 pixels (256 MiB of RGBA when rasterised).
    const MAX: Size = Size {
        width_px: 8192,
        height_px: 8192,
    };

    /// A size of `width_px` × `height_px`, checked against `Size::MIN` and `Size::MAX`.
    pub fn new(width_px: u32, height_px: u32) -> Result<Self, RenderError> {
        let ok = |v: u32, lo: u32, hi: u32| (lo..=hi).contains(&v);
        if ok(width_px, Self::MIN.width_px, Self::MAX.width_px)
            && ok(height_px, Self::MIN.height_px, Self::MAX.height_px)
        {
            Ok(Self {
                width_px,
                height_px,
            })
        } else {
            Err(RenderError::Size {
                width_px,
                height_px,
            })
        }
    }
}

/// The output format of a picture.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ImageFormat {
    /// Scalable vector graphics (text drawn by the viewer).
    Svg,
    /// Portable network graphics, rasterised with the embedded font.
    Png,
}

impl ImageFormat {
    /// The format named by a file extension (`png`, `svg`, any case); `None` for any other.
    pub fn from_extension(ext: &str) -> Option<Self> {
        match ext.to_ascii_lowercase().as_str() {
            "svg" => Some(Self::Svg),
            "png" => Some(Self::Png),
            _ => None,
        }
    }

    /// The file extension, without the dot.
    pub fn extension(self) -> &'static str {
        match self {
            Self::Svg => "svg",
            Self::Png => "png",
        }
    }
}

/// Encodes an SVG of `size` in `format`: the SVG's own bytes, or a PNG rasterised from it.
pub fn encode(svg: &str, size: Size, format: ImageFormat) -> Result<Vec<u8>, RenderError> {
    match format {
        ImageFormat::Svg => Ok(svg.as_bytes().to_vec()),
        ImageFormat::Png => svg_to_png(svg, size),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_outside_the_limits_are_refused() {
        assert!(Size::new(800, 600).is_ok());
        assert!(Size::new(100, 600).is_err());
        assert!(Size::new(800, 10_000).is_err());
    }

    #[test]
    fn formats_come_from_extensions() {
        assert_eq!(ImageFormat::from_extension("PNG"), Some(ImageFormat::Png));
        assert_eq!(ImageFormat::from_extension("svg"), Some(ImageFormat::Svg));
        assert_eq!(ImageFormat::from_extension("jpg"), None);
    }
}
