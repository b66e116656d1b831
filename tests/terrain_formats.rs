//! Terrain YAML and CSV loading through `terrain::load` with an in-memory `fetch`: placements, masks,
//! no-fly zones, crops, and the errors a user sees.

use std::collections::HashMap;

use antplan::geo::{Georef, LatLon};
use antplan::terrain::{load, Cell, Grid, TerrainError};

fn files(entries: &[(&str, &str)]) -> HashMap<String, Vec<u8>> {
    entries
        .iter()
        .map(|(k, v)| (k.to_string(), v.as_bytes().to_vec()))
        .collect()
}

fn load_in(name: &str, fs: &HashMap<String, Vec<u8>>) -> Result<Grid, TerrainError> {
    let bytes = fs.get(name).cloned().unwrap_or_default();
    load(name, &bytes, &mut |p: &str| {
        fs.get(p)
            .cloned()
            .ok_or_else(|| std::io::Error::new(std::io::ErrorKind::NotFound, "no such file"))
    })
}

const H3X4: &str = "1,2,3,4\n5,6,7,8\n9,10,11,12\n";

#[test]
fn paper_style_yaml_with_mask() {
    let fs = files(&[
        (
            "t.yaml",
            "name: demo\norigin: {lat_deg: 47.397742, lon_deg: 8.545594}   # NW corner\ncell_size_m: 10.0\n\
             heights_csv: h.csv\nobstacles_csv: o.csv\n",
        ),
        ("h.csv", H3X4),
        ("o.csv", "0,0,0,1\n0,1,0,0\n0,0,0,0\n"),
    ]);
    let g = load_in("t.yaml", &fs).unwrap();
    assert_eq!(g.name(), "demo");
    assert_eq!((g.rows(), g.cols()), (3, 4));
    assert_eq!(g.height_m(Cell::new(2, 3)), 12.0);
    assert_eq!(g.blocked_count(), 2);
    assert!(g.is_blocked(Cell::new(0, 3)) && g.is_blocked(Cell::new(1, 1)));
    assert!(
        matches!(g.georef(), Some(Georef::LocalTangent { cell_size_m, .. }) if *cell_size_m == 10.0)
    );
    assert_eq!(g.cell_size_m(), Some((10.0, 10.0)));
}

#[test]
fn utm_and_geographic_placements_of_a_csv() {
    let fs = files(&[
        (
            "u.yaml",
            "utm: {zone: 11, hemisphere: north, nw_easting_m: 376313.6554542635, nw_northing_m: 3807917.8276283755}\n\
             cell_size_m: 30\nheights_csv: h.csv\n",
        ),
        (
            "g.yaml",
            "geographic: {nw_corner: {lat_deg: 47.0, lon_deg: 8.0}, cell_lat_deg: 0.01, cell_lon_deg: 0.02}\n\
             heights_csv: h.csv\n",
        ),
        ("h.csv", H3X4),
    ]);
    let u = load_in("u.yaml", &fs).unwrap();
    assert_eq!(u.name(), "u");
    let p = u.georef().unwrap().to_latlon(0.0, 0.0);
    assert!((p.lat_deg - 34.4053060047).abs() < 1e-8 && (p.lon_deg + 118.3457332247).abs() < 1e-8);
    let g = load_in("g.yaml", &fs).unwrap();
    let c = g.cell_centre(Cell::new(2, 3)).unwrap();
    assert!((c.lat_deg - 46.975).abs() < 1e-12 && (c.lon_deg - 8.07).abs() < 1e-12);
}

#[test]
fn bare_csv_has_no_georeference() {
    let fs = files(&[("plain.csv", H3X4)]);
    let g = load_in("plain.csv", &fs).unwrap();
    assert_eq!((g.name(), g.rows(), g.cols()), ("plain", 3, 4));
    assert!(g.georef().is_none() && g.cell_size_m().is_none());
}

#[test]
fn crop_and_downsample_a_csv_grid() {
    let fs = files(&[
        (
            "t.yaml",
            "origin: {lat_deg: 10, lon_deg: 20}\ncell_size_m: 5\nheights_csv: h.csv\n\
             crop: {row: 1, col: 1, rows: 2, cols: 3}\ndownsample: 2\n",
        ),
        ("h.csv", H3X4),
    ]);
    let g = load_in("t.yaml", &fs).unwrap();
    // Cropped to [[6,7,8],[10,11,12]], then 2×2 blocks: max(6,7,10,11)=11, max(8,12)=12.
    assert_eq!((g.rows(), g.cols()), (1, 2));
    assert_eq!(g.heights(), &[11.0, 12.0]);
    assert_eq!(g.cell_size_m(), Some((10.0, 10.0)));
    // The new origin is the old grid's point at (1, 1): 5 m south and 5 m east.
    let o = g.georef().unwrap().to_latlon(0.0, 0.0);
    let want = Georef::LocalTangent {
        origin: LatLon {
            lat_deg: 10.0,
            lon_deg: 20.0,
        },
        cell_size_m: 5.0,
    }
    .to_latlon(1.0, 1.0);
    assert!((o.lat_deg - want.lat_deg).abs() < 1e-12 && (o.lon_deg - want.lon_deg).abs() < 1e-12);
}

#[test]
fn no_fly_polygons_of_a_terrain() {
    let fs = files(&[
        (
            "t.yaml",
            "geographic: {nw_corner: {lat_deg: 1.0, lon_deg: 0.0}, cell_lat_deg: 0.1, cell_lon_deg: 0.1}\n\
             heights_csv: h.csv\n\
             no_fly:\n  - name: tower\n    polygon: [{lat_deg: 0.95, lon_deg: 0.05}, {lat_deg: 0.95, lon_deg: 0.06}, {lat_deg: 0.94, lon_deg: 0.06}]\n",
        ),
        ("h.csv", H3X4),
    ]);
    let g = load_in("t.yaml", &fs).unwrap();
    assert_eq!(g.blocked_count(), 1);
    assert!(g.is_blocked(Cell::new(0, 0)));
}

fn error(entries: &[(&str, &str)], name: &str) -> String {
    load_in(name, &files(entries)).unwrap_err().full_message()
}

#[test]
fn errors_say_what_and_where() {
    let yaml = "origin: {lat_deg: 1, lon_deg: 2}\ncell_size_m: 1\nheights_csv: h.csv\nobstacles_csv: o.csv\n";
    // Non-rectangular CSV: which line has how many values.
    assert_eq!(
        error(
            &[("t.yaml", yaml), ("h.csv", "1,2,3\n4,5\n"), ("o.csv", "")],
            "t.yaml"
        ),
        "h.csv line 2: 2 values, expected 3 (as on the first row)"
    );
    // A non-numeric height: line, column, text.
    assert_eq!(
        error(
            &[("t.yaml", yaml), ("h.csv", "1,2\n3,x4\n"), ("o.csv", "")],
            "t.yaml"
        ),
        "h.csv line 2, column 2: `x4` is not a number"
    );
    assert_eq!(
        error(
            &[("t.yaml", yaml), ("h.csv", "1,inf\n"), ("o.csv", "")],
            "t.yaml"
        ),
        "h.csv line 1, column 2: `inf` is not finite"
    );
    // Layers that disagree in size.
    assert_eq!(
        error(
            &[
                ("t.yaml", yaml),
                ("h.csv", "1,2\n3,4\n"),
                ("o.csv", "0,0\n")
            ],
            "t.yaml"
        ),
        "o.csv is 1×2 but h.csv is 2×2 (rows×cols)"
    );
    // A missing referenced file names the path and who named it.
    let e = error(&[("t.yaml", yaml)], "t.yaml");
    assert_eq!(e, "cannot read `h.csv` (named by t.yaml): no such file");
    // Unknown keys and formats.
    let e = error(
        &[("t.yaml", "heights_csv: h.csv\ncellsize_m: 3\n")],
        "t.yaml",
    );
    assert!(
        e.starts_with("t.yaml: not a valid terrain YAML: unknown field `cellsize_m`")
            && e.contains("line 2"),
        "{e}"
    );
    assert_eq!(
        error(&[("x.dem", "")], "x.dem"),
        "x.dem: unknown terrain format (expected .yaml/.yml, .csv, .asc, .hgt, .tif/.tiff)"
    );
    // Malformed .asc header.
    assert_eq!(
        error(
            &[(
                "a.asc",
                "ncols 2\nnrows 1\nxllcorner 0\nyllcorner 0\ncellsize zero\n1 2\n"
            )],
            "a.asc"
        ),
        "a.asc line 5: `cellsize` value `zero` is not a number"
    );
    // A truncated .hgt: its size vs what is expected.
    let e = error(&[("N46E008.hgt", "abc")], "N46E008.hgt");
    assert!(
        e.starts_with("N46E008.hgt: 3 bytes, expected 2 × 1201² = 2884802"),
        "{e}"
    );
    // An .hgt that is not named like a tile.
    let e = load("dem.hgt", &vec![0u8; 2 * 1201 * 1201], &mut |_: &str| {
        Ok(vec![])
    })
    .unwrap_err();
    assert!(e.to_string().contains("set `tile:`"), "{e}");
    // Text that is not UTF-8.
    let e = load("h.csv", b"1,2\n\xff", &mut |_: &str| Ok(vec![])).unwrap_err();
    assert_eq!(e.to_string(), "h.csv: not UTF-8 text (at byte 4)");
    // A crop beyond the source.
    let e = error(
        &[
            (
                "t.yaml",
                "heights_csv: h.csv\ncrop: {row: 2, col: 0, rows: 2, cols: 1}\n",
            ),
            ("h.csv", H3X4),
        ],
        "t.yaml",
    );
    assert_eq!(
        e,
        "crop window: rows 2..4 × cols 0..1 reach beyond the 3×4 source"
    );
    // A lat/lon crop on a grid without georeference.
    let e = error(
        &[
            ("t.yaml", "heights_csv: h.csv\ncrop: {north_lat_deg: 1, south_lat_deg: 0, west_lon_deg: 0, east_lon_deg: 1}\n"),
            ("h.csv", H3X4),
        ],
        "t.yaml",
    );
    assert!(e.contains("needs a georeferenced terrain"), "{e}");
    // A no-fly zone on a grid without georeference.
    let e = error(
        &[
            ("t.yaml", "heights_csv: h.csv\nno_fly: [{name: z, polygon: [{lat_deg: 0, lon_deg: 0}, {lat_deg: 0, lon_deg: 1}, {lat_deg: 1, lon_deg: 1}]}]\n"),
            ("h.csv", H3X4),
        ],
        "t.yaml",
    );
    assert!(
        e.starts_with("t.yaml: no-fly zone `z`:") && e.contains("georeferenced"),
        "{e}"
    );
}

#[test]
fn an_asc_through_yaml_gets_its_utm_georeference_and_voids() {
    let asc =
        "ncols 3\nnrows 2\nxllcenter 500005\nyllcenter 4999995\ncellsize 10\nNODATA_value -9999\n\
               10 -9999 30\n40 50 60\n";
    let fs = files(&[
        ("a.asc", asc),
        (
            "t.yaml",
            "source: {path: a.asc, crs: {utm_zone: 32, hemisphere: north}}\nvoids: fill\n",
        ),
        ("o.yaml", "source: {path: a.asc, crs: {epsg: 32632}}\n"),
    ]);
    let g = load_in("t.yaml", &fs).unwrap();
    assert_eq!(
        g.georef(),
        Some(&Georef::Utm {
            zone: 32,
            northern: true,
            nw_easting_m: 500_000.0,
            nw_northing_m: 5_000_010.0,
            cell_size_m: 10.0
        })
    );
    // The void takes the highest of its neighbours (10, 30, 40, 50, 60).
    assert_eq!(g.height_m(Cell::new(0, 1)), 60.0);
    assert_eq!(g.blocked_count(), 0);
    let o = load_in("o.yaml", &fs).unwrap();
    assert_eq!(o.blocked_count(), 1);
    assert!(o.is_blocked(Cell::new(0, 1)));
    assert_eq!(
        o.height_m(Cell::new(0, 1)),
        60.0,
        "an obstacle void still has a real height"
    );
}
