//! Procedural household objects: watertight meshes of boxes, cans, balls, capsules,
//! superquadrics, bottles, mugs, bowls, cutlery, markers, scissors-like tools, L/T/U
//! brackets and smooth blobs, at realistic sizes (2 to 25 cm) with a density each.
//!
//! Every object is a signed distance function ([`sdf::Sdf`]) sampled on a grid fine enough
//! for its thinnest part and turned into a closed mesh by marching tetrahedra
//! ([`isosurface`]), then projected back onto the exact surface. The same `(seed, index)`
//! gives the same mesh, byte for byte, on any machine and thread count.
//!
//! ```
//! use graspmatch_geometry::generate::{generate, Family};
//! let object = generate(7, 3);
//! assert_eq!(object.family, Family::ALL[3]);
//! assert!(graspmatch_geometry::generate::isosurface::is_watertight(&object.mesh));
//! ```

pub mod isosurface;
pub mod sdf;

use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};

use glam::{Quat, UVec3, Vec2, Vec3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::error::GeometryError;
use crate::mesh::Mesh;
use isosurface::{FieldGrid, is_watertight, march, project};
use sdf::Sdf;

/// A shape family of the generator.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Family {
    /// Rounded boxes (food boxes, bricks, books).
    Box,
    /// Cylinders with chamfered edges (cans, jars).
    Cylinder,
    /// Balls.
    Sphere,
    /// Capsules lying on their side.
    Capsule,
    /// Superquadrics, from box-like to star-like.
    Superquadric,
    /// Bottles: body, shoulder, neck and cap.
    Bottle,
    /// Mugs: a hollow cup with a rim and a handle.
    Mug,
    /// Bowls: a hollow shell on a foot.
    Bowl,
    /// Spoons, forks and knives, 1 to 3 cm thick.
    Cutlery,
    /// Markers and pens: a slim body with a cap and a tip.
    Marker,
    /// Scissors-like tools: two rings and two crossed blades.
    Scissors,
    /// L, T and U shaped brackets.
    Bracket,
    /// Smooth random blobs (fruit, stones, toys).
    Blob,
}

impl Family {
    /// Every family, in the order [`generate`] cycles through them.
    pub const ALL: [Family; 13] = [
        Family::Box,
        Family::Cylinder,
        Family::Sphere,
        Family::Capsule,
        Family::Superquadric,
        Family::Bottle,
        Family::Mug,
        Family::Bowl,
        Family::Cutlery,
        Family::Marker,
        Family::Scissors,
        Family::Bracket,
        Family::Blob,
    ];

    /// The family's name, as in file names and reports.
    pub fn name(self) -> &'static str {
        match self {
            Family::Box => "box",
            Family::Cylinder => "cylinder",
            Family::Sphere => "sphere",
            Family::Capsule => "capsule",
            Family::Superquadric => "superquadric",
            Family::Bottle => "bottle",
            Family::Mug => "mug",
            Family::Bowl => "bowl",
            Family::Cutlery => "cutlery",
            Family::Marker => "marker",
            Family::Scissors => "scissors",
            Family::Bracket => "bracket",
            Family::Blob => "blob",
        }
    }

    /// The family a generated object's file name (`gen_00012_mug.stl`) names, if any.
    pub fn from_file_name(name: &str) -> Option<Family> {
        let stem = name.rsplit_once('.').map_or(name, |(s, _)| s);
        let last = stem.rsplit('_').next()?;
        Family::ALL.into_iter().find(|f| f.name() == last)
    }

    /// Density range, kg/m³, of objects of this family (solid equivalent: a box of cereal
    /// is mostly air, a mug is ceramic).
    fn density_range(self) -> (f32, f32) {
        match self {
            Family::Box => (150.0, 700.0),
            Family::Cylinder => (300.0, 1100.0),
            Family::Sphere => (80.0, 1100.0),
            Family::Capsule => (400.0, 1000.0),
            Family::Superquadric => (200.0, 900.0),
            Family::Bottle => (250.0, 800.0),
            Family::Mug => (1800.0, 2400.0),
            Family::Bowl => (900.0, 2400.0),
            Family::Cutlery => (700.0, 1400.0),
            Family::Marker => (700.0, 1200.0),
            Family::Scissors => (900.0, 1600.0),
            Family::Bracket => (500.0, 1200.0),
            Family::Blob => (400.0, 1100.0),
        }
    }
}

/// One generated object.
#[derive(Debug, Clone)]
pub struct GeneratedObject {
    /// File-name stem: `gen_<index>_<family>`.
    pub name: String,
    /// Its family.
    pub family: Family,
    /// The closed mesh, metres, centred near the origin.
    pub mesh: Mesh,
    /// Its density, kg/m³.
    pub density_kg_m3: f32,
    /// Extent of its bounding box, metres.
    pub size_m: Vec3,
    /// Enclosed volume, cubic metres.
    pub volume_m3: f32,
    /// Grid spacing it was meshed at, metres.
    pub cell_m: f32,
}

/// What the manifest (`objects.json`) says of one generated object.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ManifestEntry {
    /// The mesh file's name.
    pub file: String,
    /// Its family.
    pub family: Family,
    /// Its density, kg/m³.
    pub density_kg_m3: f32,
    /// Extent of its bounding box, metres.
    pub size_m: [f32; 3],
    /// Enclosed volume, cubic metres.
    pub volume_m3: f32,
    /// Mass at that density, kilograms.
    pub mass_kg: f32,
    /// Triangles in the mesh.
    pub triangles: usize,
}

impl GeneratedObject {
    /// Its manifest entry, for the file `file`.
    pub fn manifest_entry(&self, file: &str) -> ManifestEntry {
        ManifestEntry {
            file: file.to_string(),
            family: self.family,
            density_kg_m3: self.density_kg_m3,
            size_m: self.size_m.to_array(),
            volume_m3: self.volume_m3,
            mass_kg: self.volume_m3 * self.density_kg_m3,
            triangles: self.mesh.triangles.len(),
        }
    }
}

/// A shape before meshing: its distance function, a box that surely holds it (half
/// extents about the origin, metres), and its thinnest part (metres), which sets the grid.
struct Shape {
    sdf: Sdf,
    half: Vec3,
    thinnest_m: f32,
}

/// The `index`-th object of the generator's sequence for `seed`: families cycle in the
/// order of [`Family::ALL`], the parameters are drawn from a stream of its own, so any
/// object can be made alone and in parallel.
pub fn generate(seed: u64, index: u64) -> GeneratedObject {
    let family = Family::ALL[(index % Family::ALL.len() as u64) as usize];
    let mut rng = ChaCha8Rng::seed_from_u64(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ index);
    let shape = match family {
        Family::Box => rounded_box(&mut rng),
        Family::Cylinder => cylinder(&mut rng),
        Family::Sphere => sphere(&mut rng),
        Family::Capsule => capsule(&mut rng),
        Family::Superquadric => superquadric(&mut rng),
        Family::Bottle => bottle(&mut rng),
        Family::Mug => mug(&mut rng),
        Family::Bowl => bowl(&mut rng),
        Family::Cutlery => cutlery(&mut rng),
        Family::Marker => marker(&mut rng),
        Family::Scissors => scissors(&mut rng),
        Family::Bracket => bracket(&mut rng),
        Family::Blob => blob(&mut rng),
    };
    let (lo, hi) = family.density_range();
    let density_kg_m3 = uniform(&mut rng, lo, hi);
    let (mesh, cell_m) = mesh_shape(&shape);
    let (a, b) = mesh.bounds();
    let volume_m3 = mesh.mass_properties().volume_m3;
    GeneratedObject {
        name: format!("gen_{index:05}_{}", family.name()),
        family,
        mesh,
        density_kg_m3,
        size_m: b - a,
        volume_m3,
        cell_m,
    }
}

/// Grid cells along the longest side of an object (more for finer meshes and more
/// triangles; 32 gives 5,000 to 40,000 on compact shapes, the projection keeps the surface
/// within a fraction of a cell of the exact one).
const CELLS_ALONG_LONGEST: f32 = 32.0;

/// Meshes `shape`: a grid with at least 1.5 cells across its thinnest part (a wall thicker than one cell holds a sample on every grid line across it, so it never breaks) and two cells of
/// margin, marched, then projected onto the surface. Falls back to the marched mesh if the
/// projection made a triangle degenerate.
fn mesh_shape(shape: &Shape) -> (Mesh, f32) {
    let longest = 2.0 * shape.half.max_element();
    let cell = (longest / CELLS_ALONG_LONGEST)
        .min(shape.thinnest_m / 1.5)
        .max(0.0006);
    let field = |p: Vec3| shape.sdf.eval(p);
    // The bounding box is the shape's own estimate; should the solid reach the grid's
    // boundary (the surface would be cut open there), grow the grid and march again.
    let mut half = shape.half;
    let mut marched = Mesh {
        vertices: Vec::new(),
        triangles: Vec::new(),
    };
    for _ in 0..4 {
        let margin = 2.0 * cell;
        let origin = -half - Vec3::splat(margin);
        let dims = ((2.0 * half + Vec3::splat(2.0 * margin)) / cell)
            .ceil()
            .as_uvec3()
            + UVec3::ONE;
        let grid = FieldGrid::sample(origin, cell, dims, &field);
        marched = march(&grid);
        if !grid.boundary_inside() {
            break;
        }
        half *= 1.25;
    }
    let mut projected = marched.clone();
    project(&mut projected, &field, 0.1 * cell, 0.5 * cell);
    for m in [projected, marched] {
        if let Ok(m) = Mesh::new(m.vertices, m.triangles)
            && is_watertight(&m)
        {
            return (m, cell);
        }
    }
    // Marching tetrahedra never leaves a hole and clamps every crossing away from the
    // samples, so a marched mesh always survives the degenerate-triangle filter; an empty
    // mesh here would mean the shape missed its own grid.
    (
        Mesh {
            vertices: Vec::new(),
            triangles: Vec::new(),
        },
        cell,
    )
}

fn uniform(rng: &mut ChaCha8Rng, lo: f32, hi: f32) -> f32 {
    lo + (hi - lo) * rng.random::<f32>()
}

fn chance(rng: &mut ChaCha8Rng, p: f32) -> bool {
    rng.random::<f32>() < p
}

fn rounded_box(rng: &mut ChaCha8Rng) -> Shape {
    // Most boxes have one side a hand can span.
    let narrow = if chance(rng, 0.85) {
        uniform(rng, 0.02, 0.075)
    } else {
        uniform(rng, 0.075, 0.12)
    };
    let mut dims = [narrow, uniform(rng, 0.03, 0.2), uniform(rng, 0.02, 0.25)];
    let turn = rng.random_range(0..3usize);
    dims.rotate_left(turn);
    let half = 0.5 * Vec3::from(dims);
    let radius = uniform(rng, 0.001, 0.004).min(0.3 * half.min_element());
    Shape {
        sdf: Sdf::RoundedBox { half, radius },
        half,
        thinnest_m: 2.0 * half.min_element(),
    }
}

fn cylinder(rng: &mut ChaCha8Rng) -> Shape {
    let r = uniform(rng, 0.012, 0.055);
    let h = uniform(rng, 0.03, 0.22);
    let c = uniform(rng, 0.001, 0.004).min(0.3 * r);
    let profile = vec![
        Vec2::new(-0.01, -0.5 * h),
        Vec2::new(r - c, -0.5 * h),
        Vec2::new(r, -0.5 * h + c),
        Vec2::new(r, 0.5 * h - c),
        Vec2::new(r - c, 0.5 * h),
        Vec2::new(-0.01, 0.5 * h),
    ];
    Shape {
        sdf: Sdf::Revolved { profile },
        half: Vec3::new(r, r, 0.5 * h),
        thinnest_m: (2.0 * r).min(h),
    }
}

fn sphere(rng: &mut ChaCha8Rng) -> Shape {
    let radius = uniform(rng, 0.01, 0.06);
    Shape {
        sdf: Sdf::Sphere { radius },
        half: Vec3::splat(radius),
        thinnest_m: 2.0 * radius,
    }
}

fn capsule(rng: &mut ChaCha8Rng) -> Shape {
    let radius = uniform(rng, 0.01, 0.035);
    let half_len = 0.5 * uniform(rng, 0.02, 0.16);
    let sdf = Sdf::Capsule {
        a: Vec3::new(-half_len, 0.0, 0.0),
        b: Vec3::new(half_len, 0.0, 0.0),
        radius,
    };
    Shape {
        sdf,
        half: Vec3::new(half_len + radius, radius, radius),
        thinnest_m: 2.0 * radius,
    }
}

fn superquadric(rng: &mut ChaCha8Rng) -> Shape {
    let mut radii = [
        uniform(rng, 0.012, 0.04),
        uniform(rng, 0.015, 0.07),
        uniform(rng, 0.015, 0.09),
    ];
    let turn = rng.random_range(0..3usize);
    radii.rotate_left(turn);
    let radii = Vec3::from(radii);
    let exponents = Vec2::new(uniform(rng, 0.25, 1.4), uniform(rng, 0.25, 1.4));
    Shape {
        sdf: Sdf::Superquadric { radii, exponents },
        half: radii,
        thinnest_m: 2.0 * radii.min_element(),
    }
}

fn bottle(rng: &mut ChaCha8Rng) -> Shape {
    let r = uniform(rng, 0.022, 0.045);
    let h = uniform(rng, 0.12, 0.25);
    let neck_r = uniform(rng, 0.009, 0.018).min(0.6 * r);
    let neck = uniform(rng, 0.02, 0.05);
    let cap_r = neck_r + uniform(rng, 0.001, 0.003);
    let cap = uniform(rng, 0.01, 0.02);
    let shoulder = uniform(rng, 0.015, 0.05);
    let body = h - neck - cap - shoulder;
    let z0 = -0.5 * h;
    let c = 0.003f32.min(0.2 * r);
    let profile = vec![
        Vec2::new(-0.01, z0),
        Vec2::new(r - c, z0),
        Vec2::new(r, z0 + c),
        Vec2::new(r, z0 + body),
        Vec2::new(0.5 * (r + neck_r) + 0.15 * r, z0 + body + 0.6 * shoulder),
        Vec2::new(neck_r, z0 + body + shoulder),
        Vec2::new(neck_r, z0 + body + shoulder + neck),
        Vec2::new(cap_r, z0 + body + shoulder + neck),
        Vec2::new(cap_r, 0.5 * h),
        Vec2::new(-0.01, 0.5 * h),
    ];
    Shape {
        sdf: Sdf::Revolved { profile },
        half: Vec3::new(r, r, 0.5 * h),
        thinnest_m: 2.0 * neck_r,
    }
}

fn mug(rng: &mut ChaCha8Rng) -> Shape {
    let r = uniform(rng, 0.032, 0.05);
    let h = uniform(rng, 0.07, 0.12);
    let wall = uniform(rng, 0.005, 0.008);
    let bottom = uniform(rng, 0.006, 0.01);
    let z0 = -0.5 * h;
    // The cup: outer wall up, a rounded rim, inner wall down to the inner bottom.
    let rim = 0.5 * wall;
    let profile = vec![
        Vec2::new(-0.01, z0),
        Vec2::new(r - 0.002, z0),
        Vec2::new(r, z0 + 0.002),
        Vec2::new(r, 0.5 * h - rim),
        Vec2::new(r - rim, 0.5 * h),
        Vec2::new(r - wall, 0.5 * h - rim),
        Vec2::new(r - wall, z0 + bottom),
        Vec2::new(-0.01, z0 + bottom),
    ];
    let cup = Sdf::Revolved { profile };
    let major = uniform(rng, 0.018, 0.03).min(0.4 * h);
    let minor = uniform(rng, 0.005, 0.008);
    // The handle: a torus standing in the xz plane, centred just inside the outer wall,
    // with the part inside the cup's cavity cut away.
    let handle = Sdf::Torus { major, minor }.moved(
        Quat::from_rotation_x(std::f32::consts::FRAC_PI_2),
        Vec3::new(r + 0.35 * major, 0.0, 0.0),
    );
    let cavity = Sdf::Capsule {
        a: Vec3::new(0.0, 0.0, z0 + bottom + r),
        b: Vec3::new(0.0, 0.0, h),
        radius: r - 0.5 * wall,
    };
    let handle = Sdf::Subtract(Box::new(handle), Box::new(cavity));
    let sdf = Sdf::SmoothUnion {
        parts: vec![cup, handle],
        radius: 0.004,
    };
    let reach = r + 0.35 * major + major + minor;
    Shape {
        sdf,
        half: Vec3::new(reach, reach, 0.5 * h + 0.001),
        thinnest_m: wall.min(2.0 * minor),
    }
}

fn bowl(rng: &mut ChaCha8Rng) -> Shape {
    let r = uniform(rng, 0.055, 0.11);
    let depth = uniform(rng, 0.04, 0.08).min(0.9 * r);
    let wall = uniform(rng, 0.004, 0.007);
    let foot_r = uniform(rng, 0.35, 0.55) * r;
    let foot_h = uniform(rng, 0.004, 0.008);
    // The outer wall: a quarter ellipse from the foot out to the rim, sampled.
    let steps = 16;
    let z0 = -0.5 * depth;
    let mut outer = Vec::new();
    let mut inner = Vec::new();
    for s in 0..=steps {
        let a = std::f32::consts::FRAC_PI_2 * s as f32 / steps as f32;
        let (rr, zz) = (r * a.sin(), depth * (1.0 - a.cos()));
        outer.push(Vec2::new(rr.max(foot_r), z0 + zz.max(foot_h)));
        let ri = (r - wall) * a.sin();
        let zi = (depth - wall) * (1.0 - a.cos()) + wall + foot_h;
        inner.push(Vec2::new(ri, z0 + zi.min(depth - 0.5 * wall)));
    }
    let mut profile = vec![Vec2::new(-0.01, z0), Vec2::new(foot_r, z0)];
    profile.extend(outer.iter().copied().filter(|p| p.x > foot_r + 1e-4));
    // A rounded rim between the outer and the inner wall.
    profile.push(Vec2::new(r - 0.5 * wall, 0.5 * depth));
    profile.extend(inner.iter().rev().copied().filter(|p| p.x > 1e-4));
    profile.push(Vec2::new(-0.01, z0 + wall + foot_h));
    Shape {
        sdf: Sdf::Revolved { profile },
        half: Vec3::new(r, r, 0.5 * depth + 0.001),
        thinnest_m: wall,
    }
}

fn cutlery(rng: &mut ChaCha8Rng) -> Shape {
    let t = uniform(rng, 0.01, 0.03);
    let len = uniform(rng, 0.14, 0.22);
    let handle_w = uniform(rng, 0.014, 0.025);
    let handle_len = uniform(rng, 0.55, 0.65) * len;
    let x0 = -0.5 * len;
    let handle = Sdf::RoundedBox {
        half: Vec3::new(0.5 * handle_len, 0.5 * handle_w, 0.5 * t),
        radius: 0.3 * t.min(handle_w),
    }
    .at(Vec3::new(x0 + 0.5 * handle_len, 0.0, 0.0));
    let head_len = len - handle_len;
    let head = match rng.random_range(0..3u32) {
        // Spoon: a flattened ellipsoid.
        0 => Sdf::Ellipsoid {
            radii: Vec3::new(0.5 * head_len, uniform(rng, 0.015, 0.025), 0.5 * t),
        }
        .at(Vec3::new(0.5 * len - 0.5 * head_len, 0.0, 0.0)),
        // Fork: a neck and three or four tines.
        1 => {
            let tines = rng.random_range(3..=4u32);
            let width = uniform(rng, 0.022, 0.03);
            let tine_w = 0.45 * width / tines as f32;
            let mut parts = vec![
                Sdf::RoundedBox {
                    half: Vec3::new(0.2 * head_len, 0.5 * width, 0.5 * t),
                    radius: 0.002,
                }
                .at(Vec3::new(x0 + handle_len + 0.2 * head_len, 0.0, 0.0)),
            ];
            for i in 0..tines {
                let y =
                    -0.5 * width + tine_w + (width - 2.0 * tine_w) * i as f32 / (tines - 1) as f32;
                parts.push(Sdf::Capsule {
                    a: Vec3::new(x0 + handle_len + 0.3 * head_len, y, 0.0),
                    b: Vec3::new(0.5 * len - tine_w, y, 0.0),
                    radius: tine_w.min(0.5 * t),
                });
            }
            Sdf::Union(parts)
        }
        // Knife: a blade narrower than the handle, rounded at the end.
        _ => Sdf::RoundedBox {
            half: Vec3::new(0.5 * head_len, 0.5 * uniform(rng, 0.012, 0.02), 0.4 * t),
            radius: 0.002,
        }
        .at(Vec3::new(0.5 * len - 0.5 * head_len, 0.0, -0.1 * t)),
    };
    let sdf = Sdf::SmoothUnion {
        parts: vec![handle, head],
        radius: 0.004,
    };
    Shape {
        sdf,
        half: Vec3::new(0.5 * len + 0.002, 0.03, 0.5 * t),
        thinnest_m: 0.006f32.min(t),
    }
}

fn marker(rng: &mut ChaCha8Rng) -> Shape {
    let r = 0.5 * uniform(rng, 0.012, 0.026);
    let len = uniform(rng, 0.1, 0.16);
    let cap_len = uniform(rng, 0.03, 0.05);
    let cap_r = r + uniform(rng, 0.0008, 0.002);
    let x0 = -0.5 * len;
    // A solid of revolution about the marker's axis (built about z, laid along x).
    let profile = vec![
        Vec2::new(-0.01, x0),
        Vec2::new(0.4 * r, x0),
        Vec2::new(r, x0 + 0.012),
        Vec2::new(r, 0.5 * len - cap_len),
        Vec2::new(cap_r, 0.5 * len - cap_len),
        Vec2::new(cap_r, 0.5 * len - 0.002),
        Vec2::new(cap_r - 0.002, 0.5 * len),
        Vec2::new(-0.01, 0.5 * len),
    ];
    let sdf = Sdf::Revolved { profile }.moved(
        Quat::from_rotation_y(std::f32::consts::FRAC_PI_2),
        Vec3::ZERO,
    );
    Shape {
        sdf,
        half: Vec3::new(0.5 * len, cap_r, cap_r),
        thinnest_m: 0.8 * r,
    }
}

fn scissors(rng: &mut ChaCha8Rng) -> Shape {
    let t = uniform(rng, 0.01, 0.018);
    let blade = uniform(rng, 0.07, 0.12);
    let ring = uniform(rng, 0.012, 0.018);
    let spread = uniform(rng, 0.15, 0.35);
    let mut parts = Vec::new();
    for side in [-1.0f32, 1.0] {
        let a = side * spread;
        let dir = Vec3::new(a.cos(), a.sin(), 0.0);
        // A blade from the pivot forwards, thinning to its tip.
        parts.push(Sdf::Capsule {
            a: Vec3::ZERO,
            b: dir * blade,
            radius: 0.5 * t.min(0.012),
        });
        // A handle back from the pivot to a finger ring.
        let back = Vec3::new(-(a.cos()), a.sin(), 0.0) * (1.6 * ring + 0.02);
        parts.push(Sdf::Capsule {
            a: Vec3::ZERO,
            b: back,
            radius: 0.4 * t,
        });
        parts.push(
            Sdf::Torus {
                major: ring,
                minor: 0.5 * t,
            }
            .at(back * (1.0 + ring / back.length())),
        );
    }
    let reach = blade.max(2.6 * ring + 0.02 + ring) + t;
    Shape {
        sdf: Sdf::SmoothUnion {
            parts,
            radius: 0.003,
        },
        half: Vec3::new(reach, reach, 0.5 * t + 0.001),
        thinnest_m: 0.8 * t,
    }
}

fn bracket(rng: &mut ChaCha8Rng) -> Shape {
    let t = uniform(rng, 0.01, 0.04);
    let w = uniform(rng, 0.015, 0.04);
    let a = uniform(rng, 0.05, 0.18);
    let b = uniform(rng, 0.05, 0.15);
    let outline = match rng.random_range(0..3u32) {
        // L
        0 => vec![
            Vec2::new(0.0, 0.0),
            Vec2::new(a, 0.0),
            Vec2::new(a, w),
            Vec2::new(w, w),
            Vec2::new(w, b),
            Vec2::new(0.0, b),
        ],
        // T
        1 => vec![
            Vec2::new(0.0, b - w),
            Vec2::new(0.5 * (a - w), b - w),
            Vec2::new(0.5 * (a - w), 0.0),
            Vec2::new(0.5 * (a + w), 0.0),
            Vec2::new(0.5 * (a + w), b - w),
            Vec2::new(a, b - w),
            Vec2::new(a, b),
            Vec2::new(0.0, b),
        ],
        // U
        _ => vec![
            Vec2::new(0.0, 0.0),
            Vec2::new(a, 0.0),
            Vec2::new(a, b),
            Vec2::new(a - w, b),
            Vec2::new(a - w, w),
            Vec2::new(w, w),
            Vec2::new(w, b),
            Vec2::new(0.0, b),
        ],
    };
    let centre = Vec2::new(0.5 * a, 0.5 * b);
    let outline: Vec<Vec2> = outline.into_iter().map(|p| p - centre).collect();
    let radius = 0.002f32.min(0.3 * t);
    let sdf = Sdf::Extruded {
        outline,
        half_thickness: 0.5 * t,
        radius,
    };
    Shape {
        sdf,
        half: Vec3::new(0.5 * a, 0.5 * b, 0.5 * t),
        thinnest_m: w.min(t),
    }
}

fn blob(rng: &mut ChaCha8Rng) -> Shape {
    let n = rng.random_range(3..=6usize);
    let spread = uniform(rng, 0.01, 0.04);
    let mut parts = Vec::new();
    let mut half = Vec3::ZERO;
    let mut thinnest = f32::INFINITY;
    for _ in 0..n {
        let c = Vec3::new(
            uniform(rng, -spread, spread),
            uniform(rng, -spread, spread),
            uniform(rng, -0.5 * spread, 0.5 * spread),
        );
        let radii = Vec3::new(
            uniform(rng, 0.012, 0.04),
            uniform(rng, 0.012, 0.04),
            uniform(rng, 0.01, 0.035),
        );
        half = half.max(c.abs() + Vec3::splat(radii.max_element()));
        thinnest = thinnest.min(2.0 * radii.min_element());
        parts.push(Sdf::Ellipsoid { radii }.at(c));
    }
    Shape {
        sdf: Sdf::SmoothUnion {
            parts,
            radius: uniform(rng, 0.01, 0.02),
        },
        half: half + Vec3::splat(0.008),
        thinnest_m: thinnest,
    }
}

/// The manifest's file name inside a folder of generated objects.
pub const MANIFEST: &str = "objects.json";

/// Generates objects `first..first + count` of `seed`'s sequence into `dir` (made if
/// missing) as binary STL files `gen_<index>_<family>.stl`, and writes the manifest
/// `objects.json` (family, density, size, mass of each). Each file is written through a
/// temporary file and a rename; `progress` is called once per object written, from any
/// thread; when `cancel` turns true, the work stops, the manifest is not written and
/// [`GeometryError::Interrupted`] is returned.
pub fn write_set(
    dir: &Path,
    seed: u64,
    first: u64,
    count: u64,
    progress: &(dyn Fn() + Sync),
    cancel: &AtomicBool,
) -> Result<Vec<ManifestEntry>, GeometryError> {
    use rayon::prelude::*;
    std::fs::create_dir_all(dir).map_err(|source| GeometryError::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    let entries = (first..first.saturating_add(count))
        .into_par_iter()
        .map(|index| {
            if cancel.load(Ordering::Relaxed) {
                return Err(GeometryError::Interrupted);
            }
            let o = generate(seed, index);
            let file = format!("{}.stl", o.name);
            o.mesh.write_stl(&dir.join(&file))?;
            progress();
            Ok(o.manifest_entry(&file))
        })
        .collect::<Result<Vec<_>, _>>()?;
    if cancel.load(Ordering::Relaxed) {
        return Err(GeometryError::Interrupted);
    }
    let path = dir.join(MANIFEST);
    let json = serde_json::to_vec_pretty(&entries).map_err(|e| GeometryError::BadMesh {
        path: path.clone(),
        what: e.to_string(),
    })?;
    crate::atomic::write_atomic(&path, &json)
        .map_err(|source| GeometryError::Io { path, source })?;
    Ok(entries)
}

/// Reads the manifest of a folder of generated objects, if it has one: file name → entry.
pub fn read_manifest(
    dir: &Path,
) -> Result<std::collections::HashMap<String, ManifestEntry>, GeometryError> {
    let path = dir.join(MANIFEST);
    let bytes = match std::fs::read(&path) {
        Ok(b) => b,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Default::default()),
        Err(source) => return Err(GeometryError::Io { path, source }),
    };
    let entries: Vec<ManifestEntry> =
        serde_json::from_slice(&bytes).map_err(|e| GeometryError::BadMesh {
            path: path.clone(),
            what: format!("not a manifest of generated objects: {e}"),
        })?;
    Ok(entries.into_iter().map(|e| (e.file.clone(), e)).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_family_is_watertight_and_household_sized() {
        for index in 0..(3 * Family::ALL.len() as u64) {
            let o = generate(11, index);
            assert!(is_watertight(&o.mesh), "{} is not watertight", o.name);
            let longest = o.size_m.max_element();
            assert!(
                (0.018..=0.26).contains(&longest),
                "{}: longest side {longest} m",
                o.name
            );
            assert!(o.volume_m3 > 0.0, "{}: volume {}", o.name, o.volume_m3);
            assert!(
                o.mesh.triangles.len() < 120_000,
                "{}: {} triangles",
                o.name,
                o.mesh.triangles.len()
            );
        }
    }

    #[test]
    fn the_same_seed_gives_the_same_mesh() {
        let a = generate(5, 6);
        let b = generate(5, 6);
        assert_eq!(a.mesh, b.mesh);
        assert_eq!(a.density_kg_m3, b.density_kg_m3);
        assert_ne!(generate(6, 6).mesh, a.mesh);
    }

    #[test]
    fn hollow_families_are_hollow() {
        // A mug and a bowl hold far less material than their bounding cylinder.
        for family in [Family::Mug, Family::Bowl] {
            let i = Family::ALL.iter().position(|&f| f == family).unwrap_or(0) as u64;
            let o = generate(3, i);
            let cylinder =
                std::f32::consts::PI * (0.5 * o.size_m.x.min(o.size_m.y)).powi(2) * o.size_m.z;
            assert!(
                o.volume_m3 < 0.6 * cylinder,
                "{}: {} of {}",
                o.name,
                o.volume_m3,
                cylinder
            );
        }
    }

    #[test]
    fn a_written_set_has_its_manifest_and_reads_back() {
        let dir = std::env::temp_dir().join(format!("gm-gen-{}", std::process::id()));
        let entries = write_set(&dir, 2, 5, 3, &|| {}, &AtomicBool::new(false)).expect("write");
        assert_eq!(entries.len(), 3);
        let manifest = read_manifest(&dir).expect("manifest");
        for e in &entries {
            assert_eq!(manifest.get(&e.file), Some(e));
            let m = Mesh::load(&dir.join(&e.file), 1.0).expect("load");
            assert!(is_watertight(&weld(&m)), "{} reloads open", e.file);
        }
        let cancelled = write_set(&dir, 2, 0, 2, &|| {}, &AtomicBool::new(true));
        assert!(matches!(cancelled, Err(GeometryError::Interrupted)));
        let _ = std::fs::remove_dir_all(&dir);
    }

    /// The mesh with coincident vertices merged (STL stores each triangle's corners).
    fn weld(m: &Mesh) -> Mesh {
        let mut ids = std::collections::HashMap::new();
        let mut vertices = Vec::new();
        let triangles = m
            .triangles
            .iter()
            .map(|t| {
                t.map(|i| {
                    let v = m.vertices[i as usize];
                    *ids.entry(v.to_array().map(f32::to_bits))
                        .or_insert_with(|| {
                            vertices.push(v);
                            (vertices.len() - 1) as u32
                        })
                })
            })
            .collect();
        Mesh {
            vertices,
            triangles,
        }
    }

    #[test]
    fn file_names_name_their_family() {
        let o = generate(1, 8);
        assert_eq!(
            Family::from_file_name(&format!("{}.stl", o.name)),
            Some(o.family)
        );
        assert_eq!(Family::from_file_name("002_master_chef_can.stl"), None);
    }
}
