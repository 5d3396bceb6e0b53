//! Sensor messages into graspmatch's views, and poses between ROS and graspmatch.
//!
//! Every check is made before a byte is trusted: field offsets and sizes against the point
//! step, the data length against the rows, the image encoding and step against its size.
//! A message that fails one is refused with a one-line reason, never read past its end.

use glam::Vec3;
use graspmatch_geometry::Pose;
use graspmatch_sensor::{DepthImage, Intrinsics, PoseJson};

use crate::msgs::{self, CameraInfo, Image, PointCloud2, PointField};

/// Why a message cannot be used.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct ConvertError(pub String);

fn bad<T>(msg: String) -> Result<T, ConvertError> {
    Err(ConvertError(msg))
}

/// The returns of a cloud, in its frame, metres.
#[derive(Debug, Clone, PartialEq)]
pub struct CloudPoints {
    /// The finite points, in message order.
    pub points: Vec<Vec3>,
    /// Points left out for a NaN or infinite coordinate.
    pub skipped: usize,
}

/// How one coordinate is stored.
#[derive(Debug, Clone, Copy)]
struct Coord {
    offset: usize,
    double: bool,
}

fn coord(cloud: &PointCloud2, name: &str) -> Result<Coord, ConvertError> {
    let Some(f) = cloud.fields.iter().find(|f| f.name == name) else {
        return bad(format!("PointCloud2 has no '{name}' field"));
    };
    let (double, size) = match f.datatype {
        PointField::FLOAT32 => (false, 4),
        PointField::FLOAT64 => (true, 8),
        t => {
            return bad(format!(
                "PointCloud2 field '{name}' has datatype {t}: only FLOAT32 (7) and FLOAT64 (8) are read"
            ));
        }
    };
    let end = f.offset as u64 + size;
    if end > cloud.point_step as u64 {
        return bad(format!(
            "PointCloud2 field '{name}' ends at byte {end}, past the point step {}",
            cloud.point_step
        ));
    }
    Ok(Coord {
        offset: f.offset as usize,
        double,
    })
}

fn read(bytes: &[u8], c: Coord, big: bool) -> f32 {
    // The bounds are checked once per cloud (the field within the point step, every point
    // within the data), so these slices are in range.
    if c.double {
        let mut b = [0u8; 8];
        b.copy_from_slice(&bytes[c.offset..c.offset + 8]);
        (if big {
            f64::from_be_bytes(b)
        } else {
            f64::from_le_bytes(b)
        }) as f32
    } else {
        let mut b = [0u8; 4];
        b.copy_from_slice(&bytes[c.offset..c.offset + 4]);
        if big {
            f32::from_be_bytes(b)
        } else {
            f32::from_le_bytes(b)
        }
    }
}

/// The points of `cloud` (organised or not; `x`, `y`, `z` as float32 or float64 at any
/// offsets, either byte order), NaN and infinite points skipped.
pub fn cloud_points(cloud: &PointCloud2) -> Result<CloudPoints, ConvertError> {
    let [x, y, z] = [coord(cloud, "x")?, coord(cloud, "y")?, coord(cloud, "z")?];
    let step = cloud.point_step as usize;
    if step == 0 {
        return bad("PointCloud2 point_step is 0".into());
    }
    let (w, h) = (cloud.width as u64, cloud.height as u64);
    if (cloud.row_step as u64) < w * step as u64 {
        return bad(format!(
            "PointCloud2 row_step {} is less than width {} × point_step {step}",
            cloud.row_step, cloud.width
        ));
    }
    let need = cloud.row_step as u64 * h;
    if (cloud.data.len() as u64) < need {
        return bad(format!(
            "PointCloud2 has {} data bytes, its {h} rows of {} bytes need {need}",
            cloud.data.len(),
            cloud.row_step
        ));
    }
    let big = cloud.is_bigendian;
    let mut points = Vec::with_capacity((w * h) as usize);
    let mut skipped = 0;
    for row in 0..h as usize {
        let start = row * cloud.row_step as usize;
        let row_bytes = &cloud.data[start..start + w as usize * step];
        for p in row_bytes.chunks_exact(step) {
            let v = Vec3::new(read(p, x, big), read(p, y, big), read(p, z, big));
            if v.is_finite() {
                points.push(v);
            } else {
                skipped += 1;
            }
        }
    }
    Ok(CloudPoints { points, skipped })
}

/// The camera of `info` (the `K` matrix; no distortion is modelled).
pub fn intrinsics(info: &CameraInfo) -> Result<Intrinsics, ConvertError> {
    let k = info.k;
    let i = Intrinsics {
        width: info.width,
        height: info.height,
        fx: k[0] as f32,
        fy: k[4] as f32,
        cx: k[2] as f32,
        cy: k[5] as f32,
    };
    i.validate()
        .map_err(|e| ConvertError(format!("CameraInfo: {e}")))?;
    Ok(i)
}

/// The depth image of `image` with the camera `intrinsics`: `16UC1` millimetres (0: no
/// return) or `32FC1` metres (NaN, infinite or non-positive: no return).
pub fn depth_image(image: &Image, intrinsics: &Intrinsics) -> Result<DepthImage, ConvertError> {
    if image.width != intrinsics.width || image.height != intrinsics.height {
        return bad(format!(
            "depth Image is {} × {}, its CameraInfo says {} × {}",
            image.width, image.height, intrinsics.width, intrinsics.height
        ));
    }
    let size = match image.encoding.as_str() {
        "16UC1" | "mono16" => 2u64,
        "32FC1" => 4,
        e => {
            return bad(format!(
                "depth Image encoding '{e}': only 16UC1 (millimetres) and 32FC1 (metres) are read"
            ));
        }
    };
    let (w, h) = (image.width as u64, image.height as u64);
    if (image.step as u64) < w * size {
        return bad(format!(
            "depth Image step {} is less than width {} × {size} bytes",
            image.step, image.width
        ));
    }
    if (image.data.len() as u64) < image.step as u64 * h {
        return bad(format!(
            "depth Image has {} data bytes, {h} rows of {} need {}",
            image.data.len(),
            image.step,
            image.step as u64 * h
        ));
    }
    let big = image.is_bigendian != 0;
    let mut depth_m = Vec::with_capacity((w * h) as usize);
    for row in 0..h as usize {
        let start = row * image.step as usize;
        let bytes = &image.data[start..start + (w * size) as usize];
        if size == 2 {
            depth_m.extend(bytes.chunks_exact(2).map(|b| {
                let v = if big {
                    u16::from_be_bytes([b[0], b[1]])
                } else {
                    u16::from_le_bytes([b[0], b[1]])
                };
                // As a 16-bit depth PNG is read, so that both give the same metres.
                v as f32 * 0.001
            }));
        } else {
            depth_m.extend(bytes.chunks_exact(4).map(|b| {
                let b = [b[0], b[1], b[2], b[3]];
                let v = if big {
                    f32::from_be_bytes(b)
                } else {
                    f32::from_le_bytes(b)
                };
                if v.is_finite() && v > 0.0 { v } else { 0.0 }
            }));
        }
    }
    Ok(DepthImage {
        intrinsics: *intrinsics,
        depth_m,
    })
}

/// A ROS pose as graspmatch's, with the interface's checks (finite, unit quaternion).
pub fn pose_from_msg(p: &msgs::Pose) -> Result<Pose, ConvertError> {
    PoseJson {
        position: [p.position.x, p.position.y, p.position.z],
        orientation: [
            p.orientation.x,
            p.orientation.y,
            p.orientation.z,
            p.orientation.w,
        ],
    }
    .to_pose()
    .map_err(ConvertError)
}

/// A ROS transform as a pose (the child's in the parent).
pub fn pose_from_transform(t: &msgs::Transform) -> Result<Pose, ConvertError> {
    pose_from_msg(&msgs::Pose {
        position: t.translation,
        orientation: t.rotation,
    })
}

/// graspmatch's pose as a ROS one.
pub fn pose_to_msg(p: &Pose) -> msgs::Pose {
    let j = PoseJson::from_pose(p);
    msgs::Pose {
        position: msgs::Point {
            x: j.position[0],
            y: j.position[1],
            z: j.position[2],
        },
        orientation: msgs::Quaternion {
            x: j.orientation[0],
            y: j.orientation[1],
            z: j.orientation[2],
            w: j.orientation[3],
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// A cloud of `points` with each coordinate at `offsets` as f64 where `double`, in the
    /// byte order `big`, `pad` bytes after each point and `row_pad` after each row of
    /// `width` points (the last row may be short: filled with NaN points).
    fn encode(
        points: &[[f32; 3]],
        offsets: [u32; 3],
        double: [bool; 3],
        big: bool,
        width: usize,
        row_pad: usize,
    ) -> PointCloud2 {
        let step = (0..3)
            .map(|a| offsets[a] + if double[a] { 8 } else { 4 })
            .max()
            .unwrap_or(0) as usize;
        let width = width.max(1);
        let height = points.len().div_ceil(width);
        let row_step = width * step + row_pad;
        let mut data = vec![0xAB; row_step * height];
        for i in 0..width * height {
            let p = points.get(i).copied().unwrap_or([f32::NAN; 3]);
            let at = (i / width) * row_step + (i % width) * step;
            for a in 0..3 {
                let o = at + offsets[a] as usize;
                if double[a] {
                    let v = p[a] as f64;
                    let b = if big {
                        v.to_be_bytes()
                    } else {
                        v.to_le_bytes()
                    };
                    data[o..o + 8].copy_from_slice(&b);
                } else {
                    let b = if big {
                        p[a].to_be_bytes()
                    } else {
                        p[a].to_le_bytes()
                    };
                    data[o..o + 4].copy_from_slice(&b);
                }
            }
        }
        let fields = ["x", "y", "z"]
            .iter()
            .enumerate()
            .map(|(a, n)| PointField {
                name: n.to_string(),
                offset: offsets[a],
                datatype: if double[a] {
                    PointField::FLOAT64
                } else {
                    PointField::FLOAT32
                },
                count: 1,
            })
            .collect();
        PointCloud2 {
            height: height as u32,
            width: width as u32,
            fields,
            is_bigendian: big,
            point_step: step as u32,
            row_step: row_step as u32,
            data,
            ..PointCloud2::default()
        }
    }

    proptest! {
        /// Any layout reads back the finite points in order, the others counted skipped.
        #[test]
        fn any_layout_reads_back_its_finite_points(
            points in proptest::collection::vec(
                prop_oneof![
                    4 => proptest::array::uniform3(-5.0f32..5.0),
                    1 => Just([f32::NAN, 0.0, 1.0]),
                ],
                0..60,
            ),
            slots in Just([0u32, 1, 2]).prop_shuffle(),
            gap in 0u32..6,
            double in proptest::array::uniform3(any::<bool>()),
            big in any::<bool>(),
            width in 1usize..9,
            row_pad in 0usize..5,
        ) {
            // Coordinates in shuffled slots of 8 bytes plus a gap: any order and offsets.
            let offsets = slots.map(|s| s * (8 + gap));
            let cloud = encode(&points, offsets, double, big, width, row_pad);
            let got = cloud_points(&cloud).expect("decoded");
            let want: Vec<Vec3> = points
                .iter()
                .map(|p| Vec3::from(*p))
                .filter(|v| v.is_finite())
                .collect();
            prop_assert_eq!(&got.points, &want);
            let total = cloud.width as usize * cloud.height as usize;
            prop_assert_eq!(got.skipped, total - want.len());
        }
    }

    #[test]
    fn clouds_whose_layout_does_not_fit_are_refused_with_the_reason() {
        let ok = encode(&[[1.0, 2.0, 3.0]; 4], [0, 4, 8], [false; 3], false, 2, 0);
        assert_eq!(cloud_points(&ok).expect("ok").points.len(), 4);
        let cases: Vec<(PointCloud2, &str)> = vec![
            (
                {
                    let mut c = ok.clone();
                    c.data.truncate(10);
                    c
                },
                "data bytes",
            ),
            (
                {
                    let mut c = ok.clone();
                    c.point_step = 8;
                    c
                },
                "point step",
            ),
            (
                {
                    let mut c = ok.clone();
                    c.point_step = 0;
                    c.fields.clear();
                    c
                },
                "no 'x'",
            ),
            (
                {
                    let mut c = ok.clone();
                    c.fields[2].datatype = 2;
                    c
                },
                "datatype 2",
            ),
            (
                {
                    let mut c = ok.clone();
                    c.row_step = 4;
                    c
                },
                "row_step",
            ),
            (
                {
                    let mut c = ok.clone();
                    c.height = u32::MAX;
                    c.width = u32::MAX;
                    c
                },
                "row_step",
            ),
        ];
        for (c, says) in cases {
            let e = cloud_points(&c).expect_err(says);
            assert!(e.0.contains(says), "{says}: {e}");
        }
    }

    #[test]
    fn depth_images_read_as_the_png_path_reads_them() {
        let info = CameraInfo {
            width: 3,
            height: 2,
            k: [500.0, 0.0, 1.5, 0.0, 500.0, 1.0, 0.0, 0.0, 1.0],
            ..CameraInfo::default()
        };
        let cam = intrinsics(&info).expect("camera");
        assert_eq!((cam.fx, cam.cx, cam.cy), (500.0, 1.5, 1.0));
        let mm: [u16; 6] = [0, 1, 500, 1000, 65535, 1234];
        let mut data: Vec<u8> = mm.iter().flat_map(|v| v.to_le_bytes()).collect();
        // Two bytes of row padding.
        data.splice(6..6, [9, 9]);
        data.extend([9, 9]);
        let img = Image {
            width: 3,
            height: 2,
            encoding: "16UC1".into(),
            step: 8,
            data,
            ..Image::default()
        };
        let d = depth_image(&img, &cam).expect("depth");
        let want: Vec<f32> = mm.iter().map(|&v| v as f32 * 0.001).collect();
        assert_eq!(d.depth_m, want);
        let metres = [0.5f32, f32::NAN, -1.0, 2.0, f32::INFINITY, 0.25];
        let img = Image {
            width: 3,
            height: 2,
            encoding: "32FC1".into(),
            is_bigendian: 1,
            step: 12,
            data: metres.iter().flat_map(|v| v.to_be_bytes()).collect(),
            ..Image::default()
        };
        let d = depth_image(&img, &cam).expect("depth");
        assert_eq!(d.depth_m, vec![0.5, 0.0, 0.0, 2.0, 0.0, 0.25]);
        let mut bad = img.clone();
        bad.encoding = "rgb8".into();
        assert!(depth_image(&bad, &cam).expect_err("rgb").0.contains("rgb8"));
        let mut bad = img.clone();
        bad.data.truncate(20);
        assert!(
            depth_image(&bad, &cam)
                .expect_err("short")
                .0
                .contains("data bytes")
        );
        let mut bad = img;
        bad.width = 4;
        assert!(
            depth_image(&bad, &cam)
                .expect_err("size")
                .0
                .contains("CameraInfo")
        );
        assert!(intrinsics(&CameraInfo::default()).is_err());
    }

    #[test]
    fn poses_round_trip_and_bad_quaternions_are_refused() {
        let p = pose_from_msg(&msgs::Pose {
            position: msgs::Point {
                x: 0.1,
                y: -0.2,
                z: 0.3,
            },
            orientation: msgs::Quaternion {
                x: 0.0,
                y: std::f64::consts::FRAC_1_SQRT_2,
                z: 0.0,
                w: std::f64::consts::FRAC_1_SQRT_2,
            },
        })
        .expect("pose");
        let back = pose_from_msg(&pose_to_msg(&p)).expect("back");
        assert_eq!(p, back);
        let e = pose_from_msg(&msgs::Pose {
            orientation: msgs::Quaternion {
                x: 0.0,
                y: 0.0,
                z: 0.0,
                w: 2.0,
            },
            ..msgs::Pose::default()
        })
        .expect_err("norm 2");
        assert!(e.0.contains("unit quaternion"), "{e}");
    }
}
