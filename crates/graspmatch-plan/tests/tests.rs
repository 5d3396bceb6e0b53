//! Planning end to end on simulated scenes of generated objects.

use std::sync::atomic::AtomicBool;

use glam::Vec3;
use graspmatch_core::{GridDatabase, GridSpec, Gripper, MatchConfig, Matcher, hybrid_score};
use graspmatch_geometry::Mesh;
use graspmatch_geometry::dataset::{DatasetParams, build_object};
use graspmatch_geometry::quality::{QualityParams, evaluate_robust};
use graspmatch_geometry::stable::stable_poses;
use graspmatch_plan::scene::{clusters, fit_plane};
use graspmatch_plan::{PlanParams, PlanScore, plan};
use graspmatch_sensor::simulate::{NoiseModel, SimScene};
use graspmatch_sensor::{Intrinsics, Observations, View, look_at};

fn shapes() -> Vec<Mesh> {
    vec![
        Mesh::cuboid(Vec3::new(0.025, 0.04, 0.06)),
        Mesh::cylinder(0.03, 0.11, 40),
        Mesh::cuboid(Vec3::new(0.02, 0.05, 0.035)),
    ]
}

fn database(spec: &GridSpec) -> GridDatabase {
    database_of(&shapes(), spec)
}

fn database_of(meshes: &[Mesh], spec: &GridSpec) -> GridDatabase {
    let params = DatasetParams {
        good_per_object: 25,
        bad_per_object: 27,
        colliding_per_object: 4,
        max_candidates: 800,
        ..DatasetParams::default()
    };
    let mut db = GridDatabase::new(spec.clone());
    for (i, m) in meshes.iter().enumerate() {
        let d = build_object(
            m,
            &Gripper::pr2(),
            spec,
            &params,
            i as u64,
            &AtomicBool::new(false),
        )
        .expect("build");
        for s in &d.samples {
            db.push(&s.pyramid, if s.quality.is_good() { 1.0 } else { 0.0 })
                .expect("push");
        }
    }
    db
}

/// The shapes resting on the table in their most probable pose, side by side.
/// The first two shapes of [`scene`] on a table, seen once by a noisy camera.
fn two_objects_seen_once() -> Observations {
    let objects = scene(&[0, 1]);
    let cam = look_at(Vec3::new(0.6, -0.2, 0.5), Vec3::new(0.0, 0.0, 0.04));
    let sim = SimScene::new(&objects, Some(0.0)).expect("sim");
    Observations::new(vec![View::Depth {
        image: sim.render(&Intrinsics::vga(), &cam, &NoiseModel::kinect(), 3),
        world_from_camera: cam,
    }])
    .expect("obs")
}

fn scene(order: &[usize]) -> Vec<Mesh> {
    let mut y = -0.12;
    order
        .iter()
        .map(|&i| {
            let m = &shapes()[i];
            let p = stable_poses(m, 1, 0.0).expect("pose")[0].table_from_object;
            let placed = m.transformed(|v| p.transform_point(v));
            let (lo, hi) = placed.bounds();
            let out = placed.translated(Vec3::new(-0.5 * (lo.x + hi.x), y - lo.y, 0.0));
            y += hi.y - lo.y + 0.06;
            out
        })
        .collect()
}

#[test]
fn segmentation_finds_the_table_and_each_object() {
    let objects = scene(&[0, 1, 2]);
    let sim = SimScene::new(&objects, Some(0.0)).expect("sim");
    let cam = look_at(Vec3::new(0.6, -0.2, 0.5), Vec3::new(0.0, 0.0, 0.04));
    let img = sim.render(&Intrinsics::vga(), &cam, &NoiseModel::kinect(), 2);
    let obs = Observations::new(vec![View::Depth {
        image: img,
        world_from_camera: cam,
    }])
    .expect("obs");
    let pts: Vec<Vec3> = obs.points().collect();
    let plane = fit_plane(&pts, cam.translation, 0.008, 300, 1).expect("a plane");
    assert!(
        plane.normal.dot(Vec3::Z) > 0.99 && plane.offset.abs() < 0.005,
        "{plane:?}"
    );
    let above: Vec<u32> = (0..pts.len() as u32)
        .filter(|&i| plane.distance(pts[i as usize]) > 0.008)
        .collect();
    assert_eq!(clusters(&pts, &above, 0.01, 80).len(), 3);
}

#[test]
fn planned_grasps_are_collision_free_and_mostly_good() {
    let spec = GridSpec::zhang2011();
    let db = database(&spec);
    let matcher =
        Matcher::new(db.view(), MatchConfig::relaxed(), &Gripper::pr2()).expect("matcher");
    let (mut good_best, mut scenes) = (0, 0);
    for (k, order) in [[0usize, 1, 2], [2, 0, 1], [1, 2, 0]].iter().enumerate() {
        let objects = scene(order);
        let sim = SimScene::new(&objects, Some(0.0)).expect("sim");
        let eye = [
            Vec3::new(0.6, -0.2, 0.5),
            Vec3::new(0.1, 0.6, 0.55),
            Vec3::new(-0.55, -0.3, 0.45),
        ][k];
        let cam = look_at(eye, Vec3::new(0.0, 0.0, 0.04));
        let img = sim.render(&Intrinsics::vga(), &cam, &NoiseModel::kinect(), k as u64);
        let obs = Observations::new(vec![View::Depth {
            image: img,
            world_from_camera: cam,
        }])
        .expect("obs");
        let params = PlanParams {
            candidates: 150,
            top_k: 5,
            seed: k as u64,
            ..PlanParams::default()
        };
        let result = plan(&obs, &matcher, &Gripper::pr2(), &params).expect("plan");
        assert!(!result.grasps.is_empty());
        for g in &result.grasps {
            assert!(
                !sim.scene().gripper_collides(&Gripper::pr2(), &g.pose),
                "scene {k}: a returned grasp collides with the true meshes"
            );
        }
        // Ranked best first by the default score, the hybrid of matching and baseline.
        assert!(result.grasps.windows(2).all(|w| w[0].score >= w[1].score));
        assert!(
            result.grasps.iter().all(|g| {
                g.score == graspmatch_core::hybrid_score(g.evaluation.score, g.baseline)
            })
        );
        let q = evaluate_robust(
            sim.scene(),
            &Gripper::pr2(),
            &result.grasps[0].pose,
            &QualityParams::default(),
        );
        eprintln!(
            "scene {k}: best grasp score {:.2}, true quality {:.1}",
            result.grasps[0].evaluation.score, q.energy
        );
        scenes += 1;
        good_best += q.is_good() as usize;
    }
    assert!(
        2 * good_best > scenes,
        "the best grasp was good in {good_best} of {scenes} scenes"
    );
}

#[test]
fn hybrid_ranking_orders_by_the_mean_of_both_scores() {
    let spec = GridSpec::zhang2011();
    let db = database(&spec);
    let matcher =
        Matcher::new(db.view(), MatchConfig::relaxed(), &Gripper::pr2()).expect("matcher");
    let objects = scene(&[0, 1, 2]);
    let sim = SimScene::new(&objects, Some(0.0)).expect("sim");
    let cam = look_at(Vec3::new(0.6, -0.2, 0.5), Vec3::new(0.0, 0.0, 0.04));
    let img = sim.render(&Intrinsics::vga(), &cam, &NoiseModel::kinect(), 0);
    let obs = Observations::new(vec![View::Depth {
        image: img,
        world_from_camera: cam,
    }])
    .expect("obs");
    let base = PlanParams {
        candidates: 120,
        top_k: 8,
        ..PlanParams::default()
    };
    let hybrid = plan(
        &obs,
        &matcher,
        &Gripper::pr2(),
        &PlanParams {
            score: PlanScore::Hybrid,
            ..base.clone()
        },
    )
    .expect("plan");
    assert!(!hybrid.grasps.is_empty());
    for g in &hybrid.grasps {
        assert_eq!(g.score, hybrid_score(g.evaluation.score, g.baseline));
        assert!((0.0..=1.0).contains(&g.baseline));
        assert!(!sim.scene().gripper_collides(&Gripper::pr2(), &g.pose));
    }
    assert!(hybrid.grasps.windows(2).all(|w| w[0].score >= w[1].score));
    // The same candidates are scored either way; only the order differs.
    let matching = plan(&obs, &matcher, &Gripper::pr2(), &base).expect("plan");
    assert_eq!(matching.scored, hybrid.scored);
    let best_hybrid = hybrid.grasps[0].score;
    assert!(
        matching.grasps.iter().all(|g| g.score <= 1.0
            && hybrid_score(g.evaluation.score, g.baseline) <= best_hybrid + 1e-12),
        "a grasp ranked by matching has a higher hybrid score than the hybrid ranking's best"
    );
}

#[test]
fn a_ball_a_little_wider_than_the_opening_is_grasped_clear_of_its_unseen_side() {
    // An 8.7 cm ball and the 8.3 cm opening: one view measures it narrower than it is, so
    // grasps that only clear what was seen and its mirror image graze the true ball; the
    // clearance from the unseen side keeps them to its cap, clear of it.
    let spec = GridSpec::zhang2011();
    let db = database(&spec);
    let gripper = Gripper::pr2();
    let matcher = Matcher::new(db.view(), MatchConfig::relaxed(), &gripper).expect("matcher");
    let ball = Mesh::sphere(0.0435, 4).translated(Vec3::new(0.0, 0.0, 0.0435));
    let sim = SimScene::new(std::slice::from_ref(&ball), Some(0.0)).expect("sim");
    let mut grasps = 0;
    for (k, eye) in [Vec3::new(0.5, -0.25, 0.45), Vec3::new(-0.3, 0.45, 0.5)]
        .into_iter()
        .enumerate()
    {
        let obs = view_of(&ball, eye, k as u64);
        for (clearance, want_clear) in [
            (0.0, false),
            (PlanParams::default().unseen_clearance_m, true),
        ] {
            let params = PlanParams {
                candidates: 200,
                top_k: 5,
                unseen_clearance_m: clearance,
                ..PlanParams::default()
            };
            let Ok(result) = plan(&obs, &matcher, &gripper, &params) else {
                continue;
            };
            let touching = result
                .grasps
                .iter()
                .filter(|g| sim.scene().gripper_collides(&gripper, &g.pose))
                .count();
            eprintln!(
                "view {k}, clearance {clearance}: {} grasps, {touching} touching",
                result.grasps.len()
            );
            if want_clear {
                grasps += result.grasps.len();
                assert_eq!(touching, 0, "view {k}: grasps touch the true ball");
            }
        }
    }
    assert!(grasps > 0, "the ball got no grasp from either view");
}

#[test]
fn on_a_ball_about_as_wide_as_the_opening_each_approach_also_goes_as_deep_as_it_clears() {
    // An 8.6 cm ball and the 8.3 cm opening: a pinch of its cap holds the nearer its
    // equator the pads reach, and the fixed depths (10 mm apart) stop short of the deepest
    // one that clears it. With `deepen`, some straight-down candidate over its top reaches
    // deeper than any without, and the grasps returned still clear the true ball.
    let spec = GridSpec::zhang2011();
    let gripper = Gripper::pr2();
    let radius = 0.043;
    let ball = Mesh::sphere(radius, 4).translated(Vec3::new(0.0, 0.0, radius));
    let sim = SimScene::new(std::slice::from_ref(&ball), Some(0.0)).expect("sim");
    let obs = view_of(&ball, Vec3::new(0.5, -0.25, 0.45), 1);
    let tip = Vec3::new(gripper.boxes().closing_region.max[0], 0.0, 0.0);
    let lowest_tip = |deepen: bool| -> f32 {
        let params = PlanParams {
            candidates: 400,
            deepen,
            ..PlanParams::default()
        };
        let c = graspmatch_plan::candidates(&obs, &spec, &gripper, &params).expect("candidates");
        c.grasps
            .iter()
            .filter(|(_, p)| {
                let over = Vec3::new(p.translation.x, p.translation.y, 0.0).length() < 0.01;
                over && p.transform_vector(Vec3::X).z < -0.95
            })
            .map(|(_, p)| p.transform_point(tip).z)
            .fold(f32::INFINITY, f32::min)
    };
    let (with, without) = (lowest_tip(true), lowest_tip(false));
    eprintln!("lowest fingertip over the top: {with} deepened, {without} not");
    assert!(with.is_finite(), "no straight-down candidate over the top");
    assert!(with < without - 0.001, "{with} against {without}");
    let db = database(&spec);
    let matcher = Matcher::new(db.view(), MatchConfig::relaxed(), &gripper).expect("matcher");
    let params = PlanParams {
        candidates: 200,
        top_k: 5,
        ..PlanParams::default()
    };
    let result = plan(&obs, &matcher, &gripper, &params).expect("a grasp of the ball");
    let touching = result
        .grasps
        .iter()
        .filter(|g| sim.scene().gripper_collides(&gripper, &g.pose))
        .count();
    assert_eq!(touching, 0, "grasps touch the true ball");
}

/// One noisy view of `mesh` (world frame) on the table `z = 0`.
fn view_of(mesh: &Mesh, eye: Vec3, seed: u64) -> Observations {
    let sim = SimScene::new(std::slice::from_ref(mesh), Some(0.0)).expect("sim");
    let (lo, hi) = mesh.bounds();
    let cam = look_at(eye, 0.5 * (lo + hi));
    let img = sim.render(&Intrinsics::vga(), &cam, &NoiseModel::kinect(), seed);
    Observations::new(vec![View::Depth {
        image: img,
        world_from_camera: cam,
    }])
    .expect("obs")
}

#[test]
fn a_flat_bar_and_a_small_cube_get_grasps_that_hold_and_a_wide_ball_is_refused() {
    use graspmatch_physics::{ObjectParams, PhysicsObject, TrialParams, run_trial};
    let spec = GridSpec::zhang2011();
    // The database holds small and flat things too (a 2.4 cm cube, a 1 cm plate), none
    // of the test objects' sizes.
    let mut meshes = shapes();
    meshes.push(Mesh::cuboid(Vec3::splat(0.012)));
    meshes.push(Mesh::cuboid(Vec3::new(0.05, 0.02, 0.005)));
    let db = database_of(&meshes, &spec);
    let gripper = Gripper::pr2();
    let matcher = Matcher::new(db.view(), MatchConfig::relaxed(), &gripper).expect("matcher");
    // The default candidate count: the first grasp of a smaller sample is the best of
    // fewer, and 150 put a diagonal pinch of the bar's end first.
    let params = PlanParams {
        top_k: 3,
        ..PlanParams::default()
    };
    // A bar 1.5 cm thick (lower than the fingers are long: only a table-aware depth
    // reaches it) and a 1.5 cm cube, from two sides each.
    for (name, half) in [
        ("bar", Vec3::new(0.06, 0.015, 0.0075)),
        ("cube", Vec3::splat(0.0075)),
    ] {
        let at = graspmatch_geometry::Pose::from_translation(Vec3::new(0.0, 0.0, half.z));
        let body = Mesh::cuboid(half);
        let world = body.translated(Vec3::new(0.0, 0.0, half.z));
        let physical = PhysicsObject::new(&body, &ObjectParams::default())
            .expect("physics")
            .place(at)
            .expect("placed");
        for (k, eye) in [Vec3::new(0.5, -0.25, 0.45), Vec3::new(-0.3, 0.45, 0.5)]
            .into_iter()
            .enumerate()
        {
            let obs = view_of(&world, eye, k as u64);
            let result = plan(&obs, &matcher, &gripper, &params)
                .unwrap_or_else(|e| panic!("{name}, view {k}: {e}"));
            let sim = SimScene::new(std::slice::from_ref(&world), Some(0.0)).expect("sim");
            for g in &result.grasps {
                assert!(
                    !sim.scene().gripper_collides(&gripper, &g.pose),
                    "{name}, view {k}: a returned grasp collides with the true mesh"
                );
            }
            for g in &result.grasps {
                let r = run_trial(&physical, &gripper, &g.pose, &TrialParams::default());
                eprintln!(
                    "{name} {k}: score {:.3} match {:.3} base {:.3} at {:?} x {:?} y {:?}: {:?} {:.3}",
                    g.score,
                    g.evaluation.score,
                    g.baseline,
                    g.pose.translation,
                    g.pose.transform_vector(Vec3::X),
                    g.pose.transform_vector(Vec3::Y),
                    r.outcome,
                    r.closed_width_m
                );
            }
            let r = run_trial(
                &physical,
                &gripper,
                &result.grasps[0].pose,
                &TrialParams::default(),
            );
            assert!(r.outcome.held(), "{name}, view {k}: the first grasp {r:?}");
        }
    }
    // A 12 cm ball: wider than the 8.3 cm opening every way; refused, saying so.
    let ball = Mesh::sphere(0.06, 3).translated(Vec3::new(0.0, 0.0, 0.06));
    let obs = view_of(&ball, Vec3::new(0.5, -0.25, 0.45), 3);
    match plan(&obs, &matcher, &gripper, &params) {
        Err(graspmatch_plan::PlanError::NoGrasp(refusals)) => {
            assert_eq!(refusals.len(), 1);
            assert!(
                matches!(refusals[0].reason, graspmatch_plan::Reason::TooWide { .. }),
                "{:?}",
                refusals[0]
            );
            assert!(
                refusals[0].to_string().contains("too wide"),
                "{}",
                refusals[0]
            );
        }
        other => panic!(
            "the ball was not refused: {:?}",
            other.map(|p| p.grasps.len())
        ),
    }
}

#[test]
fn a_ball_too_wide_to_hold_is_grasped_only_by_its_handle() {
    // A 12 cm ball (refused alone: see above) with a bar 1.5 cm thick standing out of its
    // side, like a mug's handle: searched, as wider than the opening by less than the
    // margin, and only the bar fits between the fingers with travel left.
    let ball = Mesh::sphere(0.06, 3).translated(Vec3::new(0.0, 0.0, 0.06));
    let bar = Mesh::cuboid(Vec3::new(0.03, 0.0075, 0.025)).translated(Vec3::new(0.08, 0.0, 0.06));
    let n = ball.vertices.len() as u32;
    let mut vertices = ball.vertices.clone();
    vertices.extend_from_slice(&bar.vertices);
    let mut triangles = ball.triangles.clone();
    triangles.extend(bar.triangles.iter().map(|t| t.map(|i| i + n)));
    let world = Mesh::new(vertices, triangles).expect("mesh");
    let spec = GridSpec::zhang2011();
    let db = database_of(&shapes(), &spec);
    let gripper = Gripper::pr2();
    let matcher = Matcher::new(db.view(), MatchConfig::relaxed(), &gripper).expect("matcher");
    let obs = view_of(&world, Vec3::new(0.5, -0.35, 0.45), 5);
    // Many returned, so that the ball's grasps would be among them.
    let params = PlanParams {
        top_k: 100,
        ..PlanParams::default()
    };
    let result = plan(&obs, &matcher, &gripper, &params).unwrap_or_else(|e| panic!("refused: {e}"));
    let sim = SimScene::new(std::slice::from_ref(&world), Some(0.0)).expect("sim");
    for g in &result.grasps {
        assert!(
            !sim.scene().gripper_collides(&gripper, &g.pose),
            "{:?}",
            g.pose
        );
        // The grasp centre is at the bar (x from 5 to 11 cm), not on the ball's cap.
        assert!(
            g.pose.translation.x > 0.05,
            "a grasp off the bar: {:?}",
            g.pose
        );
    }
}

#[test]
fn a_calibration_reading_the_nearby_score_plans_by_its_screen_and_the_nearby_score_is_the_mean_over_its_poses()
 {
    use graspmatch_core::calibration::{NEARBY_POSES, NEARBY_SIGMA_M};
    use graspmatch_core::{Calibration, Feature, MatchMode, Pyramid};
    use graspmatch_plan::nearby::{nearby_matching, nearby_poses};
    let spec = GridSpec::zhang2011();
    let db = database(&spec);
    let matcher =
        Matcher::new(db.view(), MatchConfig::relaxed(), &Gripper::pr2()).expect("matcher");
    let obs = two_objects_seen_once();
    let screen = Calibration {
        features: vec![Feature::Matching, Feature::Baseline],
        weights: vec![4.0, 1.0],
        bias: -3.0,
        fitted_on: 0,
        screen: None,
        selected: None,
    };
    let full = Calibration {
        features: vec![
            Feature::Matching,
            Feature::Baseline,
            Feature::NearbyMatching,
        ],
        weights: vec![0.5, 1.0, 6.0],
        bias: -4.0,
        fitted_on: 0,
        screen: Some(Box::new(screen.clone())),
        selected: None,
    };
    let params = |c: &Calibration| PlanParams {
        candidates: 120,
        top_k: 6,
        score: PlanScore::Probability,
        calibration: Some(c.clone()),
        ..PlanParams::default()
    };
    let screened = plan(&obs, &matcher, &Gripper::pr2(), &params(&screen)).expect("plan");
    let full_plan = plan(&obs, &matcher, &Gripper::pr2(), &params(&full)).expect("plan");
    assert!(!screened.grasps.is_empty());
    let key = |p: &graspmatch_plan::Plan| -> Vec<([f32; 3], f64)> {
        p.grasps
            .iter()
            .map(|g| (g.pose.translation.to_array(), g.score))
            .collect()
    };
    assert_eq!(key(&screened), key(&full_plan));
    for g in &screened.grasps {
        let n = nearby_matching(&obs, &matcher, &g.pose, 0..0).expect("nearby");
        // The plain reference: each nearby pose's grid matched on its own, then averaged.
        let poses = nearby_poses(&g.pose);
        assert_eq!(poses.len(), NEARBY_POSES);
        assert_eq!(poses, nearby_poses(&g.pose), "deterministic in the pose");
        assert!(poses.iter().all(|p| *p != g.pose
            && p.translation.distance(g.pose.translation) < 6.0 * NEARBY_SIGMA_M * 3f32.sqrt()));
        let mean = poses
            .iter()
            .map(|p| {
                let q = Pyramid::from_finest(&spec, obs.extract(p, &spec)).expect("pyramid");
                matcher
                    .evaluate_with(&q, MatchMode::Pruned)
                    .expect("match")
                    .score
            })
            .sum::<f64>()
            / poses.len() as f64;
        assert!((n - mean).abs() < 1e-12, "{n} vs {mean}");
        assert!((0.0..=1.0).contains(&n));
    }
}

#[test]
fn a_selection_map_changes_the_reported_scores_and_the_least_score_not_the_ranking() {
    use graspmatch_core::{Calibration, Feature, SelectionMap};
    let spec = GridSpec::zhang2011();
    let db = database(&spec);
    let matcher =
        Matcher::new(db.view(), MatchConfig::relaxed(), &Gripper::pr2()).expect("matcher");
    let obs = two_objects_seen_once();
    let model = Calibration {
        features: vec![Feature::Matching, Feature::Baseline],
        weights: vec![4.0, 1.0],
        bias: -2.0,
        fitted_on: 0,
        screen: None,
        selected: None,
    };
    // Below 0.98 (logit 4), it pulls a probability down, as an optimistic one is.
    let map = SelectionMap {
        bias: -4.0,
        slope: 2.0,
        fitted_on: 50,
    };
    let mapped = Calibration {
        selected: Some(map),
        ..model.clone()
    };
    let params = |c: &Calibration, min_score: f64| PlanParams {
        candidates: 120,
        top_k: 6,
        score: PlanScore::Probability,
        calibration: Some(c.clone()),
        min_score,
        ..PlanParams::default()
    };
    let plain = plan(&obs, &matcher, &Gripper::pr2(), &params(&model, 0.0)).expect("plan");
    let through = plan(&obs, &matcher, &Gripper::pr2(), &params(&mapped, 0.0)).expect("plan");
    assert!(plain.grasps.len() >= 3);
    assert_eq!(plain.grasps.len(), through.grasps.len());
    for (a, b) in plain.grasps.iter().zip(&through.grasps) {
        assert_eq!(a.pose, b.pose);
        assert!((map.apply(a.score) - b.score).abs() < 1e-12);
        assert!(b.score < a.score, "{} against {}", b.score, a.score);
    }
    // A least score between the mapped scores of the second and third grasps keeps two,
    // and keeps them on the mapped scale.
    let least = 0.5 * (through.grasps[1].score + through.grasps[2].score);
    let kept = plan(&obs, &matcher, &Gripper::pr2(), &params(&mapped, least)).expect("plan");
    assert_eq!(kept.grasps.len(), 2);
    assert!(kept.grasps.iter().all(|g| g.score >= least));
    // Above every mapped score, the object is refused and the refusal says the mapped best.
    let best = through.grasps[0].score;
    match plan(
        &obs,
        &matcher,
        &Gripper::pr2(),
        &params(&mapped, best + 1e-3),
    ) {
        Err(graspmatch_plan::PlanError::NoGrasp(refusals)) => {
            let said = refusals
                .iter()
                .map(|r| r.to_string())
                .collect::<Vec<_>>()
                .join("; ");
            assert!(said.contains(&format!("{best:.2}")), "{said}");
        }
        other => panic!("expected a refusal, got {other:?}"),
    }
}

#[test]
fn candidates_close_centred_on_the_part_between_the_fingers() {
    // A standing can, seen once: every chord of it along a horizontal closing axis is
    // centred on its axis, so a centred candidate's centre lies on the vertical plane
    // through the axis across the closing direction. Placed through sampled surface points
    // as they are, most would not be.
    let spec = GridSpec::zhang2011();
    let gripper = Gripper::pr2();
    let (radius, centre) = (0.025, Vec3::new(0.01, -0.02, 0.0));
    let can = Mesh::cylinder(radius, 0.1, 48).translated(centre);
    let obs = view_of(&can, Vec3::new(0.45, -0.3, 0.45), 3);
    let offsets = |centre_on: bool| -> Vec<f32> {
        let params = PlanParams {
            candidates: 150,
            centre: centre_on,
            ..PlanParams::default()
        };
        let c = graspmatch_plan::candidates(&obs, &spec, &gripper, &params).expect("candidates");
        c.grasps
            .iter()
            .filter_map(|(_, pose)| {
                let y = pose.transform_vector(Vec3::Y);
                (y.z.abs() < 0.1).then(|| {
                    let y = Vec3::new(y.x, y.y, 0.0).normalize();
                    let d = pose.translation - centre;
                    Vec3::new(d.x, d.y, 0.0).dot(y).abs()
                })
            })
            .collect()
    };
    let share_centred =
        |o: &[f32]| o.iter().filter(|&&e| e < 0.003).count() as f32 / o.len() as f32;
    let (on, off) = (offsets(true), offsets(false));
    assert!(
        on.len() > 20 && off.len() > 20,
        "{} and {}",
        on.len(),
        off.len()
    );
    eprintln!(
        "within 3 mm of the axis: {:.2} centred, {:.2} as sampled",
        share_centred(&on),
        share_centred(&off)
    );
    assert!(share_centred(&on) > 0.9, "{:?}", on);
    assert!(share_centred(&off) < 0.6, "{:?}", off);
}

#[test]
fn a_box_wider_than_the_opening_both_ways_gets_no_level_pinch_across_its_corners() {
    use graspmatch_plan::candidates;
    let spec = GridSpec::zhang2011();
    let gripper = Gripper::pr2();
    // 9.4 x 12 x 3.5 cm, lying flat: wider than the 8.3 cm opening across both sides, too
    // low for a finger under it. A level pinch closes on it only across a corner, at 45°
    // or so to both sides, and squeezes the corner out.
    let half = Vec3::new(0.047, 0.06, 0.0175);
    let world = Mesh::cuboid(half).translated(Vec3::new(0.0, 0.0, half.z));
    let obs = view_of(&world, Vec3::new(0.5, -0.25, 0.45), 5);
    let level = |pose: &graspmatch_geometry::Pose| (pose.rotation * Vec3::Y).z.abs() <= 0.2;
    let all = candidates(&obs, &spec, &gripper, &PlanParams::default()).expect("pinches");
    let corner: Vec<_> = all.grasps.iter().filter(|(_, p)| level(p)).collect();
    assert!(corner.len() > 50, "{} level pinches", corner.len());
    for (_, pose) in &corner {
        let y = pose.rotation * Vec3::Y;
        // Slanted to both sides of the box: neither along x nor along y.
        assert!(y.x.abs().min(y.y.abs()) > 0.3, "closing {y:?}");
    }
    // The outline test (off by default) drops every one of them, and counts them.
    let strict = PlanParams {
        max_exit_angle_rad: Some(std::f32::consts::FRAC_PI_4),
        ..PlanParams::default()
    };
    let kept = candidates(&obs, &spec, &gripper, &strict).expect("others");
    assert!(!kept.grasps.iter().any(|(_, p)| level(p)));
    let slanted: usize = kept.tallies.iter().map(|t| t.slanted).sum();
    assert_eq!(slanted, corner.len());
}
