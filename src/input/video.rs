//! Video files (MP4, AVI, MOV, MKV, ...) through the `ffmpeg` and
//! `ffprobe` programs, found on `PATH` as imageio-ffmpeg finds them: the
//! frames' times from the container's presentation timestamps (not an
//! assumed rate), and the frames decoded in order, one at a time, as 8-bit
//! RGB through a pipe (flat memory whatever the video's length).

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdout, Command, Stdio};

use crate::frame::{Frame, FrameError, FrameErrorKind, Samples};

/// Video file extensions read through ffmpeg (case-insensitive).
pub const VIDEO_EXTENSIONS: [&str; 7] = ["mp4", "m4v", "mov", "avi", "mkv", "webm", "mpg"];

/// Whether `p` names a video file by its extension.
pub fn is_video(p: &Path) -> bool {
    p.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| VIDEO_EXTENSIONS.iter().any(|x| x.eq_ignore_ascii_case(e)))
}

fn err(path: &Path, what: impl Into<String>) -> FrameError {
    FrameError {
        path: path.to_path_buf(),
        kind: FrameErrorKind::Decode(what.into()),
    }
}

/// Runs `program` (ffmpeg or ffprobe), or says how to install it.
fn tool(program: &str, path: &Path) -> Result<Command, FrameError> {
    let found = std::env::var_os("PATH")
        .map(|p| std::env::split_paths(&p).any(|d| d.join(program).is_file()))
        .unwrap_or(false);
    if !found {
        return Err(err(
            path,
            format!(
                "reading video needs the {program} program, not found on PATH (Debian/Ubuntu: apt install ffmpeg; macOS: brew install ffmpeg); or export the frames as images"
            ),
        ));
    }
    Ok(Command::new(program))
}

/// What ffprobe says of a video's first video stream.
#[derive(Debug, Clone, PartialEq)]
pub struct VideoInfo {
    /// Frame width, pixels.
    pub width: u32,
    /// Frame height, pixels.
    pub height: u32,
    /// Each frame's presentation time, s from the first, in order.
    pub times_s: Vec<f64>,
}

/// ffprobe's answer about `path`'s first video stream.
fn ffprobe(path: &Path, args: &[&str]) -> Result<String, FrameError> {
    let out = tool("ffprobe", path)?
        .args(["-v", "error", "-select_streams", "v:0"])
        .args(args)
        .arg(path)
        .output()
        .map_err(|e| FrameError {
            path: path.to_path_buf(),
            kind: FrameErrorKind::Io(e),
        })?;
    if !out.status.success() {
        let why = String::from_utf8_lossy(&out.stderr);
        return Err(err(path, format!("ffprobe: {}", why.trim())));
    }
    Ok(String::from_utf8_lossy(&out.stdout).into_owned())
}

/// The frame size of `path`'s first video stream.
fn size(path: &Path) -> Result<(u32, u32), FrameError> {
    let size = ffprobe(
        path,
        &["-show_entries", "stream=width,height", "-of", "csv=p=0"],
    )?;
    let dims: Vec<u32> = (size.lines().next().unwrap_or("").split(','))
        .filter_map(|x| x.trim().parse().ok())
        .collect();
    match dims[..] {
        [w, h] if w > 0 && h > 0 => Ok((w, h)),
        _ => Err(err(path, "no video stream")),
    }
}

impl VideoInfo {
    /// Probes `path`: its size and every frame's presentation time (from
    /// the packets, sorted: decode order is not presentation order).
    ///
    /// # Errors
    /// A [`FrameError`] when ffprobe is absent or fails, or the file has no
    /// video stream or no timestamps.
    pub fn probe(path: &Path) -> Result<VideoInfo, FrameError> {
        let (width, height) = size(path)?;
        let packets = ffprobe(
            path,
            &["-show_entries", "packet=pts_time", "-of", "csv=p=0"],
        )?;
        let mut times: Vec<f64> = (packets.lines())
            .filter_map(|l| l.trim().trim_end_matches(',').parse::<f64>().ok())
            .filter(|t| t.is_finite())
            .collect();
        if times.is_empty() {
            return Err(err(path, "no frame timestamps in the video stream"));
        }
        times.sort_by(f64::total_cmp);
        let t0 = times[0];
        Ok(VideoInfo {
            width,
            height,
            times_s: times.iter().map(|t| t - t0).collect(),
        })
    }

    /// A note when the frames are not evenly spaced (variable frame rate):
    /// their intervals' range against the median, or `None` when every
    /// interval is within 1 % of it.
    pub fn variable_rate(&self) -> Option<String> {
        let dt: Vec<f64> = self.times_s.windows(2).map(|w| w[1] - w[0]).collect();
        let med = crate::stats::median(&dt)?;
        let (lo, hi) = dt
            .iter()
            .fold((f64::INFINITY, 0.0f64), |(a, b), &x| (a.min(x), b.max(x)));
        ((hi - lo) > 0.02 * med).then(|| {
            format!(
                "a variable frame rate: intervals {:.3}-{:.3} ms (median {:.3} ms); the windows use the timestamps",
                lo * 1e3,
                hi * 1e3,
                med * 1e3
            )
        })
    }
}

/// A video being decoded, frame after frame.
pub struct VideoReader {
    path: PathBuf,
    child: Child,
    out: ChildStdout,
    width: u32,
    height: u32,
    /// The next frame the pipe will give.
    next: u32,
}

impl VideoReader {
    /// Starts decoding `path`, every frame once (no frame dropped or
    /// repeated to fit a rate).
    ///
    /// # Errors
    /// A [`FrameError`] when ffmpeg is absent or cannot start.
    pub fn open(path: &Path) -> Result<VideoReader, FrameError> {
        let (width, height) = size(path)?;
        let mut child = tool("ffmpeg", path)?
            .args(["-v", "error", "-nostdin", "-i"])
            .arg(path)
            .args([
                "-map",
                "0:v:0",
                "-fps_mode",
                "passthrough",
                "-f",
                "rawvideo",
                "-pix_fmt",
                "rgb24",
                "-",
            ])
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .map_err(|e| FrameError {
                path: path.to_path_buf(),
                kind: FrameErrorKind::Io(e),
            })?;
        let out = child
            .stdout
            .take()
            .ok_or_else(|| err(path, "ffmpeg gave no output"))?;
        Ok(VideoReader {
            path: path.to_path_buf(),
            child,
            out,
            width,
            height,
            next: 0,
        })
    }

    /// Frame `k` (0 = the first; frames before it that were not asked for
    /// are decoded and dropped), as frame `index` at `time_s`.
    ///
    /// # Errors
    /// A [`FrameError`] for a frame already passed, or past the video's end.
    pub fn frame(&mut self, k: u32, index: u32, time_s: f64) -> Result<Frame, FrameError> {
        if k < self.next {
            return Err(err(
                &self.path,
                format!("frame {k} was already read (frames are read in order)"),
            ));
        }
        let n = self.width as usize * self.height as usize * 3;
        let mut buf = vec![0u8; n];
        while self.next <= k {
            self.out.read_exact(&mut buf).map_err(|e| {
                err(
                    &self.path,
                    format!(
                        "frame {}: the video ended or failed to decode ({e})",
                        self.next
                    ),
                )
            })?;
            self.next += 1;
        }
        Ok(Frame {
            index,
            time_s,
            width: self.width,
            height: self.height,
            data: Samples::Eight(buf),
        })
    }
}

impl Drop for VideoReader {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}
