//! The speed about a known axis: the angle each sticker sweeps between
//! consecutive frames, cumulated, and one least-squares slope.

use glam::DVec3;

use super::{FitError, Track};

/// Signed angular speed about `axis` (rad/s) by a least-squares slope of the
/// cumulated swept angle against time, every track with its own intercept
/// and weighted by its squared lever arm about the axis; also the RMS
/// residual as an arc on the unit sphere (each angle residual times its
/// track's lever arm: how far, in sphere radii, the stickers sit from the
/// fitted rotation, comparable with [`rigid_omega`](super::rigid_omega)'s misfit).
///
/// # Errors
/// [`FitError::TooFewPoints`] when no track has two positions.
pub fn speed(axis: DVec3, tracks: &[Track]) -> Result<(f64, f64), FitError> {
    // Per track: (t, cumulative angle) samples, and its weight: the squared
    // lever arm |p − (p·n)n|², since a sticker's angle noise grows as it
    // nears the axis (position noise / lever arm).
    let mut series: Vec<(Vec<(f64, f64)>, f64)> = Vec::new();
    for t in tracks.iter().filter(|t| t.len() >= 2) {
        let mut phi = 0.0;
        let mut s = vec![(t[0].0, 0.0)];
        let mut arm = 0.0;
        for w in t.windows(2) {
            let a = w[0].1 - axis * w[0].1.dot(axis);
            let b = w[1].1 - axis * w[1].1.dot(axis);
            phi += a.cross(b).dot(axis).atan2(a.dot(b));
            arm += a.length_squared() * foreshortening_weight(w[0].1);
            s.push((w[1].0, phi));
        }
        series.push((s, arm / (t.len() - 1) as f64));
    }
    if series.is_empty() {
        return Err(FitError::TooFewPoints { got: 0, need: 2 });
    }
    // Weighted pooled slope: Σ w_k (t − t̄_k)(φ − φ̄_k) / Σ w_k (t − t̄_k)².
    let means: Vec<(f64, f64)> = series
        .iter()
        .map(|(s, _)| {
            let n = s.len() as f64;
            (
                s.iter().map(|x| x.0).sum::<f64>() / n,
                s.iter().map(|x| x.1).sum::<f64>() / n,
            )
        })
        .collect();
    let (mut num, mut den) = (0.0, 0.0);
    for ((s, wk), (tm, pm)) in series.iter().zip(&means) {
        for (t, p) in s {
            num += wk * (t - tm) * (p - pm);
            den += wk * (t - tm) * (t - tm);
        }
    }
    if den <= 0.0 {
        return Err(FitError::Degenerate { rank: 0 });
    }
    let w = num / den;
    let (mut ss, mut n) = (0.0, 0usize);
    for ((s, wk), (tm, pm)) in series.iter().zip(&means) {
        for (t, p) in s {
            ss += wk * (p - pm - w * (t - tm)).powi(2);
            n += 1;
        }
    }
    Ok((w, (ss / n as f64).sqrt()))
}

/// The precision of a lifted direction relative to one facing the camera:
/// a centroid's pixel error moves the direction by error / R along the
/// limb but error / (R cos θ) across it (θ the view angle, `d.z` its
/// cosine), and an error in the radius moves it by (δR / R) tan θ, so a
/// sticker near the limb is both noisier and biased. Inverse variance of
/// the isotropic part: 2 cos²θ / (1 + cos²θ) (1 facing, 0.4 at 60°).
fn foreshortening_weight(d: DVec3) -> f64 {
    let c2 = d.z.clamp(0.0, 1.0).powi(2);
    2.0 * c2 / (1.0 + c2)
}

#[cfg(test)]
mod tests {
    use glam::{DQuat, DVec3};

    use super::super::Track;
    use super::speed;

    /// A sticker seen near the limb weighs less in the speed than one
    /// facing the camera with the same lever arm: two tracks about the
    /// y axis, one at view angle 10° turning at the true rate, one at 75°
    /// turning 10 % fast (what a radius read 2 % short does to it): the
    /// pooled speed sits within 2.5 % of the true rate (unweighted: 5 %).
    #[test]
    fn speed_weighs_stickers_near_the_limb_less() {
        let axis = DVec3::Y;
        let turn = |view_deg: f64, rate: f64| -> Track {
            let v = view_deg.to_radians();
            let start = DVec3::new(v.sin(), 0.0, v.cos());
            (0..5)
                .map(|k| {
                    let t = k as f64 * 0.001;
                    // Turning away from the limb, toward +z then past it.
                    (t, DQuat::from_axis_angle(axis, -rate * t) * start)
                })
                .collect()
        };
        let (w, _) = speed(axis, &[turn(10.0, 100.0), turn(75.0, 110.0)]).unwrap();
        assert!((w.abs() / 100.0 - 1.0).abs() < 0.025, "{w}");
        assert!(w.abs() > 100.0, "{w}");
    }
}
