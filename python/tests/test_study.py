"""shapecube.study: a --quick run, its tables as pandas and numpy, the CLI's bytes, shards on
a dask LocalCluster, and bad input."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest
import shapecube
from conftest import ROOT, run_tool

SPEC = ROOT / "scenes" / "studies" / "paper.toml"
ONLY = "1-5-5,9-5-5"
TABLES = ("results.csv", "error_cubes.csv", "final_cube.csv", "results.json", "error_cubes.json", "final_cube.json")


@pytest.fixture(scope="module")
def quick(tmp_path_factory: pytest.TempPathFactory) -> shapecube.study.Study:
    out = tmp_path_factory.mktemp("study") / "quick"
    seen: list[tuple[str, int, int]] = []
    study = shapecube.study.run(SPEC, out, quick=True, only=ONLY, progress=lambda *p: seen.append(p))
    assert study is not None
    assert seen and any(stage for stage, _, _ in seen)
    return study


def test_results_are_typed(quick: shapecube.study.Study) -> None:
    r = quick.results
    assert len(r) > 0
    assert set(r["model"]) == {"1-5-5", "9-5-5"}
    assert r["layer"].dtype == np.int64 and r["paper_form"].dtype == bool
    for column in ("u", "v", "cee_px", "cee_rel", "radius_px", "range"):
        assert r[column].dtype == np.float64, column
    assert r["method"].dtype.kind in "OUT" or str(r["method"].dtype) in ("string", "str")
    assert r.loc[r["method"] == "cob", "radius_px"].isna().all()
    assert r.loc[r["method"] == "ef", "radius_px"].notna().any()
    assert quick.spec is not None and "cube" in quick.spec


def test_error_cube_and_final_cube(quick: shapecube.study.Study) -> None:
    cube = quick.error_cube("cob")
    assert cube.shape == (9, 9, 9)
    assert np.isfinite(cube[0, 4, 4]) and np.isfinite(cube[8, 4, 4])
    assert np.isnan(cube).sum() == 9**3 - 2
    r = quick.results
    cob = r[(r["method"] == "cob") & (r["model"] == "1-5-5")]
    assert cube[0, 4, 4] == pytest.approx(cob["cee_px"].mean(), rel=1e-12)
    x = quick.error_cube("cob", view="x")
    assert x[0, 4, 4] == cob.loc[cob["view"] == "x", "cee_px"].item()
    best = quick.final_cube()
    assert best.shape == (9, 9, 9) and best[0, 4, 4] in quick.methods and best[1, 1, 1] is None
    assert np.isnan(quick.final_cube(value="margin_px")[1, 1, 1])
    with pytest.raises(KeyError, match="nope"):
        quick.error_cube("nope")


def test_selection_rows_are_the_chosen_methods(quick: shapecube.study.Study) -> None:
    r = quick.results
    auto = r[r["method"] == "auto"]
    assert len(auto) == 6 and auto["chosen_method"].notna().all()
    for _, row in auto.iterrows():
        chosen = r[(r["model"] == row["model"]) & (r["view"] == row["view"]) & (r["method"] == row["chosen_method"])]
        assert chosen["cee_px"].item() == row["cee_px"]
        # Leave-one-base-out: both models are bases, so each is judged by the other.
        assert row["predicted_cell"] != row["model"]
    features = quick.features
    assert len(features) == 6 and (features["elongation"] >= 1.0).all()
    assert {e["method"] for e in quick.selection} == {"auto", "auto-all"}


def test_image_is_the_render(quick: shapecube.study.Study) -> None:
    names = quick.image_names()
    assert "1-5-5_x" in names
    r = quick.image("1-5-5_x")
    assert r.radiance.dtype == np.float32 and r.dn.shape == r.radiance.shape
    row = quick.results
    row = row[(row["model"] == "1-5-5") & (row["view"] == "x") & (row["method"] == "cob")]
    e = shapecube.estimate(r.dn, "cob", sidecar=r.sidecar)
    assert (e.u, e.v) == (row["u"].item(), row["v"].item())


def test_tables_equal_the_clis(quick: shapecube.study.Study, tmp_path: Path) -> None:
    out = tmp_path / "cli"
    run_tool("study", "run", SPEC, "--out", out, "--quick", "--only", ONLY)
    for name in TABLES:
        assert (out / name).read_bytes() == (quick.out / name).read_bytes(), name


def load_example():
    path = ROOT / "python" / "examples" / "dask_shards.py"
    spec = importlib.util.spec_from_file_location("dask_shards", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_dask_shards_merge_to_one_run(quick: shapecube.study.Study, tmp_path: Path) -> None:
    from dask.distributed import Client, LocalCluster

    example = load_example()
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        with Client(cluster) as client:
            merged = example.run_on_cluster(client, SPEC, tmp_path / "sharded", shards=3, quick=True, only=ONLY)
    assert sorted(p.name for p in (merged.out / "shards").iterdir()) == [f"{k}-of-3.json" for k in range(3)]
    for name in TABLES:
        assert (merged.out / name).read_bytes() == (quick.out / name).read_bytes(), name
    assert merged.results.equals(quick.results)


def test_bad_study_input(tmp_path: Path) -> None:
    with pytest.raises(shapecube.StudyError, match="absent.toml"):
        shapecube.study.run(tmp_path / "absent.toml", tmp_path / "out")
    with pytest.raises(shapecube.StudyError, match="shard"):
        shapecube.study.run(SPEC, tmp_path / "out", quick=True, shard="3/2")
    with pytest.raises(shapecube.StudyError, match="only"):
        shapecube.study.run(SPEC, tmp_path / "out", quick=True, only="0-0-0")
    with pytest.raises(shapecube.StudyError, match="views"):
        shapecube.study.run(SPEC, tmp_path / "out", quick=True, views="w")
    with pytest.raises(shapecube.StudyError, match="results.csv"):
        shapecube.study.load(tmp_path)
    with pytest.raises(shapecube.StudyError):
        shapecube.study.report(tmp_path)
