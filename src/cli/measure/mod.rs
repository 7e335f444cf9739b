//! `spinbench measure`: ω per sphere per window on an image sequence.
//!
//! Rows are written and flushed as soon as they exist, so nothing written
//! is lost when a later frame fails; notes on what was skipped, gaps, bit
//! depth and the stickers learned go to standard error.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::PathBuf;

use spinbench::input::Recording;
use spinbench::measure::beads::BeadTable;
use spinbench::measure::{
    CSV_HEADER, MeasureOptions, Measurer, OrientationRow, PrepareError, RecordingRun, RunErrorKind,
};

mod notes;

use notes::{Tally, closing_notes, jump_notes, recurrence_notes};

use super::args::{MethodArgs, TimingArgs, progress_bar, settings};
use super::error::{CliError, error, exit, fail};

/// `spinbench measure`'s arguments.
#[derive(clap::Args)]
pub struct Args {
    /// A folder of frames (natural order, non-images skipped), image files, or one
    /// multi-page TIFF stack (read page by page).
    #[arg(required = true)]
    frames: Vec<PathBuf>,
    /// Frame rate of the recording, frames per second.
    #[arg(long)]
    fps: f64,
    /// What the marks look like: auto (learned from the first frames), dark, bright, a
    /// colour (red, orange, yellow, green, cyan, blue, magenta) or R,G,B (0-255); repeat
    /// for several kinds on one ball.
    #[arg(
        long = "markers",
        visible_alias = "sticker-color",
        default_value = "auto"
    )]
    sticker_color: Vec<String>,
    #[command(flatten)]
    method: MethodArgs,
    /// Output CSV (default: standard output).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Write each frame annotated with circles, sticker centres and the axis.
    #[arg(long)]
    overlay: Option<PathBuf>,
    /// Write one row per bead over the whole recording to this CSV: frames seen,
    /// windows ok, median |omega| and its spread, radius, centre speed, rolling ratio
    /// |omega| R / |v|, and what its other windows failed as.
    #[arg(long, value_name = "FILE.csv")]
    beads: Option<PathBuf>,
    /// The scale, millimetres per pixel: the bead table's speeds also in mm/s.
    #[arg(long, value_name = "MM")]
    mm_per_px: Option<f64>,
    #[command(flatten)]
    timing: TimingArgs,
    #[command(flatten)]
    layout: LayoutArgs,
}

/// A known sticker layout: what `measure --layout` reads.
#[derive(clap::Args)]
pub struct LayoutArgs {
    /// The ball's sticker layout (CSV marker,x,y,z[,diameter_deg][,color]: body-frame
    /// directions; `render` writes layout_0.csv): orient every frame against it and take
    /// omega from the orientations, for spins too fast for frame-to-frame tracking.
    #[arg(long, value_name = "FILE.csv")]
    pub layout: Option<PathBuf>,
    /// With --layout: the fastest spin to consider, rpm (bounds the aliases of a fast
    /// spin; default: at most half a turn per frame).
    #[arg(long, requires = "layout")]
    pub max_rpm: Option<f64>,
    /// With --layout: write each frame's orientation (frame, sphere, time_s, qw, qx, qy,
    /// qz as camera_from_body, rms_deg, markers, seen, rivals, status) to this CSV.
    #[arg(long, value_name = "FILE.csv", requires = "layout")]
    pub orientations: Option<PathBuf>,
}

/// Runs `measure`.
pub fn run(a: &Args) -> Result<(), CliError> {
    let (frames, fps, colors, m, out, overlay, layout, timing) = (
        &a.frames,
        a.fps,
        &a.sticker_color,
        &a.method,
        &a.out,
        &a.overlay,
        &a.layout,
        &a.timing,
    );
    let (opts, recording, focal) = prepare(frames, fps, colors, m, timing, Some(layout))?;
    let (plan, notes) = (&recording.plan, &recording.notes);
    if timing.dry_run {
        for n in notes {
            eprintln!("{n}");
        }
        println!("frame,time_s,file");
        for p in plan.iter() {
            println!("{},{:.9},{}", p.number, p.time_s, p.path.display());
        }
        return Ok(());
    }
    if let Some(dir) = overlay
        && let Err(e) = std::fs::create_dir_all(dir)
    {
        return fail(exit::OUTPUT, format!("{}: {e}", dir.display()));
    }
    let mut sink = Sink::open(out)?;
    sink.line(CSV_HEADER)?;
    // (What was skipped and the gaps, once the output is known writable.)
    for n in notes {
        eprintln!("{n}");
    }
    let mut orient_sink = orientation_sink(layout)?;
    let mut tally = Tally::default();
    if let Some(s) = a.mm_per_px
        && !(s.is_finite() && s > 0.0)
    {
        return fail(exit::USAGE, format!("--mm-per-px must be > 0, got {s}"));
    }
    tally.beads = BeadTable::new(a.mm_per_px);
    let beads_sink = a
        .beads
        .as_ref()
        .map(|p| Sink::open(&Some(p.clone())))
        .transpose()?;
    let sinks = (&mut sink, orient_sink.as_mut());
    let measured = measure_all(&recording, opts, focal, overlay, sinks, &mut tally);
    // The bead table of what was measured, also when a frame stopped the run.
    if let Some(s) = beads_sink {
        write_beads(s, &tally.beads)?;
    }
    let measurer = measured?;
    if let Some(m) = &measurer {
        closing_notes(m);
        jump_notes(m, &tally);
        recurrence_notes(m, &tally);
    }
    eprintln!("{}", tally.summary(plan.len()));
    if tally.ok == 0 {
        return Err(CliError::quiet(exit::NO_OMEGA));
    }
    Ok(())
}

/// The `--orientations` file, opened with its header written.
fn orientation_sink(layout: &LayoutArgs) -> Result<Option<Sink>, CliError> {
    let Some(p) = &layout.orientations else {
        return Ok(None);
    };
    let mut s = Sink::open(&Some(p.clone()))?;
    s.line(ORIENTATION_HEADER)?;
    Ok(Some(s))
}

/// The options, the recording (its frames planned with their numbers,
/// times and crop origins, and the notes for the user: skipped files,
/// gaps) and the focal length given: the library's [`Settings`] from the
/// flags.
fn prepare(
    frames: &[PathBuf],
    fps: f64,
    colors: &[String],
    m: &MethodArgs,
    timing: &TimingArgs,
    layout: Option<&LayoutArgs>,
) -> Result<(MeasureOptions, Recording, Option<f64>), CliError> {
    let mut s = settings(fps, colors, m, Some(timing));
    if let Some(l) = layout {
        s.layout = l.layout.clone();
        s.max_rpm = l.max_rpm;
    }
    let refused = |e: PrepareError| {
        let code = match e {
            PrepareError::Setting(_) => exit::USAGE,
            PrepareError::Recording(_) | PrepareError::Layout(_) => exit::INPUT,
        };
        error(code, e)
    };
    let opts = s.options().map_err(refused)?;
    let focal = s.focal().map_err(|e| error(exit::USAGE, e))?;
    let recording = s.recording(frames).map_err(refused)?;
    Ok((opts, recording, focal))
}

/// Reads and measures the frames, keeping each frame's whole stickers with
/// their track ids (for `layout`: learning a layout); no rows are written.
pub(super) fn sightings(
    frames: &[PathBuf],
    fps: f64,
    colors: &[String],
    m: &MethodArgs,
    timing: &TimingArgs,
) -> Result<Vec<spinbench::measure::known_layout::Sighting>, CliError> {
    let (mut opts, recording, focal) = prepare(frames, fps, colors, m, timing, None)?;
    for n in &recording.notes {
        eprintln!("{n}");
    }
    opts.sightings = true;
    let mut none = Sink {
        out: Box::new(std::io::sink()),
        name: "-".into(),
        to_stdout: false,
    };
    let mut tally = Tally::default();
    let m = measure_all(
        &recording,
        opts,
        focal,
        &None,
        (&mut none, None),
        &mut tally,
    )?;
    Ok(m.map(|mut m| m.take_sightings()).unwrap_or_default())
}

/// Reads, measures and writes every planned frame; returns the measurer
/// (`None` if there was no frame).
fn measure_all(
    recording: &Recording,
    opts: MeasureOptions,
    focal_px: Option<f64>,
    overlay: &Option<PathBuf>,
    (sink, mut orient_sink): (&mut Sink, Option<&mut Sink>),
    tally: &mut Tally,
) -> Result<Option<Measurer>, CliError> {
    let pb = progress_bar(recording.plan.len() as u64, "measure");
    if sink.to_stdout || recording.plan.len() < 50 {
        pb.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    let stop = |code: CliError| {
        pb.finish_and_clear();
        code
    };
    let mut run = RecordingRun::new(recording, opts, focal_px);
    let mut index = 0;
    while let Some(step) = run.next() {
        let step = match step {
            Ok(s) => s,
            Err(e) => {
                // What was measured before the bad frame is written first.
                for r in &e.rows {
                    tally.add(r);
                    sink.line(&r.csv_row()).map_err(stop)?;
                }
                let code = match e.kind {
                    RunErrorKind::Options(_) => exit::USAGE,
                    _ => exit::INPUT,
                };
                return Err(stop(error(code, e)));
            }
        };
        if let (Some(dir), Some(frame), Some(planned), Some(m)) =
            (overlay, &step.frame, &step.planned, run.measurer())
        {
            let stem = planned
                .path
                .file_stem()
                .map(|n| n.to_string_lossy().into_owned());
            // (A stack's or a camera file's pages share one file name.)
            let name = match (stem, planned.page) {
                (Some(s), Some(page)) => format!("{s}_{page:05}"),
                (Some(s), None) => s,
                (None, _) => format!("{index:05}"),
            };
            spinbench::overlay::save(frame, &m.latest(), &dir.join(format!("{name}_overlay.png")))
                .map_err(|e| stop(error(exit::OUTPUT, e)))?;
        }
        for r in &step.rows {
            tally.add(r);
            sink.line(&r.csv_row()).map_err(stop)?;
        }
        if let Some(s) = orient_sink.as_deref_mut() {
            for o in &step.orientations {
                s.line(&orientation_row(o)).map_err(stop)?;
            }
        }
        if let (Some(f), Some(m)) = (&step.frame, run.measurer()) {
            let found = m.found();
            tally.beads.add_frame(f.index, found.iter().copied());
            for id in found {
                if let Some(last) = m.recurrence_last_frame(id) {
                    tally.recurrence_ends(id, last);
                }
            }
        }
        if let Some(f) = step.frame {
            run.recycle(f);
            pb.inc(1);
            index += 1;
        }
    }
    pb.finish_and_clear();
    Ok(run.into_measurer())
}

/// Writes the bead table (`--beads`) to `sink`.
fn write_beads(mut sink: Sink, beads: &BeadTable) -> Result<(), CliError> {
    let mut w = csv::Writer::from_writer(Vec::new());
    for r in beads.rows() {
        w.serialize(r).map_err(|e| error(exit::OUTPUT, e))?;
    }
    let text = w.into_inner().map_err(|e| error(exit::OUTPUT, e))?;
    let text = String::from_utf8_lossy(&text);
    if text.is_empty() {
        sink.line(spinbench::measure::beads::BEADS_HEADER)?;
    }
    for line in text.lines() {
        sink.line(line)?;
    }
    Ok(())
}

/// Header of the `--orientations` CSV.
const ORIENTATION_HEADER: &str =
    "frame,sphere,time_s,qw,qx,qy,qz,rms_deg,markers,seen,rivals,status";

/// One `--orientations` row: the quaternion is scalar-first
/// `camera_from_body`; `status` is `ok` or `unmatched`.
fn orientation_row(o: &OrientationRow) -> String {
    match &o.orientation {
        Some(x) => {
            let q = x.camera_from_body;
            format!(
                "{},{},{:.9},{:.9},{:.9},{:.9},{:.9},{:.4},{},{},{},ok",
                o.frame,
                o.sphere,
                o.time_s,
                q.w,
                q.x,
                q.y,
                q.z,
                x.rms_rad.to_degrees(),
                x.matched,
                o.seen,
                x.rivals
            )
        }
        None => format!(
            "{},{},{:.9},,,,,,0,{},,unmatched",
            o.frame, o.sphere, o.time_s, o.seen
        ),
    }
}

/// Where the rows go: a file or standard output, each line flushed.
struct Sink {
    out: Box<dyn Write>,
    name: String,
    to_stdout: bool,
}

impl Sink {
    fn open(out: &Option<PathBuf>) -> Result<Sink, CliError> {
        Ok(match out {
            Some(p) => Sink {
                out: Box::new(BufWriter::new(
                    File::create(p)
                        .map_err(|e| error(exit::OUTPUT, format!("{}: {e}", p.display())))?,
                )),
                name: p.display().to_string(),
                to_stdout: false,
            },
            None => Sink {
                out: Box::new(BufWriter::new(std::io::stdout())),
                name: "stdout".into(),
                to_stdout: true,
            },
        })
    }

    /// Writes and flushes one line. A closed standard output
    /// (`measure ... | head`) is the reader's choice, not an error: it
    /// ends the run with success.
    fn line(&mut self, text: &str) -> Result<(), CliError> {
        writeln!(self.out, "{text}")
            .and_then(|_| self.out.flush())
            .map_err(|e| {
                if self.to_stdout && e.kind() == std::io::ErrorKind::BrokenPipe {
                    CliError::closed()
                } else {
                    error(exit::OUTPUT, format!("{}: {e}", self.name))
                }
            })
    }
}
