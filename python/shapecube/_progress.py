"""Progress reporting: a callable given by the caller, or a tqdm bar for ``progress=True``."""

from __future__ import annotations

from typing import Any, Callable, Optional


def render_reporter(progress: Any, label: str) -> tuple[Optional[Callable[[int, int], None]], Callable[[], None]]:
    """The ``(done, total)`` callable to give the renderer, and what to call when it ends."""
    if progress is None or progress is False:
        return None, lambda: None
    if progress is True:
        bar = _tqdm()(total=None, desc=label, unit="px", unit_scale=True, leave=False)

        def update(done: int, total: int) -> None:
            if bar.total != total:
                bar.total = total
            bar.update(done - bar.n)

        return update, bar.close
    return _given(progress)


def study_reporter(progress: Any) -> tuple[Optional[Callable[[str, int, int], None]], Callable[[], None]]:
    """The ``(stage, done, total)`` callable to give a study run, and what to call when it ends."""
    if progress is None or progress is False:
        return None, lambda: None
    if progress is True:
        bar = _tqdm()(total=None, unit="image", leave=False)

        def update(stage: str, done: int, total: int) -> None:
            if bar.desc != stage:
                bar.set_description(stage)
                bar.reset(total=total or None)
            if total and bar.total != total:
                bar.total = total
            bar.update(done - bar.n)

        return update, bar.close
    return _given(progress)


def _tqdm() -> Any:
    """tqdm's bar class, or an ImportError saying how to get it."""
    try:
        from tqdm.auto import tqdm  # type: ignore[import-untyped]
    except ImportError as e:
        raise ImportError("progress=True needs tqdm (pip install tqdm)") from e
    return tqdm


def _given(progress: Any) -> tuple[Any, Callable[[], None]]:
    """The caller's own callable, or a TypeError for anything else."""
    if callable(progress):
        return progress, lambda: None
    raise TypeError(f"progress must be a callable, True, False or None, not {type(progress).__name__}")
