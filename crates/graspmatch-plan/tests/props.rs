//! Property tests of the planner's geometric kernels against plain definitions.

use glam::{Quat, Vec3};
use graspmatch_core::Gripper;
use graspmatch_geometry::sampling::gripper_pose;
use graspmatch_plan::PointTest;
use graspmatch_plan::approach::{body_corners, deepest_depth};
use graspmatch_plan::index::PointIndex;
use graspmatch_plan::planner::{Reject, rejected};
use graspmatch_plan::scene::{Plane, footprint_axis};
use proptest::prelude::*;

proptest! {
    /// The hull centroid of a convex polygon's corners, with any number of points inside
    /// it bunched anywhere, is the polygon's area centroid by the plain shoelace formula,
    /// and the hull is made of the corners.
    #[test]
    fn the_hull_centre_is_the_polygons_however_its_inside_is_sampled(
        n in 3usize..12,
        half_height in 0.04f32..0.23,
        centre in prop::array::uniform2(-0.5f32..0.5),
        inside in prop::collection::vec((0.0f32..1.0, 0.0f32..1.0, 0.0f32..1.0), 0..300),
    ) {
        use glam::Vec2;
        use graspmatch_plan::hull::{convex_hull, hull_centroid};
        // Corners on an ellipse at evenly spaced angles: a convex polygon.
        let at = Vec2::from(centre);
        let corners: Vec<Vec2> = (0..n)
            .map(|i| {
                let a = std::f32::consts::TAU * i as f32 / n as f32;
                at + Vec2::new(0.15 * a.cos(), half_height * a.sin())
            })
            .collect();
        let mut pts = corners.clone();
        for &(s, t, u) in &inside {
            // A point of the triangle (centre, corner k, corner k+1).
            let k = ((s * n as f32) as usize).min(n - 1);
            let (a, b) = (corners[k], corners[(k + 1) % n]);
            let (t, u) = if t + u > 1.0 { (1.0 - t, 1.0 - u) } else { (t, u) };
            let c: Vec2 = corners.iter().copied().sum::<Vec2>() / n as f32;
            pts.push(c + t * (a - c) + u * (b - c));
        }
        let (mut area2, mut sum) = (0.0f64, glam::DVec2::ZERO);
        for i in 0..n {
            let (p, q) = (corners[i].as_dvec2(), corners[(i + 1) % n].as_dvec2());
            let w = p.perp_dot(q);
            area2 += w;
            sum += w * (p + q);
        }
        let reference = (sum / (3.0 * area2)).as_vec2();
        let got = hull_centroid(&pts).expect("points");
        prop_assert!(got.distance(reference) < 1e-5, "{got} against {reference}");
        let hull = convex_hull(&pts);
        prop_assert!(hull.len() <= n);
        prop_assert!(hull.iter().all(|h| corners.iter().any(|c| c.distance(*h) < 1e-6)));
    }

    /// On a roof ridge of slope `slope`, turned and moved anywhere on the table, pads closing
    /// across the ridge meet the surface at its slope (`|n · closing| = sin slope`), and the
    /// width between them is the roof's at the closing region's lower edge: the plain
    /// geometry of the definitions of `Holding::contact_alignment` and `observed_width`.
    #[test]
    fn the_pads_meet_a_roof_at_its_slope_and_its_width_at_their_lower_edge(
        slope in 15.0f32.to_radians()..60.0f32.to_radians(),
        yaw in 0.0f32..std::f32::consts::TAU,
        shift in prop::array::uniform2(-0.2f32..0.2),
    ) {
        use graspmatch_geometry::Pose;
        use graspmatch_plan::holding::HoldingScene;
        use graspmatch_plan::scene::Segmentation;
        let (top, half) = (0.06f32, 0.025f32);
        let turn = Quat::from_rotation_z(yaw);
        let at = Vec3::new(shift[0], shift[1], 0.0);
        let mut points = Vec::new();
        for i in 0..=25 {
            for j in 0..=50 {
                let y = -half + j as f32 * 0.001;
                let p = Vec3::new(-0.05 + i as f32 * 0.004, y, top - y.abs() * slope.tan());
                points.push(turn * p + at);
            }
        }
        let ids = (0..points.len() as u32).collect();
        let scene = HoldingScene::new(&Segmentation {
            points,
            sensor: Vec3::new(0.0, -1.0, 1.0),
            plane: Some(Plane { normal: Vec3::Z, offset: 0.0 }),
            band_m: 0.003,
            objects: vec![ids],
        });
        let g = Gripper::pr2();
        // Top-down (approach -z), closing across the ridge, centred 5 mm under its top.
        let centre = top - 0.005;
        let down = Quat::from_rotation_y(std::f32::consts::FRAC_PI_2);
        let pose = Pose::from_parts(turn * Vec3::new(0.0, 0.0, centre) + at, turn * down);
        let h = scene.holding(&pose, &g);
        prop_assert!((h.contact_alignment - slope.sin()).abs() < 0.03, "{h:?}");
        let lower = centre - 0.5 * g.finger_length_m;
        let reach = ((top - lower) / slope.tan()).min(half);
        let width = 2.0 * reach / g.max_opening_m;
        prop_assert!((h.observed_width - width).abs() < 0.003 / g.max_opening_m, "{h:?} {width}");
    }

    /// At the deepest depth the lowest corner sits exactly at the clearance: checked by
    /// placing the gripper and measuring every corner.
    #[test]
    fn deepest_depth_puts_the_lowest_corner_at_the_clearance(
        yaw in 0.0f32..std::f32::consts::TAU,
        tilt in 0.0f32..1.2,
        roll in 0.0f32..std::f32::consts::TAU,
        height in 0.0f32..0.1,
        clearance in 0.0f32..0.01,
    ) {
        let plane = Plane { normal: Vec3::Z, offset: 0.0 };
        let x = (Quat::from_rotation_z(yaw) * Quat::from_rotation_y(tilt) * -Vec3::Z).normalize();
        let y = Quat::from_axis_angle(x, roll) * x.any_orthonormal_vector();
        let corners = body_corners(&Gripper::pr2());
        let p = Vec3::new(0.02, -0.01, height);
        let d = deepest_depth(p, x, y, &plane, &corners, clearance);
        let pose = gripper_pose(p + x * d, x, y);
        let lowest = corners.iter().map(|&c| pose.transform_point(c).z).fold(f32::INFINITY, f32::min);
        prop_assert!((lowest - clearance).abs() < 1e-4, "lowest {lowest}");
    }

    /// The footprint axis of a rotated rectangle of points is its long side, to the
    /// search's 3° step.
    #[test]
    fn the_footprint_axis_is_a_rectangles_long_side(
        angle in 0.0f32..std::f32::consts::PI,
        long in 0.04f32..0.2,
        ratio in 0.2f32..0.8,
    ) {
        let plane = Plane { normal: Vec3::Z, offset: 0.0 };
        let short = long * ratio;
        let (s, c) = angle.sin_cos();
        let mut pts = Vec::new();
        for i in 0..=20 {
            for j in 0..=10 {
                let (u, v) = (long * (i as f32 / 20.0 - 0.5), short * (j as f32 / 10.0 - 0.5));
                pts.push(Vec3::new(c * u - s * v, s * u + c * v, 0.02));
            }
        }
        let a = footprint_axis(&pts, &plane);
        let truth = Vec3::new(c, s, 0.0);
        prop_assert!(a.dot(truth).abs() > 2.5f32.to_radians().cos(), "{a:?} vs {truth:?}");
    }

    /// The point test of a pose, which skips the index's buckets that cannot reach a
    /// gripper box, judges every pose as the plain definition does over every point: a
    /// point more than 2 mm inside a finger or the palm, or in the closing region or a pad's
    /// outer 2 mm within the pad margin of a pad, rejects it; else too few points in the
    /// closing region do; else a point of the unseen side's shape prior within its
    /// clearance of a finger or the palm does.
    #[test]
    fn the_point_test_equals_its_definition_over_every_point(
        // Sparse clouds too, so that the prior's test is reached often.
        cloud in prop_oneof![
            prop::collection::vec(prop::array::uniform3(-0.1f32..0.1), 0..8),
            prop::collection::vec(prop::array::uniform3(-0.1f32..0.1), 0..400),
        ],
        yaw in 0.0f32..std::f32::consts::TAU,
        tilt in 0.0f32..3.0,
        roll in 0.0f32..std::f32::consts::TAU,
        centre in prop::array::uniform3(-0.03f32..0.03),
        min_closing in prop_oneof![Just(0usize), 0usize..12],
        pad_margin_m in 0.0f32..0.006,
        cell in prop_oneof![Just(0.02f32), 0.005f32..0.05],
        prior in prop::option::of((
            prop::collection::vec(prop::array::uniform3(-0.1f32..0.1), 0..200),
            0.0f32..0.008,
            // Gripper-frame points about the pads' inner faces (signed across them).
            prop::collection::vec((-0.025f32..0.025, 0.0335f32..0.0435, -0.012f32..0.012, any::<bool>()), 0..4),
        )),
    ) {
        let gripper = Gripper::pr2();
        let points: Vec<Vec3> = cloud.iter().map(|&p| Vec3::from(p)).collect();
        let index = PointIndex::new(&points, cell);
        let corners = body_corners(&gripper);
        let x = (Quat::from_rotation_z(yaw) * Quat::from_rotation_y(tilt) * -Vec3::Z).normalize();
        let y = Quat::from_axis_angle(x, roll) * x.any_orthonormal_vector();
        let pose = gripper_pose(Vec3::from(centre), x, y);
        let prior_points: Vec<Vec3> = prior
            .as_ref()
            .map(|(pts, _, at_pads)| {
                let near = at_pads.iter().map(|&(a, b, c, side)| {
                    pose.transform_point(Vec3::new(a, if side { b } else { -b }, c))
                });
                pts.iter().map(|&p| Vec3::from(p)).chain(near).collect()
            })
            .unwrap_or_default();
        let prior_index = PointIndex::new(&prior_points, cell);
        let test = PointTest {
            points: &points,
            index: &index,
            plane: None,
            gripper: &gripper,
            corners: &corners,
            min_closing,
            clearance_m: 0.0,
            pad_margin_m,
            unseen: prior.as_ref().map(|&(_, m, _)| (&prior_points[..], &prior_index, m)),
        };
        // The definition, point by point.
        let boxes = gripper.boxes();
        let within = |b: &graspmatch_core::Aabb, p: Vec3| {
            (0..3).all(|a| p[a] > b.min[a] + 0.002 && p[a] < b.max[a] - 0.002)
        };
        let mut hit = false;
        let mut inside = 0;
        for &w in &points {
            let p = pose.inverse_transform_point(w);
            if within(&boxes.fingers[0], p) || within(&boxes.fingers[1], p) || within(&boxes.palm, p) {
                hit = true;
            } else {
                // The closing region, and the pads' 2 mm layers the line above lets pass.
                let r = boxes.closing_region;
                let in_xz = [0, 2].iter().all(|&a| p[a] >= r.min[a] && p[a] <= r.max[a]);
                let at_pads = in_xz && p.y.abs() <= r.max[1] + 0.002;
                hit |= at_pads && p.y.abs() > r.max[1] - pad_margin_m;
                inside += usize::from(r.contains(p.to_array()));
            }
        }
        // A prior point within the clearance of a finger or the palm.
        let near_prior = prior.as_ref().is_some_and(|&(_, m, _)| {
            let clear = [boxes.fingers[0], boxes.fingers[1], boxes.palm].map(|b| b.grown(m));
            prior_points.iter().any(|&w| {
                let p = pose.inverse_transform_point(w).to_array();
                clear.iter().any(|b| b.contains(p))
            })
        });
        let want = if hit {
            Some(Reject::HitsPoints)
        } else if inside < min_closing {
            Some(Reject::Empty)
        } else if near_prior {
            Some(Reject::Hidden)
        } else {
            None
        };
        prop_assert_eq!(rejected(&test, &pose), want);
    }
}

/// A small synthetic database and queries for the ranking's property test.
fn ranking_fixture() -> &'static (graspmatch_core::GridDatabase, Vec<graspmatch_core::Pyramid>) {
    static FIXTURE: std::sync::OnceLock<(
        graspmatch_core::GridDatabase,
        Vec<graspmatch_core::Pyramid>,
    )> = std::sync::OnceLock::new();
    FIXTURE.get_or_init(|| {
        use graspmatch_core::synth::{database_pyramids, query_pyramids};
        let spec = graspmatch_core::GridSpec::zhang2011();
        let gripper = Gripper::pr2();
        let mut db = graspmatch_core::GridDatabase::new(spec.clone());
        for (p, label) in database_pyramids(&spec, &gripper, 400, 7) {
            db.push(&p, label).expect("push");
        }
        (db, query_pyramids(&spec, &gripper, 48, 8))
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]
    /// Matching only the candidates whose bound can reach the returned grasps returns the
    /// same grasps, in the same order, with the same evaluations, and refuses the same
    /// objects with the same best scores, as matching every candidate (the plain path).
    #[test]
    fn matching_what_can_rank_returns_what_matching_all_does(
        preset in 0usize..3,
        score in 0usize..3,
        weights in prop::collection::vec(-6.0f64..6.0, 7),
        bias in -4.0f64..4.0,
        top_k in 1usize..12,
        min_score in prop_oneof![Just(0.0f64), 0.0f64..0.9],
        cands in prop::collection::vec(
            (0usize..3, 0.0f32..0.1, 0.0f32..1.0, 0u8..4, 0u8..4, 0u8..3, 0.0f32..1.0), 48),
    ) {
        use graspmatch_core::{Baseline, Calibration, Feature, MatchConfig, Matcher};
        use graspmatch_plan::holding::Holding;
        use graspmatch_plan::planner::{PlanParams, PlanScore};
        use graspmatch_plan::ranking::{match_all, match_bounded, select};
        let (db, queries) = ranking_fixture();
        let gripper = Gripper::pr2();
        let config = [MatchConfig::zhang2011(), MatchConfig::relaxed(), MatchConfig::relaxed_symmetric()][preset].clone();
        let matcher = Matcher::new(db.view(), config, &gripper).expect("matcher");
        let params = PlanParams {
            top_k,
            min_score,
            score: [PlanScore::Matching, PlanScore::Hybrid, PlanScore::Probability][score],
            calibration: Some(Calibration {
                features: vec![Feature::Matching, Feature::Baseline, Feature::KnownFraction,
                    Feature::LeverArm, Feature::ClosingUp, Feature::ContactAlignment,
                    Feature::ObservedWidth],
                weights,
                bias,
                fitted_on: 0,
                screen: None,
                selected: None,
            }),
            ..PlanParams::default()
        };
        // Candidates on a 5 mm lattice in a few orientations, so that some are duplicates.
        let objects: Vec<usize> = cands.iter().map(|c| c.0).collect();
        let holdings: Vec<Holding> = cands.iter().map(|c| Holding {
            lever_arm_m: c.1, object_height_m: 0.05, object_length_m: 0.1, closing_up: c.2,
            contact_alignment: c.6, observed_width: 1.0 - c.2,
        }).collect();
        let poses: Vec<graspmatch_geometry::Pose> = cands.iter().map(|c| {
            let centre = Vec3::new(f32::from(c.3) * 0.005, f32::from(c.4) * 0.005, 0.0);
            gripper_pose(centre, -Vec3::Z, Quat::from_rotation_z(f32::from(c.5) * 0.4) * Vec3::X)
        }).collect();
        let baseline = Baseline::new(db.spec(), &gripper);
        let base: Vec<f64> = queries.iter().map(|q| baseline.score(q.finest())).collect();
        let all = match_all(&matcher, queries, &base, &holdings, &params).expect("all");
        let bounded =
            match_bounded(&matcher, queries, &objects, &base, &holdings, &poses, &params)
                .expect("bounded");
        prop_assert!(bounded.len() <= queries.len());
        let picks = |r: &[graspmatch_plan::ranking::Ranked]| -> Vec<(usize, f64, graspmatch_core::Evaluation)> {
            select(r, &poses, &params).into_iter()
                .map(|at| (r[at].index, r[at].value, r[at].evaluation.clone()))
                .collect()
        };
        prop_assert_eq!(picks(&bounded), picks(&all));
        let best = |r: &[graspmatch_plan::ranking::Ranked]| -> Vec<Option<f64>> {
            (0..3).map(|o| {
                let b = r.iter().filter(|x| objects[x.index] == o).map(|x| x.value).fold(f64::NEG_INFINITY, f64::max);
                (b.is_finite() && b < min_score).then_some(b)
            }).collect()
        };
        prop_assert_eq!(best(&bounded), best(&all));
    }
}
