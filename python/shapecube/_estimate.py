"""``shapecube.estimate``: the centroiding methods of ``analyze`` on numpy images."""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, NamedTuple, Optional, Union

import numpy as np

from . import _native

_DTYPES = (np.uint8, np.uint16, np.float32, np.float64)


class MethodInfo(NamedTuple):
    """One method of ``analyze``: its name, ``"paper"`` or ``"variant"``, and what it does."""

    name: str
    form: str
    description: str


def methods() -> list[MethodInfo]:
    """Every method ``estimate`` (and ``analyze --methods``) accepts, with its form."""
    return [MethodInfo(*m) for m in _native.methods()]


@dataclass(frozen=True)
class Estimate:
    """A method's answer, in image coordinates (pixel centres at i + 0.5): the centre
    ``u``, ``v``; ``radius`` (px) and ``range`` (scene units) where the method and the context
    give them, else None; ``cee`` against the sidecar's true centre, if it has one;
    ``background`` the level CoB and IWC subtracted; ``seconds`` the method's run time."""

    method: str
    u: float
    v: float
    radius: Optional[float]
    range: Optional[float]
    cee: Optional[float]
    background: Optional[float]
    seconds: float


def _sidecar_json(sidecar: Any) -> tuple[Optional[str], str]:
    if sidecar is None:
        return None, "<sidecar>"
    if isinstance(sidecar, Mapping):
        return json.dumps(sidecar), "<dict>"
    if isinstance(sidecar, (str, os.PathLike)):
        path = Path(sidecar)
        try:
            return path.read_text(), str(path)
        except OSError as e:
            raise OSError(f"{path}: {e.strerror}") from None
    raise TypeError(f"sidecar must be a dict, a path or None, not {type(sidecar).__name__}")


def estimate(
    image: np.ndarray,
    method: str,
    sidecar: Union[Mapping[str, Any], str, "os.PathLike[str]", None] = None,
    *,
    background: Optional[float] = None,
    phase_deg: Optional[float] = None,
    azimuth_deg: Optional[float] = None,
    f_px: Optional[float] = None,
    body_radius: Optional[float] = None,
    shape_model: Union[str, "os.PathLike[str]", None] = None,
) -> Estimate:
    """Runs ``method`` (see :func:`methods`) on a 2-D ``uint8``, ``uint16``, ``float32`` or
    ``float64`` image (row 0 at the top), with the lighting, focal length and body size of
    ``sidecar`` (a render's sidecar dict or a sidecar file) and ``analyze``'s overrides.

    Gives the numbers ``analyze --json`` gives for the same pixels. Another dtype or a shape
    that is not 2-D is a TypeError; an unknown method a ValueError; a method that declines
    (blank, touching the border, NaN pixels, an empty image, ...) raises
    :class:`shapecube.Refusal` with its code. ``shape_model`` is the mesh file ``cbc``
    correlates with, rendered at the sidecar's geometry (a sidecar without the body's attitude
    is a ValueError)."""
    if not isinstance(image, np.ndarray):
        raise TypeError(f"image must be a numpy array, not {type(image).__name__}")
    if image.dtype not in _DTYPES:
        raise TypeError(
            f"image dtype must be uint8, uint16, float32 or float64, not {image.dtype}"
        )
    if image.ndim != 2:
        raise TypeError(f"image must be 2-D (height, width), got shape {image.shape}")
    if not isinstance(method, str):
        raise TypeError(f"method must be a str, not {type(method).__name__}")
    pixels = np.ascontiguousarray(image, dtype=np.float32)
    text, label = _sidecar_json(sidecar)
    record = json.loads(
        _native.estimate(
            pixels,
            method,
            sidecar_json=text,
            sidecar_label=label,
            background=background,
            phase_deg=phase_deg,
            azimuth_deg=azimuth_deg,
            f_px=f_px,
            body_radius=body_radius,
            shape_model=None if shape_model is None else os.fspath(shape_model),
        )
    )
    return Estimate(
        method=record["method"],
        u=record["u"],
        v=record["v"],
        radius=record["radius_px"],
        range=record["range"],
        cee=record["cee_px"],
        background=record["background"],
        seconds=record["seconds"],
    )
