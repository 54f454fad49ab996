"""kite_exudyn: the flexible kiteplane of Caverly & Forbes (IEEE TCST 2018) on Exudyn.

Public API for scripts, grouped by role (each a documented function or class):

- parameters: :func:`load_model` -> :class:`Model` (frozen, validated; ``model.replace(wing__mass_kg=0.3)``),
  :class:`ModelError`, :func:`default_model_path`;
- structure: :func:`build` (Exudyn system from a model) -> :class:`KiteSystem`, :class:`BuildOptions`,
  :func:`plate_matrices` / :func:`clamped_frequencies_hz` (Rayleigh-Ritz wing);
- validation: :func:`run_checks` -> :class:`ValidationReport` (analytic energies vs Exudyn);
- flight: :func:`simulate` -> :class:`SimulationResult` (``.summary``, ``.channels`` arrays by name);
- main job: :func:`run_main_job` -> :class:`MainJobResult`;
- campaigns: :func:`campaign` (Monte-Carlo flights over seeds and swept parameters, dask.distributed) ->
  :class:`CampaignResult`;
- environment: :class:`Wind`; planning lives in the sibling package :mod:`optim` (``optim.plan``).

Example::

    import kite_exudyn as kx
    model = kx.load_model().replace(wing__youngs_modulus_Pa=2e8)
    res = kx.simulate(model, duration_s=5.0, record=False)
    print(res.summary["average_net_power_W"], res.channels["wingtip_deflection_m"].max())
"""

from .params import Model, ModelError, default_model_path, load_model
from .plate import clamped_frequencies_hz, plate_matrices, wing_matrices
from .assembly import BuildOptions, KiteSystem, build
from .validate import ValidationReport, run_checks
from .simulate import SimulationResult, simulate
from .mainjob import MainJobResult, run_main_job
from .wind import Wind
from .campaigns import CampaignResult, campaign

__version__ = "0.1.0"
__all__ = ["Model", "ModelError", "default_model_path", "load_model", "plate_matrices", "wing_matrices",
           "clamped_frequencies_hz", "BuildOptions", "KiteSystem", "build", "ValidationReport", "run_checks",
           "SimulationResult", "simulate", "MainJobResult", "run_main_job", "Wind", "campaign", "CampaignResult",
           "__version__"]
