//! The geometric helpers of the object model: triangle clipping, hull simplification,
//! connected pieces. Each against a plain reference.

use glam::Vec3;
use graspmatch_geometry::Mesh;
use graspmatch_physics::object::{clip_to_box, components, support_points};
use parry3d::shape::SharedShape;
use proptest::prelude::*;

fn area(poly: &[Vec3]) -> f32 {
    (1..poly.len().saturating_sub(1))
        .map(|i| 0.5 * (poly[i] - poly[0]).cross(poly[i + 1] - poly[0]).length())
        .sum()
}

/// Reference: the triangle's area inside the box by dense barycentric sampling.
fn area_inside_by_sampling(t: &[Vec3; 3], lo: Vec3, hi: Vec3) -> f32 {
    let n = 300;
    let mut inside = 0usize;
    let mut total = 0usize;
    for i in 0..n {
        for j in 0..n - i {
            let (u, v) = (
                (i as f32 + 1.0 / 3.0) / n as f32,
                (j as f32 + 1.0 / 3.0) / n as f32,
            );
            let p = t[0] + (t[1] - t[0]) * u + (t[2] - t[0]) * v;
            total += 1;
            if p.cmpge(lo).all() && p.cmple(hi).all() {
                inside += 1;
            }
        }
    }
    area(t) * inside as f32 / total as f32
}

fn v3() -> impl Strategy<Value = Vec3> {
    (-1.0f32..1.0, -1.0f32..1.0, -1.0f32..1.0).prop_map(|(x, y, z)| Vec3::new(x, y, z))
}

proptest! {
    #[test]
    fn clipped_triangles_lie_in_the_box_with_the_area_inside(a in v3(), b in v3(), c in v3(), lo in v3(), size in v3()) {
        let t = [a, b, c];
        prop_assume!(area(&t) > 0.05);
        let hi = lo + size.abs() + Vec3::splat(0.05);
        let poly = clip_to_box(&t, lo, hi);
        for p in &poly {
            prop_assert!(p.cmpge(lo - Vec3::splat(1e-4)).all() && p.cmple(hi + Vec3::splat(1e-4)).all(), "{p} outside");
        }
        let want = area_inside_by_sampling(&t, lo, hi);
        prop_assert!((area(&poly) - want).abs() < 0.02 * area(&t) + 1e-3, "clipped {} vs sampled {want}", area(&poly));
    }

    #[test]
    fn support_points_are_input_points_whose_hull_keeps_most_of_the_volume(seed in 0u64..1000) {
        // 500 points on a squashed sphere: the hull of the support points is inscribed.
        let mut s = seed.wrapping_mul(6364136223846793005).wrapping_add(1);
        let mut next = || { s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407); ((s >> 33) as f32 / (1u64 << 31) as f32) * 2.0 - 1.0 };
        let points: Vec<Vec3> = (0..500)
            .filter_map(|_| Vec3::new(next(), next(), next()).try_normalize())
            .map(|p| p * Vec3::new(0.05, 0.03, 0.01))
            .collect();
        let chosen = support_points(&points);
        prop_assert!(chosen.len() <= 64 && chosen.len() >= 4);
        prop_assert!(chosen.iter().all(|c| points.contains(c)));
        let full = SharedShape::convex_hull(&points).expect("hull").mass_properties(1.0).mass();
        let simple = SharedShape::convex_hull(&chosen).expect("hull").mass_properties(1.0).mass();
        prop_assert!(simple <= full * 1.0001 && simple >= 0.8 * full, "{simple} of {full}");
    }
}

#[test]
fn pieces_are_found_whatever_the_vertex_sharing() {
    let a = Mesh::cuboid(Vec3::splat(0.01));
    let b = a.transformed(|v| v + Vec3::new(0.05, 0.0, 0.0));
    let c = a.transformed(|v| v + Vec3::new(0.0, 0.05, 0.0));
    let mut joined = a.clone();
    for m in [&b, &c] {
        let base = joined.vertices.len() as u32;
        joined.vertices.extend(&m.vertices);
        joined
            .triangles
            .extend(m.triangles.iter().map(|t| t.map(|i| i + base)));
    }
    assert_eq!(components(&joined).len(), 3);
    // STL style: every triangle with its own three vertices; welding by position joins them.
    let soup = Mesh {
        vertices: a
            .triangles
            .iter()
            .flat_map(|t| t.map(|i| a.vertices[i as usize]))
            .collect(),
        triangles: (0..a.triangles.len() as u32)
            .map(|t| [3 * t, 3 * t + 1, 3 * t + 2])
            .collect(),
    };
    let pieces = components(&soup);
    assert_eq!(pieces.len(), 1);
    assert_eq!(pieces[0].triangles.len(), 12);
    assert!((pieces[0].mass_properties().volume_m3 - 8e-6).abs() < 1e-9);
}

#[test]
fn degenerate_meshes_decompose_or_fail_cleanly() {
    use graspmatch_physics::{ObjectParams, PhysicsObject};
    // A flat square: no volume. A sliver piece beside a box. A tetrahedron.
    let flat = Mesh {
        vertices: vec![
            Vec3::ZERO,
            Vec3::new(0.05, 0.0, 0.0),
            Vec3::new(0.05, 0.05, 0.0),
            Vec3::new(0.0, 0.05, 0.0),
        ],
        triangles: vec![[0, 1, 2], [0, 2, 3], [0, 2, 1], [0, 3, 2]],
    };
    assert!(PhysicsObject::new(&flat, &ObjectParams::default()).is_err());
    let tetra = Mesh {
        vertices: vec![
            Vec3::ZERO,
            Vec3::new(0.05, 0.0, 0.0),
            Vec3::new(0.0, 0.05, 0.0),
            Vec3::new(0.0, 0.0, 0.05),
        ],
        triangles: vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
    };
    let o = PhysicsObject::new(&tetra, &ObjectParams::default()).expect("a tetrahedron");
    assert!(
        (o.volume_m3() - 0.05f32.powi(3) / 6.0).abs() < 0.3 * 0.05f32.powi(3) / 6.0,
        "{o:?}"
    );
    let mut with_sliver = Mesh::cuboid(Vec3::splat(0.02));
    let base = with_sliver.vertices.len() as u32;
    with_sliver.vertices.extend(&flat.vertices);
    with_sliver
        .triangles
        .extend(flat.triangles.iter().map(|t| t.map(|i| i + base)));
    let o = PhysicsObject::new(&with_sliver, &ObjectParams::default()).expect("box and sliver");
    assert!((o.volume_m3() - 6.4e-5).abs() < 1e-6, "{o:?}");
}

/// How far the farthest vertex of `shape`'s polyhedron stands outside the plane of one of
/// its own faces, metres: zero for a sound convex polyhedron.
fn worst_vertex_outside(shape: &SharedShape) -> f32 {
    let poly = shape.as_convex_polyhedron().expect("a convex part");
    let points = poly.points();
    let adjacent = poly.vertices_adj_to_face();
    poly.faces()
        .iter()
        .map(|face| {
            let on = points[adjacent[face.first_vertex_or_edge as usize] as usize];
            points
                .iter()
                .map(|&p| (p - on).dot(face.normal))
                .fold(0.0f32, f32::max)
        })
        .fold(0.0, f32::max)
}

#[test]
fn every_convex_part_holds_all_its_vertices_behind_its_faces() {
    // parry's f32 quickhull left vertices centimetres outside faces of a bottle, a bracket
    // and a superquadric (stop 39); rapier clips contacts against those faces.
    let params = graspmatch_physics::params::ObjectParams::default();
    for index in 0..26 {
        let g = graspmatch_geometry::generate::generate(3, index);
        let object = graspmatch_physics::PhysicsObject::new(&g.mesh, &params).expect(&g.name);
        for (k, part) in object.convex_parts().iter().enumerate() {
            let worst = worst_vertex_outside(part);
            assert!(
                worst < 1e-5,
                "{} part {k}: a vertex {worst} m outside",
                g.name
            );
        }
    }
}
