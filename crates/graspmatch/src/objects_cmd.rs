//! `graspmatch objects generate`: procedural household shapes to STL files.

use std::collections::BTreeMap;
use std::time::Instant;

use anyhow::bail;
use graspmatch_geometry::GeometryError;
use graspmatch_geometry::generate::write_set;

use crate::cli::GenerateArgs;

/// Runs `objects generate`.
pub fn generate(args: GenerateArgs) -> anyhow::Result<()> {
    if args.count == 0 || args.count > 1_000_000 {
        bail!("--count must be 1 to 1000000, got {}", args.count);
    }
    if args.out.exists() && !args.out.is_dir() {
        bail!("{}: not a folder", args.out.display());
    }
    let started = Instant::now();
    let interrupted = crate::build_db::interrupt_flag();
    let bar = crate::progress::bar(args.count, "objects");
    let r = write_set(
        &args.out,
        args.seed,
        args.first,
        args.count,
        &|| bar.inc(1),
        &interrupted,
    );
    bar.finish_and_clear();
    let entries = match r {
        Err(GeometryError::Interrupted) => {
            bail!(
                "interrupted: {} holds part of the set and no manifest",
                args.out.display()
            )
        }
        r => r?,
    };
    let mut families: BTreeMap<&str, usize> = BTreeMap::new();
    for e in &entries {
        *families.entry(e.family.name()).or_default() += 1;
    }
    let triangles: usize = entries.iter().map(|e| e.triangles).sum();
    println!(
        "wrote {} objects to {} in {:.1} s ({} triangles on average); manifest {}",
        entries.len(),
        args.out.display(),
        started.elapsed().as_secs_f64(),
        triangles / entries.len().max(1),
        args.out
            .join(graspmatch_geometry::generate::MANIFEST)
            .display()
    );
    let list: Vec<String> = families.iter().map(|(f, n)| format!("{f} {n}")).collect();
    println!("families: {}", list.join(", "));
    Ok(())
}
