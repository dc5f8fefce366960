//! `ddc bench raster|sagc [--json]`: speed goals measured against a baseline run in the same
//! process (the ratio is printed with the numbers).

use crate::bench::{geometry, raster, sagc, serve, shade};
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
    },
    /// SAGC layer forward+backward at N ≈ 5000, B = 4, 16→16, 3-ring: the fused kernel against
    /// the burn-composed layer.
    Sagc {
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
        Which::Geometry { json } => {
            eprintln!("geometry runtime at paper scale (EGNet + DeltaNet + Eq. 2-3 + DQS) …");
            let r = geometry::bench_geometry(&geometry::GeometryBenchConfig::default())?;
            report::print(&to_map(serde_json::to_value(&r)?), *json);
            let verdict = if r.meets_goal.is_empty() {
                "met by none of fps, fps_bf16, fps_batched, fps_batched_bf16".to_string()
            } else {
                format!("met by {}", r.meets_goal.join(", "))
            };
            eprintln!(
                "goal {} fps: {verdict} (fps {:.0} f32, fps_bf16 {:.0}, fps_batched {:.0} f32 and \
                 fps_batched_bf16 {:.0} on {} with {} frames per batch; memory floor {:.0} / \
                 {:.0} bf16 / {:.0} batched / {:.0} batched bf16)",
                r.goal_fps,
                r.fps,
                r.fps_bf16,
                r.fps_batched,
                r.fps_batched_bf16,
                r.isa_batched_bf16,
                r.batch,
                r.memory_floor_fps,
                r.memory_floor_fps_bf16,
                r.memory_floor_fps_batched,
                r.memory_floor_fps_batched_bf16
            );
        }
        Which::Sagc { json } => {
            eprintln!("SAGC layer forward+backward, kernel vs composed …");
            let r = sagc::bench(&sagc::BenchConfig::default())?;
            report::print(&to_map(serde_json::to_value(&r)?), *json);
        }
        Which::Serve { json } => {
            eprintln!("viewer server at demo scale on loopback, against the runtime alone …");
            let r = serve::bench_serve(&serve::ServeBenchConfig::default())?;
            report::print(&to_map(serde_json::to_value(&r)?), *json);
        }
    }
    Ok(())
}
