//! The bundled tile set `terrain/provence-tiles.yaml` (the SRTM3 tiles N43E006 and N43E007, two
//! releases that disagree on their shared column at 7°E) against the tiles read here byte by byte:
//! every cell of an area across the seam is its own tile's sample, the seam is one column holding the
//! higher value, and the bundled mission `esteron-seam` puts every waypoint on the right sample on
//! both sides, at distances an independent geodesic library (geographiclib) agrees with.

use std::path::PathBuf;

use antplan::files::TerrainDir;
use antplan::geo::LatLon;
use antplan::mission::area::terrain_area;
use antplan::mission::pipeline;
use antplan::mission::MissionFile;
use antplan::terrain::window::LatLonBox;
use antplan::terrain::{load_for_area, Cell, Grid, LoadReport};
use geographiclib_rs::{Geodesic, InverseGeodesic};

use crate::common::{antplan, antplan_in, stderr};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// One tile of `terrain/srtm3-provence`, decoded here: 1201 × 1201 big-endian i16, row 0 at 44°N.
struct Tile {
    lon0: f64,
    samples: Vec<i16>,
}

impl Tile {
    fn read(name: &str, lon0: f64) -> Tile {
        let bytes = std::fs::read(root().join("terrain/srtm3-provence").join(name)).unwrap();
        let samples = bytes
            .chunks_exact(2)
            .map(|b| i16::from_be_bytes([b[0], b[1]]))
            .collect();
        Tile { lon0, samples }
    }

    /// The sample centred at `p`, if `p` is within a thousandth of a sample of one of this tile's.
    fn at(&self, p: LatLon) -> Option<i16> {
        let r = (44.0 - p.lat_deg) * 1200.0;
        let c = (p.lon_deg - self.lon0) * 1200.0;
        let on_sample = (r - r.round()).abs() < 1e-3 && (c - c.round()).abs() < 1e-3;
        let inside = (0.0..=1200.0).contains(&r.round()) && (0.0..=1200.0).contains(&c.round());
        (on_sample && inside).then(|| self.samples[r.round() as usize * 1201 + c.round() as usize])
    }
}

fn tiles() -> (Tile, Tile) {
    (
        Tile::read("N43E006.hgt", 6.0),
        Tile::read("N43E007.hgt", 7.0),
    )
}

/// What the mosaic must hold at `p`: the one tile's sample, or on 7°E the higher of both.
fn expected(west: &Tile, east: &Tile, p: LatLon) -> f64 {
    match (west.at(p), east.at(p)) {
        (Some(a), Some(b)) => f64::from(a.max(b)),
        (Some(a), None) | (None, Some(a)) => f64::from(a),
        (None, None) => panic!("{p:?} is on no sample of either tile"),
    }
}

fn load_tiles(area: &LatLonBox) -> (Grid, LoadReport) {
    let dir = root().join("terrain");
    let yaml = std::fs::read(dir.join("provence-tiles.yaml")).unwrap();
    let mut files = TerrainDir::new(&dir);
    load_for_area("provence-tiles.yaml", &yaml, &mut files, Some(area)).unwrap()
}

#[test]
fn every_cell_across_the_seam_is_its_own_tiles_sample_and_the_seam_is_one_column() {
    let (west, east) = tiles();
    // The north of the tiles, where the two releases disagree most on 7°E.
    let area = LatLonBox {
        north_lat_deg: 43.99,
        south_lat_deg: 43.85,
        west_lon_deg: 6.97,
        east_lon_deg: 7.03,
    };
    let (grid, report) = load_tiles(&area);
    assert_eq!(report.tiles_read, 2);
    assert!(report.seam_differing > 100, "{report:?}");
    let mut seam_columns = Vec::new();
    for c in 0..grid.cols() {
        let top = grid.cell_centre(Cell::new(0, c)).unwrap();
        if (top.lon_deg - 7.0).abs() < 1e-9 {
            seam_columns.push(c);
        }
        for r in 0..grid.rows() {
            let cell = Cell::new(r, c);
            let p = grid.cell_centre(cell).unwrap();
            assert_eq!(
                grid.height_m(cell),
                expected(&west, &east, p),
                "{cell} at {p:?}"
            );
        }
    }
    assert_eq!(seam_columns.len(), 1, "{seam_columns:?}");
    // Where the tiles disagree most (row 45 of both: 602 m against 428 m), the higher is kept,
    // and the columns either side are each tile's own: a ridge of one column, not a shifted copy.
    let p = LatLon {
        lat_deg: 44.0 - 45.0 / 1200.0,
        lon_deg: 7.0,
    };
    let cell = grid.cell_of(p).unwrap();
    assert_eq!((west.at(p), east.at(p)), (Some(602), Some(428)));
    assert_eq!(grid.height_m(cell), 602.0);
    let c = seam_columns[0];
    assert_eq!(cell.col, c);
    assert_eq!(
        grid.height_m(Cell::new(cell.row, c - 1)),
        f64::from(west.samples[45 * 1201 + 1199])
    );
    assert_eq!(
        grid.height_m(Cell::new(cell.row, c + 1)),
        f64::from(east.samples[45 * 1201 + 1])
    );
}

fn esteron() -> MissionFile {
    let text = std::fs::read_to_string(root().join("missions/esteron-seam.yaml")).unwrap();
    MissionFile::from_yaml(&text).unwrap()
}

#[test]
fn esteron_seam_waypoints_are_on_their_samples_on_both_sides_of_7e() {
    let (west, east) = tiles();
    let file = esteron();
    let area = terrain_area(&file).expect("start and goal by lat/lon");
    let (grid, _) = load_tiles(&area);
    let planned = pipeline::run(&file, grid.clone()).unwrap();
    let wps = &planned.built.waypoints;
    let (mut w, mut e) = (0, 0);
    for wp in wps {
        // Smoothed legs leave the cell centres: each waypoint lies in its cell, whose centre is a
        // sample of the tile on its side (of both on 7°E), and the ground under it is that sample.
        let centre = grid.cell_centre(wp.cell).unwrap();
        let off = (
            (wp.position.lat_deg - centre.lat_deg).abs() * 1200.0,
            (wp.position.lon_deg - centre.lon_deg).abs() * 1200.0,
        );
        assert!(
            off.0 <= 0.5 + 1e-6 && off.1 <= 0.5 + 1e-6,
            "seq {}: {off:?} samples from its cell",
            wp.seq
        );
        assert_eq!(
            wp.terrain_m,
            expected(&west, &east, centre),
            "seq {}",
            wp.seq
        );
        if wp.position.lon_deg < 7.0 {
            w += 1;
        } else {
            e += 1;
        }
    }
    assert!(w >= 2 && e >= 2, "{w} waypoints west of 7°E, {e} east");
    // The legs' lengths as geographiclib measures them on the WGS84 ellipsoid.
    let g = Geodesic::wgs84();
    let items: Vec<_> = planned
        .built
        .items
        .iter()
        .filter(|i| i.command.0 == 16)
        .collect();
    for leg in &planned.built.flight.legs {
        let from = items.iter().find(|i| i.seq == leg.from_seq);
        let to = items.iter().find(|i| i.seq == leg.to_seq);
        let (Some(a), Some(b)) = (from, to) else {
            continue;
        };
        let s12: f64 = g.inverse(a.lat_deg, a.lon_deg, b.lat_deg, b.lon_deg);
        assert!(
            (leg.horizontal_m - s12).abs() <= 1e-3 * s12 + 0.05,
            "leg {} ({} → {}): {} m, geographiclib {s12} m",
            leg.leg,
            leg.from_seq,
            leg.to_seq,
            leg.horizontal_m
        );
    }
    // And the whole path: from the start's sample to the goal's.
    let (start, goal) = (wps[0].position, wps[wps.len() - 1].position);
    let s: f64 = g.inverse(start.lat_deg, start.lon_deg, goal.lat_deg, goal.lon_deg);
    let s_file: f64 = g.inverse(43.950, 6.960, 43.945, 7.040);
    assert!((s - s_file).abs() < 100.0, "{s} m against {s_file} m");
}

#[test]
fn a_set_without_the_tile_the_mission_needs_names_it() {
    let dir = tempfile::tempdir().unwrap();
    let terrain = dir.path().join("terrain");
    std::fs::create_dir_all(terrain.join("srtm3-provence")).unwrap();
    for (from, to) in [
        (
            "terrain/srtm3-provence/N43E006.hgt",
            "terrain/srtm3-provence/N43E006.hgt",
        ),
        ("terrain/provence-tiles.yaml", "terrain/provence-tiles.yaml"),
        ("missions/esteron-seam.yaml", "missions/esteron-seam.yaml"),
    ] {
        let to = dir.path().join(to);
        std::fs::create_dir_all(to.parent().unwrap()).unwrap();
        std::fs::copy(root().join(from), to).unwrap();
    }
    let plan = || antplan_in(dir.path(), &["plan", "missions/esteron-seam.yaml"]);
    let out = plan();
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("lacks 1 tile(s)") && err.contains("needs: N43E007.hgt"),
        "{err}"
    );
    // A tile cut short is named with its size, not read past its end.
    std::fs::write(terrain.join("srtm3-provence/N43E007.hgt"), vec![0u8; 1000]).unwrap();
    let out = plan();
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("N43E007.hgt: 1000 bytes"), "{err}");
}

#[test]
fn check_reads_the_set_around_the_files_own_positions() {
    let dir = tempfile::tempdir().unwrap();
    let wpl = dir.path().join("e.waypoints");
    let out = antplan(&[
        "export",
        "missions/esteron-seam.yaml",
        "-o",
        wpl.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let out = antplan(&[
        "check",
        wpl.to_str().unwrap(),
        "--terrain",
        "terrain/provence-tiles.yaml",
        "--clearance",
        "60",
    ]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}{}", stderr(&out));
    assert!(text.contains("0 of 6 legs below 60 m"), "{text}");
    // A mission in Switzerland over the Provence set: the tile it needs is named.
    let out = antplan(&[
        "check",
        "tests/golden/paper-30x30.waypoints",
        "--terrain",
        "terrain/provence-tiles.yaml",
    ]);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("needs: N47E008.hgt"), "{err}");
}

#[test]
fn the_daemon_plans_uploads_and_maps_a_tile_set_mission() {
    use crate::daemon_support::{
        assert_done_and_verified, config, daemon, get_raw, sim, submit, wait_job,
    };
    let dir = tempfile::tempdir().unwrap();
    let (_vehicle, endpoint) = sim(&[]);
    let (_d, addr) = daemon(&config(dir.path(), &[("v1", &endpoint)], ""));
    // The bundled mission as a body: its terrain path resolves against the missions folder.
    let text = std::fs::read_to_string(root().join("missions/esteron-seam.yaml")).unwrap();
    let id = submit(addr, &format!("{text}vehicle: v1\n"));
    let job = wait_job(addr, &id, |s| matches!(s, "done" | "failed" | "cancelled"));
    assert_done_and_verified(&job);
    // The job's map loads the set again, for the same area.
    let (head, svg) = get_raw(addr, &format!("/missions/{id}/map.svg"), "");
    assert!(head.starts_with("http/1.1 200"), "{head}\n{svg}");
    assert!(svg.contains("<svg"), "{svg}");
}

/// `tile` written as an SRTM-layout GeoTIFF (PixelIsPoint, EPSG:4326, the tiepoint on its
/// north-west sample at (44°N, `lon0`)), `shift_deg` moved east.
fn srtm_geotiff(tile: &Tile, shift_deg: f64) -> Vec<u8> {
    use crate::terrain_geotiff::{geokeys, write_i16, Tags};
    let tags = Tags {
        scale: Some([1.0 / 1200.0, 1.0 / 1200.0, 0.0]),
        tiepoint: Some([0.0, 0.0, 0.0, tile.lon0 + shift_deg, 44.0, 0.0]),
        transform: None,
        keys: Some(geokeys(&[(1024, 2), (1025, 2), (2048, 4326)])),
        nodata: Some("-32768"),
    };
    write_i16(1201, 1201, &tile.samples, &tags, 64)
}

#[test]
fn a_set_of_geotiff_tiles_is_the_same_terrain_as_its_hgt_files() {
    let (west, east) = tiles();
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("tif")).unwrap();
    std::fs::write(dir.path().join("tif/N43E006.tif"), srtm_geotiff(&west, 0.0)).unwrap();
    std::fs::write(dir.path().join("tif/N43E007.tif"), srtm_geotiff(&east, 0.0)).unwrap();
    let yaml = "tiles: {folder: tif, format: geotiff}\nvoids: fill\n";
    let area = LatLonBox {
        north_lat_deg: 43.99,
        south_lat_deg: 43.85,
        west_lon_deg: 6.97,
        east_lon_deg: 7.03,
    };
    let mut files = TerrainDir::new(dir.path());
    let (tif, report) =
        load_for_area("set.yaml", yaml.as_bytes(), &mut files, Some(&area)).unwrap();
    let (hgt, _) = load_tiles(&area);
    assert_eq!(report.tiles_read, 2);
    assert_eq!((tif.rows(), tif.cols()), (hgt.rows(), hgt.cols()));
    assert_eq!(tif.heights(), hgt.heights());
    assert_eq!(tif.georef(), hgt.georef());
    // A tile a sample off the place its name gives is refused, named.
    std::fs::write(
        dir.path().join("tif/N43E007.tif"),
        srtm_geotiff(&east, 1.0 / 1200.0),
    )
    .unwrap();
    let e = load_for_area("set.yaml", yaml.as_bytes(), &mut files, Some(&area))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("tif/N43E007.tif: not a tile of the set")
            && e.contains(
                "corner 44.0004167, 7.0004167; its name needs 1/1200° from 44.0004167, 6.9995833"
            ),
        "{e}"
    );
}
