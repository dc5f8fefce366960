//! Prints the rasterizer benchmark (`cargo run --release -p ddc-render --example bench_raster`).
fn main() {
    let r = ddc_render::bench::raster(&ddc_render::bench::RasterBenchOptions::default());
    println!("{r:#?}");
}
