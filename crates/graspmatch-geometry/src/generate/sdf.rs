//! Signed distance functions of the solids the object generator combines: negative
//! inside, positive outside, metres. Most are exact distances; the superquadric's and the
//! smooth union's are bounds good enough for marching and projection.

use glam::{Quat, Vec2, Vec3};

/// A solid described by its signed distance, built from primitives by union, smooth union,
/// subtraction and rigid motion.
#[derive(Debug, Clone)]
pub enum Sdf {
    /// A box of half extents `half` with edges rounded by `radius` (inside the half extents).
    RoundedBox {
        /// Half extents, metres.
        half: Vec3,
        /// Edge rounding, metres.
        radius: f32,
    },
    /// A sphere of `radius` at the origin.
    Sphere {
        /// Radius, metres.
        radius: f32,
    },
    /// An ellipsoid of semi-axes `radii` (approximate distance).
    Ellipsoid {
        /// Semi-axes, metres.
        radii: Vec3,
    },
    /// The points within `radius` of the segment from `a` to `b`.
    Capsule {
        /// One end, metres.
        a: Vec3,
        /// The other end, metres.
        b: Vec3,
        /// Radius, metres.
        radius: f32,
    },
    /// A torus in the `xy` plane: ring radius `major`, tube radius `minor`.
    Torus {
        /// Ring radius, metres.
        major: f32,
        /// Tube radius, metres.
        minor: f32,
    },
    /// A superquadric `(|x/a|^(2/e2) + |y/b|^(2/e2))^(e2/e1) + |z/c|^(2/e1) = 1`, its
    /// implicit function scaled to about a distance near the surface.
    Superquadric {
        /// Semi-axes `a, b, c`, metres.
        radii: Vec3,
        /// Shape exponents `e1` (along `z`) and `e2` (around `z`): 1 is an ellipsoid,
        /// small values are box-like.
        exponents: Vec2,
    },
    /// A solid of revolution about `z`: the closed polygon `profile` in the `(r, z)` plane
    /// swept around the axis. Points of the profile on the axis should be placed at
    /// negative `r` so that no edge runs along the axis itself.
    Revolved {
        /// The profile's corners `(r, z)`, metres, in order.
        profile: Vec<Vec2>,
    },
    /// The closed polygon `outline` in the `xy` plane extruded over `z` in
    /// `[-half_thickness, half_thickness]`, its edges rounded by `radius`.
    Extruded {
        /// The outline's corners, metres, in order.
        outline: Vec<Vec2>,
        /// Half the thickness, metres.
        half_thickness: f32,
        /// Edge rounding, metres.
        radius: f32,
    },
    /// The union of the parts.
    Union(Vec<Sdf>),
    /// The union blended over `radius` (polynomial smooth minimum).
    SmoothUnion {
        /// The parts.
        parts: Vec<Sdf>,
        /// Blending radius, metres.
        radius: f32,
    },
    /// The first solid with the second taken out.
    Subtract(Box<Sdf>, Box<Sdf>),
    /// The solid moved: a point `p` of the moved solid is `rotation * q + offset` for `q`
    /// of the original.
    Moved {
        /// The solid.
        inner: Box<Sdf>,
        /// The rotation.
        rotation: Quat,
        /// The translation, metres.
        offset: Vec3,
    },
}

impl Sdf {
    /// The solid moved by `rotation`, then `offset`.
    pub fn moved(self, rotation: Quat, offset: Vec3) -> Sdf {
        Sdf::Moved {
            inner: Box::new(self),
            rotation,
            offset,
        }
    }

    /// The solid translated by `offset`.
    pub fn at(self, offset: Vec3) -> Sdf {
        self.moved(Quat::IDENTITY, offset)
    }

    /// The signed distance at `p`, metres.
    pub fn eval(&self, p: Vec3) -> f32 {
        match self {
            Sdf::RoundedBox { half, radius } => {
                let q = p.abs() - (*half - Vec3::splat(*radius));
                q.max(Vec3::ZERO).length() + q.max_element().min(0.0) - radius
            }
            Sdf::Sphere { radius } => p.length() - radius,
            Sdf::Ellipsoid { radii } => {
                let k0 = (p / *radii).length();
                let k1 = (p / (*radii * *radii)).length();
                if k1 > 0.0 {
                    k0 * (k0 - 1.0) / k1
                } else {
                    -radii.min_element()
                }
            }
            Sdf::Capsule { a, b, radius } => {
                let ab = *b - *a;
                let t = ((p - *a).dot(ab) / ab.length_squared().max(1e-12)).clamp(0.0, 1.0);
                (p - (*a + t * ab)).length() - radius
            }
            Sdf::Torus { major, minor } => {
                let q = Vec2::new(Vec2::new(p.x, p.y).length() - major, p.z);
                q.length() - minor
            }
            Sdf::Superquadric { radii, exponents } => {
                let (e1, e2) = (exponents.x, exponents.y);
                let q = (p / *radii).abs();
                let xy = (q.x.powf(2.0 / e2) + q.y.powf(2.0 / e2)).powf(e2 / e1);
                let f = (xy + q.z.powf(2.0 / e1)).powf(e1 / 2.0);
                (f - 1.0) * radii.min_element()
            }
            Sdf::Revolved { profile } => {
                polygon_distance(profile, Vec2::new(Vec2::new(p.x, p.y).length(), p.z))
            }
            Sdf::Extruded {
                outline,
                half_thickness,
                radius,
            } => {
                // Distance to the outline shrunk by the rounding, then the rounded slab.
                let d2 = polygon_distance(outline, Vec2::new(p.x, p.y)) + radius;
                let dz = p.z.abs() - (half_thickness - radius);
                let w = Vec2::new(d2, dz);
                w.max(Vec2::ZERO).length() + w.max_element().min(0.0) - radius
            }
            Sdf::Union(parts) => parts
                .iter()
                .map(|s| s.eval(p))
                .fold(f32::INFINITY, f32::min),
            Sdf::SmoothUnion { parts, radius } => {
                let mut d = f32::INFINITY;
                for s in parts {
                    let e = s.eval(p);
                    d = if d.is_infinite() {
                        e
                    } else {
                        smooth_min(d, e, *radius)
                    };
                }
                d
            }
            Sdf::Subtract(a, b) => a.eval(p).max(-b.eval(p)),
            Sdf::Moved {
                inner,
                rotation,
                offset,
            } => inner.eval(rotation.inverse() * (p - *offset)),
        }
    }
}

/// The polynomial smooth minimum of `a` and `b` over `k` (Quílez): equal to `min` where
/// the two differ by more than `k`, never above it.
pub fn smooth_min(a: f32, b: f32, k: f32) -> f32 {
    if k <= 0.0 {
        return a.min(b);
    }
    let h = (k - (a - b).abs()).max(0.0) / k;
    a.min(b) - h * h * k * 0.25
}

/// Signed distance from `p` to the closed polygon `poly` (negative inside; the even-odd
/// rule decides inside).
pub fn polygon_distance(poly: &[Vec2], p: Vec2) -> f32 {
    let n = poly.len();
    if n < 3 {
        return f32::INFINITY;
    }
    let mut d2 = f32::INFINITY;
    let mut inside = false;
    for i in 0..n {
        let (a, b) = (poly[i], poly[(i + 1) % n]);
        let e = b - a;
        let t = ((p - a).dot(e) / e.length_squared().max(1e-20)).clamp(0.0, 1.0);
        d2 = d2.min((p - (a + t * e)).length_squared());
        if (a.y > p.y) != (b.y > p.y) && p.x < a.x + (p.y - a.y) / (b.y - a.y) * (b.x - a.x) {
            inside = !inside;
        }
    }
    if inside { -d2.sqrt() } else { d2.sqrt() }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn primitives_have_the_right_zero_set() {
        let b = Sdf::RoundedBox {
            half: Vec3::new(0.05, 0.02, 0.01),
            radius: 0.002,
        };
        assert!((b.eval(Vec3::new(0.05, 0.0, 0.0))).abs() < 1e-6);
        assert!(b.eval(Vec3::ZERO) < 0.0);
        assert!((b.eval(Vec3::new(0.0, 0.0, 0.03)) - 0.02).abs() < 1e-6);
        let s = Sdf::Sphere { radius: 0.03 }.at(Vec3::X);
        assert!((s.eval(Vec3::new(1.0, 0.0, 0.03))).abs() < 1e-6);
        let sq = Sdf::Superquadric {
            radii: Vec3::new(0.04, 0.03, 0.02),
            exponents: Vec2::new(0.3, 0.5),
        };
        for p in [Vec3::X * 0.04, Vec3::Y * 0.03, Vec3::Z * 0.02] {
            assert!(sq.eval(p).abs() < 1e-5, "{p}");
        }
        // A square profile of side 2 cm, from r = -1 cm: a cylinder of radius 1 cm.
        let r = Sdf::Revolved {
            profile: vec![
                Vec2::new(-0.01, 0.0),
                Vec2::new(0.01, 0.0),
                Vec2::new(0.01, 0.02),
                Vec2::new(-0.01, 0.02),
            ],
        };
        assert!((r.eval(Vec3::new(0.0, 0.01, 0.01))).abs() < 1e-6);
        assert!((r.eval(Vec3::new(0.0, 0.0, 0.03)) - 0.01).abs() < 1e-6);
        assert!(r.eval(Vec3::new(0.0, 0.0, 0.01)) < 0.0);
    }

    #[test]
    fn polygon_distance_matches_a_square() {
        let sq = [
            Vec2::new(0.0, 0.0),
            Vec2::new(1.0, 0.0),
            Vec2::new(1.0, 1.0),
            Vec2::new(0.0, 1.0),
        ];
        assert!((polygon_distance(&sq, Vec2::new(0.5, 0.5)) + 0.5).abs() < 1e-6);
        assert!((polygon_distance(&sq, Vec2::new(2.0, 0.5)) - 1.0).abs() < 1e-6);
        assert!((polygon_distance(&sq, Vec2::new(2.0, 2.0)) - 2f32.sqrt()).abs() < 1e-6);
    }

    #[test]
    fn smooth_min_is_min_far_apart_and_below_it_near() {
        assert_eq!(smooth_min(1.0, 3.0, 0.5), 1.0);
        assert!(smooth_min(1.0, 1.1, 0.5) < 1.0);
    }
}
