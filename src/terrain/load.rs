//! [`load`]: bytes of a terrain file → [`Grid`]. Picks the format by the file name's extension and, for
//! a terrain YAML, fetches the files it names through the caller's `fetch`.

use crate::terrain::bounds::{check_elevations, check_georef};
use crate::terrain::fetch::TerrainFiles;
use crate::terrain::raster::Raster;
use crate::terrain::spec::{extension, Crop, DemFormat, HeightsSource, TerrainFile};
use crate::terrain::tileset;
use crate::terrain::voids::{fill_voids, VoidPolicy};
use crate::terrain::window::LatLonBox;
use crate::terrain::window::{crop, crop_values, window_of_box};
use crate::terrain::{
    asc, csv, downsample, geotiff, hgt, rasterise_no_fly, Crs, Grid, TerrainError,
};

/// The files a terrain YAML names (paths as written there, relative to the YAML): any
/// `FnMut(&str) -> io::Result<Vec<u8>>`, or a [`TerrainFiles`] that reads parts of them.
type Fetch<'a> = dyn TerrainFiles + 'a;

/// What a load did beyond the grid itself, for the user's information.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct LoadReport {
    /// Rows × columns of the source raster before cropping.
    pub source_size: (usize, usize),
    /// Void (NODATA) cells inside the crop window, before downsampling.
    pub voids: usize,
    /// Cells of the final grid that are obstacles because they hold a void (`voids: obstacle`).
    pub void_obstacles: usize,
    /// Cells of the final grid marked by the obstacle mask.
    pub mask_obstacles: usize,
    /// Cells of the final grid that the terrain's own no-fly polygons blocked.
    pub no_fly_obstacles: usize,
    /// Tiles read, for a tile set.
    pub tiles_read: usize,
    /// Seam samples (of a tile set) that two tiles both held a value for.
    pub seam_compared: usize,
    /// Of those, the samples where the tiles disagreed (the higher value kept).
    pub seam_differing: usize,
}

/// Loads a terrain file. `name` is the file's name (its extension picks the format: `.yaml`/`.yml`
/// terrain YAML, `.csv` heights without georeference, `.asc`, `.hgt`, `.tif`/`.tiff`), `bytes` its
/// content, and `fetch` reads the files a YAML names (paths as written, relative to the YAML).
///
/// A bare DEM loads whole, with voids as obstacles; an `.asc` without a YAML has no georeference.
pub fn load(name: &str, bytes: &[u8], fetch: &mut Fetch<'_>) -> Result<Grid, TerrainError> {
    load_with_report(name, bytes, fetch).map(|(g, _)| g)
}

/// [`load`], also telling what happened to voids and obstacles.
pub fn load_with_report(
    name: &str,
    bytes: &[u8],
    fetch: &mut Fetch<'_>,
) -> Result<(Grid, LoadReport), TerrainError> {
    load_for_area(name, bytes, fetch, None)
}

/// [`load_with_report`] for a mission whose `area` (the box its places, zones and fence need, plus
/// its margin) cuts a tile set that has no `crop` of its own; other terrains load whole as ever.
pub fn load_for_area(
    name: &str,
    bytes: &[u8],
    fetch: &mut Fetch<'_>,
    area: Option<&LatLonBox>,
) -> Result<(Grid, LoadReport), TerrainError> {
    let stem = file_stem(name);
    match extension(name).as_str() {
        "yaml" | "yml" => load_yaml(name, text_of(name, bytes)?, fetch, area),
        "csv" => {
            let layer = csv::parse_heights(name, text_of(name, bytes)?)?;
            let report = LoadReport {
                source_size: (layer.rows, layer.cols),
                ..LoadReport::default()
            };
            let n = layer.values.len();
            Ok((
                Grid::new(
                    stem,
                    layer.rows,
                    layer.cols,
                    layer.values,
                    vec![false; n],
                    None,
                )?,
                report,
            ))
        }
        _ => match DemFormat::from_name(name) {
            Some(format) => {
                let raster = read_dem(name, bytes, format, None, None)?;
                finish(stem, name, raster, None, 1, VoidPolicy::Obstacle)
            }
            None => Err(TerrainError::UnknownFormat {
                name: name.to_string(),
            }),
        },
    }
}

/// Loads a terrain YAML (`file` names it; `text` is its content); `area` cuts a tile set without a
/// `crop` (see [`load_for_area`]).
fn load_yaml(
    file: &str,
    text: &str,
    fetch: &mut Fetch<'_>,
    area: Option<&LatLonBox>,
) -> Result<(Grid, LoadReport), TerrainError> {
    let spec = TerrainFile::from_yaml(file, text)?;
    let mut crop_spec = spec.crop(file)?;
    let mut tiles = None;
    let (raster, source_name) = match spec.heights_source(file)? {
        HeightsSource::Tiles { folder, format } => {
            let area = match (crop_spec, area) {
                (Some(Crop::Box(b)), _) => b,
                (None, Some(a)) => *a,
                _ => {
                    return Err(TerrainError::TileSetNeedsArea {
                        file: file.to_string(),
                    })
                }
            };
            let t = tileset::read_area(&folder, format, file, &area, fetch)?;
            crop_spec = Some(Crop::Cells(t.window));
            tiles = Some((t.tiles_read.len(), t.seams));
            (t.raster, folder)
        }
        HeightsSource::Csv { path, georef } => {
            let bytes = get(fetch, file, &path)?;
            let layer = csv::parse_heights(&path, text_of(&path, &bytes)?)?;
            (
                Raster::new(&path, layer.rows, layer.cols, layer.values, georef)?,
                path,
            )
        }
        HeightsSource::Dem {
            path,
            format,
            crs,
            tile,
        } => {
            let bytes = get(fetch, file, &path)?;
            (read_dem(&path, &bytes, format, crs, tile.as_deref())?, path)
        }
    };
    let name = spec.name.clone().unwrap_or_else(|| file_stem(file));
    let (mut grid, mut report) = finish(
        name,
        &source_name,
        raster,
        crop_spec,
        spec.downsample,
        spec.voids,
    )?;
    if let Some((read, seams)) = tiles {
        report.tiles_read = read;
        report.seam_compared = seams.compared;
        report.seam_differing = seams.differing;
    }

    if let Some(path) = &spec.obstacles_csv {
        let bytes = get(fetch, file, path)?;
        let mask = csv::parse_mask(path, text_of(path, &bytes)?)?;
        if (mask.rows, mask.cols) != (grid.rows(), grid.cols()) {
            let resampled = spec.crop.is_some() || tiles.is_some() || spec.downsample > 1;
            return Err(TerrainError::LayersDisagree {
                first: if resampled {
                    format!("{source_name} after crop/downsample")
                } else {
                    source_name.clone()
                },
                first_rows: grid.rows(),
                first_cols: grid.cols(),
                second: path.clone(),
                second_rows: mask.rows,
                second_cols: mask.cols,
            });
        }
        for (i, b) in mask.values.iter().enumerate() {
            if *b {
                let cell = grid.cell_at(i);
                if !grid.is_blocked(cell) {
                    report.mask_obstacles += 1;
                }
                grid.set_blocked(cell, true);
            }
        }
    }
    for (i, zone) in spec.no_fly.iter().enumerate() {
        let label = zone.name.clone().unwrap_or_else(|| format!("no_fly[{i}]"));
        report.no_fly_obstacles +=
            rasterise_no_fly(&mut grid, &zone.polygon).map_err(|e| TerrainError::Config {
                file: file.to_string(),
                message: format!("no-fly zone `{label}`: {e}"),
            })?;
    }
    Ok((grid, report))
}

/// A file the YAML `by` names, whole.
fn get(fetch: &mut Fetch<'_>, by: &str, path: &str) -> Result<Vec<u8>, TerrainError> {
    fetch.read(path).map_err(|source| TerrainError::Fetch {
        path: path.to_string(),
        by: by.to_string(),
        source,
    })
}

fn read_dem(
    path: &str,
    bytes: &[u8],
    format: DemFormat,
    crs: Option<Crs>,
    tile: Option<&str>,
) -> Result<Raster, TerrainError> {
    match format {
        DemFormat::Asc => {
            let g = asc::parse(path, text_of(path, bytes)?)?;
            let georef = match crs {
                Some(c) => Some(g.georef(c).ok_or_else(|| TerrainError::AscHeader {
                    file: path.to_string(),
                    line: 1,
                    message: "the header does not fit the CRS".into(),
                })?),
                None => None,
            };
            Ok(Raster { georef, ..g.raster })
        }
        DemFormat::Hgt => {
            let corner =
                hgt::tile_corner(tile.unwrap_or(path)).ok_or_else(|| TerrainError::HgtName {
                    file: tile.unwrap_or(path).to_string(),
                })?;
            hgt::parse(path, bytes, corner)
        }
        DemFormat::Geotiff => Ok(geotiff::parse(path, bytes, crs)?.raster),
    }
}

/// Fill voids → crop → downsample → grid with void obstacles.
fn finish(
    name: String,
    source: &str,
    raster: Raster,
    crop_spec: Option<Crop>,
    factor: usize,
    voids: VoidPolicy,
) -> Result<(Grid, LoadReport), TerrainError> {
    check_elevations(source, &raster)?;
    if let Some(g) = &raster.georef {
        check_georef(source, g, raster.rows, raster.cols)?;
    }
    let mut report = LoadReport {
        source_size: (raster.rows, raster.cols),
        ..LoadReport::default()
    };
    // Fill over the whole source so that voids at a crop edge take their true neighbours' heights.
    let mut raster = raster;
    let was_void = fill_voids(&mut raster, source)?;
    let window = match crop_spec {
        None => None,
        Some(Crop::Cells(w)) => Some(w),
        Some(Crop::Box(b)) => Some(window_of_box(&raster, &b)?),
    };
    let (raster, was_void) = match window {
        None => (raster, was_void),
        Some(w) => {
            let cropped = crop(&raster, &w)?;
            let mask = crop_values(&was_void, raster.cols, &w);
            (cropped, mask)
        }
    };
    report.voids = was_void.iter().filter(|v| **v).count();
    let blocked = match voids {
        VoidPolicy::Obstacle => was_void,
        VoidPolicy::Fill => vec![false; raster.heights_m.len()],
    };
    let (raster, blocked) = downsample::downsample_max(&raster, &blocked, factor);
    report.void_obstacles = blocked.iter().filter(|b| **b).count();
    let grid = Grid::new(
        name,
        raster.rows,
        raster.cols,
        raster.heights_m,
        blocked,
        raster.georef,
    )?;
    Ok((grid, report))
}

/// UTF-8 text of a file, without a byte-order mark.
fn text_of<'a>(name: &str, bytes: &'a [u8]) -> Result<&'a str, TerrainError> {
    let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    std::str::from_utf8(bytes).map_err(|e| TerrainError::NotText {
        file: name.to_string(),
        offset: e.valid_up_to(),
    })
}

fn file_stem(name: &str) -> String {
    let base = name.rsplit(['/', '\\']).next().unwrap_or(name);
    match base.rsplit_once('.') {
        Some((stem, _)) if !stem.is_empty() => stem.to_string(),
        _ => base.to_string(),
    }
}
