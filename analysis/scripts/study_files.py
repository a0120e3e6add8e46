"""What the study scripts share: a study spec made runnable from anywhere, and a run's results."""

import csv
import pathlib
import re

ROOT = pathlib.Path(__file__).resolve().parents[2]


def write_runnable(text, path):
    """Writes spec `text` to `path` with its shapes directory made absolute; returns `path`."""
    shapes = (ROOT / "scenes" / "shapes").as_posix()
    text = re.sub(r'^shapes = ".*"', f'shapes = "{shapes}"', text, count=1, flags=re.M)
    path.write_text(text)
    return path


def results_of(path):
    """{(model, view, method): cee_px or None} of a run's `results.csv`."""
    with open(path, newline="") as f:
        return {
            (r["model"], r["view"], r["method"]): (float(r["cee_px"]) if r["cee_px"] else None)
            for r in csv.DictReader(f)
        }


def largest_difference(a, b, method):
    """The largest |CEE| difference of `method` between results `a` and `b` (both estimated)."""
    d = [abs(a[k] - b[k]) for k in b if k[2] == method and b[k] is not None
         and a.get(k) is not None]
    return max(d) if d else float("nan")
