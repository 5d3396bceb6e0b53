//! A uniform hash grid over points, for neighbourhood queries.

use std::collections::HashMap;

use glam::Vec3;

/// Points bucketed into cubes of side `cell` metres.
#[derive(Debug, Clone)]
pub struct PointIndex {
    cell: f32,
    buckets: HashMap<(i32, i32, i32), Vec<u32>>,
}

impl PointIndex {
    /// Indexes `points` with buckets of `cell` metres.
    pub fn new(points: &[Vec3], cell: f32) -> Self {
        let mut buckets: HashMap<(i32, i32, i32), Vec<u32>> = HashMap::new();
        for (i, &p) in points.iter().enumerate() {
            buckets
                .entry(Self::key(p, cell))
                .or_default()
                .push(i as u32);
        }
        Self { cell, buckets }
    }

    fn key(p: Vec3, cell: f32) -> (i32, i32, i32) {
        let b = (p / cell).floor();
        (b.x as i32, b.y as i32, b.z as i32)
    }

    /// Calls `f(i)` for every point index within `radius` of `p` (by bucket: callers test
    /// the distance themselves when it matters).
    pub fn near(&self, p: Vec3, radius: f32, mut f: impl FnMut(u32)) {
        let r = (radius / self.cell).ceil() as i32;
        let (x, y, z) = Self::key(p, self.cell);
        for dx in -r..=r {
            for dy in -r..=r {
                for dz in -r..=r {
                    if let Some(ids) = self.buckets.get(&(x + dx, y + dy, z + dz)) {
                        ids.iter().for_each(|&i| f(i));
                    }
                }
            }
        }
    }
}
