"""The package's exceptions (raised by the compiled part, which looks them up here)."""

from __future__ import annotations


class SceneError(ValueError):
    """A scene that cannot be read or prepared: the text ``render-scene`` prints, naming the
    file (or ``<string>`` / ``<dict>``) and the key at fault."""


class Refusal(Exception):
    """A centroiding method declined to estimate: ``code`` is its stable code (``blank``,
    ``border``, ``invalid_image``, ...), ``message`` what ``analyze`` reports."""

    def __init__(self, code: str, message: str, method: str) -> None:
        super().__init__(f"{method}: {message} ({code})")
        self.code = code
        self.message = message
        self.method = method

    def __reduce__(self):  # picklable, so that it crosses Dask and multiprocessing
        return (Refusal, (self.code, self.message, self.method))


class StudyError(RuntimeError):
    """A study that could not run or merge (bad spec, missing shard, failed images)."""
