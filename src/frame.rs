//! Frames: one image plus its time, and their file formats.
//!
//! Takes rendered digital numbers or an image file (PNG, TIFF 8/16-bit,
//! BMP, JPEG; colour or grey), gives a [`Frame`] holding interleaved RGB
//! [`Samples`] at the file's bit depth (`u8` or `u16`: an 8-bit sequence
//! takes half the memory, and detection reads half the bytes). Grey images
//! are replicated to three channels; alpha is dropped. Pixel centres are at
//! integer `(u, v)`, `v` down.

use std::fmt;
use std::path::{Path, PathBuf};

use image::{DynamicImage, ImageBuffer, Rgb};

/// One image of a sequence.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// Index in the sequence.
    pub index: u32,
    /// Time of the frame, s (for rendered frames: the middle of the exposure).
    pub time_s: f64,
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// Interleaved RGB samples, row-major, `width × height × 3`.
    pub data: Samples,
}

/// A frame's samples at their bit depth.
#[derive(Debug, Clone, PartialEq)]
pub enum Samples {
    /// 8-bit samples, 0–255.
    Eight(Vec<u8>),
    /// 16-bit samples, 0–65535.
    Sixteen(Vec<u16>),
}

impl Samples {
    /// `u16` samples as `bit_depth` says: 8 keeps the low byte range
    /// (values above 255 saturate), anything else is stored as 16-bit.
    pub fn from_u16(bit_depth: u8, data: Vec<u16>) -> Samples {
        if bit_depth == 8 {
            Samples::Eight(data.into_iter().map(|x| x.min(255) as u8).collect())
        } else {
            Samples::Sixteen(data)
        }
    }

    /// 8 or 16.
    pub fn bit_depth(&self) -> u8 {
        match self {
            Samples::Eight(_) => 8,
            Samples::Sixteen(_) => 16,
        }
    }

    /// Number of samples (three per pixel).
    pub fn len(&self) -> usize {
        match self {
            Samples::Eight(d) => d.len(),
            Samples::Sixteen(d) => d.len(),
        }
    }

    /// Whether there are no samples.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Sample `i` (raw units).
    pub fn get(&self, i: usize) -> Option<u16> {
        match self {
            Samples::Eight(d) => d.get(i).map(|&x| x as u16),
            Samples::Sixteen(d) => d.get(i).copied(),
        }
    }

    /// Every sample widened to `u16` (raw units).
    pub fn to_u16(&self) -> Vec<u16> {
        match self {
            Samples::Eight(d) => d.iter().map(|&x| x as u16).collect(),
            Samples::Sixteen(d) => d.clone(),
        }
    }
}

/// What went wrong reading or writing a frame file.
#[derive(Debug)]
pub enum FrameErrorKind {
    /// Occurs when the file cannot be opened, read or written.
    Io(std::io::Error),
    /// Occurs when the file is not a decodable image (truncated, corrupt,
    /// unsupported format).
    Decode(String),
    /// Occurs when the image has zero width or height.
    Empty,
}

/// A frame file error: the path and what went wrong.
#[derive(Debug)]
pub struct FrameError {
    /// The file.
    pub path: PathBuf,
    /// The failure.
    pub kind: FrameErrorKind,
}

/// Saves an image built from a frame's buffer (`None`: the buffer did not
/// match the dimensions) as PNG.
fn write_png(img: Option<DynamicImage>, path: &Path) -> Result<(), FrameError> {
    let err = |kind| FrameError {
        path: path.to_path_buf(),
        kind,
    };
    let img = img.ok_or_else(|| {
        err(FrameErrorKind::Decode(
            "buffer size does not match dimensions".into(),
        ))
    })?;
    img.save_with_format(path, image::ImageFormat::Png)
        .map_err(|e| FrameError::of_image(path, e))
}

impl FrameError {
    /// The image crate's error `e` on the file `path`: its I/O errors as
    /// I/O, every other as a decoding failure.
    fn of_image(path: &Path, e: image::ImageError) -> FrameError {
        let kind = match e {
            image::ImageError::IoError(io) => FrameErrorKind::Io(io),
            other => FrameErrorKind::Decode(other.to_string()),
        };
        FrameError {
            path: path.to_path_buf(),
            kind,
        }
    }
}

impl fmt::Display for FrameError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let p = self.path.display();
        match &self.kind {
            FrameErrorKind::Io(e) => write!(f, "{p}: {e}"),
            FrameErrorKind::Decode(e) => write!(f, "{p}: not a readable image: {e}"),
            FrameErrorKind::Empty => write!(f, "{p}: image has no pixels"),
        }
    }
}

impl std::error::Error for FrameError {}

impl Frame {
    /// 8 or 16.
    pub fn bit_depth(&self) -> u8 {
        self.data.bit_depth()
    }

    /// Largest sample value, `2^bit_depth − 1`.
    pub(crate) fn max_value(&self) -> u16 {
        if self.bit_depth() == 16 {
            u16::MAX
        } else {
            255
        }
    }

    /// RGB at pixel `(u, v)` in raw units; `None` outside the frame (or if
    /// the samples are short of its size).
    pub fn rgb(&self, u: u32, v: u32) -> Option<[u16; 3]> {
        if u >= self.width || v >= self.height {
            return None;
        }
        let i = (v as usize * self.width as usize + u as usize) * 3;
        Some([
            self.data.get(i)?,
            self.data.get(i + 1)?,
            self.data.get(i + 2)?,
        ])
    }

    /// Writes the frame as PNG (8- or 16-bit RGB, as `bit_depth` says).
    ///
    /// # Errors
    /// [`FrameError`] if the file cannot be written.
    pub fn save_png(&self, path: &Path) -> Result<(), FrameError> {
        let img = match &self.data {
            Samples::Sixteen(d) => {
                ImageBuffer::<Rgb<u16>, _>::from_raw(self.width, self.height, d.clone())
                    .map(DynamicImage::ImageRgb16)
            }
            Samples::Eight(d) => {
                ImageBuffer::<Rgb<u8>, _>::from_raw(self.width, self.height, d.clone())
                    .map(DynamicImage::ImageRgb8)
            }
        };
        write_png(img, path)
    }

    /// Writes the frame as a grey PNG (8- or 16-bit) from its red channel:
    /// for frames whose three channels are equal (a monochrome sensor).
    ///
    /// # Errors
    /// [`FrameError`] if the file cannot be written.
    pub(crate) fn save_grey_png(&self, path: &Path) -> Result<(), FrameError> {
        let img = match &self.data {
            Samples::Sixteen(d) => ImageBuffer::<image::Luma<u16>, _>::from_raw(
                self.width,
                self.height,
                d.iter().step_by(3).copied().collect(),
            )
            .map(DynamicImage::ImageLuma16),
            Samples::Eight(d) => ImageBuffer::<image::Luma<u8>, _>::from_raw(
                self.width,
                self.height,
                d.iter().step_by(3).copied().collect(),
            )
            .map(DynamicImage::ImageLuma8),
        };
        write_png(img, path)
    }

    /// Reads an image file as frame `index` at time `time_s`.
    ///
    /// # Errors
    /// [`FrameError`] for unreadable, truncated or empty images.
    pub fn load(path: &Path, index: u32, time_s: f64) -> Result<Frame, FrameError> {
        Frame::load_into(path, index, time_s, Vec::new())
    }

    /// [`load`](Self::load) into `spare`, a buffer a frame no longer
    /// needed gave back: an 8-bit RGB image is decoded into it (its
    /// allocation kept when large enough), any other kind as `load` does.
    ///
    /// # Errors
    /// As [`load`](Self::load).
    pub fn load_into(
        path: &Path,
        index: u32,
        time_s: f64,
        mut spare: Vec<u8>,
    ) -> Result<Frame, FrameError> {
        use image::ImageDecoder;
        let err = |kind| FrameError {
            path: path.to_path_buf(),
            kind,
        };
        let decode = |e| FrameError::of_image(path, e);
        let decoder = image::ImageReader::open(path)
            .map_err(|e| err(FrameErrorKind::Io(e)))?
            .with_guessed_format()
            .map_err(|e| err(FrameErrorKind::Io(e)))?
            .into_decoder()
            .map_err(decode)?;
        let (width, height) = decoder.dimensions();
        if width == 0 || height == 0 {
            return Err(err(FrameErrorKind::Empty));
        }
        // (The image crate's own limit, as its `decode` applies it.)
        let limit = image::Limits::default().max_alloc.unwrap_or(u64::MAX);
        let total = decoder.total_bytes();
        if total > limit {
            return Err(err(FrameErrorKind::Decode(format!(
                "a {width} x {height} image needs {total} bytes, over the {limit}-byte limit"
            ))));
        }
        if decoder.color_type() != image::ColorType::Rgb8 {
            let img = DynamicImage::from_decoder(decoder).map_err(decode)?;
            return Ok(Frame::from_image_owned(img, index, time_s));
        }
        // (At most the limit: it fits a usize.)
        let bytes = total as usize;
        spare.resize(bytes, 0);
        decoder.read_image(&mut spare).map_err(decode)?;
        Ok(Frame {
            index,
            time_s,
            width,
            height,
            data: Samples::Eight(spare),
        })
    }

    /// [`from_image`](Self::from_image) taking the image: an RGB image's
    /// buffer becomes the frame's without a copy (reading a PNG costs its
    /// decode, nothing more).
    pub(crate) fn from_image_owned(img: DynamicImage, index: u32, time_s: f64) -> Frame {
        let (width, height) = (img.width(), img.height());
        let data = match img {
            DynamicImage::ImageRgb8(b) => Samples::Eight(b.into_raw()),
            DynamicImage::ImageRgb16(b) => Samples::Sixteen(b.into_raw()),
            other => return Frame::from_image(&other, index, time_s),
        };
        Frame {
            index,
            time_s,
            width,
            height,
            data,
        }
    }

    /// Converts a decoded image (any colour type) into a frame.
    pub fn from_image(img: &DynamicImage, index: u32, time_s: f64) -> Frame {
        let sixteen = matches!(
            img,
            DynamicImage::ImageLuma16(_)
                | DynamicImage::ImageLumaA16(_)
                | DynamicImage::ImageRgb16(_)
                | DynamicImage::ImageRgba16(_)
        );
        let (width, height) = (img.width(), img.height());
        let data = if sixteen {
            Samples::Sixteen(img.to_rgb16().into_raw())
        } else {
            Samples::Eight(img.to_rgb8().into_raw())
        };
        Frame {
            index,
            time_s,
            width,
            height,
            data,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::{Frame, Samples};

    fn frame(bits: u8) -> Frame {
        let max = if bits == 16 { 65535u32 } else { 255 };
        Frame {
            index: 0,
            time_s: 0.0,
            width: 5,
            height: 3,
            data: Samples::from_u16(
                bits,
                (0..45u32).map(|i| (i * 997 % (max + 1)) as u16).collect(),
            ),
        }
    }

    #[test]
    fn pixel_access_at_both_depths_and_outside() {
        for bits in [8, 16] {
            let f = frame(bits);
            let raw = f.data.to_u16();
            assert_eq!(f.bit_depth(), bits);
            assert_eq!(f.rgb(1, 2), Some([raw[33], raw[34], raw[35]]));
            assert_eq!(f.rgb(5, 0), None);
            assert_eq!(f.rgb(0, 3), None);
        }
    }

    #[test]
    fn png_round_trip_8_and_16_bit() {
        let dir = tempfile::tempdir().unwrap();
        for bits in [8, 16] {
            let f = frame(bits);
            let p = dir.path().join(format!("f{bits}.png"));
            f.save_png(&p).unwrap();
            let g = Frame::load(&p, 0, 0.0).unwrap();
            assert_eq!(g, f);
        }
    }

    #[test]
    fn truncated_file_is_an_error_not_a_panic() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("t.png");
        frame(8).save_png(&p).unwrap();
        let bytes = std::fs::read(&p).unwrap();
        std::fs::write(&p, &bytes[..bytes.len() / 2]).unwrap();
        let e = Frame::load(&p, 0, 0.0).unwrap_err();
        assert!(e.to_string().contains("t.png"), "{e}");
    }
}
