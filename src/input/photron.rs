//! Photron camera files: a header (`.cihx`, XML after a binary preamble;
//! or `.cih`, `Key : Value` lines) beside the frames in a `.mraw` file,
//! monochrome, 8, 12 (packed: two pixels in three bytes, big-endian
//! nibbles) or 16 bits (little-endian) per pixel, frame after frame with no
//! gaps. Read one frame at a time by seeking (flat memory whatever the
//! recording's length). Colour `.mraw` files are refused: no public sample
//! to test a reader against.

use std::fs::File;
use std::io::{Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

use crate::frame::{Frame, FrameError, FrameErrorKind, Samples};

/// What a Photron header says of its recording.
#[derive(Debug, Clone, PartialEq)]
pub struct PhotronHeader {
    /// Frame width, pixels.
    pub width: u32,
    /// Frame height, pixels.
    pub height: u32,
    /// Frames saved in the `.mraw`.
    pub frames: u32,
    /// Bits per stored pixel: 8, 12 (packed) or 16.
    pub bits: u8,
    /// Bits the sensor delivers (12 for most), in the low bits.
    pub effective_bits: u8,
    /// Record rate, frames per second.
    pub fps: f64,
    /// The camera's number of the first saved frame, counted from the
    /// trigger (negative for frames before it).
    pub start_frame: i64,
    /// The camera's name, as the header gives it.
    pub camera: String,
}

/// An open Photron recording: its header and its `.mraw` file.
#[derive(Debug)]
pub struct PhotronFile {
    /// The header.
    pub header: PhotronHeader,
    mraw: PathBuf,
    file: File,
}

/// Whether `p` names a Photron header (`.cih`, `.cihx`) or frames file
/// (`.mraw`).
pub fn is_photron(p: &Path) -> bool {
    p.extension().and_then(|e| e.to_str()).is_some_and(|e| {
        ["cih", "cihx", "mraw"]
            .iter()
            .any(|x| x.eq_ignore_ascii_case(e))
    })
}

fn err(path: &Path, what: impl Into<String>) -> FrameError {
    FrameError {
        path: path.to_path_buf(),
        kind: FrameErrorKind::Decode(what.into()),
    }
}

impl PhotronFile {
    /// Opens the recording named by its header or its `.mraw` (the other
    /// file beside it, same stem).
    ///
    /// # Errors
    /// A [`FrameError`] for a missing or unreadable file, a header without
    /// the size, depth, frame count or rate, a colour recording, or a
    /// `.mraw` shorter than the header says.
    pub fn open(path: &Path) -> Result<PhotronFile, FrameError> {
        let (header_path, mraw) = Self::paths(path)?;
        let bytes = std::fs::read(&header_path).map_err(|e| FrameError {
            path: header_path.clone(),
            kind: FrameErrorKind::Io(e),
        })?;
        let header = parse_header(&bytes).map_err(|e| err(&header_path, e))?;
        let file = File::open(&mraw).map_err(|e| FrameError {
            path: mraw.clone(),
            kind: FrameErrorKind::Io(e),
        })?;
        let have = file.metadata().map(|m| m.len()).unwrap_or(0);
        let need = header.frame_bytes() * u64::from(header.frames);
        if have < need {
            return Err(err(
                &mraw,
                format!(
                    "{have} bytes, but the header's {} frames of {}x{} at {} bits need {need}",
                    header.frames, header.width, header.height, header.bits
                ),
            ));
        }
        Ok(PhotronFile { header, mraw, file })
    }

    /// The header and `.mraw` paths of a recording named by either.
    fn paths(path: &Path) -> Result<(PathBuf, PathBuf), FrameError> {
        let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("");
        if ext.eq_ignore_ascii_case("mraw") {
            for h in ["cihx", "cih", "CIHX", "CIH"] {
                let p = path.with_extension(h);
                if p.is_file() {
                    return Ok((p, path.to_path_buf()));
                }
            }
            return Err(err(path, "no .cihx or .cih header beside it"));
        }
        let m = ["mraw", "MRAW"]
            .iter()
            .map(|e| path.with_extension(e))
            .find(|p| p.is_file())
            .unwrap_or_else(|| path.with_extension("mraw"));
        Ok((path.to_path_buf(), m))
    }

    /// Frame `k` of the file (0 = the first saved), as frame `index` at
    /// `time_s`: grey samples in RGB, 16-bit unless the file is 8-bit.
    ///
    /// # Errors
    /// A [`FrameError`] past the last frame or when the read fails.
    pub fn frame(&mut self, k: u32, index: u32, time_s: f64) -> Result<Frame, FrameError> {
        let h = &self.header;
        if k >= h.frames {
            return Err(err(
                &self.mraw,
                format!("frame {k} is past the {} saved", h.frames),
            ));
        }
        let n = h.frame_bytes() as usize;
        let mut raw = vec![0u8; n];
        let io = |e| FrameError {
            path: self.mraw.clone(),
            kind: FrameErrorKind::Io(e),
        };
        self.file
            .seek(SeekFrom::Start(u64::from(k) * n as u64))
            .map_err(io)?;
        self.file.read_exact(&mut raw).map_err(io)?;
        let pixels = (h.width * h.height) as usize;
        let data = match h.bits {
            8 => Samples::Eight(raw.iter().flat_map(|&x| [x; 3]).collect()),
            12 => Samples::Sixteen(
                unpack12(&raw, pixels)
                    .into_iter()
                    .flat_map(|x| [x; 3])
                    .collect(),
            ),
            _ => Samples::Sixteen(
                raw.chunks_exact(2)
                    .map(|b| u16::from_le_bytes([b[0], b[1]]))
                    .flat_map(|x| [x; 3])
                    .collect(),
            ),
        };
        Ok(Frame {
            index,
            time_s,
            width: h.width,
            height: h.height,
            data,
        })
    }
}

impl PhotronHeader {
    /// Bytes of one frame in the `.mraw`.
    pub fn frame_bytes(&self) -> u64 {
        u64::from(self.width) * u64::from(self.height) * u64::from(self.bits) / 8
    }
}

/// 12-bit packed pixels: each three bytes `a b c` hold `a b>>4` and
/// `b&15 c` (high nibbles first).
fn unpack12(raw: &[u8], pixels: usize) -> Vec<u16> {
    let mut out = Vec::with_capacity(pixels);
    for t in raw.chunks_exact(3) {
        let (a, b, c) = (u16::from(t[0]), u16::from(t[1]), u16::from(t[2]));
        out.push((a << 4) | (b >> 4));
        out.push(((b & 0x0F) << 8) | c);
    }
    out.truncate(pixels);
    out
}

/// The header of a `.cihx` (XML after a preamble) or `.cih` (lines of
/// `Key : Value`).
fn parse_header(bytes: &[u8]) -> Result<PhotronHeader, String> {
    let text = String::from_utf8_lossy(bytes);
    match text.find("<cih>") {
        Some(at) => parse_cihx(&text[at..]),
        None => parse_cih(&text),
    }
}

fn parse_cihx(xml: &str) -> Result<PhotronHeader, String> {
    // The XML ends at </cih>; what follows (if anything) is not XML.
    let end = xml.find("</cih>").map_or(xml.len(), |i| i + "</cih>".len());
    let doc = roxmltree::Document::parse(&xml[..end]).map_err(|e| format!("header XML: {e}"))?;
    let at = |path: &[&str]| -> Option<String> {
        let mut node = doc.root_element();
        for name in path {
            node = node.children().find(|c| c.has_tag_name(*name))?;
        }
        node.text().map(|t| t.trim().to_string())
    };
    let need = |path: &[&str]| at(path).ok_or_else(|| format!("header has no {}", path.join("/")));
    let num = |path: &[&str]| -> Result<f64, String> {
        need(path)?
            .parse::<f64>()
            .map_err(|_| format!("header's {} is not a number", path.join("/")))
    };
    let color = at(&["imageDataInfo", "colorInfo", "type"]).unwrap_or_default();
    let bits = num(&["imageDataInfo", "colorInfo", "bit"])?;
    header_of(
        (
            num(&["imageDataInfo", "resolution", "width"])?,
            num(&["imageDataInfo", "resolution", "height"])?,
        ),
        num(&["frameInfo", "totalFrame"])?,
        (
            bits,
            at(&["imageDataInfo", "effectiveBit", "depth"]).and_then(|x| x.parse().ok()),
        ),
        num(&["recordInfo", "recordRate"])?,
        num(&["frameInfo", "startFrame"]).unwrap_or(0.0),
        // "Raw" is the mono sensor's data; a colour camera says so.
        !(color.eq_ignore_ascii_case("raw") || color.eq_ignore_ascii_case("mono")),
        at(&["deviceInfo", "deviceName"]).unwrap_or_default(),
    )
}

fn parse_cih(text: &str) -> Result<PhotronHeader, String> {
    let get = |key: &str| {
        text.lines().find_map(|l| {
            let (k, v) = l.split_once(':')?;
            (k.trim() == key).then(|| v.trim().to_string())
        })
    };
    let num = |key: &str| -> Result<f64, String> {
        get(key)
            .ok_or_else(|| format!("header has no '{key}'"))?
            .parse::<f64>()
            .map_err(|_| format!("header's '{key}' is not a number"))
    };
    let color = get("Color Type").unwrap_or_default();
    header_of(
        (num("Image Width")?, num("Image Height")?),
        num("Total Frame")?,
        (
            num("Color Bit")?,
            get("EffectiveBit Depth").and_then(|x| x.parse().ok()),
        ),
        num("Record Rate(fps)")?,
        num("Start Frame").unwrap_or(0.0),
        !color.eq_ignore_ascii_case("mono"),
        get("Camera Type").unwrap_or_default(),
    )
}

/// The header from its values, checked.
fn header_of(
    (width, height): (f64, f64),
    frames: f64,
    (bits, effective): (f64, Option<f64>),
    fps: f64,
    start_frame: f64,
    colour: bool,
    camera: String,
) -> Result<PhotronHeader, String> {
    if colour {
        return Err(
            "a colour Photron recording: not read yet (no public sample to test against); export it as TIFF"
                .into(),
        );
    }
    if !(width >= 1.0 && height >= 1.0 && width * height < 1e9) {
        return Err(format!("header's size {width}x{height} is not an image's"));
    }
    if ![8.0, 12.0, 16.0].contains(&bits) {
        return Err(format!(
            "{bits}-bit frames: only 8, 12 (packed) and 16 bits are read"
        ));
    }
    if !(fps.is_finite() && fps > 0.0) {
        return Err(format!("header's record rate {fps} is not a rate"));
    }
    if !(frames >= 1.0 && frames <= f64::from(u32::MAX)) {
        return Err(format!("header's frame count {frames} is not a count"));
    }
    Ok(PhotronHeader {
        width: width as u32,
        height: height as u32,
        frames: frames as u32,
        bits: bits as u8,
        effective_bits: effective.unwrap_or(bits).clamp(1.0, bits) as u8,
        fps,
        start_frame: start_frame as i64,
        camera,
    })
}

#[cfg(test)]
mod tests {
    use super::{parse_header, unpack12};

    #[test]
    fn twelve_bit_pixels_unpack_high_nibbles_first() {
        // 0xABC and 0xDEF packed as AB CD EF.
        assert_eq!(unpack12(&[0xAB, 0xCD, 0xEF], 2), vec![0xABC, 0xDEF]);
    }

    #[test]
    fn cih_text_headers_parse_and_colour_is_refused() {
        let cih = "#Camera Information Header\nRecord Rate(fps) : 60000\nTotal Frame : 12\n\
                   Start Frame : -100\nImage Width : 896\nImage Height : 368\nColor Type : Mono\n\
                   Color Bit : 16\nEffectiveBit Depth : 12\nCamera Type : FASTCAM SA-Z\n";
        let h = parse_header(cih.as_bytes()).unwrap();
        assert_eq!(
            (h.width, h.height, h.frames, h.bits, h.effective_bits),
            (896, 368, 12, 16, 12)
        );
        assert_eq!((h.fps, h.start_frame), (60000.0, -100));
        let colour = cih.replace("Mono", "Color");
        assert!(
            parse_header(colour.as_bytes())
                .unwrap_err()
                .contains("colour")
        );
        let no_rate = cih.replace("Record Rate(fps) : 60000\n", "");
        assert!(
            parse_header(no_rate.as_bytes())
                .unwrap_err()
                .contains("Record Rate")
        );
    }
}
