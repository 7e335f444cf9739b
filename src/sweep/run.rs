//! Running the sweep: seeded trials per cell through the real renderer and
//! the real measurement, compared with the truth.
//!
//! Takes a config and a cell, gives one [`Outcome`] per trial and method.
//! Each trial builds its own small scene (a frame just around the sphere, for
//! speed) with a random initial orientation and random sticker placement
//! drawn from (config seed, scene group, trial), traces the config's
//! longest window plus one frame once, exposes it at each noise level of
//! the group, and measures each window length's first frames with every
//! method. Failures are data: the outcome
//! records their name and the sweep carries on.

use crate::measure::stickers::kind::StickerKind;
use crate::measure::{Interval, MeasureOptions, Method};
use crate::render::Renderer;
use crate::scene::{Scene, sub_seed};

use super::compare::{Compared, verify_frames};
use super::grid::{Cell, SweepConfig, SweepMethod};
use super::look::Look;
use super::trial_scene::{SCENE_INVALID, slow_spin_scene, trial_scene_with};

/// Of a trial's ok windows with standard errors, the shares whose truth
/// lies inside their 95 % intervals.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Coverage {
    /// True |ω| within ±1.96 standard errors of the measured.
    pub omega: f64,
    /// True axis within the 95 % cone (2.45 × the axis's standard error).
    pub axis: f64,
    /// Truth outside the 99 % interval of |ω| or of the axis.
    pub missed99: f64,
}

impl Coverage {
    /// The mean of `trials`' coverages, each share averaged alone
    /// (`None` for none).
    pub fn mean(trials: &[Coverage]) -> Option<Coverage> {
        let n = trials.len() as f64;
        let share = |f: fn(&Coverage) -> f64| trials.iter().map(f).sum::<f64>() / n;
        (!trials.is_empty()).then(|| Coverage {
            omega: share(|c| c.omega),
            axis: share(|c| c.axis),
            missed99: share(|c| c.missed99),
        })
    }
}

/// A trial's ok windows' median standard errors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrialSpread {
    /// Of |ω|, relative to |ω|.
    pub omega_rel: f64,
    /// Of the axis, degrees.
    pub axis_deg: f64,
}

/// One trial's result for one method.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    /// Cell index.
    pub cell: usize,
    /// Trial number within the cell.
    pub trial: u32,
    /// The trial's seed.
    pub seed: u64,
    /// Method.
    pub method: SweepMethod,
    /// Windows measured.
    pub windows: usize,
    /// Windows that gave ω.
    pub ok: usize,
    /// Median signed relative |ω| error over the ok windows.
    pub speed_error: Option<f64>,
    /// Median axis error over the ok windows, degrees.
    pub axis_error_deg: Option<f64>,
    /// Mean number of stickers (tracks) used by the ok windows.
    pub stickers_used: Option<f64>,
    /// Median over the ok windows of their radius less the true one, px:
    /// how the outline was read (the lift's radius).
    pub radius_error_px: Option<f64>,
    /// Of the ok windows with standard errors, the shares whose truth
    /// lies inside their 95 % intervals.
    pub covered: Option<Coverage>,
    /// The ok windows' median standard errors.
    pub spread: Option<TrialSpread>,
    /// The most frequent failure among the failed windows, if any.
    pub failure: Option<&'static str>,
    /// What the trial looked like.
    pub look: Look,
}

/// Runs every trial of `cell` with every method (the same outcomes the
/// sweep gives it: the scene is its group's, see [`run_group`]).
pub fn run_cell(cfg: &SweepConfig, cell: &Cell) -> Vec<Outcome> {
    run_group(cfg, std::slice::from_ref(cell))
        .into_iter()
        .flat_map(|(_, o)| o)
        .collect()
}

/// Runs every trial of `cells`, which share one scene group
/// ([`Cell::scene`]): each trial's scene is traced once over the config's
/// longest window, exposed at each cell's noise level, and each cell
/// measures its window's frames with every method. Returns each cell's
/// outcomes, in the order given.
pub fn run_group(cfg: &SweepConfig, cells: &[Cell]) -> Vec<(Cell, Vec<Outcome>)> {
    let mut out: Vec<(Cell, Vec<Outcome>)> = cells.iter().map(|c| (*c, Vec::new())).collect();
    let Some(first) = cells.first() else {
        return out;
    };
    for trial in 0..cfg.trials {
        // 53 bits: a spreadsheet keeps the seed exact (a double's mantissa).
        let seed =
            sub_seed(cfg.seed, ((first.scene as u64) << 20) | trial as u64) & ((1 << 53) - 1);
        let look = Look::draw(&cfg.look, seed);
        let Ok(scene) = trial_scene_with(cfg, first, seed, &look) else {
            for (cell, outcomes) in out.iter_mut() {
                outcomes.extend(cfg.methods().into_iter().map(|method| Outcome {
                    failure: Some(SCENE_INVALID),
                    ..unanswered(cell, trial, seed, method, &look)
                }));
            }
            continue;
        };
        let renderer = Renderer::new(&scene);
        let radiance: Vec<Vec<[f32; 3]>> = (0..scene.camera.frames)
            .map(|i| renderer.radiance(i))
            .collect();
        let mut exposed: Vec<(f64, Vec<crate::frame::Frame>)> = Vec::new();
        for (cell, outcomes) in out.iter_mut() {
            let at = match exposed.iter().position(|(n, _)| *n == cell.noise_dn) {
                Some(k) => k,
                None => {
                    let mut sensor = scene.sensor.clone();
                    sensor.read_noise_dn = cell.noise_dn;
                    let frames = radiance
                        .iter()
                        .enumerate()
                        .map(|(i, r)| renderer.expose(&sensor, i as u32, r.clone()))
                        .collect();
                    exposed.push((cell.noise_dn, frames));
                    exposed.len() - 1
                }
            };
            let frames = &exposed[at].1;
            // (The cell's window plus one frame, or the config's take.)
            let take = cfg
                .take_frames
                .map_or(cell.window + 1, |f| (f as usize).max(cell.window + 1));
            let frames = &frames[..take.min(frames.len())];
            let trial = Trial {
                scene: &scene,
                renderer: &renderer,
                index: trial,
                seed,
                look: &look,
            };
            outcomes.extend(measure_trial(cfg, cell, &trial, frames));
        }
    }
    out
}

/// One trial's rendered scene.
struct Trial<'a> {
    scene: &'a Scene,
    renderer: &'a Renderer<'a>,
    index: u32,
    seed: u64,
    look: &'a Look,
}

/// The windows of the measured bead (`bead`: its outline when it has
/// neighbours): those centred on it; a window with no centre (its sphere
/// not found in any of its frames) when its sphere is the bead's (another
/// window of that id lies on the bead) or the bead is alone. A neighbour
/// found once and then lost is clutter, not the bead's failure.
fn on_bead(c: Vec<Compared>, bead: Option<(glam::DVec2, f64)>) -> Vec<Compared> {
    let at_bead = |c: &Compared| match (c.result.center, bead) {
        (Some(m), Some((at, r))) => c.truth_sphere == Some(0) && (m - at).length() < r,
        _ => false,
    };
    let ids: Vec<Option<usize>> = c
        .iter()
        .filter(|w| at_bead(w))
        .map(|w| w.result.sphere)
        .collect();
    c.into_iter()
        .filter(|w| match (w.result.center, bead) {
            (Some(_), Some(_)) => at_bead(w),
            (None, Some(_)) => ids.contains(&w.result.sphere),
            _ => w.truth_sphere.is_none_or(|s| s == 0),
        })
        .collect()
}

/// Measures one trial's frames for `cell` with every method of the config:
/// the tracking methods in one measurement (every method on the same
/// tracks: tracking is predicted from the auto estimate, so the methods
/// differ only in the estimator, a bad estimate would otherwise also spoil
/// its method's sticker linking), the layout method in another, and the
/// learned method in a third after learning the layout from a slow take.
fn measure_trial(
    cfg: &SweepConfig,
    cell: &Cell,
    t: &Trial,
    frames: &[crate::frame::Frame],
) -> Vec<Outcome> {
    let methods = cfg.methods();
    let o = tracking_options(cfg, cell, &methods);
    let bead = bead_outline(t);
    let mine = |c: Vec<Compared>| on_bead(c, bead);
    // (Only when some method tracks: a layout-only config measures nothing
    // else.)
    let tracks = methods.iter().any(SweepMethod::tracks);
    let compared = if tracks {
        mine(verify_frames(t.scene, t.renderer, frames, o.clone()).unwrap_or_default())
    } else {
        Vec::new()
    };
    // The layout methods: with the ball's layout as the renderer wrote it, or
    // as learned from a slow take; a top speed stated as
    // `layout_top_speed` x the truth.
    let with = |layout: crate::measure::known_layout::Layout| {
        let mut o = o.clone();
        o.also.clear();
        o.method = Method::Layout;
        o.layout = Some(layout.shared());
        o.max_speed_rad_s = Some(cfg.layout_top_speed * cell.deg_per_frame.to_radians() * cfg.fps);
        verify_frames(t.scene, t.renderer, frames, o)
            .map(mine)
            .unwrap_or_default()
    };
    let known = methods
        .contains(&SweepMethod::Method(Method::Layout))
        .then(|| t.scene.spheres.first())
        .flatten()
        .and_then(|s| layout_of(s).ok())
        .map(with)
        .unwrap_or_default();
    let learned = methods
        .contains(&SweepMethod::Learned)
        .then(|| learned_layout(cfg, cell, t).map(with));
    methods
        .iter()
        .map(|&method| {
            let source = match method {
                SweepMethod::Method(Method::Layout) => &known,
                SweepMethod::Learned => match &learned {
                    Some(Ok(c)) => c,
                    _ => return unlearned(cell, t, method, frames.len()),
                },
                SweepMethod::Method(_) => &compared,
            };
            // The method's own outcome for each window.
            let view: Vec<Compared> = source
                .iter()
                .map(|c| {
                    let mut c = c.clone();
                    if let Some((_, r)) = c.result.also.iter().find(|(m, _)| method == *m) {
                        // Its own answer, and whether that is certain.
                        c.result.outcome = r.clone();
                        let span_s = f64::from(c.result.frame_end - c.result.frame_start) / cfg.fps;
                        c.result.uncertain =
                            o.tolerance.is_some_and(|tol| c.result.beyond(&tol, span_s));
                    }
                    super::compare::score(c)
                })
                .collect();
            let mut o = summarize(cell, t.index, t.seed, method, &view);
            o.look = t.look.clone();
            o
        })
        .collect()
}

/// The options the tracking methods of `methods` are measured with: `auto`,
/// every other tracking method on its tracks.
fn tracking_options(cfg: &SweepConfig, cell: &Cell, methods: &[SweepMethod]) -> MeasureOptions {
    let mut o = MeasureOptions::new(cfg.fps);
    o.window = cell.window;
    // A cell's windows are its `window` frames: growing them would measure
    // as many more as the trial happens to render.
    o.max_window = Some(cell.window);
    o.method = Method::Auto;
    o.also = methods
        .iter()
        .filter_map(|m| match m {
            SweepMethod::Method(Method::Layout) | SweepMethod::Learned => None,
            SweepMethod::Method(m) => Some(*m),
        })
        .collect();
    // What a user would say of marks they did not name: nothing (auto);
    // of a lens they do not know: nothing (estimated from the frames).
    o.stickers.kinds = vec![StickerKind::Auto];
    o.estimate_focal = true;
    o
}

/// The measured bead's outline in the first frame (centre, radius px)
/// when it has neighbours, `None` when it is alone. Only its windows count:
/// its neighbours are clutter, and so is a circle found off the bead
/// (centred farther from its centre than its radius; the bead moves at
/// most a few pixels over a window).
fn bead_outline(t: &Trial) -> Option<(glam::DVec2, f64)> {
    if t.look.neighbours.is_empty() {
        return None;
    }
    let (first, _) = crate::truth::frame_truth(t.scene, &t.renderer.camera, 0);
    first
        .first()
        .and_then(|b| Some((b.projected_center_px?, b.radius_px()?)))
}

/// A ball's known sticker layout, as the renderer writes it
/// ([`crate::sequence::stickers_of`]).
///
/// # Errors
/// A message for a ball with fewer than 3 stickers.
pub fn layout_of(
    sphere: &crate::scene::Sphere,
) -> Result<crate::measure::known_layout::Layout, String> {
    crate::measure::known_layout::Layout::new(crate::sequence::stickers_of(sphere))
}

/// The layout learned from the trial ball's slow take ([`slow_spin_scene`]),
/// drawn alone (a ball turning slowly before the fast part), measured and
/// learned as `spinbench layout` does.
fn learned_layout(
    cfg: &SweepConfig,
    cell: &Cell,
    t: &Trial,
) -> Result<crate::measure::known_layout::Layout, String> {
    let look = Look {
        neighbours: Vec::new(),
        ..t.look.clone()
    };
    let scene = slow_spin_scene(cfg, cell, t.seed, &look)?;
    let renderer = Renderer::new(&scene);
    let mut o = MeasureOptions::new(cfg.fps);
    o.stickers.kinds = vec![StickerKind::Auto];
    o.sightings = true;
    let mut m = crate::measure::Measurer::new(o).map_err(|e| e.to_string())?;
    for i in 0..scene.camera.frames {
        m.push(&renderer.frame(i)).map_err(|e| e.to_string())?;
    }
    let ball = crate::measure::known_layout::learn::most_seen(m.take_sightings())
        .ok_or("no sphere in the slow take")?;
    Ok(crate::measure::known_layout::learn::learn(&ball.sightings)?.layout)
}

/// A trial's outcome with no window measured and no failure named yet.
fn unanswered(cell: &Cell, trial: u32, seed: u64, method: SweepMethod, look: &Look) -> Outcome {
    Outcome {
        cell: cell.index,
        trial,
        seed,
        method,
        windows: 0,
        ok: 0,
        speed_error: None,
        axis_error_deg: None,
        stickers_used: None,
        radius_error_px: None,
        covered: None,
        spread: None,
        failure: None,
        look: look.clone(),
    }
}

/// The outcome of a trial whose layout could not be learned: every window
/// of its frames refused as `layout_unmatched`.
fn unlearned(cell: &Cell, t: &Trial, method: SweepMethod, frames: usize) -> Outcome {
    let failure = crate::measure::Failure::LayoutUnmatched {
        oriented: 0,
        frames: cell.window,
    };
    Outcome {
        windows: (frames + 1).saturating_sub(cell.window),
        failure: Some(failure.name()),
        ..unanswered(cell, t.index, t.seed, method, t.look)
    }
}

/// The ok windows' coverage (`None` when none has standard errors).
fn coverage(compared: &[&Compared]) -> Option<Coverage> {
    // Each ok window against its intervals (see `Interval`): the truth
    // inside the 95 % ones, and outside either 99 % one.
    let p95 = Interval::P95;
    let judged: Vec<[bool; 3]> = compared
        .iter()
        .filter_map(|c| {
            let se = c.result.standard_errors()?;
            let p99 = Interval::p99(&se);
            let (se_w, se_a) = (se.omega_rad_s, se.axis_rad);
            let truth = c.truth_omega?.length();
            let (speed, axis) = (c.speed_error?, c.axis_error?);
            let off = (speed * truth).abs();
            (se_w.is_finite() && se_a.is_finite()).then_some({
                [
                    off <= p95.omega * se_w,
                    axis <= p95.axis * se_a,
                    off > p99.omega * se_w || axis > p99.axis * se_a,
                ]
            })
        })
        .collect();
    let share = |k: usize| judged.iter().filter(|j| j[k]).count() as f64 / judged.len() as f64;
    (!judged.is_empty()).then(|| Coverage {
        omega: share(0),
        axis: share(1),
        missed99: share(2),
    })
}

fn summarize(cell: &Cell, trial: u32, seed: u64, method: SweepMethod, all: &[Compared]) -> Outcome {
    // (An `uncertain` window gave a value but not an answer.)
    let compared: Vec<&Compared> = all.iter().filter(|c| !c.result.uncertain).collect();
    let speed: Vec<f64> = compared.iter().filter_map(|c| c.speed_error).collect();
    let axis: Vec<f64> = compared
        .iter()
        .filter_map(|c| c.axis_error.map(f64::to_degrees))
        .collect();
    let used: Vec<f64> = compared
        .iter()
        .filter_map(|c| c.result.outcome.as_ref().ok().map(|e| e.stickers as f64))
        .collect();
    let radius: Vec<f64> = compared
        .iter()
        .filter(|c| c.result.outcome.is_ok())
        .filter_map(|c| Some(c.result.radius? - c.truth_radius_px?))
        .collect();
    let fails = super::compare::failure_counts(all);
    let covered = coverage(&compared);
    let ses: Vec<(f64, f64)> = compared
        .iter()
        .filter_map(|c| {
            let e = c.result.outcome.as_ref().ok()?;
            let se = c.result.standard_errors()?;
            let (w, a) = (se.omega_rad_s, se.axis_rad);
            (w.is_finite() && a.is_finite()).then(|| (w / e.omega.length(), a.to_degrees()))
        })
        .collect();
    let spread = (!ses.is_empty()).then(|| {
        let m = |v: Vec<f64>| super::compare::median(&v).unwrap_or(f64::NAN);
        TrialSpread {
            omega_rel: m(ses.iter().map(|s| s.0).collect()),
            axis_deg: m(ses.iter().map(|s| s.1).collect()),
        }
    });
    let not_found = crate::measure::Failure::SphereNotFound {
        frame: 0,
        best_support: 0.0,
        min_support: 0.0,
        best: None,
    };
    Outcome {
        cell: cell.index,
        trial,
        seed,
        method,
        windows: all.len(),
        ok: speed.len(),
        speed_error: super::compare::median(&speed),
        axis_error_deg: super::compare::median(&axis),
        stickers_used: (!used.is_empty()).then(|| used.iter().sum::<f64>() / used.len() as f64),
        radius_error_px: super::compare::median(&radius),
        covered,
        spread,
        // No window at all of the measured bead: it was never found where
        // it is (the circles found were its neighbours, or clutter).
        failure: fails
            .iter()
            .max_by_key(|(_, c)| *c)
            .map(|(n, _)| *n)
            .or_else(|| all.is_empty().then_some(not_found.name())),
        look: Look::fixed(),
    }
}

#[cfg(test)]
mod tests {
    use crate::sweep::grid::{Cell, DEFAULT_SWEEP, SweepConfig};
    use crate::sweep::trial_scene::SCENE_INVALID;

    use super::{Outcome, run_cell, summarize};

    /// A trial none of whose windows is of the measured bead (only its
    /// neighbours, or clutter, were found) is unanswered as
    /// `sphere_not_found`, not with no name.
    #[test]
    fn a_bead_never_found_is_named() {
        let cfg = SweepConfig::from_toml(DEFAULT_SWEEP).unwrap();
        let o = summarize(&cfg.cells()[0], 0, 1, cfg.methods()[0], &[]);
        assert_eq!((o.windows, o.failure), (0, Some("sphere_not_found")));
        assert!(!crate::sweep::aggregate::trial_ok(&o));
    }

    /// A trial whose scene the validator refuses is an outcome of every
    /// method, named `scene_invalid`, not a row that goes missing.
    #[test]
    fn a_trial_whose_scene_fails_is_an_outcome() {
        let mut cfg = SweepConfig::from_toml(DEFAULT_SWEEP).unwrap();
        cfg.trials = 3;
        let cell = Cell {
            radius_px: -5.0,
            ..cfg.cells()[0]
        };
        let outcomes = run_cell(&cfg, &cell);
        assert_eq!(outcomes.len(), 3 * cfg.methods().len());
        for o in &outcomes {
            assert_eq!(o.failure, Some(SCENE_INVALID));
            assert!(!crate::sweep::aggregate::trial_ok(o));
        }
        // The cell's table counts them with the measurement's failures.
        for method in cfg.methods() {
            let mine: Vec<&Outcome> = outcomes.iter().filter(|o| o.method == method).collect();
            let row =
                crate::sweep::aggregate::cell_metrics(&cell, cfg.fps, method, &mine, &cfg.correct);
            assert_eq!((row.trials, row.n_scene_invalid), (3, 3), "{row:?}");
            assert_eq!(row.dominant_failure, SCENE_INVALID);
        }
    }
}
