//! `ddc compare A.png B.png [--mask M.png] [--json]`: IoU, MSE (0–255) and SSIM of two images.

use crate::report;
use anyhow::Result;
use serde_json::{json, Map};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// First image (PNG or JPEG).
    a: PathBuf,
    /// Second image, the same size.
    b: PathBuf,
    /// Restricts MSE and SSIM to the mask's foreground (non-zero pixels).
    #[arg(long)]
    mask: Option<PathBuf>,
    /// Print one JSON object with the keys iou, mse, ssim.
    #[arg(long)]
    json: bool,
}

pub fn run(args: &Args) -> Result<()> {
    let c = ddc_render::compare_files(&args.a, &args.b, args.mask.as_deref())?;
    let mut m = Map::new();
    m.insert("iou".into(), json!(c.iou));
    m.insert("mse".into(), json!(c.mse));
    m.insert("ssim".into(), json!(c.ssim));
    report::print(&m, args.json);
    Ok(())
}
