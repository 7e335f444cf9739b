//! How far the outline's centre may drift over a window (our addition):
//! each frame's outline is fitted on its own, so its centre scatters from
//! frame to frame, and that scatter's trend moves every mark of a frame
//! together (see `spread::circle_share`, which refits ω about centres so
//! drifting).

/// The standard error of a centre's drift (px/s, each image axis) over
/// frames whose times (s) and centres are `points`: the centres' scatter
/// about their least-squares line, over the line's slope's leverage.
/// `None` below 4 frames (a line through 3 leaves 2 degrees of freedom).
pub(super) fn drift_error(points: &[(f64, glam::DVec2)]) -> Option<f64> {
    if points.len() < 4 {
        return None;
    }
    let (tm, stt) = leverage(points)?;
    let nf = points.len() as f64;
    let cm = points.iter().map(|(_, c)| *c).sum::<glam::DVec2>() / nf;
    let slope = points
        .iter()
        .map(|(t, c)| (*c - cm) * (t - tm))
        .sum::<glam::DVec2>()
        / stt;
    let ss: f64 = points
        .iter()
        .map(|(t, c)| (*c - cm - slope * (t - tm)).length_squared())
        .sum();
    let dof = 2.0 * (nf - 2.0);
    // (Not scaled to Student's t at those degrees of freedom, 6 for 5
    // frames, for the fit's reason in `spread::spread`: so scaled, the
    // intervals of 1800 random rigs held the truth in 98.0 %, at the edge
    // of what an honest 95 % interval may.)
    Some((ss / dof / stt).sqrt())
}

/// The standard error of a centre's drift (px/s, each image axis) over
/// frames at `points`' times whose centres each err by `center_px` (each
/// axis) on their own: `center_px` over the times' leverage. What a window
/// of 3 frames, too few for [`drift_error`], carries: without it a 3-frame
/// window's intervals held the truth in 75-92 % on the default sweep
/// (`auto`, by speed; 85 % / 75 % at 1°/frame), and 27 of its 33 answers
/// off by more than 10 % or 10° were such windows. With it they hold
/// 97.6-98.6 %: an offset error is an upper bound of the centres' scatter
/// from frame to frame, as it also holds the outline's offset that all
/// frames share (on the sweep's 5-frame windows the centres scatter about
/// their line by 0.62 (r 20 px) and 0.40 (r 40 px) of it, medians). Where
/// the three centres' own scatter about their line bounds it tighter (the
/// upper end of its one-sided 95 % interval, 2 degrees of freedom), the
/// default sweep's `auto` answered 0.5 points more, correct 31.1 -> 31.3 %,
/// but confidently wrong went 5 -> 7: not taken. `None` below 2 frames.
pub(super) fn drift_of_offsets(points: &[(f64, glam::DVec2)], center_px: f64) -> Option<f64> {
    if points.len() < 2 {
        return None;
    }
    leverage(points).map(|(_, stt)| center_px / stt.sqrt())
}

/// The frames' mean time and their times' sum of squares about it (a
/// line's slope's leverage); `None` where the times do not spread.
fn leverage(points: &[(f64, glam::DVec2)]) -> Option<(f64, f64)> {
    let nf = points.len() as f64;
    let tm = points.iter().map(|(t, _)| t).sum::<f64>() / nf;
    let stt: f64 = points.iter().map(|(t, _)| (t - tm).powi(2)).sum();
    (stt > 0.0).then_some((tm, stt))
}

#[cfg(test)]
mod tests {
    use glam::DVec2;
    use rand::{Rng, SeedableRng};

    use super::{drift_error, drift_of_offsets};

    /// 3-frame windows of centres that scatter by σ about a still one (no
    /// true drift), their limbs' offset error σ: the slope between the
    /// first and last centre lies within 1.96 of the drift's error in
    /// 93-97 % of windows (a leverage off by √2 would give 83 % or 99.5 %);
    /// 2 frames take the offset error over the leverage too, and 4 or more
    /// their own scatter (`drift_error`), which 3 do not.
    #[test]
    fn three_frames_take_the_offset_error_over_the_leverage() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(3);
        let times = [0.0, 0.001, 0.002];
        let sigma = 0.1;
        let (mut held, n) = (0, 2000);
        for _ in 0..n {
            let mut g = || {
                // (A sum of 12 uniforms less 6: near enough a unit normal.)
                (0..12).map(|_| rng.gen_range(0.0..1.0)).sum::<f64>() - 6.0
            };
            let pts: Vec<(f64, DVec2)> = times
                .iter()
                .map(|&t| (t, DVec2::new(g(), g()) * sigma))
                .collect();
            let e = drift_of_offsets(&pts, sigma).unwrap();
            let slope = (pts[2].1 - pts[0].1) / 0.002;
            held += usize::from(slope.x.abs() <= 1.96 * e) + usize::from(slope.y.abs() <= 1.96 * e);
        }
        let share = held as f64 / (2 * n) as f64;
        // (Measured: 0.954.)
        assert!((0.93..=0.97).contains(&share), "{share}");
        let two = [(0.0, DVec2::ZERO), (0.002, DVec2::ONE)];
        assert!((drift_of_offsets(&two, 0.1).unwrap() - 0.1 / 2e-6f64.sqrt()).abs() < 1e-9);
        assert!(drift_of_offsets(&two[..1], 0.1).is_none());
        assert!(drift_error(&[(0.0, DVec2::ZERO); 3]).is_none());
    }
}
