//! The WGS84 reference ellipsoid: the constants every conversion in [`crate::geo`] uses.
//!
//! NAD83 uses the GRS80 ellipsoid, whose flattening differs from WGS84's by 1.6e-11 (0.1 mm in the polar
//! radius); NAD83 and WGS84 (G-realisations) also differ by about 1–2 m of frame offset, which is at the
//! level of a consumer GNSS fix and far below a terrain cell. The terrain loaders therefore treat NAD83 grids
//! (EPSG:269xx) as WGS84.

/// Semi-major (equatorial) axis `a`, metres.
pub(crate) const A_M: f64 = 6_378_137.0;
/// Flattening `f = (a − b) / a`.
pub(crate) const F: f64 = 1.0 / 298.257_223_563;
/// Semi-minor (polar) axis `b = a (1 − f)`, metres.
pub(crate) const B_M: f64 = A_M * (1.0 - F);
/// First eccentricity squared `e² = f (2 − f)`.
pub(crate) const E2: f64 = F * (2.0 - F);
/// Second eccentricity squared `e'² = e² / (1 − e²)`.
pub(crate) const EP2: f64 = E2 / (1.0 - E2);

/// Prime-vertical radius of curvature `N(φ) = a / √(1 − e² sin²φ)`, metres, at geodetic latitude
/// `lat_rad` (radians).
pub fn prime_vertical_radius_m(lat_rad: f64) -> f64 {
    let s = lat_rad.sin();
    A_M / (1.0 - E2 * s * s).sqrt()
}

/// Meridional radius of curvature `M(φ) = a (1 − e²) / (1 − e² sin²φ)^{3/2}`, metres, at geodetic
/// latitude `lat_rad` (radians).
pub fn meridional_radius_m(lat_rad: f64) -> f64 {
    let s = lat_rad.sin();
    A_M * (1.0 - E2) / (1.0 - E2 * s * s).powf(1.5)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derived_constants() {
        assert!((B_M - 6_356_752.314_245).abs() < 1e-6);
        assert!((E2 - 0.006_694_379_990_14).abs() < 1e-14);
        // At the equator N = a and M = a(1 − e²); at the pole both are a²/b.
        assert!((prime_vertical_radius_m(0.0) - A_M).abs() < 1e-9);
        assert!((meridional_radius_m(0.0) - A_M * (1.0 - E2)).abs() < 1e-6);
        let pole = std::f64::consts::FRAC_PI_2;
        assert!((prime_vertical_radius_m(pole) - A_M * A_M / B_M).abs() < 1e-6);
        assert!((meridional_radius_m(pole) - A_M * A_M / B_M).abs() < 1e-6);
    }
}
