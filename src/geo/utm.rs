//! Universal Transverse Mercator on the WGS84 ellipsoid: Krüger's series to sixth order in the third
//! flattening `n`, as given by Karney (2011, "Transverse Mercator with an accuracy of a few nanometers",
//! J. Geodesy 85). Within a UTM zone (and well beyond, to ~4000 km from the central meridian) the
//! truncation error is below a micrometre; the tests check it against PROJ/GeographicLib reference values.
//!
//! Why not the `utm` crate (0.1.6, which the project first listed): measured against PROJ 9.5 its inverse
//! (UTM → lat/lon, the direction every UTM terrain cell takes) is off by 27 mm at the Big Tujunga grid's
//! corner, 0.5 m at a zone edge and 3.3 m 450 km from the central meridian (its footpoint series uses
//! `e₁ cos²φ` where `e'² cos²φ` belongs, and truncates e²). This implementation agrees with PROJ to the
//! 10 µm rounding of the reference values (`tests/geo_utm.rs`).
//!
//! NAD83 UTM grids (EPSG:269xx) go through the same formulas: GRS80 and WGS84 differ by 0.1 mm in the polar
//! radius, and the datums by about 1–2 m, far below a terrain cell (see [`crate::geo::wgs84`]).

use crate::geo::wgs84::{A_M, F};
use crate::geo::LatLon;

/// UTM scale factor on the central meridian.
const K0: f64 = 0.9996;
/// False easting, metres.
const FALSE_EASTING_M: f64 = 500_000.0;
/// False northing of the southern hemisphere, metres.
const FALSE_NORTHING_SOUTH_M: f64 = 10_000_000.0;

/// Third flattening `n = f / (2 − f)`.
const N: f64 = F / (2.0 - F);
/// First eccentricity `e`.
const E: f64 = 0.081_819_190_842_621_5;

/// Rectifying radius `A = a / (1 + n) · (1 + n²/4 + n⁴/64 + n⁶/256)`, metres.
fn rectifying_radius_m() -> f64 {
    let n2 = N * N;
    A_M / (1.0 + N) * (1.0 + n2 / 4.0 + n2 * n2 / 64.0 + n2 * n2 * n2 / 256.0)
}

/// Krüger's α coefficients (forward), α₁..α₆.
fn alpha() -> [f64; 6] {
    let n = N;
    let (n2, n3, n4, n5, n6) = (n * n, n.powi(3), n.powi(4), n.powi(5), n.powi(6));
    [
        n / 2.0 - 2.0 * n2 / 3.0 + 5.0 * n3 / 16.0 + 41.0 * n4 / 180.0 - 127.0 * n5 / 288.0
            + 7891.0 * n6 / 37800.0,
        13.0 * n2 / 48.0 - 3.0 * n3 / 5.0 + 557.0 * n4 / 1440.0 + 281.0 * n5 / 630.0
            - 1983433.0 * n6 / 1935360.0,
        61.0 * n3 / 240.0 - 103.0 * n4 / 140.0 + 15061.0 * n5 / 26880.0 + 167603.0 * n6 / 181440.0,
        49561.0 * n4 / 161280.0 - 179.0 * n5 / 168.0 + 6601661.0 * n6 / 7257600.0,
        34729.0 * n5 / 80640.0 - 3418889.0 * n6 / 1995840.0,
        212378941.0 * n6 / 319334400.0,
    ]
}

/// Krüger's β coefficients (inverse), β₁..β₆.
fn beta() -> [f64; 6] {
    let n = N;
    let (n2, n3, n4, n5, n6) = (n * n, n.powi(3), n.powi(4), n.powi(5), n.powi(6));
    [
        n / 2.0 - 2.0 * n2 / 3.0 + 37.0 * n3 / 96.0 - n4 / 360.0 - 81.0 * n5 / 512.0
            + 96199.0 * n6 / 604800.0,
        n2 / 48.0 + n3 / 15.0 - 437.0 * n4 / 1440.0 + 46.0 * n5 / 105.0
            - 1118711.0 * n6 / 3870720.0,
        17.0 * n3 / 480.0 - 37.0 * n4 / 840.0 - 209.0 * n5 / 4480.0 + 5569.0 * n6 / 90720.0,
        4397.0 * n4 / 161280.0 - 11.0 * n5 / 504.0 - 830251.0 * n6 / 7257600.0,
        4583.0 * n5 / 161280.0 - 108847.0 * n6 / 3991680.0,
        20648693.0 * n6 / 638668800.0,
    ]
}

/// Longitude of the central meridian of UTM `zone` (1..=60), degrees.
pub fn central_meridian_deg(zone: u8) -> f64 {
    f64::from(zone) * 6.0 - 183.0
}

/// The UTM zone (1..=60) whose 6° band holds `lon_deg` (the Norway/Svalbard exceptions are not applied:
/// a grid names its zone explicitly).
pub fn zone_of(lon_deg: f64) -> u8 {
    let z = ((lon_deg + 180.0) / 6.0).floor() as i64 % 60;
    (z.rem_euclid(60) + 1) as u8
}

/// `τ' = tan χ` of the conformal latitude χ for `τ = tan φ` (Karney 2011, eq. 7–9).
fn taup(tau: f64) -> f64 {
    let tau1 = tau.hypot(1.0);
    let sig = (E * (E * tau / tau1).atanh()).sinh();
    tau * sig.hypot(1.0) - sig * tau1
}

/// Inverse of [`taup`] by Newton's method (Karney 2011, eq. 19–21).
fn tau_of_taup(taup_v: f64) -> f64 {
    let e2m = 1.0 - E * E;
    let mut tau = taup_v / e2m;
    for _ in 0..8 {
        let tau1 = tau.hypot(1.0);
        let tp = taup(tau);
        let dtau = (taup_v - tp) / tp.hypot(1.0) * (1.0 + e2m * tau * tau) / (e2m * tau1);
        tau += dtau;
        if dtau.abs() < 1e-15 * tau.abs().max(1.0) {
            break;
        }
    }
    tau
}

/// Easting and northing (metres) of `p` in UTM `zone`, `northern` or southern hemisphere coordinates
/// (the southern false northing of 10 000 km applies when `northern` is false).
pub fn to_utm(p: LatLon, zone: u8, northern: bool) -> (f64, f64) {
    let lam = (p.lon_deg - central_meridian_deg(zone)).to_radians();
    let phi = p.lat_deg.to_radians();
    let tp = taup(phi.tan());
    let (xip, etap) = if phi.cos().abs() < 1e-15 {
        (phi.signum() * std::f64::consts::FRAC_PI_2, 0.0)
    } else {
        let cl = lam.cos();
        (tp.atan2(cl), (lam.sin() / tp.hypot(cl)).asinh())
    };
    let mut xi = xip;
    let mut eta = etap;
    for (j, a) in alpha().iter().enumerate() {
        let k = 2.0 * (j as f64 + 1.0);
        xi += a * (k * xip).sin() * (k * etap).cosh();
        eta += a * (k * xip).cos() * (k * etap).sinh();
    }
    let big_a = rectifying_radius_m();
    let easting = FALSE_EASTING_M + K0 * big_a * eta;
    let mut northing = K0 * big_a * xi;
    if !northern {
        northing += FALSE_NORTHING_SOUTH_M;
    }
    (easting, northing)
}

/// The geodetic position of UTM `easting_m`, `northing_m` in `zone` (northern or southern hemisphere
/// coordinates as given by `northern`). Inverse of [`to_utm`].
pub fn from_utm(easting_m: f64, northing_m: f64, zone: u8, northern: bool) -> LatLon {
    let big_a = rectifying_radius_m();
    let y = if northern {
        northing_m
    } else {
        northing_m - FALSE_NORTHING_SOUTH_M
    };
    let xi = y / (K0 * big_a);
    let eta = (easting_m - FALSE_EASTING_M) / (K0 * big_a);
    let mut xip = xi;
    let mut etap = eta;
    for (j, b) in beta().iter().enumerate() {
        let k = 2.0 * (j as f64 + 1.0);
        xip -= b * (k * xi).sin() * (k * eta).cosh();
        etap -= b * (k * xi).cos() * (k * eta).sinh();
    }
    let s = etap.sinh();
    let c = xip.cos();
    let tp = xip.sin() / s.hypot(c);
    let lam = s.atan2(c);
    let phi = tau_of_taup(tp).atan();
    let mut lon_deg = central_meridian_deg(zone) + lam.to_degrees();
    if lon_deg > 180.0 {
        lon_deg -= 360.0;
    } else if lon_deg < -180.0 {
        lon_deg += 360.0;
    }
    LatLon {
        lat_deg: phi.to_degrees(),
        lon_deg,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn central_meridian_and_equator() {
        let (e, n) = to_utm(
            LatLon {
                lat_deg: 0.0,
                lon_deg: 9.0,
            },
            32,
            true,
        );
        assert!((e - 500_000.0).abs() < 1e-9 && n.abs() < 1e-9);
        // On the central meridian the northing is k0 × the meridian arc: 0.9996 × 10 001 965.729 m at 90°.
        let (_, n) = to_utm(
            LatLon {
                lat_deg: 90.0,
                lon_deg: 9.0,
            },
            32,
            true,
        );
        assert!((n - 0.9996 * 10_001_965.729_230).abs() < 1e-3, "{n}");
    }

    #[test]
    fn zone_numbers() {
        assert_eq!(zone_of(-118.3), 11);
        assert_eq!(zone_of(-122.2), 10);
        assert_eq!(zone_of(8.5), 32);
        assert_eq!(zone_of(-180.0), 1);
        assert_eq!(zone_of(179.99), 60);
        assert_eq!(zone_of(180.0), 1);
    }

    #[test]
    fn round_trip_inside_a_zone() {
        for &(lat, lon) in &[
            (34.4, -118.3),
            (46.2, -122.2),
            (-33.9, 18.4),
            (0.1, -120.0),
            (70.0, -123.0),
        ] {
            let p = LatLon {
                lat_deg: lat,
                lon_deg: lon,
            };
            let z = zone_of(lon);
            let north = lat >= 0.0;
            let (e, n) = to_utm(p, z, north);
            let q = from_utm(e, n, z, north);
            assert!((q.lat_deg - lat).abs() < 1e-11 && (q.lon_deg - lon).abs() < 1e-11);
        }
    }
}
