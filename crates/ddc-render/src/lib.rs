//! Framework-free rendering: CPU rasterizer, distance transforms, boundary vertices,
//! spherical-harmonics shading, and the image metrics (IoU, MSE, SSIM).
//!
//! Everything here works on plain slices and [`Image`]s (row-major `[H * W]`, pixel
//! centres at integer + 0.5); the differentiable versions in `ddc-learn` are tested against
//! these. Main entry points:
//! - [`rasterize`] → [`Raster`] (triangle id, perspective-correct barycentrics, depth);
//! - [`shade()`] / [`render_rgb`] (SH-lit Lambertian, supersampled anti-aliasing);
//! - [`boundary_vertices`], [`dt::contour_distance`] for the silhouette loss;
//! - [`metrics::compare`], [`metrics::iou`], [`metrics::amviou`], [`metrics::mse`],
//!   [`metrics::ssim`]; PNG I/O in [`io`]. (The rasterizer benchmark is `ddc bench raster`;
//!   [`raster::rasterize_naive`], its baseline, is public for it and the tests.)
#![warn(missing_docs)]

pub mod boundary;
pub mod camera;
pub mod dt;
pub mod error;
pub mod image;
pub mod interp;
pub mod io;
pub mod metrics;
pub mod procedural;
pub mod raster;
pub mod sh;
pub mod shade;
pub mod texture;
pub mod uvmaps;

pub use boundary::{boundary_vertices, boundary_vertices_on_rim, BoundaryOptions, RimFinder};
pub use camera::{project_with_jacobian, supersampled, Projection};
pub use error::RenderError;
pub use image::{GrayImage, Image, Mask, RgbImage};
pub use metrics::{compare, compare_files, CompareError, Comparison};
pub use raster::{
    rasterize, rasterize_uv, CoveredPixels, CullMode, Fragment, Raster, RasterOptions, Rasterizer,
    BACKGROUND,
};
pub use sh::{sh_basis, ShLighting};
pub use shade::{
    render_rgb, shade, Albedo, NormalSpace, RenderOptions, ShadeOptions, Shaded, Surface,
};
pub use uvmaps::UvAtlas;
