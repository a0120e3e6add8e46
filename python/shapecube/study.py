"""Studies from Python: ``run`` is ``study run`` (with ``--shard K/N`` for running the shards
of one study as separate tasks, e.g. of ``dask.distributed``), ``report`` is ``study report``
(merging shards), and ``load`` reads a study's output directory into pandas and numpy."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Iterable, Optional, Sequence, Union

import numpy as np

from . import _native
from ._errors import StudyError
from ._progress import study_reporter
from ._render import Render

if TYPE_CHECKING:
    import pandas as pd  # type: ignore[import-untyped]

PathLike = Union[str, "os.PathLike[str]"]

#: Cells along each axis of the shape cube (layer, row, column, each from 1).
CUBE_SIZE = 9

#: The columns of ``results.csv`` and their pandas dtypes (``kind`` etc. are strings).
RESULT_COLUMNS: dict[str, str] = {
    "model": "string",
    "layer": "int64",
    "row": "int64",
    "column": "int64",
    "name": "string",
    "kind": "string",
    "view": "string",
    "method": "string",
    "paper_form": "bool",
    "u": "float64",
    "v": "float64",
    "com_u": "float64",
    "com_v": "float64",
    "cee_px": "float64",
    "cee_rel": "float64",
    "radius_px": "float64",
    "range": "float64",
    "true_range": "float64",
    "bounding_radius_px": "float64",
    "refusal": "string",
    "refusal_message": "string",
    "chosen_method": "string",
    "predicted_cell": "string",
}


def _coords_text(only: Union[str, Iterable[Sequence[int]], None]) -> Optional[str]:
    if only is None or isinstance(only, str):
        return only
    return ",".join("-".join(str(int(c)) for c in coord) for coord in only)


def _views_text(views: Union[str, Iterable[str], None]) -> Optional[str]:
    if views is None or isinstance(views, str):
        return views
    return ",".join(views)


def _shard_text(shard: Union[str, tuple[int, int], None]) -> Optional[str]:
    if shard is None or isinstance(shard, str):
        return shard
    index, count = shard
    return f"{int(index)}/{int(count)}"


def run(
    spec: PathLike,
    out: PathLike,
    quick: bool = False,
    only: Union[str, Iterable[Sequence[int]], None] = None,
    views: Union[str, Iterable[str], None] = None,
    shard: Union[str, tuple[int, int], None] = None,
    *,
    threads: Optional[int] = None,
    progress: Union[bool, Callable[[str, int, int], Any], None] = None,
) -> Optional["Study"]:
    """``study run SPEC --out OUT``: the whole study (cube, renders, methods, tables, plots,
    report), resuming whatever is current in ``out``.

    ``only`` selects models by cube coordinates (``"1-5-5,9-5-5"`` or ``[(1, 5, 5), ...]``),
    ``views`` views (``"x,y"`` or ``["x", "y"]``), ``shard`` one shard ``(K, N)`` or ``"K/N"``
    (K from 0: its rows go to ``out/shards/K-of-N.json``; merge the shards with
    :func:`report`), ``threads`` the worker threads, ``progress`` a callable
    ``progress(stage, images_done, images_total)`` or True for a tqdm bar.

    Returns the loaded :class:`Study`, or None for a shard (which writes no tables). A bad spec
    or a failed image raises :class:`shapecube.StudyError`."""
    callback, close = study_reporter(progress)
    try:
        _native.study_run(
            os.fspath(spec),
            os.fspath(out),
            quick=bool(quick),
            only=_coords_text(only),
            views=_views_text(views),
            shard=_shard_text(shard),
            threads=threads,
            progress=callback,
        )
    finally:
        close()
    if shard is not None:
        return None
    return load(out, spec=spec)


def report(
    dirs: Union[PathLike, Sequence[PathLike]],
    out: Optional[PathLike] = None,
    *,
    spec: Optional[PathLike] = None,
    threads: Optional[int] = None,
    progress: Union[bool, Callable[[str, int, int], Any], None] = None,
) -> "Study":
    """``study report DIR… --out OUT``: merges the shard files of one run found in ``dirs``
    into the tables, plots and report of one run, in ``out`` (default: the first directory);
    a missing or foreign shard raises :class:`shapecube.StudyError`. Returns the merged
    :class:`Study`."""
    if isinstance(dirs, (str, os.PathLike)):
        dirs = [dirs]
    paths = [os.fspath(d) for d in dirs]
    if not paths:
        raise StudyError("no shard directories given")
    target = os.fspath(out) if out is not None else paths[0]
    callback, close = study_reporter(progress)
    try:
        _native.study_report(paths, target, threads=threads, progress=callback)
    finally:
        close()
    return load(target, spec=spec)


class Study:
    """A study's output directory: ``results`` (``results.csv`` as a typed DataFrame),
    ``error_cube``, ``final_cube``, ``image`` (a render of ``renders/``) and ``spec``."""

    def __init__(self, out: PathLike, spec: Optional[dict[str, Any]]) -> None:
        self.out = Path(out)
        self.spec = spec
        """The study spec (as read by ``study``), when known: the one given to :func:`load`,
        or the one recorded in the run's shard files; else None."""
        self._results: Optional["pd.DataFrame"] = None
        self._error_cubes: Optional[list[dict[str, Any]]] = None
        self._final_cube: Optional[dict[str, Any]] = None

    def __repr__(self) -> str:
        return f"<shapecube.study.Study {str(self.out)!r}>"

    @property
    def results(self) -> "pd.DataFrame":
        """One row per model × view × method (``results.csv``), with typed columns
        (:data:`RESULT_COLUMNS`): numbers as float64 (NaN where a method gives none), cube
        coordinates as int64, ``paper_form`` as bool, the rest as strings (``<NA>`` for no
        refusal)."""
        if self._results is None:
            import pandas as pd  # type: ignore[import-untyped]

            path = self.out / "results.csv"
            frame = pd.read_csv(
                path,
                dtype={k: v for k, v in RESULT_COLUMNS.items() if v != "bool"},
                true_values=["true"],
                false_values=["false"],
                keep_default_na=False,
                na_values={k: [""] for k, v in RESULT_COLUMNS.items() if v != "bool"},
            )
            missing = [c for c in RESULT_COLUMNS if c not in frame.columns]
            if missing:
                raise StudyError(f"{path}: missing columns {', '.join(missing)}")
            frame["paper_form"] = frame["paper_form"].astype("bool")
            self._results = frame
        return self._results

    def _json(self, name: str) -> Any:
        path = self.out / name
        try:
            return json.loads(path.read_text())
        except OSError as e:
            raise StudyError(f"{path}: {e.strerror}") from None
        except json.JSONDecodeError as e:
            raise StudyError(f"{path}: not valid JSON: {e}") from None

    @property
    def features(self) -> "pd.DataFrame":
        """The shape features of every image (``features.csv``: ``model``, ``view``, ``layer``,
        ``row``, ``column`` and one float64 column per feature), written when the study runs
        ``auto`` or ``auto-all``."""
        import pandas as pd  # type: ignore[import-untyped]

        path = self.out / "features.csv"
        if not path.is_file():
            raise StudyError(f"{path}: no features (the study ran no selection method)")
        return pd.read_csv(path, dtype={"model": "string", "view": "string"})

    @property
    def selection(self) -> list[dict[str, Any]]:
        """The evaluation of ``auto`` and ``auto-all`` (``selection.json``): per method, each
        contender's figures per layer and overall, the confusion table and the choices."""
        path = self.out / "selection.json"
        if not path.is_file():
            raise StudyError(f"{path}: no selection evaluation (the study ran no selection method)")
        return self._json("selection.json")

    @property
    def methods(self) -> list[str]:
        """The methods with an error cube, in the study's order."""
        if self._error_cubes is None:
            self._error_cubes = self._json("error_cubes.json")
        seen: list[str] = []
        for cube in self._error_cubes:
            if cube["method"] not in seen:
                seen.append(cube["method"])
        return seen

    def error_cube(self, method: str, view: Optional[str] = "mean", relative: bool = False) -> np.ndarray:
        """The error cube of ``method`` in ``view`` (``"x"``, ``"y"``, ``"z"``, or ``"mean"``
        over the views): a 9×9×9 float64 array indexed [layer-1, row-1, column-1] of the CEE in
        pixels (``relative=True``: as a fraction of the bounding radius), NaN where the cube
        has no model or the method refused."""
        if self._error_cubes is None:
            self._error_cubes = self._json("error_cubes.json")
        wanted = None if view in (None, "mean") else view
        for cube in self._error_cubes:
            if cube["method"] == method and cube["view"] == wanted:
                values = np.full((CUBE_SIZE,) * 3, np.nan)
                key = "cee_rel" if relative else "cee_px"
                for cell in cube["cells"]:
                    layer, row, column = cell["coords"]
                    if cell[key] is not None:
                        values[layer - 1, row - 1, column - 1] = cell[key]
                return values
        known = ", ".join(self.methods)
        raise KeyError(f"no error cube for method {method!r} and view {view!r} (methods: {known})")

    def final_cube(self, over: str = "paper", value: str = "best") -> np.ndarray:
        """The final cube over the paper's methods (``over="paper"``) or all methods
        (``"all"``): a 9×9×9 array indexed [layer-1, row-1, column-1] of ``value``: ``"best"``
        (object array of method names, None where there is no model), or ``"best_cee_px"`` /
        ``"margin_px"`` (float64, NaN where there is no model)."""
        if over not in ("paper", "all"):
            raise ValueError(f"over must be 'paper' or 'all', not {over!r}")
        if value not in ("best", "best_cee_px", "margin_px"):
            raise ValueError(f"value must be 'best', 'best_cee_px' or 'margin_px', not {value!r}")
        if self._final_cube is None:
            self._final_cube = self._json("final_cube.json")
        cells = self._final_cube["paper_methods" if over == "paper" else "all_methods"]
        if value == "best":
            cube: np.ndarray = np.full((CUBE_SIZE,) * 3, None, dtype=object)
        else:
            cube = np.full((CUBE_SIZE,) * 3, np.nan)
        for cell in cells:
            layer, row, column = cell["coords"]
            got = cell[value]
            cube[layer - 1, row - 1, column - 1] = np.nan if got is None and value != "best" else got
        return cube

    def image_names(self) -> list[str]:
        """The renders of ``renders/`` (``l-r-c_view``), sorted."""
        return sorted(p.stem for p in (self.out / "renders").glob("*.exr"))

    def image(self, name: str) -> Render:
        """The render ``renders/NAME`` (e.g. ``"1-5-5_x"``) as a :class:`shapecube.Render`
        (radiance from the EXR, digital numbers from the PNG or JPEG, the sidecar)."""
        return Render.load(self.out / "renders", name)


def _shard_spec(out: Path) -> Optional[dict[str, Any]]:
    for path in sorted((out / "shards").glob("*-of-*.json")):
        try:
            return json.loads(path.read_text()).get("spec")
        except (OSError, json.JSONDecodeError):
            continue
    return None


def load(out: PathLike, spec: Optional[PathLike] = None) -> Study:
    """The study in output directory ``out`` (of ``study run``, ``study report`` or
    :func:`run`); ``spec`` the study spec it was run from, read for :attr:`Study.spec`."""
    path = Path(out)
    if not (path / "results.csv").is_file():
        raise StudyError(f"{path}: no results.csv (not a study's output directory, or only shards)")
    spec_dict = json.loads(_native.study_spec(os.fspath(spec))) if spec is not None else _shard_spec(path)
    return Study(path, spec_dict)
