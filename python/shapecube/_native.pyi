"""The compiled part of shapecube (Rust, through pyo3): see the pure-Python wrappers."""

from collections.abc import Callable
from os import PathLike
from typing import Any, final

import numpy as np
import numpy.typing as npt

@final
class NativeRender:
    @property
    def name(self) -> str: ...
    @property
    def radiance(self) -> npt.NDArray[np.float32]: ...
    @property
    def dn(self) -> npt.NDArray[np.uint8] | npt.NDArray[np.uint16]: ...
    @property
    def depth(self) -> npt.NDArray[np.float32] | None: ...
    @property
    def mask(self) -> npt.NDArray[np.float32] | None: ...
    @property
    def normals(self) -> npt.NDArray[np.float32] | None: ...
    @property
    def sidecar_json(self) -> str: ...
    @property
    def warnings(self) -> list[str]: ...
    def save(self, dir: str | PathLike[str]) -> list[str]: ...

def render(
    kind: str,
    source: str,
    label: str,
    threads: int | None = None,
    spp: int | None = None,
    progress: Callable[[int, int], Any] | None = None,
) -> NativeRender: ...
def load_render(dir: str | PathLike[str], name: str) -> NativeRender: ...
def methods() -> list[tuple[str, str, str]]: ...
def estimate(
    image: npt.NDArray[np.float32],
    method: str,
    sidecar_json: str | None = None,
    sidecar_label: str = "<sidecar>",
    background: float | None = None,
    phase_deg: float | None = None,
    azimuth_deg: float | None = None,
    f_px: float | None = None,
    body_radius: float | None = None,
    name: str = "<array>",
    shape_model: str | PathLike[str] | None = None,
) -> str: ...
def study_run(
    spec: str | PathLike[str],
    out: str | PathLike[str],
    quick: bool = False,
    only: str | None = None,
    views: str | None = None,
    shard: str | None = None,
    threads: int | None = None,
    progress: Callable[[str, int, int], Any] | None = None,
) -> str: ...
def study_report(
    dirs: list[str],
    out: str | PathLike[str],
    threads: int | None = None,
    progress: Callable[[str, int, int], Any] | None = None,
) -> str: ...
def study_spec(path: str | PathLike[str]) -> str: ...
