"""spinbench: the 3D angular velocity of spheres from image sequences.

The method of Lin & Yang (find each sphere, its stickers, lift them onto
the sphere, fit their motion) with better estimators beside the paper's,
a ray-traced renderer with exact truth, and a bench that maps where the
method holds. This package is the Rust library's: the same code the
``spinbench`` command runs, the same rows, with DataFrames out.

>>> import spinbench
>>> frames, truth = spinbench.render(spinbench.DEFAULT_SCENE, frames=10)
>>> frames.shape, frames.dtype.name
((10, 300, 400, 3), 'uint8')
>>> rows = spinbench.measure(frames, fps=500, focal_px=None, telecentric=True)
>>> bool((rows["status"] == "ok").any())
True

Every function releases the GIL while Rust works. Errors are
``ValueError`` for a bad argument (the message names it) and
:class:`SpinbenchError` for what could not be done, in the CLI's words.
"""

from __future__ import annotations

import dataclasses
import io
import os
import pathlib
import tempfile
from typing import Any, Iterable, Optional, Sequence, Union

import numpy as np
import pandas as pd

from . import _spinbench
from ._spinbench import DEFAULT_SCENE, MEASURE_HEADER, TRUTH_HEADER, SpinbenchError

__all__ = [
    "DEFAULT_SCENE",
    "MEASURE_COLUMNS",
    "Advice",
    "Measurer",
    "advise",
    "SpinbenchError",
    "Sweep",
    "measure",
    "render",
    "sweep",
    "verify",
]

PathLike = Union[str, "os.PathLike[str]"]

#: The columns of ``spinbench measure``'s CSV, in order.
MEASURE_COLUMNS: list[str] = MEASURE_HEADER.split(",")

# The dtypes of the measure table (src/measure/window.rs, MeasureRow):
# counts that may be empty are nullable integers; text stays text.
_MEASURE_TEXT = {"lens", "status", "detail"}
_MEASURE_INTS = {"frame_start": "int64", "frame_end": "int64", "frame_mid": "int64"}
_MEASURE_NULLABLE_INTS = {"sphere": "Int64", "stickers": "Int64"}


def _measure_dtypes() -> dict[str, Any]:
    d: dict[str, Any] = {}
    for c in MEASURE_COLUMNS:
        if c in _MEASURE_TEXT:
            d[c] = str
        elif c in _MEASURE_INTS:
            d[c] = _MEASURE_INTS[c]
        elif c in _MEASURE_NULLABLE_INTS:
            d[c] = _MEASURE_NULLABLE_INTS[c]
        else:
            d[c] = "float64"
    return d


_MEASURE_DTYPES = _measure_dtypes()


def _measure_table(text: str) -> pd.DataFrame:
    """The measure CSV text as a DataFrame with the table's dtypes: an
    empty number is missing (NaN, <NA>), an empty text is ``""``."""
    if not text.strip():
        text = MEASURE_HEADER + "\n"
    elif not text.startswith(MEASURE_COLUMNS[0] + ","):
        text = MEASURE_HEADER + "\n" + text
    numbers = [c for c in MEASURE_COLUMNS if c not in _MEASURE_TEXT]
    return pd.read_csv(
        io.StringIO(text),
        dtype=_MEASURE_DTYPES,
        keep_default_na=False,
        na_values={c: [""] for c in numbers},
    )


def _table(text: str) -> pd.DataFrame:
    """A CSV text whose columns pandas may read as it finds them."""
    return pd.read_csv(io.StringIO(text))


def _settings(**kw: Any) -> dict[str, Any]:
    return {k: (os.fspath(v) if isinstance(v, os.PathLike) else v) for k, v in kw.items()}


def _paths(source: Any) -> Optional[list[str]]:
    """The paths of a folder, a path or a list of paths; ``None`` for
    anything else."""
    if isinstance(source, (str, os.PathLike)):
        return [os.fspath(source)]
    if isinstance(source, (list, tuple)) and all(isinstance(p, (str, os.PathLike)) for p in source):
        if not source:
            raise ValueError("source is an empty list of paths")
        return [os.fspath(p) for p in source]
    return None


def _frames_array(source: Any, what: str = "source") -> np.ndarray:
    a = np.asarray(source)
    if a.dtype not in (np.uint8, np.uint16):
        raise ValueError(f"{what} must hold uint8 or uint16 samples, got {a.dtype}")
    # A view when already C-contiguous (no copy), else one contiguous copy.
    return np.ascontiguousarray(a)


def measure(
    source: Union[PathLike, Sequence[PathLike], np.ndarray],
    fps: float,
    *,
    markers: Union[str, Sequence[str]] = "auto",
    method: str = "auto",
    window: int = 5,
    max_window: Optional[int] = None,
    tolerance: str = "10%,10deg",
    rule: str = "surface",
    index_c: float = 40.0,
    radius_px: Optional[tuple[float, float]] = None,
    focal_px: Optional[float] = None,
    principal_px: Optional[tuple[float, float]] = None,
    lens_mm: Optional[float] = None,
    pixel_um: Optional[float] = None,
    telecentric: bool = False,
    hough: str = "gradient",
    layout: Optional[PathLike] = None,
    max_rpm: Optional[float] = None,
    timestamps: Union[PathLike, Sequence[float], None] = None,
    names: str = "frame",
    bit_depth: Optional[int] = None,
    crops: bool = False,
    ball_fills_crop: bool = False,
    start: Optional[int] = None,
    end: Optional[int] = None,
    every: int = 1,
    beads: bool = False,
    mm_per_px: Optional[float] = None,
) -> Union[pd.DataFrame, tuple[pd.DataFrame, pd.DataFrame]]:
    """omega per sphere per window, as ``spinbench measure`` writes it.

    ``source`` is a folder of frames, an image file, a list of image
    files, a multi-page TIFF stack, a Photron ``.cihx``/``.mraw``, a video
    (through ffmpeg), or a numpy array of frames: ``(N, H, W)`` grey or
    ``(N, H, W, 3)`` RGB, uint8 or uint16. The keywords are the CLI's
    flags (``spinbench measure --help``) with ``_`` for ``-``. For an
    array, ``timestamps`` may be the frames' times in seconds (default:
    their positions at ``fps``); for files it is a CSV path
    (``file,time_s``).

    Returns a DataFrame with the CSV's columns (:data:`MEASURE_COLUMNS`)
    and dtypes; with ``beads=True``, also the bead table (``--beads``: one
    row per bead over the recording, its speeds in mm/s too with
    ``mm_per_px``) as a second DataFrame; ``df.attrs["notes"]`` holds what the CLI prints to stderr
    about the frames (skipped files, gaps, where the recording jumps). A frame that stops the run
    raises :class:`SpinbenchError` whose ``rows`` attribute holds the
    windows measured before it.

    >>> import spinbench
    >>> frames, truth = spinbench.render(spinbench.DEFAULT_SCENE, frames=12)
    >>> df = spinbench.measure(frames, fps=500, telecentric=True)
    >>> ok = df[df.status == "ok"]
    >>> true = truth.omega_rad_s.iloc[0]
    >>> bool(abs(ok.omega_rad_s.median() / true - 1) < 0.02)
    True
    """
    kw = _settings(
        markers=list(markers) if not isinstance(markers, str) else markers,
        method=method,
        window=window,
        max_window=max_window,
        tolerance=tolerance,
        rule=rule,
        index_c=index_c,
        radius_px=radius_px,
        focal_px=focal_px,
        principal_px=principal_px,
        lens_mm=lens_mm,
        pixel_um=pixel_um,
        telecentric=telecentric,
        hough=hough,
        layout=layout,
        max_rpm=max_rpm,
        bit_depth=bit_depth,
        crops=crops,
        ball_fills_crop=ball_fills_crop,
    )
    paths = _paths(source)
    try:
        if paths is not None:
            if timestamps is not None and not isinstance(timestamps, (str, os.PathLike)):
                raise ValueError("timestamps must be a CSV path (file,time_s) when source is files")
            kw.update(
                _settings(timestamps=timestamps, names=names, start=start, end=end, every=every)
            )
            text, bead_text, notes = _spinbench.measure_files(paths, float(fps), kw, mm_per_px)
        else:
            if isinstance(timestamps, (str, os.PathLike)):
                raise ValueError("timestamps must be the frames' times in seconds when source is an array")
            if names != "frame" or start is not None or end is not None or every != 1:
                raise ValueError("names, start, end and every pick files: slice the array instead")
            frames = _frames_array(source)
            times = None if timestamps is None else [float(t) for t in timestamps]
            text, bead_text = _spinbench.measure_array(frames, float(fps), kw, times, mm_per_px)
            notes = []
    except SpinbenchError as e:
        raise _with_rows(e) from None
    df = _measure_table(text)
    df.attrs["notes"] = list(notes)
    if beads:
        return df, _bead_table(bead_text)
    return df


def _bead_table(text: str) -> pd.DataFrame:
    """The bead table's CSV text with its dtypes (src/measure/beads.rs)."""
    header = text.splitlines()[0].split(",")
    ints = {"sphere", "first_frame", "last_frame", "frames_seen", "windows", "windows_ok"}
    dtypes = {c: ("int64" if c in ints else str if c == "failures" else "float64") for c in header}
    return pd.read_csv(
        io.StringIO(text),
        dtype=dtypes,
        keep_default_na=False,
        na_values={c: [""] for c in header if c != "failures"},
    )


def _with_rows(e: SpinbenchError) -> SpinbenchError:
    """The error with its ``rows`` (the windows measured before it) as a
    DataFrame."""
    message = e.args[0] if e.args else str(e)
    rows = e.args[1] if len(e.args) > 1 else ""
    out = SpinbenchError(message)
    out.rows = _measure_table(rows)  # type: ignore[attr-defined]
    return out


class Measurer:
    """A streaming measurement: push frames one at a time, get windows as
    they finish. The keywords are :func:`measure`'s.

    A frame is read in place from numpy when it is C-contiguous (one copy
    into the measurer's RGB frame, as a decoded file makes); only the
    latest windows' observations are held, so memory stays flat.

    >>> import spinbench
    >>> frames, _ = spinbench.render(spinbench.DEFAULT_SCENE, frames=8)
    >>> m = spinbench.Measurer(fps=500, telecentric=True)
    >>> parts = [m.push(f) for f in frames] + [m.finish()]
    >>> import pandas as pd
    >>> rows = pd.concat(parts, ignore_index=True)
    >>> list(rows.columns) == spinbench.MEASURE_COLUMNS
    True
    """

    def __init__(self, fps: float, **settings: Any) -> None:
        markers = settings.get("markers")
        if markers is not None and not isinstance(markers, str):
            settings["markers"] = list(markers)
        self._inner = _spinbench.Measurer(float(fps), _settings(**settings))

    def push(
        self,
        frame: np.ndarray,
        time_s: Optional[float] = None,
        origin: Optional[tuple[float, float]] = None,
    ) -> pd.DataFrame:
        """Pushes one frame (``(H, W)`` or ``(H, W, 3)``, uint8 or uint16)
        at ``time_s`` (default: its position at the frame rate), its pixel
        (0, 0) at ``origin`` in the full frame (crops). Returns the windows
        it finished (often none)."""
        a = _frames_array(frame, "frame")
        return _measure_table(self._inner.push(a, time_s, origin))

    def finish(self) -> pd.DataFrame:
        """Ends the recording: every window still held."""
        return _measure_table(self._inner.finish())

    @property
    def frames(self) -> int:
        """Frames pushed so far."""
        return int(self._inner.frames)


def _names_a_file(text: str) -> bool:
    """Whether a string is a path rather than TOML text: an existing file,
    or one line without ``=`` (TOML text always has one)."""
    return os.path.isfile(text) or ("\n" not in text and "=" not in text)


def _scene_text(scene: Union[str, PathLike]) -> tuple[str, Optional[str]]:
    """TOML text and its name: a path's file, or the text itself."""
    if isinstance(scene, os.PathLike) or (isinstance(scene, str) and _names_a_file(scene)):
        p = pathlib.Path(scene)
        try:
            return p.read_text(), str(p)
        except OSError as e:
            raise ValueError(f"scene: {p}: {e.strerror}") from None
    if not isinstance(scene, str):
        raise ValueError(f"scene must be TOML text or a path, got {type(scene).__name__}")
    return scene, None


def render(scene: Union[str, PathLike], frames: Optional[int] = None) -> tuple[np.ndarray, pd.DataFrame]:
    """Renders a scene (TOML text or a path; see ``scenes/`` and the
    README's schema): its frames as one array and its truth.

    The array is ``(N, H, W, 3)``, or ``(N, H, W)`` for a monochrome
    sensor, uint8 or uint16 as the sensor writes; a scene's dropped frames
    are left out (the truth's ``frame`` and ``time_s`` say which frames
    these are). ``frames`` renders only the first ones. The truth is
    ``truth.csv``'s table, one row per sphere per frame.

    >>> import spinbench
    >>> frames, truth = spinbench.render(spinbench.DEFAULT_SCENE, frames=3)
    >>> len(frames), list(truth.frame)
    (3, [0, 1, 2])
    """
    text, name = _scene_text(scene)
    array, truth, _stickers = _spinbench.render(text, name, frames)
    return array, _table(truth)


def verify(
    scene: Union[str, PathLike],
    *,
    markers: Union[str, Sequence[str], None] = None,
    **settings: Any,
) -> pd.DataFrame:
    """``spinbench verify``: renders the scene in memory, measures it and
    joins every window with its truth (spheres matched by position).

    ``markers`` defaults to the scene's own sticker colours; the other
    keywords are :func:`measure`'s estimator settings (``method``,
    ``window``, ``tolerance``, ``focal_px``, ...). ``df.attrs["verdicts"]``
    holds each sphere's verdict against the scene's tolerance and
    ``df.attrs["passed"]`` whether all pass.

    >>> import spinbench
    >>> joined = spinbench.verify(spinbench.DEFAULT_SCENE)
    >>> joined.attrs["passed"]
    True
    """
    text, name = _scene_text(scene)
    if markers is not None and not isinstance(markers, str):
        markers = list(markers)
    joined, verdicts = _spinbench.verify(text, name, _settings(markers=markers, **settings))
    df = _table(joined) if joined.strip() else pd.DataFrame()
    df.attrs["verdicts"] = list(verdicts)
    df.attrs["passed"] = all(v["passed"] for v in verdicts)
    return df


@dataclasses.dataclass
class Sweep:
    """A finished sweep: its cells and trials tables and the folder that
    holds them with ``report.html``."""

    cells: pd.DataFrame
    trials: pd.DataFrame
    folder: pathlib.Path

    def __iter__(self):
        """``cells, trials = spinbench.sweep(...)``."""
        return iter((self.cells, self.trials))


def _sweep_text(config: Union[str, PathLike]) -> str:
    if isinstance(config, str):
        embedded = _spinbench.embedded_sweep(config)
        if embedded is not None:
            return embedded
    if isinstance(config, os.PathLike) or (isinstance(config, str) and _names_a_file(config)):
        p = pathlib.Path(config)
        try:
            return p.read_text()
        except OSError as e:
            raise ValueError(
                f"config: {p}: {e.strerror} (or name an embedded sweep: default, quick, fast-spin)"
            ) from None
    return config


def _sweep_shard(text: str, index: int, count: int) -> dict[str, bytes]:
    """One shard of a sweep, run where it is called (a Dask worker): the
    shard folder's files by name. Uses the worker's threads."""
    threads = None
    try:
        from distributed import get_worker

        w = get_worker()
        threads = int(getattr(w, "nthreads", None) or w.state.nthreads)
    except Exception:  # not on a worker: all cores
        threads = None
    with tempfile.TemporaryDirectory(prefix="spinbench_shard_") as d:
        _spinbench.sweep_run(text, d, index, count, threads)
        return {p.name: p.read_bytes() for p in pathlib.Path(d).iterdir() if p.is_file()}


def sweep(
    config: Union[str, PathLike] = "default",
    *,
    out: Optional[PathLike] = None,
    client: Any = None,
    shards: Optional[int] = None,
    threads: Optional[int] = None,
    report: bool = True,
) -> Sweep:
    """``spinbench sweep``: the bench over a config's grid.

    ``config`` is a path, TOML text, or an embedded name (``"default"``,
    ``"quick"``, ``"fast-spin"``). ``out`` is the folder (default: a new
    temporary one); a folder holding part of the same sweep is resumed.

    With ``client`` a ``dask.distributed.Client``, the cells are split into
    ``shards`` (default: one per worker), each shard runs on a worker and
    returns its files, and the shards are merged here with the CLI's
    merge, which refuses an incomplete set. The default count is the
    workers connected when ``sweep`` is called: on a cluster that starts
    its jobs over time, ``client.wait_for_workers(n)`` first. The tables are bit-identical
    to a one-machine run's.

    >>> import spinbench
    >>> s = spinbench.sweep("quick")
    >>> len(s.cells) > 0 and set(s.trials.method) >= {"auto"}
    True
    """
    text = _sweep_text(config)
    folder = pathlib.Path(out) if out is not None else pathlib.Path(tempfile.mkdtemp(prefix="spinbench_sweep_"))
    try:
        if client is None:
            _spinbench.sweep_run(text, os.fspath(folder), 0, 1, threads)
        else:
            if shards is None:
                # One shard per worker connected now (a cluster still
                # starting is waited for until its first worker).
                if not client.scheduler_info().get("workers"):
                    client.wait_for_workers(1)
                shards = len(client.scheduler_info().get("workers", {}))
            n = shards
            if n < 1:
                raise ValueError(f"shards must be >= 1, got {n}")
            futures = [client.submit(_sweep_shard, text, i, n, pure=False) for i in range(n)]
            results = client.gather(futures)
            dirs = []
            for i, files in enumerate(results):
                d = folder / "shards" / f"{i}_of_{n}"
                d.mkdir(parents=True, exist_ok=True)
                for name, data in files.items():
                    (d / name).write_bytes(data)
                dirs.append(os.fspath(d))
            _spinbench.sweep_merge(dirs, os.fspath(folder), False)
        if report:
            _spinbench.sweep_report(os.fspath(folder))
    except SpinbenchError as e:
        raise SpinbenchError(e.args[0] if e.args else str(e)) from None
    return Sweep(
        cells=pd.read_csv(folder / "cells.csv"),
        trials=pd.read_csv(folder / "trials.csv"),
        folder=folder,
    )


@dataclasses.dataclass
class Advice:
    """What ``spinbench advise`` found for a rig (see :func:`advise`)."""

    #: One row per setup tried (method, stickers, diameter_mm, success and
    #: its 95 % interval, correct, confidently_wrong, coverage, errors).
    setups: pd.DataFrame
    #: The recommended setup's row, or None (then ``reason`` says why).
    recommendation: Optional[dict[str, Any]]
    #: Why nothing is recommended (None when something is).
    reason: Optional[str]
    #: The recommended setup measured again on fresh trials (another seed,
    #: twice the trials), with the same keys as its row: what to expect
    #: of it. None without a recommendation.
    confirmed: Optional[dict[str, Any]]
    #: The speeds the focused sweep tried, degrees per frame.
    speeds_deg_per_frame: list[float]
    #: What the lens costs the orthographic lift (distance_radii,
    #: focal_px, orthographic_error, frames_per_turn), when its distance
    #: was given.
    lens: Optional[dict[str, float]]


def advise(
    sphere_diameter_mm: float,
    px_per_mm: float,
    fps: float,
    max_rpm: float,
    *,
    noise: float = 2.0,
    axis: tuple[float, float] = (0.0, 90.0),
    trials: int = 8,
    marker_color: Optional[str] = None,
    ball_color: Optional[str] = None,
    background: str = "any",
    blur: str = "any",
    working_distance_mm: Optional[float] = None,
    lens_mm: Optional[float] = None,
    pixel_um: Optional[float] = None,
    jpeg_quality: Optional[int] = None,
) -> Advice:
    """``spinbench advise``: which stickers to glue on for a rig, from a
    focused sweep in the rig's looks (the arguments are the CLI's flags).

    >>> import spinbench
    >>> a = spinbench.advise(40, 2.5, 1000, 1000, trials=2, marker_color="red",
    ...                      background="plain", blur="none")
    >>> {"method", "stickers", "success"} <= set(a.setups.columns)
    True
    >>> a.recommendation is not None or bool(a.reason)
    True
    """
    d = _spinbench.advise(
        float(sphere_diameter_mm),
        float(px_per_mm),
        float(fps),
        float(max_rpm),
        float(noise),
        (float(axis[0]), float(axis[1])),
        int(trials),
        marker_color,
        ball_color,
        background,
        blur,
        working_distance_mm,
        lens_mm,
        pixel_um,
        jpeg_quality,
    )
    setups = pd.DataFrame(d["setups"])
    i = d["recommendation"]
    return Advice(
        setups=setups,
        recommendation=None if i is None else dict(d["setups"][i]),
        reason=d["reason"],
        confirmed=None if d["confirmed"] is None else dict(d["confirmed"]),
        speeds_deg_per_frame=list(d["speeds_deg_per_frame"]),
        lens=d["lens"],
    )
