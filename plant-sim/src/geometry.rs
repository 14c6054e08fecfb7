//! Outer mould line: body sections laid end to end from the nose tip (x = 0) aft.
//!
//! Each section is a cone, cylinder or frustum with a radius linear in x. The body gives the
//! local radius and cross-section area for the slender-body aerodynamics and for the plausibility
//! checks of the vehicle file (tanks inside the body, EI for the diameter).

use crate::vehicle::spec::Section;

/// One section with its stations and end radii.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment {
    pub x_fore_m: f64,
    pub x_aft_m: f64,
    pub r_fore_m: f64,
    pub r_aft_m: f64,
}

/// The body as a chain of linear-radius segments.
#[derive(Debug, Clone, PartialEq)]
pub struct Body {
    pub segments: Vec<Segment>,
}

impl Body {
    /// Lays out the sections from the nose tip.
    pub fn from_sections(sections: &[Section]) -> Self {
        let mut x = 0.0;
        let mut segments = Vec::with_capacity(sections.len());
        for s in sections {
            let (length_m, d_fore, d_aft) = match *s {
                Section::Cone { length_m, diameter_m } => (length_m, 0.0, diameter_m),
                Section::Cylinder { length_m, diameter_m } => (length_m, diameter_m, diameter_m),
                Section::Frustum { length_m, fore_diameter_m, aft_diameter_m } => {
                    (length_m, fore_diameter_m, aft_diameter_m)
                }
            };
            segments.push(Segment { x_fore_m: x, x_aft_m: x + length_m, r_fore_m: 0.5 * d_fore, r_aft_m: 0.5 * d_aft });
            x += length_m;
        }
        Self { segments }
    }

    /// Station of the aft end.
    pub fn length_m(&self) -> f64 {
        self.segments.last().map_or(0.0, |s| s.x_aft_m)
    }

    /// Largest diameter of the body.
    pub fn max_diameter_m(&self) -> f64 {
        2.0 * self.segments.iter().map(|s| s.r_fore_m.max(s.r_aft_m)).fold(0.0, f64::max)
    }

    /// Local radius at station x (0 outside the body).
    pub fn radius_m(&self, x_m: f64) -> f64 {
        self.segments
            .iter()
            .find(|s| x_m >= s.x_fore_m && x_m <= s.x_aft_m)
            .map_or(0.0, |s| s.r_fore_m + (s.r_aft_m - s.r_fore_m) * (x_m - s.x_fore_m) / (s.x_aft_m - s.x_fore_m))
    }

    /// Smallest radius over `[x0, x1]` (radius is linear per segment, so ends and joints suffice).
    pub fn min_radius_m(&self, x0_m: f64, x1_m: f64) -> f64 {
        let mut r = self.radius_m(x0_m).min(self.radius_m(x1_m));
        for s in &self.segments {
            for x in [s.x_fore_m, s.x_aft_m] {
                if x > x0_m && x < x1_m {
                    r = r.min(self.radius_m(x));
                }
            }
        }
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lays_sections_end_to_end() {
        let body = Body::from_sections(&[
            Section::Cone { length_m: 2.0, diameter_m: 2.0 },
            Section::Cylinder { length_m: 10.0, diameter_m: 2.0 },
            Section::Frustum { length_m: 1.0, fore_diameter_m: 2.0, aft_diameter_m: 3.0 },
        ]);
        assert_eq!(body.length_m(), 13.0);
        assert_eq!(body.max_diameter_m(), 3.0);
        assert_eq!(body.radius_m(1.0), 0.5);
        assert_eq!(body.radius_m(12.5), 1.25);
        assert_eq!(body.min_radius_m(0.5, 12.0), 0.25);
    }
}
