//! The geofence and rally points on a mission map: inclusion zones as a dark green outline,
//! exclusion zones as a red outline over a light red fill, circles as 64-gons, rally points as
//! triangles and the breach return point as a diamond. Built from a
//! [`crate::mission::fence::FencePlan`] in fractional grid coordinates, so the daemon can keep it in
//! a job record and redraw the map without the mission.

use std::fmt::Write as _;

use serde::{Deserialize, Serialize};

use crate::geo::{Georef, LatLon};
use crate::mission::export::circle_vertices;
use crate::mission::fence::{FencePlan, FenceShape};

/// Outline colour of an inclusion zone.
pub(crate) const INCLUSION_COLOUR: &str = "#0b6e2e";
/// Outline colour of an exclusion zone.
pub(crate) const EXCLUSION_COLOUR: &str = "#c0182b";
/// Colour of the rally points.
pub(crate) const RALLY_COLOUR: &str = "#f2c200";

/// One fence zone's outline.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct FenceOutline {
    /// The zone's name (for the SVG's `<title>`).
    pub(crate) name: String,
    /// Inclusion (the vehicle must stay inside) or exclusion.
    pub(crate) inclusion: bool,
    /// The outline's vertices as (row, col) in cells, fractional: (0, 0) is the north-west corner
    /// of cell (0, 0).
    pub(crate) points: Vec<(f64, f64)>,
}

/// A mission's fence and rally points, ready to draw.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct FenceLayer {
    /// The zones, inclusion and exclusion.
    zones: Vec<FenceOutline>,
    /// The rally points, (row, col) in cells.
    pub(crate) rally: Vec<(f64, f64)>,
    /// The breach return point, (row, col) in cells.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub(crate) return_point: Option<(f64, f64)>,
}

impl FenceLayer {
    /// `plan` in the grid coordinates of `georef`.
    pub fn of_plan(plan: &FencePlan, georef: &Georef) -> FenceLayer {
        let to = |p: LatLon| georef.to_cell_coords(p);
        let zones = plan
            .zones
            .iter()
            .map(|z| FenceOutline {
                name: z.name.clone(),
                inclusion: z.inclusion,
                points: match &z.shape {
                    FenceShape::Polygon { vertices } => vertices.iter().map(|&p| to(p)).collect(),
                    FenceShape::Circle { center, radius_m } => circle_vertices(*center, *radius_m)
                        .into_iter()
                        .map(to)
                        .collect(),
                },
            })
            .collect();
        FenceLayer {
            zones,
            rally: plan.rally.iter().map(|r| to(r.position)).collect(),
            return_point: plan.return_point.map(to),
        }
    }

    /// Whether there is anything to draw.
    pub(crate) fn is_empty(&self) -> bool {
        self.zones.is_empty() && self.rally.is_empty() && self.return_point.is_none()
    }

    /// Appends the layer's SVG to `s`; `px` maps (row, col) in cells to picture pixels. Points that
    /// are not finite (a position the grid's projection cannot reach) are left out.
    pub(crate) fn draw(&self, s: &mut String, px: impl Fn((f64, f64)) -> (f64, f64)) {
        let finite = |p: &(f64, f64)| p.0.is_finite() && p.1.is_finite();
        // Exclusions first, filled, so inclusion outlines stay visible over them.
        let mut zones: Vec<&FenceOutline> = self.zones.iter().collect();
        zones.sort_by_key(|z| z.inclusion);
        for z in zones {
            let pts: Vec<String> = z
                .points
                .iter()
                .filter(|p| finite(p))
                .map(|&p| {
                    let (x, y) = px(p);
                    format!("{x:.1},{y:.1}")
                })
                .collect();
            if pts.len() < 3 {
                continue;
            }
            let (class, stroke, fill) = if z.inclusion {
                ("fence-inclusion", INCLUSION_COLOUR, "none".to_string())
            } else {
                (
                    "fence-exclusion",
                    EXCLUSION_COLOUR,
                    format!("{EXCLUSION_COLOUR}33"),
                )
            };
            let _ = writeln!(
                s,
                r#"<polygon class="{class}" points="{}" fill="{fill}" stroke="{stroke}" stroke-width="2" stroke-dasharray="8 3"><title>{}</title></polygon>"#,
                pts.join(" "),
                super::svg::esc(&z.name)
            );
        }
        for p in self.rally.iter().filter(|p| finite(p)) {
            let (x, y) = px(*p);
            let _ = writeln!(
                s,
                r##"<polygon class="rally" points="{:.1},{:.1} {:.1},{:.1} {:.1},{:.1}" fill="{RALLY_COLOUR}" stroke="#111" stroke-width="1"/>"##,
                x,
                y - 7.0,
                x - 6.0,
                y + 5.0,
                x + 6.0,
                y + 5.0
            );
        }
        if let Some(p) = self.return_point.filter(finite) {
            let (x, y) = px(p);
            let _ = writeln!(
                s,
                r##"<polygon class="return-point" points="{:.1},{:.1} {:.1},{:.1} {:.1},{:.1} {:.1},{:.1}" fill="white" stroke="{INCLUSION_COLOUR}" stroke-width="1.5"/>"##,
                x,
                y - 6.0,
                x + 6.0,
                y,
                x,
                y + 6.0,
                x - 6.0,
                y
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn layer() -> FenceLayer {
        FenceLayer {
            zones: vec![
                FenceOutline {
                    name: "inclusion".into(),
                    inclusion: true,
                    points: vec![(0.0, 0.0), (0.0, 10.0), (10.0, 10.0), (10.0, 0.0)],
                },
                FenceOutline {
                    name: "school <b>".into(),
                    inclusion: false,
                    points: vec![(2.0, 2.0), (2.0, 4.0), (f64::NAN, 0.0), (4.0, 3.0)],
                },
            ],
            rally: vec![(5.0, 5.0), (f64::NAN, 1.0)],
            return_point: Some((1.0, 1.0)),
        }
    }

    #[test]
    fn zones_rally_points_and_the_return_point_are_drawn_escaped_without_non_finite_points() {
        let mut s = String::new();
        layer().draw(&mut s, |(r, c)| (c * 10.0, r * 10.0));
        assert_eq!(s.matches(r#"class="fence-inclusion""#).count(), 1);
        assert_eq!(s.matches(r#"class="fence-exclusion""#).count(), 1);
        assert_eq!(s.matches(r#"class="rally""#).count(), 1);
        assert_eq!(s.matches(r#"class="return-point""#).count(), 1);
        assert!(s.contains("school &lt;b&gt;"), "{s}");
        assert!(!s.contains("NaN"), "{s}");
        // Exclusions are drawn before inclusions.
        assert!(s.find("fence-exclusion").unwrap() < s.find("fence-inclusion").unwrap());
        // (row 10, col 10) → (100, 100) px.
        assert!(s.contains("100.0,100.0"), "{s}");
    }

    #[test]
    fn a_layer_survives_a_json_round_trip_as_a_job_record_keeps_it() {
        let mut l = layer();
        l.zones[1].points[2] = (3.0, 1.0);
        l.rally.pop();
        let text = serde_json::to_string(&l).unwrap();
        assert_eq!(serde_json::from_str::<FenceLayer>(&text).unwrap(), l);
    }
}
