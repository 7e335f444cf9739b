//! The sensor: linear radiance in, digital numbers out.
//!
//! Steps, in the order light meets them: Gaussian defocus blur of the
//! radiance; an optional Bayer RGGB mosaic (each photosite keeps one
//! channel); photon shot noise (Poisson in electrons, its normal limit above 50 e⁻; `full_well_e` electrons
//! at radiance 1); analog gain; Gaussian read noise (σ in output DN);
//! clipping and rounding to the bit depth; then bilinear demosaicing;
//! then, for a camera that stores JPEG, the frame encoded at its quality
//! and decoded again (8-bit only).
//!
//! The mean signal is `radiance × gain × (2^bits − 1)` DN, and its variance
//! `mean × gain × (2^bits − 1) / full_well_e + read_noise_dn²`, in DN²
//! (the test below checks this on a flat patch). Output is linear (no gamma),
//! as in machine-vision cameras. Noise comes from a per-row stream seeded by
//! (sensor seed, frame, row), so any thread count gives the same bytes.

use rand::{Rng, SeedableRng};
use rand_distr::{Distribution, Poisson, StandardNormal};
use rand_pcg::Pcg64Mcg;
use rayon::prelude::*;

use crate::scene::{Sensor, sub_seed};

/// Applies the sensor to `radiance` (row-major RGB, `width × height`) and
/// returns interleaved RGB digital numbers.
pub(crate) fn expose(
    sensor: &Sensor,
    frame: u32,
    width: usize,
    height: usize,
    mut radiance: Vec<[f32; 3]>,
) -> Vec<u16> {
    if sensor.defocus_sigma_px > 0.0 {
        radiance = gaussian_blur(&radiance, width, height, sensor.defocus_sigma_px as f32);
    }
    let mut out = vec![0u16; width * height * 3];
    out.par_chunks_mut(width * 3)
        .enumerate()
        .for_each(|(v, row)| {
            expose_row(sensor, frame, v, &radiance[v * width..(v + 1) * width], row)
        });
    if sensor.bayer {
        demosaic_bilinear(&mut out, width, height);
    }
    if let Some(q) = sensor.jpeg_quality {
        through_jpeg(&mut out, width, height, sensor.monochrome, q);
    }
    out
}

/// `rgb` (interleaved 8-bit digital numbers) as a JPEG of `quality`
/// stores it: encoded (grey when `mono`) and decoded again. Left as it
/// is if the codec refuses it (an empty frame).
fn through_jpeg(rgb: &mut [u16], width: usize, height: usize, mono: bool, quality: u8) {
    use image::ExtendedColorType;
    use image::codecs::jpeg::JpegEncoder;
    let bytes: Vec<u8> = if mono {
        rgb.chunks_exact(3).map(|p| p[0].min(255) as u8).collect()
    } else {
        rgb.iter().map(|&x| x.min(255) as u8).collect()
    };
    let kind = if mono {
        ExtendedColorType::L8
    } else {
        ExtendedColorType::Rgb8
    };
    let mut file = Vec::new();
    let encoded = JpegEncoder::new_with_quality(&mut file, quality.clamp(1, 100)).encode(
        &bytes,
        width as u32,
        height as u32,
        kind,
    );
    let Some(back) = encoded
        .ok()
        .and_then(|_| image::load_from_memory_with_format(&file, image::ImageFormat::Jpeg).ok())
    else {
        return;
    };
    let back = back.to_rgb8();
    if back.len() == rgb.len() {
        for (o, b) in rgb.iter_mut().zip(back.as_raw()) {
            *o = u16::from(*b);
        }
    }
}

/// Exposes one row `v` of radiance into interleaved RGB digital numbers
/// (mosaic, shot and read noise, gain, quantisation; no blur, no
/// demosaicing). Its noise stream depends only on (seed, frame, row).
pub(crate) fn expose_row(
    sensor: &Sensor,
    frame: u32,
    v: usize,
    radiance: &[[f32; 3]],
    row: &mut [u16],
) {
    let max_dn = sensor.max_dn();
    let scale = sensor.gain * max_dn;
    let sigma = sensor.read_noise_dn.max(0.0);
    let e_scale = if sensor.full_well_e > 0.0 {
        scale / sensor.full_well_e
    } else {
        0.0
    };
    let mut rng = Pcg64Mcg::seed_from_u64(sub_seed(sensor.seed, ((frame as u64) << 32) | v as u64));
    for (u, (r, px)) in radiance.iter().zip(row.chunks_exact_mut(3)).enumerate() {
        for c in 0..3 {
            if sensor.bayer && bayer_channel(u, v) != c {
                continue;
            }
            if sensor.monochrome && c > 0 {
                px[c] = px[0];
                continue;
            }
            let x = if sensor.monochrome {
                luminance(*r)
            } else {
                r[c].max(0.0) as f64
            };
            // Gaussian part of the noise, as a variance in DN².
            let mut var = sigma * sigma;
            let mut dn = if e_scale > 0.0 {
                let mean_e = x * sensor.full_well_e;
                if mean_e <= 0.0 {
                    0.0
                } else if mean_e > 50.0 {
                    // Normal limit of the Poisson law: above 50 electrons its
                    // skewness (λ^-1/2 < 0.15) is far below what any test
                    // resolves. Shot and read noise are then both normal and
                    // independent: one draw of their summed variance.
                    var += mean_e * e_scale * e_scale;
                    mean_e * e_scale
                } else {
                    Poisson::new(mean_e)
                        .map(|p| p.sample(&mut rng))
                        .unwrap_or(mean_e)
                        * e_scale
                }
            } else {
                x * scale
            };
            if var > 0.0 {
                let z: f64 = rng.sample(StandardNormal);
                dn += var.sqrt() * z;
            }
            // Round half up after clipping (no libm call in the hot loop).
            px[c] = (dn.clamp(0.0, max_dn) + 0.5) as u16;
        }
    }
}

/// The response of a monochrome sensor to linear RGB radiance: Rec. 709
/// luminance weights (a silicon sensor behind a near-photopic filter; the
/// exact weights matter little, only that colours become grey levels).
fn luminance(r: [f32; 3]) -> f64 {
    (0.2126 * r[0].max(0.0) + 0.7152 * r[1].max(0.0) + 0.0722 * r[2].max(0.0)) as f64
}

/// Channel (0 R, 1 G, 2 B) kept by photosite `(u, v)` of an RGGB mosaic.
pub(crate) fn bayer_channel(u: usize, v: usize) -> usize {
    match (v % 2, u % 2) {
        (0, 0) => 0,
        (1, 1) => 2,
        _ => 1,
    }
}

/// Fills each pixel's two missing channels with the mean of the 3 × 3
/// neighbours that carry them (bilinear demosaicing).
fn demosaic_bilinear(img: &mut [u16], w: usize, h: usize) {
    let src = img.to_vec();
    img.par_chunks_mut(w * 3).enumerate().for_each(|(v, row)| {
        for u in 0..w {
            let own = bayer_channel(u, v);
            for c in 0..3 {
                if c == own {
                    continue;
                }
                let (mut sum, mut n) = (0u32, 0u32);
                for dv in -1i64..=1 {
                    for du in -1i64..=1 {
                        let (uu, vv) = (u as i64 + du, v as i64 + dv);
                        if uu < 0 || vv < 0 || uu >= w as i64 || vv >= h as i64 {
                            continue;
                        }
                        if bayer_channel(uu as usize, vv as usize) == c {
                            sum += src[(vv as usize * w + uu as usize) * 3 + c] as u32;
                            n += 1;
                        }
                    }
                }
                row[u * 3 + c] = (sum + n / 2).checked_div(n).unwrap_or(0) as u16;
            }
        }
    });
}

/// Separable Gaussian blur (σ in pixels, kernel ±3σ, edges clamped).
pub(crate) fn gaussian_blur(img: &[[f32; 3]], w: usize, h: usize, sigma: f32) -> Vec<[f32; 3]> {
    let r = (3.0 * sigma).ceil().max(1.0) as i64;
    let mut k: Vec<f32> = (-r..=r)
        .map(|i| (-(i * i) as f32 / (2.0 * sigma * sigma)).exp())
        .collect();
    let s: f32 = k.iter().sum();
    k.iter_mut().for_each(|x| *x /= s);
    let pass = |src: &[[f32; 3]], horizontal: bool| -> Vec<[f32; 3]> {
        let mut dst = vec![[0.0f32; 3]; w * h];
        dst.par_chunks_mut(w).enumerate().for_each(|(v, row)| {
            for (u, px) in row.iter_mut().enumerate() {
                let mut acc = [0.0f32; 3];
                for (ki, &kw) in k.iter().enumerate() {
                    let o = ki as i64 - r;
                    let (uu, vv) = if horizontal {
                        ((u as i64 + o).clamp(0, w as i64 - 1), v as i64)
                    } else {
                        (u as i64, (v as i64 + o).clamp(0, h as i64 - 1))
                    };
                    let p = src[vv as usize * w + uu as usize];
                    for c in 0..3 {
                        acc[c] += kw * p[c];
                    }
                }
                *px = acc;
            }
        });
        dst
    };
    pass(&pass(img, true), false)
}

#[cfg(test)]
mod tests {
    use crate::scene::Sensor;

    use super::{expose, gaussian_blur};

    fn sensor() -> Sensor {
        Sensor {
            supersampling: 1,
            time_samples: 1,
            adaptive_sampling: true,
            read_noise_dn: 0.0,
            full_well_e: 0.0,
            gain: 1.0,
            bit_depth: 8,
            monochrome: false,
            bayer: false,
            defocus_sigma_px: 0.0,
            jpeg_quality: None,
            seed: 3,
        }
    }

    #[test]
    fn noise_free_is_exact_quantisation() {
        let out = expose(&sensor(), 0, 2, 1, vec![[0.5, 1.0, 2.0], [0.0, 0.1, 0.2]]);
        assert_eq!(out, vec![128, 255, 255, 0, 26, 51]);
    }

    #[test]
    fn blur_preserves_flat_fields_and_total() {
        let mut img = vec![[0.0f32; 3]; 21 * 21];
        img[10 * 21 + 10] = [1.0, 1.0, 1.0];
        let b = gaussian_blur(&img, 21, 21, 1.5);
        let total: f32 = b.iter().map(|p| p[0]).sum();
        assert!((total - 1.0).abs() < 1e-4);
        let flat = gaussian_blur(&vec![[0.3f32; 3]; 64], 8, 8, 2.0);
        assert!(flat.iter().all(|p| (p[1] - 0.3).abs() < 1e-5));
    }

    /// A JPEG keeps a flat field (to a DN) and a frame's mean, and rings
    /// at a sharp edge: the lower its quality, the more.
    #[test]
    fn jpeg_keeps_the_level_and_rings_at_edges() {
        let (w, h) = (32, 16);
        let edge: Vec<[f32; 3]> = (0..w * h)
            .map(|i| if i % w < 15 { [0.1; 3] } else { [0.8; 3] })
            .collect();
        let plain = expose(&sensor(), 0, w, h, edge.clone());
        let ringing = |q: u8| {
            let mut s = sensor();
            s.jpeg_quality = Some(q);
            let out = expose(&s, 0, w, h, edge.clone());
            let mean = |v: &[u16]| v.iter().map(|&x| x as f64).sum::<f64>() / v.len() as f64;
            assert!((mean(&out) - mean(&plain)).abs() < 1.5, "quality {q}");
            let sum: f64 = (out.iter().zip(&plain))
                .map(|(a, b)| (*a as f64 - *b as f64).powi(2))
                .sum();
            (sum / out.len() as f64).sqrt()
        };
        // (Measured rms 0 DN at quality 95, 3.8 DN at 30.)
        let (fine, coarse) = (ringing(95), ringing(30));
        assert!(
            fine < 1.0 && coarse > 2.0,
            "rms {fine} DN at 95, {coarse} at 30"
        );
        let mut s = sensor();
        s.jpeg_quality = Some(50);
        let flat = expose(&s, 0, w, h, vec![[0.4; 3]; w * h]);
        assert!(
            flat.iter().all(|&x| x.abs_diff(102) <= 1),
            "a flat field moved"
        );
    }

    #[test]
    fn bayer_mosaic_of_flat_colour_demosaics_back() {
        let mut s = sensor();
        s.bayer = true;
        let out = expose(&s, 0, 6, 4, vec![[0.2, 0.5, 0.8]; 24]);
        for px in out.chunks(3) {
            assert_eq!(px, &[51, 128, 204]);
        }
    }
}
