//! `spinbench advise`: which stickers to glue on for a rig, from a focused
//! sweep in the rig's looks, with the layout and lens advice that go with
//! them.

use std::path::PathBuf;

use spinbench::measure::stickers::kind::StickerKind;

use super::error::{CliError, exit, fail};

/// `spinbench advise`'s arguments.
#[derive(clap::Args)]
pub struct Args {
    /// Sphere diameter, mm.
    #[arg(long)]
    sphere_diameter_mm: f64,
    /// Image scale, pixels per mm.
    #[arg(long)]
    px_per_mm: f64,
    /// Frame rate, frames per second.
    #[arg(long)]
    fps: f64,
    /// Fastest expected spin, rpm.
    #[arg(long)]
    max_rpm: f64,
    /// Read noise sigma, 8-bit DN.
    #[arg(long, default_value_t = 2.0)]
    noise: f64,
    /// Axis angles from the optical axis: any, or MIN:MAX degrees.
    #[arg(long, default_value = "any", value_parser = parse_axis)]
    axis: (f64, f64),
    /// Trials per cell.
    #[arg(long, default_value_t = 8)]
    trials: u32,
    #[command(flatten)]
    look: LookArgs,
    /// When the rig needs a known layout: design one of the recommended count
    /// (no rotation carries more than a third of its stickers onto stickers), write it
    /// to this CSV and print its placement guide.
    #[arg(long, value_name = "FILE.csv")]
    layout_out: Option<PathBuf>,
    /// Camera (lens) to ball distance, mm: says what the lens costs the
    /// orthographic lift and what to tell `measure`.
    #[arg(long, conflicts_with = "lens_mm")]
    working_distance_mm: Option<f64>,
    /// Your lens's focal length, mm (with --pixel-um): the working distance
    /// follows from --px-per-mm.
    #[arg(long, requires = "pixel_um")]
    lens_mm: Option<f64>,
    /// Your sensor's pixel pitch, µm (with --lens-mm).
    #[arg(long, requires = "lens_mm")]
    pixel_um: Option<f64>,
}

/// What a rig's frames look like, for `advise` (default: the sweep's
/// randomised looks).
#[derive(Debug, Clone, clap::Args)]
pub struct LookArgs {
    /// Your marks: a colour name or R,G,B (0-255) of your stickers, or dark
    /// (black dots) or bright (white dots). Default: any of them.
    #[arg(long, value_parser = parse_sticker)]
    pub marker_color: Option<StickerKind>,
    /// Your ball's colour: a colour name or R,G,B (0-255). Default: drawn.
    #[arg(long, value_parser = parse_rgb)]
    pub ball_color: Option<[f64; 3]>,
    /// Behind the ball: plain, wall (a grainy surface) or any.
    #[arg(long, default_value = "any", value_parser = ["plain", "wall", "any"])]
    pub background: String,
    /// Motion blur: none (a short shutter) or any (up to half the frame period).
    #[arg(long, default_value = "any", value_parser = ["none", "any"])]
    pub blur: String,
    /// Your camera stores JPEG (a webcam, a phone, an MJPEG camera) at this
    /// quality, 1-100: every trial's frames are stored so. Default: lossless.
    #[arg(long, value_parser = clap::value_parser!(u8).range(1..=100))]
    pub jpeg_quality: Option<u8>,
}

impl LookArgs {
    /// The sweep's default look ranges narrowed by these flags.
    pub fn ranges(&self) -> Result<spinbench::sweep::look::LookRanges, String> {
        let mut r = spinbench::sweep::look::LookRanges::for_rig(
            self.marker_color,
            self.ball_color,
            &self.background,
            &self.blur,
        )?;
        r.store_as_jpeg(self.jpeg_quality)?;
        Ok(r)
    }
}

/// `any` or `MIN:MAX` degrees (0-90).
fn parse_axis(s: &str) -> Result<(f64, f64), String> {
    if s == "any" {
        return Ok((0.0, 90.0));
    }
    let v: Vec<f64> = s.split(':').filter_map(|x| x.trim().parse().ok()).collect();
    match v.as_slice() {
        [a, b] if (0.0..=90.0).contains(a) && (0.0..=90.0).contains(b) && a <= b => Ok((*a, *b)),
        _ => Err(format!(
            "{s}: expected any or MIN:MAX with 0 <= MIN <= MAX <= 90"
        )),
    }
}

/// A sticker word (see `measure --markers`), not `auto`.
fn parse_sticker(s: &str) -> Result<StickerKind, String> {
    match StickerKind::parse(s)? {
        StickerKind::Auto => {
            Err("auto is not a colour: name your marks, or leave the flag out".into())
        }
        m => Ok(m),
    }
}

/// A colour name or R,G,B (0-255) as linear albedo 0-1.
fn parse_rgb(s: &str) -> Result<[f64; 3], String> {
    spinbench::sweep::look::ball_rgb(s)
}

/// Runs `advise`: the focused sweep, the setups it found, the layout and
/// the lens to use.
pub fn run(args: &Args) -> Result<(), CliError> {
    use spinbench::sweep::advise::{MAX_ERROR, MIN_SUCCESS, Rig, advise, check};
    let look = &args.look;
    let rig = Rig {
        diameter_mm: args.sphere_diameter_mm,
        px_per_mm: args.px_per_mm,
        fps: args.fps,
        max_rpm: args.max_rpm,
        noise_dn: args.noise,
        polar_deg: args.axis,
        trials: args.trials.max(1),
        look: match look.ranges() {
            Ok(r) => r,
            Err(e) => return fail(exit::USAGE, e),
        },
    };
    if let Err(e) = check(&rig) {
        return fail(exit::USAGE, e);
    }
    // (The lens is checked before the sweep: a bad value fails at once.)
    let lens = match lens_note(args) {
        Ok(l) => l,
        Err(e) => return fail(exit::USAGE, e),
    };
    let a = advise(&rig, MIN_SUCCESS, MAX_ERROR);
    let Rig {
        diameter_mm,
        px_per_mm,
        fps,
        max_rpm,
        noise_dn,
        polar_deg,
        ..
    } = rig;
    println!(
        "rig: {diameter_mm} mm sphere at {px_per_mm} px/mm (radius {:.1} px), {fps} fps, up to {max_rpm} rpm ({:.2} deg/frame), noise {noise_dn} DN, axis {:.0}-{:.0} deg",
        diameter_mm * px_per_mm / 2.0,
        a.speeds_deg_per_frame.last().copied().unwrap_or(0.0),
        polar_deg.0,
        polar_deg.1
    );
    println!(
        "looks: marks {}, ball {}, background {}, blur {}{} (each trial drawn from these; see the sweep's [look])",
        look.marker_color
            .map(|m| m.name())
            .unwrap_or_else(|| "of any kind and colour".into()),
        look.ball_color
            .map(|c| format!(
                "{:.0},{:.0},{:.0}",
                255.0 * c[0],
                255.0 * c[1],
                255.0 * c[2]
            ))
            .unwrap_or_else(|| "of any colour".into()),
        look.background,
        look.blur,
        look.jpeg_quality.map_or(String::new(), |q| format!(
            ", stored as JPEG of quality {q}"
        ))
    );
    print_setups(&a.setups);
    println!("{lens}");
    recommend(args, &a)
}

/// Prints the recommendation (and the setup on fresh trials), and what a
/// rig that needs a known layout is told.
fn recommend(args: &Args, a: &spinbench::sweep::advise::Advice) -> Result<(), CliError> {
    use spinbench::sweep::advise::MIN_SUCCESS;
    match &a.recommendation {
        Ok(i) => {
            let s = &a.setups[*i];
            println!(
                "recommendation: {} stickers of {:.2} mm ({:.0} % success, median |omega| error {:.2} %)",
                s.count,
                s.diameter_mm,
                100.0 * s.success,
                100.0 * s.median_error.unwrap_or(0.0)
            );
            if let Some(c) = &a.confirmed {
                println!("{}", confirmed_note(c, MIN_SUCCESS));
            }
            if let Some(code) = layout_advice(args, a, s) {
                return code;
            }
        }
        Err(why) => println!("recommendation: none. {why}"),
    }
    Ok(())
}

/// The recommended setup on fresh trials (see `Advice::confirmed`), and
/// whether it still reaches `min_success` there.
fn confirmed_note(c: &spinbench::sweep::advise::Setup, min_success: f64) -> String {
    let pct = |x: Option<f64>| x.map_or("-".into(), |v| format!("{:.0} %", 100.0 * v));
    format!(
        "on fresh trials ({}x as many, another seed): {:.0} % success ({:.0}-{:.0} %), {:.0} % correct within 2 % and 2 deg, {:.0} % confidently wrong, intervals covering {}, median |omega| error {:.2} %{}",
        spinbench::sweep::advise::CONFIRM_TRIALS,
        100.0 * c.success,
        100.0 * c.success_interval.0,
        100.0 * c.success_interval.1,
        100.0 * c.correct,
        100.0 * c.confidently_wrong,
        pct(c.coverage),
        100.0 * c.median_error.unwrap_or(f64::NAN),
        if c.success < min_success {
            format!(
                " (below the {:.0} % it was chosen for: expect this)",
                100.0 * min_success
            )
        } else {
            String::new()
        }
    )
}

/// What a recommendation that needs a known layout tells the user (and,
/// with `--layout-out`, the layout designed, written and guided: its exit
/// code).
fn layout_advice(
    args: &Args,
    a: &spinbench::sweep::advise::Advice,
    s: &spinbench::sweep::advise::Setup,
) -> Option<Result<(), CliError>> {
    let max_rpm = args.max_rpm;
    if s.method == spinbench::measure::Method::Layout {
        let file = args
            .layout_out
            .as_ref()
            .map_or("layout.csv".into(), |p| p.display().to_string());
        let glue = if args.layout_out.is_some() {
            "Glue the markers where the guide below says".to_string()
        } else {
            format!(
                "Glue the markers where `spinbench layout --design {} --out layout.csv` says (or give advise --layout-out)",
                s.count
            )
        };
        println!(
            "this rig needs a known layout: at up to {:.1} deg/frame no setup tracks stickers from frame to frame well enough. {glue} (or learn the layout from a slow take: `spinbench layout FRAMES --fps F --out {file}`) and measure with `--layout {file} --max-rpm {max_rpm}`",
            a.speeds_deg_per_frame.last().copied().unwrap_or(0.0),
        );
        if args.layout_out.is_some() {
            return Some(super::layout::design(s.count as usize, 1, &args.layout_out));
        }
    } else if args.layout_out.is_some() {
        println!(
            "no layout written: this rig tracks stickers from frame to frame, and any placement that keeps them apart does"
        );
    }
    None
}

/// What the lens costs and what to tell `measure` (from --working-distance-mm
/// or --lens-mm with --pixel-um; without them, what to give).
fn lens_note(args: &Args) -> Result<String, String> {
    use spinbench::sweep::lens_advice::{TELECENTRIC_RADII, distance_of, lens_advice};
    let focal = match (args.lens_mm, args.pixel_um) {
        (Some(l), Some(p)) if l > 0.0 && p > 0.0 => Some(l / p * 1000.0),
        (Some(_), Some(_)) => return Err("--lens-mm and --pixel-um must be > 0".into()),
        _ => None,
    };
    let distance = match (focal, args.working_distance_mm) {
        (Some(f), _) => distance_of(f, args.px_per_mm),
        (None, Some(d)) => d,
        (None, None) => {
            return Ok("lens: not given. The sweep above draws a telecentric lens; through a lens at D ball radii the orthographic lift reads |omega| about R/D high (7 % at 14 radii). Give advise --working-distance-mm (or --lens-mm with --pixel-um) to see yours".into());
        }
    };
    let a = lens_advice(
        args.sphere_diameter_mm,
        args.px_per_mm,
        distance,
        args.fps,
        args.max_rpm,
    )
    .ok_or_else(|| {
        format!("--working-distance-mm must put the camera outside the ball, got {distance} mm")
    })?;
    if a.distance_radii >= TELECENTRIC_RADII {
        return Ok(format!(
            "lens: {:.0} ball radii away, as good as telecentric (orthographic lift within {:.2} %)",
            a.distance_radii,
            100.0 * a.orthographic_error
        ));
    }
    let tell = match (args.lens_mm, args.pixel_um) {
        (Some(l), Some(p)) => format!("--lens-mm {l} --pixel-um {p}"),
        _ => format!("--focal-px {:.0}", a.focal_px),
    };
    Ok(format!(
        "lens: the camera is {:.1} ball radii away (focal length about {:.0} px): the orthographic lift would read |omega| about {:.1} % high. Tell measure {tell}; or record at least one full turn ({:.0} frames at {} rpm) and measure pins the lens from the ball's turns itself",
        a.distance_radii,
        a.focal_px,
        100.0 * a.orthographic_error,
        a.frames_per_turn.ceil(),
        args.max_rpm
    ))
}

/// The advice table, one setup per line.
fn print_setups(setups: &[spinbench::sweep::advise::Setup]) {
    println!(
        "method  stickers  diameter_mm  success (95% interval)  correct  conf.wrong  covered  median_err  p90_err  median_axis"
    );
    for s in setups {
        let pct = |x: Option<f64>| {
            x.map(|v| format!("{:.2}%", 100.0 * v))
                .unwrap_or_else(|| "-".into())
        };
        println!(
            "{:<6}  {:>8}  {:>11.2}  {:>6.0}% ({:>3.0}-{:>3.0}%)  {:>6.0}%  {:>9.0}%  {:>7}  {:>10}  {:>7}  {:>11}",
            s.method.name(),
            s.count,
            s.diameter_mm,
            100.0 * s.success,
            100.0 * s.success_interval.0,
            100.0 * s.success_interval.1,
            100.0 * s.correct,
            100.0 * s.confidently_wrong,
            s.coverage
                .map(|c| format!("{:.0}%", 100.0 * c))
                .unwrap_or_else(|| "-".into()),
            pct(s.median_error),
            pct(s.p90_error),
            s.median_axis_deg
                .map(|a| format!("{a:.2} deg"))
                .unwrap_or_else(|| "-".into())
        );
    }
}
