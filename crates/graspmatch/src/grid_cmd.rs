//! `graspmatch grid`: the grid extracted around one grasp, for inspection.

use std::fmt::Write as _;

use anyhow::{Context, bail};
use graspmatch_core::Cell;
use graspmatch_render::{RenderOptions, render_grid, write_png};

use crate::cli::GridArgs;
use crate::grasps_io::read_grasps;

/// Runs `grid`.
pub fn run(args: GridArgs) -> anyhow::Result<()> {
    if args.out_ply.is_none() && args.out_png.is_none() {
        bail!("nothing to write: give --out-ply FILE and/or --out-png FILE");
    }
    let mut inputs = args.sensor.files();
    inputs.push(args.grasps.clone());
    inputs.extend(args.source.params.clone());
    crate::sensor_args::refuse_outputs_over_inputs(
        &[args.out_ply.as_deref(), args.out_png.as_deref()],
        &inputs,
    )?;
    let spec = crate::params::load(&args.source)?.spec()?;
    let gripper = crate::gripper_arg::load(&args.gripper)?;
    let grasps = read_grasps(&args.grasps)?;
    let grasp = match &args.id {
        Some(id) => grasps
            .iter()
            .find(|g| &g.id == id)
            .with_context(|| format!("{}: no grasp with id '{id}'", args.grasps.display()))?,
        None => &grasps[0],
    };
    let obs = args.sensor.load()?;
    let grid = obs.extract(&grasp.pose, &spec);
    if let Some(path) = &args.out_ply {
        let n = spec.finest();
        let mut body = String::new();
        let mut count = 0;
        for k in 0..n {
            for j in 0..n {
                for i in 0..n {
                    let (rgb, state) = match grid.get(i, j, k) {
                        Cell::Occupied => ([220, 40, 30], 2),
                        Cell::Empty => ([60, 170, 60], 1),
                        Cell::Unknown => ([60, 100, 230], 0),
                    };
                    let c = spec.cell_centre(0, [i, j, k]);
                    let _ = writeln!(
                        body,
                        "{} {} {} {} {} {} {state}",
                        c[0], c[1], c[2], rgb[0], rgb[1], rgb[2]
                    );
                    count += 1;
                }
            }
        }
        let text = format!(
            "ply\nformat ascii 1.0\ncomment graspmatch grid of grasp '{}', gripper frame, metres; state 0 unknown, 1 empty, 2 occupied\nelement vertex {count}\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\nproperty uchar state\nend_header\n{body}",
            grasp.id
        );
        graspmatch_sensor::io::write_atomic(path, text.as_bytes())?;
    }
    if let Some(path) = &args.out_png {
        let img = render_grid(
            &grid,
            spec.side_m(),
            Some(&gripper),
            &RenderOptions::default(),
        );
        write_png(&img, path).with_context(|| path.display().to_string())?;
    }
    println!(
        "grasp '{}': {} occupied, {} empty, {} unknown cells ({:.1}% known)",
        grasp.id,
        grid.count_occupied(),
        grid.count_empty(),
        grid.count_unknown(),
        100.0 * grid.known_fraction()
    );
    Ok(())
}
