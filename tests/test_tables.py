"""The README's result, protocol and speed tables are rendered by one script (``docs/generate_tables.py``) from the
stored main job (``docs/results/main_job.json``), and the main job of the code under test measures the stored figures
again: the tables cannot drift from the code."""

import importlib.util
import json
import math
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _tables():
    spec = importlib.util.spec_from_file_location("generate_tables", ROOT / "docs" / "generate_tables.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_readme_tables_are_rendered_from_the_stored_main_job():
    gt = _tables()
    stored = json.loads(gt.STORED.read_text())
    readme = (ROOT / "README.md").read_text()
    assert gt.render(readme, stored) == readme, "README tables drifted: run `python docs/generate_tables.py`"
    # the script writes every table it knows, and a table's figures are the stored run's (one spot check per table)
    for name in gt.TABLES:
        assert f"<!-- table:{name}:begin -->" in readme
    assert f"{stored['stages']['fly_1cycle']['average_net_power_W']:.1f} W" in readme
    assert stored["run_id"] in readme


def test_render_fails_without_the_markers():
    gt = _tables()
    stored = json.loads(gt.STORED.read_text())
    with pytest.raises(SystemExit, match="table:results"):
        gt.render("# a README without tables\n", stored)


def _numbers(d, path=""):
    """Every number and flag of a nested summary, by its path (wall and CPU times and ids left out: they are the
    machine's, not the model's)."""
    skip = {"wall_s", "cpu_s", "real_time_factor", "wall_s_per_stage", "run_id", "git_revision", "package_versions",
            "model_file"}
    if isinstance(d, dict):
        for k, v in d.items():
            if k not in skip:
                yield from _numbers(v, f"{path}/{k}")
    elif isinstance(d, list):
        for i, v in enumerate(d):
            yield from _numbers(v, f"{path}[{i}]")
    else:
        yield path, d


@pytest.mark.acceptance
def test_the_main_job_of_this_code_measures_the_stored_figures(main_job_dir):
    """The main job CI ran (or this test, once: ``main_job_dir``) against ``docs/results/main_job.json``: the same
    model, and every figure the tables print the same. Tolerance: the two runs are the same code (a code change that
    moves a figure must re-render the tables: that is what this test is for), so they differ only by another CPU's
    rounding, which the controlled flights damp (README: 2.4e-8 relative in net energy from restarting the solver)
    and the planner's stopping test bounds (~1e-6 of the optimum): rel 1e-4, and 1e-3 m / 1e-6 absolute for
    figures that are near zero (a closed cycle's tether offset, a trend, time beyond range)."""
    gt = _tables()
    stored = json.loads(gt.STORED.read_text())
    fresh = gt.store(main_job_dir)
    assert fresh["model_sha256"] == stored["model_sha256"]
    a, b = dict(_numbers(stored)), dict(_numbers(fresh))
    assert set(a) == set(b), set(a) ^ set(b)
    bad = []
    for k, v in a.items():
        w = b[k]
        if isinstance(v, (bool, str)) or v is None or isinstance(w, (bool, str)) or w is None:
            ok = v == w
        else:
            ok = math.isclose(v, w, rel_tol=1e-4, abs_tol=1e-3 if k.endswith("_m") or "_m[" in k else 1e-6)
        if not ok:
            bad.append((k, v, w))
    assert not bad, f"the main job no longer measures the README's tables (run `python docs/generate_tables.py " \
                    f"{main_job_dir}`): {bad[:8]}"
