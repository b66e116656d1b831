//! Fuzz-style property tests: no byte input makes a terrain parser panic. Random bytes, truncated real
//! files and corrupted real files go through `terrain::load` for every format; each must return
//! `Ok` or an `Err`, never unwind.

use std::path::Path;

use antplan::terrain::{load, Grid, TerrainError};
use proptest::prelude::*;

fn real(name: &str) -> Vec<u8> {
    std::fs::read(Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/terrain")).join(name)).unwrap()
}

fn try_load(name: &str, bytes: &[u8], other: &[u8]) -> Result<Grid, TerrainError> {
    load(name, bytes, &mut |_: &str| Ok(other.to_vec()))
}

const EXTENSIONS: &[&str] = &["t.csv", "t.asc", "N46E008.hgt", "t.tif", "t.yaml"];

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    #[test]
    fn random_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..2048), ext in 0usize..5) {
        let _ = try_load(EXTENSIONS[ext], &bytes, &bytes);
    }

    #[test]
    fn random_text_never_panics(text in "[0-9a-zA-Z ,.\\-:{}\\[\\]#\n]{0,400}", ext in 0usize..5) {
        let _ = try_load(EXTENSIONS[ext], text.as_bytes(), text.as_bytes());
    }

    #[test]
    fn yaml_referencing_random_files_never_panics(
        src in 0usize..5,
        bytes in proptest::collection::vec(any::<u8>(), 0..1024),
        crop in proptest::option::of((0usize..5, 0usize..5, 0usize..5, 0usize..5)),
        downsample in 1usize..4,
    ) {
        let source = match src {
            0 => "heights_csv: h.csv\nobstacles_csv: o.csv".to_string(),
            1 => "source: {path: a.asc, crs: {utm_zone: 10, hemisphere: north}}".to_string(),
            2 => "source: {path: N46E008.hgt}".to_string(),
            3 => "source: {path: a.tif}".to_string(),
            _ => "source: {path: a.asc}\nvoids: fill".to_string(),
        };
        let crop = crop.map_or(String::new(), |(r, c, n, m)| format!("crop: {{row: {r}, col: {c}, rows: {n}, cols: {m}}}\n"));
        let yaml = format!("{source}\n{crop}downsample: {downsample}\n");
        let _ = try_load("t.yaml", yaml.as_bytes(), &bytes);
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    #[test]
    fn truncated_geotiffs_never_panic(cut in 0usize..1_967_049) {
        let tif = real("bigtujunga.tif");
        let _ = try_load("bigtujunga.tif", &tif[..cut.min(tif.len())], &[]);
    }

    #[test]
    fn corrupted_geotiffs_never_panic(pos in 0usize..4096, byte in any::<u8>(), big in any::<bool>()) {
        // Header and directories live in the first and last kilobytes of these files.
        let mut tif = real(if big { "bigtujunga.tif" } else { "N46E008.tif" });
        let n = tif.len();
        let i = if pos < 2048 { pos } else { n - 1 - (pos - 2048) };
        tif[i] = byte;
        let _ = try_load("t.tif", &tif, &[]);
    }

    #[test]
    fn truncated_text_dems_never_panic(cut in 0usize..1_205_454) {
        let asc = real("msh00_83_utm10n_10m.asc");
        let cut = cut.min(asc.len());
        let r = try_load("msh.asc", &asc[..cut], &[]);
        // Cutting inside the last value still leaves a (shorter) number there; cutting before it must fail.
        let trimmed = asc.trim_ascii_end();
        let last_value_start = trimmed.iter().rposition(|b| b.is_ascii_whitespace()).unwrap() + 1;
        prop_assert_eq!(r.is_ok(), cut > last_value_start, "cut at {}", cut);
    }

    #[test]
    fn hgt_of_any_size_never_panics(len in 0usize..3_000_000) {
        let r = try_load("N46E008.hgt", &vec![0u8; len], &[]);
        prop_assert_eq!(r.is_ok(), len == 2 * 1201 * 1201);
    }
}
