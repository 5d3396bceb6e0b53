//! A plain 8-bit RGB raster and its PNG encoding: all that the pictures need (a full image
//! library would bring colour management and a dozen codecs into the build for this).

use std::io::Write;

/// The most pixels [`RgbImage::read_png`] reads (checked from the header before the
/// memory is allocated: a header can claim any size).
pub const MAX_READ_PIXELS: u64 = 1 << 26;

/// One pixel: red, green and blue, 0 to 255.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Rgb(pub [u8; 3]);

/// An RGB image, 8 bits a channel, rows top to bottom, pixels left to right.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RgbImage {
    width: u32,
    height: u32,
    data: Vec<u8>,
}

impl RgbImage {
    /// A `width` × `height` image filled with `colour`.
    pub fn from_pixel(width: u32, height: u32, colour: Rgb) -> Self {
        let n = width as usize * height as usize;
        Self {
            width,
            height,
            data: colour.0.repeat(n),
        }
    }

    /// An image of `width` × `height` pixels from their bytes (`r, g, b` a pixel, rows top
    /// to bottom), or `None` when `data` is not `3 × width × height` bytes long.
    pub fn from_raw(width: u32, height: u32, data: Vec<u8>) -> Option<Self> {
        (data.len() == 3 * width as usize * height as usize).then_some(Self {
            width,
            height,
            data,
        })
    }

    /// Width, pixels.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height, pixels.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// The bytes, `r, g, b` a pixel, rows top to bottom.
    pub fn as_raw(&self) -> &[u8] {
        &self.data
    }

    fn at(&self, x: u32, y: u32) -> Option<usize> {
        (x < self.width && y < self.height)
            .then(|| 3 * (y as usize * self.width as usize + x as usize))
    }

    /// The pixel at column `x`, row `y`, or `None` outside the image.
    pub fn get_pixel(&self, x: u32, y: u32) -> Option<Rgb> {
        self.at(x, y)
            .map(|i| Rgb([self.data[i], self.data[i + 1], self.data[i + 2]]))
    }

    /// Sets the pixel at column `x`, row `y`; a pixel outside the image is left out.
    pub fn put_pixel(&mut self, x: u32, y: u32, colour: Rgb) {
        if let Some(i) = self.at(x, y) {
            self.data[i..i + 3].copy_from_slice(&colour.0);
        }
    }

    /// Every pixel, row by row.
    pub fn pixels(&self) -> impl Iterator<Item = Rgb> + '_ {
        self.data.chunks_exact(3).map(|p| Rgb([p[0], p[1], p[2]]))
    }

    /// Copies `top` onto this image with its top-left corner at column `x0`, row `y0`; what
    /// falls outside is left out.
    pub fn overlay(&mut self, top: &RgbImage, x0: u32, y0: u32) {
        let w = top.width.min(self.width.saturating_sub(x0)) as usize;
        for y in 0..top.height.min(self.height.saturating_sub(y0)) {
            let (Some(dst), Some(src)) = (self.at(x0, y0 + y), top.at(0, y)) else {
                continue;
            };
            self.data[dst..dst + 3 * w].copy_from_slice(&top.data[src..src + 3 * w]);
        }
    }

    /// Reads an 8-bit RGB PNG (as [`RgbImage::write_png`] and the plots write them); any
    /// other kind of PNG is refused.
    pub fn read_png(path: &std::path::Path) -> std::io::Result<Self> {
        let file = std::io::BufReader::new(std::fs::File::open(path)?);
        let mut reader = png::Decoder::new(file)
            .read_info()
            .map_err(std::io::Error::other)?;
        let info = reader.info();
        if u64::from(info.width) * u64::from(info.height) > MAX_READ_PIXELS {
            return Err(std::io::Error::other(format!(
                "{}: {} × {} pixels is more than this reads",
                path.display(),
                info.width,
                info.height
            )));
        }
        if reader.output_color_type() != (png::ColorType::Rgb, png::BitDepth::Eight) {
            return Err(std::io::Error::other(format!(
                "{}: not an 8-bit RGB PNG",
                path.display()
            )));
        }
        let size = reader
            .output_buffer_size()
            .ok_or_else(|| std::io::Error::other("image too large"))?;
        let mut data = vec![0; size];
        let info = reader
            .next_frame(&mut data)
            .map_err(std::io::Error::other)?;
        data.truncate(info.buffer_size());
        Self::from_raw(info.width, info.height, data)
            .ok_or_else(|| std::io::Error::other("PNG size mismatch"))
    }

    /// Encodes the image as an 8-bit RGB PNG into `out`.
    pub fn write_png<W: Write>(&self, out: W) -> std::io::Result<()> {
        let mut enc = png::Encoder::new(out, self.width, self.height);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut writer = enc.write_header().map_err(std::io::Error::other)?;
        writer
            .write_image_data(&self.data)
            .map_err(std::io::Error::other)?;
        writer.finish().map_err(std::io::Error::other)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The reference: pixels set one by one in a nested `Vec`.
    fn reference_overlay(
        base: &RgbImage,
        top: &RgbImage,
        x0: u32,
        y0: u32,
    ) -> Vec<Vec<Option<Rgb>>> {
        (0..base.height())
            .map(|y| {
                (0..base.width())
                    .map(|x| {
                        if x >= x0 && y >= y0 && x - x0 < top.width() && y - y0 < top.height() {
                            top.get_pixel(x - x0, y - y0)
                        } else {
                            base.get_pixel(x, y)
                        }
                    })
                    .collect()
            })
            .collect()
    }

    #[test]
    fn overlay_agrees_with_pixel_by_pixel_copying_and_png_reads_back() {
        let mut top = RgbImage::from_pixel(4, 3, Rgb([1, 2, 3]));
        top.put_pixel(3, 2, Rgb([9, 9, 9]));
        top.put_pixel(7, 7, Rgb([5, 5, 5])); // outside: left out
        assert_eq!(top.get_pixel(7, 7), None);
        for (x0, y0) in [(0, 0), (2, 1), (5, 4), (9, 9), (6, 0)] {
            let mut base = RgbImage::from_pixel(7, 5, Rgb([200, 200, 200]));
            let want = reference_overlay(&base, &top, x0, y0);
            base.overlay(&top, x0, y0);
            let got: Vec<Vec<Option<Rgb>>> = (0..5)
                .map(|y| (0..7).map(|x| base.get_pixel(x, y)).collect())
                .collect();
            assert_eq!(got, want, "at {x0}, {y0}");
        }
        let mut bytes = Vec::new();
        top.write_png(&mut bytes).expect("encode");
        let mut reader = png::Decoder::new(std::io::Cursor::new(bytes))
            .read_info()
            .expect("a PNG");
        let mut buf = vec![0; reader.output_buffer_size().expect("size")];
        let info = reader.next_frame(&mut buf).expect("frame");
        assert_eq!((info.width, info.height), (4, 3));
        assert_eq!(&buf[..info.buffer_size()], top.as_raw());
        assert!(RgbImage::from_raw(2, 2, vec![0; 11]).is_none());
    }
}
