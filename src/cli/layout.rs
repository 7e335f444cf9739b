//! `spinbench layout`: learn a ball's sticker layout from slow frames, check
//! a layout for symmetries, or design one without them (with a placement
//! guide in latitude and longitude).

use std::path::{Path, PathBuf};

use spinbench::measure::known_layout::symmetry::{self, lat_lon, symmetries};
use spinbench::measure::known_layout::{Layout, learn};

use super::args::{MethodArgs, TimingArgs};
use super::error::{CliError, error, exit, fail};

/// `spinbench layout`'s arguments.
#[derive(clap::Args)]
pub struct Args {
    /// Frames to learn from (a folder, image files or a TIFF stack, as for measure);
    /// or one layout CSV (marker,x,y,z[,diameter_deg][,color]) to check.
    pub inputs: Vec<PathBuf>,
    /// A layout CSV to check for symmetries.
    #[arg(long, value_name = "FILE.csv", conflicts_with_all = ["inputs", "design"])]
    pub check: Option<PathBuf>,
    /// Design a layout of N stickers instead.
    #[arg(long, value_name = "N", conflicts_with = "inputs")]
    pub design: Option<usize>,
    /// Seed of the design.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Where to write the learned or designed layout (CSV).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Frame rate of the frames to learn from, frames per second.
    #[arg(long)]
    pub fps: Option<f64>,
    /// What the marks look like, as for measure.
    #[arg(long = "markers", default_value = "auto")]
    pub sticker_color: Vec<String>,
    /// A known layout of the ball (e.g. a rendered ball's layout_0.csv): say how well
    /// the learned one recovers it.
    #[arg(long, value_name = "FILE.csv")]
    pub truth: Option<PathBuf>,
    /// A known layout to refine from the frames instead of learning one (a
    /// printed pattern whose dots were drawn through a stencil or glued by
    /// hand, a few degrees off): each sticker moved to where the frames see
    /// it; write it with --out and measure with it.
    #[arg(long, value_name = "FILE.csv", conflicts_with = "truth")]
    pub refine: Option<PathBuf>,
    #[command(flatten)]
    pub method: MethodArgs,
    #[command(flatten)]
    pub timing: TimingArgs,
}

/// Prints `layout`'s symmetries and near-symmetries (rotations that carry
/// at least half its stickers onto stickers).
fn report(layout: &Layout) {
    let n = layout.dirs.len();
    println!(
        "{n} markers, closest pair {:.1} deg apart; matching tolerance {:.1} deg",
        layout.min_separation().to_degrees(),
        spinbench::measure::known_layout::orient::tolerance(layout).to_degrees()
    );
    let s = symmetries(layout, 0.5);
    if s.is_empty() {
        let worst = spinbench::measure::known_layout::symmetry::worst_alias(layout);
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

/// Runs `layout`: check a layout (`--check FILE`, or one CSV given), design
/// one (`--design N`), or learn one from frames.
pub fn run(a: &Args) -> Result<(), CliError> {
    let check = match (&a.check, a.inputs.as_slice()) {
        (Some(c), _) => Some(c.clone()),
        (None, [one])
            if one
                .extension()
                .is_some_and(|e| e.eq_ignore_ascii_case("csv")) =>
        {
            Some(one.clone())
        }
        _ => None,
    };
    match (check, a.design) {
        (Some(file), None) => self::check(&file),
        (None, Some(n)) => design(n, a.seed, &a.out),
        (None, None) if !a.inputs.is_empty() && a.refine.is_some() => refine(
            &a.inputs,
            a.fps,
            &a.sticker_color,
            &a.method,
            &a.timing,
            (a.refine.as_deref().unwrap_or(Path::new("")), &a.out),
        ),
        (None, None) if !a.inputs.is_empty() => learn(
            &a.inputs,
            a.fps,
            &a.sticker_color,
            &a.method,
            &a.timing,
            (&a.out, &a.truth),
        ),
        _ => fail(
            exit::USAGE,
            "give frames to learn a layout from, a layout FILE.csv to check, or --design N",
        ),
    }
}

/// `layout --check FILE`.
fn check(path: &Path) -> Result<(), CliError> {
    match read(path) {
        Ok(l) => {
            report(&l);
            Ok(())
        }
        Err(e) => Err(e),
    }
}

/// A layout file, or the exit for an unreadable or invalid one.
pub(super) fn read(path: &Path) -> Result<Layout, CliError> {
    Layout::from_file(path).map_err(|e| error(exit::INPUT, e))
}

/// `layout --design N`.
/// Designs a layout of `count` stickers without symmetry (seeded), writes
/// it to `out` if given and prints its placement guide.
pub(super) fn design(count: usize, seed: u64, out: &Option<PathBuf>) -> Result<(), CliError> {
    let layout = match symmetry::design(count, seed, 200) {
        Ok(l) => l,
        Err(e) => return fail(exit::USAGE, e),
    };
    if let Some(p) = out
        && let Err(e) = std::fs::write(p, layout.to_csv())
    {
        return fail(exit::OUTPUT, format!("{}: {e}", p.display()));
    }
    report(&layout);
    println!("placement guide (latitude from the ball's equator, longitude from its x axis):");
    println!("marker  latitude_deg  longitude_deg");
    for (i, d) in layout.dirs.iter().enumerate() {
        let (lat, lon) = lat_lon(*d);
        println!("{i:>6}  {lat:>12.1}  {lon:>13.1}");
    }
    if let Some(p) = out {
        println!("layout written to {}", display(p));
    }
    Ok(())
}

/// `layout FRAMES... --fps F --out FILE`: the layout of the ball seen in
/// the most frames, learned from its tracked stickers.
fn learn(
    frames: &[PathBuf],
    fps: Option<f64>,
    colors: &[String],
    m: &MethodArgs,
    timing: &TimingArgs,
    (out, truth): (&Option<PathBuf>, &Option<PathBuf>),
) -> Result<(), CliError> {
    let Some(fps) = fps else {
        return fail(exit::USAGE, "learning a layout from frames needs --fps");
    };
    let truth = truth.as_deref().map(read).transpose()?;
    let (sphere, rows) = most_seen(frames, fps, colors, m, timing, "learning")?;
    let learned = match learn::learn(&rows) {
        Ok(l) => l,
        Err(e) => return fail(exit::INPUT, format!("sphere {sphere}: {e}")),
    };
    let n = learned.layout.dirs.len();
    println!(
        "sphere {sphere}: {n} markers learned from {} of {} frames ({} tracks rejoined when their marker came back into view); sightings per marker {}..{}; rms {:.2} deg of a sighting from its marker",
        learned.frames_used,
        learned.frames,
        learned.merged,
        learned.sightings_per_sticker.iter().min().unwrap_or(&0),
        learned.sightings_per_sticker.iter().max().unwrap_or(&0),
        learned.rms_rad.to_degrees()
    );
    if let Some(t) = &truth {
        match learn::recovery(&learned.layout, t) {
            Some(r) => println!(
                "against the known layout ({} markers): {} of {n} learned markers on known ones, rms {:.2} deg",
                t.dirs.len(),
                r.matched,
                r.rms_rad.to_degrees()
            ),
            None => println!(
                "against the known layout: no rotation puts half the learned markers on known ones"
            ),
        }
    }
    report(&learned.layout);
    if let Some(p) = out {
        if let Err(e) = std::fs::write(p, learned.layout.to_csv()) {
            return fail(exit::OUTPUT, format!("{}: {e}", p.display()));
        }
        println!("layout written to {}", display(p));
    }
    Ok(())
}

/// `layout FRAMES... --fps F --refine PATTERN.csv [--out FILE]`: the
/// pattern's stickers moved to where the frames see them.
fn refine(
    frames: &[PathBuf],
    fps: Option<f64>,
    colors: &[String],
    m: &MethodArgs,
    timing: &TimingArgs,
    (pattern, out): (&Path, &Option<PathBuf>),
) -> Result<(), CliError> {
    let Some(fps) = fps else {
        return fail(exit::USAGE, "refining a layout from frames needs --fps");
    };
    let pattern = read(pattern)?;
    let (sphere, rows) = most_seen(frames, fps, colors, m, timing, "refining on")?;
    let r = match spinbench::measure::known_layout::refine::refine(&pattern, &rows) {
        Ok(r) => r,
        Err(e) => return fail(exit::INPUT, format!("sphere {sphere}: {e}")),
    };
    let moved: Vec<(usize, f64)> = (r.shifts_rad.iter().zip(&r.sightings_per_sticker))
        .enumerate()
        .filter(|(_, (_, n))| **n >= 3)
        .map(|(i, (s, _))| (i, s.to_degrees()))
        .collect();
    let median = spinbench::stats::median(&moved.iter().map(|m| m.1).collect::<Vec<_>>());
    let largest = moved.iter().copied().max_by(|a, b| a.1.total_cmp(&b.1));
    println!(
        "sphere {sphere}: {} of {} frames oriented against the pattern; {} of {} markers seen in 3 or more and moved, by {:.2} deg in the median{}; a sighting's rms from its marker {:.2} -> {:.2} deg",
        r.frames_used,
        r.frames,
        moved.len(),
        r.layout.dirs.len(),
        median.unwrap_or(0.0),
        largest.map_or(String::new(), |(i, d)| format!(
            ", {d:.2} deg at most (marker {})",
            r.layout.stickers[i].sticker
        )),
        r.rms_rad.0.to_degrees(),
        r.rms_rad.1.to_degrees()
    );
    if let Some(p) = out {
        if let Err(e) = std::fs::write(p, r.layout.to_csv()) {
            return fail(exit::OUTPUT, format!("{}: {e}", p.display()));
        }
        println!("refined layout written to {}", display(p));
    }
    Ok(())
}

/// The sightings of the sphere seen with the most stickers in the frames
/// (saying so when there were several), with its id.
fn most_seen(
    frames: &[PathBuf],
    fps: f64,
    colors: &[String],
    m: &MethodArgs,
    timing: &TimingArgs,
    doing: &str,
) -> Result<(usize, Vec<spinbench::measure::known_layout::Sighting>), CliError> {
    let sightings = super::measure::sightings(frames, fps, colors, m, timing)?;
    let Some(learn::MostSeen {
        sphere,
        sightings: rows,
        spheres,
    }) = learn::most_seen(sightings)
    else {
        return Err(error(exit::INPUT, "no sphere was found in the frames"));
    };
    if spheres > 1 {
        eprintln!(
            "{spheres} spheres were found; {doing} sphere {sphere}, the one with the most markers seen"
        );
    }
    Ok((sphere, rows))
}

fn display(p: &Path) -> String {
    p.display().to_string()
}
