"""Type stubs of the compiled module (python/src/lib.rs): each call is one
library call with the GIL released; tables cross as CSV text."""

from os import PathLike
from typing import Any, Optional, Sequence, Union

import numpy as np

DEFAULT_SCENE: str
MEASURE_HEADER: str
TRUTH_HEADER: str

class SpinbenchError(Exception):
    """args[0]: the CLI's message; args[1]: the rows measured before a bad
    frame, as CSV text."""

def measure_files(
    paths: Sequence[Union[str, PathLike[str]]],
    fps: float,
    settings: dict[str, Any],
    mm_per_px: Optional[float] = None,
) -> tuple[str, str, list[str]]: ...
def measure_array(
    frames: np.ndarray,
    fps: float,
    settings: dict[str, Any],
    times: Optional[Sequence[float]] = None,
    mm_per_px: Optional[float] = None,
) -> tuple[str, str]: ...

class Measurer:
    def __init__(self, fps: float, settings: dict[str, Any]) -> None: ...
    def push(
        self, frame: np.ndarray, time_s: Optional[float] = None, origin: Optional[tuple[float, float]] = None
    ) -> str: ...
    def finish(self) -> str: ...
    @property
    def frames(self) -> int: ...

def render(toml: str, name: Optional[str] = None, frames: Optional[int] = None) -> tuple[np.ndarray, str, str]: ...
def verify(toml: str, name: Optional[str], settings: dict[str, Any]) -> tuple[str, list[dict[str, Any]]]: ...
def embedded_sweep(name: str) -> Optional[str]: ...
def sweep_run(
    toml: str, out: Union[str, PathLike[str]], index: int = 0, count: int = 1, threads: Optional[int] = None
) -> tuple[int, int, int]: ...
def sweep_merge(
    dirs: Sequence[Union[str, PathLike[str]]], out: Union[str, PathLike[str]], partial: bool = False
) -> tuple[int, int, list[int]]: ...
def sweep_report(out: Union[str, PathLike[str]]) -> None: ...
def advise(
    sphere_diameter_mm: float,
    px_per_mm: float,
    fps: float,
    max_rpm: float,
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
) -> dict[str, Any]: ...
