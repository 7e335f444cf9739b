//! Image formats a real camera writes: 8- and 16-bit TIFF and PNG, grey,
//! BMP and JPEG, all read into the same frame.

use spinbench::Frame;
use spinbench::measure::image::Image;
use spinbench::measure::sphere::{SphereOptions, detect};

/// A grey disk of radius 30 px at (71.3, 52.8) on a 150 × 110 image, value at 16 bits.
fn disk16() -> image::ImageBuffer<image::Luma<u16>, Vec<u16>> {
    image::ImageBuffer::from_fn(150, 110, |u, v| {
        let (x, y) = (u as f64 - 71.3, v as f64 - 52.8);
        let mut c = 0.0;
        for s in 0..16 {
            let (dx, dy) = ((s % 4) as f64 / 4.0 - 0.375, (s / 4) as f64 / 4.0 - 0.375);
            if (x + dx).powi(2) + (y + dy).powi(2) < 900.0 {
                c += 1.0 / 16.0;
            }
        }
        image::Luma([(5000.0 + 50000.0 * c) as u16])
    })
}

#[test]
fn every_format_reads_and_the_disk_is_found_where_drawn() {
    let d = tempfile::tempdir().unwrap();
    let g16 = disk16();
    let g8: image::GrayImage = image::ImageBuffer::from_fn(150, 110, |u, v| {
        image::Luma([(g16.get_pixel(u, v)[0] >> 8) as u8])
    });
    let rgb8 = image::DynamicImage::ImageLuma8(g8.clone()).to_rgb8();
    let rgb16 = image::DynamicImage::ImageLuma16(g16.clone()).to_rgb16();
    g16.save(d.path().join("g16.tif")).unwrap();
    g16.save(d.path().join("g16.png")).unwrap();
    rgb16.save(d.path().join("c16.tif")).unwrap();
    g8.save(d.path().join("g8.png")).unwrap();
    rgb8.save(d.path().join("c8.bmp")).unwrap();
    rgb8.save(d.path().join("c8.jpg")).unwrap();
    for (name, bits) in [
        ("g16.tif", 16),
        ("g16.png", 16),
        ("c16.tif", 16),
        ("g8.png", 8),
        ("c8.bmp", 8),
        ("c8.jpg", 8),
    ] {
        let f = Frame::load(&d.path().join(name), 0, 0.0).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(
            (f.width, f.height, f.bit_depth()),
            (150, 110, bits),
            "{name}"
        );
        let c = detect(&Image::new(&f), &SphereOptions::default())
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        // JPEG's lossy blocks cost a little precision.
        let tol = if name.ends_with("jpg") { 0.1 } else { 0.03 };
        assert!(
            (c[0].center.x - 71.3).abs() < tol && (c[0].center.y - 52.8).abs() < tol,
            "{name}: {:?}",
            c[0]
        );
        assert!((c[0].radius - 30.0).abs() < 2.0 * tol, "{name}: {:?}", c[0]);
    }
}

#[test]
fn zero_byte_and_misnamed_files_are_errors_naming_the_file() {
    let d = tempfile::tempdir().unwrap();
    let zero = d.path().join("zero.png");
    std::fs::write(&zero, b"").unwrap();
    let e = Frame::load(&zero, 0, 0.0).unwrap_err();
    assert!(e.to_string().contains("zero.png"), "{e}");
    // A PNG named .tif is read by its content.
    disk16().save(d.path().join("real.png")).unwrap();
    std::fs::rename(d.path().join("real.png"), d.path().join("named.tif")).unwrap();
    let f = Frame::load(&d.path().join("named.tif"), 0, 0.0).unwrap();
    assert_eq!(f.bit_depth(), 16);
    // Text named .png.
    let txt = d.path().join("text.png");
    std::fs::write(&txt, b"not an image at all").unwrap();
    assert!(
        Frame::load(&txt, 0, 0.0)
            .unwrap_err()
            .to_string()
            .contains("text.png")
    );
}

/// A PNG whose header claims more pixels than it may decode (100 000 ×
/// 100 000 RGB, 30 GB, more than this machine holds; the file a few bytes
/// long) is an error naming the file, not an allocation that aborts: read
/// in place and into a buffer given back.
#[test]
fn a_png_claiming_gigabytes_is_an_error() {
    fn crc32(bytes: &[u8]) -> u32 {
        let mut c = !0u32;
        for &b in bytes {
            c ^= u32::from(b);
            for _ in 0..8 {
                c = if c & 1 != 0 {
                    0xEDB8_8320 ^ (c >> 1)
                } else {
                    c >> 1
                };
            }
        }
        !c
    }
    let mut ihdr = b"IHDR".to_vec();
    ihdr.extend(100_000u32.to_be_bytes());
    ihdr.extend(100_000u32.to_be_bytes());
    ihdr.extend([8, 2, 0, 0, 0]); // 8-bit RGB, deflate, no filter, no interlace
    let mut png = b"\x89PNG\r\n\x1a\n".to_vec();
    png.extend(13u32.to_be_bytes());
    png.extend(&ihdr);
    png.extend(crc32(&ihdr).to_be_bytes());
    // A few bytes of image data (an empty zlib stream), then the end.
    for (kind, data) in [
        (
            &b"IDAT"[..],
            &[0x78u8, 0x9c, 0x03, 0x00, 0x00, 0x00, 0x00, 0x01][..],
        ),
        (b"IEND", &[]),
    ] {
        let chunk = [kind, data].concat();
        png.extend((data.len() as u32).to_be_bytes());
        png.extend(&chunk);
        png.extend(crc32(&chunk).to_be_bytes());
    }
    let d = tempfile::tempdir().unwrap();
    let path = d.path().join("huge.png");
    std::fs::write(&path, &png).unwrap();
    let e = Frame::load(&path, 0, 0.0).unwrap_err();
    assert!(e.to_string().contains("huge.png"), "{e}");
    let e = Frame::load_into(&path, 0, 0.0, vec![0; 64]).unwrap_err();
    assert!(e.to_string().contains("huge.png"), "{e}");
}
