//! Frame sequences from files: a folder or a list of image paths, a TIFF
//! stack, or a Photron camera file.
//!
//! Takes the paths a user gives, gives the ordered list of image files to
//! read one at a time (so only the current frame is in memory). A folder is
//! read in natural sort order (`frame_2` before `frame_10`); files that are
//! not images by extension (a camera's `.cih` metadata, `.txt`, `.csv`) are
//! skipped. Explicit file paths are kept in the order given.

use std::cmp::Ordering;
use std::fmt;
use std::path::{Path, PathBuf};

mod ahead;
pub mod photron;
mod plan;
mod recording;
mod stack;
mod times;
pub mod video;
pub use plan::{Plan, PlanIter};
pub use recording::{Frames, Recording, RecordingError};
pub use stack::TiffStack;
pub use times::{Clash, Planned, Timing, number_by_time, plan_frames, plan_stack};

/// A path's file name as text (empty for a path without one).
pub fn file_name(p: &Path) -> String {
    p.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default()
}

/// Image file extensions read as frames (case-insensitive).
pub(crate) const IMAGE_EXTENSIONS: [&str; 6] = ["png", "tif", "tiff", "bmp", "jpg", "jpeg"];

/// Why a sequence could not be listed.
#[derive(Debug)]
pub enum InputError {
    /// Occurs when a given path does not exist or cannot be read.
    Io {
        /// The path.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// Occurs when a folder holds no image files.
    EmptyFolder(PathBuf),
    /// Occurs when no path was given at all.
    NoInput,
}

impl fmt::Display for InputError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            InputError::Io { path, source } => write!(f, "{}: {source}", path.display()),
            InputError::EmptyFolder(p) => write!(
                f,
                "{}: no image files (looked for {})",
                p.display(),
                IMAGE_EXTENSIONS.join(", ")
            ),
            InputError::NoInput => write!(f, "no frames given"),
        }
    }
}

impl std::error::Error for InputError {}

/// Whether `path` has an image extension.
pub(crate) fn is_image(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .map(|e| IMAGE_EXTENSIONS.iter().any(|x| x.eq_ignore_ascii_case(e)))
        .unwrap_or(false)
}

/// Natural order of two strings, ignoring ASCII case: runs of digits
/// compare as numbers (`IMG9.JPG` before `img10.jpg`); names equal but for
/// case are ordered by their bytes.
pub(crate) fn natural_cmp(a: &str, b: &str) -> Ordering {
    natural_cmp_folded(&a.to_ascii_lowercase(), &b.to_ascii_lowercase()).then_with(|| a.cmp(b))
}

fn natural_cmp_folded(a: &str, b: &str) -> Ordering {
    let (mut x, mut y) = (a.as_bytes(), b.as_bytes());
    loop {
        match (x.first(), y.first()) {
            (None, None) => return Ordering::Equal,
            (None, _) => return Ordering::Less,
            (_, None) => return Ordering::Greater,
            (Some(c), Some(d)) if c.is_ascii_digit() && d.is_ascii_digit() => {
                let lx = x.iter().take_while(|c| c.is_ascii_digit()).count();
                let ly = y.iter().take_while(|c| c.is_ascii_digit()).count();
                let (nx, ny) = (&x[..lx], &y[..ly]);
                // Compare without leading zeros by length, then digits, then zeros.
                let tx = nx.iter().skip_while(|&&c| c == b'0').count();
                let ty = ny.iter().skip_while(|&&c| c == b'0').count();
                let o = tx
                    .cmp(&ty)
                    .then_with(|| nx[lx - tx..].cmp(&ny[ly - ty..]))
                    .then_with(|| lx.cmp(&ly));
                if o != Ordering::Equal {
                    return o;
                }
                x = &x[lx..];
                y = &y[ly..];
            }
            (Some(c), Some(d)) => {
                if c != d {
                    return c.cmp(d);
                }
                x = &x[1..];
                y = &y[1..];
            }
        }
    }
}

/// The frame number in a file name: its stem's last run of digits
/// (`img0010.png` is 10, `cam1_000123.tif` is 123), if it has one that fits
/// 64 bits.
pub(crate) fn frame_number(path: &Path) -> Option<u64> {
    let stem = path.file_stem()?.to_str()?;
    let end = stem.rfind(|c: char| c.is_ascii_digit())? + 1;
    let start = stem[..end]
        .rfind(|c: char| !c.is_ascii_digit())
        .map_or(0, |i| i + 1);
    stem[start..end].parse().ok()
}

/// Files of the given folders that are not read as frames (not images by
/// extension), for telling the user.
pub fn skipped_files(paths: &[PathBuf]) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for p in paths.iter().filter(|p| p.is_dir()) {
        if let Ok(rd) = std::fs::read_dir(p) {
            let mut v: Vec<PathBuf> = rd
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|f| f.is_file() && !is_image(f))
                .collect();
            v.sort_by(|a, b| natural_cmp(&a.to_string_lossy(), &b.to_string_lossy()));
            out.extend(v);
        }
    }
    out
}

/// The image files of a sequence given as folders and/or files.
///
/// # Errors
/// [`InputError`] for a missing path, an unreadable or image-less folder, or
/// no paths.
pub fn list_frames(paths: &[PathBuf]) -> Result<Vec<PathBuf>, InputError> {
    if paths.is_empty() {
        return Err(InputError::NoInput);
    }
    let mut out = Vec::new();
    for p in paths {
        let meta = std::fs::metadata(p).map_err(|source| InputError::Io {
            path: p.clone(),
            source,
        })?;
        if meta.is_dir() {
            let mut files: Vec<PathBuf> = std::fs::read_dir(p)
                .map_err(|source| InputError::Io {
                    path: p.clone(),
                    source,
                })?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|f| f.is_file() && is_image(f))
                .collect();
            if files.is_empty() {
                return Err(InputError::EmptyFolder(p.clone()));
            }
            files.sort_by(|a, b| natural_cmp(&a.to_string_lossy(), &b.to_string_lossy()));
            out.extend(files);
        } else {
            out.push(p.clone());
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use super::{InputError, frame_number, list_frames, natural_cmp};

    #[test]
    fn natural_order_ignores_case_and_names_give_frame_numbers() {
        let mut v = vec!["img10.jpg", "IMG9.JPG", "img0.jpg"];
        v.sort_by(|a, b| natural_cmp(a, b));
        assert_eq!(v, vec!["img0.jpg", "IMG9.JPG", "img10.jpg"]);
        assert_eq!(frame_number(Path::new("a/img0010.png")), Some(10));
        assert_eq!(frame_number(Path::new("cam1_000123.tif")), Some(123));
        assert_eq!(
            frame_number(Path::new("686338211101.png")),
            Some(686338211101)
        );
        assert_eq!(frame_number(Path::new("still.png")), None);
    }

    #[test]
    fn natural_order_compares_numbers() {
        let mut v = vec!["f10.png", "f2.png", "f1.png", "f02.png", "g1.png"];
        v.sort_by(|a, b| natural_cmp(a, b));
        assert_eq!(v, vec!["f1.png", "f2.png", "f02.png", "f10.png", "g1.png"]);
    }

    #[test]
    fn folders_skip_non_images_and_empty_ones_are_errors() {
        let d = tempfile::tempdir().unwrap();
        for n in ["b_10.png", "b_9.TIF", "notes.txt", "cam.cih"] {
            std::fs::write(d.path().join(n), b"x").unwrap();
        }
        let l = list_frames(&[d.path().to_path_buf()]).unwrap();
        let names: Vec<_> = l
            .iter()
            .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
            .collect();
        assert_eq!(names, vec!["b_9.TIF", "b_10.png"]);
        let e = tempfile::tempdir().unwrap();
        assert!(matches!(
            list_frames(&[e.path().to_path_buf()]),
            Err(InputError::EmptyFolder(_))
        ));
        assert!(matches!(
            list_frames(&[e.path().join("missing")]),
            Err(InputError::Io { .. })
        ));
    }
}
