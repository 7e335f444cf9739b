//! `spinbench layout`: check a marker layout for symmetries, or design one
//! without them (with a placement guide in latitude and longitude).

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use spinbench::measure::layout::Layout;
use spinbench::measure::layout::symmetry::{design, lat_lon, symmetries};

use super::{exit, fail};

/// Prints `layout`'s symmetries and near-symmetries (rotations that carry
/// at least half its markers onto markers).
fn report(layout: &Layout) {
    let n = layout.dirs.len();
    println!(
        "{n} markers, closest pair {:.1} deg apart; matching tolerance {:.1} deg",
        layout.min_separation().to_degrees(),
        spinbench::measure::layout::orient::tolerance(layout).to_degrees()
    );
    let s = symmetries(layout, 0.5);
    if s.is_empty() {
        let worst = spinbench::measure::layout::symmetry::worst_alias(layout);
        println!(
            "no symmetry: no rotation carries half the markers onto markers (the worst carries {worst} of {n}); every view fits one orientation"
        );
        return;
    }
    println!("symmetries and near-symmetries (orientation is defined only modulo these):");
    for x in s.iter().take(12) {
        let (axis, angle) = x.rotation.to_axis_angle();
        println!(
            "  {:6.1} deg about ({:+.3}, {:+.3}, {:+.3}): {} of {n} markers onto markers (rms {:.2} deg)",
            angle.to_degrees(),
            axis.x,
            axis.y,
            axis.z,
            x.matched,
            x.rms_rad.to_degrees()
        );
    }
    if s.len() > 12 {
        println!("  ... {} more", s.len() - 12);
    }
}

/// Runs `layout`.
pub fn run(
    file: &Option<PathBuf>,
    design_count: Option<usize>,
    seed: u64,
    out: &Option<PathBuf>,
) -> ExitCode {
    match (file, design_count) {
        (Some(path), None) => {
            let layout = match std::fs::read_to_string(path)
                .map_err(|e| e.to_string())
                .and_then(|t| Layout::from_csv(&t))
            {
                Ok(l) => l,
                Err(e) => return fail(exit::INPUT, format!("{}: {e}", path.display())),
            };
            report(&layout);
            ExitCode::SUCCESS
        }
        (None, Some(count)) => {
            let layout = match design(count, seed, 200) {
                Ok(l) => l,
                Err(e) => return fail(exit::USAGE, e),
            };
            if let Some(p) = out
                && let Err(e) = std::fs::write(p, layout.to_csv())
            {
                return fail(exit::OUTPUT, format!("{}: {e}", p.display()));
            }
            report(&layout);
            println!(
                "placement guide (latitude from the ball's equator, longitude from its x axis):"
            );
            println!("marker  latitude_deg  longitude_deg");
            for (i, d) in layout.dirs.iter().enumerate() {
                let (lat, lon) = lat_lon(*d);
                println!("{i:>6}  {lat:>12.1}  {lon:>13.1}");
            }
            if let Some(p) = out {
                println!("layout written to {}", display(p));
            }
            ExitCode::SUCCESS
        }
        _ => fail(
            exit::USAGE,
            "give a layout FILE to check, or --design N (not both)",
        ),
    }
}

fn display(p: &Path) -> String {
    p.display().to_string()
}
