//! `graspmatch plan`: candidate grasps from a scene, scored, best first.

use anyhow::{Context, bail};
use graspmatch_db::Database;
use graspmatch_plan::{PlanError, PlanParams, plan};
use graspmatch_render::{RenderOptions, render_grid, side_by_side, write_png};
use graspmatch_sensor::PoseJson;

use crate::cli::PlanArgs;
use crate::grasps_io::{GraspRecord, GraspsFile, write_json_out};

/// `plan` found no grasp on any of this many objects (exit status 3; the reasons are
/// already on standard error).
#[derive(Debug)]
pub struct NoGrasp(pub usize);

impl std::fmt::Display for NoGrasp {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "no grasp found on any of the {} objects", self.0)
    }
}

impl std::error::Error for NoGrasp {}

/// The planning parameters `plan` uses on `db`: its defaults, with the score the database
/// calls for (or `score`) and its calibration.
pub fn plan_params(
    db: &Database,
    score: Option<crate::cli::ScoreArg>,
    candidates: usize,
    top: usize,
) -> anyhow::Result<PlanParams> {
    let kind = graspmatch_pipeline::settings::plan_score_for_db(score.map(Into::into), db)?;
    Ok(graspmatch_pipeline::plan_params(db, kind, candidates, top)?)
}

/// Runs `plan`.
pub fn run(args: PlanArgs) -> anyhow::Result<()> {
    let mut inputs = args.sensor.files();
    inputs.extend(args.db.clone());
    inputs.extend(args.source.params.clone());
    crate::sensor_args::refuse_outputs_over_inputs(
        &[
            args.out.as_deref(),
            args.scene_png.as_deref(),
            args.explain_png.as_deref(),
        ],
        &inputs,
    )?;
    let db = Database::open(&crate::db_cmd::resolve_db(args.db.as_deref())?)?;
    if let Some(problem) = db.index_problem() {
        tracing::warn!("{problem}; matching without the index (same results, slower)");
    }
    let matcher = crate::evaluate::open_matcher(&db, &args.source, args.match_labels.set(), None)?;
    let gripper = db.metadata().gripper.clone();
    let obs = args.sensor.load()?;
    if args.top == 0 || args.candidates == 0 {
        bail!("--top and --candidates must be at least 1");
    }
    let region = args.region.map(|r| r.0);
    let base = plan_params(&db, args.score, args.candidates, args.top)?;
    let min_score = args.min_score.unwrap_or(base.min_score);
    if !(0.0..=1.0).contains(&min_score) {
        bail!("--min-score must be in [0, 1], got {min_score}");
    }
    let params = PlanParams {
        region,
        cluster: args.cluster,
        seed: args.seed,
        min_score,
        ..base
    };
    let result = match plan(&obs, &matcher, &gripper, &params) {
        Ok(r) => r,
        Err(PlanError::NoGrasp(refusals)) => {
            for r in &refusals {
                eprintln!("graspmatch plan: {r}");
            }
            if args.write_empty {
                write_json_out(
                    args.out.as_deref(),
                    &GraspsFile {
                        frame: "world".into(),
                        grasps: Vec::new(),
                    },
                )?;
            }
            return Err(NoGrasp(refusals.len()).into());
        }
        Err(e) => return Err(e.into()),
    };
    for r in &result.refusals {
        eprintln!("graspmatch plan: {r}");
    }
    if let Some(png) = &args.scene_png {
        scene_png(&obs, &result.grasps, &gripper, png)?;
    }
    let t = result.timings;
    let matched = if result.matched < result.scored {
        format!(
            "{} candidates ranked, {} of them matched (the others' bounds are below the grasps returned)",
            result.scored, result.matched
        )
    } else {
        format!("{} candidates matched", result.matched)
    };
    eprintln!(
        "graspmatch plan: {} objects, {matched}; segmentation {:.0} ms, sampling {:.0} ms, extraction {:.0} ms, matching {:.0} ms",
        result.clusters.len(),
        t.segmentation.as_secs_f64() * 1e3,
        t.sampling.as_secs_f64() * 1e3,
        t.extraction.as_secs_f64() * 1e3,
        t.matching.as_secs_f64() * 1e3
    );
    let file = GraspsFile {
        frame: "world".into(),
        grasps: result
            .grasps
            .iter()
            .enumerate()
            .map(|(i, g)| {
                let p = PoseJson::from_pose(&g.pose);
                GraspRecord {
                    id: format!("p{i}"),
                    position: p.position,
                    orientation: p.orientation,
                    score: Some(g.score),
                }
            })
            .collect(),
    };
    if let Some(id) = &args.explain {
        let i = file
            .grasps
            .iter()
            .position(|g| &g.id == id)
            .with_context(|| {
                format!(
                    "--explain {id}: no such returned grasp (p0 to p{})",
                    file.grasps.len().saturating_sub(1)
                )
            })?;
        explain(
            &db,
            &obs,
            &result.grasps[i],
            id,
            args.explain_png.as_deref(),
        )?;
    }
    write_json_out(args.out.as_deref(), &file)
}

/// Draws the scene and `grasps` from near the sensor into `png`.
fn scene_png(
    obs: &graspmatch_sensor::Observations,
    grasps: &[graspmatch_plan::PlannedGrasp],
    gripper: &graspmatch_core::Gripper,
    png: &std::path::Path,
) -> anyhow::Result<()> {
    use glam::Vec3;
    use graspmatch_render::{GraspFrame, SceneCamera, render_scene};
    let target =
        grasps.iter().map(|g| g.pose.translation).sum::<Vec3>() / grasps.len().max(1) as f32;
    let sensor = obs
        .origins()
        .next()
        .unwrap_or(target + Vec3::new(0.5, -0.3, 0.5));
    // From the sensor's side, closer in: the grasps fill the picture.
    let spread = grasps
        .iter()
        .map(|g| g.pose.translation.distance(target))
        .fold(0.0f32, f32::max);
    let eye = target + (sensor - target).normalize_or(Vec3::Z) * (0.35 + 2.0 * spread);
    let points: Vec<[f32; 3]> = obs
        .points()
        .filter(|p| p.distance(target) < 0.3 + 2.0 * spread)
        .map(|p| p.to_array())
        .collect();
    let frames: Vec<GraspFrame> = grasps
        .iter()
        .map(|g| GraspFrame {
            origin: g.pose.translation.to_array(),
            x: g.pose.transform_vector(Vec3::X).to_array(),
            y: g.pose.transform_vector(Vec3::Y).to_array(),
            z: g.pose.transform_vector(Vec3::Z).to_array(),
        })
        .collect();
    let camera = SceneCamera {
        eye: eye.to_array(),
        target: target.to_array(),
        fov_rad: 50f32.to_radians(),
        size_px: 640,
    };
    write_png(&render_scene(&points, &frames, gripper, &camera), png)
        .with_context(|| png.display().to_string())
}

fn explain(
    db: &Database,
    obs: &graspmatch_sensor::Observations,
    g: &graspmatch_plan::PlannedGrasp,
    id: &str,
    png: Option<&std::path::Path>,
) -> anyhow::Result<()> {
    let e = &g.evaluation;
    eprintln!(
        "grasp {id}: score {:.3}: graspable feature score {:.3} ({:?}), baseline {:.3}, {:.0}% of cells known, {} neighbours",
        g.score,
        e.score,
        e.status,
        g.baseline,
        100.0 * e.known_fraction,
        e.neighbours.len()
    );
    let view = db.view()?;
    let meta = db.metadata();
    for n in e.neighbours.iter().take(10) {
        let m = db.entry(n.entry as usize).unwrap_or_default();
        let object = meta
            .sources
            .get(m.object as usize)
            .map_or("?", |s| s.name.as_str());
        eprintln!(
            "  entry {:>6}  {:<30} {:<4} quality {:>6.1}  distance {:>8.2}  weight {:.2}",
            n.entry,
            object,
            if n.label > 0.5 { "good" } else { "bad" },
            m.quality,
            n.distance,
            n.weight
        );
    }
    if let Some(path) = png {
        let spec = view.spec().clone();
        let opts = RenderOptions {
            size_px: 360,
            ..RenderOptions::default()
        };
        let query = obs.extract(&g.pose, &spec);
        let mut images = vec![(
            render_grid(&query, spec.side_m(), Some(&meta.gripper), &opts),
            Some([60, 100, 230]),
        )];
        for n in e.neighbours.iter().take(4) {
            let p = view.pyramid(n.entry as usize)?;
            let color = if n.label > 0.5 {
                [30, 150, 60]
            } else {
                [210, 40, 40]
            };
            images.push((
                render_grid(p.finest(), spec.side_m(), Some(&meta.gripper), &opts),
                Some(color),
            ));
        }
        write_png(&side_by_side(&images, 12), path).with_context(|| path.display().to_string())?;
        eprintln!(
            "  wrote {} (query outlined blue, then its best matches: good green, bad red)",
            path.display()
        );
    }
    Ok(())
}
