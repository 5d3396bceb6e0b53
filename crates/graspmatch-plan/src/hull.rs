//! The convex hull of points in a plane, and the centre of the area it encloses: a centre
//! that does not depend on how densely each part of a view was sampled.

use glam::Vec2;

/// The convex hull of `points`, counter-clockwise, without collinear points (Andrew's
/// monotone chain); fewer than three points when they are all on one line.
pub fn convex_hull(points: &[Vec2]) -> Vec<Vec2> {
    let mut p: Vec<Vec2> = points.iter().copied().filter(|q| q.is_finite()).collect();
    p.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    p.dedup();
    if p.len() < 3 {
        return p;
    }
    let turn = |o: Vec2, a: Vec2, b: Vec2| (a - o).perp_dot(b - o);
    let mut hull: Vec<Vec2> = Vec::with_capacity(p.len() + 1);
    // The lower chain left to right, then the upper one back, each point popped while it
    // makes no left turn.
    for &q in &p {
        while hull.len() >= 2 && turn(hull[hull.len() - 2], hull[hull.len() - 1], q) <= 0.0 {
            hull.pop();
        }
        hull.push(q);
    }
    let lower = hull.len() + 1;
    for &q in p.iter().rev().skip(1) {
        while hull.len() >= lower && turn(hull[hull.len() - 2], hull[hull.len() - 1], q) <= 0.0 {
            hull.pop();
        }
        hull.push(q);
    }
    // The upper chain ends where the lower began.
    hull.pop();
    hull
}

/// The centroid of the area inside the convex hull of `points` (same units as them): where
/// a symmetric outline is centred, however its inside was sampled. For points on one line,
/// the middle of the segment they span; `None` without a finite point.
pub fn hull_centroid(points: &[Vec2]) -> Option<Vec2> {
    let hull = convex_hull(points);
    match hull.len() {
        0 => None,
        1 | 2 => Some(0.5 * (hull[0] + hull[hull.len() - 1])),
        n => {
            // Relative to a vertex: the sums stay small where the coordinates are large.
            let o = hull[0];
            let (mut area2, mut sum) = (0.0f64, glam::DVec2::ZERO);
            for i in 1..n - 1 {
                let (a, b) = ((hull[i] - o).as_dvec2(), (hull[i + 1] - o).as_dvec2());
                let w = a.perp_dot(b);
                area2 += w;
                sum += w * (a + b);
            }
            if area2 <= 0.0 {
                return Some(0.5 * (hull[0] + hull[n / 2]));
            }
            Some(o + (sum / (3.0 * area2)).as_vec2())
        }
    }
}

/// The width of `points` at their narrowest (same units as them): the least distance
/// between two parallel lines that hold every point, over all directions. It is attained
/// across one of the convex hull's edges, so each edge's farthest vertex is measured
/// (quadratic in the hull's size, a few hundred vertices for a mesh). `None` without a
/// finite point; zero for points on one line.
pub fn min_width(points: &[Vec2]) -> Option<f32> {
    let hull = convex_hull(points);
    match hull.len() {
        0 => None,
        1 | 2 => Some(0.0),
        n => (0..n)
            .filter_map(|i| {
                let (a, b) = (hull[i], hull[(i + 1) % n]);
                let along = (b - a).try_normalize()?;
                Some(
                    hull.iter()
                        .map(|&q| along.perp_dot(q - a).abs())
                        .fold(0.0f32, f32::max),
                )
            })
            .reduce(f32::min),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_rectangle_sampled_densely_on_one_side_is_centred_on_its_middle() {
        let mut pts = Vec::new();
        // 4 × 2 about (1, -3): the right half sampled 10× more densely.
        for i in 0..=40 {
            for j in 0..=20 {
                let q = Vec2::new(-1.0 + 0.1 * i as f32, -4.0 + 0.1 * j as f32);
                if q.x > 1.0 || (i % 10 == 0 && j % 5 == 0) {
                    pts.push(q);
                }
            }
        }
        let c = hull_centroid(&pts).expect("points");
        assert!(c.distance(Vec2::new(1.0, -3.0)) < 1e-4, "{c}");
        assert_eq!(convex_hull(&pts).len(), 4);
    }

    #[test]
    fn degenerate_sets_have_a_centre_or_none() {
        assert_eq!(hull_centroid(&[]), None);
        assert_eq!(hull_centroid(&[Vec2::NAN]), None);
        let one = Vec2::new(2.0, 3.0);
        assert_eq!(hull_centroid(&[one, one]), Some(one));
        let line = [Vec2::ZERO, Vec2::new(1.0, 1.0), Vec2::new(4.0, 4.0)];
        assert_eq!(hull_centroid(&line), Some(Vec2::new(2.0, 2.0)));
    }

    #[test]
    fn a_rotated_rectangle_is_as_narrow_as_its_short_side() {
        let turn = glam::Mat2::from_angle(0.4);
        let pts: Vec<Vec2> = [(0.0, 0.0), (3.0, 0.0), (3.0, 1.0), (0.0, 1.0), (1.5, 0.5)]
            .iter()
            .map(|&(x, y)| turn * Vec2::new(x, y))
            .collect();
        let w = min_width(&pts).expect("points");
        assert!((w - 1.0).abs() < 1e-5, "{w}");
        assert_eq!(min_width(&[]), None);
        assert_eq!(min_width(&[Vec2::ZERO, Vec2::X]), Some(0.0));
    }

    proptest::proptest! {
        /// The edge-normal search against a sweep of 7,200 directions: never wider than
        /// the sweep's least extent (a lower bound found at an edge), and within the
        /// sweep's step of it.
        #[test]
        fn the_narrowest_width_matches_a_sweep_of_directions(
            pts in proptest::collection::vec((-1.0f32..1.0, -1.0f32..1.0), 3..40)
        ) {
            let pts: Vec<Vec2> = pts.into_iter().map(|(x, y)| Vec2::new(x, y)).collect();
            let w = min_width(&pts).expect("finite points");
            let steps = 7200;
            let swept = (0..steps)
                .map(|k| {
                    let d = Vec2::from_angle(std::f32::consts::PI * k as f32 / steps as f32);
                    let (lo, hi) = pts.iter().fold((f32::MAX, f32::MIN), |(lo, hi), q| {
                        (lo.min(d.dot(*q)), hi.max(d.dot(*q)))
                    });
                    hi - lo
                })
                .fold(f32::MAX, f32::min);
            // The extent at an angle δ from the best direction is at most the best one
            // plus δ times the diameter (under 3 here).
            let slack = 3.0 * std::f32::consts::PI / steps as f32 + 1e-4;
            proptest::prop_assert!(w <= swept + 1e-4, "{} > {}", w, swept);
            proptest::prop_assert!(w >= swept - slack, "{} < {}", w, swept);
        }
    }
}
