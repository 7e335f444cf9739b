//! What `spinbench measure` tells the user on standard error once the
//! rows are written: the windows counted by outcome per sphere, the lens,
//! the white level, the stickers learned, and the ball's turns against the
//! windows.

use spinbench::measure::beads::BeadTable;
use std::collections::{BTreeMap, BTreeSet};

use glam::DVec2;
use spinbench::measure::jumps::Jumps;
use spinbench::measure::{Measurer, WhiteLevel, WindowResult};

/// What the measurement found out about the recording, for the user.
pub(super) fn closing_notes(m: &Measurer) {
    if let Some(e) = m.focal_estimate() {
        eprintln!("{}", lens_note(e));
    }
    if let Some(WhiteLevel {
        level: w,
        inferred: true,
    }) = m.white_level()
    {
        let bits = 32 - (w as u32).leading_zeros();
        eprintln!(
            "frames: 16-bit files holding {bits}-bit data (largest sample of the first frame <= {w}); \
             read as {bits}-bit (--bit-depth to say otherwise)"
        );
    }
    let learned = m.stickers_learned();
    if !learned.is_empty() {
        let mut kinds: Vec<&str> = learned.iter().map(|(_, d)| d.as_str()).collect();
        kinds.dedup();
        let per = m
            .stickers_per_frame()
            .map(|(lo, hi)| format!(", {lo}-{hi} blobs per sphere and frame"))
            .unwrap_or_default();
        eprintln!("markers: {}{per}", kinds.join("; "));
    }
}

/// Rows of a measurement counted by outcome, for the closing stderr line.
#[derive(Default)]
pub(super) struct Tally {
    spheres: BTreeSet<usize>,
    /// Windows answered ok.
    pub(super) ok: usize,
    /// Per sphere, the ok windows' (middle time s, |ω| rad/s), for the
    /// recurrence check: those that start within its appearances.
    speeds: BTreeMap<usize, Vec<(f64, f64)>>,
    /// Per sphere, the last frame of its appearances once gathered.
    recurrence_ends: BTreeMap<usize, u32>,
    failed: BTreeMap<&'static str, usize>,
    /// Per sphere: windows ok, failures by name, the last centre and radius.
    each: BTreeMap<usize, SphereTally>,
    /// Every bead over the recording (`--beads`).
    pub(super) beads: BeadTable,
    /// Where each sphere's recording jumps.
    jumps: Jumps,
}

/// One sphere's windows, for the summary.
#[derive(Default)]
struct SphereTally {
    ok: usize,
    failed: BTreeMap<&'static str, usize>,
    circle: Option<(DVec2, f64)>,
}

impl Tally {
    /// Sphere `id`'s appearances end at frame `last` (see
    /// `Measurer::recurrence_last_frame`): its later windows are not kept
    /// for the recurrence check, whose turns end there.
    pub(super) fn recurrence_ends(&mut self, id: usize, last: u32) {
        self.recurrence_ends.insert(id, last);
    }

    pub(super) fn add(&mut self, r: &WindowResult) {
        self.beads.add_window(r);
        self.jumps.add(r);
        if let Some(s) = r.sphere {
            self.spheres.insert(s);
            let e = self.each.entry(s).or_default();
            match &r.outcome {
                Ok(_) if r.uncertain => *e.failed.entry("uncertain").or_default() += 1,
                Ok(_) => e.ok += 1,
                Err(f) => *e.failed.entry(f.name()).or_default() += 1,
            }
            if let (Some(c), Some(rad)) = (r.center, r.radius) {
                e.circle = Some((c, rad));
            }
        }
        match &r.outcome {
            Ok(_) if r.uncertain => *self.failed.entry("uncertain").or_default() += 1,
            Ok(e) => {
                self.ok += 1;
                if let Some(s) = r.sphere
                    && self
                        .recurrence_ends
                        .get(&s)
                        .is_none_or(|l| r.frame_start <= *l)
                {
                    let speeds = self.speeds.entry(s).or_default();
                    speeds.push((r.time_s, e.omega.length()));
                }
            }
            Err(f) => *self.failed.entry(f.name()).or_default() += 1,
        }
    }

    pub(super) fn summary(&self, frames: usize) -> String {
        let failed: usize = self.failed.values().sum();
        let mut by: Vec<(&&str, &usize)> = self.failed.iter().collect();
        by.sort_by(|a, b| b.1.cmp(a.1));
        let reasons: Vec<String> = by.iter().map(|(k, v)| format!("{k} {v}")).collect();
        let mut text = format!(
            "measured {frames} frames: {} spheres, {} windows ok, {failed} failed{}",
            self.spheres.len(),
            self.ok,
            if reasons.is_empty() {
                String::new()
            } else {
                format!(" ({})", reasons.join(", "))
            }
        );
        // With several spheres, each one's share (a circle that never shows
        // a sticker, such as a round fitting in the background, says so).
        if self.each.len() > 1 {
            for (id, e) in &self.each {
                let at = e.circle.map_or(String::new(), |(c, r)| {
                    format!(" (r {r:.1} px at {:.0}, {:.0})", c.x, c.y)
                });
                let fails: Vec<String> = e.failed.iter().map(|(k, v)| format!("{k} {v}")).collect();
                text += &format!(
                    "\n  sphere {id}{at}: {} ok{}{}",
                    e.ok,
                    if fails.is_empty() {
                        String::new()
                    } else {
                        format!(", {}", fails.join(", "))
                    },
                    why_never(e)
                );
            }
        }
        text
    }
}

/// Why a sphere that never answered `ok` did not, in words, when all its
/// windows say one thing: no sticker seen, one sticker (or collinear ones)
/// at a time, or answers too uncertain; empty otherwise.
fn why_never(e: &SphereTally) -> &'static str {
    if e.ok > 0 {
        return "";
    }
    let only = |names: &[&str]| e.failed.keys().all(|k| names.contains(k));
    if only(&["no_markers"]) {
        ": no marker in any window, perhaps not a ball (--radius-px MIN:MAX leaves it out)"
    } else if only(&["sticker_at_limb"]) {
        ": its stickers are seen only cut by the limb or the frame's edge (left out: their centres are biased)"
    } else if only(&["uncertain"]) {
        ": every answer's interval is wider than --tolerance (few stickers or a short arc); a longer --max-window, or a looser --tolerance"
    } else if only(&["degenerate_fit", "uncertain"]) {
        ": one sticker (or collinear ones) in view at a time: its axis cannot be told; a longer --max-window, or more stickers on the ball"
    } else {
        ""
    }
}

/// Each sphere's jumps (see [`spinbench::measure::jumps`]), when it has
/// any.
pub(super) fn jump_notes(m: &Measurer, tally: &Tally) {
    for line in tally.jumps.notes(m.options().fps) {
        eprintln!("{line}");
    }
}

/// Each sphere's turns (its image repeating) against its windows.
pub(super) fn recurrence_notes(m: &Measurer, tally: &Tally) {
    use spinbench::measure::recurrence::agreement;
    for (id, turns) in m.turns() {
        let Some(speeds) = tally.speeds.get(&id) else {
            continue;
        };
        let Some(a) = agreement(&turns, speeds) else {
            continue;
        };
        // The median's 99 % interval, from the turns' own scatter.
        let half = spinbench::measure::Interval::P99.omega * a.median_se();
        let tolerance = m.options().tolerance.map_or(f64::INFINITY, |t| t.omega_rel);
        let verdict = if half.is_nan() || half > tolerance {
            "uncertain: too few or too scattered turns to check the windows to the tolerance"
        } else if a.median.abs() <= half.max(0.01)
            && a.worst.abs() <= 0.02_f64.max(a.median.abs() + half)
        {
            "agree"
        } else if tally.jumps.any(id) {
            "DISAGREE: the frames jump (above), and turns are timed across the jumps"
        } else {
            "DISAGREE: check the lens (--focal-px), the radius range and the markers"
        };
        let interval = if half.is_finite() {
            format!(" (99 %: ±{:.2} %)", 100.0 * half)
        } else {
            String::new()
        };
        eprintln!(
            "recurrence: sphere {id}: {} turns timed by the image repeating, |omega| {:.2} -> {:.2} rad/s; \
             windows {:+.2} % in the median{interval}, {:+.2} % at worst: {verdict}",
            a.turns,
            a.first_rad_s,
            a.last_rad_s,
            100.0 * a.median,
            100.0 * a.worst
        );
    }
}

/// One kind of lens evidence in words: its focal length and interval, or
/// its verdict.
fn reading_note(r: &spinbench::measure::lens::Reading) -> String {
    use spinbench::measure::lens::LensVerdict;
    let (lo, hi) = r.interval_px;
    let hi = if hi.is_finite() {
        format!("{hi:.0}")
    } else {
        "inf".into()
    };
    match r.verdict {
        LensVerdict::Pinned => format!("{:.0} px ({lo:.0}-{hi})", r.focal_px),
        LensVerdict::Telecentric => format!("telecentric (over {lo:.0} px)"),
        LensVerdict::Unpinned => "unpinned".into(),
    }
}

/// The lens estimate in words: the focal length with its interval and the
/// evidence, or what the orthographic lift may cost when nothing pins it.
fn lens_note(e: &spinbench::measure::lens::FocalEstimate) -> String {
    use spinbench::measure::lens::{LensEvidence, LensVerdict};
    let alone = format!(
        "alone, the marks' rigidity: {}, the outline's stretch: {}",
        reading_note(&e.rigidity),
        reading_note(&e.outline)
    );
    let evidence = match e.evidence {
        LensEvidence::Recurrence => {
            let t = e.interval_px;
            let apart = |r: &spinbench::measure::lens::Reading| {
                r.verdict != LensVerdict::Unpinned
                    && (r.interval_px.1 < t.0 || t.1 < r.interval_px.0)
            };
            let said = [&e.rigidity, &e.outline];
            let note = if said.iter().any(|r| r.verdict != LensVerdict::Unpinned)
                && said
                    .iter()
                    .all(|r| r.verdict == LensVerdict::Unpinned || apart(r))
            {
                " (the lens's geometry DISAGREES with the turns: something besides the lens, \
                 such as a limb read inside the ball's edge, moves the windows' speeds; the turns \
                 are trusted for |omega|)"
            } else {
                ""
            };
            format!(
                "the windows read the ball's turns; orthographic lift read {:+.1} %; {alone}{note}",
                100.0 * e.orthographic_error
            )
        }
        LensEvidence::Rigidity => format!(
            "the marks' rigidity: {} tracks over {} frames, {} sightings; misfit {:.2} px (orthographic {:.2} px)",
            e.tracks, e.frames, e.sightings, e.rms_px, e.rms_orthographic_px
        ),
        LensEvidence::Outline => format!(
            "the outline's stretch toward the image centre over {} frames",
            e.outline.frames
        ),
        LensEvidence::RigidityAndOutline => {
            let (r, o) = (e.rigidity.interval_px, e.outline.interval_px);
            let agree = if r.0 <= o.1 && o.0 <= r.1 {
                "they agree"
            } else {
                "they DISAGREE (a light shading the limb unevenly, lens distortion or a limb read off): the interval spans both"
            };
            format!("the marks' rigidity and the outline's stretch; {alone}; {agree}")
        }
    };
    let (lo, hi) = e.interval_px;
    match e.verdict {
        LensVerdict::Pinned => format!(
            "lens: focal length {:.0} px (95 % {:.0}-{}) from {evidence}; \
             lifted through that pinhole (--focal-px to give your own)",
            e.focal_px,
            lo,
            if hi.is_finite() {
                format!("{hi:.0}")
            } else {
                "inf".into()
            }
        ),
        LensVerdict::Telecentric => format!(
            "lens: as good as telecentric (focal length over {lo:.0} px, 95 %; {evidence}); \
             orthographic lift, |omega| within {:.1} % of a pinhole's",
            100.0 * e.orthographic_error
        ),
        LensVerdict::Unpinned => format!(
            "lens: not pinned by the frames ({evidence}); orthographic lift, which reads |omega| \
             up to {:.0} % high if the camera is as close as the data allow: give --focal-px \
             (or --lens-mm with --pixel-um)",
            100.0 * e.orthographic_error
        ),
    }
}
