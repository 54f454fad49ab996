"""Globalisation of the pumping-cycle planner: explore on a coarse grid, refine the best.

Entry points: :func:`plan_global` (``plan_global(pm, method='scp') -> GlobalResult``),
:class:`GlobalOptions`, :class:`GlobalResult`, :class:`RunRecord`, and the start generators
:func:`random_start`, :func:`sobol_starts`, :func:`resample`.

The strategy (the same for the SCP and for the NLP cross-check; only the local solver differs)::

    explore   grid of ``levels[0]`` segments (default 5): one local run from the given start
              (default the paper's equilibrium guess) and from each of ``explore_starts`` (31)
              scrambled Sobol points of the input box (theta, T at the grid's nodes; seeded, so
              deterministic)
    refine    the ``keep[0]`` (5) best distinct feasible results, resampled to ``levels[1]`` (10)
              segments, local runs from them; the ``keep[1]`` (3) best of those on ``levels[2]`` (20),
              then the ``keep[2]`` (1) best on the problem's grid (40 segments, its first segment
              graded for the initial layer); the best feasible result is the plan

A local run never sees anything of this problem's answer: the starts are the model's equilibrium
and a low-discrepancy cover of the input box, the selection is by energy. Why this and not the
alternatives (measured on the default problem with the SCP of :mod:`optim.scp`):

- the local optima differ in when and how often the kite switches from reel-out to reel-in, and
  they persist on every grid: from 19 starts, 5 to 7 distinct optima at 5, 8 and 10 segments
  alike, so neither a homotopy from one start nor a finer grid removes them, while a coarse grid
  makes each local run 3 to 8 times cheaper than the 40-segment one; the local SCP alone on 40
  segments reaches the best optimum from 1 of 21 starts (bench/results_planner.md);
- the order of the coarse optima survives refinement: the best 5-segment optimum (11.7 kJ, reached
  from 3 of 16 explore starts, the equilibrium among them) refines to 29.2 kJ on 20 and 32.26 kJ on
  40 segments, the best any run of either solver found (a 58-run switch-time scan on the full grid
  found 32.26 kJ too); exploring on 8 or 10 segments hit the best basin from fewer starts (2 of 16);
- optima within 1 % of each other are not always ranked right between grids, and 16 starts do not
  cover every case's basins: on the family of model variants (``bench/planner_family.py``) the former
  default (15 Sobol starts, 5 -> 20 -> 40 segments keeping 3, 1) ended at 94.2 % of the best known
  (pitch +-25 deg: cover), 97.3 % and 98.9 % (tension cap 700, 600 N), 99.0 % (area 3.5 m^2), 99.5 %
  (wind 5.5 m/s) (ranking); 31 starts and the continuation through 10 segments keeping (5, 3, 1) bring
  each of them to 100.01..100.04 % of it; the default problem's plan moves to a near-equal optimum
  0.05 % lower (32.248 against 32.263 kJ, both above the reference's 32.245 kJ);
- the cost is that of 32 short coarse runs and 9 refinements: 824 iterations on the default
  problem, about twice the former default's 392;
- both funnels' 40-segment refinements are needed: refining only the better of their two 20-segment optima
  (one 40-segment run instead of two) keeps the default (29.16 kJ of the direct funnel against 28.62 kJ refine
  to 32.263 against 32.248 kJ) but ranks area 3.5 m^2 and wind 5.5 m/s wrongly (99.02 % and 99.54 % of the
  best known: there the continuation's lower 20-segment optimum refines to the better plan).

Parallelism: with ``workers >= 2`` the local runs of a stage go to a process pool (spawned, one
BLAS thread each). Measured under load 3.5 it did not pay (28.9 s against 15.6 s in one process:
spawning, imports and a cvxpy compile per worker against runs of 0.5 s), nor with the direct QP
(:mod:`optim.direct_qp`, no compile; load 6: 30.9-40.6 s against 23.3 s: the refinement stages have 1-5 runs),
so the default is ``workers=1``: everything in this process.

Progress: ``on_progress(info)`` after every local run, with keys ``method, stage ('explore' |
'refine'), level, segments, start_index, starts, start, energy_J, feasible, status, iterations,
wall_s, best_energy_J, elapsed_s``. ``on_iteration(info)`` receives every SCP iteration (with
``stage``, ``start_index`` and ``segments`` added); from worker processes they are replayed
when the run returns.
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import asdict, dataclass
from typing import Callable

import numpy as np

from .nlp import solve_nlp
from .outcome import Outcome
from .pointmass import PointMassModel, trim
from .problem import PumpingCycleProblem
from .scp import SCPOptions, SCPSolver
from ._threads import WORKER_ENV, single_threaded_blas

__all__ = ["GlobalOptions", "DEFAULT", "GlobalResult", "RunRecord", "plan_global", "random_start", "sobol_starts",
           "resample", "equilibrium_start"]


@dataclass(frozen=True)
class GlobalOptions:
    """Options of the globalised plan (module docstring); all have defaults.

    levels: segments of the explore grid and of the refinement grids before the problem's own
        (the problem's grid is always last).
    explore_starts: number of Sobol starts on the explore grid (besides the given start).
    keep: how many distinct results go on from each level to the next.
    seed: seed of the scrambled Sobol sequence (the plan is deterministic for a given seed).
    distinct_rel: two results are the same optimum when their energies differ by less than this.
    max_iterations: cap of each local run per level (None: the local solver's default).
    workers: processes for the local runs of a stage (1: this process only).

    >>> GlobalOptions(levels=(5,), explore_starts=3, keep=(1,)).levels      # a quick plan: one coarse grid
    (5,)
    >>> GlobalOptions(levels=())
    Traceback (most recent call last):
    ...
    ValueError: levels: expected segment counts >= 1, got ()
    """

    levels: tuple = (5, 10, 20)
    explore_starts: int = 31
    keep: tuple = (5, 3, 1)
    #: further funnels from the same explore stage, each ((refinement levels), (keep per level)); the plan is
    #: the best final result of every funnel (:data:`DEFAULT` has one: 5 -> 20 -> 40 keeping 3, 1)
    branches: tuple = ()
    seed: int = 0
    distinct_rel: float = 1e-3
    max_iterations: tuple | None = None
    workers: int = 1

    def __post_init__(self):
        for b in self.branches:
            if len(b) != 2 or len(b[1]) != len(b[0]) + 1 or any(int(k) < 1 for k in b[1]):
                raise ValueError(f"branches: expected ((levels), (keep per level, one more than levels)), got {b}")
        if not self.levels or any(int(n) < 1 for n in self.levels):
            raise ValueError(f"levels: expected segment counts >= 1, got {self.levels}")
        if len(self.keep) != len(self.levels):
            raise ValueError(f"keep: expected {len(self.levels)} counts (one per level), got {self.keep}")
        if any(int(k) < 1 for k in self.keep):
            raise ValueError(f"keep: expected counts >= 1, got {self.keep}")
        if self.explore_starts < 0:
            raise ValueError(f"explore_starts: expected >= 0, got {self.explore_starts}")
        if self.workers < 1:
            raise ValueError(f"workers: expected >= 1, got {self.workers}")


#: the planner's default: 31 Sobol starts explored on 5 segments, then two funnels to the problem's grid, the
#: continuation 5 -> 10 -> 20 -> 40 keeping (5, 3, 1) and the direct 5 -> 20 -> 40 keeping (3, 1) (module docstring)
DEFAULT = GlobalOptions(levels=(5, 10, 20), explore_starts=31, keep=(5, 3, 1), branches=(((20,), (3, 1)),))


@dataclass
class RunRecord:
    """One local run of the plan: stage, grid, start, outcome (energy J, status, iterations, wall s)."""

    stage: str
    level: int
    segments: int
    start_index: int
    start: str
    energy_J: float
    max_violation: float
    feasible: bool
    status: str
    stop: str
    iterations: int
    wall_s: float
    subproblem_s: float = 0.0

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass
class GlobalResult(Outcome):
    """Result of :func:`plan_global`: the best local result on the problem's grid (``best``, an
    :class:`~optim.result.SCPResult` or :class:`~optim.nlp.NLPResult`), every run's record, totals; its
    :class:`~optim.outcome.Outcome` is the best's energy, status and start with the plan's totals.

    >>> from kite_exudyn.params import load_model
    >>> from optim import PointMassModel
    >>> quick = GlobalOptions(levels=(2,), explore_starts=2, keep=(1,))
    >>> g = plan_global(PointMassModel.from_model(load_model()), segments=3, options=quick)
    >>> [(r.stage, r.segments) for r in g.records]       # 3 starts explored on 2 segments, the best refined on 3
    [('explore', 2), ('explore', 2), ('explore', 2), ('refine', 3)]
    >>> g.energy_J == g.best.energy_J == g.best_record.energy_J, g.best.U.shape
    (True, (4, 2))
    """

    method: str
    best: object
    best_record: RunRecord
    records: list
    options: GlobalOptions

    @property
    def best_scp(self):
        """The best result as an SCPResult, with the plan's totals and records filled in."""
        b = self.best
        b.iterations, b.wall_s, b.start, b.starts = self.iterations, self.wall_s, self.start, self.starts
        return b


# ---------------------------------------------------------------------------------------- starts
def equilibrium_start(pm: PointMassModel, segments: int) -> np.ndarray:
    """U[segments+1, 2]: the paper's initial guess, trim inputs (theta_eq, T_eq) held."""
    tr = trim(pm)
    return np.tile([tr.theta_rad, tr.tension_N], (segments + 1, 1))


def _box(pm):
    lo = np.array([pm.theta_min_rad, pm.tension_min_N])
    hi = np.array([pm.theta_max_rad, pm.tension_max_N])
    return lo, hi


def sobol_starts(pm: PointMassModel, count: int, segments: int, seed: int = 0) -> list:
    """[U[segments+1, 2]] * count: scrambled Sobol points of the input box (theta, T at every node)."""
    if count <= 0:
        return []
    from scipy.stats import qmc
    m = int(math.ceil(math.log2(max(count, 2))))
    pts = qmc.Sobol(d=2 * (segments + 1), scramble=True, seed=seed).random_base2(m)[:count]
    lo, hi = _box(pm)
    return [lo + (hi - lo) * p.reshape(-1, 2) for p in pts]


def random_start(pm: PointMassModel, seed: int, segments: int = 8) -> np.ndarray:
    """U[segments+1, 2]: a seeded random start, theta and T uniform in their bounds at every node.

    >>> from kite_exudyn.params import load_model
    >>> from optim import PointMassModel
    >>> pm = PointMassModel.from_model(load_model())
    >>> U = random_start(pm, seed=3, segments=4)
    >>> U.shape, bool((U[:, 0] >= pm.theta_min_rad).all() and (U[:, 1] <= pm.tension_max_N).all())
    ((5, 2), True)
    >>> bool((random_start(pm, seed=3, segments=4) == U).all())        # the same seed, the same start
    True
    """
    rng = np.random.default_rng(seed)
    lo, hi = _box(pm)
    return lo + (hi - lo) * rng.random((segments + 1, 2))


def resample(U, segments: int, duration_s: float = 1.0) -> np.ndarray:
    """resample(U[M+1, 2], N) -> U[N+1, 2]: the piecewise-linear control evaluated at N+1 equal nodes."""
    U = np.asarray(U, dtype=float)
    tc = np.linspace(0.0, duration_s, len(U))
    tf = np.linspace(0.0, duration_s, segments + 1)
    return np.stack([np.interp(tf, tc, U[:, 0]), np.interp(tf, tc, U[:, 1])], axis=1)


# ---------------------------------------------------------------------------------------- local runs
_SOLVERS: dict = {}


def _local(job):
    """One local run (in this process or a worker): returns (RunRecord, result, iteration infos)."""
    (method, pm, segments, (K, h0), U0, name, stage, level, index, cap, scp_opt, nlp_kw, replay) = job
    t0 = time.perf_counter()
    infos = []
    if method == "scp":
        key = (pm, segments, K, h0, tuple(sorted(asdict(scp_opt).items())) if scp_opt is not None else None)
        if key not in _SOLVERS:
            _SOLVERS.clear() if len(_SOLVERS) > 8 else None
            opt = SCPOptions(**asdict(scp_opt)) if scp_opt is not None else SCPOptions()
            _SOLVERS[key] = SCPSolver(PumpingCycleProblem(pm, segments=segments, intervals_per_segment=K,
                                                          first_interval_s=h0), opt)
        solver = _SOLVERS[key]
        base = solver.opt
        if cap is not None:
            from dataclasses import replace
            solver.opt = replace(base, max_iterations=int(cap))
        try:
            res = solver.run(None, resample(U0, segments), on_iteration=infos.append if replay else None,
                             label=f"[{stage} {segments} seg: {name}]",
                             info_extra={"stage": stage, "start_index": index, "segments": segments})
        except FloatingPointError as exc:
            solver.opt = base
            rec = RunRecord(stage, level, segments, index, name, -math.inf, math.inf, False, "no_trajectory",
                            "no_trajectory", 0, time.perf_counter() - t0)
            return rec, None, infos, str(exc)
        solver.opt = base
        rec = RunRecord(stage, level, segments, index, name, float(res.energy_J), float(res.max_violation),
                        bool(res.max_violation <= 1.0 and res.status in ("optimal", "max_iterations")),
                        res.status, res.stop, int(res.iterations), time.perf_counter() - t0,
                        float(sum(res.subproblem_s)))
        return rec, res, infos, ""
    kw = dict(nlp_kw or {})
    if cap is not None:
        kw["max_iterations"] = int(cap)
    res = solve_nlp(pm, segments=segments, guesses=[(name, resample(U0, segments))], **kw)
    feasible = res.status == "optimal"
    rec = RunRecord(stage, level, segments, index, name, float(res.energy_J), float(res.max_violation), feasible,
                    res.status, "converged" if feasible else res.status, int(res.iterations),
                    time.perf_counter() - t0)
    return rec, res, infos, ""


def _worker_init():
    os.environ.update(WORKER_ENV)


class _Runner:
    """Runs the local jobs of a stage serially or on a process pool."""

    def __init__(self, workers: int):
        self.workers = workers
        self.pool = None

    def __enter__(self):
        if self.workers > 1:
            import multiprocessing as mp
            from concurrent.futures import ProcessPoolExecutor
            saved = {k: os.environ.get(k) for k in WORKER_ENV}
            os.environ.update(WORKER_ENV)            # inherited by the spawned workers at start
            try:
                self.pool = ProcessPoolExecutor(max_workers=self.workers, mp_context=mp.get_context("spawn"),
                                                initializer=_worker_init)
                # start the workers now, while the environment holds
                list(self.pool.map(_noop, range(self.workers)))
            finally:
                for k, v in saved.items():
                    if v is None:
                        os.environ.pop(k, None)
                    else:
                        os.environ[k] = v
        return self

    def __exit__(self, *exc):
        if self.pool is not None:
            self.pool.shutdown(wait=True, cancel_futures=True)

    def map(self, jobs, callback):
        if self.pool is None:
            for j in jobs:
                callback(j, _local(j))
            return
        futures = [(j, self.pool.submit(_local, j)) for j in jobs]
        for j, f in futures:
            callback(j, f.result())


def _noop(_):
    return None


# ---------------------------------------------------------------------------------------- the plan
def plan_global(pm: PointMassModel, method: str = "scp", segments: int | None = None, intervals_per_segment: int = 2,
                start=None, start_name: str = "equilibrium", options: GlobalOptions | None = None,
                scp_options=None, nlp_options: dict | None = None,
                on_iteration: Callable[[dict], None] | None = None,
                on_progress: Callable[[dict], None] | None = None, cache: dict | None = None,
                first_interval_s: float | None = None) -> GlobalResult:
    """plan_global(pm, method='scp', segments=None, start=None, options=None, ...) -> GlobalResult

    The globalised plan of the module docstring with the local solver ``method`` ('scp' or 'nlp').
    ``segments`` is the problem's grid (default the model file's); ``start`` a U[M+1, 2] on any
    grid (default the paper's equilibrium guess), named ``start_name``. ``scp_options``
    (:class:`~optim.scp.SCPOptions`) and ``nlp_options`` (keywords of :func:`~optim.nlp.solve_nlp`)
    configure the local runs. ``cache`` (a dict kept by the caller) memoises local runs across calls:
    a run is a deterministic function of (method, model, grid, start controls, options), so a
    benchmark that plans from many starts re-uses the runs they share (records keep their own wall
    time, so a plan's summed wall time is that of a stand-alone plan). ``first_interval_s``: the SCP's problem
    on the last grid has its first segment graded from this step (:class:`~optim.problem.PumpingCycleProblem`;
    None: uniform, as the coarser grids always are).

    A quick plan (the equilibrium guess and 2 Sobol starts on 2 segments, the best refined on 3) finds the optimum
    that one local run from the equilibrium finds on 3 segments:

    >>> from kite_exudyn.params import load_model
    >>> from optim import PointMassModel, PumpingCycleProblem, solve_scp
    >>> pm = PointMassModel.from_model(load_model())
    >>> g = plan_global(pm, segments=3, options=GlobalOptions(levels=(2,), explore_starts=2, keep=(1,)))
    >>> local = solve_scp(PumpingCycleProblem(pm, segments=3))
    >>> print(g.status, f"{g.energy_J / 1e3:.2f} kJ", abs(g.energy_J / local.energy_J - 1) < 1e-4)
    optimal 4.36 kJ True
    """
    if method not in ("scp", "nlp"):
        raise ValueError(f"method: expected 'scp' or 'nlp', got {method!r}")
    opt = options or DEFAULT
    N = int(pm.segments if segments is None else segments)
    grid = sorted({int(n) for n in opt.levels if int(n) < N}) + [N]
    keep = [int(opt.keep[min(i, len(opt.keep) - 1)]) for i in range(len(grid) - 1)]
    caps = list(opt.max_iterations) if opt.max_iterations is not None else [None] * len(grid)
    caps = (caps + [caps[-1]] * len(grid))[: len(grid)]
    t0 = time.perf_counter()
    U_start = equilibrium_start(pm, N) if start is None else np.asarray(start, dtype=float)
    starts = [(start_name, U_start)] + [(f"sobol {i + 1}", U) for i, U in
                                        enumerate(sobol_starts(pm, opt.explore_starts, grid[0], seed=opt.seed))]
    records: list[RunRecord] = []
    state = {"best": -math.inf}

    def progress(stage, level, rec, total):
        if rec.feasible and rec.energy_J > state["best"]:
            state["best"] = rec.energy_J
        if on_progress is not None:
            on_progress({"method": method, "stage": stage, "level": level, "segments": rec.segments,
                         "start_index": rec.start_index, "starts": total, "start": rec.start,
                         "energy_J": rec.energy_J, "feasible": rec.feasible, "status": rec.status,
                         "iterations": rec.iterations, "wall_s": rec.wall_s,
                         "best_energy_J": state["best"], "elapsed_s": time.perf_counter() - t0})

    funnels = [(grid, keep)]
    for b_levels, b_keep in opt.branches:
        g = [grid[0]] + sorted({int(n) for n in b_levels if grid[0] < int(n) < N}) + [N]
        funnels.append((g, [int(b_keep[min(i, len(b_keep) - 1)]) for i in range(len(g) - 1)]))

    memo = {}             # (grid, level, start controls) -> (record, result) of this plan's runs

    def run_level(runner, level, n, sources):
        """Local runs of one level from ``sources`` [(name, U)]: [(record, result)]."""
        stage = "explore" if level == 0 else "refine"
        mesh = (intervals_per_segment, first_interval_s if n == N else None)
        cap = caps[min(level, len(caps) - 1)]
        jobs, results = [], []
        for i, (name, U) in enumerate(sources):
            key = (n, level, np.asarray(U, dtype=float).tobytes())
            if key in memo:                  # the same run in another funnel (e.g. both reach the same grid)
                results.append(memo[key])
            else:
                jobs.append((method, pm, n, mesh, U, name, stage, level, i, cap, scp_options, nlp_options,
                             on_iteration is not None))

        def done(job, out, stage=stage, level=level, total=len(jobs)):
            rec, res, infos, _ = out
            records.append(rec)
            results.append((rec, res))
            memo[(job[2], job[7], np.asarray(job[4], dtype=float).tobytes())] = (rec, res)
            if on_iteration is not None:
                for info in infos:
                    on_iteration(info)
            progress(stage, level, rec, total)

        if cache is None:
            runner.map(jobs, done)
            return results
        todo = []
        for j in jobs:
            key = _cache_key(j)
            if key in cache:
                rec, res = cache[key]
                rec = RunRecord(**{**rec.to_dict(), "stage": stage, "level": level, "start_index": j[8], "start": j[5]})
                done(j, (rec, res, [], ""))
            else:
                todo.append(j)

        def done_and_store(job, out):
            cache[_cache_key(job)] = (out[0], out[1])
            done(job, out)

        runner.map(todo, done_and_store)
        return results

    with single_threaded_blas(), _Runner(opt.workers) as runner:
        explore = run_level(runner, 0, grid[0], starts)
        final = list(explore) if len(grid) == 1 else []
        for g, k in funnels:
            results = explore
            for level in range(1, len(g)):
                chosen = _distinct_best(results, k[level - 1], opt.distinct_rel)
                if not chosen:          # nothing feasible: refine the least violated
                    chosen = sorted(results, key=lambda rr: rr[0].max_violation)[:k[level - 1]]
                sources = [(rr[0].start, _controls(rr[1])) for rr in chosen if rr[1] is not None]
                results = run_level(runner, level, g[level], sources)
            if len(g) > 1:
                final += [rr for rr in results if all(rr is not f for f in final)]
    final = [rr for rr in final if rr[1] is not None]
    feas = [rr for rr in final if rr[0].feasible]
    best = max(feas, key=lambda rr: rr[0].energy_J) if feas else min(final, key=lambda rr: rr[0].max_violation)
    b = best[1]
    return GlobalResult(method=method, best=b, best_record=best[0], records=records, energy_J=b.energy_J,
                        status=b.status, message=b.message, start=best[0].start,
                        starts=[r.to_dict() for r in records], iterations=int(sum(r.iterations for r in records)),
                        wall_s=time.perf_counter() - t0, options=opt)


def _cache_key(job):
    method, pm, n, K, U, name, stage, level, index, cap, scp_opt, nlp_kw, replay = job
    return (method, pm, n, K, np.asarray(U, dtype=float).tobytes(), cap, repr(scp_opt), repr(nlp_kw))


def _controls(res):
    return np.asarray(res.U, dtype=float)


def _distinct_best(results, k, rel):
    """The k best feasible results whose energies differ pairwise by more than ``rel``."""
    feas = sorted((rr for rr in results if rr[0].feasible and rr[1] is not None), key=lambda rr: -rr[0].energy_J)
    out = []
    for rr in feas:
        if all(abs(rr[0].energy_J - o[0].energy_J) > rel * max(abs(o[0].energy_J), 1.0) for o in out):
            out.append(rr)
        if len(out) == k:
            break
    return out
