//! GeoTIFF reading on synthetic files written with the `tiff` encoder: int16 and float32 strips,
//! PixelIsArea vs PixelIsPoint, GDAL_NODATA, and the CRSs we refuse. (The tiled layout is covered by the
//! real Big Tujunga file in `terrain_real.rs`.)

use std::io::Cursor;

use antplan::geo::Georef;
use antplan::terrain::{geotiff, Crs, TerrainError};
use tiff::encoder::{colortype, TiffEncoder};
use tiff::tags::Tag;

/// GeoKeyDirectory with (key, value) pairs stored inline.
pub(crate) fn geokeys(keys: &[(u16, u16)]) -> Vec<u16> {
    let mut v = vec![1, 1, 0, keys.len() as u16];
    for &(k, val) in keys {
        v.extend_from_slice(&[k, 0, 1, val]);
    }
    v
}

pub(crate) struct Tags<'a> {
    pub(crate) scale: Option<[f64; 3]>,
    pub(crate) tiepoint: Option<[f64; 6]>,
    pub(crate) transform: Option<[f64; 16]>,
    pub(crate) keys: Option<Vec<u16>>,
    pub(crate) nodata: Option<&'a str>,
}

fn utm_tags(point: bool) -> Tags<'static> {
    let mut k = vec![(1024, 1), (3072, 32611), (3076, 9001)];
    if point {
        k.push((1025, 2));
    } else {
        k.push((1025, 1));
    }
    Tags {
        scale: Some([30.0, 30.0, 0.0]),
        tiepoint: Some([0.0, 0.0, 0.0, 376_000.0, 3_807_000.0, 0.0]),
        transform: None,
        keys: Some(geokeys(&k)),
        nodata: Some("-32767"),
    }
}

pub(crate) fn write_i16(w: u32, h: u32, data: &[i16], tags: &Tags, rows_per_strip: u32) -> Vec<u8> {
    let mut buf = Cursor::new(Vec::new());
    {
        let mut enc = TiffEncoder::new(&mut buf).unwrap();
        let mut img = enc.new_image::<colortype::GrayI16>(w, h).unwrap();
        write_tags(img.encoder(), tags);
        img.rows_per_strip(rows_per_strip).unwrap();
        img.write_data(data).unwrap();
    }
    buf.into_inner()
}

fn write_f32(w: u32, h: u32, data: &[f32], tags: &Tags) -> Vec<u8> {
    let mut buf = Cursor::new(Vec::new());
    {
        let mut enc = TiffEncoder::new(&mut buf).unwrap();
        let mut img = enc.new_image::<colortype::Gray32Float>(w, h).unwrap();
        write_tags(img.encoder(), tags);
        img.write_data(data).unwrap();
    }
    buf.into_inner()
}

fn write_tags<W: std::io::Write + std::io::Seek, K: tiff::encoder::TiffKind>(
    e: &mut tiff::encoder::DirectoryEncoder<'_, W, K>,
    t: &Tags,
) {
    if let Some(s) = t.scale {
        e.write_tag(Tag::ModelPixelScaleTag, &s[..]).unwrap();
    }
    if let Some(p) = t.tiepoint {
        e.write_tag(Tag::ModelTiepointTag, &p[..]).unwrap();
    }
    if let Some(m) = t.transform {
        e.write_tag(Tag::ModelTransformationTag, &m[..]).unwrap();
    }
    if let Some(k) = &t.keys {
        e.write_tag(Tag::GeoKeyDirectoryTag, &k[..]).unwrap();
    }
    if let Some(n) = t.nodata {
        e.write_tag(Tag::GdalNodata, n).unwrap();
    }
}

#[test]
fn int16_strips_utm_pixel_is_area_with_nodata() {
    // 4 × 3, rows per strip 1 (three strips).
    let data: Vec<i16> = vec![
        100, 101, 102, 103, 200, -32767, 202, 203, 300, 301, 302, 303,
    ];
    let bytes = write_i16(4, 3, &data, &utm_tags(false), 1);
    let t = geotiff::parse("t.tif", &bytes, None).unwrap();
    assert_eq!((t.raster.rows, t.raster.cols), (3, 4));
    assert_eq!(
        t.crs,
        Some(Crs::Utm {
            zone: 11,
            northern: true
        })
    );
    assert!(!t.pixel_is_point);
    assert_eq!(t.nodata, Some(-32767.0));
    assert_eq!(t.raster.get(0, 3), Some(103.0));
    assert!(t.raster.get(1, 1).unwrap().is_nan());
    assert_eq!(t.raster.get(2, 0), Some(300.0));
    assert_eq!(
        t.raster.georef,
        Some(Georef::Utm {
            zone: 11,
            northern: true,
            nw_easting_m: 376_000.0,
            nw_northing_m: 3_807_000.0,
            cell_size_m: 30.0
        })
    );
}

#[test]
fn pixel_is_point_moves_the_corner_half_a_pixel_out() {
    let data = vec![0i16; 12];
    let t = geotiff::parse("t.tif", &write_i16(4, 3, &data, &utm_tags(true), 3), None).unwrap();
    assert!(t.pixel_is_point);
    match t.raster.georef.unwrap() {
        Georef::Utm {
            nw_easting_m,
            nw_northing_m,
            ..
        } => {
            assert_eq!((nw_easting_m, nw_northing_m), (375_985.0, 3_807_015.0));
        }
        g => panic!("{g:?}"),
    }
}

#[test]
fn float32_geographic_with_a_tiepoint_off_the_origin() {
    let tags = Tags {
        scale: Some([0.001, 0.002, 0.0]),
        // Raster point (2, 1) is at 8.002 E, 46.998 N → corner 8.0 E, 47.0 N.
        tiepoint: Some([2.0, 1.0, 0.0, 8.002, 46.998, 0.0]),
        transform: None,
        keys: Some(geokeys(&[(1024, 2), (2048, 4326), (2054, 9102)])),
        nodata: None,
    };
    let data = vec![1.5f32, 2.5, f32::NAN, 4.25, 5.0, 6.0];
    let t = geotiff::parse("f.tif", &write_f32(3, 2, &data, &tags), None).unwrap();
    assert_eq!(t.crs, Some(Crs::Geographic));
    assert_eq!(t.raster.get(0, 0), Some(1.5));
    assert!(t.raster.get(0, 2).unwrap().is_nan());
    assert_eq!(t.raster.get(1, 0), Some(4.25));
    match t.raster.georef.unwrap() {
        Georef::Geographic {
            nw_corner,
            cell_lat_deg,
            cell_lon_deg,
        } => {
            assert!(
                (nw_corner.lat_deg - 47.0).abs() < 1e-12 && (nw_corner.lon_deg - 8.0).abs() < 1e-12
            );
            assert_eq!((cell_lat_deg, cell_lon_deg), (0.002, 0.001));
        }
        g => panic!("{g:?}"),
    }
}

#[test]
fn model_transformation_without_rotation() {
    let tags = Tags {
        scale: None,
        tiepoint: None,
        transform: Some([
            10.0,
            0.0,
            0.0,
            500_000.0, //
            0.0,
            -10.0,
            0.0,
            5_000_000.0, //
            0.0,
            0.0,
            0.0,
            0.0, //
            0.0,
            0.0,
            0.0,
            1.0,
        ]),
        keys: Some(geokeys(&[(1024, 1), (3072, 26910)])),
        nodata: None,
    };
    let t = geotiff::parse("m.tif", &write_i16(2, 2, &[1, 2, 3, 4], &tags, 2), None).unwrap();
    assert_eq!(
        t.raster.georef,
        Some(Georef::Utm {
            zone: 10,
            northern: true,
            nw_easting_m: 500_000.0,
            nw_northing_m: 5_000_000.0,
            cell_size_m: 10.0
        })
    );
}

#[test]
fn crs_from_the_yaml_when_the_file_has_none_and_conflicts_rejected() {
    let mut tags = utm_tags(false);
    tags.keys = None;
    let bytes = write_i16(2, 1, &[1, 2], &tags, 1);
    assert!(geotiff::parse("t.tif", &bytes, None)
        .unwrap()
        .raster
        .georef
        .is_none());
    let crs = Crs::Utm {
        zone: 11,
        northern: true,
    };
    assert!(geotiff::parse("t.tif", &bytes, Some(crs))
        .unwrap()
        .raster
        .georef
        .is_some());
    let with_keys = write_i16(2, 1, &[1, 2], &utm_tags(false), 1);
    let e = geotiff::parse(
        "t.tif",
        &with_keys,
        Some(Crs::Utm {
            zone: 10,
            northern: true,
        }),
    )
    .unwrap_err();
    assert!(e.to_string().contains("disagrees"), "{e}");
}

#[test]
fn unsupported_crs_and_layouts_are_named() {
    let unsupported = |keys: &[(u16, u16)], what: &str| {
        let mut t = utm_tags(false);
        t.keys = Some(geokeys(keys));
        let e = geotiff::parse("u.tif", &write_i16(1, 1, &[0], &t, 1), None).unwrap_err();
        assert!(matches!(e, TerrainError::TiffUnsupported { .. }), "{e}");
        assert!(e.to_string().contains(what), "{e} should mention {what}");
    };
    unsupported(&[(1024, 1), (3072, 2056)], "EPSG:2056");
    unsupported(&[(1024, 2), (2048, 4269)], "EPSG:4269");
    unsupported(&[(1024, 1), (3072, 32611), (3076, 9002)], "linear units");
    unsupported(&[(1024, 3)], "geocentric");
    unsupported(&[(1024, 1), (3072, 32611), (4099, 9999)], "vertical units");

    let mut rotated = utm_tags(false);
    rotated.scale = None;
    rotated.tiepoint = None;
    rotated.transform = Some([
        10.0, 1.0, 0.0, 0.0, 1.0, -10.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0,
    ]);
    let e = geotiff::parse("r.tif", &write_i16(1, 1, &[0], &rotated, 1), None).unwrap_err();
    assert!(e.to_string().contains("rotated"), "{e}");

    let mut no_place = utm_tags(false);
    no_place.scale = None;
    let e = geotiff::parse("n.tif", &write_i16(1, 1, &[0], &no_place, 1), None).unwrap_err();
    assert!(e.to_string().contains("no ModelPixelScale"), "{e}");

    // An RGB image is not a DEM.
    let mut buf = Cursor::new(Vec::new());
    TiffEncoder::new(&mut buf)
        .unwrap()
        .write_image::<colortype::RGB8>(1, 1, &[1, 2, 3])
        .unwrap();
    let e = geotiff::parse("rgb.tif", buf.get_ref(), None).unwrap_err();
    assert!(e.to_string().contains("one grey band"), "{e}");
}

#[test]
fn feet_become_metres() {
    let mut t = utm_tags(false);
    t.keys = Some(geokeys(&[(1024, 1), (3072, 32611), (4099, 9002)]));
    t.nodata = None;
    let r = geotiff::parse("ft.tif", &write_i16(1, 1, &[1000], &t, 1), None).unwrap();
    assert!((r.raster.get(0, 0).unwrap() - 304.8).abs() < 1e-9);
}

#[test]
fn not_a_tiff() {
    let e = geotiff::parse("x.tif", b"hello", None).unwrap_err();
    assert!(matches!(e, TerrainError::Tiff { .. }), "{e}");
    assert!(
        e.to_string().starts_with("x.tif: cannot decode the TIFF"),
        "{e}"
    );
}
