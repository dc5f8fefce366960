//! `ddc bench raster|geometry|checkpoint|sagc|serve|texture [--json]`: speed goals measured against a baseline run in the same
//! process (the ratio is printed with the numbers).

use crate::bench::{checkpoint, geometry, raster, sagc, serve, shade, texture};
use crate::report;
use anyhow::Result;
use burn::tensor::Device;
use serde_json::{json, Map, Value};

#[derive(clap::Args)]
pub struct Args {
    #[command(subcommand)]
    which: Which,
}

#[derive(clap::Subcommand)]
enum Which {
    /// Rasterizer views/s at 512² for an 11k-triangle mesh (against a naive single-threaded
    /// rasterizer), and differentiable shading forward+backward at 128² × 8 views.
    Raster {
        #[arg(long)]
        json: bool,
    },
    /// Geometry runtime frames/s at paper scale (~5.5k vertices, ~500 nodes): plain f32,
    /// bf16 weights, batches of 16 frames (offline; f32, and bf16 activations on AMX tiles
    /// where the CPU has them), the same networks through burn, and the memory-bandwidth floor.
    Geometry {
        #[arg(long)]
        json: bool,
        /// Instruction set of the plain loops: portable, avx2, avx512 (default: the best this
        /// CPU has; AMX tiles are used where the precision asks for them).
        #[arg(long, value_parser = isa_level)]
        isa: Option<ddc_runtime::IsaLevel>,
    },
    /// Checkpoint seal at paper scale: writing EGNet's and DeltaNet's checkpoint folders (the
    /// baseline), then sealing and verifying them.
    Checkpoint {
        #[arg(long)]
        json: bool,
        /// Rounds (the median is reported).
        #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u32).range(1..=100))]
        rounds: u32,
    },
    /// SAGC layer forward+backward at N ≈ 5000, B = 4, 16→16, 3-ring: the fused kernel against
    /// the burn-composed layer.
    Sagc {
        #[arg(long)]
        json: bool,
    },
    /// Textured frames/s at demo scale (geometry → TexNet 256² → render at 128², each from a
    /// new view) against the same frames with the static texture; TexNet's forward pass
    /// alone, its multiply-adds and throughput beside the FMA peak.
    Texture {
        #[arg(long)]
        json: bool,
    },
    /// The viewer server (`ddc serve`) at demo scale on loopback: pose round trip p50/p99 and
    /// streamed frames/s beside the runtime's own frames/s on the same model.
    Serve {
        #[arg(long)]
        json: bool,
    },
}

fn to_map(v: Value) -> Map<String, Value> {
    match v {
        Value::Object(m) => m,
        other => Map::from_iter([("value".to_string(), other)]),
    }
}

pub fn run(args: &Args) -> Result<()> {
    match &args.which {
        Which::Raster { json } => {
            eprintln!("rasterizing 512² views of an 11k-triangle sphere …");
            let r = raster::raster(&raster::RasterBenchOptions::default());
            eprintln!("differentiable shading, 128² × 8 views …");
            let device = Device::flex().autodiff();
            let s = shade::bench_shade(&device, 128, 8, 2000, 5)?;
            let mut m = to_map(serde_json::to_value(&r)?);
            m.insert("naive_ratio".into(), json!(r.speedup));
            m.insert("shade_ms".into(), json!(s.shade_ms));
            m.insert("shade_pixels".into(), json!(s.pixels));
            m.insert("shade_vertices".into(), json!(s.verts));
            report::print(&m, *json);
        }
        Which::Geometry { json, isa } => {
            eprintln!("geometry runtime at paper scale (EGNet + DeltaNet + Eq. 2-3 + DQS) …");
            let config = geometry::GeometryBenchConfig {
                isa: *isa,
                ..geometry::GeometryBenchConfig::default()
            };
            let r = geometry::bench_geometry(&config)?;
            report::print(&to_map(serde_json::to_value(&r)?), *json);
            eprintln!(
                "{}: one frame {:.0} fps f32 ({:.0} % of its memory floor {:.0}, {}), {:.0} fps \
                 bf16 ({:.0} % of {:.0}, {}); batches of {}: {:.0} fps f32 ({}, {:.1} GFLOP/s, \
                 {:.0} % of the FMA peak {:.0}), {:.0} fps bf16 ({}); single-frame goal (half \
                 the floor) {}; goals met: {}",
                r.cpu,
                r.fps,
                100.0 * r.floor_fraction,
                r.memory_floor_fps,
                r.isa,
                r.fps_bf16,
                100.0 * r.floor_fraction_bf16,
                r.memory_floor_fps_bf16,
                r.isa_bf16,
                r.batch,
                r.fps_batched,
                r.isa_batched,
                r.gflops_batched,
                100.0 * r.peak_fraction_batched,
                r.fma_peak_gflops,
                r.fps_batched_bf16,
                r.isa_batched_bf16,
                if r.meets_goal { "met" } else { "not met" },
                if r.goals_met.is_empty() {
                    "none".to_string()
                } else {
                    r.goals_met.join(", ")
                }
            );
        }
        Which::Checkpoint { json, rounds } => {
            eprintln!("paper-scale checkpoints: write, seal, verify …");
            let r = checkpoint::bench_checkpoint(*rounds as usize)?;
            report::print(&to_map(serde_json::to_value(&r)?), *json);
        }
        Which::Sagc { json } => {
            eprintln!("SAGC layer forward+backward, kernel vs composed …");
            let r = sagc::bench(&sagc::BenchConfig::default())?;
            report::print(&to_map(serde_json::to_value(&r)?), *json);
        }
        Which::Texture { json } => {
            eprintln!(
                "textured frames at demo scale (geometry → TexNet → render), against static ones …"
            );
            let r = texture::bench_texture(&texture::TextureBenchConfig::default())?;
            report::print(&to_map(serde_json::to_value(&r)?), *json);
            eprintln!(
                "{}: {:.1} textured frames/s ({:.2}× the static-texture frames' {:.1}); TexNet \
                 {:.1} ms ({:.2} GMAC, {:.1} GFLOP/s, {:.0} % of the FMA peak {:.0}, {}); goal \
                 {} fps {}",
                r.cpu,
                r.fps,
                r.ratio_to_static,
                r.fps_static,
                r.texnet_ms,
                r.texnet_multiply_adds as f64 / 1e9,
                r.texnet_gflops,
                100.0 * r.peak_fraction,
                r.fma_peak_gflops,
                r.isa,
                r.goal_fps,
                if r.meets_goal { "met" } else { "not met" }
            );
        }
        Which::Serve { json } => {
            eprintln!("viewer server at demo scale on loopback, against the runtime alone …");
            let r = serve::bench_serve(&serve::ServeBenchConfig::default())?;
            report::print(&to_map(serde_json::to_value(&r)?), *json);
        }
    }
    Ok(())
}

/// `--isa`: an instruction-set level by name.
fn isa_level(s: &str) -> Result<ddc_runtime::IsaLevel, String> {
    ddc_runtime::IsaLevel::from_name(s)
        .ok_or_else(|| format!("unknown instruction set `{s}` (portable, avx2, avx512, amx)"))
}
