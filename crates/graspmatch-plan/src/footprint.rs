//! Where a level closing line leaves an object's outline on the table, and at what slant.
//!
//! A parallel-jaw grasp squeezes what lies between its pads along the closing axis. When
//! the pads close around the whole of an object's cross-section, each presses where the
//! closing line leaves its outline, and holds only if the surface there faces the pad
//! within the friction cone: a straight-down pinch across the corner of a box (the pads at
//! 45° to both faces) squeezes the corner out, whatever the grid around the grasp looks
//! like. The footprint (the convex hull of an object's observed points and of its shape
//! prior for the unseen side, projected on the support plane) is the cross-section of an
//! object with vertical sides; for one that narrows upwards (a ball) the true contacts are
//! more slanted than the footprint says, so the test errs towards keeping.

use glam::{Vec2, Vec3};

use crate::hull::convex_hull;
use crate::scene::Plane;

/// Hull edges within this distance of an exit point give its normal, metres: a noisy
/// view's outline rounds a corner into several short edges.
const NORMAL_REACH_M: f32 = 0.004;

/// An object's outline on the support plane.
#[derive(Debug, Clone)]
pub struct Footprint {
    u: Vec3,
    v: Vec3,
    up: Vec3,
    /// The convex hull in the plane's (u, v) coordinates, counter-clockwise, metres.
    hull: Vec<Vec2>,
}

impl Footprint {
    /// The outline of `points` (world frame, metres) on `plane`; `None` for fewer than
    /// three points not on one line.
    pub fn new(points: impl IntoIterator<Item = Vec3>, plane: &Plane) -> Option<Self> {
        let up = plane.normal;
        let (u, v) = up.any_orthonormal_pair();
        let flat: Vec<Vec2> = points
            .into_iter()
            .map(|p| Vec2::new(p.dot(u), p.dot(v)))
            .collect();
        let hull = convex_hull(&flat);
        (hull.len() >= 3).then_some(Self { u, v, up, hull })
    }

    /// The larger of the two angles between the closing axis `closing` and the outline's
    /// outward normal where the line through `centre` along it leaves the outline, radians,
    /// when both exits lie within `reach` of the centre along the line (the open pads
    /// close around the whole cross-section) and the axis is level (its tilt from the
    /// plane at most `max_tilt`, as a sine). `None` when the test does not apply: a tilted
    /// axis, a line that misses the outline, or an exit beyond the pads (a pinch of a part
    /// of a wider object).
    pub fn exit_angle(
        &self,
        centre: Vec3,
        closing: Vec3,
        reach: f32,
        max_tilt: f32,
    ) -> Option<f32> {
        if closing.dot(self.up).abs() > max_tilt {
            return None;
        }
        let d = Vec2::new(closing.dot(self.u), closing.dot(self.v)).normalize_or_zero();
        if d == Vec2::ZERO {
            return None;
        }
        let c = Vec2::new(centre.dot(self.u), centre.dot(self.v));
        // The line c + t d crosses the convex outline at most twice: t_min < t_max.
        let n = self.hull.len();
        let (mut t_lo, mut t_hi) = (f32::INFINITY, f32::NEG_INFINITY);
        for i in 0..n {
            let (a, b) = (self.hull[i], self.hull[(i + 1) % n]);
            let e = b - a;
            let denom = d.perp_dot(e);
            if denom.abs() < 1e-12 {
                continue;
            }
            // c + t d = a + s e  →  t = (a − c) × e / (d × e), s = (a − c) × d / (d × e).
            let t = (a - c).perp_dot(e) / denom;
            let s = (a - c).perp_dot(d) / denom;
            if (-1e-6..=1.0 + 1e-6).contains(&s) && t.is_finite() {
                t_lo = t_lo.min(t);
                t_hi = t_hi.max(t);
            }
        }
        // Both finite (the line crossed the outline), distinct, and within the pads.
        if t_lo.partial_cmp(&t_hi) != Some(std::cmp::Ordering::Less)
            || t_lo < -reach
            || t_hi > reach
        {
            return None;
        }
        let angle = |t: f32, outward: Vec2| {
            let p = c + d * t;
            let normal = self.normal_near(p)?;
            Some(normal.dot(outward).clamp(-1.0, 1.0).acos())
        };
        Some(angle(t_lo, -d)?.max(angle(t_hi, d)?))
    }

    /// The outward normal of the outline at `p` (on it): the mean of the normals of the
    /// edges within [`NORMAL_REACH_M`], weighted by their length.
    fn normal_near(&self, p: Vec2) -> Option<Vec2> {
        let n = self.hull.len();
        let mut sum = Vec2::ZERO;
        for i in 0..n {
            let (a, b) = (self.hull[i], self.hull[(i + 1) % n]);
            let e = b - a;
            let len = e.length();
            if len <= 0.0 {
                continue;
            }
            let s = ((p - a).dot(e) / (len * len)).clamp(0.0, 1.0);
            if (a + e * s).distance(p) <= NORMAL_REACH_M {
                // Counter-clockwise: the outward normal is the edge turned clockwise.
                sum += Vec2::new(e.y, -e.x);
            }
        }
        let normal = sum.normalize_or_zero();
        (normal != Vec2::ZERO).then_some(normal)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn table() -> Plane {
        Plane {
            normal: Vec3::Z,
            offset: 0.0,
        }
    }

    /// Points filling a `w × l` rectangle centred at the origin, 2 mm apart.
    fn rect(w: f32, l: f32) -> Vec<Vec3> {
        let mut pts = Vec::new();
        let (nx, ny) = ((w / 0.002) as i32, (l / 0.002) as i32);
        for i in 0..=nx {
            for j in 0..=ny {
                let x = -0.5 * w + w * i as f32 / nx as f32;
                let y = -0.5 * l + l * j as f32 / ny as f32;
                pts.push(Vec3::new(x, y, 0.03));
            }
        }
        pts
    }

    /// How far from `c` along `dir` the rectangle `w × l` centred at the origin ends, by a
    /// march in 0.1 mm steps (at most 1 m).
    fn march(w: f32, l: f32, c: Vec2, dir: Vec2) -> f32 {
        let inside = |p: Vec2| p.x.abs() <= 0.5 * w && p.y.abs() <= 0.5 * l;
        let mut t = 0.0f32;
        while inside(c + dir * (t + 1e-4)) && t <= 1.0 {
            t += 1e-4;
        }
        t
    }

    /// The plain test: march along the line to find where it leaves the rectangle `w × l`
    /// centred at the origin, and read the side it leaves through.
    fn reference_rect(w: f32, l: f32, c: Vec2, d: Vec2, reach: f32) -> Option<f32> {
        if c.x.abs() > 0.5 * w || c.y.abs() > 0.5 * l {
            return None;
        }
        let exit = |dir: Vec2| {
            let t = march(w, l, c, dir);
            let p = c + dir * t;
            // The side nearer the exit point.
            let gaps = [
                (0.5 * w - p.x.abs(), Vec2::new(p.x.signum(), 0.0)),
                (0.5 * l - p.y.abs(), Vec2::new(0.0, p.y.signum())),
            ];
            let normal = if gaps[0].0 < gaps[1].0 {
                gaps[0].1
            } else {
                gaps[1].1
            };
            (t, normal.dot(dir).clamp(-1.0, 1.0).acos())
        };
        let (t1, a1) = exit(d);
        let (t2, a2) = exit(-d);
        (t1 <= reach && t2 <= reach).then_some(a1.max(a2))
    }

    #[test]
    fn a_pinch_across_a_corner_is_slanted_and_one_across_the_narrow_side_square() {
        let fp = Footprint::new(rect(0.06, 0.11), &table()).expect("an outline");
        // Across the 6 cm side, through the middle: both pads meet it squarely.
        let square = fp.exit_angle(Vec3::new(0.0, 0.02, 0.03), Vec3::X, 0.0415, 0.2);
        assert!(square.expect("applies") < 0.05, "{square:?}");
        // At 45° near a corner: the line leaves through two faces at 45° to each.
        let d = Vec3::new(1.0, -1.0, 0.0).normalize();
        let corner = fp.exit_angle(Vec3::new(0.02, 0.045, 0.03), d, 0.0415, 0.2);
        let a = corner.expect("applies").to_degrees();
        assert!((a - 45.0).abs() < 3.0, "{a}");
        // Along the 11 cm side the exits are beyond the pads: no verdict.
        assert_eq!(fp.exit_angle(Vec3::ZERO, Vec3::Y, 0.0415, 0.2), None);
        // A vertical closing axis: no verdict.
        assert_eq!(fp.exit_angle(Vec3::ZERO, Vec3::Z, 0.0415, 0.2), None);
    }

    #[test]
    fn an_off_centre_chord_of_a_disc_is_as_slanted_as_its_offset_says() {
        let r = 0.03f32;
        let disc: Vec<Vec3> = (0..360)
            .map(|k| {
                let a = (k as f32).to_radians();
                Vec3::new(r * a.cos(), r * a.sin(), 0.05)
            })
            .collect();
        let fp = Footprint::new(disc, &table()).expect("an outline");
        for offset in [0.0f32, 0.01, 0.02, 0.025] {
            let a = fp
                .exit_angle(Vec3::new(0.0, offset, 0.0), Vec3::X, 0.0415, 0.2)
                .expect("applies");
            let want = (offset / r).asin();
            assert!(
                (a - want).abs() < 0.05,
                "offset {offset}: {a} against {want}"
            );
        }
    }

    proptest! {
        #[test]
        fn matches_a_march_along_the_line_on_rectangles(
            w in 0.02f32..0.08,
            l in 0.02f32..0.08,
            cx in -0.5f32..0.5,
            cy in -0.5f32..0.5,
            angle in 0.0f32..std::f32::consts::PI,
        ) {
            let fp = Footprint::new(rect(w, l), &table()).expect("an outline");
            let c = Vec2::new(cx * w, cy * l);
            let d = Vec2::new(angle.cos(), angle.sin());
            let reach = 0.0415;
            let got = fp.exit_angle(c.extend(0.03), d.extend(0.0), reach, 0.2);
            let want = reference_rect(w, l, c, d, reach);
            // Within 1 mm of a corner the normal is a blend of both sides', and within
            // 0.2 mm of the reach the two may disagree on whether it applies.
            let near_corner = |t: f32| {
                let p = c + d * t;
                (0.5 * w - p.x.abs()).max(0.5 * l - p.y.abs()) < NORMAL_REACH_M + 1e-3
            };
            match (got, want) {
                (Some(g), Some(r)) => {
                    let exits = [-1.0f32, 1.0].map(|s| s * march(w, l, c, d * s));
                    if !exits.iter().any(|&t| near_corner(t)) {
                        prop_assert!((g - r).abs() < 0.02, "{} against {}", g, r);
                    }
                }
                (None, None) => {}
                _ => {
                    // Only at the edge of the reach.
                    let ends = [d, -d].map(|dir| march(w, l, c, dir));
                    prop_assert!(
                        ends.iter().any(|&t| (t - reach).abs() < 2e-3),
                        "{:?} against {:?}, exits {:?}", got, want, ends
                    );
                }
            }
        }
    }
}
