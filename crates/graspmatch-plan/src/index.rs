//! A uniform hash grid over points, for neighbourhood queries.

use std::collections::HashMap;

use glam::Vec3;

/// A multiply-and-fold hash for bucket keys: the keys are small integers, not adversarial,
/// and SipHash's cost dominated the collision checks.
#[derive(Debug, Clone, Copy, Default)]
pub struct KeyHasher(u64);

impl std::hash::Hasher for KeyHasher {
    fn finish(&self) -> u64 {
        let h = self.0.wrapping_mul(0x9E37_79B9_7F4A_7C15);
        h ^ (h >> 32)
    }
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0 << 8 | b as u64).rotate_left(5) ^ self.0;
        }
    }
    fn write_i32(&mut self, i: i32) {
        self.0 = (self.0.rotate_left(21) ^ i as u32 as u64).wrapping_mul(0x2545_F491_4F6C_DD1D);
    }
}

type Buckets = HashMap<(i32, i32, i32), Vec<u32>, std::hash::BuildHasherDefault<KeyHasher>>;

/// Points bucketed into cubes of side `cell` metres.
#[derive(Debug, Clone)]
pub struct PointIndex {
    cell: f32,
    buckets: Buckets,
}

impl PointIndex {
    /// Indexes `points` with buckets of `cell` metres.
    pub fn new(points: &[Vec3], cell: f32) -> Self {
        let mut buckets: Buckets = HashMap::with_hasher(Default::default());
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

    /// Calls `f(centre, ids)` for every non-empty bucket that overlaps the box `[lo, hi]`
    /// (world frame, metres), with the bucket's centre: every point inside the box is in
    /// one of them, and every point of a bucket lies within
    /// [`bucket_reach`](Self::bucket_reach) of its centre, so a caller can skip a bucket
    /// that cannot hold a point it looks for without testing its points.
    pub fn in_box(&self, lo: Vec3, hi: Vec3, mut f: impl FnMut(Vec3, &[u32])) {
        let (a, b) = (Self::key(lo, self.cell), Self::key(hi, self.cell));
        for x in a.0..=b.0 {
            for y in a.1..=b.1 {
                for z in a.2..=b.2 {
                    if let Some(ids) = self.buckets.get(&(x, y, z)) {
                        let corner = Vec3::new(x as f32, y as f32, z as f32);
                        f((corner + Vec3::splat(0.5)) * self.cell, ids);
                    }
                }
            }
        }
    }

    /// Half a bucket's diagonal, metres, with a little slack for rounding: no point of a
    /// bucket is farther than this from its centre.
    pub fn bucket_reach(&self) -> f32 {
        0.5 * self.cell * 3f32.sqrt() * (1.0 + 1e-4) + 1e-6
    }
}
