//! The `spinbench` command line: one file per command, each owning its
//! arguments ([`clap::Args`]) and returning a typed [`error::CliError`],
//! which [`run`] prints once with its exit code; [`args`] holds the flags
//! several commands share. The only code that prints or exits; every
//! judgement (sticker words, lift choice, frame times, verdicts) is a
//! library function.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod advise;
mod args;
pub mod error;
mod layout;
mod measure;
mod merge;
mod render;
mod sweep;
mod verify;

pub use error::exit;

#[derive(Parser)]
#[command(
    name = "spinbench",
    version,
    about = "Validate and tune image-based 3D angular velocity measurement of spheres (Lin & Yang)",
    after_help = error::EXIT_HELP
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Render a scene to frames plus exact ground truth (default: the embedded calibration scene).
    Render(render::Args),
    /// Measure omega per sphere per window on a real (or rendered) image sequence.
    Measure(measure::Args),
    /// Sweep axis angle, speed, sticker count and size, noise, radius, window
    /// and method; write trials.csv and cells.csv (default: the embedded sweep).
    Sweep(sweep::Args),
    /// Which sticker count and size to glue on for a rig (a focused sweep).
    Advise(advise::Args),
    /// Learn a ball's sticker layout from frames of it spinning slowly enough to track
    /// (30 frames at up to 15 deg/frame do), check a layout for symmetries (views that
    /// fit more than one orientation), or design one without them, with a placement guide.
    Layout(layout::Args),
    /// Join the folders of sweep shards into one.
    Merge(merge::Args),
    /// Render a scene in memory, measure it and compare with the truth.
    ///
    /// Per sphere: the windows answered ok (uncertain ones count with the failures: they
    /// do not claim the tolerance), the median and worst errors of those against the
    /// scene's [tolerance], the failures and the verdict; exit 6 past the tolerance.
    Verify(verify::Args),
}

/// Parses the command line, runs the command and prints its error, if any,
/// once.
pub fn run() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let _ = e.print();
            return ExitCode::from(if e.use_stderr() { exit::USAGE } else { 0 });
        }
    };
    let result = match &cli.command {
        Command::Render(a) => render::run(a),
        Command::Measure(a) => measure::run(a),
        Command::Sweep(a) => sweep::run(a),
        Command::Advise(a) => advise::run(a),
        Command::Layout(a) => layout::run(a),
        Command::Merge(a) => merge::run(a),
        Command::Verify(a) => verify::run(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            if let Some(m) = &e.message {
                eprintln!("error: {m}");
            }
            ExitCode::from(e.code)
        }
    }
}
