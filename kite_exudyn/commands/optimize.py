"""``kite-exudyn optimize``: plan the pumping cycle into a run folder.

Writes ``logs/<run-id>/`` (model copy, ``trajectory.json``, recording, ``summary.json``); ``-o FILE`` writes the
trajectory there too. Exit status 0 for a feasible plan, 1 if the plan is infeasible or the solver failed, 2 for
bad options (one line). Progress on stderr: one compact line per local run of the globalised plan
(:func:`kite_exudyn.plan.stage.progress_line`); ``--verbose`` also prints every SCP iteration.
"""

from __future__ import annotations

from optim import TrajectoryError, read_trajectory

from ..params import load_model
from ..plan.stage import plan_stage, progress_line
from ..runs import new_run
from .common import EXIT_FAILED, EXIT_OK, UsageError, add_model, add_run_folder, emit, positive_int, progress


def add_parser(sub) -> None:
    p = sub.add_parser("optimize", help="plan the optimal pumping cycle on the point-mass model")
    add_model(p)
    p.add_argument("--method", choices=["scp", "nlp"], default="scp",
                   help="scp: convexified sequential cvxpy planner (default); nlp: scipy SLSQP cross-check")
    p.add_argument("--pattern", choices=["planar", "crosswind"], default="planar",
                   help="planar pumping cycle (default, the paper's) or a 3-D crosswind cycle")
    p.add_argument("--periodic", action="store_true",
                   help="periodic cycle for repeated flights: x(t1) = x(t0), the start free in the paper's box "
                        "(planar or crosswind; default: the paper's problem, from rest)")
    p.add_argument("--segments", type=int, default=None, help="control segments N (default: model file, 40)")
    p.add_argument("--solver", default="CLARABEL", help="cvxpy solver of the SCP subproblems (default CLARABEL)")
    p.add_argument("--max-iterations", type=int, default=None, help="iteration limit of each local run")
    p.add_argument("--warm-start", default=None, metavar="FILE", help="trajectory file to start from")
    p.add_argument("-o", "--output", default=None, metavar="FILE", help="also write the trajectory file here")
    p.add_argument("--verbose", action="store_true", help="print every SCP iteration too")
    add_run_folder(p)


def cli_main(args) -> int:
    positive_int("--segments", args.segments)
    positive_int("--max-iterations", args.max_iterations)
    if args.method == "scp":
        import cvxpy as cp                      # heavy: only for this check
        name = (args.solver or "CLARABEL").upper()
        if name not in cp.installed_solvers():
            raise UsageError(f"--solver: unknown or not installed cvxpy solver {args.solver!r} "
                             f"(installed: {', '.join(cp.installed_solvers())})")
        args.solver = name
    if args.periodic and args.method != "scp":
        raise UsageError("--periodic: available with --method scp")
    model = load_model(args.model)
    warm = None
    if args.warm_start:
        try:
            warm = read_trajectory(args.warm_start)
        except TrajectoryError as exc:
            raise UsageError(f"--warm-start: {exc}") from None
    run = new_run(args.logs, kind="optimize")
    progress(f"optimize: run folder {run.path}")
    res, summary = plan_stage(model, run, method=args.method, segments=args.segments, solver=args.solver,
                              max_iterations=args.max_iterations, warm_start=warm, record=not args.no_rerun,
                              output=args.output, on_progress=lambda info: progress(progress_line(info)),
                              verbose=args.verbose, pattern=args.pattern, periodic=args.periodic)
    bound = ""
    if "power_bound_W" in summary:
        bound = (f"\n  physical bound T_max x U(highest point) = {summary['power_bound_W']:.0f} W: "
                 f"plan at {100 * summary['fraction_of_bound']:.1f} % of it")
    if "steady_cycle_estimate_W" in summary:
        bound += (f"\n  best steady two-phase cycle of this point mass {summary['steady_cycle_estimate_W']:.0f} W "
                  f"(optim.crosswind.steady_cycle_estimate): plan at {100 * summary['fraction_of_estimate']:.1f} % of it")
    if args.periodic:
        x0 = res.node_states[0]
        bound += (f"\n  periodic: starts and ends at (y, z) = ({x0[0]:.2f}, {x0[1]:.2f}) m moving at "
                  f"({x0[2]:.2f}, {x0[3]:.2f}) m/s")
    text = (f"optimize ({res.method}, {args.pattern}{', periodic' if args.periodic else ''}): {res.status} ({res.stop}) - E = {res.energy_J / 1000:.2f} kJ "
            f"({res.average_power_W:.0f} W; paper {summary['paper_energy_J'] / 1000:.1f} kJ), {res.iterations} "
            f"iterations, {res.wall_s:.1f} s, max violation {res.max_constraint_violation:.3g}{bound}\n"
            f"  {res.message}\n  run folder {run.path}")
    emit(args, summary, text)
    return EXIT_OK if res.status in ("optimal", "max_iterations") else EXIT_FAILED
