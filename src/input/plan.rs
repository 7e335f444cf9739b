//! The frames a recording reads, in order: listed one by one (image
//! files, or a stack's or video's pages, each with its own time), or, for
//! a camera file whose frames are evenly spaced, described by its first
//! page, step and count, so that a recording of any length plans in a few
//! bytes (a Photron file of 10⁶ frames listed one by one would hold 10⁸
//! bytes of plan).

use std::path::PathBuf;
use std::sync::Arc;

use super::Planned;

/// The frames to read, in time order (see the module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct Plan(Kind);

#[derive(Debug, Clone, PartialEq)]
enum Kind {
    /// (Shared with the decoders that read them ahead, so that the list is
    /// held once however many threads read it.)
    Listed(Arc<Vec<Planned>>),
    Even(Even),
}

/// Pages `first + i · step` (`i < count`) of one file; page `k` is frame
/// number `number0 + k` at `(frame0 + k) / fps` s.
#[derive(Debug, Clone, PartialEq)]
struct Even {
    path: PathBuf,
    first: u64,
    step: u64,
    count: usize,
    number0: u64,
    frame0: i64,
    fps: f64,
}

impl Even {
    fn get(&self, i: usize) -> Option<Planned> {
        if i >= self.count {
            return None;
        }
        let page = self.first + i as u64 * self.step;
        Some(Planned {
            path: self.path.clone(),
            page: Some(u32::try_from(page).ok()?),
            number: (self.number0 + page).min(u64::from(u32::MAX)) as u32,
            time_s: (self.frame0 + page as i64) as f64 / self.fps,
            origin: None,
        })
    }
}

impl Plan {
    /// A plan of the frames `frames`, in this order.
    pub fn listed(frames: Vec<Planned>) -> Plan {
        Plan(Kind::Listed(Arc::new(frames)))
    }

    /// The `pages` pages of the camera file `path`, page `k` numbered
    /// `number0 + k` (saturating at 2³² − 1) and timed `(frame0 + k) / fps`.
    pub(crate) fn pages(path: PathBuf, pages: u32, number0: u64, frame0: i64, fps: f64) -> Plan {
        Plan(Kind::Even(Even {
            path,
            first: 0,
            step: 1,
            count: pages as usize,
            number0,
            frame0,
            fps,
        }))
    }

    /// How many frames.
    pub fn len(&self) -> usize {
        match &self.0 {
            Kind::Listed(v) => v.len(),
            Kind::Even(e) => e.count,
        }
    }

    /// Whether no frame is planned.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The `i`-th frame planned.
    pub fn get(&self, i: usize) -> Option<Planned> {
        match &self.0 {
            Kind::Listed(v) => v.get(i).cloned(),
            Kind::Even(e) => e.get(i),
        }
    }

    /// The frames, in order.
    pub fn iter(&self) -> PlanIter<'_> {
        PlanIter {
            plan: self,
            next: 0,
        }
    }

    /// The frames listed one by one (`None` for a camera file's even
    /// pages).
    pub(crate) fn as_listed(&self) -> Option<&[Planned]> {
        match &self.0 {
            Kind::Listed(v) => Some(v),
            Kind::Even(_) => None,
        }
    }

    /// The frames listed one by one, shared (see [`Plan::as_listed`]).
    pub(crate) fn shared_list(&self) -> Option<Arc<Vec<Planned>>> {
        match &self.0 {
            Kind::Listed(v) => Some(Arc::clone(v)),
            Kind::Even(_) => None,
        }
    }

    /// Keeps the frames numbered `lo..=hi`, then every `every`-th of them
    /// (the first kept; `every` ≥ 1).
    pub(crate) fn select(&mut self, lo: u32, hi: u32, every: usize) {
        let every = every.max(1);
        match &mut self.0 {
            Kind::Listed(v) => {
                let v = Arc::make_mut(v);
                v.retain(|p| (lo..=hi).contains(&p.number));
                let mut k = 0;
                v.retain(|_| {
                    k += 1;
                    (k - 1) % every == 0
                });
            }
            Kind::Even(e) => {
                // Numbers do not decrease along the pages: the frames in
                // range are one run of them.
                let number = |i: usize| e.get(i).map_or(u32::MAX, |p| p.number);
                let from = partition(e.count, |i| number(i) < lo);
                let to = partition(e.count, |i| number(i) <= hi);
                let kept = to.saturating_sub(from);
                e.first += from as u64 * e.step;
                e.step *= every as u64;
                e.count = kept.div_ceil(every);
            }
        }
    }
}

/// The first `i` in `0..n` for which `before(i)` is false (`before` true
/// on a prefix).
fn partition(n: usize, before: impl Fn(usize) -> bool) -> usize {
    let (mut lo, mut hi) = (0, n);
    while lo < hi {
        let mid = lo + (hi - lo) / 2;
        if before(mid) {
            lo = mid + 1;
        } else {
            hi = mid;
        }
    }
    lo
}

/// The frames of a [`Plan`], in order.
#[derive(Debug, Clone)]
pub struct PlanIter<'a> {
    plan: &'a Plan,
    next: usize,
}

impl Iterator for PlanIter<'_> {
    type Item = Planned;

    fn next(&mut self) -> Option<Planned> {
        let p = self.plan.get(self.next)?;
        self.next += 1;
        Some(p)
    }

    fn size_hint(&self) -> (usize, Option<usize>) {
        let n = self.plan.len().saturating_sub(self.next);
        (n, Some(n))
    }
}

#[cfg(test)]
mod tests {
    use std::path::PathBuf;

    use super::{Plan, Planned};

    #[test]
    fn a_camera_files_pages_select_as_a_list_of_them_does() {
        // Pages numbered from 52 (the first saved frame after the trigger),
        // selected by number and step: the same frames as the same pages
        // listed one by one.
        let even = Plan::pages(PathBuf::from("r.cihx"), 40, 52, 52, 30000.0);
        let listed = Plan::listed(even.iter().collect());
        assert_eq!(listed.len(), 40);
        for (lo, hi, every) in [
            (0, u32::MAX, 1),
            (60, 80, 3),
            (52, 52, 1),
            (91, 200, 2),
            (0, 10, 1),
        ] {
            let (mut a, mut b) = (even.clone(), listed.clone());
            a.select(lo, hi, every);
            b.select(lo, hi, every);
            let (a, b): (Vec<Planned>, Vec<Planned>) = (a.iter().collect(), b.iter().collect());
            assert_eq!(a, b, "--start {lo} --end {hi} --every {every}");
        }
        let mut a = even.clone();
        a.select(60, 80, 3);
        assert_eq!(a.len(), 7);
        let third = a.get(2).unwrap();
        assert_eq!((third.number, third.page), (66, Some(14)));
        assert!((third.time_s - 66.0 / 30000.0).abs() < 1e-15);
    }
}
