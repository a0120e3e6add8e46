"""``shapecube.render``: a scene rendered in memory, as ``render-scene`` renders it."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any, Callable, Mapping, Optional, Union

import numpy as np

from . import _native
from ._progress import render_reporter

Scene = Union[str, "os.PathLike[str]", Mapping[str, Any]]


class Render:
    """A rendered image: ``radiance`` (float32, (height, width), a view of the renderer's own
    buffer), ``dn`` (the sensor's digital numbers, uint8 or uint16), ``sidecar`` (the ground
    truth ``render-scene`` writes as ``NAME.json``) and the ``depth``, ``normals`` and ``mask``
    layers when the scene's ``[output]`` asks for them (else None). The arrays are read-only."""

    def __init__(self, native: _native.NativeRender) -> None:
        self._native = native
        self._sidecar: Optional[dict[str, Any]] = None

    @property
    def name(self) -> str:
        """The scene's name, the stem of its files."""
        return self._native.name

    @property
    def radiance(self) -> np.ndarray:
        """Radiance, W/(m²·sr), float32, shape (height, width)."""
        return self._native.radiance

    @property
    def dn(self) -> np.ndarray:
        """Digital numbers: uint8 for sensors of up to 8 bits, else uint16."""
        return self._native.dn

    @property
    def depth(self) -> Optional[np.ndarray]:
        """Distance to the first hit through each pixel centre (inf on background)."""
        return self._native.depth

    @property
    def normals(self) -> Optional[np.ndarray]:
        """World shading normal at each pixel centre's hit, shape (height, width, 3)."""
        return self._native.normals

    @property
    def mask(self) -> Optional[np.ndarray]:
        """Fraction of each pixel's samples whose camera ray hit the body."""
        return self._native.mask

    @property
    def sidecar(self) -> dict[str, Any]:
        """The sidecar (``NAME.json``) as a dict."""
        if self._sidecar is None:
            self._sidecar = json.loads(self._native.sidecar_json)
        return self._sidecar

    @property
    def warnings(self) -> list[str]:
        """The render's warnings (open mesh, blank image, saturated pixels)."""
        return self._native.warnings

    def save(self, dir: Union[str, "os.PathLike[str]"]) -> list[Path]:
        """Writes ``NAME.exr``, ``NAME.png`` (or ``.jpg``) and ``NAME.json`` into ``dir``, the
        files ``render-scene --out dir`` writes, each atomically; returns their paths."""
        return [Path(p) for p in self._native.save(os.fspath(dir))]

    @classmethod
    def load(cls, dir: Union[str, "os.PathLike[str]"], name: str) -> "Render":
        """The render ``dir/NAME.exr`` + ``NAME.png`` (or ``.jpg``) + ``NAME.json`` written by
        ``render-scene``, a study or :meth:`save` (without the depth, normal and mask layers)."""
        return cls(_native.load_render(os.fspath(dir), name))

    def __repr__(self) -> str:
        h, w = self.radiance.shape
        return f"<shapecube.Render {self.name!r} {w}×{h} dn {self.dn.dtype}>"


def _scene_source(scene: Scene) -> tuple[str, str, str]:
    """(kind, source, label) of a scene given as a path, TOML text or a dict."""
    if isinstance(scene, Mapping):
        try:
            text = json.dumps(scene, default=_json_default)
        except (TypeError, ValueError) as e:
            raise TypeError(f"scene dict: {e}") from None
        return "json", text, "<dict>"
    if isinstance(scene, os.PathLike):
        return "path", os.fspath(scene), ""
    if isinstance(scene, str):
        if "\n" in scene or "=" in scene:
            return "toml", scene, "<string>"
        return "path", scene, ""
    raise TypeError(
        f"scene must be a path, TOML text or a dict of scene keys, not {type(scene).__name__}"
    )


def _json_default(value: Any) -> Any:
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"{type(value).__name__} is not a scene value")


def render(
    scene: Scene,
    *,
    threads: Optional[int] = None,
    spp: Optional[int] = None,
    progress: Union[bool, Callable[[int, int], Any], None] = None,
) -> Render:
    """Renders ``scene`` (a scene TOML file's path, TOML text, or a dict of the same keys;
    relative mesh paths of text and dicts are taken from the working directory) in memory.

    ``threads`` worker threads (default: one per core; the image does not depend on it),
    ``spp`` samples per pixel instead of the scene's, ``progress`` a callable
    ``progress(done, total)`` (pixel passes) or True for a tqdm bar. The GIL is released while
    rendering; Ctrl-C stops the render (each thread at its next tile row) and raises KeyboardInterrupt.
    A bad scene raises :class:`shapecube.SceneError` with ``render-scene``'s message."""
    kind, source, label = _scene_source(scene)
    if threads is not None and (not isinstance(threads, int) or threads < 1):
        raise ValueError(f"threads must be a positive integer, got {threads!r}")
    if spp is not None and not isinstance(spp, int):
        raise TypeError(f"spp must be an integer, got {type(spp).__name__}")
    callback, close = render_reporter(progress, label or os.path.basename(source))
    try:
        native = _native.render(kind, source, label, threads=threads, spp=spp, progress=callback)
    finally:
        close()
    return Render(native)
