"""What the study scripts share: a study spec made runnable from anywhere, a run of it, and a
run's results."""

import csv
import json
import pathlib
import re
import subprocess

ROOT = pathlib.Path(__file__).resolve().parents[2]


def write_runnable(text, path):
    """Writes spec `text` to `path` with its shapes directory made absolute; returns `path`."""
    shapes = (ROOT / "scenes" / "shapes").as_posix()
    text = re.sub(r'^shapes = ".*"', f'shapes = "{shapes}"', text, count=1, flags=re.M)
    path.write_text(text)
    return path


def run_setting(study, spec, run_dir, only, views, quiet=False):
    """`study run SPEC --out RUN_DIR --only ONLY --views VIEWS` (its output dropped when `quiet`),
    the run's `cube` a link to the `cube` beside `run_dir` that every setting shares (rendered
    once); returns the run's results (`results_of`) and its renders' sidecars."""
    run_dir.mkdir(exist_ok=True)
    cube = run_dir / "cube"
    if not cube.exists():
        (run_dir.parent / "cube").mkdir(exist_ok=True)
        cube.symlink_to(run_dir.parent / "cube", target_is_directory=True)
    subprocess.run(
        [study, "run", str(spec), "--out", str(run_dir), "--only", only, "--views", views],
        check=True, stdout=subprocess.DEVNULL if quiet else None,
    )
    sidecars = [json.loads(p.read_text()) for p in (run_dir / "renders").glob("*.json")]
    return results_of(run_dir / "results.csv"), sidecars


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
