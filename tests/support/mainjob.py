"""The main job's run folder for the acceptance tier: the newest ``logs/<run-id>/`` that ``kite-exudyn run`` wrote
from the code now in the tree, or a new one made by that same command.

CI runs the README's quick start (``pip install '.[test]' && kite-exudyn run``) in the fresh clone before the tests
(``.ci/run``), so there the folder exists and costs nothing to read. Elsewhere (a developer's tree, the lead's) the
acceptance tests run the main job once, exactly as the README says (``kite-exudyn run`` from the repository root,
~1.5-2 min on two cores), and later sessions at the same code find it. A folder counts only if it is of the default
model, seed 0, three cycles, both protocols, completed, and its recorded git revision is clean with the same
``kite_exudyn``, ``optim``, ``models`` and ``pyproject.toml`` as the tree now (tracked changes and new files
included): the figures tested are those of the code under test, never of an older run.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
CODE = ("kite_exudyn", "optim", "models", "pyproject.toml")


def _git(*args) -> subprocess.CompletedProcess:
    return subprocess.run(["git", "-C", str(ROOT), *args], capture_output=True, text=True, timeout=30)


def same_code(revision: str | None) -> tuple[bool, str]:
    """Whether the code a run recorded (``git_revision`` of its summary) is the code in the tree now; and why not."""
    if not revision:
        return False, "no git revision recorded"
    if revision.endswith("-dirty"):
        return False, f"recorded from a modified tree ({revision})"
    try:
        diff = _git("diff", "--quiet", revision, "--", *CODE)
        new = _git("ls-files", "--others", "--exclude-standard", "--", *CODE)
    except (OSError, subprocess.SubprocessError) as exc:
        return False, f"git unavailable: {exc}"
    if diff.returncode != 0:
        return False, f"the code differs from {revision[:10]}" + (f" ({diff.stderr.strip()})" if diff.stderr else "")
    if new.stdout.strip():
        return False, f"new files not in {revision[:10]}: {new.stdout.split()[:3]}"
    return True, ""


def find_main_job(logs: Path, model_sha256: str) -> tuple[Path | None, list[str]]:
    """The newest main-job folder under ``logs`` that :func:`same_code` accepts, and why each newer one was not."""
    why = []
    for summary in sorted(logs.glob("*-run-*/summary.json"), reverse=True):     # run ids start with the UTC time
        if "-run-crosswind-" in summary.parent.name:
            continue
        try:
            s = json.loads(summary.read_text())
        except (OSError, ValueError) as exc:
            why.append(f"{summary.parent.name}: unreadable ({exc})")
            continue
        wanted = {"status": "completed", "seed": 0, "cycles": 3, "model_sha256": model_sha256}
        off = {k: s.get(k) for k, v in wanted.items() if s.get(k) != v}
        if off or not s.get("protocols") or len(s["protocols"]) != 2:
            why.append(f"{summary.parent.name}: not the default main job ({off or 'one protocol only'})")
            continue
        ok, reason = same_code(s.get("git_revision"))
        if ok:
            return summary.parent, why
        why.append(f"{summary.parent.name}: {reason}")
    return None, why


def main_job_folder(model_sha256: str) -> Path:
    """The main job's folder of the code under test: found under ``<repo>/logs``, or made there by ``kite-exudyn run``
    (the README's command, run from the repository root); fails with the command's output if that job fails."""
    logs = ROOT / "logs"
    found, why = find_main_job(logs, model_sha256)
    if found is not None:
        return found
    print("acceptance: no main-job folder of this code under logs/ (" + ("; ".join(why[:3]) or "none") +
          "): running `kite-exudyn run` once", file=sys.stderr)
    r = subprocess.run([sys.executable, "-m", "kite_exudyn", "run", "--json"], cwd=ROOT, capture_output=True,
                       text=True, timeout=3600)
    if r.returncode != 0:
        raise RuntimeError(f"`kite-exudyn run` exited {r.returncode}:\n{r.stderr[-3000:]}")
    run_dir = Path(json.loads(r.stdout)["run_dir"])
    return run_dir if run_dir.is_absolute() else ROOT / run_dir
