"""Test session set-up: Exudyn loaded as a flight loads it (:func:`kite_exudyn.engine.load_exudyn`: the fast build)
before any test module imports ``exudyn`` itself. In-process flights and the CLI's subprocesses then run the same
build, as users' do, and the resume tests can compare them bit for bit (the two builds agree to ~4e-12 m, not to
the bit)."""

from kite_exudyn.engine import load_exudyn

load_exudyn()


import pytest  # noqa: E402


@pytest.fixture(scope="session")
def main_job_dir():
    """The folder of the main job (``kite-exudyn run``) of the code under test: the one CI's install step wrote, or one
    run here once (:mod:`support.mainjob`); a lock keeps two pytest-xdist workers from running it twice."""
    import fcntl

    from kite_exudyn.params import load_model
    from support.mainjob import ROOT, main_job_folder
    (ROOT / "logs").mkdir(exist_ok=True)
    with open(ROOT / "logs" / ".main_job.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            return main_job_folder(load_model().sha256)
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)
