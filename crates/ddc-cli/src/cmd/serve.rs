//! `ddc serve --run RUN [--data DIR] [--addr 127.0.0.1:PORT] [--workers N]`: a local web viewer
//! of the trained character (`ddc-serve`): a slider per DOF, the capture's motions, play/pause
//! and an orbit camera, posed by the runtime. Loopback unless `--addr` says otherwise; Ctrl-C
//! stops it. `--bundle FILE.ddcb` instead of `--run` serves a bundle's character (sliders only:
//! a bundle holds no motions).

use anyhow::Result;
use ddc_serve::server::{is_loopback, run_until_ctrl_c, DEFAULT_BODY_LIMIT};
use ddc_serve::{Model, ServeOptions};
use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::Arc;

#[derive(clap::Args)]
pub struct Args {
    /// A run folder written by `ddc train` (its newest eg and delta checkpoints).
    #[arg(long, required_unless_present = "bundle", conflicts_with = "bundle")]
    run: Option<PathBuf>,
    /// A bundle written by `ddc export --format bundle`, instead of `--run`.
    #[arg(long)]
    bundle: Option<PathBuf>,
    /// The run's capture folder (default: the one the run was trained on).
    #[arg(long, conflicts_with = "bundle")]
    data: Option<PathBuf>,
    /// Address to listen on; anything but loopback is reachable from other machines.
    #[arg(long, default_value = "127.0.0.1:8000")]
    addr: SocketAddr,
    /// Frames evaluated at once (one runtime each).
    #[arg(long, default_value_t = 2, value_parser = clap::value_parser!(u64).range(1..=64))]
    workers: u64,
}

pub fn run(args: &Args) -> Result<()> {
    let model = match (&args.run, &args.bundle) {
        (_, Some(b)) => Model::from_bundle(b)?,
        (Some(r), None) => Model::from_run(r, args.data.as_deref())?,
        (None, None) => anyhow::bail!("give --run RUN or --bundle FILE.ddcb"),
    };
    if !is_loopback(&args.addr) {
        eprintln!(
            "warning: listening on {}, not loopback: other machines can reach the viewer",
            args.addr
        );
    }
    eprintln!(
        "trained character: {} vertices, {} DOFs, {} motions; EGNet{}",
        model.character().vertex_count(),
        model.dofs().len(),
        model.motions().len(),
        if model.has_deltanet() {
            " + DeltaNet"
        } else {
            " (no delta checkpoint)"
        }
    );
    let options = ServeOptions {
        addr: args.addr,
        workers: args.workers as usize,
        body_limit: DEFAULT_BODY_LIMIT,
        ..ServeOptions::default()
    };
    run_until_ctrl_c(Arc::new(model), &options, |addr| {
        eprintln!("serving http://{addr}/ (Ctrl-C stops)");
    })?;
    eprintln!("stopped");
    Ok(())
}
