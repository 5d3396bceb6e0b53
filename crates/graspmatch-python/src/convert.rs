//! Poses, points and cameras from plain arrays, checked the way the CLI checks its files.

use glam::{Mat3, Quat, Vec3};
use graspmatch_geometry::Pose;
use graspmatch_sensor::{DepthImage, Intrinsics, PoseJson, View};

/// A pose from a row `[x, y, z, qx, qy, qz, qw]` (metres, unit quaternion): the grasps
/// file's rule (finite, quaternion norm within 1e-3 of 1).
pub fn pose_from_row(row: &[f64]) -> Result<Pose, String> {
    let [x, y, z, qx, qy, qz, qw] = row else {
        return Err(format!("a pose row needs 7 numbers, got {}", row.len()));
    };
    PoseJson {
        position: [*x, *y, *z],
        orientation: [*qx, *qy, *qz, *qw],
    }
    .to_pose()
}

/// A pose from a 4 × 4 homogeneous matrix, row-major: finite, last row `0 0 0 1`, the
/// rotation orthonormal within 1e-3 and proper (determinant +1).
pub fn pose_from_matrix(m: &[f64]) -> Result<Pose, String> {
    if m.len() != 16 {
        return Err(format!("a pose matrix needs 16 numbers, got {}", m.len()));
    }
    if m.iter().any(|v| !v.is_finite()) {
        return Err("non-finite number in a pose".into());
    }
    let at = |r: usize, c: usize| m[4 * r + c];
    if [at(3, 0), at(3, 1), at(3, 2)]
        .iter()
        .any(|v| v.abs() > 1e-9)
        || (at(3, 3) - 1.0).abs() > 1e-9
    {
        return Err("the last row of a pose matrix must be 0 0 0 1".into());
    }
    let col = |c: usize| [at(0, c), at(1, c), at(2, c)];
    let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    for i in 0..3 {
        for j in 0..3 {
            let want = if i == j { 1.0 } else { 0.0 };
            if (dot(col(i), col(j)) - want).abs() > 1e-3 {
                return Err("the rotation of a pose matrix is not orthonormal".into());
            }
        }
    }
    let r = Mat3::from_cols_array(&[
        at(0, 0) as f32,
        at(1, 0) as f32,
        at(2, 0) as f32,
        at(0, 1) as f32,
        at(1, 1) as f32,
        at(2, 1) as f32,
        at(0, 2) as f32,
        at(1, 2) as f32,
        at(2, 2) as f32,
    ]);
    if r.determinant() <= 0.0 {
        return Err("the rotation of a pose matrix is a reflection (determinant -1)".into());
    }
    let q = Quat::from_mat3(&r).normalize();
    Ok(Pose::from_parts(
        Vec3::new(at(0, 3) as f32, at(1, 3) as f32, at(2, 3) as f32),
        q,
    ))
}

/// A pose as its row `[x, y, z, qx, qy, qz, qw]`.
pub fn pose_to_row(p: &Pose) -> [f64; 7] {
    let t = p.translation;
    let q = p.rotation;
    [
        f64::from(t.x),
        f64::from(t.y),
        f64::from(t.z),
        f64::from(q.x),
        f64::from(q.y),
        f64::from(q.z),
        f64::from(q.w),
    ]
}

/// Reads one pose from its numbers.
type PoseParser = fn(&[f64]) -> Result<Pose, String>;

/// A pose as its 4 × 4 homogeneous matrix, row-major.
pub fn pose_to_matrix(p: &Pose) -> [f64; 16] {
    let r = Mat3::from_quat(p.rotation);
    let t = p.translation;
    let mut m = [0.0; 16];
    for i in 0..3 {
        for j in 0..3 {
            m[4 * i + j] = f64::from(r.col(j)[i]);
        }
    }
    m[3] = f64::from(t.x);
    m[7] = f64::from(t.y);
    m[11] = f64::from(t.z);
    m[15] = 1.0;
    m
}

/// Poses from a flat array of `shape` (`(M, 7)` rows or `(M, 4, 4)` matrices); errors name
/// the grasp at fault.
pub fn poses(shape: &[usize], data: &[f64], what: &str) -> Result<Vec<Pose>, String> {
    let (stride, parse): (usize, PoseParser) = match shape {
        [_, 7] => (7, pose_from_row),
        [_, 4, 4] => (16, pose_from_matrix),
        _ => {
            return Err(format!(
                "{what} must be an (M, 7) array of position + quaternion xyzw or an (M, 4, 4) array of matrices, got shape {shape:?}"
            ));
        }
    };
    data.chunks_exact(stride)
        .enumerate()
        .map(|(i, c)| parse(c).map_err(|e| format!("{what} {i}: {e}")))
        .collect()
}

/// One pose from a `(7,)` row or a `(4, 4)` matrix.
pub fn pose(shape: &[usize], data: &[f64], what: &str) -> Result<Pose, String> {
    match shape {
        [7] => pose_from_row(data),
        [4, 4] => pose_from_matrix(data),
        _ => Err(format!(
            "{what} must be a (7,) position + quaternion xyzw or a (4, 4) matrix, got shape {shape:?}"
        )),
    }
    .map_err(|e| format!("{what}: {e}"))
}

/// A finite point from 3 numbers.
pub fn vec3(data: &[f64], what: &str) -> Result<Vec3, String> {
    match data {
        [x, y, z] if data.iter().all(|v| v.is_finite()) => {
            Ok(Vec3::new(*x as f32, *y as f32, *z as f32))
        }
        _ => Err(format!("{what} must be 3 finite numbers, got {data:?}")),
    }
}

/// A cloud view from an `(N, 3)` array (metres, the grasps' frame) and the sensor origin;
/// rows with a non-finite coordinate (a depth camera's no-return) are skipped. Returns the
/// view and how many rows were skipped.
pub fn cloud(shape: &[usize], data: &[f64], origin: Vec3) -> Result<(View, usize), String> {
    if !matches!(shape, [_, 3]) {
        return Err(format!(
            "points must be an (N, 3) array, got shape {shape:?}"
        ));
    }
    let mut skipped = 0;
    let points = data
        .chunks_exact(3)
        .filter_map(|p| {
            if p.iter().all(|v| v.is_finite()) {
                Some(Vec3::new(p[0] as f32, p[1] as f32, p[2] as f32))
            } else {
                skipped += 1;
                None
            }
        })
        .collect();
    Ok((View::Cloud { points, origin }, skipped))
}

/// A depth view from an `(H, W)` image of depths along the optical axis (metres; 0 or
/// non-finite: no return), the camera `[fx, fy, cx, cy]` (pixels) and `world_from_camera`
/// (optical frame: x right, y down, z forward).
pub fn depth(
    shape: &[usize],
    data: &[f64],
    k: [f64; 4],
    world_from_camera: Pose,
) -> Result<View, String> {
    let [h, w] = shape else {
        return Err(format!(
            "depth must be an (H, W) array, got shape {shape:?}"
        ));
    };
    let intrinsics = Intrinsics {
        width: u32::try_from(*w).map_err(|_| format!("depth image width {w} is too large"))?,
        height: u32::try_from(*h).map_err(|_| format!("depth image height {h} is too large"))?,
        fx: k[0] as f32,
        fy: k[1] as f32,
        cx: k[2] as f32,
        cy: k[3] as f32,
    };
    intrinsics.validate().map_err(|e| e.to_string())?;
    let depth_m = data
        .iter()
        .map(|&d| {
            if d.is_finite() && d > 0.0 {
                d as f32
            } else {
                0.0
            }
        })
        .collect();
    Ok(View::Depth {
        image: DepthImage {
            intrinsics,
            depth_m,
        },
        world_from_camera,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_matrix_and_its_row_are_the_same_pose() {
        let q = Quat::from_axis_angle(Vec3::new(1.0, 2.0, 3.0).normalize(), 0.7);
        let t = Vec3::new(0.1, -0.2, 0.3);
        let row = [
            0.1,
            -0.2,
            0.3,
            f64::from(q.x),
            f64::from(q.y),
            f64::from(q.z),
            f64::from(q.w),
        ];
        let a = pose_from_row(&row).expect("row");
        let r = Mat3::from_quat(q);
        let mut m = [0.0; 16];
        for i in 0..3 {
            for j in 0..3 {
                m[4 * i + j] = f64::from(r.col(j)[i]);
            }
        }
        m[3] = 0.1;
        m[7] = -0.2;
        m[11] = 0.3;
        m[15] = 1.0;
        let b = pose_from_matrix(&m).expect("matrix");
        assert!((a.translation - t).length() < 1e-6);
        assert!((b.translation - t).length() < 1e-6);
        assert!(a.rotation.dot(b.rotation).abs() > 1.0 - 1e-6);
        let back_m = pose_to_matrix(&b);
        for (x, y) in back_m.iter().zip(&m) {
            assert!((x - y).abs() < 1e-6);
        }
        let back = pose_to_row(&a);
        for (x, y) in back.iter().zip(&row) {
            assert!((x - y).abs() < 1e-6);
        }
    }

    #[test]
    fn bad_poses_are_refused_with_the_reason() {
        let e = pose_from_row(&[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 2.0]).expect_err("norm 2");
        assert!(e.contains("unit quaternion"), "{e}");
        let e = pose_from_row(&[f64::NAN, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]).expect_err("nan");
        assert!(e.contains("non-finite"), "{e}");
        let mut m = [0.0; 16];
        m[0] = 1.0;
        m[5] = 1.0;
        m[10] = -1.0;
        m[15] = 1.0;
        let e = pose_from_matrix(&m).expect_err("reflection");
        assert!(e.contains("reflection"), "{e}");
        m[10] = 2.0;
        let e = pose_from_matrix(&m).expect_err("scale");
        assert!(e.contains("orthonormal"), "{e}");
        let e = poses(&[2, 6], &[0.0; 12], "grasps").expect_err("shape");
        assert!(e.contains("(M, 7)"), "{e}");
        let e = poses(&[1, 7], &[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.5], "grasps").expect_err("q");
        assert!(e.starts_with("grasps 0: "), "{e}");
    }

    #[test]
    fn clouds_skip_non_finite_rows_and_depth_checks_the_camera() {
        let (v, skipped) =
            cloud(&[2, 3], &[0.0, 0.0, 1.0, f64::NAN, 0.0, 0.0], Vec3::ZERO).expect("cloud");
        assert_eq!(skipped, 1);
        assert!(matches!(v, View::Cloud { ref points, .. } if points.len() == 1));
        let e = depth(&[2, 2], &[1.0; 4], [0.0, 1.0, 1.0, 1.0], Pose::IDENTITY).expect_err("fx 0");
        assert!(e.contains("intrinsics"), "{e}");
    }
}
