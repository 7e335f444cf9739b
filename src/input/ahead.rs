//! Image files decoded ahead of the measurement on the other cores, given
//! back in plan order.

use std::collections::BTreeMap;
use std::sync::{Arc, Condvar, Mutex, MutexGuard};

use crate::frame::{Frame, FrameError, Samples};

use super::Planned;

/// Most threads that decode image files ahead of the measurement: decoding
/// a PNG is about half a real frame's cost (155 frames of 1280 × 1024:
/// 1.1 s in all), and the measurement itself runs in order on one.
pub const DECODERS: usize = 4;

/// Frames a decoder may run ahead of the one taken, per decoder: room for
/// one decoding, one waiting and one a slower neighbour lags by (SpinDOE's
/// 155 frames on 2 cores: 2 per decoder left the measurement waiting on
/// frames for 0.11-0.21 s of 0.8 s).
const AHEAD_PER_DECODER: usize = 3;

/// What the decoders and the reader share.
struct Queue {
    /// The plan position the next idle decoder claims.
    claimed: usize,
    /// The position the reader takes next.
    taken: usize,
    /// Decoded frames not yet taken, by plan position.
    done: BTreeMap<usize, Result<Frame, FrameError>>,
    /// Positions whose decoder panicked: the reader reads them itself.
    lost: Vec<usize>,
    /// Buffers of frames given back, decoded into again.
    spare: Vec<Vec<u8>>,
    /// The reader is gone: decoders stop.
    closed: bool,
}

struct Shared {
    queue: Mutex<Queue>,
    /// Signalled when a frame is decoded, taken, or the reader leaves.
    changed: Condvar,
}

impl Shared {
    /// The queue, also after a decoder panicked while holding it (its
    /// state is a counter and finished frames: still consistent).
    fn lock(&self) -> MutexGuard<'_, Queue> {
        self.queue.lock().unwrap_or_else(|e| e.into_inner())
    }
}

/// Image files decoded ahead, in order: each decoder claims the next plan
/// position not yet claimed (at most `ahead` past the one the reader takes,
/// so memory stays flat), and the reader takes them by position, so the
/// order (and every result) is the plan's whatever the threads' timing. A
/// decoder that finishes early takes the next file rather than wait for a
/// slower one, so no core idles while frames remain. Decoders stop when
/// the plan is claimed or the reader is dropped.
pub(super) struct Ahead {
    shared: Arc<Shared>,
    len: usize,
    decoders: usize,
}

impl Ahead {
    /// Decoders for `plan`, or `None` on a single core (read in place).
    pub(super) fn start(plan: Arc<Vec<Planned>>) -> Option<Ahead> {
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        let n = cores.min(DECODERS).min(plan.len());
        (n >= 2).then(|| Ahead::with_decoders(plan, n, load))
    }

    /// `n` decoders for `plan`, each frame read by `decode`.
    fn with_decoders(plan: Arc<Vec<Planned>>, n: usize, decode: Decode) -> Ahead {
        let shared = Arc::new(Shared {
            queue: Mutex::new(Queue {
                claimed: 0,
                taken: 0,
                done: BTreeMap::new(),
                lost: Vec::new(),
                spare: Vec::new(),
                closed: false,
            }),
            changed: Condvar::new(),
        });
        let ahead = n * AHEAD_PER_DECODER;
        for _ in 0..n {
            let (plan, shared) = (Arc::clone(&plan), Arc::clone(&shared));
            std::thread::spawn(move || decode_claimed(&plan, &shared, ahead, decode));
        }
        Ahead {
            shared,
            len: plan.len(),
            decoders: n,
        }
    }

    /// Keeps `frame`'s buffer for a decoder to decode into (as many as can
    /// be decoding or waiting at once; others are freed): a frame decoded
    /// on one thread and freed on another would otherwise come back as
    /// fresh pages (SpinDOE's 155 frames of 1280 × 1024 on 2 cores: 55 700
    /// page faults against 4 300 on one).
    pub(super) fn recycle(&self, frame: Frame) {
        if let Samples::Eight(buf) = frame.data {
            let mut q = self.shared.lock();
            if q.spare.len() < (AHEAD_PER_DECODER + 1) * self.decoders {
                q.spare.push(buf);
            }
        }
    }

    /// The next planned frame, decoded; `None` past the plan's end or
    /// where its decoder panicked (the caller reads it in place).
    pub(super) fn next(&mut self) -> Option<Result<Frame, FrameError>> {
        let mut q = self.shared.lock();
        if q.taken >= self.len {
            return None;
        }
        let at = q.taken;
        loop {
            if let Some(f) = q.done.remove(&at) {
                q.taken += 1;
                self.shared.changed.notify_all();
                return Some(f);
            }
            if let Some(i) = q.lost.iter().position(|&l| l == at) {
                q.lost.swap_remove(i);
                q.taken += 1;
                self.shared.changed.notify_all();
                return None;
            }
            q = (self.shared.changed.wait(q)).unwrap_or_else(|e| e.into_inner());
        }
    }
}

impl Drop for Ahead {
    fn drop(&mut self) {
        self.shared.lock().closed = true;
        self.shared.changed.notify_all();
    }
}

/// A decoder's loop: claim the next position within `ahead` of the
/// reader's, decode it into a spare buffer, hand it over.
fn decode_claimed(plan: &[Planned], shared: &Shared, ahead: usize, decode: Decode) {
    loop {
        let (at, buf) = {
            let mut q = shared.lock();
            while !q.closed && q.claimed < plan.len() && q.claimed >= q.taken + ahead {
                q = (shared.changed.wait(q)).unwrap_or_else(|e| e.into_inner());
            }
            if q.closed || q.claimed >= plan.len() {
                return;
            }
            q.claimed += 1;
            (q.claimed - 1, q.spare.pop())
        };
        let claim = Claim { shared, at };
        let frame = decode(&plan[at], buf.unwrap_or_default());
        std::mem::forget(claim);
        let mut q = shared.lock();
        if q.closed {
            return;
        }
        q.done.insert(at, frame);
        shared.changed.notify_all();
    }
}

/// How a decoder reads a planned frame into a buffer.
type Decode = fn(&Planned, Vec<u8>) -> Result<Frame, FrameError>;

/// A planned image file read into `buf`.
fn load(p: &Planned, buf: Vec<u8>) -> Result<Frame, FrameError> {
    Frame::load_into(&p.path, p.number, p.time_s, buf)
}

/// A position being decoded: dropped only when its decoder panics, it
/// tells the reader to read that frame itself rather than wait for it.
struct Claim<'a> {
    shared: &'a Shared,
    at: usize,
}

impl Drop for Claim<'_> {
    fn drop(&mut self) {
        self.shared.lock().lost.push(self.at);
        self.shared.changed.notify_all();
    }
}

#[cfg(test)]
mod tests {
    use super::{AHEAD_PER_DECODER, Ahead, Arc, Planned, load};

    /// `n` small PNG files, each of its own grey level, planned in order.
    fn plan_of(dir: &std::path::Path, n: usize) -> Arc<Vec<Planned>> {
        let plan = (0..n)
            .map(|i| {
                let path = dir.join(format!("f{i:03}.png"));
                image::GrayImage::from_pixel(16, 8, image::Luma([i as u8]))
                    .save(&path)
                    .unwrap();
                Planned {
                    path,
                    page: None,
                    number: i as u32,
                    time_s: i as f64 * 1e-3,
                    origin: None,
                }
            })
            .collect();
        Arc::new(plan)
    }

    /// However the decoders race, frames come in plan order, and a slow
    /// reader holds at most `ahead` frames decoded or claimed past its own.
    #[test]
    fn decoders_keep_the_plans_order_and_stay_within_their_lead() {
        let dir = tempfile::tempdir().unwrap();
        let plan = plan_of(dir.path(), 40);
        for n in [2, 3] {
            let mut a = Ahead::with_decoders(Arc::clone(&plan), n, load);
            for i in 0..plan.len() {
                if i % 10 == 0 {
                    std::thread::sleep(std::time::Duration::from_millis(30));
                    let q = a.shared.lock();
                    assert!(q.claimed - q.taken <= n * AHEAD_PER_DECODER, "{n} decoders");
                    assert!(q.done.len() <= n * AHEAD_PER_DECODER);
                }
                let f = a.next().unwrap().unwrap();
                assert_eq!(f.index, i as u32);
                assert_eq!(f.rgb(3, 2), Some([i as u16; 3]));
                a.recycle(f);
            }
            assert!(a.next().is_none());
        }
    }

    /// A frame whose decoder panicked is left to the reader to read
    /// itself (the plan's next frames still come), rather than waited for.
    #[test]
    fn a_frame_whose_decoder_panicked_is_left_to_the_reader() {
        let dir = tempfile::tempdir().unwrap();
        let plan = plan_of(dir.path(), 8);
        let panics_on_3 = |p: &Planned, buf| {
            assert_ne!(p.number, 3, "a decoder's bug");
            load(p, buf)
        };
        let mut a = Ahead::with_decoders(Arc::clone(&plan), 2, panics_on_3);
        let got: Vec<Option<u32>> = (0..plan.len())
            .map(|_| a.next().map(|f| f.unwrap().index))
            .collect();
        let want = [0, 1, 2, 4, 5, 6, 7].map(Some);
        assert_eq!(got[..3], want[..3]);
        assert_eq!(got[3], None);
        assert_eq!(got[4..], want[3..]);
        assert!(a.next().is_none());
    }
}
