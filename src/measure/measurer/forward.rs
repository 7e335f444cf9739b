//! Windows waiting for frames after them: a window of a sphere's first
//! frames that no length answered, its growth over the frames before it
//! cut short by the sphere's first frame, is held while the frames after
//! it arrive and tried again over them (see [`grown_after`]) until it
//! answers or reaches the longest window. The windows behind it are held
//! too, so that they come out in the order they were made. Windows so
//! grown from the same first frame can come to the same frames (and the
//! window made where they end, grown back, to the same again): each set
//! of frames answered (the frames whose marks an answer used, see
//! [`WindowResult::frame_start`]) is given once, as the earliest window's;
//! and an answer the same to the bit as its sphere's last one given (a
//! window grown over frames that added no usable mark: the same
//! sightings) is not given again.

use std::collections::VecDeque;

use super::windows::{answers, grown_after, lengths};
use super::{Measurer, WindowResult};

/// A window made, and whether it waits for more frames.
#[derive(Debug, Clone)]
pub(super) struct Waiting {
    window: WindowResult,
    /// Still growing over the frames after it.
    grows: bool,
    /// Its sphere's frames when it was last tried.
    tried: usize,
    /// An answer over the same frames as an earlier window's: not given.
    same: bool,
}

impl Measurer {
    /// This frame's windows `made`, after the waiting windows were tried
    /// again over the frame just observed; returns the windows no longer
    /// waiting, in the order they were made.
    pub(super) fn forward(&mut self, made: Vec<WindowResult>) -> Vec<WindowResult> {
        self.grow_waiting(false);
        for w in made {
            let tried = self.growing(&w).filter(|_| !answers(&w, &self.opts));
            self.waiting.push_back(Waiting {
                window: w,
                grows: tried.is_some(),
                tried: tried.unwrap_or(0),
                same: false,
            });
        }
        self.mark_same();
        let ready = self.waiting.iter().take_while(|w| !w.grows).count();
        let out: Vec<WindowResult> = (self.waiting.drain(..ready))
            .filter(|w| !w.same)
            .map(|w| w.window)
            .collect();
        self.new_answers(out)
    }

    /// `out` without the answers the same as their sphere's last one given
    /// (see the module docs).
    fn new_answers(&mut self, out: Vec<WindowResult>) -> Vec<WindowResult> {
        out.into_iter()
            .filter(|w| {
                let (Some(s), Ok(e)) = (w.sphere, &w.outcome) else {
                    return true;
                };
                let bits = e.omega.to_array().map(f64::to_bits);
                self.given.insert(s, bits) != Some(bits)
            })
            .collect()
    }

    /// Marks each waiting answer over the same frames of the same sphere
    /// as an earlier waiting answer's.
    fn mark_same(&mut self) {
        let mut given = std::collections::HashSet::new();
        for w in self.waiting.iter_mut().filter(|w| !w.grows) {
            let r = &w.window;
            let frames = (r.sphere, r.frame_start, r.frame_end);
            if r.outcome.is_ok() && !w.same && !given.insert(frames) {
                w.same = true;
            }
        }
    }

    /// Every waiting window, each tried a last time over all of its
    /// sphere's frames seen (the recording ends, or its caller stops).
    pub(super) fn flush(&mut self) -> Vec<WindowResult> {
        self.grow_waiting(true);
        self.mark_same();
        let out: Vec<WindowResult> = (self.waiting.drain(..))
            .filter(|w| !w.same)
            .map(|w| w.window)
            .collect();
        self.new_answers(out)
    }

    /// The frames the sphere of `w` holds, where they can still grow `w`
    /// over the frames after it: the sphere still holds its first frame
    /// (its history is not yet full) and the end of `w`. (Every window was
    /// tried over all of them: a new one ends at the latest, and one held
    /// while the lens was estimated was measured again over them.)
    fn growing(&self, w: &WindowResult) -> Option<usize> {
        let s = self.spheres.iter().find(|s| Some(s.id) == w.sphere)?;
        let n = s.history.len();
        (n < self.opts.longest_window() && s.history.iter().any(|o| o.index == w.reach.1))
            .then_some(n)
    }

    /// Tries each growing window again where its sphere now holds one of
    /// the lengths a window takes (with `last`, whatever it holds), and
    /// stops its growth where it answered, reached the longest window or
    /// lost its sphere.
    fn grow_waiting(&mut self, last: bool) {
        let opts = &self.opts;
        let longest = opts.longest_window();
        let steps = lengths(opts.window, longest);
        for wt in self.waiting.iter_mut().filter(|w| w.grows) {
            let Some(st) = self
                .spheres
                .iter_mut()
                .find(|s| Some(s.id) == wt.window.sphere)
            else {
                wt.grows = false;
                continue;
            };
            let n = st.history.len();
            let h = st.history.make_contiguous();
            let Some(end) = h.iter().position(|o| o.index == wt.window.reach.1) else {
                wt.grows = false;
                continue;
            };
            if n > wt.tried && (last || steps.contains(&n)) {
                let first = wt.window.clone();
                wt.window = grown_after(&h[..n], end, wt.tried, st.id, opts, first);
                wt.tried = n;
            }
            wt.grows = !last && n < longest && !answers(&wt.window, opts);
        }
    }
}

/// An empty queue.
pub(super) fn none() -> VecDeque<Waiting> {
    VecDeque::new()
}
