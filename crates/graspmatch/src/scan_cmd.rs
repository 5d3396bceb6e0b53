//! `graspmatch scan`: a simulated depth camera looking at meshes on a table.

use anyhow::{Context, bail};
use graspmatch_geometry::Mesh;
use graspmatch_geometry::stable::place_on_table;
use graspmatch_sensor::io::{write_depth_png, write_json, write_pcd};
use graspmatch_sensor::simulate::SimScene;
use graspmatch_sensor::{Intrinsics, PoseJson, look_at};

use crate::cli::ScanArgs;

/// Runs `scan`.
pub fn run(args: ScanArgs) -> anyhow::Result<()> {
    let noise = args.noise.model();
    let meshes = args
        .objects
        .iter()
        .map(|p| Mesh::load(p, args.scale))
        .collect::<Result<Vec<_>, _>>()?;
    let placed = place_on_table(&meshes, 0.05)?;
    let sim = SimScene::new(&placed, Some(0.0))?;
    let intrinsics = Intrinsics::vga();
    if (args.eye - args.target).length() < 1e-3 {
        bail!("--eye and --target must differ");
    }
    let camera = look_at(args.eye, args.target);
    let image = sim.render(&intrinsics, &camera, &noise, args.seed);
    std::fs::create_dir_all(&args.out_dir).with_context(|| args.out_dir.display().to_string())?;
    let d = &args.out_dir;
    write_depth_png(&d.join("depth.png"), &image)?;
    write_json(&d.join("intrinsics.json"), &intrinsics)?;
    write_json(&d.join("camera_pose.json"), &PoseJson::from_pose(&camera))?;
    let mut points = Vec::new();
    for v in 0..intrinsics.height {
        for u in 0..intrinsics.width {
            if let Some(p) = image.point(u, v) {
                points.push(camera.transform_point(p));
            }
        }
    }
    write_pcd(&d.join("cloud.pcd"), &points, &camera)?;
    let scene = serde_json::json!({
        "table_z": 0.0,
        "objects": args.objects.iter().zip(&placed).map(|(p, m)| {
            let (lo, hi) = m.bounds();
            serde_json::json!({"file": p.display().to_string(), "bounds_min": lo.to_array(), "bounds_max": hi.to_array()})
        }).collect::<Vec<_>>(),
    });
    write_json(&d.join("scene.json"), &scene)?;
    let returns = image.depth_m.iter().filter(|&&x| x > 0.0).count();
    println!(
        "wrote depth.png, intrinsics.json, camera_pose.json, cloud.pcd ({returns} returns) and scene.json to {}",
        d.display()
    );
    Ok(())
}
