//! Framework-free rendering: CPU rasterizer, distance transforms, boundary vertices,
//! spherical-harmonics shading, and the image metrics (IoU, MSE, SSIM).
//!
//! Everything here works on plain slices and [`Image`]s; the differentiable versions in
//! `ddc-learn` are tested against these.
#![warn(missing_docs)]

pub mod camera;
pub mod error;
pub mod image;
pub mod procedural;
pub mod raster;

pub use camera::{project_with_jacobian, supersampled, Projection};
pub use error::RenderError;
pub use image::{GrayImage, Image, Mask, RgbImage};
pub use raster::{rasterize, CullMode, Fragment, Raster, RasterOptions, Rasterizer, BACKGROUND};
