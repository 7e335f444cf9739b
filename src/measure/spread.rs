//! The standard errors of a window's estimate (our addition; the paper
//! reports none): the least-squares information of a constant rotation
//! fitted to the window's tracks, and the sandwich clustered by track,
//! the larger of the two standing; then the outline's share (its offset,
//! its radius, its centre's drift from frame to frame).

use super::Spread;
use super::estimators::Track;
use crate::stats::{Z_975, Z_995};

/// The standard errors of a constant rotation `omega` (rad/s) fitted to
/// `tracks` with RMS misfit `residual` (rad on the unit sphere), from the
/// least-squares information (our addition; the paper reports none). A
/// small turn δω over a time t from a track's mean time moves its mark
/// `d` by `t δω × d`, which the mark's scatter σ (each of its two
/// directions across `d`) reads with information `t² (I − d dᵀ) / σ²`:
/// summed over every sighting, that is the 3 × 3 information of ω (each
/// track's own direction being fitted too, its times are centred). σ² is
/// the misfit's sum of squares over its degrees of freedom: two per
/// sighting, less three for ω and two per track. |ω|'s error is the
/// covariance along ω, the axis's the mean across it over |ω|. NaN where
/// no degrees of freedom are left or the tracks do not pin all of ω; with
/// `axis_given` (the paper's one track, its axis from its plane), a turn
/// about the mark itself is not pinned, and only |ω| about the given axis
/// has an error (the axis's is NaN).
///
/// σ² is estimated from `dof` degrees of freedom: its variance is scaled
/// by (t / z)², so that its ±1.96 interval is the Student-t interval of
/// `dof` degrees of freedom, as the sandwich's is of its tracks'. Measured
/// on the default sweep, `auto`: windows on two tracks held the truth in
/// 91 % (|ω|) and 93 % (axis) unscaled, 94 % scaled, and the answers
/// confidently wrong went 27 -> 20 for 0.14 points of correct trials;
/// 1800 random rigs: 96.6 -> 97.2 %. (With the outline's RMS for its
/// error instead of its shared scatter, scaling had held 98.1 % of the
/// random rigs, past 98 %.)
///
/// The 99 % interval an `ok` answer is judged by is t's too: its
/// [`Spread::tail`] is [`tail99`] at the residual's degrees of freedom
/// (the windows picked as `ok` for a small interval were, at few degrees
/// of freedom, the ones whose residual happened to read small: a 3-frame
/// window on two tracks, 5 degrees of freedom, 11.7 % off with a standard
/// error of 2.8 %). Measured on the default sweep, `auto`: confidently
/// wrong 20 -> 13 (of them, beyond the 99 % interval 160 -> 111), correct
/// 24.44 -> 23.71 %, the good region 65.0 -> 64.8 %. The sandwich's tail at
/// its n − 1 degrees of freedom where it stands (3.8 at two tracks) would
/// have cost 5 points of correct for 5 confidently wrong more refused:
/// it stands at its 95 % scaling alone.
pub(super) fn spread(
    tracks: &[Track],
    omega: glam::DVec3,
    residual: f64,
    axis_given: bool,
) -> Spread {
    let sightings: usize = tracks.iter().map(|t| t.len()).sum();
    let dof = 2.0 * sightings as f64 - 3.0 - 2.0 * tracks.len() as f64;
    let w = omega.length();
    if !(dof > 0.0 && w > 0.0 && residual.is_finite()) {
        return Spread::UNKNOWN;
    }
    let sigma2 = residual * residual * sightings as f64 / dof;
    let info = information(tracks);
    let u = nalgebra::Vector3::new(omega.x, omega.y, omega.z) / w;
    // One track (the paper's estimator) cannot pin a turn about its own
    // mark: the axis then comes from elsewhere (the paper's plane), and
    // only |ω| about it has an error from these data.
    let eig = info.symmetric_eigenvalues();
    let (lo, hi) = (eig.min(), eig.max());
    if hi <= 0.0 || hi.is_nan() {
        return Spread::UNKNOWN;
    }
    // (Elsewhere a poor information stays below: the axis is poorly
    // pinned, and its huge error says so.) A single track, whatever its
    // fit, has no second mark to check its plane against: a centroid bias
    // that grows along it (foreshortening toward the limb) bends its arc
    // and tilts its plane by degrees that its small residual does not show
    // (measured in the default sweep: 4 stickers at 24°/frame, one track
    // used, axis errors 1-10° against standard errors of 0.3-1°). Its
    // axis's error is unknown.
    if (axis_given && lo < 1e-9 * hi) || tracks.len() == 1 {
        let along = (u.transpose() * info * u)[(0, 0)];
        return Spread {
            omega_rad_s: if along > 0.0 {
                (sigma2 / along).sqrt()
            } else {
                f64::NAN
            },
            axis_rad: f64::NAN,
            tail: tail99(dof),
        };
    }
    let Some(inv) = info.try_inverse() else {
        return Spread::UNKNOWN;
    };
    let t = student_t975(dof) / Z_975;
    let cov = inv * sigma2 * (t * t);
    // The same from the tracks' own residuals (the sandwich, clustered by
    // track: a mark's centroid errors repeat from frame to frame, and one
    // mark scatters more than another): each track's score `Σ τ p × e`
    // (p the fitted position, e the residual, τ the time from the track's
    // mean), through the information on both sides, × n/(n−1).
    let n = tracks.len() as f64;
    let meat = cluster_scores(tracks, omega);
    // With few tracks the sandwich is itself uncertain (n clusters, n − 1
    // degrees of freedom): its variance is scaled by (t / z)², so that its
    // ±1.96 interval is the Student-t interval of n − 1 degrees of freedom.
    let robust = if n > 1.0 {
        let t = student_t975(n - 1.0) / Z_975;
        inv * meat * inv * (n / (n - 1.0)) * (t * t)
    } else {
        cov
    };
    let quad = |c: &nalgebra::Matrix3<f64>| {
        let along = (u.transpose() * c * u)[(0, 0)];
        (along, (c.trace() - along).max(0.0))
    };
    let ((a1, c1), (a2, c2)) = (quad(&cov), quad(&robust));
    let (along, across) = (a1.max(a2), c1.max(c2));
    Spread {
        omega_rad_s: along.max(0.0).sqrt(),
        axis_rad: (0.5 * across).sqrt() / w,
        tail: tail99(dof),
    }
}

/// The 3 × 3 information of ω per unit σ² (see [`spread`]): each
/// sighting's `t² (I − d dᵀ)`, its time `t` from its track's mean time.
fn information(tracks: &[Track]) -> nalgebra::Matrix3<f64> {
    let mut info = nalgebra::Matrix3::<f64>::zeros();
    for t in tracks {
        let n = t.len() as f64;
        let mean_t = t.iter().map(|(s, _)| s).sum::<f64>() / n;
        let d = t
            .iter()
            .map(|(_, d)| *d)
            .sum::<glam::DVec3>()
            .normalize_or_zero();
        let d = nalgebra::Vector3::new(d.x, d.y, d.z);
        let across = nalgebra::Matrix3::identity() - d * d.transpose();
        let tt: f64 = t.iter().map(|(s, _)| (s - mean_t).powi(2)).sum();
        info += across * tt;
    }
    info
}

/// The sum over tracks of each track's score outer product `g gᵀ`, `g = Σ
/// τ p × e` (p the fitted position, e the residual, τ the time from the
/// track's mean): the sandwich's middle, clustered by track.
fn cluster_scores(tracks: &[Track], omega: glam::DVec3) -> nalgebra::Matrix3<f64> {
    let mut meat = nalgebra::Matrix3::<f64>::zeros();
    // The turn to each frame's time, once per frame (the window's frames
    // are shared by its tracks): R(ω τ) = R(ω s) R(−ω t̄).
    let mut at: Vec<(f64, glam::DQuat)> = Vec::new();
    let mut turn_to = |s: f64| match at.iter().find(|(x, _)| *x == s) {
        Some((_, q)) => *q,
        None => {
            let q = glam::DQuat::from_scaled_axis(omega * s);
            at.push((s, q));
            q
        }
    };
    for t in tracks {
        let mean_t = t.iter().map(|(s, _)| s).sum::<f64>() / t.len() as f64;
        let back = glam::DQuat::from_scaled_axis(omega * mean_t);
        let turns: Vec<glam::DQuat> = t
            .iter()
            .map(|(s, _)| turn_to(*s) * back.inverse())
            .collect();
        let b = (t.iter().zip(&turns))
            .map(|((_, d), q)| q.inverse() * *d)
            .sum::<glam::DVec3>()
            .normalize_or_zero();
        let mut g = glam::DVec3::ZERO;
        for ((s, d), q) in t.iter().zip(&turns) {
            let tau = s - mean_t;
            let p = *q * b;
            g += tau * p.cross(*d - p);
        }
        let g = nalgebra::Vector3::new(g.x, g.y, g.z);
        meat += g * g.transpose();
    }
    meat
}

/// The 97.5 % quantile of Student's t with `dof` degrees of freedom:
/// tabulated to 10, then the Cornish-Fisher expansion about the normal's
/// (within 0.1 % from 10 up).
pub(super) fn student_t975(dof: f64) -> f64 {
    const TABLE: [f64; 10] = [
        12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228,
    ];
    student_t(dof, &TABLE, Z_975)
}

/// The 99.5 % quantile of Student's t, as [`student_t975`] (the expansion
/// within 0.1 % from 10 up: 3.105 at 11 against 3.106).
fn student_t995(dof: f64) -> f64 {
    const TABLE: [f64; 10] = [
        63.657, 9.925, 5.841, 4.604, 4.032, 3.707, 3.499, 3.355, 3.250, 3.169,
    ];
    student_t(dof, &TABLE, Z_995)
}

fn student_t(dof: f64, table: &[f64; 10], z: f64) -> f64 {
    if dof.is_nan() || dof < 1.0 {
        return f64::INFINITY;
    }
    if dof < 10.5 {
        return table[(dof.round() as usize).clamp(1, 10) - 1];
    }
    let (z3, z5, z7) = (z.powi(3), z.powi(5), z.powi(7));
    z + (z3 + z) / (4.0 * dof)
        + (5.0 * z5 + 16.0 * z3 + 3.0 * z) / (96.0 * dof * dof)
        + (3.0 * z7 + 19.0 * z5 + 17.0 * z3 - 15.0 * z) / (384.0 * dof.powi(3))
}

/// The [`Spread::tail`] of errors scaled to Student's t at 95 % with `dof`
/// degrees of freedom: how much further t's 99 % quantile lies, relative
/// to its 95 % one, than the normal's (1.19 at 5 degrees of freedom, 1.76
/// at 2, 1.01 at 50).
pub(super) fn tail99(dof: f64) -> f64 {
    let k = (student_t995(dof) / Z_995) / (student_t975(dof) / Z_975);
    if k.is_finite() { k.max(1.0) } else { 1.0 }
}

/// How far a window's outlines may be off, pixels: the circle's centre
/// (each image axis) and radius errors that the lift turns into errors of
/// ω, and which the marks' scatter cannot show (one circle per frame
/// serves every mark, so its error moves them all together).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct CircleError {
    /// Of the centre, along each image axis, px.
    pub(super) center_px: f64,
    /// Of the radius, px.
    pub(super) radius_px: f64,
    /// The window's radius, px.
    pub(super) radius: f64,
    /// The limb points' own scatter about the outline, px (the frames'
    /// median inlier RMS): the tilt in the known-layout mode
    /// ([`Spread::with_tilt`]), wider than `center_px`.
    pub(super) scatter_px: f64,
    /// Of the centre's drift over the window, px/s along each image axis:
    /// each frame's outline is fitted on its own, so its centre scatters
    /// from frame to frame, and that scatter's least-squares trend moves
    /// every mark of a frame together (see [`circle_share`]); NaN where
    /// too few frames tell.
    pub(super) drift_px_s: f64,
    /// The middle of the window's frames' times, s (the drift's origin).
    pub(super) mid_s: f64,
}

impl Spread {
    /// With the outline's share for estimates made from whole-frame
    /// orientations (the known-layout mode): a centre off by `δc` px tilts
    /// every lifted direction by about `δc / r` about an axis in the image
    /// plane, and with them the orientations and the fitted axis: per
    /// direction across `ω`, `(σ_c / r)² (1 + u_z²) / 2` (the two image
    /// axes' tilts, each moving `u` by its cross product). A tilt turns
    /// every orientation alike, which leaves |ω| as it was.
    ///
    /// `σ_c` is the limb points' scatter, not the outline's offset error
    /// that the tracked estimators take: a layout's orientations err by
    /// more than their misfits say (a learned layout's, at 120 deg/frame
    /// in the fast-spin sweep, axes 0.35-2.7 deg off where the offset
    /// error's tilt gave 0.1-0.3 deg and the scatter's 0.2-0.5 deg), and
    /// the wider bound covers part of that.
    pub(super) fn with_tilt(self, omega: glam::DVec3, err: Option<CircleError>) -> Spread {
        let (Some(err), w) = (err, omega.length()) else {
            return self;
        };
        if !(w > 0.0 && err.radius > 0.0) {
            return self;
        }
        let tilt = err.scatter_px / err.radius;
        let uz = omega.z / w;
        self.plus(0.0, tilt * tilt * (1.0 + uz * uz) / 2.0)
    }
}

/// The tracks as an outline `offset(t)` off at each time `t` would have
/// lifted them: each direction's image offset from the centre
/// (orthographically, `r` times its in-plane part, which is what matters
/// for a sensitivity) measured from a centre moved by `(dx, dy)` px and
/// over a radius `r + dr`.
fn relifted(tracks: &[Track], r: f64, offset: impl Fn(f64) -> (f64, f64, f64)) -> Vec<Track> {
    tracks
        .iter()
        .map(|t| {
            t.iter()
                .map(|(s, d)| {
                    let (dx, dy, dr) = offset(*s);
                    let a = (glam::DVec2::new(d.x, d.y) * r - glam::DVec2::new(dx, dy)) / (r + dr);
                    let z = (1.0 - a.length_squared()).max(0.0).sqrt().copysign(d.z);
                    (*s, glam::DVec3::new(a.x, a.y, z).normalize_or_zero())
                })
                .collect()
        })
        .collect()
}

/// The outline's share of `omega`'s errors: ω refitted (by `refit`, the
/// window's own estimator) from the tracks lifted about outlines off by
/// one standard error in each of the centre's axes and the radius, and
/// about centres drifting by one standard error of the drift along each
/// axis (each frame's outline is fitted on its own: its centre's scatter
/// from frame to frame moves every mark of the frame together, which
/// more marks do not average away); the changes' squares summed along ω
/// and across it (per direction, over |ω|), as [`Spread`]'s variances.
/// Zero where a refit fails.
pub(super) fn circle_share(
    tracks: &[Track],
    omega: glam::DVec3,
    err: CircleError,
    refit: impl Fn(&[Track]) -> Option<glam::DVec3>,
) -> (f64, f64) {
    let w = omega.length();
    if !(w > 0.0 && err.radius > 0.0) {
        return (0.0, 0.0);
    }
    let u = omega / w;
    let (c, rr) = (err.center_px, err.radius_px);
    let v = if err.drift_px_s.is_finite() {
        err.drift_px_s
    } else {
        0.0
    };
    let (mut along, mut across) = (0.0, 0.0);
    // (offset, drift): the centre's or radius's offset, px, and its
    // centre's drift, px/s, from the window's middle time.
    let shifts = [
        ((c, 0.0, 0.0), (0.0, 0.0)),
        ((0.0, c, 0.0), (0.0, 0.0)),
        ((0.0, 0.0, rr), (0.0, 0.0)),
        ((0.0, 0.0, 0.0), (v, 0.0)),
        ((0.0, 0.0, 0.0), (0.0, v)),
    ];
    for ((dx, dy, dr), (vx, vy)) in shifts {
        if (dx, dy, dr, vx, vy) == (0.0, 0.0, 0.0, 0.0, 0.0) {
            continue;
        }
        let offset = |s: f64| {
            let t = s - err.mid_s;
            (dx + vx * t, dy + vy * t, dr)
        };
        let Some(moved) = refit(&relifted(tracks, err.radius, offset)) else {
            continue;
        };
        let d = moved - omega;
        let a = d.dot(u);
        along += a * a;
        across += (d - u * a).length_squared() / 2.0 / (w * w);
    }
    (along, across)
}

#[cfg(test)]
mod tests {
    use glam::{DQuat, DVec3};
    use rand::{Rng, SeedableRng};

    /// Student's t quantiles beyond the tables against published values
    /// (to 0.1 %), and the 99 % tails they give.
    #[test]
    fn t_quantiles_and_tails() {
        use super::{student_t975, student_t995, tail99};
        for (dof, t975, t995) in [
            (11.0, 2.201, 3.106),
            (20.0, 2.086, 2.845),
            (30.0, 2.042, 2.750),
            (60.0, 2.000, 2.660),
        ] {
            assert!((student_t975(dof) / t975 - 1.0).abs() < 1e-3, "{dof}");
            assert!((student_t995(dof) / t995 - 1.0).abs() < 1e-3, "{dof}");
        }
        assert!((tail99(5.0) - 1.193).abs() < 2e-3, "{}", tail99(5.0));
        assert!((tail99(2.0) - 1.755).abs() < 2e-3, "{}", tail99(2.0));
        assert!((tail99(50.0) - 1.014).abs() < 3e-3, "{}", tail99(50.0));
        assert_eq!(tail99(0.0), 1.0);
    }

    use super::spread;
    use crate::measure::Interval;
    use crate::measure::estimate::rigid;
    use crate::measure::estimators::Track;

    /// Marks scattered by σ on the sphere about a constant spin: the
    /// standard errors match the estimates' own scatter over 400 seeded
    /// windows (nominal 95 % intervals hold 90-98 % of the truths).
    #[test]
    fn standard_errors_cover_the_truth_at_their_nominal_rate() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(17);
        let truth = DVec3::new(0.3, 0.9, 0.2).normalize() * 20.0;
        let (mut speed_in, mut axis_in, mut n) = (0usize, 0usize, 0usize);
        let p95 = Interval::P95;
        for _ in 0..400 {
            let marks = rng.gen_range(3..9);
            let sigma = rng.gen_range(0.002..0.01);
            let tracks: Vec<Track> = (0..marks)
                .map(|_| {
                    let d = direction(&mut rng, 1.0, 0.3);
                    (0..5)
                        .map(|k| {
                            let t = k as f64 / 500.0;
                            let p = DQuat::from_scaled_axis(truth * t) * d;
                            let e = p.any_orthonormal_vector();
                            let f = p.cross(e);
                            let q = (p + (e * normal(&mut rng) + f * normal(&mut rng)) * sigma)
                                .normalize();
                            (t, q)
                        })
                        .collect()
                })
                .collect();
            let Ok(est) = rigid(&tracks) else { continue };
            let s = spread(&tracks, est.omega, est.residual, false);
            if !s.omega_rad_s.is_finite() {
                continue;
            }
            n += 1;
            speed_in += usize::from(
                (est.omega.length() - truth.length()).abs() < p95.omega * s.omega_rad_s,
            );
            let angle = est.omega.angle_between(truth);
            axis_in += usize::from(angle < p95.axis * s.axis_rad);
        }
        let (a, b) = (speed_in as f64 / n as f64, axis_in as f64 / n as f64);
        assert!(n >= 380, "{n}");
        // (Measured: 98.25 % and 98.5 % of 400; 95.8 % and 96.8 % before
        // the sandwich's Student-t scaling, which is conservative here,
        // where the noise really is independent, and needed on rendered
        // frames: the default sweep's axis coverage is 87-88 % without it.)
        assert!((0.90..=0.99).contains(&a), "|w| coverage {a}");
        assert!((0.90..=0.99).contains(&b), "axis coverage {b}");
    }

    /// A standard normal draw (Box-Muller).
    fn normal(rng: &mut rand_pcg::Pcg64) -> f64 {
        let (a, b): (f64, f64) = (rng.gen_range(1e-12..1.0), rng.gen_range(0.0..1.0));
        (-2.0 * a.ln()).sqrt() * (std::f64::consts::TAU * b).cos()
    }

    /// A mark's direction toward the camera: x and y within `reach`, z at
    /// least `z_min`, normalised.
    fn direction(rng: &mut rand_pcg::Pcg64, reach: f64, z_min: f64) -> DVec3 {
        DVec3::new(
            rng.gen_range(-reach..reach),
            rng.gen_range(-reach..reach),
            rng.gen_range(z_min..1.0),
        )
        .normalize()
    }

    /// Many marks, each frame's outline centre off by its own scatter: the
    /// marks' scatter cannot show an error that moves them all together,
    /// the centre's drift can. Over 400 seeded slow windows (6°/frame on
    /// a unit sphere, 10-16 marks of scatter 0.001, centres of 0.01),
    /// |ω|'s 95 % intervals hold the truth in 90-99 % with the drift and
    /// in under 85 % without (measured: 91.5 % and 36.7 %; 97.3 % with the
    /// drift's true standard error, so most of the shortfall is its
    /// estimate's, from 6 degrees of freedom).
    #[test]
    fn the_centres_drift_covers_what_moves_every_mark_together() {
        use super::{CircleError, circle_share};
        use crate::measure::drift::drift_error;
        let mut rng = rand_pcg::Pcg64::seed_from_u64(29);
        let truth = DVec3::new(0.3, 0.9, 0.2).normalize() * (6f64.to_radians() * 500.0);
        let p95 = Interval::P95;
        let (mut with, mut without, mut n) = (0usize, 0usize, 0usize);
        for _ in 0..400 {
            // (time, outline centre) of each frame.
            let frames: Vec<(f64, glam::DVec2)> = (0..5)
                .map(|k| {
                    let c = glam::DVec2::new(normal(&mut rng), normal(&mut rng));
                    (k as f64 / 500.0, c * 0.01)
                })
                .collect();
            let marks = rng.gen_range(10..17);
            let tracks: Vec<Track> = (0..marks)
                .map(|_| {
                    let d = direction(&mut rng, 0.7, 0.5);
                    frames
                        .iter()
                        .map(|(t, c)| {
                            let p = DQuat::from_scaled_axis(truth * t) * d;
                            let xy = glam::DVec2::new(p.x, p.y)
                                + glam::DVec2::new(normal(&mut rng), normal(&mut rng)) * 0.001
                                - *c;
                            let z = (1.0 - xy.length_squared()).max(0.0).sqrt();
                            (*t, DVec3::new(xy.x, xy.y, z))
                        })
                        .collect()
                })
                .collect();
            let Ok(est) = rigid(&tracks) else { continue };
            let s = spread(&tracks, est.omega, est.residual, false);
            let err = CircleError {
                center_px: 0.0,
                radius_px: 0.0,
                radius: 1.0,
                scatter_px: 0.0,
                drift_px_s: drift_error(&frames).unwrap_or(f64::NAN),
                mid_s: 0.004,
            };
            let (along, _) =
                circle_share(&tracks, est.omega, err, |t| rigid(t).ok().map(|x| x.omega));
            let drifted = (s.omega_rad_s.powi(2) + along).sqrt();
            if !drifted.is_finite() {
                continue;
            }
            n += 1;
            let miss = (est.omega.length() - truth.length()).abs();
            with += usize::from(miss < p95.omega * drifted);
            without += usize::from(miss < p95.omega * s.omega_rad_s);
        }
        let (a, b) = (with as f64 / n as f64, without as f64 / n as f64);
        assert!(n >= 380, "{n}");
        eprintln!("{n} windows: |w| covered {a:.3} with the drift, {b:.3} without");
        assert!((0.90..=0.99).contains(&a), "with the drift {a}");
        assert!(b < 0.85, "without the drift {b}");
    }
}
