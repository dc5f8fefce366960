//! Plain row-major images: [`Image<T>`] with the aliases [`RgbImage`], [`Mask`], [`GrayImage`].
//!
//! Layout everywhere in this crate: `data[y * width + x]` is pixel `(x, y)`, `x` to the right,
//! `y` down, pixel `(x, y)` covering `[x, x+1) × [y, y+1)` with its centre at `(x+0.5, y+0.5)`.

use crate::RenderError;

/// A row-major image of `T`: `data: [H * W]`, pixel `(x, y)` at `y * width + x`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Image<T> {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Pixels, row-major: `[H * W]`.
    pub data: Vec<T>,
}

/// Linear RGB in `[0, 1]` per channel (PNG values / 255); metrics rescale to 0–255.
pub type RgbImage = Image<[f32; 3]>;
/// A binary mask: `true` = foreground (covered / silhouette).
pub type Mask = Image<bool>;
/// One float per pixel (depths, distances, coverage).
pub type GrayImage = Image<f32>;

impl Image<[f32; 3]> {
    /// An 8-bit RGB image (a texture or capture frame as decoded) as linear `[0, 1]` floats,
    /// `value / 255` per channel ([`Self::from_rgb8`]): the conversion every reader of 8-bit
    /// textures uses.
    pub fn from_image(image: &image::RgbImage) -> RgbImage {
        let (w, h) = image.dimensions();
        // An `image::RgbImage` always holds w · h · 3 bytes, so this cannot fail.
        Self::from_rgb8(w, h, image.as_raw()).unwrap_or_else(|_| Image::new(w, h, [0.0; 3]))
    }
}

impl<T: Clone> Image<T> {
    /// A `width × height` image filled with `fill`.
    pub fn new(width: u32, height: u32, fill: T) -> Self {
        Image {
            width,
            height,
            data: vec![fill; width as usize * height as usize],
        }
    }

    /// Wraps `data: [H * W]`; errors when the length disagrees with the size.
    pub fn from_vec(width: u32, height: u32, data: Vec<T>) -> Result<Self, RenderError> {
        let expected = width as usize * height as usize;
        if data.len() != expected {
            return Err(RenderError::DataLength {
                width,
                height,
                expected,
                got: data.len(),
            });
        }
        Ok(Image {
            width,
            height,
            data,
        })
    }

    /// Builds an image from `f(x, y)`, row by row.
    pub fn from_fn(width: u32, height: u32, mut f: impl FnMut(u32, u32) -> T) -> Self {
        let mut data = Vec::with_capacity(width as usize * height as usize);
        for y in 0..height {
            for x in 0..width {
                data.push(f(x, y));
            }
        }
        Image {
            width,
            height,
            data,
        }
    }
}

impl<T> Image<T> {
    /// The pixel at `(x, y)`, or `None` outside the image.
    pub fn get(&self, x: u32, y: u32) -> Option<&T> {
        if x < self.width && y < self.height {
            self.data.get(y as usize * self.width as usize + x as usize)
        } else {
            None
        }
    }

    /// `(width, height)`.
    pub fn size(&self) -> (u32, u32) {
        (self.width, self.height)
    }

    /// Number of pixels, `width * height`.
    pub fn pixel_count(&self) -> usize {
        self.width as usize * self.height as usize
    }

    /// A new image of `f` applied to every pixel.
    pub fn map<U>(&self, f: impl FnMut(&T) -> U) -> Image<U> {
        Image {
            width: self.width,
            height: self.height,
            data: self.data.iter().map(f).collect(),
        }
    }

    /// Errors unless `other` has this image's size; `what` names `other` in the message.
    pub fn check_same_size<U>(
        &self,
        other: &Image<U>,
        what: &'static str,
    ) -> Result<(), RenderError> {
        if self.size() != other.size() || other.data.len() != other.pixel_count() {
            return Err(RenderError::size_mismatch(what, self.size(), other.size()));
        }
        if self.data.len() != self.pixel_count() {
            return Err(RenderError::DataLength {
                width: self.width,
                height: self.height,
                expected: self.pixel_count(),
                got: self.data.len(),
            });
        }
        Ok(())
    }
}

impl Image<bool> {
    /// Number of `true` pixels.
    pub fn count(&self) -> usize {
        self.data.iter().filter(|&&b| b).count()
    }

    /// The inverted mask.
    pub fn complement(&self) -> Mask {
        self.map(|&b| !b)
    }

    /// `true` where a pixel is `true` and at least one of its 4-neighbours inside the image is
    /// `false`: the inner contour of the foreground. The image border does not count as
    /// background, so a silhouette cut by the frame has no contour along the frame.
    pub fn contour(&self) -> Mask {
        if self.data.len() != self.pixel_count() {
            return Mask::new(self.width, self.height, false);
        }
        let (w, h) = (self.width as i64, self.height as i64);
        let at = |x: i64, y: i64| -> bool {
            if x < 0 || y < 0 || x >= w || y >= h {
                true // outside counts as foreground: the frame is not a silhouette edge
            } else {
                self.data[(y * w + x) as usize]
            }
        };
        Image::from_fn(self.width, self.height, |x, y| {
            let (x, y) = (x as i64, y as i64);
            at(x, y) && !(at(x - 1, y) && at(x + 1, y) && at(x, y - 1) && at(x, y + 1))
        })
    }
}

impl Image<[f32; 3]> {
    /// A copy with the pixels outside `mask` set to black; errors on a size mismatch.
    pub fn masked(&self, mask: &Mask) -> Result<RgbImage, RenderError> {
        self.check_same_size(mask, "mask")?;
        let data = self
            .data
            .iter()
            .zip(&mask.data)
            .map(|(&p, &m)| if m { p } else { [0.0; 3] })
            .collect();
        Ok(Image {
            width: self.width,
            height: self.height,
            data,
        })
    }

    /// From interleaved 8-bit RGB `bytes: [H * W * 3]` (values / 255).
    pub fn from_rgb8(width: u32, height: u32, bytes: &[u8]) -> Result<RgbImage, RenderError> {
        let expected = width as usize * height as usize;
        if bytes.len() != expected * 3 {
            return Err(RenderError::DataLength {
                width,
                height,
                expected,
                got: bytes.len() / 3,
            });
        }
        let f = |v: u8| v as f32 / 255.0;
        let data = bytes
            .chunks_exact(3)
            .map(|p| [f(p[0]), f(p[1]), f(p[2])])
            .collect();
        Ok(Image {
            width,
            height,
            data,
        })
    }

    /// Interleaved 8-bit RGB `[H * W * 3]`: `round(clamp(v, 0, 1) · 255)`, NaN → 0.
    pub fn to_rgb8(&self) -> Vec<u8> {
        self.data
            .iter()
            .flat_map(|p| {
                p.map(|v| {
                    if v.is_nan() {
                        0
                    } else {
                        (v.clamp(0.0, 1.0) * 255.0).round() as u8
                    }
                })
            })
            .collect()
    }

    /// Foreground = any channel differs from pure black (`> 0`).
    pub fn non_black(&self) -> Mask {
        self.map(|p| p.iter().any(|&c| c > 0.0))
    }
}
