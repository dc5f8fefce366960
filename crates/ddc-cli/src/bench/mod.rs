//! The benchmarks behind `ddc bench`: each measures against a baseline run in the same process
//! (kept out of the libraries' public API).
//!
//! | module | `ddc bench` | measures |
//! | --- | --- | --- |
//! | [`raster`] | `raster` | the banded rasterizer against the naive single-threaded one |
//! | [`shade`] | `raster` (`shade_*` fields) | differentiable shading forward + backward |
//! | [`geometry`] | `geometry` | the geometry runtime's fps (f32, bf16, batched, AMX) against burn and the memory floor |
//! | [`peak`] | `geometry` (`fma_peak_gflops`, `cpu`) | the FMA peak on every thread, the CPU's model name |
//! | [`checkpoint`] | `checkpoint` | writing a paper-scale checkpoint, then sealing and verifying it |
//! | [`sagc`] | `sagc` | one SAGC layer forward + backward, fused kernel against the composed layer |
//! | [`serve`] | `serve` | the viewer server's pose round trip and stream fps against the runtime alone |
//! | [`texture`] | `texture` | textured frames (geometry → TexNet → render) against static-texture frames; TexNet alone beside the FMA peak |

pub mod checkpoint;
pub mod geometry;
pub mod peak;
pub mod raster;
pub mod sagc;
pub mod serve;
pub mod shade;
pub mod texture;
