"""shapecube from Python: render small-body scenes, run the centroiding methods on numpy
images and run or load centroiding studies.

>>> import shapecube
>>> r = shapecube.render("scenes/sphere-lambert-p030.toml")
>>> shapecube.estimate(r.dn, "cob", sidecar=r.sidecar).u
"""

from __future__ import annotations

from . import study
from ._errors import Refusal, SceneError, StudyError
from ._estimate import Estimate, MethodInfo, estimate, methods
from ._render import Render, render

__all__ = [
    "Estimate",
    "MethodInfo",
    "Refusal",
    "Render",
    "SceneError",
    "StudyError",
    "estimate",
    "methods",
    "render",
    "study",
]
