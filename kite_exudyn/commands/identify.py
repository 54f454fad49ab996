"""``kite-exudyn identify``: the point-mass planning model identified from the full kite (virtual wind tunnel).

Writes ``logs/<run-id>/`` (model copy, ``identified.toml``, ``summary.json`` with the sweep, the fit and the
steady-state check); ``-o FILE`` writes the identified model file there too: it inherits MODEL (``base = ...``)
and carries the identified ``[pointmass]`` values (``source = "identified"``) with ``[identified]`` provenance,
so that ``kite-exudyn optimize FILE`` plans on it and ``kite-exudyn simulate FILE`` flies the same full kite.
Exit status 0, 2 for bad input or a sweep that left too few points (one line naming the skipped ones).
"""

from __future__ import annotations

import os
from pathlib import Path

from ..plan.identification import identify, write_identified_model
from ..params import default_model_path, load_model
from ..runs import new_run
from .common import EXIT_OK, UsageError, add_model, emit, progress


def add_parser(sub) -> None:
    p = sub.add_parser("identify", help="fit the planner's point mass to the full kite (virtual wind tunnel)")
    add_model(p)
    p.add_argument("-o", "--output", default=None, metavar="FILE",
                   help="write the identified model file (inherits MODEL) here")
    p.add_argument("--logs", default="logs", help="folder that receives the run folder <run-id>/ (default: logs)")


def _base_for(model_arg, out: Path) -> str:
    """``base`` of the written file: the built-in name for the default model, else MODEL relative to FILE."""
    if model_arg is None or Path(model_arg).resolve() == default_model_path().resolve():
        return "caverly2018"
    return os.path.relpath(Path(model_arg).resolve(), out.resolve().parent)


def cli_main(args) -> int:
    model = load_model(args.model)
    out = Path(args.output) if args.output else None
    if out is not None and not out.resolve().parent.is_dir():
        raise UsageError(f"-o: the folder {str(out.parent)!r} does not exist")
    run = new_run(args.logs, kind="identify")
    run.copy_model(model)
    progress(f"identify: run folder {run.path}")
    res = identify(model, on_progress=progress, on_warning=progress)
    write_identified_model(res, run.file("identified.toml"), str(Path(args.model).resolve()) if args.model
                           else "caverly2018", model.sha256)
    if out is not None:
        write_identified_model(res, out, _base_for(args.model, out), model.sha256)
    summary = {"run_id": run.run_id, "run_dir": str(run.path), **res.to_json(),
               "model_file": str(out) if out is not None else str(run.file("identified.toml"))}
    run.write_summary(summary)
    pm = res.pointmass_table()
    ss = (f"\n  steady states ({len(res.steady_states)}: elevations x wind scales): tension within "
          f"{100 * res.max_tension_error:.3f} %, pitch within {res.max_theta_error_deg:.4f} deg of the full kite"
          if res.steady_states else "")
    text = (f"identify: {len(res.points)} sweep points ({len(res.skipped)} skipped), {res.form} form\n"
            f"  mass {pm['mass_kg']:.4g} kg, S = {pm['area_m2']:.4g} m^2\n"
            f"  C_L = {pm['lift_offset']:.5f} + {pm['lift_slope_per_rad']:.4f} alpha   (rms residual "
            f"{100 * res.lift_residual_rms:.3f} %)\n"
            f"  C_D = {pm['drag_a']:.5f} + {pm['drag_linear']:.5f} C_L + {pm['drag_b']:.6f} C_L^2   (rms residual "
            f"{100 * res.drag_residual_rms:.3f} %)" + ss +
            (f"\n  model file {out}" if out is not None else "") + f"\n  run folder {run.path}")
    emit(args, summary, text)
    return EXIT_OK
