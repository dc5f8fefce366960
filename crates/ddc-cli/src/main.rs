//! `ddc`: build, inspect and pose dynamic characters (see the README for each subcommand).

mod bench;
mod cmd;
mod progress;
mod report;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

#[derive(Parser)]
#[command(name = "ddc", version, about = "Real-time deep dynamic characters", long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Summarise a supported file: counts, frames, fps, cameras, bounding box in metres.
    Inspect(cmd::inspect::Args),
    /// Write the skinned template at one frame of a motion (no learned deformation).
    Pose(cmd::pose::Args),
    /// Build the trainable character files (graph, segmentation, uv atlas) from a rig.
    Character(cmd::character::Args),
    /// Synthesise a capture with 3D ground truth (the studio), or film a rigged character.
    Synth(cmd::synth::Args),
    /// Train the stage(s) (eg, light, delta, tex) on a capture into a run folder (resumable).
    Train(cmd::train::Args),
    /// Evaluate a run on a capture: AMVIoU per method and train/test motion × camera split.
    Eval(cmd::eval::Args),
    /// Synthesise → train every stage → evaluate, printing the table.
    Demo(cmd::demo::Args),
    /// Compare two images: IoU, MSE (0–255 scale) and SSIM.
    Compare(cmd::compare::Args),
    /// Render the trained character driven by any motion: PNG frames (and an mp4 with ffmpeg).
    Animate(cmd::animate::Args),
    /// Render one textured frame of the trained character: any pose, any camera (TexNet).
    Render(cmd::render::Args),
    /// Export the trained character driven by a motion: OBJ/PLY sequences or one glTF with morph targets.
    Export(cmd::export::Args),
    /// Benchmarks that print a ratio against a baseline run in the same process.
    Bench(cmd::bench::Args),
    /// A local web viewer of a trained run: DOF sliders, motions, orbit camera.
    Serve(cmd::serve::Args),
}

/// Restores the default action of SIGPIPE (Rust ignores it), so that a report piped into a
/// reader that stops early (`ddc inspect F | head -1`) ends quietly, as Unix tools do,
/// instead of panicking on the failed write. Not for the commands that write to sockets
/// (`serve`, `bench serve`): a client that hangs up must not end the server.
fn quiet_broken_pipes() {
    #[cfg(unix)]
    // SAFETY: called once at start-up, before any thread is spawned; SIG_DFL is a valid
    // disposition for SIGPIPE.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    if !matches!(cli.command, Command::Serve(_) | Command::Bench(_)) {
        quiet_broken_pipes();
    }
    let result = match cli.command {
        Command::Inspect(args) => cmd::inspect::run(&args),
        Command::Pose(args) => cmd::pose::run(&args),
        Command::Character(args) => cmd::character::run(&args),
        Command::Synth(args) => cmd::synth::run(&args),
        Command::Train(args) => cmd::train::run(&args),
        Command::Eval(args) => cmd::eval::run(&args),
        Command::Demo(args) => cmd::demo::run(&args),
        Command::Compare(args) => cmd::compare::run(&args),
        Command::Animate(args) => cmd::animate::run(&args),
        Command::Render(args) => cmd::render::run(&args),
        Command::Export(args) => cmd::export::run(&args),
        Command::Bench(args) => cmd::bench::run(&args),
        Command::Serve(args) => cmd::serve::run(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("error: {err:#}");
            ExitCode::FAILURE
        }
    }
}
