//! The `spinbench` command line. The only code that prints or exits.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};

use spinbench::scene::Scene;

/// Exit codes (also listed in `--help` and the README).
mod exit {
    /// Bad command-line usage (clap's own code).
    pub const USAGE: u8 = 2;
    /// A scene file is unreadable or invalid.
    pub const SCENE: u8 = 3;
    /// Output could not be written.
    pub const OUTPUT: u8 = 5;
}

#[derive(Parser)]
#[command(
    name = "spinbench",
    version,
    about = "Validate and tune image-based 3D angular velocity measurement of spheres (Lin & Yang)",
    after_help = "Exit codes: 0 success, 2 usage error, 3 bad scene file, 5 output not writable."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Render a scene to frames plus exact ground truth.
    Render {
        /// Scene file (TOML).
        scene: PathBuf,
        /// Output folder (created if missing).
        #[arg(long)]
        out: PathBuf,
        /// Render only the first N frames.
        #[arg(long)]
        frames: Option<u32>,
    },
}

fn progress_bar(total: u64, what: &str) -> ProgressBar {
    let pb = ProgressBar::new(total);
    if let Ok(style) = ProgressStyle::with_template(&format!(
        "{what} [{{bar:40}}] {{pos}}/{{len}} ({{eta}} left)"
    )) {
        pb.set_style(style);
    }
    pb
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let _ = e.print();
            return ExitCode::from(if e.use_stderr() { exit::USAGE } else { 0 });
        }
    };
    match cli.command {
        Command::Render { scene, out, frames } => {
            let mut scene = match Scene::load(&scene) {
                Ok(s) => s,
                Err(e) => {
                    eprintln!("error: {e}");
                    return ExitCode::from(exit::SCENE);
                }
            };
            if let Some(n) = frames {
                scene.camera.frames = n.clamp(1, scene.camera.frames);
            }
            let pb = progress_bar(scene.camera.frames as u64, "render");
            let result = spinbench::sequence::write_sequence(&scene, &out, |done, _| {
                pb.set_position(done as u64)
            });
            pb.finish_and_clear();
            match result {
                Ok(()) => {
                    println!(
                        "wrote {} frames, truth.csv, stickers.csv and scene.toml to {}",
                        scene.camera.frames,
                        out.display()
                    );
                    ExitCode::SUCCESS
                }
                Err(e) => {
                    eprintln!("error: {e}");
                    ExitCode::from(exit::OUTPUT)
                }
            }
        }
    }
}
