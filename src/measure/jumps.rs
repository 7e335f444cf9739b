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

use std::collections::BTreeMap;

use super::{Ambiguity, Failure, WindowResult};

/// A run's windows, per sphere, for finding its jumps.
#[derive(Debug, Clone, Default)]
pub struct Jumps {
    spans: BTreeMap<usize, Vec<Span>>,
    /// The answered windows' |ω|, rad/s, per sphere.
    speeds: BTreeMap<usize, Vec<f64>>,
}

impl Jumps {
    /// Takes in one window.
    pub fn add(&mut self, r: &WindowResult) {
        let Some(id) = r.sphere else { return };
        let went = match &r.outcome {
            Ok(e) => {
                self.speeds.entry(id).or_default().push(e.omega.length());
                Went::Answered
            }
            Err(Failure::TrackAmbiguous(Ambiguity::Links { .. })) => Went::LinksBroke,
            Err(_) => Went::Other,
        };
        self.spans.entry(id).or_default().push(Span {
            start: r.frame_start,
            end: r.frame_end,
            went,
        });
    }

    /// Whether sphere `id`'s recording jumps.
    pub fn any(&self, id: usize) -> bool {
        self.spans.get(&id).is_some_and(|s| !jumps(s).is_empty())
    }

    /// One line per sphere whose recording jumps: where (the first four
    /// places), and the spin per frame of the windows between them at
    /// `fps`, which aliasing would not leave to answer.
    pub fn notes(&self, fps: f64) -> Vec<String> {
        let mut out = Vec::new();
        for (id, spans) in &self.spans {
            let found = jumps(spans);
            if found.is_empty() {
                continue;
            }
            let per_frame = self
                .speeds
                .get(id)
                .and_then(|v| crate::stats::median(v))
                .map(|w| (w / fps).to_degrees());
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

/// The jumps among a sphere's windows `spans`: for each run of windows
/// whose links broke, with an answered window just before it and just
/// after it, what all of them span, when that is one step (two frame
/// numbers with no frame read between) or one frame. Only windows of the
/// common length count (a window grown past a rank-deficient stretch may
/// answer across a jump from the tracks on either side).
pub fn jumps(spans: &[Span]) -> Vec<Jump> {
    let mut lengths: Vec<u32> = spans
        .iter()
        .map(|s| s.end.saturating_sub(s.start))
        .collect();
    lengths.sort_unstable();
    let Some(&common) = lengths.get(lengths.len() / 2) else {
        return Vec::new();
    };
    let mut plain: Vec<Span> = (spans.iter().copied())
        .filter(|s| s.end.saturating_sub(s.start) <= common)
        .collect();
    plain.sort_by_key(|s| (s.start, s.end));
    let mut out = Vec::new();
    let mut i = 0;
    while i < plain.len() {
        if plain[i].went != Went::LinksBroke {
            i += 1;
            continue;
        }
        let mut j = i;
        while j + 1 < plain.len() && plain[j + 1].went == Went::LinksBroke {
            j += 1;
        }
        let answered = |k: Option<usize>| {
            k.and_then(|k| plain.get(k))
                .is_some_and(|s| s.went == Went::Answered)
        };
        if answered(i.checked_sub(1)) && answered(Some(j + 1)) {
            let from = plain[i..=j].iter().map(|s| s.start).max().unwrap_or(0);
            let to = plain[i..=j].iter().map(|s| s.end).min().unwrap_or(0);
            if from == to {
                out.push(Jump::Frame(from));
            } else if from < to && single_step(&plain, from, to) {
                out.push(Jump::Step(from, to));
            }
        }
        i = j + 1;
    }
    out
}

/// Whether no window starts or ends strictly between frames `from` and
/// `to` (no frame read between them: a step of the recording).
fn single_step(spans: &[Span], from: u32, to: u32) -> bool {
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
