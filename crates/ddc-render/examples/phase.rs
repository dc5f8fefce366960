//! Single-threaded rasterizer loop for profiling: `phase [rounds] [naive]` (4 views a round).
fn main() {
    use ddc_render::*;
    let mesh = procedural::uv_sphere(0.9, 58, 96);
    let cams = procedural::orbit_cameras(4, 512, 512, 0.938, glam::Vec3::ZERO, 3.0, 0.6);
    let n: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(50);
    let naive = std::env::args().nth(2).is_some_and(|a| a == "naive");
    let opts = RasterOptions::default();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("thread pool");
    pool.install(|| {
        let mut rz = Rasterizer::default();
        let mut out = Raster::default();
        for _ in 0..n {
            for c in &cams {
                if naive {
                    let r = raster::rasterize_naive(c, &mesh.positions, &mesh.faces, &opts);
                    std::hint::black_box(r);
                } else {
                    rz.rasterize_into(c, &mesh.positions, &mesh.faces, &opts, &mut out);
                }
            }
        }
    });
}
