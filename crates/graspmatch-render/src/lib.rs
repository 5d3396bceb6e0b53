//! # graspmatch-render
//!
//! Pictures of voxel grids like the paper's Fig. 1(c, d): occupied cells as shaded cubes,
//! unknown cells as smaller blue cubes (optional), the grid's cube and the gripper's boxes
//! outlined, seen from a corner in orthographic projection. Pure Rust: the rasteriser is a
//! painter's algorithm over cube faces, and PNG encoding is the `image` crate's.
//!
//! ```
//! use graspmatch_core::{Cell, GridSpec, Gripper, TriGrid};
//! use graspmatch_render::{RenderOptions, render_grid};
//!
//! let spec = GridSpec::zhang2011();
//! let grid = TriGrid::from_fn(10, |_, _, k| if k < 4 { Cell::Occupied } else { Cell::Empty });
//! let img = render_grid(&grid, spec.side_m(), Some(&Gripper::pr2()), &RenderOptions::default());
//! assert_eq!(img.width(), 640);
//! ```

use graspmatch_core::{Cell, Gripper, TriGrid};

mod raster;
pub mod scene;
pub use raster::{Rgb, RgbImage};
pub use scene::{GraspFrame, SceneCamera, render_scene};

/// What to draw and how large.
#[derive(Debug, Clone, PartialEq)]
pub struct RenderOptions {
    /// Image width and height, pixels.
    pub size_px: u32,
    /// Draw unknown cells (as smaller blue cubes).
    pub show_unknown: bool,
    /// Draw empty cells (as small green dots), as in the paper's figure.
    pub show_empty: bool,
}

impl Default for RenderOptions {
    fn default() -> Self {
        Self {
            size_px: 640,
            show_unknown: true,
            show_empty: false,
        }
    }
}

const BACKGROUND: Rgb = Rgb([255, 255, 255]);
const OCCUPIED: [f32; 3] = [0.85, 0.15, 0.12];
const UNKNOWN: [f32; 3] = [0.25, 0.4, 0.9];
const EMPTY: Rgb = Rgb([90, 170, 90]);
const GRIPPER: Rgb = Rgb([20, 20, 20]);
const FRAME: Rgb = Rgb([170, 170, 170]);

/// The orthographic view: screen axes and the viewing direction (into the screen).
struct View {
    right: [f32; 3],
    up: [f32; 3],
    forward: [f32; 3],
    scale: f32,
    centre: f32,
}

fn dot(a: [f32; 3], b: [f32; 3]) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn normalise(v: [f32; 3]) -> [f32; 3] {
    let n = dot(v, v).sqrt().max(1e-12);
    v.map(|x| x / n)
}

fn cross(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

impl View {
    fn new(side_m: f32, size_px: u32) -> Self {
        // From the fingertips' side, above and to the left, so that the palm is at the
        // back and the closing region is in view.
        let forward = normalise([-0.75, 0.55, -0.45]);
        let up0 = [0.0, 0.0, 1.0];
        let right = normalise(cross(forward, up0));
        let up = cross(right, forward);
        // The cube's projection fits within sqrt(3) · side.
        let scale = 0.9 * size_px as f32 / (side_m * 3f32.sqrt());
        Self {
            right,
            up,
            forward,
            scale,
            centre: 0.5 * size_px as f32,
        }
    }

    fn project(&self, p: [f32; 3]) -> [f32; 2] {
        [
            self.centre + self.scale * dot(p, self.right),
            self.centre - self.scale * dot(p, self.up),
        ]
    }
}

/// Renders `grid` (a cube of side `side_m` metres, gripper frame) with the gripper's boxes
/// outlined when given.
pub fn render_grid(
    grid: &TriGrid,
    side_m: f32,
    gripper: Option<&Gripper>,
    opts: &RenderOptions,
) -> RgbImage {
    let size = opts.size_px.max(16);
    let mut img = RgbImage::from_pixel(size, size, BACKGROUND);
    let view = View::new(side_m, size);
    let n = grid.n();
    let cell = side_m / n as f32;
    let half = 0.5 * side_m;
    let centre_of = |i: usize| -half + (i as f32 + 0.5) * cell;

    draw_box(&mut img, &view, [-half; 3], [half; 3], FRAME);

    // Cubes far to near (painter's algorithm); the three faces facing the viewer.
    let mut cubes: Vec<(f32, [f32; 3], Cell)> = Vec::new();
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                let c = grid.get(i, j, k);
                let keep = match c {
                    Cell::Occupied => true,
                    Cell::Unknown => opts.show_unknown,
                    Cell::Empty => opts.show_empty,
                };
                if keep {
                    let p = [centre_of(i), centre_of(j), centre_of(k)];
                    cubes.push((dot(p, view.forward), p, c));
                }
            }
        }
    }
    cubes.sort_by(|a, b| b.0.total_cmp(&a.0));
    let light = normalise([0.3, -0.5, 0.8]);
    for (_, p, c) in cubes {
        match c {
            Cell::Empty => {
                let s = view.project(p);
                fill_disc(&mut img, s, 1.2, EMPTY);
            }
            Cell::Occupied => draw_cube(&mut img, &view, p, 0.5 * cell, OCCUPIED, light),
            Cell::Unknown => draw_cube(&mut img, &view, p, 0.3 * cell, UNKNOWN, light),
        }
    }
    if let Some(g) = gripper {
        for b in g.boxes().all() {
            draw_box(&mut img, &view, b.min, b.max, GRIPPER);
        }
    }
    img
}

fn draw_cube(
    img: &mut RgbImage,
    view: &View,
    c: [f32; 3],
    h: f32,
    base: [f32; 3],
    light: [f32; 3],
) {
    for axis in 0..3 {
        // The face whose outward normal points against the viewing direction.
        let sign = if view.forward[axis] > 0.0 { -1.0 } else { 1.0 };
        let mut normal = [0.0; 3];
        normal[axis] = sign;
        let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
        let corner = |su: f32, sv: f32| {
            let mut p = c;
            p[axis] += sign * h;
            p[u] += su * h;
            p[v] += sv * h;
            view.project(p)
        };
        let quad = [
            corner(-1.0, -1.0),
            corner(1.0, -1.0),
            corner(1.0, 1.0),
            corner(-1.0, 1.0),
        ];
        let shade = 0.45 + 0.55 * dot(normal, light).max(0.0);
        let rgb = Rgb(base.map(|x| (255.0 * (x * shade).clamp(0.0, 1.0)) as u8));
        fill_convex(img, &quad, rgb);
    }
}

fn draw_box(img: &mut RgbImage, view: &View, lo: [f32; 3], hi: [f32; 3], color: Rgb) {
    let corner = |i: usize| {
        [
            if i & 1 == 0 { lo[0] } else { hi[0] },
            if i & 2 == 0 { lo[1] } else { hi[1] },
            if i & 4 == 0 { lo[2] } else { hi[2] },
        ]
    };
    for a in 0..8usize {
        for bit in [1usize, 2, 4] {
            if a & bit == 0 {
                line(
                    img,
                    view.project(corner(a)),
                    view.project(corner(a | bit)),
                    color,
                );
            }
        }
    }
}

fn put(img: &mut RgbImage, x: i64, y: i64, c: Rgb) {
    if x >= 0 && y >= 0 && (x as u32) < img.width() && (y as u32) < img.height() {
        img.put_pixel(x as u32, y as u32, c);
    }
}

fn line(img: &mut RgbImage, a: [f32; 2], b: [f32; 2], c: Rgb) {
    let steps = ((b[0] - a[0]).abs().max((b[1] - a[1]).abs()).ceil() as usize).clamp(1, 1 << 14);
    for s in 0..=steps {
        let t = s as f32 / steps as f32;
        let x = a[0] + t * (b[0] - a[0]);
        let y = a[1] + t * (b[1] - a[1]);
        put(img, x.round() as i64, y.round() as i64, c);
        put(img, x.round() as i64 + 1, y.round() as i64, c);
    }
}

fn fill_disc(img: &mut RgbImage, p: [f32; 2], r: f32, c: Rgb) {
    let ri = r.ceil() as i64;
    for dy in -ri..=ri {
        for dx in -ri..=ri {
            if (dx * dx + dy * dy) as f32 <= r * r {
                put(img, p[0].round() as i64 + dx, p[1].round() as i64 + dy, c);
            }
        }
    }
}

/// Fills a convex polygon (either winding).
fn fill_convex(img: &mut RgbImage, pts: &[[f32; 2]], c: Rgb) {
    let (mut x0, mut x1, mut y0, mut y1) = (
        f32::INFINITY,
        f32::NEG_INFINITY,
        f32::INFINITY,
        f32::NEG_INFINITY,
    );
    for p in pts {
        x0 = x0.min(p[0]);
        x1 = x1.max(p[0]);
        y0 = y0.min(p[1]);
        y1 = y1.max(p[1]);
    }
    let w = img.width() as f32;
    let h = img.height() as f32;
    let (xa, xb) = (x0.floor().max(0.0) as i64, x1.ceil().min(w - 1.0) as i64);
    let (ya, yb) = (y0.floor().max(0.0) as i64, y1.ceil().min(h - 1.0) as i64);
    for y in ya..=yb {
        for x in xa..=xb {
            let q = [x as f32 + 0.5, y as f32 + 0.5];
            let mut pos = false;
            let mut neg = false;
            for k in 0..pts.len() {
                let a = pts[k];
                let b = pts[(k + 1) % pts.len()];
                let e = (b[0] - a[0]) * (q[1] - a[1]) - (b[1] - a[1]) * (q[0] - a[0]);
                pos |= e > 0.0;
                neg |= e < 0.0;
            }
            if !(pos && neg) {
                put(img, x, y, c);
            }
        }
    }
}

/// Places images side by side on a white strip with `gap_px` between them (e.g. a query
/// grid beside its best matches, as in the paper's Fig. 2). Each image may be outlined in a
/// colour (green for a good match, red for a bad one).
pub fn side_by_side(images: &[(RgbImage, Option<[u8; 3]>)], gap_px: u32) -> RgbImage {
    let h = images.iter().map(|(i, _)| i.height()).max().unwrap_or(1);
    let w: u32 = images.iter().map(|(i, _)| i.width()).sum::<u32>()
        + gap_px * images.len().saturating_sub(1) as u32;
    let mut out = RgbImage::from_pixel(w.max(1), h, BACKGROUND);
    let mut x0 = 0;
    for (img, outline) in images {
        out.overlay(img, x0, 0);
        if let Some(c) = outline {
            let c = Rgb(*c);
            for t in 0..4 {
                for x in x0..x0 + img.width() {
                    put(&mut out, x as i64, t, c);
                    put(&mut out, x as i64, img.height() as i64 - 1 - t, c);
                }
                for y in 0..img.height() {
                    put(&mut out, (x0 + t as u32) as i64, y as i64, c);
                    put(
                        &mut out,
                        (x0 + img.width() - 1 - t as u32) as i64,
                        y as i64,
                        c,
                    );
                }
            }
        }
        x0 += img.width() + gap_px;
    }
    out
}

/// Encodes `img` as PNG into `path` atomically (temporary file, then rename).
pub fn write_png(img: &RgbImage, path: &std::path::Path) -> std::io::Result<()> {
    graspmatch_atomic::write_with(path, |tmp| {
        let file = std::fs::File::create(tmp)?;
        let mut out = std::io::BufWriter::new(file);
        img.write_png(&mut out)?;
        std::io::Write::flush(&mut out)
    })
}
