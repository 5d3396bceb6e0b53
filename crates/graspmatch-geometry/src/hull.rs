//! The convex hull of points in space, in double precision, for the stable poses.
//!
//! parry's quickhull (f32) returns broken hulls on this project's meshes: on 40 of 321
//! generated and scanned objects some of its faces had mesh vertices 2 to 20 cm outside
//! them, and on a generated spoon the centre of mass stood outside faces of its own hull
//! (dimforge/parry#311 reports the same), so that no resting face was found and the
//! resting probabilities of the others were wrong. This one is a plain quickhull in f64:
//! each face keeps the points outside it; the farthest of them is added by removing the
//! faces it sees (found by a walk across neighbours from its face, so the removed region is
//! connected) and fanning new faces from the horizon to it.
//!
//! Meshes are full of points in one plane (a box's faces, a cylinder's caps) and on one
//! line, where a tolerance decides inconsistently which faces a point sees, and a point on
//! the horizon's edge makes a sliver of arbitrary normal. So the points are first moved by
//! a micrometre-scale, deterministic jitter ([`JOGGLE`] of their extent, as qhull's `QJ`
//! option does): in general position then, every sign the algorithm reads is far larger
//! than f64's rounding, and it runs as if in exact arithmetic. The hull returned is that of
//! the joggled points, each within the jitter of its original.

use std::collections::HashMap;

use glam::{DVec3, Vec3};

/// The jitter, as a share of the points' extent (0.2 µm on a 20 cm object).
const JOGGLE: f64 = 1e-6;
/// Height above a face's plane, as a share of the extent, under which a point counts as
/// on it: far above f64's rounding, far below the jitter.
const TOLERANCE: f64 = 1e-12;

/// A face during the construction: its corners (indices into the points, counter-clockwise
/// seen from outside), outward unit normal and offset, and the points outside it.
struct Face {
    corners: [u32; 3],
    normal: DVec3,
    offset: f64,
    outside: Vec<u32>,
    alive: bool,
}

/// A convex hull: its vertices (the input's points, joggled) and triangles.
#[derive(Debug, Clone, PartialEq)]
pub struct ConvexHull {
    /// The hull's vertices, same units as the input: each within [`JOGGLE`] of the input's
    /// extent from the point it stands for.
    pub vertices: Vec<DVec3>,
    /// Its triangles: indices into `vertices`, counter-clockwise seen from outside (so that
    /// `(b - a) × (c - a)` points out).
    pub triangles: Vec<[u32; 3]>,
}

impl ConvexHull {
    /// Each triangle's outward unit normal and the offset of its plane (`normal · x =
    /// offset` on it), with its corners.
    pub fn planes(&self) -> impl Iterator<Item = (DVec3, f64, [DVec3; 3])> + '_ {
        self.triangles.iter().map(|t| {
            let [a, b, c] = t.map(|i| self.vertices[i as usize]);
            let n = (b - a).cross(c - a).normalize_or_zero();
            (n, n.dot(a), [a, b, c])
        })
    }
}

/// The convex hull of the finite ones of `points` (metres or any unit). `None` when they
/// span no volume (fewer than four, or all in one plane).
pub fn convex_hull(points: &[Vec3]) -> Option<ConvexHull> {
    let input: Vec<DVec3> = points
        .iter()
        .filter(|p| p.is_finite())
        .map(|p| p.as_dvec3())
        .collect();
    let (lo, hi) = input.iter().fold(
        (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
        |(lo, hi), &p| (lo.min(p), hi.max(p)),
    );
    let extent = (hi - lo).max_element();
    if extent.is_nan() || extent <= 0.0 {
        return None;
    }
    // Points in a plane stay there under no jitter: the flatness test reads the input.
    let flat = TOLERANCE.sqrt() * extent;
    initial_tetrahedron(&input, flat)?;
    let centre = 0.5 * (lo + hi);
    // Centred, so that the planes' offsets stay small, and joggled.
    let pts: Vec<DVec3> = input
        .iter()
        .enumerate()
        .map(|(i, &p)| p - centre + JOGGLE * extent * jitter(i as u64))
        .collect();
    let eps = TOLERANCE * extent;
    let [a, b, c, d] = initial_tetrahedron(&pts, eps)?;
    let mut hull = Builder {
        pts: &pts,
        eps,
        faces: Vec::new(),
        edges: HashMap::new(),
    };
    // Each face turned so that the tetrahedron's fourth corner is behind it.
    let mut first: Vec<usize> = Vec::new();
    for ([x, y, z], w) in [
        ([a, b, c], d),
        ([a, b, d], c),
        ([a, c, d], b),
        ([b, c, d], a),
    ] {
        let (n, _) = plane(&pts, [x, y, z]);
        let outward = n.dot(pts[w as usize] - pts[x as usize]) < 0.0;
        first.push(hull.add_face(if outward { [x, y, z] } else { [x, z, y] }));
    }
    let all: Vec<u32> = (0..pts.len() as u32)
        .filter(|&i| ![a, b, c, d].contains(&i))
        .collect();
    hull.assign(all, &first);
    // Faces that may have points outside them (dead ones and emptied ones are skipped).
    let mut pending = first;
    while let Some(f) = pending.pop() {
        if hull.faces[f].alive && !hull.faces[f].outside.is_empty() {
            pending.extend(hull.add_point(f));
        }
    }
    // Compacted to the vertices in use.
    let mut index: HashMap<u32, u32> = HashMap::new();
    let mut vertices = Vec::new();
    let mut triangles = Vec::new();
    for f in hull.faces.iter().filter(|f| f.alive) {
        triangles.push(f.corners.map(|v| {
            *index.entry(v).or_insert_with(|| {
                vertices.push(pts[v as usize] + centre);
                (vertices.len() - 1) as u32
            })
        }));
    }
    Some(ConvexHull {
        vertices,
        triangles,
    })
}

/// A deterministic offset in the unit cube about the origin for point `i` (SplitMix64).
fn jitter(i: u64) -> DVec3 {
    let mut state = i.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ 0xD1B5_4A32_D192_ED03;
    let mut next = || {
        state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    DVec3::new(next(), next(), next())
}

/// Four points spanning a volume: the two farthest apart along an axis, the farthest from
/// their line, the farthest from their plane.
fn initial_tetrahedron(pts: &[DVec3], eps: f64) -> Option<[u32; 4]> {
    if pts.len() < 4 {
        return None;
    }
    let mut best = (0.0, 0u32, 0u32);
    for axis in 0..3 {
        let key = |i: &usize| pts[*i][axis];
        let lo = (0..pts.len()).min_by(|x, y| key(x).total_cmp(&key(y)))?;
        let hi = (0..pts.len()).max_by(|x, y| key(x).total_cmp(&key(y)))?;
        let span = pts[hi][axis] - pts[lo][axis];
        if span > best.0 {
            best = (span, lo as u32, hi as u32);
        }
    }
    let (span, a, b) = best;
    if span <= eps {
        return None;
    }
    let (pa, pb) = (pts[a as usize], pts[b as usize]);
    let along = (pb - pa).normalize();
    let off_line = |p: DVec3| (p - pa).reject_from_normalized(along).length();
    let c = (0..pts.len()).max_by(|&x, &y| off_line(pts[x]).total_cmp(&off_line(pts[y])))? as u32;
    if off_line(pts[c as usize]) <= eps {
        return None;
    }
    let n = (pb - pa).cross(pts[c as usize] - pa).normalize();
    let off_plane = |p: DVec3| n.dot(p - pa).abs();
    let d = (0..pts.len()).max_by(|&x, &y| off_plane(pts[x]).total_cmp(&off_plane(pts[y])))? as u32;
    if off_plane(pts[d as usize]) <= eps {
        return None;
    }
    Some([a, b, c, d])
}

/// The unit normal (of `(b - a) × (c - a)`) and offset of the plane through three points.
fn plane(pts: &[DVec3], [a, b, c]: [u32; 3]) -> (DVec3, f64) {
    let (pa, pb, pc) = (pts[a as usize], pts[b as usize], pts[c as usize]);
    let n = (pb - pa).cross(pc - pa).normalize_or_zero();
    (n, n.dot(pa))
}

struct Builder<'a> {
    pts: &'a [DVec3],
    eps: f64,
    faces: Vec<Face>,
    /// Each directed edge `(u, v)` of a live face, to that face.
    edges: HashMap<(u32, u32), usize>,
}

impl Builder<'_> {
    fn add_face(&mut self, corners: [u32; 3]) -> usize {
        let (normal, offset) = plane(self.pts, corners);
        let id = self.faces.len();
        let [a, b, c] = corners;
        for e in [(a, b), (b, c), (c, a)] {
            self.edges.insert(e, id);
        }
        self.faces.push(Face {
            corners,
            normal,
            offset,
            outside: Vec::new(),
            alive: true,
        });
        id
    }

    fn height(&self, f: usize, p: u32) -> f64 {
        let face = &self.faces[f];
        face.normal.dot(self.pts[p as usize]) - face.offset
    }

    /// Gives each of `points` to the first of `faces` it is outside of; the others are
    /// inside the hull and dropped.
    fn assign(&mut self, points: Vec<u32>, faces: &[usize]) {
        for p in points {
            if let Some(&f) = faces.iter().find(|&&f| self.height(f, p) > self.eps) {
                self.faces[f].outside.push(p);
            }
        }
    }

    /// Adds the farthest point outside face `start`; returns the new faces.
    fn add_point(&mut self, start: usize) -> Vec<usize> {
        let Some(&p) = self.faces[start]
            .outside
            .iter()
            .max_by(|&&x, &&y| self.height(start, x).total_cmp(&self.height(start, y)))
        else {
            return Vec::new();
        };
        // The faces `p` sees, connected to `start`.
        let mut visible = vec![start];
        let mut seen = std::collections::HashSet::from([start]);
        let mut k = 0;
        while k < visible.len() {
            let [a, b, c] = self.faces[visible[k]].corners;
            for (u, v) in [(a, b), (b, c), (c, a)] {
                if let Some(&g) = self.edges.get(&(v, u))
                    && !seen.contains(&g)
                    && self.height(g, p) > self.eps
                {
                    seen.insert(g);
                    visible.push(g);
                }
            }
            k += 1;
        }
        // The horizon: edges of visible faces whose other face is not visible.
        let mut horizon = Vec::new();
        for &f in &visible {
            let [a, b, c] = self.faces[f].corners;
            for (u, v) in [(a, b), (b, c), (c, a)] {
                if self.edges.get(&(v, u)).is_some_and(|g| !seen.contains(g)) {
                    horizon.push((u, v));
                }
            }
        }
        let mut orphans = Vec::new();
        for &f in &visible {
            let face = &mut self.faces[f];
            face.alive = false;
            orphans.append(&mut face.outside);
            let [a, b, c] = face.corners;
            for e in [(a, b), (b, c), (c, a)] {
                if self.edges.get(&e) == Some(&f) {
                    self.edges.remove(&e);
                }
            }
        }
        let new: Vec<usize> = horizon
            .iter()
            .map(|&(u, v)| self.add_face([u, v, p]))
            .collect();
        orphans.retain(|&q| q != p);
        self.assign(orphans, &new);
        new
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Every point on the inner side of every face (to `slack`), each edge used once each
    /// way (a closed surface), every vertex within the jitter of an input point; returns the
    /// volume enclosed.
    fn check(points: &[Vec3], hull: &ConvexHull, slack: f64) -> f64 {
        let mut edges = std::collections::HashSet::new();
        let mut volume = 0.0;
        for ((n, d, [a, b, c]), t) in hull.planes().zip(&hull.triangles) {
            for p in points {
                let h = n.dot(p.as_dvec3()) - d;
                assert!(h < slack, "a point {h} outside a face");
            }
            for e in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
                assert!(edges.insert(e), "edge {e:?} twice");
            }
            volume += a.dot(b.cross(c)) / 6.0;
        }
        for &(u, v) in &edges {
            assert!(edges.contains(&(v, u)), "open edge {u}-{v}");
        }
        for v in &hull.vertices {
            let near = points
                .iter()
                .map(|p| p.as_dvec3().distance(*v))
                .fold(f64::INFINITY, f64::min);
            assert!(near < slack, "vertex {v} {near} from every point");
        }
        volume
    }

    /// The facets of the hull by brute force: the triples whose plane has every other
    /// point on one side (for points in general position), as sorted triples.
    fn brute_facets(points: &[Vec3]) -> Vec<[usize; 3]> {
        let p: Vec<DVec3> = points.iter().map(|v| v.as_dvec3()).collect();
        let mut out = Vec::new();
        for i in 0..p.len() {
            for j in i + 1..p.len() {
                for k in j + 1..p.len() {
                    let n = (p[j] - p[i]).cross(p[k] - p[i]);
                    let side: Vec<f64> = (0..p.len())
                        .filter(|&m| m != i && m != j && m != k)
                        .map(|m| n.dot(p[m] - p[i]))
                        .collect();
                    if side.iter().all(|&s| s < 0.0) || side.iter().all(|&s| s > 0.0) {
                        out.push([i, j, k]);
                    }
                }
            }
        }
        out.sort_unstable();
        out
    }

    #[test]
    fn a_grid_of_points_in_a_cube_has_the_cube_as_hull() {
        // 125 points, 98 of them on the faces and edges: planes and lines everywhere.
        let mut pts = Vec::new();
        for i in 0..=4 {
            for j in 0..=4 {
                for k in 0..=4 {
                    pts.push(Vec3::new(i as f32, j as f32, k as f32) * 0.01);
                }
            }
        }
        let hull = convex_hull(&pts).expect("a volume");
        let volume = check(&pts, &hull, 1e-6);
        assert!((volume - 0.04f64.powi(3)).abs() < 1e-9, "{volume}");
    }

    #[test]
    fn a_cylinder_of_cocircular_points_encloses_its_volume() {
        let mesh = crate::Mesh::cylinder(0.03, 0.12, 64);
        let hull = convex_hull(&mesh.vertices).expect("a volume");
        let volume = check(&mesh.vertices, &hull, 1e-6);
        let exact = f64::from(mesh.mass_properties().volume_m3);
        assert!(
            (volume - exact).abs() < 1e-4 * exact,
            "{volume} against {exact}"
        );
    }

    #[test]
    fn every_generated_family_gets_a_closed_hull_around_every_vertex() {
        // A bracket of seed 3 broke the first version (a point on a horizon edge).
        for (seed, index) in [(3, 76), (3, 21), (3, 27), (1, 16), (2, 20)] {
            let g = crate::generate::generate(seed, index);
            let hull = convex_hull(&g.mesh.vertices).expect("a volume");
            let volume = check(&g.mesh.vertices, &hull, 1e-6);
            assert!(
                volume >= f64::from(g.mesh.mass_properties().volume_m3) * 0.999,
                "{}",
                g.name
            );
        }
    }

    #[test]
    fn points_in_a_plane_have_no_hull() {
        let pts: Vec<Vec3> = (0..20)
            .map(|i| Vec3::new((i % 5) as f32, (i / 5) as f32, 0.0))
            .collect();
        assert!(convex_hull(&pts).is_none());
        assert!(convex_hull(&pts[..3]).is_none());
        assert!(convex_hull(&[]).is_none());
    }

    proptest! {
        /// Against the brute-force facets on random points (in general position with
        /// probability one, far more than the jitter apart).
        #[test]
        fn the_hull_has_the_brute_force_facets(
            pts in proptest::collection::vec((-1.0f32..1.0, -1.0f32..1.0, -1.0f32..1.0), 4..14)
        ) {
            let pts: Vec<Vec3> = pts.into_iter().map(|(x, y, z)| Vec3::new(x, y, z)).collect();
            let brute = brute_facets(&pts);
            match convex_hull(&pts) {
                None => prop_assert!(brute.is_empty()),
                Some(hull) => {
                    check(&pts, &hull, 1e-4);
                    let nearest = |q: DVec3| {
                        (0..pts.len())
                            .min_by(|&a, &b| {
                                pts[a].as_dvec3().distance(q).total_cmp(&pts[b].as_dvec3().distance(q))
                            })
                            .unwrap_or(usize::MAX)
                    };
                    let mut got: Vec<[usize; 3]> = hull
                        .triangles
                        .iter()
                        .map(|tri| {
                            let mut s = tri.map(|i| nearest(hull.vertices[i as usize]));
                            s.sort_unstable();
                            s
                        })
                        .collect();
                    got.sort_unstable();
                    prop_assert_eq!(got, brute);
                }
            }
        }
    }
}
