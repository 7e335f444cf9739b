//! Multi-page TIFF stacks (how Fiji, ImageJ and many camera tools save a
//! sequence): read page by page, one page in memory at a time.

use std::fs::File;
use std::io::BufReader;
use std::path::{Path, PathBuf};

use tiff::ColorType;
use tiff::decoder::{Decoder, DecodingResult};

use crate::frame::{Frame, FrameError, FrameErrorKind, Samples};

/// A TIFF file's pages as frames, in file order.
pub struct TiffStack {
    path: PathBuf,
    decoder: Decoder<BufReader<File>>,
    /// The page the decoder stands on (its image is not read yet), or
    /// `None` once the last page was read.
    page: Option<u32>,
    /// A broken directory chain found after the page last read: reported
    /// by the next read, so that page is not lost.
    broken: Option<FrameError>,
}

fn error(path: &Path, e: impl std::fmt::Display) -> FrameError {
    FrameError {
        path: path.to_path_buf(),
        kind: FrameErrorKind::Decode(e.to_string()),
    }
}

impl TiffStack {
    /// Opens a TIFF file at its first page.
    ///
    /// # Errors
    /// [`FrameError`] when the file cannot be opened or is not a TIFF.
    pub fn open(path: &Path) -> Result<TiffStack, FrameError> {
        let file = File::open(path).map_err(|e| FrameError {
            path: path.to_path_buf(),
            kind: FrameErrorKind::Io(e),
        })?;
        let decoder = Decoder::new(BufReader::new(file)).map_err(|e| error(path, e))?;
        Ok(TiffStack {
            path: path.to_path_buf(),
            decoder,
            page: Some(0),
            broken: None,
        })
    }

    /// The number of pages, counted from the page directories alone (no
    /// pixel data is read).
    ///
    /// # Errors
    /// [`FrameError`] for an unreadable file or a broken directory chain.
    pub fn count_pages(path: &Path) -> Result<u32, FrameError> {
        let mut s = TiffStack::open(path)?;
        let mut n = 1;
        while s.decoder.more_images() {
            s.decoder.next_image().map_err(|e| error(path, e))?;
            n += 1;
        }
        Ok(n)
    }

    /// The page the next [`next_frame`](Self::next_frame) reads (`None`
    /// after the last, or when it will report a broken stack).
    pub fn next_page(&self) -> Option<u32> {
        self.page
    }

    /// Reads the next page as frame `index` at `time_s`; `None` after the
    /// last page.
    ///
    /// # Errors
    /// [`FrameError`] for a truncated or undecodable page, or a sample
    /// layout spinbench does not read (not grey or RGB, 8 or 16 bits).
    pub fn next_frame(&mut self, index: u32, time_s: f64) -> Option<Result<Frame, FrameError>> {
        if let Some(e) = self.broken.take() {
            return Some(Err(e));
        }
        let page = self.page?;
        let frame = self.read_page(index, time_s);
        self.page = None;
        if self.decoder.more_images() {
            match self.decoder.next_image() {
                Ok(()) => self.page = Some(page + 1),
                Err(e) => self.broken = Some(error(&self.path, e)),
            }
        }
        Some(frame)
    }

    fn read_page(&mut self, index: u32, time_s: f64) -> Result<Frame, FrameError> {
        let path = self.path.clone();
        let (width, height) = self.decoder.dimensions().map_err(|e| error(&path, e))?;
        if width == 0 || height == 0 {
            return Err(FrameError {
                path,
                kind: FrameErrorKind::Empty,
            });
        }
        let channels = match self.decoder.colortype().map_err(|e| error(&path, e))? {
            ColorType::Gray(8 | 16) => 1,
            ColorType::GrayA(8 | 16) => 2,
            ColorType::RGB(8 | 16) => 3,
            ColorType::RGBA(8 | 16) => 4,
            other => {
                return Err(error(
                    &path,
                    format!(
                        "TIFF page with {other:?} samples (grey or RGB, 8 or 16 bits, are read)"
                    ),
                ));
            }
        };
        let n = width as usize * height as usize;
        let data = match self.decoder.read_image().map_err(|e| error(&path, e))? {
            DecodingResult::U8(v) => {
                Samples::Eight(to_rgb(&v, channels, n).ok_or_else(|| short(&path))?)
            }
            DecodingResult::U16(v) => {
                Samples::Sixteen(to_rgb(&v, channels, n).ok_or_else(|| short(&path))?)
            }
            _ => return Err(error(&path, "TIFF page with non-integer samples")),
        };
        Ok(Frame {
            index,
            time_s,
            width,
            height,
            data,
        })
    }
}

fn short(path: &Path) -> FrameError {
    error(path, "TIFF page holds fewer samples than its size needs")
}

/// Interleaved RGB from `channels` samples per pixel (grey is repeated,
/// alpha dropped); `None` if `v` is shorter than `n` pixels.
fn to_rgb<T: Copy>(v: &[T], channels: usize, n: usize) -> Option<Vec<T>> {
    if v.len() < n * channels {
        return None;
    }
    let mut out = Vec::with_capacity(3 * n);
    for p in v.chunks_exact(channels).take(n) {
        match channels {
            1 | 2 => out.extend_from_slice(&[p[0], p[0], p[0]]),
            _ => out.extend_from_slice(&p[..3]),
        }
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use std::fs::File;

    use tiff::encoder::{TiffEncoder, colortype};

    use super::TiffStack;

    #[test]
    fn pages_read_in_order_with_their_own_samples() {
        let dir = std::env::temp_dir().join(format!("spinbench-stack-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("stack.tif");
        {
            let mut enc = TiffEncoder::new(File::create(&path).unwrap()).unwrap();
            for k in 0..3u16 {
                let data: Vec<u16> = (0..4 * 3).map(|i| 1000 * k + i).collect();
                enc.write_image::<colortype::Gray16>(4, 3, &data).unwrap();
            }
        }
        assert_eq!(TiffStack::count_pages(&path).unwrap(), 3);
        let mut s = TiffStack::open(&path).unwrap();
        for k in 0..3u32 {
            let f = s.next_frame(k, k as f64).unwrap().unwrap();
            assert_eq!((f.width, f.height, f.index), (4, 3, k));
            assert_eq!(f.rgb(1, 0), Some([1000 * k as u16 + 1; 3]));
        }
        assert!(s.next_frame(3, 3.0).is_none());
        // A truncated stack is an error, not a panic.
        let bytes = std::fs::read(&path).unwrap();
        std::fs::write(&path, &bytes[..bytes.len() / 2]).unwrap();
        let mut failed = TiffStack::count_pages(&path).is_err();
        match TiffStack::open(&path) {
            Ok(mut s) => {
                for k in 0..3 {
                    match s.next_frame(k, 0.0) {
                        Some(Err(_)) => failed = true,
                        None => break,
                        Some(Ok(_)) => {}
                    }
                }
            }
            Err(_) => failed = true,
        }
        assert!(failed);
        std::fs::remove_dir_all(&dir).ok();
    }
}
