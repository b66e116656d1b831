//! `antplan export-terrain` through the binary on the bundled alps-valley mission (SRTM3 over the
//! Reuss valley): the DAT files read back, every point checked against the terrain grid with
//! ArduPilot's position formula re-implemented here, blocks off the grid left out, bad spacings
//! and empty exports refused with nothing written.

use std::path::Path;

use antplan::terrain::dat;

use crate::common::antplan;

fn load_grid(path: &str) -> antplan::terrain::Grid {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(path);
    let bytes = std::fs::read(&path).unwrap();
    let dir = path.parent().unwrap().to_path_buf();
    let mut fetch = |rel: &str| std::fs::read(dir.join(rel));
    antplan::terrain::load(&path.display().to_string(), &bytes, &mut fetch).unwrap()
}

/// `Location::offset_latlng` (AP_Common/Location.cpp), written out again: 1e-7° per metre
/// 89.83204953368922, the longitude scaled by the cosine (ArduPilot's single-precision
/// `DEG_TO_RAD`) of the latitude half-way, truncations as C's.
fn ardupilot_offset(lat: i32, lon: i32, north_m: f64, east_m: f64) -> (i32, i32) {
    let dlat = (north_m * 89.832_049_533_689_22).trunc() as i32;
    let half = lat + dlat / 2;
    let rad = f64::from(half) * (1e-7 * f64::from(std::f32::consts::PI / 180.0f32));
    let dlon = (east_m * 89.832_049_533_689_22 / rad.cos().max(0.01)).trunc() as i64;
    (lat + dlat, (i64::from(lon) + dlon) as i32)
}

/// Files left in `dir`, sorted.
fn files(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn the_dat_files_hold_the_terrain_grid_where_ardupilot_looks() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("APM").join("TERRAIN");
    // A stale file of the same name is replaced whole.
    std::fs::create_dir_all(&out_dir).unwrap();
    std::fs::write(out_dir.join("N46E008.DAT"), vec![0xAB; 5000]).unwrap();
    let out = antplan(&[
        "export-terrain",
        "missions/alps-valley.yaml",
        "-o",
        out_dir.to_str().unwrap(),
    ]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(files(&out_dir), ["N46E008.DAT"], "{stdout}");
    let bytes = std::fs::read(out_dir.join("N46E008.DAT")).unwrap();
    let blocks = dat::read_file(&bytes).unwrap();
    assert!(!blocks.is_empty());
    assert!(
        stdout.contains(&format!(
            "{} blocks of 28 x 32 points at 100 m",
            blocks.len()
        )),
        "{stdout}"
    );
    // The crop ends about 400 m west of the start and east of the goal: blocks there are left out
    // and said to be, with the items they would have held.
    assert!(!stdout.contains("; 0 left out"), "{stdout}");
    assert!(
        stdout.contains("warning: no block on the card under mission items"),
        "{stdout}"
    );
    let grid = load_grid("terrain/alps-n46e008.yaml");
    let georef = grid.georef().unwrap();
    let mut checked = 0;
    for b in &blocks {
        assert_eq!(b.spacing_m, 100);
        assert_eq!(b.bitmap, (1u64 << 56) - 1);
        assert_eq!((b.id.lat_degrees, b.id.lon_degrees), (46, 8));
        // Its slot in the file: east_blocks at 46°N and 100 m is 29 (see the unit tests).
        let slot = 29 * usize::from(b.id.grid_idx_x) + usize::from(b.id.grid_idx_y);
        assert_eq!(&bytes[slot * 2048..slot * 2048 + 2048], &b.encode()[..]);
        for x in 0..28 {
            for y in 0..32 {
                let north = f64::from(u32::from(b.id.grid_idx_x) * 24 + x) * 100.0;
                let east = f64::from(u32::from(b.id.grid_idx_y) * 28 + y) * 100.0;
                let (lat, lon) = ardupilot_offset(460_000_000, 80_000_000, north, east);
                if (x, y) == (0, 0) {
                    assert_eq!((lat, lon), b.id.corner(100), "block {:?}", b.id);
                }
                let p = antplan::geo::LatLon {
                    lat_deg: f64::from(lat) * 1e-7,
                    lon_deg: f64::from(lon) * 1e-7,
                };
                let (r, c) = georef.to_cell_coords(p);
                assert!(
                    r >= 0.0 && c >= 0.0,
                    "point ({x}, {y}) of {:?} is off the grid",
                    b.id
                );
                let cell = antplan::terrain::Cell::new(r as usize, c as usize);
                assert!(
                    grid.contains(cell),
                    "point ({x}, {y}) of {:?} is off the grid",
                    b.id
                );
                let want = grid.height_m(cell).round() as i16;
                assert_eq!(
                    b.heights_m[x as usize][y as usize], want,
                    "point ({x}, {y}) of {:?}",
                    b.id
                );
                checked += 1;
            }
        }
    }
    assert!(
        stdout.contains(&format!("read back: {checked} points")),
        "{stdout}"
    );
}

#[test]
fn a_spacing_finer_than_the_cells_is_refused_and_nothing_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().to_str().unwrap();
    // SRTM3 at 46.75°N: 63.6 x 92.6 m cells.
    let out = antplan(&[
        "export-terrain",
        "missions/alps-valley.yaml",
        "-o",
        d,
        "--spacing-m",
        "92",
    ]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("give --spacing-m 93 or more"), "{err}");
    assert!(files(dir.path()).is_empty());
    // At the cell size it is accepted.
    let out = antplan(&[
        "export-terrain",
        "missions/alps-valley.yaml",
        "-o",
        d,
        "--spacing-m",
        "93",
        "-q",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(files(dir.path()), ["N46E008.DAT"]);
    assert!(out.stdout.is_empty());
}

#[test]
fn a_terrain_too_small_for_one_block_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("terrain");
    // paper-30x30: 300 m of 10 m cells, a block at 100 m spans 2.7 x 3.1 km.
    let out = antplan(&[
        "export-terrain",
        "missions/paper-30x30.yaml",
        "-o",
        out_dir.to_str().unwrap(),
        "--margin-m",
        "0",
    ]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("lies wholly on the terrain grid: nothing written"),
        "{err}"
    );
    assert!(!out_dir.exists());
    let out = antplan(&[
        "export-terrain",
        "missions/paper-30x30.yaml",
        "-o",
        "x",
        "--margin-m",
        "-1",
    ]);
    assert_eq!(out.status.code(), Some(2));
}
