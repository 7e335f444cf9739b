//! `spinbench._spinbench`: the Rust library as Python sees it. Each
//! function here is one library call with the GIL released; tables cross
//! as the CLI's CSV text (one writer, one schema), which `spinbench`'s
//! Python side reads into DataFrames with fixed dtypes.

use std::path::PathBuf;

use numpy::ndarray::IxDyn;
use numpy::{IntoPyArray, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::create_exception;
use pyo3::exceptions::{PyException, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use spinbench::frame::{Frame, Samples};
use spinbench::measure::beads::{BEADS_HEADER, BeadTable};
use spinbench::measure::settings::PixelRule;
use spinbench::measure::sphere::HoughMethod;
use spinbench::measure::{
    CSV_HEADER, MeasureOptions, Measurer, Method, PrepareError, RecordingRun, Settings,
    WindowResult, options_for_frame,
};
use spinbench::scene::Scene;

create_exception!(
    _spinbench,
    SpinbenchError,
    PyException,
    "What could not be done, in the CLI's words (args[0]); a measurement stopped by a bad frame carries the rows measured before it as CSV text (args[1])."
);

/// The CLI's message in Python's words: `--max-window` becomes `max_window`.
fn pythonic(message: &str) -> String {
    let mut out = String::with_capacity(message.len());
    let mut rest = message;
    while let Some(i) = rest.find("--") {
        out.push_str(&rest[..i]);
        let after = &rest[i + 2..];
        let n = after
            .find(|c: char| !(c.is_ascii_lowercase() || c == '-'))
            .unwrap_or(after.len());
        if n == 0 {
            out.push_str("--");
        } else {
            out.push_str(&after[..n].replace('-', "_"));
        }
        rest = &after[n..];
    }
    out.push_str(rest);
    out
}

fn bad(message: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(pythonic(&message.to_string()))
}

fn failed(message: impl std::fmt::Display) -> PyErr {
    SpinbenchError::new_err((pythonic(&message.to_string()), String::new()))
}

fn prepare_error(e: PrepareError) -> PyErr {
    match e {
        PrepareError::Setting(s) => bad(s),
        other => failed(other),
    }
}

/// The measurement settings from the keywords Python was given (`None`
/// values are left at the CLI's defaults).
fn settings_of(fps: f64, kw: &Bound<'_, PyDict>) -> PyResult<Settings> {
    let mut s = Settings::new(fps);
    for (k, v) in kw.iter() {
        let key: String = k.extract()?;
        if v.is_none() {
            continue;
        }
        let named = |e: PyErr| bad(format!("{key}: {e}"));
        match key.as_str() {
            "markers" => {
                s.markers = match v.extract::<String>() {
                    Ok(one) => vec![one],
                    Err(_) => v.extract::<Vec<String>>().map_err(named)?,
                }
            }
            "method" => {
                let m: String = v.extract().map_err(named)?;
                s.method = Method::parse(&m).ok_or_else(|| {
                    bad(format!(
                        "method must be paper, tls, rigid, auto or layout, got {m:?}"
                    ))
                })?;
            }
            "window" => s.window = v.extract().map_err(named)?,
            "max_window" => s.max_window = Some(v.extract().map_err(named)?),
            "tolerance" => s.tolerance = v.extract().map_err(named)?,
            "rule" => {
                let r: String = v.extract().map_err(named)?;
                s.rule = PixelRule::parse(&r).ok_or_else(|| {
                    bad(format!("rule must be surface, chroma or index, got {r:?}"))
                })?;
            }
            "index_c" => s.index_c = v.extract().map_err(named)?,
            "radius_px" => s.radius_px = Some(v.extract().map_err(named)?),
            "focal_px" => s.focal_px = Some(v.extract().map_err(named)?),
            "principal_px" => s.principal_px = Some(v.extract().map_err(named)?),
            "lens_mm" => s.lens_mm = Some(v.extract().map_err(named)?),
            "pixel_um" => s.pixel_um = Some(v.extract().map_err(named)?),
            "telecentric" => s.telecentric = v.extract().map_err(named)?,
            "hough" => {
                let h: String = v.extract().map_err(named)?;
                s.hough = match h.as_str() {
                    "gradient" => HoughMethod::Gradient,
                    "paper" => HoughMethod::Paper,
                    _ => return Err(bad(format!("hough must be gradient or paper, got {h:?}"))),
                };
            }
            "timestamps" => s.timestamps = Some(v.extract().map_err(named)?),
            "names" => {
                let n: String = v.extract().map_err(named)?;
                s.ns_names = match n.as_str() {
                    "frame" => false,
                    "ns" => true,
                    _ => return Err(bad(format!("names must be frame or ns, got {n:?}"))),
                };
            }
            "bit_depth" => s.bit_depth = Some(v.extract().map_err(named)?),
            "crops" => s.crops = v.extract().map_err(named)?,
            "ball_fills_crop" => s.ball_fills_crop = v.extract().map_err(named)?,
            "start" => s.start = Some(v.extract().map_err(named)?),
            "end" => s.end = Some(v.extract().map_err(named)?),
            "every" => s.every = v.extract().map_err(named)?,
            "layout" => s.layout = Some(v.extract().map_err(named)?),
            "max_rpm" => s.max_rpm = Some(v.extract().map_err(named)?),
            _ => return Err(bad(format!("{key} is not a measurement setting"))),
        }
    }
    Ok(s)
}

/// Rows as CSV lines, each ending in a newline.
fn push_rows(text: &mut String, rows: &[WindowResult]) {
    for r in rows {
        text.push_str(&r.csv_row());
        text.push('\n');
    }
}

/// What a measurement wrote: the measure CSV text and every bead.
struct Written {
    text: String,
    beads: BeadTable,
    jumps: spinbench::measure::jumps::Jumps,
}

impl Written {
    fn new(mm_per_px: Option<f64>) -> PyResult<Written> {
        if let Some(s) = mm_per_px
            && !(s.is_finite() && s > 0.0)
        {
            return Err(bad(format!("mm_per_px must be > 0, got {s}")));
        }
        Ok(Written {
            text: format!("{CSV_HEADER}\n"),
            beads: BeadTable::new(mm_per_px),
            jumps: spinbench::measure::jumps::Jumps::default(),
        })
    }

    fn rows(&mut self, rows: &[WindowResult]) {
        for r in rows {
            self.beads.add_window(r);
            self.jumps.add(r);
        }
        push_rows(&mut self.text, rows);
    }

    /// The measure CSV, and the bead table's.
    fn texts(self) -> PyResult<(String, String)> {
        let mut w = csv::Writer::from_writer(Vec::new());
        for r in self.beads.rows() {
            w.serialize(r).map_err(failed)?;
        }
        let mut beads = String::from_utf8(w.into_inner().map_err(failed)?).map_err(failed)?;
        if beads.is_empty() {
            beads = format!("{BEADS_HEADER}\n");
        }
        Ok((self.text, beads))
    }

    /// The error that stopped a run, with the rows written before it.
    fn stopped(mut self, message: &str, held: &[WindowResult]) -> PyErr {
        self.rows(held);
        SpinbenchError::new_err((pythonic(message), self.text))
    }
}

/// Measures image files (a folder, files, a TIFF stack, a Photron file
/// or a video) as `spinbench measure` does: the CSV text, the bead table
/// (`--beads`, with `mm_per_px` its `--mm-per-px`) and the notes.
#[pyfunction]
#[pyo3(signature = (paths, fps, settings, mm_per_px=None))]
fn measure_files(
    py: Python<'_>,
    paths: Vec<PathBuf>,
    fps: f64,
    settings: &Bound<'_, PyDict>,
    mm_per_px: Option<f64>,
) -> PyResult<(String, String, Vec<String>)> {
    let s = settings_of(fps, settings)?;
    let mut out = Written::new(mm_per_px)?;
    py.detach(|| {
        let opts = s.options().map_err(prepare_error)?;
        let focal = s.focal().map_err(bad)?;
        let recording = s.recording(&paths).map_err(prepare_error)?;
        let mut run = RecordingRun::new(&recording, opts, focal);
        while let Some(step) = run.next() {
            match step {
                Ok(step) => {
                    out.rows(&step.rows);
                    if let (Some(f), Some(m)) = (&step.frame, run.measurer()) {
                        out.beads.add_frame(f.index, m.found());
                    }
                    if let Some(f) = step.frame {
                        run.recycle(f);
                    }
                }
                Err(e) => return Err(out.stopped(&e.to_string(), &e.rows)),
            }
        }
        let mut notes = recording.notes.clone();
        notes.extend(out.jumps.notes(s.fps));
        let (text, beads) = out.texts()?;
        Ok((text, beads, notes))
    })
}

/// Frames of an array: `(N, H, W)` grey or `(N, H, W, 3)` RGB samples,
/// C-contiguous.
struct Stack<'a, T> {
    data: &'a [T],
    n: usize,
    h: usize,
    w: usize,
    rgb: bool,
}

impl<T: Copy> Stack<'_, T> {
    /// Frame `i` as interleaved RGB (grey repeated, as a grey image file
    /// is read).
    fn frame(&self, i: usize) -> Vec<T> {
        let per = self.h * self.w * if self.rgb { 3 } else { 1 };
        let px = &self.data[i * per..(i + 1) * per];
        if self.rgb {
            px.to_vec()
        } else {
            px.iter().flat_map(|&v| [v, v, v]).collect()
        }
    }
}

/// The shape of frames given as an array, checked: `(frames, rgb)`.
fn stack_shape(shape: &[usize], what: &str) -> PyResult<(usize, usize, usize, bool)> {
    match shape {
        // (A 3-wide "grey frame" is one RGB frame given alone.)
        [h, w, 3] => Err(bad(format!(
            "{what} of shape {:?} looks like one RGB frame (H, W, 3): give frames as (N, H, W, 3), e.g. frame[None]",
            [h, w, &3]
        ))),
        [n, h, w] if *n > 0 && *h > 0 && *w > 0 => Ok((*n, *h, *w, false)),
        [n, h, w, 3] if *n > 0 && *h > 0 && *w > 0 => Ok((*n, *h, *w, true)),
        _ => Err(bad(format!(
            "{what} must be frames as an array of shape (N, H, W) or (N, H, W, 3) with N, H, W > 0, got shape {shape:?}"
        ))),
    }
}

/// Samples of one array frame.
enum Pixels<'a> {
    Eight(Stack<'a, u8>),
    Sixteen(Stack<'a, u16>),
}

impl Pixels<'_> {
    fn count(&self) -> usize {
        match self {
            Pixels::Eight(s) => s.n,
            Pixels::Sixteen(s) => s.n,
        }
    }

    fn frame(&self, i: usize, index: u32, time_s: f64) -> Frame {
        let (w, h, data) = match self {
            Pixels::Eight(s) => (s.w, s.h, Samples::Eight(s.frame(i))),
            Pixels::Sixteen(s) => (s.w, s.h, Samples::Sixteen(s.frame(i))),
        };
        Frame {
            index,
            time_s,
            width: w as u32,
            height: h as u32,
            data,
        }
    }
}

/// Frame numbers and times for `n` array frames: positions at `fps`, or
/// frame periods from the first of `times` (seconds).
fn array_timing(n: usize, fps: f64, times: Option<Vec<f64>>) -> PyResult<Vec<(u32, f64)>> {
    let Some(times) = times else {
        return Ok((0..n).map(|i| (i as u32, i as f64 / fps)).collect());
    };
    if times.len() != n {
        return Err(bad(format!(
            "times must give one time per frame: {} times for {n} frames",
            times.len()
        )));
    }
    if let Some(t) = times.iter().find(|t| !t.is_finite()) {
        return Err(bad(format!("times must be finite seconds, got {t}")));
    }
    if !(fps.is_finite() && fps > 0.0) {
        return Err(bad(format!("fps must be > 0, got {fps}")));
    }
    let numbers = spinbench::input::number_by_time(&times, fps).map_err(|c| match c {
        spinbench::input::Clash::Beyond(i) => bad(format!(
            "times[{i}] lies beyond 2^32 frame periods of the first"
        )),
        spinbench::input::Clash::Same(i, j) => bad(format!(
            "times[{i}] and times[{j}] fall within one frame period at {fps} fps (a duplicate, or check fps)"
        )),
    })?;
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| times[a].total_cmp(&times[b]));
    if order.iter().enumerate().any(|(k, &i)| k != i) {
        return Err(bad("times must increase: give the frames in time order"));
    }
    Ok(numbers.into_iter().zip(times).collect())
}

/// Measures frames given as a numpy array (see [`Stack`]).
#[pyfunction]
#[pyo3(signature = (frames, fps, settings, times=None, mm_per_px=None))]
fn measure_array(
    py: Python<'_>,
    frames: &Bound<'_, PyAny>,
    fps: f64,
    settings: &Bound<'_, PyDict>,
    times: Option<Vec<f64>>,
    mm_per_px: Option<f64>,
) -> PyResult<(String, String)> {
    let s = settings_of(fps, settings)?;
    let out = Written::new(mm_per_px)?;
    let array = Array::of(frames).ok_or_else(|| {
        bad("source must be a folder, a path, a list of paths, or a numpy array of uint8 or uint16 frames")
    })?;
    let pixels = array.pixels(|shape| stack_shape(shape, "source"), "source")?;
    let timing = array_timing(pixels.count(), fps, times)?;
    py.detach(|| measure_pixels(&s, &pixels, &timing, out))
}

/// A numpy array of uint8 or uint16 samples, borrowed read-only.
enum Array<'py> {
    Eight(PyReadonlyArrayDyn<'py, u8>),
    Sixteen(PyReadonlyArrayDyn<'py, u16>),
}

impl<'py> Array<'py> {
    /// The array, when it holds uint8 or uint16 samples.
    fn of(a: &Bound<'py, PyAny>) -> Option<Array<'py>> {
        if let Ok(x) = a.extract::<PyReadonlyArrayDyn<'py, u8>>() {
            return Some(Array::Eight(x));
        }
        a.extract::<PyReadonlyArrayDyn<'py, u16>>()
            .ok()
            .map(Array::Sixteen)
    }

    /// Its frames, read in place: `shape` checks the array's shape into
    /// (frames, height, width, rgb); `what` names it in errors.
    fn pixels(
        &self,
        shape: impl Fn(&[usize]) -> PyResult<(usize, usize, usize, bool)>,
        what: &str,
    ) -> PyResult<Pixels<'_>> {
        let contiguous = || bad(format!("{what} must be C-contiguous"));
        Ok(match self {
            Array::Eight(a) => {
                let (n, h, w, rgb) = shape(a.shape())?;
                let data = a.as_slice().map_err(|_| contiguous())?;
                Pixels::Eight(Stack { data, n, h, w, rgb })
            }
            Array::Sixteen(a) => {
                let (n, h, w, rgb) = shape(a.shape())?;
                let data = a.as_slice().map_err(|_| contiguous())?;
                Pixels::Sixteen(Stack { data, n, h, w, rgb })
            }
        })
    }
}

/// The measurement of array frames: the CSV texts of the windows and
/// the beads.
fn measure_pixels(
    s: &Settings,
    pixels: &Pixels<'_>,
    timing: &[(u32, f64)],
    mut out: Written,
) -> PyResult<(String, String)> {
    if s.timestamps.is_some() || s.start.is_some() || s.end.is_some() || s.every != 1 {
        return Err(bad(
            "timestamps, start, end and every pick files: for an array, pass times= and slice the array",
        ));
    }
    let mut stream = Stream::new(s)?;
    for (i, &(index, time_s)) in timing.iter().enumerate().take(pixels.count()) {
        let frame = pixels.frame(i, index, time_s);
        match stream.push(&frame, glam::DVec2::ZERO)? {
            Ok(rows) => {
                out.rows(&rows);
                out.beads.add_frame(frame.index, stream.found());
            }
            Err(e) => {
                let held = stream.release();
                return Err(out.stopped(&format!("frame {i}: {e}"), &held));
            }
        }
    }
    out.rows(&stream.finish());
    out.texts()
}

/// Frames measured in order: the measurer is made at the first (whose
/// size places a given focal length's principal point, as
/// `RecordingRun` does), and the orientations a layout finds are dropped
/// after each frame, as `measure_frames` does, so memory stays flat.
struct Stream {
    opts: MeasureOptions,
    focal: Option<f64>,
    inner: Option<Measurer>,
}

impl Stream {
    /// The measurement `s` asks for, its frames timed by their own times.
    fn new(s: &Settings) -> PyResult<Stream> {
        let mut opts = s.options().map_err(prepare_error)?;
        opts.frame_times = true;
        Ok(Stream {
            opts,
            focal: s.focal().map_err(bad)?,
            inner: None,
        })
    }

    /// Pushes `frame` (its pixel (0, 0) at `origin`): the windows it
    /// finished, or why the frame was refused; `Err` when the options are
    /// refused at the first frame.
    fn push(
        &mut self,
        frame: &Frame,
        origin: glam::DVec2,
    ) -> PyResult<Result<Vec<WindowResult>, spinbench::MeasureError>> {
        let m = match &mut self.inner {
            Some(m) => m,
            None => self.inner.insert(
                Measurer::new(options_for_frame(
                    self.opts.clone(),
                    self.focal,
                    frame,
                    origin,
                ))
                .map_err(bad)?,
            ),
        };
        let rows = m.push_at(frame, origin);
        m.take_orientations();
        Ok(rows)
    }

    /// The ids of the spheres found in the latest frame.
    fn found(&self) -> Vec<usize> {
        self.inner.as_ref().map(Measurer::found).unwrap_or_default()
    }

    /// Every window still held, the recording ended.
    fn finish(&mut self) -> Vec<WindowResult> {
        self.inner
            .as_mut()
            .map(Measurer::finish)
            .unwrap_or_default()
    }

    /// The windows held when a frame stopped the run.
    fn release(&mut self) -> Vec<WindowResult> {
        self.inner
            .as_mut()
            .map(Measurer::release)
            .unwrap_or_default()
    }
}

/// A streaming measurement: frames pushed one at a time.
#[pyclass(name = "Measurer", module = "spinbench._spinbench")]
struct PyMeasurer {
    stream: Stream,
    pushed: u32,
    fps: f64,
    finished: bool,
}

#[pymethods]
impl PyMeasurer {
    #[new]
    #[pyo3(signature = (fps, settings))]
    fn new(fps: f64, settings: &Bound<'_, PyDict>) -> PyResult<Self> {
        let s = settings_of(fps, settings)?;
        Ok(PyMeasurer {
            stream: Stream::new(&s)?,
            pushed: 0,
            fps,
            finished: false,
        })
    }

    /// Pushes one frame (`(H, W)` or `(H, W, 3)`, uint8 or uint16) at
    /// `time_s` (default: its position at the frame rate), its pixel
    /// (0, 0) at `origin` in the full frame; the CSV lines of the windows
    /// it finished.
    #[pyo3(signature = (frame, time_s=None, origin=None))]
    fn push(
        &mut self,
        py: Python<'_>,
        frame: &Bound<'_, PyAny>,
        time_s: Option<f64>,
        origin: Option<(f64, f64)>,
    ) -> PyResult<String> {
        if self.finished {
            return Err(failed("this Measurer is finished: make a new one"));
        }
        let index = self.pushed;
        let t = time_s.unwrap_or(f64::from(index) / self.fps);
        if !t.is_finite() {
            return Err(bad(format!("time_s must be finite seconds, got {t}")));
        }
        let one = |shape: &[usize]| -> PyResult<(usize, usize, usize, bool)> {
            match shape {
                [h, w] if *h > 0 && *w > 0 => Ok((1, *h, *w, false)),
                [h, w, 3] if *h > 0 && *w > 0 => Ok((1, *h, *w, true)),
                _ => Err(bad(format!(
                    "frame must be an array of shape (H, W) or (H, W, 3), got shape {shape:?}"
                ))),
            }
        };
        let array = Array::of(frame)
            .ok_or_else(|| bad("frame must be a numpy array of uint8 or uint16"))?;
        let f = array.pixels(one, "frame")?.frame(0, index, t);
        let origin = origin.map_or(glam::DVec2::ZERO, |(x, y)| glam::DVec2::new(x, y));
        let stream = &mut self.stream;
        let rows = py.detach(|| stream.push(&f, origin))?.map_err(failed)?;
        self.pushed += 1;
        let mut text = String::new();
        push_rows(&mut text, &rows);
        Ok(text)
    }

    /// Ends the recording: the CSV lines of every window still held.
    fn finish(&mut self, py: Python<'_>) -> String {
        self.finished = true;
        let stream = &mut self.stream;
        let rows = py.detach(|| stream.finish());
        let mut text = String::new();
        push_rows(&mut text, &rows);
        text
    }

    /// Frames pushed so far.
    #[getter]
    fn frames(&self) -> u32 {
        self.pushed
    }
}

/// A scene from TOML text (`name` for messages).
fn scene_of(text: &str, name: Option<&str>) -> PyResult<Scene> {
    Scene::from_toml(text, name).map_err(|e| bad(format!("scene: {e}")))
}

/// Renders a scene: its written frames as one array (`(N, H, W, 3)`, or
/// `(N, H, W)` for a monochrome sensor; uint8 or uint16 as the sensor
/// writes them), the truth and sticker CSV texts.
#[pyfunction]
#[pyo3(signature = (toml, name=None, frames=None))]
fn render<'py>(
    py: Python<'py>,
    toml: &str,
    name: Option<&str>,
    frames: Option<u32>,
) -> PyResult<(Bound<'py, PyAny>, String, String)> {
    let scene = scene_of(toml, name)?;
    let scene = match frames {
        Some(n) => scene.first_frames(n),
        None => scene,
    };
    let (width, height) = (scene.camera.width as usize, scene.camera.height as usize);
    let mono = scene.sensor.monochrome;
    let (pixels, truth, stickers) = py.detach(|| render_all(&scene));
    let n = truth.0;
    let shape: Vec<usize> = if mono {
        vec![n, height, width]
    } else {
        vec![n, height, width, 3]
    };
    let keep = |px: Vec<u16>| -> Vec<u16> {
        if mono {
            px.chunks_exact(3).map(|c| c[0]).collect()
        } else {
            px
        }
    };
    let array = match pixels {
        RenderedPixels::Eight(v) => {
            let v = if mono {
                v.chunks_exact(3).map(|c| c[0]).collect()
            } else {
                v
            };
            numpy::ndarray::Array::from_shape_vec(IxDyn(&shape), v)
                .map_err(failed)?
                .into_pyarray(py)
                .into_any()
        }
        RenderedPixels::Sixteen(v) => numpy::ndarray::Array::from_shape_vec(IxDyn(&shape), keep(v))
            .map_err(failed)?
            .into_pyarray(py)
            .into_any(),
    };
    Ok((array, truth.1, stickers))
}

/// Rendered samples, every frame's in turn.
enum RenderedPixels {
    Eight(Vec<u8>),
    Sixteen(Vec<u16>),
}

/// Every written frame of `scene`: the samples, (frames, truth CSV) and
/// the sticker CSV.
fn render_all(scene: &Scene) -> (RenderedPixels, (usize, String), String) {
    use spinbench::truth::{STICKER_HEADER, TRUTH_HEADER, frame_truth};
    let renderer = spinbench::Renderer::new(scene);
    let mut truth = format!("{TRUTH_HEADER}\n");
    let mut stickers = format!("{STICKER_HEADER}\n");
    let (mut eight, mut sixteen) = (Vec::new(), Vec::new());
    let mut n = 0;
    for index in 0..scene.camera.frames {
        if !scene.camera.is_written(index) {
            continue;
        }
        let frame = renderer.frame(index);
        match frame.data {
            Samples::Eight(v) => eight.extend(v),
            Samples::Sixteen(v) => sixteen.extend(v),
        }
        let (spheres, st) = frame_truth(scene, &renderer.camera, index);
        for s in &spheres {
            truth.push_str(&s.csv_row());
            truth.push('\n');
        }
        for s in &st {
            stickers.push_str(&s.csv_row());
            stickers.push('\n');
        }
        n += 1;
    }
    let pixels = if sixteen.is_empty() {
        RenderedPixels::Eight(eight)
    } else {
        RenderedPixels::Sixteen(sixteen)
    };
    (pixels, (n, truth), stickers)
}

/// `spinbench verify` on a scene: the joined CSV (every window beside its
/// truth) and each sphere's verdict as a dict.
#[pyfunction]
#[pyo3(signature = (toml, name, settings))]
fn verify<'py>(
    py: Python<'py>,
    toml: &str,
    name: Option<&str>,
    settings: &Bound<'py, PyDict>,
) -> PyResult<(String, Bound<'py, PyList>)> {
    use spinbench::sweep::compare::verify;
    use spinbench::sweep::verdict::{verdicts, verify_options};
    let scene = scene_of(toml, name)?;
    let mut s = settings_of(scene.camera.fps, settings)?;
    if settings.get_item("markers")?.is_none_or(|m| m.is_none()) {
        s.markers.clear();
    }
    let opts = verify_options(&scene, &s).map_err(bad)?;
    let (compared, all) = py.detach(|| {
        let compared = verify(&scene, opts, |_, _| {}).map_err(failed)?;
        let all = verdicts(&scene, &compared);
        Ok::<_, PyErr>((compared, all))
    })?;
    let mut w = csv::Writer::from_writer(Vec::new());
    for c in &compared {
        w.serialize(c.joined()).map_err(failed)?;
    }
    let joined = String::from_utf8(w.into_inner().map_err(failed)?).map_err(failed)?;
    let list = PyList::empty(py);
    for v in &all {
        let d = PyDict::new(py);
        d.set_item("sphere", v.sphere)?;
        d.set_item("windows", v.windows)?;
        d.set_item("ok", v.ok)?;
        d.set_item("median_omega_error", v.speed_error.map(|e| e.median))?;
        d.set_item("worst_omega_error", v.speed_error.map(|e| e.max))?;
        d.set_item("median_axis_error_deg", v.axis_error_deg.map(|e| e.median))?;
        d.set_item("worst_axis_error_deg", v.axis_error_deg.map(|e| e.max))?;
        let failures = PyDict::new(py);
        for (k, c) in &v.failures {
            failures.set_item(*k, *c)?;
        }
        d.set_item("failures", failures)?;
        d.set_item("expected", v.expected.clone())?;
        d.set_item("passed", v.pass)?;
        list.append(d)?;
    }
    Ok((joined, list))
}

/// The text of an embedded sweep config by name (`default`, `quick`,
/// `fast-spin`), or `None`.
#[pyfunction]
fn embedded_sweep(name: &str) -> Option<&'static str> {
    use spinbench::sweep::{FAST_SPIN_SWEEP, QUICK_SWEEP, grid::DEFAULT_SWEEP};
    match name {
        "default" => Some(DEFAULT_SWEEP),
        "quick" => Some(QUICK_SWEEP),
        "fast-spin" | "fast_spin" => Some(FAST_SPIN_SWEEP),
        _ => None,
    }
}

/// Runs shard `index` of `count` of the sweep config `toml` into `out`
/// (resumed when its cells are there) on `threads` threads (default: all
/// cores): (cells run, cells already there, cells of the shard).
#[pyfunction]
#[pyo3(signature = (toml, out, index=0, count=1, threads=None))]
fn sweep_run(
    py: Python<'_>,
    toml: &str,
    out: PathBuf,
    index: usize,
    count: usize,
    threads: Option<usize>,
) -> PyResult<(usize, usize, usize)> {
    use spinbench::sweep::{Shard, grid::SweepConfig, run_sweep};
    let cfg = SweepConfig::from_toml(toml).map_err(|e| bad(format!("config: {e}")))?;
    if count == 0 || index >= count {
        return Err(bad(format!(
            "shard must be 0 <= index < count, got {index}/{count}"
        )));
    }
    if threads == Some(0) {
        return Err(bad("threads must be >= 1"));
    }
    py.detach(|| {
        let run = || run_sweep(&cfg, &out, Shard { index, count }, |_, _| {});
        let result = match threads {
            Some(t) => rayon::ThreadPoolBuilder::new()
                .num_threads(t)
                .build()
                .map_err(failed)?
                .install(run),
            None => run(),
        };
        let r = result.map_err(failed)?;
        Ok((r.ran, r.already, r.shard_cells))
    })
}

/// Joins shard folders into `out` (refused when cells are missing unless
/// `partial`): (cells, the config's cells, the first missing).
#[pyfunction]
#[pyo3(signature = (dirs, out, partial=false))]
fn sweep_merge(
    py: Python<'_>,
    dirs: Vec<PathBuf>,
    out: PathBuf,
    partial: bool,
) -> PyResult<(usize, usize, Vec<usize>)> {
    py.detach(|| {
        let m = spinbench::sweep::merge(&dirs, &out, partial).map_err(failed)?;
        Ok((m.cells, m.config_cells, m.missing))
    })
}

/// Writes a sweep folder's report (report.html and heatmaps).
#[pyfunction]
fn sweep_report(py: Python<'_>, out: PathBuf) -> PyResult<()> {
    py.detach(|| spinbench::report::write(&out).map_err(failed))
}

/// `spinbench advise`: the focused sweep for a rig in its looks, and what
/// it recommends. A dict: `setups` (one dict per setup), `recommendation`
/// (an index into them, or None with `reason`), `confirmed` (the
/// recommended setup measured again on fresh trials: what to expect of
/// it; None without a recommendation), `speeds_deg_per_frame`, and `lens`
/// (what the lens costs, when its distance is known).
#[pyfunction]
#[pyo3(signature = (sphere_diameter_mm, px_per_mm, fps, max_rpm, noise=2.0, axis=(0.0, 90.0), trials=8,
    marker_color=None, ball_color=None, background="any", blur="any", working_distance_mm=None,
    lens_mm=None, pixel_um=None, jpeg_quality=None))]
#[allow(clippy::too_many_arguments)]
fn advise<'py>(
    py: Python<'py>,
    sphere_diameter_mm: f64,
    px_per_mm: f64,
    fps: f64,
    max_rpm: f64,
    noise: f64,
    axis: (f64, f64),
    trials: u32,
    marker_color: Option<&str>,
    ball_color: Option<&str>,
    background: &str,
    blur: &str,
    working_distance_mm: Option<f64>,
    lens_mm: Option<f64>,
    pixel_um: Option<f64>,
    jpeg_quality: Option<u8>,
) -> PyResult<Bound<'py, PyDict>> {
    use spinbench::measure::stickers::kind::StickerKind;
    use spinbench::sweep::advise::{MAX_ERROR, MIN_SUCCESS, Rig, advise, check};
    use spinbench::sweep::lens_advice::{distance_of, lens_advice};
    use spinbench::sweep::look::{LookRanges, ball_rgb};
    let marks = marker_color
        .map(StickerKind::parse)
        .transpose()
        .map_err(|e| bad(format!("marker_color: {e}")))?;
    let ball = ball_color
        .map(ball_rgb)
        .transpose()
        .map_err(|e| bad(format!("ball_color: {e}")))?;
    let mut look = LookRanges::for_rig(marks, ball, background, blur).map_err(bad)?;
    look.store_as_jpeg(jpeg_quality).map_err(bad)?;
    let rig = Rig {
        diameter_mm: sphere_diameter_mm,
        px_per_mm,
        fps,
        max_rpm,
        noise_dn: noise,
        polar_deg: axis,
        trials: trials.max(1),
        look,
    };
    check(&rig).map_err(bad)?;
    let distance = match (lens_mm, pixel_um, working_distance_mm) {
        (Some(l), Some(p), None) if l > 0.0 && p > 0.0 => {
            Some(distance_of(l / p * 1000.0, px_per_mm))
        }
        (Some(_), Some(_), None) => return Err(bad("lens_mm and pixel_um must be > 0")),
        (None, None, d) => d,
        _ => {
            return Err(bad(
                "give the lens as working_distance_mm, or as lens_mm with pixel_um",
            ));
        }
    };
    let lens = match distance {
        Some(d) => Some(
            lens_advice(sphere_diameter_mm, px_per_mm, d, fps, max_rpm).ok_or_else(|| {
                bad(format!(
                    "working_distance_mm must put the camera outside the ball, got {d} mm"
                ))
            })?,
        ),
        None => None,
    };
    let a = py.detach(|| advise(&rig, MIN_SUCCESS, MAX_ERROR));
    let out = PyDict::new(py);
    let setups = PyList::empty(py);
    for s in &a.setups {
        setups.append(setup_dict(py, s)?)?;
    }
    out.set_item("setups", setups)?;
    match &a.confirmed {
        Some(c) => out.set_item("confirmed", setup_dict(py, c)?)?,
        None => out.set_item("confirmed", py.None())?,
    }
    match &a.recommendation {
        Ok(i) => {
            out.set_item("recommendation", *i)?;
            out.set_item("reason", py.None())?;
        }
        Err(why) => {
            out.set_item("recommendation", py.None())?;
            out.set_item("reason", why)?;
        }
    }
    out.set_item("speeds_deg_per_frame", a.speeds_deg_per_frame.clone())?;
    match lens {
        Some(l) => {
            let d = PyDict::new(py);
            d.set_item("distance_radii", l.distance_radii)?;
            d.set_item("focal_px", l.focal_px)?;
            d.set_item("orthographic_error", l.orthographic_error)?;
            d.set_item("frames_per_turn", l.frames_per_turn)?;
            out.set_item("lens", d)?;
        }
        None => out.set_item("lens", py.None())?,
    }
    Ok(out)
}

/// One of `advise`'s setups as a dict.
fn setup_dict<'py>(
    py: Python<'py>,
    s: &spinbench::sweep::advise::Setup,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("method", s.method.name())?;
    d.set_item("stickers", s.count)?;
    d.set_item("diameter_mm", s.diameter_mm)?;
    d.set_item("success", s.success)?;
    d.set_item("success_lo", s.success_interval.0)?;
    d.set_item("success_hi", s.success_interval.1)?;
    d.set_item("correct", s.correct)?;
    d.set_item("confidently_wrong", s.confidently_wrong)?;
    d.set_item("coverage", s.coverage)?;
    d.set_item("median_error", s.median_error)?;
    d.set_item("p90_error", s.p90_error)?;
    d.set_item("median_axis_deg", s.median_axis_deg)?;
    Ok(d)
}

/// The Rust side of the `spinbench` package.
#[pymodule]
fn _spinbench(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("SpinbenchError", m.py().get_type::<SpinbenchError>())?;
    m.add("MEASURE_HEADER", CSV_HEADER)?;
    m.add("TRUTH_HEADER", spinbench::truth::TRUTH_HEADER)?;
    // The CLI's embedded default scene (the paper's calibration rig).
    m.add(
        "DEFAULT_SCENE",
        include_str!("../../scenes/calibration_motor.toml"),
    )?;
    m.add_function(wrap_pyfunction!(measure_files, m)?)?;
    m.add_function(wrap_pyfunction!(measure_array, m)?)?;
    m.add_function(wrap_pyfunction!(render, m)?)?;
    m.add_function(wrap_pyfunction!(verify, m)?)?;
    m.add_function(wrap_pyfunction!(embedded_sweep, m)?)?;
    m.add_function(wrap_pyfunction!(sweep_run, m)?)?;
    m.add_function(wrap_pyfunction!(sweep_merge, m)?)?;
    m.add_function(wrap_pyfunction!(sweep_report, m)?)?;
    m.add_function(wrap_pyfunction!(advise, m)?)?;
    m.add_class::<PyMeasurer>()?;
    Ok(())
}
