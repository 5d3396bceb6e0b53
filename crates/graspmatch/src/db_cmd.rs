//! `graspmatch db info | verify | merge`.

use anyhow::bail;
use graspmatch_db::Database;

use crate::cli::{DbCommand, DbMergeArgs};

/// Runs a `db` subcommand.
pub fn run(cmd: DbCommand) -> anyhow::Result<()> {
    match cmd {
        DbCommand::Info { db } => info(&Database::open(&db)?),
        DbCommand::Verify { db } => {
            let d = Database::open(&db)?;
            let n = d.verify_grids()?;
            println!(
                "{}: ok: {n} entries, {} bytes; every checksum and every grid is valid",
                db.display(),
                d.file_len()
            );
            Ok(())
        }
        DbCommand::Merge(args) => merge(args),
        DbCommand::Calibrate(args) => crate::experiment::calibrate(&args),
    }
}

fn info(db: &Database) -> anyhow::Result<()> {
    let m = db.metadata();
    let view = db.view()?;
    println!("file          {}", db.path().display());
    println!(
        "format        graspmatch database v{}",
        graspmatch_db::FORMAT_VERSION
    );
    println!("written by    {}", m.written_by);
    println!(
        "entries       {} ({} bytes, {:.0} bytes/entry)",
        db.len(),
        db.file_len(),
        db.file_len() as f64 / db.len().max(1) as f64
    );
    println!(
        "grid          {} m cube, levels {:?}",
        m.spec.side_m(),
        m.spec.levels()
    );
    println!(
        "gripper       {} (opening {} m, finger length {} m)",
        m.gripper.name, m.gripper.max_opening_m, m.gripper.finger_length_m
    );
    let physics = db.physics_labels()?;
    println!(
        "labels        {}{}",
        m.label_kind,
        match (m.label_kind.as_str(), physics.is_some()) {
            ("physics", _) => " (share of physics trials held)",
            (_, true) => " (the metric's for matching; physics trials stored beside)",
            _ => " (quality metric: energy in [0, 10] is good)",
        }
    );
    let mut held = vec![0usize; m.sources.len()];
    let mut rows = vec![(0usize, 0usize, 0usize); m.sources.len()];
    for e in 0..db.len() {
        let Some(rec) = db.entry(e) else { continue };
        let Some(row) = rows.get_mut(rec.object as usize) else {
            continue;
        };
        if let Some(p) = physics
            && p[e] > 0.5
        {
            held[rec.object as usize] += 1;
        }
        if rec.quality < 0.0 {
            row.2 += 1;
        } else if view.label(e) > 0.5 {
            row.0 += 1;
        } else {
            row.1 += 1;
        }
    }
    let held_col = |n: usize| {
        if physics.is_some() {
            format!(" {n:>6}")
        } else {
            String::new()
        }
    };
    println!(
        "{:<34} {:>6} {:>6} {:>9}{}  digest",
        "object",
        "good",
        "bad",
        "colliding",
        if physics.is_some() { "   held" } else { "" }
    );
    let mut total = (0, 0, 0, 0);
    for ((s, r), h) in m.sources.iter().zip(&rows).zip(&held) {
        println!(
            "{:<34} {:>6} {:>6} {:>9}{}  {}:{}",
            s.name,
            r.0,
            r.1,
            r.2,
            held_col(*h),
            s.hash,
            s.digest
        );
        total = (total.0 + r.0, total.1 + r.1, total.2 + r.2, total.3 + h);
    }
    println!(
        "{:<34} {:>6} {:>6} {:>9}{}",
        "total",
        total.0,
        total.1,
        total.2,
        held_col(total.3)
    );
    if physics.is_some() {
        println!("(good/bad: the stored labels; held: more than half the physics trials held)");
    }
    Ok(())
}

fn merge(args: DbMergeArgs) -> anyhow::Result<()> {
    if args.inputs.is_empty() {
        bail!("db merge needs at least one input database");
    }
    let dbs = args
        .inputs
        .iter()
        .map(|p| Database::open(p))
        .collect::<Result<Vec<_>, _>>()?;
    graspmatch_db::merge(&dbs, &args.out)?;
    let total: usize = dbs.iter().map(Database::len).sum();
    println!(
        "wrote {total} entries from {} databases to {}",
        dbs.len(),
        args.out.display()
    );
    Ok(())
}
