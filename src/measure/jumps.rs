//! Where a recording jumps: a cut, or frames out of time order (a folder
//! whose names were made in the text order of other names, `_0, _1, _10,
//! _100`, as SpinDOE's cropped frames are). The marks cannot be linked
//! across the jump by one rotation, so every window that spans it fails as
//! `track_ambiguous`, while the windows between jumps answer. Aliasing (a
//! spin so fast that the marks move about their spacing per frame) fails
//! every window alike instead; a run of failures that shares one pair of
//! neighbouring frames, with answers on both sides, is a jump.
//!
//! [`Jumps`] collects a run's windows and says, per sphere, where its
//! recording jumps, in the words `spinbench measure` prints (the CLI and
//! the Python package both give the note).

use std::collections::{BTreeMap, VecDeque};

use super::{Ambiguity, Failure, WindowResult};

/// A run's windows, per sphere, for finding its jumps, as they come: it
/// holds a few windows per sphere whatever the recording's length.
#[derive(Debug, Clone, Default)]
pub struct Jumps {
    spheres: BTreeMap<usize, Finder>,
}

impl Jumps {
    /// Takes in one window.
    pub fn add(&mut self, r: &WindowResult) {
        let Some(id) = r.sphere else { return };
        let f = self.spheres.entry(id).or_default();
        let went = match &r.outcome {
            Ok(e) => {
                f.speed_sum += e.omega.length();
                f.answered += 1;
                Went::Answered
            }
            Err(Failure::TrackAmbiguous(Ambiguity::Links { .. })) => Went::LinksBroke,
            Err(_) => Went::Other,
        };
        f.push(Span {
            start: r.frame_start,
            end: r.frame_end,
            went,
        });
    }

    /// Whether sphere `id`'s recording jumps.
    pub fn any(&self, id: usize) -> bool {
        self.spheres.get(&id).is_some_and(|f| !f.found.is_empty())
    }

    /// One line per sphere whose recording jumps: where (the first four
    /// places), and the mean spin per frame of its answered windows at
    /// `fps`, which aliasing would not leave to answer.
    pub fn notes(&self, fps: f64) -> Vec<String> {
        let mut out = Vec::new();
        for (id, f) in &self.spheres {
            let found = &f.found;
            if found.is_empty() {
                continue;
            }
            let per_frame =
                (f.answered > 0).then(|| (f.speed_sum / f.answered as f64 / fps).to_degrees());
            let at: Vec<String> = found.iter().take(4).map(Jump::to_string).collect();
            out.push(format!(
                "frames: sphere {id}'s marks jump at {} place{} ({}{}): every window across one fails to link \
                 while those between answer{}; a cut in the recording, or frames out of time order \
                 (names made in text order, _1, _10, _100?)",
                found.len(),
                if found.len() == 1 { "" } else { "s" },
                at.join(", "),
                if found.len() > 4 { ", ..." } else { "" },
                per_frame.map_or(String::new(), |d| format!(" at {d:.1} deg/frame"))
            ));
        }
        out
    }
}

/// Plain windows held for the one-step check: more than any window spans.
const RECENT: usize = 64;

/// One sphere's jumps, found as its windows come (in the order a
/// measurement gives them: plain windows by their first frame).
#[derive(Debug, Clone, Default)]
struct Finder {
    /// The shortest window seen: the plain length (a window grown past a
    /// rank-deficient stretch, or across dropped frames, is longer, and
    /// may answer across a jump from the tracks on either side).
    shortest: Option<u32>,
    /// The latest plain windows.
    recent: VecDeque<Span>,
    /// Whether the plain window before the current run answered.
    answered_before: bool,
    /// The run of windows whose links broke, under way: the latest start,
    /// the earliest end, and whether an answer came just before it.
    run: Option<(u32, u32, bool)>,
    found: Vec<Jump>,
    speed_sum: f64,
    answered: usize,
}

impl Finder {
    fn push(&mut self, s: Span) {
        let len = s.end.saturating_sub(s.start);
        let shortest = self.shortest.map_or(len, |m| m.min(len));
        self.shortest = Some(shortest);
        if len > shortest {
            return;
        }
        self.recent.push_back(s);
        if self.recent.len() > RECENT {
            self.recent.pop_front();
        }
        match s.went {
            Went::LinksBroke => {
                let r = self
                    .run
                    .get_or_insert((s.start, s.end, self.answered_before));
                r.0 = r.0.max(s.start);
                r.1 = r.1.min(s.end);
            }
            Went::Answered => {
                if let Some((from, to, true)) = self.run.take() {
                    if from == to {
                        self.found.push(Jump::Frame(from));
                    } else if from < to && single_step(&self.recent, from, to) {
                        self.found.push(Jump::Step(from, to));
                    }
                }
                self.answered_before = true;
            }
            Went::Other => {
                self.run = None;
                self.answered_before = false;
            }
        }
    }
}

/// One window of one sphere, for finding jumps: its first and last frame
/// numbers and how it went.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Span {
    /// Its first frame number.
    pub start: u32,
    /// Its last frame number.
    pub end: u32,
    /// How it went.
    pub went: Went,
}

/// How a window went, as far as jumps care.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Went {
    /// Answered (`ok` or `uncertain`).
    Answered,
    /// Its sticker links failed (`track_ambiguous` on links).
    LinksBroke,
    /// Anything else.
    Other,
}

/// A place where the recording jumps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Jump {
    /// Between these two frames (numbers; dropped frames may lie between).
    Step(u32, u32),
    /// This one frame does not follow from the frames on either side (a
    /// frame out of its place: jumps into it and out of it).
    Frame(u32),
}

impl std::fmt::Display for Jump {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Jump::Step(a, b) => write!(f, "{a}|{b}"),
            Jump::Frame(a) => write!(f, "frame {a}"),
        }
    }
}

/// The jumps among a sphere's windows `spans`, in the order a
/// measurement gives them: for each run of plain windows whose links
/// broke, with an answered one just before it and just after it, what all
/// of them span, when that is one step (two frame numbers with no frame
/// read between) or one frame.
pub fn jumps(spans: &[Span]) -> Vec<Jump> {
    let mut f = Finder::default();
    for s in spans {
        f.push(*s);
    }
    f.found
}

/// Whether no window starts or ends strictly between frames `from` and
/// `to` (no frame read between them: a step of the recording).
fn single_step(spans: &VecDeque<Span>, from: u32, to: u32) -> bool {
    !spans
        .iter()
        .any(|s| (s.start > from && s.start < to) || (s.end > from && s.end < to))
}

#[cfg(test)]
mod tests {
    use super::{Jump, Span, Went, jumps};

    /// Windows of 5 frames sliding by one over frames 0..30, with links
    /// broken in every window that spans `cut` (the step from `cut` to
    /// `cut + 1`).
    fn spans(cuts: &[u32], fail_all: bool) -> Vec<Span> {
        (0..26)
            .map(|s| {
                let broke = fail_all || cuts.iter().any(|c| s <= *c && s + 4 > *c);
                Span {
                    start: s,
                    end: s + 4,
                    went: if broke {
                        Went::LinksBroke
                    } else {
                        Went::Answered
                    },
                }
            })
            .collect()
    }

    #[test]
    fn a_jump_is_the_step_every_failed_window_spans() {
        assert_eq!(jumps(&spans(&[9], false)), vec![Jump::Step(9, 10)]);
        assert_eq!(
            jumps(&spans(&[6, 16], false)),
            vec![Jump::Step(6, 7), Jump::Step(16, 17)]
        );
        // A frame out of its place: jumps into it and out of it.
        assert_eq!(jumps(&spans(&[12, 13], false)), vec![Jump::Frame(13)]);
        // Two jumps too close to tell apart (their failures run together)
        // name neither; aliasing, which fails every window, is no jump.
        assert!(jumps(&spans(&[9, 11], false)).is_empty());
        assert!(jumps(&spans(&[], true)).is_empty());
        // A jump at the recording's start has no answer before it.
        assert!(jumps(&spans(&[1], false)).is_empty());
        // A window grown across the jump that answers from the tracks on
        // either side does not hide it.
        let mut grown = spans(&[9], false);
        grown.push(Span {
            start: 7,
            end: 15,
            went: Went::Answered,
        });
        assert_eq!(jumps(&grown), vec![Jump::Step(9, 10)]);
    }
}
