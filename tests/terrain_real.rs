//! The real DEMs in `terrain/` against the facts in their source READMEs (spot values, ranges, voids,
//! corner coordinates from pyproj), and the repository's terrain YAMLs built on them.

use std::path::Path;

use antplan::geo::LatLon;
use antplan::terrain::{load, load_with_report, Cell, Grid};

fn dir() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/terrain"))
}

/// Loads `name` from `terrain/`, resolving YAML paths there.
fn load_file(name: &str) -> Grid {
    let bytes = std::fs::read(dir().join(name)).unwrap();
    load(name, &bytes, &mut |p: &str| std::fs::read(dir().join(p))).unwrap()
}

/// Loads YAML text as if it were a file in `terrain/`.
fn load_yaml_text(yaml: &str) -> Grid {
    load("test.yaml", yaml.as_bytes(), &mut |p: &str| {
        std::fs::read(dir().join(p))
    })
    .unwrap()
}

fn h(g: &Grid, r: usize, c: usize) -> f64 {
    g.height_m(Cell::new(r, c))
}

/// Ground distance in metres between two nearby positions.
fn apart_m(a: LatLon, lat: f64, lon: f64) -> f64 {
    let dn = (a.lat_deg - lat) * 111_200.0;
    let de = (a.lon_deg - lon) * 111_200.0 * lat.to_radians().cos();
    dn.hypot(de)
}

fn max_with_cell(g: &Grid, valid: impl Fn(usize) -> bool) -> (f64, Cell) {
    let mut best = (f64::MIN, Cell::new(0, 0));
    for (i, &v) in g.heights().iter().enumerate() {
        if valid(i) && v > best.0 {
            best = (v, g.cell_at(i));
        }
    }
    best
}

#[test]
fn srtm_hgt_tile_n46e008() {
    let g = load_file("N46E008.hgt");
    assert_eq!((g.rows(), g.cols()), (1201, 1201));
    assert_eq!(g.name(), "N46E008");
    // README: 103,743 void cells; a bare tile makes them obstacles, with finite, plausible heights.
    assert_eq!(g.blocked_count(), 103_743);
    assert!(g.heights().iter().all(|&v| (187.0..=4173.0).contains(&v)));
    // Spot values and the highest valid cell.
    assert_eq!(h(&g, 600, 600), 1473.0);
    assert_eq!(h(&g, 1200, 0), 2567.0);
    let (max, at) = max_with_cell(&g, |i| !g.obstacles()[i]);
    assert_eq!((max, at), (4173.0, Cell::new(556, 151)));
    let min = g
        .heights()
        .iter()
        .zip(g.obstacles())
        .filter(|(_, b)| !**b)
        .map(|(v, _)| *v)
        .fold(f64::MAX, f64::min);
    assert_eq!(min, 187.0);
    // Sample centres on whole degrees: row 0/col 0 at 47 N, 8 E; row 1200/col 1200 at 46 N, 9 E.
    let nw = g.cell_centre(Cell::new(0, 0)).unwrap();
    assert!((nw.lat_deg - 47.0).abs() < 1e-12 && (nw.lon_deg - 8.0).abs() < 1e-12);
    let se = g.cell_centre(Cell::new(1200, 1200)).unwrap();
    assert!((se.lat_deg - 46.0).abs() < 1e-12 && (se.lon_deg - 9.0).abs() < 1e-12);
    // The max's README position, 46.5367 N 8.1258 E, is in that cell.
    assert_eq!(
        g.cell_of(LatLon {
            lat_deg: 46.5367,
            lon_deg: 8.1258
        }),
        Some(Cell::new(556, 151))
    );
    // Outer bounds as GDAL gives them for the GeoTIFF: 7.999583 W edge, 47.000417 N edge.
    let corner = g.georef().unwrap().to_latlon(0.0, 0.0);
    assert!((corner.lat_deg - 47.000417).abs() < 1e-6 && (corner.lon_deg - 7.999583).abs() < 1e-6);
}

#[test]
fn srtm_geotiff_equals_the_hgt() {
    // The stripped, PixelIsPoint, EPSG:4326 GeoTIFF the .hgt was made from: same cells, same placement.
    let hgt = load_file("N46E008.hgt");
    let tif = load_file("N46E008.tif");
    assert_eq!((tif.rows(), tif.cols()), (1201, 1201));
    assert_eq!(tif.georef(), hgt.georef());
    assert_eq!(tif.obstacles(), hgt.obstacles());
    assert_eq!(tif.heights(), hgt.heights());
}

#[test]
fn big_tujunga_geotiff() {
    let g = load_file("bigtujunga.tif");
    assert_eq!((g.rows(), g.cols()), (643, 1197));
    assert_eq!(g.blocked_count(), 0, "no nodata in this file");
    assert_eq!(h(&g, 0, 0), 945.0);
    assert_eq!(h(&g, 321, 598), 1265.0);
    assert_eq!(h(&g, 642, 1196), 872.0);
    let (max, at) = max_with_cell(&g, |_| true);
    assert_eq!((max, at), (2295.0, Cell::new(247, 1196)));
    assert_eq!(g.heights().iter().copied().fold(f64::MAX, f64::min), 315.0);
    // Corners (README, pyproj, 1e-6° ≈ 0.1 m rounding).
    let geo = g.georef().unwrap();
    for (r, c, lat, lon) in [
        (0.0, 0.0, 34.405306, -118.345733),
        (0.0, 1197.0, 34.408980, -117.955083),
        (643.0, 0.0, 34.231388, -118.342960),
        (643.0, 1197.0, 34.235038, -117.953114),
    ] {
        let p = geo.to_latlon(r, c);
        assert!(apart_m(p, lat, lon) < 0.15, "corner ({r},{c}) at {p:?}");
    }
    // Cell centres: E = 376328.655 + 30c, N = 3807902.828 − 30r.
    let p = g.cell_centre(Cell::new(321, 598)).unwrap();
    let (e, n) = antplan::geo::utm::to_utm(p, 11, true);
    assert!(
        (e - (376_328.655 + 30.0 * 598.0)).abs() < 1e-3
            && (n - (3_807_902.828 - 30.0 * 321.0)).abs() < 1e-3
    );
    // 30 m grid cells are 30.0 m / k on the ground; k ≈ 0.99975 here (124 km west of the meridian).
    let (ew, ns) = g.cell_size_m().unwrap();
    assert!((ew - 30.0).abs() < 0.03 && (ns - ew).abs() < 1e-9, "{ew}");
}

#[test]
fn mount_st_helens_ascii_grid() {
    let g = load_yaml_text(
        "source: {path: msh00_83_utm10n_10m.asc, crs: {utm_zone: 10, hemisphere: north}}\n",
    );
    assert_eq!(g.name(), "test");
    assert_eq!((g.rows(), g.cols()), (442, 303));
    assert_eq!(h(&g, 0, 0), 1361.796);
    assert_eq!(h(&g, 221, 151), 1786.036);
    assert_eq!(h(&g, 441, 302), 1849.023);
    let (max, at) = max_with_cell(&g, |_| true);
    assert_eq!((max, at), (2538.099, Cell::new(384, 86)));
    assert_eq!(
        g.heights().iter().copied().fold(f64::MAX, f64::min),
        1361.796
    );
    // Corners (README, pyproj NAD83; the header's corner is rounded to 0.1 mm).
    let geo = g.georef().unwrap();
    for (r, c, lat, lon) in [
        (0.0, 0.0, 46.226098, -122.206457),
        (0.0, 303.0, 46.225818, -122.167170),
        (442.0, 0.0, 46.186321, -122.207030),
        (442.0, 303.0, 46.186042, -122.167771),
    ] {
        let p = geo.to_latlon(r, c);
        assert!(apart_m(p, lat, lon) < 0.15, "corner ({r},{c}) at {p:?}");
    }
    // The max's README position (46.1914 N, 122.1958 W) is in its cell.
    assert_eq!(
        g.cell_of(LatLon {
            lat_deg: 46.1914,
            lon_deg: -122.1958
        }),
        Some(Cell::new(384, 86))
    );
    // Without a CRS the same file loads without a georeference.
    let bare = load_file("msh00_83_utm10n_10m.asc");
    assert!(bare.georef().is_none());
    assert_eq!(bare.heights(), g.heights());
}

/// Checks that every cell of `coarse` holds the highest of its `k × k` block of `fine`, starting at
/// fine cell (`r0`, `c0`), and that a coarse cell is blocked iff its block holds a blocked cell.
fn assert_block_max(fine: &Grid, coarse: &Grid, k: usize, r0: usize, c0: usize) {
    for r in 0..coarse.rows() {
        for c in 0..coarse.cols() {
            let mut max = f64::MIN;
            let mut blocked = false;
            for fr in r0 + r * k..(r0 + (r + 1) * k).min(fine.rows()) {
                for fc in c0 + c * k..(c0 + (c + 1) * k).min(fine.cols()) {
                    max = max.max(h(fine, fr, fc));
                    blocked |= fine.is_blocked(Cell::new(fr, fc));
                }
            }
            assert_eq!(h(coarse, r, c), max, "coarse cell ({r},{c})");
            assert_eq!(
                coarse.is_blocked(Cell::new(r, c)),
                blocked,
                "coarse cell ({r},{c})"
            );
        }
    }
}

#[test]
fn bigtujunga_yamls_downsample_by_the_block_maximum() {
    let fine = load_file("bigtujunga.tif");
    let g = load_file("bigtujunga.yaml");
    assert_eq!((g.rows(), g.cols()), (108, 200));
    assert_block_max(&fine, &g, 6, 0, 0);
    // The coarse grid keeps the highest point (the max is at fine (247, 1196) → coarse (41, 199)).
    assert_eq!(h(&g, 41, 199), 2295.0);
    // Same north-west corner, 180 m cells.
    let a = g.georef().unwrap().to_latlon(0.0, 0.0);
    let b = fine.georef().unwrap().to_latlon(0.0, 0.0);
    assert!(apart_m(a, b.lat_deg, b.lon_deg) < 1e-6);
    let (ew, _) = g.cell_size_m().unwrap();
    assert!((ew - 180.0).abs() < 0.2);

    let bench = load_file("bigtujunga-200.yaml");
    assert_eq!((bench.rows(), bench.cols()), (200, 200));
    assert_block_max(&fine, &bench, 3, 0, 300);
    let c = bench.georef().unwrap().to_latlon(0.0, 0.0);
    let d = fine.georef().unwrap().to_latlon(0.0, 300.0);
    assert!(apart_m(c, d.lat_deg, d.lon_deg) < 1e-6);
}

#[test]
fn st_helens_yaml() {
    let fine = load_yaml_text("source: {path: msh00_83_utm10n_10m.asc, crs: {epsg: 26910}}\n");
    let g = load_file("st-helens.yaml");
    assert_eq!(g.name(), "st-helens");
    assert_eq!((g.rows(), g.cols()), (111, 76));
    assert_block_max(&fine, &g, 4, 0, 0);
    assert_eq!(
        g.heights().iter().copied().fold(f64::MIN, f64::max),
        2538.099
    );
}

#[test]
fn alps_yaml_crops_the_reuss_valley_and_blocks_voids() {
    let tile = load_file("N46E008.hgt");
    let (g, report) = {
        let bytes = std::fs::read(dir().join("alps-n46e008.yaml")).unwrap();
        load_with_report("alps-n46e008.yaml", &bytes, &mut |p: &str| {
            std::fs::read(dir().join(p))
        })
        .unwrap()
    };
    assert_eq!((g.rows(), g.cols()), (121, 121));
    assert_eq!(report.source_size, (1201, 1201));
    // Box 46.80..46.70 N, 8.58..8.68 E: edges on sample centres, so rows 240..=360, cols 696..=816.
    let nw = g.cell_centre(Cell::new(0, 0)).unwrap();
    assert!((nw.lat_deg - 46.80).abs() < 1e-9 && (nw.lon_deg - 8.58).abs() < 1e-9);
    let se = g.cell_centre(Cell::new(120, 120)).unwrap();
    assert!((se.lat_deg - 46.70).abs() < 1e-9 && (se.lon_deg - 8.68).abs() < 1e-9);
    let mut voids = 0;
    for r in 0..121 {
        for c in 0..121 {
            let t = Cell::new(240 + r, 696 + c);
            assert_eq!(h(&g, r, c), h(&tile, t.row, t.col));
            assert_eq!(g.is_blocked(Cell::new(r, c)), tile.is_blocked(t));
            voids += usize::from(tile.is_blocked(t));
        }
    }
    assert!(voids > 1000, "this window has voids on its slopes");
    assert_eq!(report.voids, voids);
    assert_eq!(g.blocked_count(), voids);
    // A valley: the floor near the middle is below 600 m, the ridges above 2500 m.
    let lo = g.heights().iter().copied().fold(f64::MAX, f64::min);
    let hi = g.heights().iter().copied().fold(f64::MIN, f64::max);
    assert!(lo < 600.0 && hi > 2500.0, "{lo} {hi}");
}

#[test]
fn voids_fill_or_obstacle_under_downsampling() {
    let crop = "crop: {north_lat_deg: 46.80, south_lat_deg: 46.70, west_lon_deg: 8.58, east_lon_deg: 8.68}";
    let fine_obst = load_yaml_text(&format!("source: {{path: N46E008.hgt}}\n{crop}\n"));
    let fine_fill = load_yaml_text(&format!(
        "source: {{path: N46E008.hgt}}\n{crop}\nvoids: fill\n"
    ));
    assert_eq!(fine_fill.blocked_count(), 0);
    assert_eq!(
        fine_fill.heights(),
        fine_obst.heights(),
        "the same filled heights either way"
    );
    // Filled voids take the highest of their nearest valid neighbours: never below the lowest valid
    // neighbour, never above the tile's max, never the void code.
    assert!(fine_fill
        .heights()
        .iter()
        .all(|&v| (187.0..=4173.0).contains(&v)));

    let coarse = load_yaml_text(&format!(
        "source: {{path: N46E008.hgt}}\n{crop}\ndownsample: 4\n"
    ));
    assert_eq!((coarse.rows(), coarse.cols()), (31, 31));
    assert_block_max(&fine_obst, &coarse, 4, 0, 0);
    let coarse_fill = load_yaml_text(&format!(
        "source: {{path: N46E008.hgt}}\n{crop}\ndownsample: 4\nvoids: fill\n"
    ));
    assert_eq!(coarse_fill.blocked_count(), 0);
    assert_eq!(coarse_fill.heights(), coarse.heights());
}

#[test]
fn paper_maps_load() {
    for name in ["paper-30x30.yaml", "trap-30x30.yaml"] {
        let g = load_file(name);
        assert_eq!((g.rows(), g.cols()), (30, 30), "{name}");
        assert!(g.blocked_count() > 0, "{name}");
        let c = g.cell_centre(Cell::new(0, 0)).unwrap();
        // 5 m east and 5 m south of the origin.
        assert!(
            apart_m(
                c,
                47.397742 - 5.0 / 111_200.0,
                8.545594 + 5.0 / (111_200.0 * 47.397742f64.to_radians().cos())
            ) < 0.05
        );
    }
}

#[test]
fn lat_lon_crop_of_a_utm_raster_keeps_every_cell_the_box_meets() {
    let fine = load_file("bigtujunga.tif");
    let g = load_yaml_text(
        "source: {path: bigtujunga.tif}\n\
         crop: {north_lat_deg: 34.35, south_lat_deg: 34.30, west_lon_deg: -118.25, east_lon_deg: -118.20}\n",
    );
    // 0.05° ≈ 5.55 km north-south and 4.6 km east-west: about 185 × 154 cells of 30 m, a little more
    // because the box is curved on the UTM grid.
    assert!(
        (185..=190).contains(&g.rows()) && (153..=160).contains(&g.cols()),
        "{}×{}",
        g.rows(),
        g.cols()
    );
    let geo = g.georef().unwrap();
    let (mut rmin, mut rmax, mut cmin, mut cmax) = (usize::MAX, 0, usize::MAX, 0);
    for k in 0..=64 {
        let t = f64::from(k) / 64.0;
        for p in [
            LatLon {
                lat_deg: 34.35,
                lon_deg: -118.25 + 0.05 * t,
            },
            LatLon {
                lat_deg: 34.30,
                lon_deg: -118.25 + 0.05 * t,
            },
            LatLon {
                lat_deg: 34.30 + 0.05 * t,
                lon_deg: -118.25,
            },
            LatLon {
                lat_deg: 34.30 + 0.05 * t,
                lon_deg: -118.20,
            },
        ] {
            let cell = g
                .cell_of(p)
                .unwrap_or_else(|| panic!("{p:?} is in the box but off the cropped grid"));
            rmin = rmin.min(cell.row);
            rmax = rmax.max(cell.row);
            cmin = cmin.min(cell.col);
            cmax = cmax.max(cell.col);
        }
    }
    // Minimal: the box's boundary reaches the first and last rows and columns.
    assert_eq!((rmin, rmax, cmin, cmax), (0, g.rows() - 1, 0, g.cols() - 1));
    // The cells are the source's, shifted.
    let (r0, c0) = fine
        .georef()
        .unwrap()
        .to_cell_coords(geo.to_latlon(0.0, 0.0));
    let (r0, c0) = (r0.round() as usize, c0.round() as usize);
    for r in 0..g.rows() {
        for c in 0..g.cols() {
            assert_eq!(h(&g, r, c), h(&fine, r0 + r, c0 + c));
        }
    }
}
