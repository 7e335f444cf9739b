//! The limb on a ray by the shape of a lit sphere's edge (our addition):
//! the background's level outside, and inside a step to the edge's own
//! level plus a rise as √(depth), both seen through the pixel.
//!
//! Just inside its limb a sphere's normal turns toward the view as
//! √(2 δ / R) at depth δ, so a Lambert surface brightens as √δ from the
//! level of its edge. On a bead of r 20 px most of that rise lies within
//! the limb's first pixel: where the edge is about as bright as the floor
//! (ambient × albedo at the floor's level, or below it: an unlit ring
//! thinner than a pixel) the half-way crossing is taken against the
//! rising surface and reads up to 1.7 px inside the limb (on the model's
//! own profiles; on the default sweep's light beads of r 20 px on such
//! floors the radius came out 0.5 px short in the median and the centre
//! 0.35 px off, toward the light), and 0.05-0.2 px inside where the edge
//! is brighter than the floor but the rise behind it steep. The model has
//! no such bias: fitted with the sampling's blur, it reads the limb of our
//! unblurred renders 0.00-0.01 px out in the median (r 20 px beads whose
//! edge is clearly brighter than the floor).
//!
//! The fit is linear in the two levels once the limb's position is fixed,
//! and its design (the two shapes at the samples) depends only on where
//! the limb lies among the samples: tabulated once for every 32nd of
//! a pixel, each position tried costs two dot products of the samples.

use std::sync::OnceLock;

/// The blur of a ray's samples, px: the pixel's area (variance 1/12 px²
/// along any direction) and the bilinear interpolation between pixels
/// (1/6 px²), as a Gaussian of the same variance, σ = 0.5 px. (Fitted
/// with 0.35 or 0.7 px instead, the limb of the same renders read 0.12 px
/// out or in.)
const SAMPLING_SIGMA_PX: f64 = 0.5;

/// The profiles' sample spacing the tables are made for, px (a precise
/// pass samples every quarter pixel).
const STEP_PX: f64 = 0.25;

/// The fit's window: from 3 px inside the crossing (the √ rise needs a
/// few pixels of surface; further in, the surface's marks and terminator
/// are not the limb's shape) to 2 px outside, every other sample
/// (neighbours half a pixel apart are still blends of different pixels;
/// every sample cost twice the time for the same limb).
const FIT_INSIDE_PX: f64 = 3.0;
const WINDOW_SAMPLES: usize = 21;
const STRIDE: usize = 2;
const FITTED: usize = WINDOW_SAMPLES.div_ceil(STRIDE);

/// Where the limb is looked for, px from the crossing: the crossing reads
/// inside the limb where it errs (against the rising surface).
const SEARCH_INSIDE_PX: f64 = 1.0;
const SEARCH_OUTSIDE_PX: f64 = 1.5;

/// Positions of the limb tabulated, per pixel (at 16 the parabola
/// between them still erred by 0.02 px on the model's own profiles).
const RES: f64 = 32.0;

/// The limb on a profile (quarter-pixel samples from inside the sphere
/// outward, background level `bg`) near the crossing `at` (samples):
/// where the model fits best, samples. `None` for another sample spacing
/// than a precise pass's, where the fit window leaves the profile, where
/// the best fit lies at the search's end (no limb within it), or where its
/// rise is not a lit surface's.
pub(super) fn onset(prof: &[f32], at: f64, step: f64, bg: f32) -> Option<f64> {
    if (step - STEP_PX).abs() > 1e-9 {
        return None;
    }
    let lo = (at - FIT_INSIDE_PX / STEP_PX).floor();
    if lo < 0.0 || lo as usize + WINDOW_SAMPLES > prof.len() {
        return None;
    }
    let lo = lo as usize;
    let mut y = [0.0f64; FITTED];
    for (j, y) in y.iter_mut().enumerate() {
        *y = f64::from(prof[lo + j * STRIDE] - bg);
    }
    let t = tables();
    // The limb's position relative to the window's first sample, px, and
    // the table's positions searched around the crossing.
    let crossing = (at - lo as f64) * STEP_PX;
    let first = ((crossing - SEARCH_INSIDE_PX - t.from) * RES)
        .ceil()
        .max(0.0) as usize;
    let last =
        (((crossing + SEARCH_OUTSIDE_PX - t.from) * RES).floor() as usize).min(t.fits.len() - 1);
    if first + 2 > last {
        return None;
    }
    let fit = |k: usize| t.fits[k].fit(&y);
    // The best of every eighth position (a quarter pixel), then the best
    // of every position within an eighth of a pixel of it, and the vertex
    // of the parabola through that and its neighbours.
    let best = |ks: &mut dyn Iterator<Item = usize>| {
        ks.map(|k| (k, fit(k).0)).max_by(|a, b| a.1.total_cmp(&b.1))
    };
    let (coarse, _) = best(&mut (first..=last).step_by(8))?;
    let (k, e) = best(&mut (coarse.saturating_sub(4).max(first)..=(coarse + 4).min(last)))?;
    // (At the search's end the best is no maximum: no limb within it.)
    if k == first || k == last {
        return None;
    }
    let (a, c) = (fit(k - 1).0, fit(k + 1).0);
    let den = a - 2.0 * e + c;
    let off = if den < -1e-12 {
        (0.5 * (a - c) / den).clamp(-1.0, 1.0)
    } else {
        0.0
    };
    let x = k as f64 + off;
    let (_, _, rise) = fit(k);
    // A lit surface brightens inward from its edge, whether the edge is
    // brighter or darker than the floor.
    (rise > 0.0).then(|| lo as f64 + (t.from + x / RES) / STEP_PX)
}

/// The model fitted with the limb at one position among the window's
/// samples: its two shapes there and the inverse of their Gram matrix.
struct Fit {
    step: [f64; FITTED],
    rise: [f64; FITTED],
    /// [[a, b], [b, c]] = the Gram matrix's inverse.
    inv: (f64, f64, f64),
}

impl Fit {
    fn projections(&self, y: &[f64; FITTED]) -> (f64, f64) {
        let (mut p, mut q) = (0.0, 0.0);
        for ((s, r), y) in self.step.iter().zip(&self.rise).zip(y) {
            p += s * y;
            q += r * y;
        }
        (p, q)
    }

    /// The samples' sum of squares the least-squares model explains, and
    /// its two coefficients: the edge's step and the rise.
    fn fit(&self, y: &[f64; FITTED]) -> (f64, f64, f64) {
        let (p, q) = self.projections(y);
        let (a, b, c) = self.inv;
        let (edge, rise) = (a * p + b * q, b * p + c * q);
        (p * edge + q * rise, edge, rise)
    }
}

/// The fits for every limb position from `from` px past the window's
/// first sample, per [`RES`]-th of a pixel.
struct Tables {
    from: f64,
    fits: Vec<Fit>,
}

fn tables() -> &'static Tables {
    static T: OnceLock<Tables> = OnceLock::new();
    T.get_or_init(|| {
        // The crossing lies 3-3.25 px past the window's first sample.
        let from = FIT_INSIDE_PX - SEARCH_INSIDE_PX;
        let to = FIT_INSIDE_PX + STEP_PX + SEARCH_OUTSIDE_PX;
        let n = ((to - from) * RES).round() as usize + 1;
        let fits = (0..n)
            .map(|k| {
                let x0 = from + k as f64 / RES;
                let mut f = Fit {
                    step: [0.0; FITTED],
                    rise: [0.0; FITTED],
                    inv: (0.0, 0.0, 0.0),
                };
                for j in 0..FITTED {
                    (f.step[j], f.rise[j]) = shapes(x0 - (j * STRIDE) as f64 * STEP_PX);
                }
                let dot = |u: &[f64; FITTED], v: &[f64; FITTED]| -> f64 {
                    u.iter().zip(v).map(|(a, b)| a * b).sum()
                };
                let (s11, s12, s22) = (
                    dot(&f.step, &f.step),
                    dot(&f.step, &f.rise),
                    dot(&f.rise, &f.rise),
                );
                let det = s11 * s22 - s12 * s12;
                if det > 1e-12 {
                    f.inv = (s22 / det, -s12 / det, s11 / det);
                }
                f
            })
            .collect();
        Tables { from, fits }
    })
}

/// The model's two shapes at depth `d` px inside the limb, blurred by the
/// sampling: the step Φ(d / σ) and the rise ∫ √(max(0, d − u)) N(u; σ) du,
/// summed over ±5 σ in steps of σ / 100 (a coarser sum puts kinks into
/// the misfit as the limb moves past its nodes).
fn shapes(d: f64) -> (f64, f64) {
    let (nodes, total) = kernel();
    let (mut step, mut rise) = (0.0, 0.0);
    for &(u, w) in nodes {
        if d > u {
            step += w;
            rise += w * (d - u).sqrt();
        }
    }
    (step / total, rise / total)
}

/// The sampling blur's nodes for [`shapes`] (offset px, Gaussian weight)
/// and the weights' sum, computed once (their exponentials were nearly
/// all of the tables' cost: 77 M instructions at a recording's first
/// frame).
fn kernel() -> &'static (Vec<(f64, f64)>, f64) {
    static K: OnceLock<(Vec<(f64, f64)>, f64)> = OnceLock::new();
    K.get_or_init(|| {
        let sigma = SAMPLING_SIGMA_PX;
        const M: usize = 1001;
        let nodes: Vec<(f64, f64)> = (0..M)
            .map(|k| {
                let u = sigma * (-5.0 + 10.0 * k as f64 / (M - 1) as f64);
                (u, (-0.5 * (u / sigma).powi(2)).exp())
            })
            .collect();
        let total = nodes.iter().map(|n| n.1).sum();
        (nodes, total)
    })
}

#[cfg(test)]
mod tests {
    use super::{SAMPLING_SIGMA_PX, onset, shapes};

    /// A profile of the model itself (limb at `x0` px, edge `e` and rise
    /// `a` above the background `bg`), quarter-pixel samples.
    fn modelled(n: usize, x0: f64, bg: f32, e: f64, a: f64) -> Vec<f32> {
        (0..n)
            .map(|j| {
                let (s, r) = shapes(x0 - j as f64 * 0.25);
                bg + (e * s + a * r) as f32
            })
            .collect()
    }

    #[test]
    fn the_limb_of_the_models_own_profile_is_found_where_it_was_put() {
        // Edges above, at and below the floor's level (a bright step, none,
        // an unlit ring), the limb between samples.
        for (e, x0) in [(30.0, 6.1), (0.0, 5.93), (-12.0, 6.3), (60.0, 6.01)] {
            let p = modelled(45, x0, 40.0, e, 25.0);
            // Started from a crossing read 0.8 px inside, and 0.3 px out.
            for read in [-0.8, 0.3] {
                let got = onset(&p, (x0 + read) / 0.25, 0.25, 40.0).unwrap() * 0.25;
                assert!(
                    (got - x0).abs() < 0.02,
                    "edge {e}: limb {got:.3} px, put at {x0}"
                );
            }
        }
    }

    #[test]
    fn a_profile_darkening_into_the_sphere_is_no_lit_limb() {
        // Darker inward from the edge: no lit surface.
        let p = modelled(45, 6.0, 40.0, 0.0, -25.0);
        assert_eq!(onset(&p, 20.0, 0.25, 40.0), None);
    }

    #[test]
    fn no_limb_is_read_off_a_profile_too_short_or_coarse() {
        let p = modelled(45, 6.0, 40.0, 20.0, 25.0);
        // The window would start before the profile; another spacing.
        assert_eq!(onset(&p, 8.0, 0.25, 40.0), None);
        assert_eq!(onset(&p, 12.0, 0.5, 40.0), None);
    }

    #[test]
    fn the_shapes_are_a_blurred_step_and_square_root() {
        // Half the step at the limb, the whole far inside, none outside.
        assert!((shapes(0.0).0 - 0.5).abs() < 0.01);
        assert!((shapes(3.0).0 - 1.0).abs() < 1e-6 && shapes(-3.0).0 < 1e-6);
        // Deep inside the rise is √d; at the limb the blur's mean of √:
        // σ^½ · 2^(-¾) Γ(¾) / √π ≈ 0.29 for σ = 0.5.
        assert!((shapes(4.0).1 - 2.0).abs() < 0.01);
        let at_limb = SAMPLING_SIGMA_PX.sqrt() * 2f64.powf(-0.75) * 1.225_416_702
            / std::f64::consts::PI.sqrt();
        assert!(
            (shapes(0.0).1 - at_limb).abs() < 0.01,
            "{} vs {at_limb}",
            shapes(0.0).1
        );
    }
}
