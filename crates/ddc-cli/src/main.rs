//! `ddc`: build, inspect and pose dynamic characters (see the README for each subcommand).

mod cmd;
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
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Inspect(args) => cmd::inspect::run(&args),
        Command::Pose(args) => cmd::pose::run(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("error: {err:#}");
            ExitCode::FAILURE
        }
    }
}
