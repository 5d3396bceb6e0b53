//! `graspmatch render`: a picture of one database grid.

use anyhow::{Context, bail};
use graspmatch_db::Database;
use graspmatch_render::{RenderOptions, render_grid, write_png};

use crate::cli::RenderArgs;

/// Runs `render`.
pub fn run(args: RenderArgs) -> anyhow::Result<()> {
    crate::sensor_args::refuse_outputs_over_inputs(
        &[Some(args.out.as_path())],
        std::slice::from_ref(&args.db),
    )?;
    let db = Database::open(&args.db)?;
    if args.entry >= db.len() {
        bail!(
            "{}: no entry {} (the database has {})",
            args.db.display(),
            args.entry,
            db.len()
        );
    }
    let spec = db.metadata().spec.clone();
    if args.level >= spec.level_count() {
        bail!(
            "--level {} does not exist: the grid has {} levels",
            args.level,
            spec.level_count()
        );
    }
    let pyramid = db.view()?.pyramid(args.entry)?;
    let opts = RenderOptions {
        size_px: args.size.clamp(64, 8192),
        show_unknown: true,
        show_empty: args.show_empty,
    };
    let img = render_grid(
        pyramid.level(args.level),
        spec.side_m(),
        Some(&db.metadata().gripper),
        &opts,
    );
    write_png(&img, &args.out).with_context(|| args.out.display().to_string())?;
    let meta = db.entry(args.entry).unwrap_or_default();
    let object = db
        .metadata()
        .sources
        .get(meta.object as usize)
        .map_or("?", |s| s.name.as_str());
    println!(
        "wrote {}: entry {} ({object}, quality {:.1}, {}), level {} ({} cells a side)",
        args.out.display(),
        args.entry,
        meta.quality,
        if db.view()?.label(args.entry) > 0.5 {
            "good"
        } else {
            "bad"
        },
        args.level,
        spec.levels()[args.level]
    );
    Ok(())
}
