//! GeoTIFF DEM reader (one band; strips or tiles, any compression the `tiff` crate decodes).
//!
//! Reads integer (8/16/32-bit, signed or not) and float (32/64-bit) samples. The georeference comes from
//! `ModelPixelScale` + one `ModelTiepoint` (or a `ModelTransformation` without rotation) and the
//! `GeoKeyDirectory`: geographic EPSG:4326, or projected UTM EPSG:326zz/327zz (WGS84) and 269zz (NAD83,
//! taken as WGS84). `GTRasterTypeGeoKey` decides the registration: PixelIsArea (default) ties the outer
//! corner of a pixel, PixelIsPoint its centre, so the outer corner is half a pixel further out. The
//! `GDAL_NODATA` tag's value becomes a void; so does NaN. Vertical units of feet (EPSG 9002, 9003) are
//! converted to metres.

use std::io::Cursor;

use tiff::decoder::{Decoder, DecodingResult, Limits};
use tiff::tags::Tag;
use tiff::ColorType;

use crate::geo::Georef;
use crate::terrain::raster::{check_size, Raster};
use crate::terrain::{Crs, TerrainError};

const GT_MODEL_TYPE: u16 = 1024;
const GT_RASTER_TYPE: u16 = 1025;
const GEOGRAPHIC_TYPE: u16 = 2048;
const GEOG_ANGULAR_UNITS: u16 = 2054;
const PROJECTED_CS_TYPE: u16 = 3072;
const PROJ_LINEAR_UNITS: u16 = 3076;
const VERTICAL_UNITS: u16 = 4099;
const RASTER_PIXEL_IS_POINT: u16 = 2;

/// A decoded GeoTIFF: its raster (with georeference if the file has one we understand) and what the
/// tags said, for messages and tests.
#[derive(Debug, Clone, PartialEq)]
pub struct GeoTiff {
    /// Heights in metres (NaN for NODATA).
    pub raster: Raster,
    /// The CRS from the GeoKeys, if any.
    pub crs: Option<Crs>,
    /// Whether the file registers pixels as points (PixelIsPoint).
    pub pixel_is_point: bool,
    /// The `GDAL_NODATA` value, if any.
    pub nodata: Option<f64>,
}

/// Decodes a GeoTIFF DEM. `file` names it in errors. `crs_override` supplies the CRS when the file has
/// no GeoKeys; if the file has a CRS, the two must agree.
pub fn parse(file: &str, bytes: &[u8], crs_override: Option<Crs>) -> Result<GeoTiff, TerrainError> {
    let unsupported = |what: String| TerrainError::TiffUnsupported {
        file: file.to_string(),
        what,
    };
    let tiff_err = |e: tiff::TiffError| TerrainError::Tiff {
        file: file.to_string(),
        message: e.to_string(),
    };
    let mut limits = Limits::default();
    limits.decoding_buffer_size = crate::terrain::raster::MAX_CELLS * 8;
    let mut dec = Decoder::new(Cursor::new(bytes))
        .map_err(tiff_err)?
        .with_limits(limits);
    let (width, height) = dec.dimensions().map_err(tiff_err)?;
    let (cols, rows) = (width as usize, height as usize);
    check_size(file, rows, cols)?;
    match dec.colortype().map_err(tiff_err)? {
        ColorType::Gray(_) => {}
        other => {
            return Err(unsupported(format!(
                "{other:?} pixels; a DEM has one grey band"
            )))
        }
    }

    // Georeferencing tags first: no point decoding pixels we could not place.
    let scale = find_f64s(&mut dec, Tag::ModelPixelScaleTag, file)?;
    let tiepoints = find_f64s(&mut dec, Tag::ModelTiepointTag, file)?;
    let transform = find_f64s(&mut dec, Tag::ModelTransformationTag, file)?;
    let keys = match dec.find_tag(Tag::GeoKeyDirectoryTag).map_err(tiff_err)? {
        Some(v) => Some(v.into_u16_vec().map_err(tiff_err)?),
        None => None,
    };
    let nodata = match dec.find_tag(Tag::GdalNodata).map_err(tiff_err)? {
        Some(v) => {
            let s = v.into_string().map_err(tiff_err)?;
            let t = s.trim_matches(|c: char| c == '\0' || c.is_whitespace());
            Some(
                t.parse::<f64>()
                    .map_err(|_| unsupported(format!("GDAL_NODATA `{t}` is not a number")))?,
            )
        }
        None => None,
    };
    let geokeys = keys
        .as_deref()
        .map(|k| parse_geokeys(k, file))
        .transpose()?;
    let pixel_is_point = geokeys
        .as_ref()
        .is_some_and(|g| g.raster_type == Some(RASTER_PIXEL_IS_POINT));
    let file_crs = match &geokeys {
        Some(g) => g.crs(file)?,
        None => None,
    };
    let crs = match (file_crs, crs_override) {
        (Some(a), Some(b)) if a != b => {
            return Err(unsupported(format!(
                "the file's CRS {a:?} disagrees with the terrain YAML's {b:?}"
            )))
        }
        (a, b) => a.or(b),
    };
    let vertical_scale = match geokeys.as_ref().and_then(|g| g.vertical_units) {
        None | Some(9001) => 1.0,
        Some(9002) => 0.3048,
        Some(9003) => 1200.0 / 3937.0,
        Some(u) => return Err(unsupported(format!("vertical units EPSG:{u}"))),
    };

    let georef = match crs {
        None => None,
        Some(crs) => Some(placement(
            crs,
            scale.as_deref(),
            tiepoints.as_deref(),
            transform.as_deref(),
            pixel_is_point,
            file,
        )?),
    };

    let data = dec.read_image().map_err(tiff_err)?;
    let mut heights = to_f64(data, file)?;
    if heights.len() != rows * cols {
        return Err(unsupported(format!(
            "{} samples decoded for {rows}×{cols} pixels (more than one sample per pixel?)",
            heights.len()
        )));
    }
    for h in &mut heights {
        if h.is_nan() || Some(*h) == nodata {
            *h = f64::NAN;
        } else if !h.is_finite() {
            return Err(unsupported(format!("an infinite sample value {h}")));
        } else {
            *h *= vertical_scale;
        }
    }
    Ok(GeoTiff {
        raster: Raster::new(file, rows, cols, heights, georef)?,
        crs,
        pixel_is_point,
        nodata,
    })
}

fn find_f64s(
    dec: &mut Decoder<Cursor<&[u8]>>,
    tag: Tag,
    file: &str,
) -> Result<Option<Vec<f64>>, TerrainError> {
    let err = |e: tiff::TiffError| TerrainError::Tiff {
        file: file.to_string(),
        message: format!("{tag:?}: {e}"),
    };
    match dec.find_tag(tag).map_err(err)? {
        Some(v) => Ok(Some(v.into_f64_vec().map_err(err)?)),
        None => Ok(None),
    }
}

#[derive(Debug, Default)]
struct GeoKeys {
    model_type: Option<u16>,
    raster_type: Option<u16>,
    geographic_type: Option<u16>,
    angular_units: Option<u16>,
    projected_type: Option<u16>,
    linear_units: Option<u16>,
    vertical_units: Option<u16>,
}

impl GeoKeys {
    fn crs(&self, file: &str) -> Result<Option<Crs>, TerrainError> {
        let unsupported = |what: String| TerrainError::TiffUnsupported {
            file: file.to_string(),
            what,
        };
        match self.model_type {
            Some(1) => {
                let code = self.projected_type.ok_or_else(|| {
                    unsupported("a projected model without ProjectedCSTypeGeoKey".into())
                })?;
                if let Some(u) = self.linear_units.filter(|u| *u != 9001) {
                    return Err(unsupported(format!(
                        "linear units EPSG:{u} (need metres, 9001)"
                    )));
                }
                match Crs::from_epsg(u32::from(code)) {
                    Some(c @ Crs::Utm { .. }) => Ok(Some(c)),
                    _ => Err(unsupported(format!(
                        "projected CRS EPSG:{code} (supported: UTM 326zz, 327zz, 269zz)"
                    ))),
                }
            }
            Some(2) => {
                let code = self.geographic_type.unwrap_or(4326);
                if code != 4326 {
                    return Err(unsupported(format!(
                        "geographic CRS EPSG:{code} (supported: 4326, WGS84)"
                    )));
                }
                if let Some(u) = self.angular_units.filter(|u| *u != 9102) {
                    return Err(unsupported(format!(
                        "angular units EPSG:{u} (need degrees, 9102)"
                    )));
                }
                Ok(Some(Crs::Geographic))
            }
            Some(3) => Err(unsupported("a geocentric model".into())),
            Some(m) => Err(unsupported(format!("GTModelTypeGeoKey {m}"))),
            None => Ok(None),
        }
    }
}

/// Reads the GeoKeyDirectory: a header of four shorts, then (key, location, count, value) entries.
/// Only keys stored inline (location 0) matter to us.
fn parse_geokeys(k: &[u16], file: &str) -> Result<GeoKeys, TerrainError> {
    let bad = || TerrainError::Tiff {
        file: file.to_string(),
        message: "malformed GeoKeyDirectory".into(),
    };
    let n = usize::from(*k.get(3).ok_or_else(bad)?);
    let entries = k.get(4..4 + 4 * n).ok_or_else(bad)?;
    let mut g = GeoKeys::default();
    for e in entries.chunks_exact(4) {
        let (id, location, value) = (e[0], e[1], e[3]);
        if location != 0 {
            continue;
        }
        let slot = match id {
            GT_MODEL_TYPE => &mut g.model_type,
            GT_RASTER_TYPE => &mut g.raster_type,
            GEOGRAPHIC_TYPE => &mut g.geographic_type,
            GEOG_ANGULAR_UNITS => &mut g.angular_units,
            PROJECTED_CS_TYPE => &mut g.projected_type,
            PROJ_LINEAR_UNITS => &mut g.linear_units,
            VERTICAL_UNITS => &mut g.vertical_units,
            _ => continue,
        };
        *slot = Some(value);
    }
    Ok(g)
}

/// The outer north-west corner and cell size from the model tags.
fn placement(
    crs: Crs,
    scale: Option<&[f64]>,
    tiepoints: Option<&[f64]>,
    transform: Option<&[f64]>,
    pixel_is_point: bool,
    file: &str,
) -> Result<Georef, TerrainError> {
    let unsupported = |what: &str| TerrainError::TiffUnsupported {
        file: file.to_string(),
        what: what.to_string(),
    };
    // (x, y) of raster point (0, 0), and the pixel size (sx east, sy south).
    let (x0, y0, sx, sy) = match (scale, tiepoints, transform) {
        (Some(s), Some(t), _) => {
            if s.len() < 2 || t.len() < 6 {
                return Err(unsupported("ModelPixelScale/ModelTiepoint too short"));
            }
            if t.len() > 6 {
                return Err(unsupported(
                    "several tiepoints (a warped raster); one tiepoint and a pixel scale are needed",
                ));
            }
            let (i, j, x, y) = (t[0], t[1], t[3], t[4]);
            (x - i * s[0], y + j * s[1], s[0], s[1])
        }
        (_, _, Some(m)) if m.len() == 16 => {
            if m[1] != 0.0 || m[4] != 0.0 {
                return Err(unsupported("a rotated ModelTransformation"));
            }
            (m[3], m[7], m[0], -m[5])
        }
        _ => {
            return Err(unsupported(
                "no ModelPixelScale + ModelTiepoint or ModelTransformation",
            ))
        }
    };
    if !(sx > 0.0
        && sy > 0.0
        && x0.is_finite()
        && y0.is_finite()
        && sx.is_finite()
        && sy.is_finite())
    {
        return Err(unsupported(
            "a pixel scale that is not positive and finite (only north-up rasters are read)",
        ));
    }
    // Raster space (0,0) is the outer corner of the first pixel for PixelIsArea, its centre for
    // PixelIsPoint.
    let (west, north) = if pixel_is_point {
        (x0 - sx / 2.0, y0 + sy / 2.0)
    } else {
        (x0, y0)
    };
    crs.georef(west, north, sx, sy)
        .ok_or_else(|| unsupported("non-square pixels in a UTM raster"))
}

fn to_f64(data: DecodingResult, file: &str) -> Result<Vec<f64>, TerrainError> {
    Ok(match data {
        DecodingResult::U8(v) => v.into_iter().map(f64::from).collect(),
        DecodingResult::I8(v) => v.into_iter().map(f64::from).collect(),
        DecodingResult::U16(v) => v.into_iter().map(f64::from).collect(),
        DecodingResult::I16(v) => v.into_iter().map(f64::from).collect(),
        DecodingResult::U32(v) => v.into_iter().map(f64::from).collect(),
        DecodingResult::I32(v) => v.into_iter().map(f64::from).collect(),
        DecodingResult::F32(v) => v.into_iter().map(f64::from).collect(),
        DecodingResult::F64(v) => v,
        _ => {
            return Err(TerrainError::TiffUnsupported {
                file: file.to_string(),
                what: "64-bit integer or 16-bit float samples".into(),
            })
        }
    })
}
