//! The free-space test of a depth image over a grid's cells: the inner loop of
//! [`crate::Observations::extract`] for depth images.
//!
//! A cell is seen free when its centre projects into the image in front of the camera and
//! lies at least a margin before the depth there. Cell centres are handled in homogeneous
//! pixel coordinates `(fx x + cx z, fy y + cy z, z)` (camera optical frame), which are
//! linear in the cell index, so a row of cells is a start and a step.
//!
//! Two implementations give the same bits: [`DepthTest::free_bits_reference`], one cell at
//! a time, and [`DepthTest::free_bits`], which on x86-64 with AVX2 tests eight cells at
//! once (vector division, a gather of their depths). Both compute each centre by the same
//! running sums and each test by the same IEEE operations, so they agree bit for bit
//! (property-tested).

use glam::Vec3;

/// A depth image seen as a free-space test.
#[derive(Debug, Clone, Copy)]
pub struct DepthTest<'a> {
    /// Depth per pixel, metres along the optical axis, row-major; 0 where there is no
    /// return. Must hold `width × height` values (checked: otherwise no cell is free).
    pub depth: &'a [f32],
    /// Image width, pixels (at most 16384, as [`crate::Intrinsics::validate`] allows).
    pub width: u32,
    /// Image height, pixels (at most 16384).
    pub height: u32,
    /// How far before a return a cell centre must lie to count as seen free, metres.
    pub margin_m: f32,
}

/// Largest image side the vector path handles: pixel indices then fit an `i32`.
const MAX_SIDE: u32 = 16384;

impl DepthTest<'_> {
    /// Sets in `bits` (one bit per cell, linear index `i + n (j + n k)`) the bit of every
    /// free cell of an `n`³ grid whose cell `(0, 0, 0)` centre is `base` and whose index
    /// steps along i, j, k add `steps` (homogeneous pixel coordinates). Other bits are left
    /// as they are.
    ///
    /// # Panics
    /// When `bits` has fewer than `ceil(n³ / 64)` words.
    pub fn free_bits(&self, n: usize, base: Vec3, steps: [Vec3; 3], bits: &mut [u64]) {
        if !self.usable() {
            return;
        }
        #[cfg(target_arch = "x86_64")]
        {
            if std::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU has AVX2, the only feature the function is compiled for.
                unsafe { self.free_bits_avx2(n, base, steps, bits) };
                return;
            }
        }
        self.free_bits_reference(n, base, steps, bits);
    }

    /// [`free_bits`](Self::free_bits) one cell at a time: the reference.
    pub fn free_bits_reference(&self, n: usize, base: Vec3, steps: [Vec3; 3], bits: &mut [u64]) {
        if !self.usable() {
            return;
        }
        let [cx, cy, cz] = steps;
        let mut idx = 0;
        for k in 0..n {
            for j in 0..n {
                let mut p = row_start(base, cy, cz, j, k);
                for _ in 0..n {
                    if self.free_at(p.x, p.y, p.z) {
                        bits[idx / 64] |= 1 << (idx % 64);
                    }
                    p += cx;
                    idx += 1;
                }
            }
        }
    }

    /// Whether the image can be read at every pixel the test may ask for.
    fn usable(&self) -> bool {
        self.width <= MAX_SIDE
            && self.height <= MAX_SIDE
            && self.width > 0
            && self.height > 0
            && self.depth.len() == self.width as usize * self.height as usize
    }

    /// The test of one centre, homogeneous pixel coordinates `(x, y, z)`.
    #[inline(always)]
    fn free_at(&self, x: f32, y: f32, z: f32) -> bool {
        if z <= 0.0 {
            return false;
        }
        let inv = 1.0 / z;
        let (u, v) = (x * inv, y * inv);
        if u >= 0.0 && v >= 0.0 && u < self.width as f32 && v < self.height as f32 {
            let d = self.depth[v as usize * self.width as usize + u as usize];
            d > 0.0 && z < d - self.margin_m
        } else {
            false
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn free_bits_avx2(&self, n: usize, base: Vec3, steps: [Vec3; 3], bits: &mut [u64]) {
        use std::arch::x86_64::*;
        let [cx, cy, cz] = steps;
        let (mut xs, mut ys, mut zs) = (vec![0f32; n], vec![0f32; n], vec![0f32; n]);
        let lanes = n / 8 * 8;
        let wf = _mm256_set1_ps(self.width as f32);
        let hf = _mm256_set1_ps(self.height as f32);
        let width = _mm256_set1_epi32(self.width as i32);
        let margin = _mm256_set1_ps(self.margin_m);
        let zero = _mm256_setzero_ps();
        let one = _mm256_set1_ps(1.0);
        let mut idx = 0;
        for k in 0..n {
            for j in 0..n {
                // The centres by the reference's running sums, so the same floats.
                let mut p = row_start(base, cy, cz, j, k);
                for ((x, y), z) in xs.iter_mut().zip(&mut ys).zip(&mut zs) {
                    (*x, *y, *z) = (p.x, p.y, p.z);
                    p += cx;
                }
                for c in (0..lanes).step_by(8) {
                    // SAFETY: each slice holds the eight f32s an unaligned load reads.
                    let (x, y, z) = unsafe {
                        (
                            _mm256_loadu_ps(xs[c..c + 8].as_ptr()),
                            _mm256_loadu_ps(ys[c..c + 8].as_ptr()),
                            _mm256_loadu_ps(zs[c..c + 8].as_ptr()),
                        )
                    };
                    let inv = _mm256_div_ps(one, z);
                    let (u, v) = (_mm256_mul_ps(x, inv), _mm256_mul_ps(y, inv));
                    // Ordered comparisons: false on NaN, as the reference's.
                    let seen = _mm256_and_ps(
                        _mm256_and_ps(
                            _mm256_cmp_ps::<_CMP_GT_OQ>(z, zero),
                            _mm256_cmp_ps::<_CMP_GE_OQ>(u, zero),
                        ),
                        _mm256_and_ps(
                            _mm256_and_ps(
                                _mm256_cmp_ps::<_CMP_GE_OQ>(v, zero),
                                _mm256_cmp_ps::<_CMP_LT_OQ>(u, wf),
                            ),
                            _mm256_cmp_ps::<_CMP_LT_OQ>(v, hf),
                        ),
                    );
                    // In the image, u and v truncate to the pixel as the reference's casts
                    // do and the index fits an i32 (sides of at most 16384); elsewhere the
                    // lane reads pixel 0, which exists, and its result is masked off.
                    let pixel = _mm256_add_epi32(
                        _mm256_mullo_epi32(_mm256_cvttps_epi32(v), width),
                        _mm256_cvttps_epi32(u),
                    );
                    let pixel = _mm256_and_si256(pixel, _mm256_castps_si256(seen));
                    // SAFETY: every lane's index is 0 or a pixel of the image (checked by
                    // `usable`: `depth` holds width × height values).
                    let d = unsafe { _mm256_i32gather_ps::<4>(self.depth.as_ptr(), pixel) };
                    let free = _mm256_and_ps(
                        seen,
                        _mm256_and_ps(
                            _mm256_cmp_ps::<_CMP_GT_OQ>(d, zero),
                            _mm256_cmp_ps::<_CMP_LT_OQ>(z, _mm256_sub_ps(d, margin)),
                        ),
                    );
                    let m = _mm256_movemask_ps(free) as u64;
                    let (w, s) = (idx / 64, idx % 64);
                    bits[w] |= m << s;
                    if s > 56 {
                        bits[w + 1] |= m >> (64 - s);
                    }
                    idx += 8;
                }
                for c in lanes..n {
                    if self.free_at(xs[c], ys[c], zs[c]) {
                        bits[idx / 64] |= 1 << (idx % 64);
                    }
                    idx += 1;
                }
            }
        }
    }
}

/// The centre of cell `(0, j, k)`: where a row's running sums start.
#[inline(always)]
fn row_start(base: Vec3, cy: Vec3, cz: Vec3, j: usize, k: usize) -> Vec3 {
    base + cy * j as f32 + cz * k as f32
}
