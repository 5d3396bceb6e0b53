//! `graspmatch demo`: the whole method on generated household shapes, from nothing to a
//! report: a database built with both label kinds, the paper's experiments with the
//! paper's and the recommended parameters, the metric against physics, and the new-object
//! benchmark.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};

use glam::Vec3;
use graspmatch_core::{Gripper, MatchMode};
use graspmatch_db::Database;
use graspmatch_geometry::Mesh;
use graspmatch_geometry::dataset::DatasetParams;
use graspmatch_physics::PhysicsParams;
use graspmatch_pipeline::{BuildReport, BuildRequest, Labels, PipelineError, Progress};
use graspmatch_sensor::simulate::NoiseModel;

use super::benchmark::{SceneRequest, benchmark_scenes};
use super::label_report::{LabelReport, labels};
use super::objects::{Held, meshes_for};
use super::paper::{IdealRequest, SingleViewRequest, ideal, single_view};
use super::{MatchSetting, out_dir};
use crate::experiments::{ExperimentError, Protocol};
use crate::generalisation::{GeneralisationParams, Outcome};
use crate::report::{Report, write_reports};

/// Household shapes the demo generates (full sizes in metres): boxes, cans, a ball, a
/// bottle with a neck, a jar and a brick.
pub fn household_shapes() -> Vec<(&'static str, Mesh)> {
    let bx = |x: f32, y: f32, z: f32| Mesh::cuboid(Vec3::new(0.5 * x, 0.5 * y, 0.5 * z));
    let cyl = |r: f32, h: f32| Mesh::cylinder(r, h, 48);
    let bottle = {
        let body = cyl(0.032, 0.16);
        let neck = cyl(0.014, 0.06).translated(Vec3::new(0.0, 0.0, 0.11));
        let base = body.vertices.len() as u32;
        let mut m = body;
        m.vertices.extend(&neck.vertices);
        m.triangles
            .extend(neck.triangles.iter().map(|t| t.map(|i| i + base)));
        m
    };
    vec![
        ("tea_box", bx(0.065, 0.13, 0.07)),
        ("juice_box", bx(0.05, 0.09, 0.15)),
        ("soup_can", cyl(0.033, 0.10)),
        ("soda_can", cyl(0.033, 0.122)),
        ("ball", Mesh::sphere(0.036, 3)),
        ("bottle", bottle),
        ("jar", cyl(0.042, 0.09)),
        ("brick", bx(0.04, 0.09, 0.18)),
    ]
}

/// What the demo runs.
#[derive(Debug, Clone)]
pub struct DemoRequest {
    /// Where everything goes: `objects/`, `demo.gmdb`, `test-objects/`, the reports.
    pub out_dir: PathBuf,
    /// Seed of the grasps, views and trials.
    pub seed: u64,
    /// A smaller run of every step (a third of the grasps, one physics trial each, one view
    /// an object, four new objects): the whole pipeline in a fraction of the time, for a
    /// smoke test. Its figures are not the demo's.
    pub quick: bool,
}

/// What the demo made and measured.
#[derive(Debug, Clone)]
pub struct DemoReport {
    /// The database's build.
    pub build: BuildReport,
    /// The database written.
    pub db: PathBuf,
    /// The paper's experiments (ideal grids both protocols, single view), with the paper's
    /// and then the recommended parameters.
    pub reports: Vec<Report>,
    /// The metric against the physics trials.
    pub labels: LabelReport,
    /// The new-object benchmark.
    pub generalisation: Outcome,
}

/// The demo's new objects: one generated object of each family.
const TEST_OBJECTS: u64 = 13;
/// The quick demo's new objects: the first four families.
const QUICK_TEST_OBJECTS: u64 = 4;

/// The database's grasps: the builder's defaults, or about a third of them when `quick`.
fn dataset(quick: bool) -> DatasetParams {
    let full = DatasetParams::default();
    if quick {
        DatasetParams {
            good_per_object: 20,
            bad_per_object: 27,
            colliding_per_object: 4,
            max_candidates: 1500,
            ..full
        }
    } else {
        full
    }
}

/// Runs the demo into `req.out_dir` (progress and its steps through `progress`; stops,
/// with an error, when `stop` is raised).
pub fn demo(
    req: &DemoRequest,
    progress: &dyn Progress,
    stop: &AtomicBool,
) -> Result<DemoReport, ExperimentError> {
    let dir = &req.out_dir;
    let check = || {
        if stop.load(Ordering::Relaxed) {
            Err(ExperimentError::Pipeline(PipelineError::Interrupted(
                "interrupted: the demo stopped".into(),
            )))
        } else {
            Ok(())
        }
    };
    let mut physics = PhysicsParams::default();
    if req.quick {
        physics.trial.trials = 1;
    }
    let (views, per_class, test_objects) = if req.quick {
        (1, 4, QUICK_TEST_OBJECTS)
    } else {
        (3, 8, TEST_OBJECTS)
    };
    let objects = dir.join("objects");
    out_dir(&objects)?;
    progress.note(&format!(
        "demo: generating {} household shapes in {}",
        household_shapes().len(),
        objects.display()
    ));
    for (name, mesh) in household_shapes() {
        mesh.write_stl(&objects.join(format!("{name}.stl")))?;
    }
    let db_path = dir.join("demo.gmdb");
    progress.note(&format!(
        "demo: building the database {}",
        db_path.display()
    ));
    let build = graspmatch_pipeline::build_database(
        &BuildRequest {
            files: graspmatch_pipeline::build::collect_meshes(std::slice::from_ref(&objects))?,
            out: db_path.clone(),
            gripper: Gripper::pr2(),
            config: graspmatch_pipeline::settings::preset(graspmatch_core::DEFAULT_PRESET)?,
            dataset: dataset(req.quick),
            labels: Labels::Both,
            physics: Some(physics),
            scale: 1.0,
            seed: req.seed,
            score: None,
            shard: None,
        },
        progress,
        stop,
    )?;
    let db = Database::open(&db_path)?;
    let meshes = meshes_for(&db, std::slice::from_ref(&objects), 1.0)?;
    let mut reports = Vec::new();
    for preset in ["zhang2011", "relaxed-symmetric"] {
        let setting = MatchSetting {
            config: Some(graspmatch_pipeline::settings::preset(preset)?),
            tag: if preset == "zhang2011" {
                String::new()
            } else {
                preset.to_string()
            },
            ..MatchSetting::default()
        };
        check()?;
        progress.note(&format!(
            "demo: experiment ideal (both protocols), parameters {preset}"
        ));
        reports.extend(ideal(&IdealRequest {
            db: db_path.clone(),
            queries: None,
            protocols: vec![Protocol::LeaveOneGraspOut, Protocol::LeaveOneObjectOut],
            mode: MatchMode::Pruned,
            stride: 1,
            setting: setting.clone(),
            out_dir: dir.clone(),
        })?);
        check()?;
        progress.note(&format!(
            "demo: experiment single-view ({views} scans an object), parameters {preset}"
        ));
        reports.push(single_view(
            &db,
            &meshes,
            &SingleViewRequest {
                views,
                per_class,
                noise: NoiseModel::kinect(),
                seed: req.seed,
                protocol: Protocol::LeaveOneObjectOut,
                setting,
                out_dir: dir.clone(),
            },
        )?);
    }
    check()?;
    progress.note("demo: experiment labels (quality metric against physics trials)");
    let label_report = labels(&db_path, dir)?;
    // Real use: objects the database never held (one generated object of each family),
    // one noisy view each, grasps from the planner, perturbed and random, physics as truth.
    check()?;
    let test = dir.join("test-objects");
    progress.note(&format!(
        "demo: experiment generalisation ({test_objects} new objects, one view each, physics trials)"
    ));
    graspmatch_geometry::generate::write_set(
        &test,
        req.seed.wrapping_add(1),
        0,
        test_objects,
        &|| {},
        stop,
    )?;
    let scenes = SceneRequest {
        params: GeneralisationParams {
            views: 1,
            planner: if req.quick { 8 } else { 24 },
            perturbed: if req.quick { 4 } else { 8 },
            random: if req.quick { 4 } else { 8 },
            noise: NoiseModel::kinect(),
            seed: req.seed,
            object_counts: Vec::new(),
        },
        ..SceneRequest::default()
    };
    let outcome = benchmark_scenes(&db, &[test], Held::MustBeNew, &scenes, None, None, progress)?;
    crate::generalisation::write_report(dir, &outcome)?;
    write_reports(
        dir,
        "summary",
        &reports,
        &format!(
            "The objects are generated shapes (`objects/`); the database is `demo.gmdb`, built with `--labels both`.\n\n{}",
            label_report
                .markdown
                .replace("# The quality metric", "## The quality metric")
        ),
    )
    .map_err(ExperimentError::io(dir))?;
    Ok(DemoReport {
        build,
        db: db_path,
        reports,
        labels: label_report,
        generalisation: outcome,
    })
}
