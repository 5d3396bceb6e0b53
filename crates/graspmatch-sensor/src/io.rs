//! Sensor files: PCD v0.7 and PLY point clouds, 16-bit depth PNGs, and the JSON files of
//! intrinsics and poses. Every reader checks its input and names the file in its errors;
//! third-party parsers are additionally guarded so that no input can panic the caller.

use std::path::Path;

use glam::{Quat, Vec3};
use graspmatch_geometry::Pose;

use crate::camera::{DepthImage, Intrinsics, PoseJson};
use crate::error::SensorError;

/// Most points a cloud file may declare (a sanity bound against garbage headers).
pub const MAX_POINTS: u64 = 50_000_000;

/// A point cloud as read from a file.
#[derive(Debug, Clone, PartialEq)]
pub struct CloudFile {
    /// Finite points, in the file's frame, metres.
    pub points: Vec<Vec3>,
    /// The sensor pose in the cloud's frame, if the file says (PCD `VIEWPOINT`).
    pub viewpoint: Option<Pose>,
    /// Points skipped because a coordinate was not finite (NaNs of organised clouds).
    pub skipped: usize,
}

fn io_err(path: &Path) -> impl Fn(std::io::Error) -> SensorError + '_ {
    move |source| SensorError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Runs a third-party parser, turning a panic into an error naming the file.
fn guarded<T>(path: &Path, f: impl FnOnce() -> Result<T, SensorError>) -> Result<T, SensorError> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)).unwrap_or_else(|_| {
        Err(SensorError::bad(
            path,
            "malformed file (the parser gave up)",
        ))
    })
}

/// Reads a point cloud, PCD or PLY by extension.
pub fn read_cloud(path: &Path) -> Result<CloudFile, SensorError> {
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    let cloud = match ext.as_str() {
        "pcd" => guarded(path, || read_pcd(path))?,
        "ply" => guarded(path, || read_ply(path))?,
        _ => {
            return Err(SensorError::bad(
                path,
                "not a point cloud file this reads (.pcd, .ply)",
            ));
        }
    };
    if cloud.points.is_empty() {
        return Err(SensorError::bad(path, "the cloud has no finite point"));
    }
    Ok(cloud)
}

/// Whether the PCD header (the lines before `DATA`) has a `VIEWPOINT` line.
fn header_has_viewpoint(path: &Path) -> Result<bool, SensorError> {
    use std::io::{BufRead, Read};
    let file = std::fs::File::open(path).map_err(io_err(path))?;
    // A header is a few hundred bytes; 64 KiB bounds the search on a file without DATA.
    let reader = std::io::BufReader::new(file.take(64 * 1024));
    for line in reader.split(b'\n') {
        let line = line.map_err(io_err(path))?;
        let line = String::from_utf8_lossy(&line);
        let word = line.split_whitespace().next().unwrap_or("");
        if word.eq_ignore_ascii_case("VIEWPOINT") {
            return Ok(true);
        }
        if word.eq_ignore_ascii_case("DATA") {
            break;
        }
    }
    Ok(false)
}

fn read_pcd(path: &Path) -> Result<CloudFile, SensorError> {
    use pcd_rs::{DataKind, DynReader, Field, PcdMeta};
    let meta = PcdMeta::from_path(path)
        .map_err(|e| SensorError::bad(path, format!("bad PCD header: {e}")))?;
    if meta.num_points > MAX_POINTS {
        return Err(SensorError::bad(
            path,
            format!(
                "{} points declared, more than {MAX_POINTS}",
                meta.num_points
            ),
        ));
    }
    let names: Vec<&str> = meta
        .field_defs
        .fields
        .iter()
        .map(|f| f.name.as_str())
        .collect();
    let find = |n: &str| names.iter().position(|&x| x == n);
    let (Some(ix), Some(iy), Some(iz)) = (find("x"), find("y"), find("z")) else {
        return Err(SensorError::bad(
            path,
            format!("no x, y, z fields (fields: {})", names.join(" ")),
        ));
    };
    // Check the body's size against the header before the parser allocates for it.
    let point_bytes: u64 = meta
        .field_defs
        .fields
        .iter()
        .map(|f| f.kind.byte_size() as u64 * f.count)
        .sum();
    let file_len = std::fs::metadata(path).map_err(io_err(path))?.len();
    let body_needed = match meta.data {
        DataKind::Ascii => meta.num_points, // at least a byte a point
        DataKind::Binary => meta.num_points * point_bytes,
        DataKind::BinaryCompressed => 8,
    };
    if body_needed > file_len {
        return Err(SensorError::bad(
            path,
            format!(
                "truncated: {} points declared, the file has {file_len} bytes",
                meta.num_points
            ),
        ));
    }
    if meta.data == DataKind::BinaryCompressed {
        let bytes = std::fs::read(path).map_err(io_err(path))?;
        let header_end =
            find_data_line_end(&bytes).ok_or_else(|| SensorError::bad(path, "no DATA line"))?;
        let rest = &bytes[header_end..];
        if rest.len() < 8 {
            return Err(SensorError::bad(path, "truncated compressed data"));
        }
        let compressed = u32::from_le_bytes([rest[0], rest[1], rest[2], rest[3]]) as u64;
        let uncompressed = u32::from_le_bytes([rest[4], rest[5], rest[6], rest[7]]) as u64;
        if compressed + 8 > rest.len() as u64 || uncompressed != meta.num_points * point_bytes {
            return Err(SensorError::bad(
                path,
                "compressed data sizes disagree with the header",
            ));
        }
    }
    let vp = &meta.viewpoint;
    // The PCD format makes VIEWPOINT optional and its parser fills in the origin when it is
    // absent: a cloud carved from a guessed origin would be wrong, so absent means unknown.
    let viewpoint = if !header_has_viewpoint(path)? {
        None
    } else {
        let q = Quat::from_xyzw(vp.qx as f32, vp.qy as f32, vp.qz as f32, vp.qw as f32);
        let t = Vec3::new(vp.tx as f32, vp.ty as f32, vp.tz as f32);
        if !(q.is_finite() && t.is_finite()) || (q.length() - 1.0).abs() > 1e-3 {
            return Err(SensorError::bad(
                path,
                "VIEWPOINT is not a position and a unit quaternion",
            ));
        }
        Some(Pose::from_parts(t, q.normalize()))
    };
    let reader =
        DynReader::open(path).map_err(|e| SensorError::bad(path, format!("bad PCD file: {e}")))?;
    let scalar = |f: &Field| -> Option<f64> {
        Some(match f {
            Field::F32(v) => *v.first()? as f64,
            Field::F64(v) => *v.first()?,
            Field::I8(v) => *v.first()? as f64,
            Field::I16(v) => *v.first()? as f64,
            Field::I32(v) => *v.first()? as f64,
            Field::I64(v) => *v.first()? as f64,
            Field::U8(v) => *v.first()? as f64,
            Field::U16(v) => *v.first()? as f64,
            Field::U32(v) => *v.first()? as f64,
            Field::U64(v) => *v.first()? as f64,
        })
    };
    let mut points = Vec::with_capacity(meta.num_points.min(1 << 24) as usize);
    let mut skipped = 0;
    for (i, rec) in reader.enumerate() {
        let rec = rec.map_err(|e| SensorError::bad(path, format!("point {i}: {e}")))?;
        let get = |k: usize| rec.0.get(k).and_then(scalar);
        match (get(ix), get(iy), get(iz)) {
            (Some(x), Some(y), Some(z)) if x.is_finite() && y.is_finite() && z.is_finite() => {
                points.push(Vec3::new(x as f32, y as f32, z as f32))
            }
            (Some(_), Some(_), Some(_)) => skipped += 1,
            _ => {
                return Err(SensorError::bad(
                    path,
                    format!("point {i} has no numeric x, y, z"),
                ));
            }
        }
    }
    if (points.len() + skipped) as u64 != meta.num_points {
        return Err(SensorError::bad(
            path,
            format!(
                "{} points read, {} declared",
                points.len() + skipped,
                meta.num_points
            ),
        ));
    }
    Ok(CloudFile {
        points,
        viewpoint,
        skipped,
    })
}

/// Where the bytes after the `DATA ...` header line start.
fn find_data_line_end(bytes: &[u8]) -> Option<usize> {
    let mut start = 0;
    while start < bytes.len() {
        let end = bytes[start..]
            .iter()
            .position(|&b| b == b'\n')
            .map_or(bytes.len(), |p| start + p);
        if bytes[start..end].starts_with(b"DATA") {
            return Some((end + 1).min(bytes.len()));
        }
        start = end + 1;
    }
    None
}

fn read_ply(path: &Path) -> Result<CloudFile, SensorError> {
    use ply_rs_bw::parser::Parser;
    use ply_rs_bw::ply::{DefaultElement, Property};
    let f = std::fs::File::open(path).map_err(io_err(path))?;
    let mut r = std::io::BufReader::new(f);
    let ply = Parser::<DefaultElement>::new()
        .read_ply(&mut r)
        .map_err(|e| SensorError::bad(path, format!("bad PLY file: {e}")))?;
    let verts = ply
        .payload
        .get("vertex")
        .ok_or_else(|| SensorError::bad(path, "no vertex element"))?;
    let num = |p: Option<&Property>| graspmatch_geometry::mesh::ply_number(p?);
    let mut points = Vec::with_capacity(verts.len());
    let mut skipped = 0;
    for (i, v) in verts.iter().enumerate() {
        match (num(v.get("x")), num(v.get("y")), num(v.get("z"))) {
            (Some(x), Some(y), Some(z)) if x.is_finite() && y.is_finite() && z.is_finite() => {
                points.push(Vec3::new(x as f32, y as f32, z as f32))
            }
            (Some(_), Some(_), Some(_)) => skipped += 1,
            _ => {
                return Err(SensorError::bad(
                    path,
                    format!("vertex {i} has no numeric x, y, z"),
                ));
            }
        }
    }
    Ok(CloudFile {
        points,
        viewpoint: None,
        skipped,
    })
}

/// Writes `points` as a binary PCD v0.7 file (fields `x y z`, `VIEWPOINT` from
/// `viewpoint`), atomically.
pub fn write_pcd(path: &Path, points: &[Vec3], viewpoint: &Pose) -> Result<(), SensorError> {
    let t = viewpoint.translation;
    let q = viewpoint.rotation;
    let mut bytes = format!(
        "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH {}\nHEIGHT 1\nVIEWPOINT {} {} {} {} {} {} {}\nPOINTS {}\nDATA binary\n",
        points.len(),
        t.x,
        t.y,
        t.z,
        q.w,
        q.x,
        q.y,
        q.z,
        points.len()
    )
    .into_bytes();
    for p in points {
        for c in p.to_array() {
            bytes.extend_from_slice(&c.to_le_bytes());
        }
    }
    write_atomic(path, &bytes)
}

/// Reads a 16-bit greyscale PNG of depths in units of `depth_scale_m` metres (0.001 for
/// millimetres; 0 = no return), checked against `intrinsics`.
pub fn read_depth_png(
    path: &Path,
    intrinsics: &Intrinsics,
    depth_scale_m: f32,
) -> Result<DepthImage, SensorError> {
    intrinsics.validate()?;
    if !(depth_scale_m.is_finite() && depth_scale_m > 0.0) {
        return Err(SensorError::Invalid(format!(
            "depth scale must be positive, got {depth_scale_m}"
        )));
    }
    let depths = guarded(path, || {
        read_gray16(path, (intrinsics.width, intrinsics.height))
    })?;
    Ok(DepthImage {
        intrinsics: *intrinsics,
        depth_m: depths
            .into_iter()
            .map(|d| d as f32 * depth_scale_m)
            .collect(),
    })
}

/// The samples of a 16-bit greyscale PNG of `(width, height)` pixels; any other PNG is
/// refused, naming its size, or its colour type and bit depth. The size is checked from the
/// header before the pixels' memory is allocated (a header can claim any size).
fn read_gray16(path: &Path, (width, height): (u32, u32)) -> Result<Vec<u16>, SensorError> {
    let file = std::fs::File::open(path).map_err(io_err(path))?;
    let bad = |what: String| SensorError::bad(path, what);
    let mut decoder = png::Decoder::new(std::io::BufReader::new(file));
    // The samples as stored (16 bits kept; no palette or gamma expansion).
    decoder.set_transformations(png::Transformations::IDENTITY);
    let mut reader = decoder
        .read_info()
        .map_err(|e| bad(format!("not a readable PNG: {e}")))?;
    let info = reader.info();
    if (info.width, info.height) != (width, height) {
        return Err(bad(format!(
            "{} × {} pixels, the intrinsics say {width} × {height}",
            info.width, info.height
        )));
    }
    let (color, depth) = reader.output_color_type();
    if (color, depth) != (png::ColorType::Grayscale, png::BitDepth::Sixteen) {
        return Err(bad(format!(
            "a depth image must be 16-bit greyscale, this is {color:?} with {} bits a sample",
            depth as u8
        )));
    }
    let size = reader
        .output_buffer_size()
        .ok_or_else(|| bad("the image is too large".into()))?;
    let mut buf = vec![0u8; size];
    let frame = reader
        .next_frame(&mut buf)
        .map_err(|e| bad(format!("not a readable PNG: {e}")))?;
    Ok(buf[..frame.buffer_size()]
        .chunks_exact(2)
        .map(|b| u16::from_be_bytes([b[0], b[1]]))
        .collect())
}

/// Writes a depth image as a 16-bit PNG in millimetres, atomically.
pub fn write_depth_png(path: &Path, image: &DepthImage) -> Result<(), SensorError> {
    let i = image.intrinsics;
    let data: Vec<u16> = image
        .depth_m
        .iter()
        .map(|&d| (d * 1000.0).round().clamp(0.0, 65535.0) as u16)
        .collect();
    if data.len() != i.width as usize * i.height as usize {
        return Err(SensorError::Invalid(
            "depth image size does not match its intrinsics".into(),
        ));
    }
    let mut bytes = Vec::new();
    let mut encode = || -> Result<(), png::EncodingError> {
        let mut enc = png::Encoder::new(&mut bytes, i.width, i.height);
        enc.set_color(png::ColorType::Grayscale);
        enc.set_depth(png::BitDepth::Sixteen);
        let mut writer = enc.write_header()?;
        let be: Vec<u8> = data.iter().flat_map(|d| d.to_be_bytes()).collect();
        writer.write_image_data(&be)?;
        writer.finish()
    };
    encode().map_err(|e| SensorError::Invalid(format!("PNG encoding failed: {e}")))?;
    write_atomic(path, &bytes)
}

/// Reads a JSON file into `T`, naming the file in errors.
pub fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T, SensorError> {
    let text = std::fs::read_to_string(path).map_err(io_err(path))?;
    serde_json::from_str(&text).map_err(|e| SensorError::bad(path, format!("{e}")))
}

/// Reads intrinsics JSON (`{"width", "height", "fx", "fy", "cx", "cy"}`), validated.
pub fn read_intrinsics(path: &Path) -> Result<Intrinsics, SensorError> {
    let i: Intrinsics = read_json(path)?;
    i.validate()
        .map_err(|e| SensorError::bad(path, e.to_string()))?;
    Ok(i)
}

/// Reads a pose JSON (`{"position", "orientation"}`), validated.
pub fn read_pose(path: &Path) -> Result<Pose, SensorError> {
    let p: PoseJson = read_json(path)?;
    p.to_pose().map_err(|e| SensorError::bad(path, e))
}

/// Writes `value` as pretty JSON, atomically.
pub fn write_json<T: serde::Serialize>(path: &Path, value: &T) -> Result<(), SensorError> {
    let bytes =
        serde_json::to_vec_pretty(value).map_err(|e| SensorError::Invalid(e.to_string()))?;
    write_atomic(path, &bytes)
}

/// Writes `bytes` to `path` through a temporary file in the same folder and a rename
/// ([`graspmatch_geometry::atomic::write_atomic`]).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), SensorError> {
    graspmatch_geometry::atomic::write_atomic(path, bytes).map_err(io_err(path))
}
