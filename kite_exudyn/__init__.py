"""kite_exudyn: the flexible kiteplane of Caverly & Forbes (IEEE TCST 2018) on Exudyn.

Public API for scripts, grouped by role (each a documented function or class):

- parameters: :func:`load_model` -> :class:`Model` (frozen, validated; ``model.replace(wing__mass_kg=0.3)``),
  :class:`ModelError`, :func:`default_model_path`;
- structure: :func:`build` (Exudyn system from a model) -> :class:`KiteSystem`, :class:`BuildOptions`,
  :func:`plate_matrices` / :func:`clamped_frequencies_hz` (Rayleigh-Ritz wing);
- validation: :func:`run_checks` -> :class:`ValidationReport` (analytic energies vs Exudyn);
- flight: :func:`simulate` -> :class:`SimulationResult` (``.summary`` a :class:`FlightSummary`, ``.channels``
  arrays by name), :class:`Flight` (the back end: build, fly into a folder), :class:`FlightCallbacks` (progress,
  warnings, stop);
- campaigns: :func:`campaign` (Monte-Carlo flights over seeds and swept parameters, dask.distributed) ->
  :class:`CampaignResult`;
- environment: :class:`Wind`; planning lives in the sibling package :mod:`optim` (``optim.plan``); the
  commands (and the main job, :func:`kite_exudyn.jobs.main.run_main_job`) in :mod:`kite_exudyn.commands`.

Example::

    import kite_exudyn as kx
    model = kx.load_model().replace(wing__youngs_modulus_Pa=2e8)
    res = kx.simulate(model, duration_s=5.0, record=False)
    print(res.summary["average_net_power_W"], res.channels["wingtip_deflection_m"].max())
"""

import importlib

__version__ = "0.1.0"

#: public name -> the module that defines it. Loaded on first use (PEP 562), so that importing one module of the
#: package (``kite_exudyn.runs``, which :mod:`optim` uses) does not import the whole library and, through
#: :mod:`kite_exudyn.flight.simulate`, :mod:`optim` itself again.
_EXPORTS = {
    "Model": "params", "ModelError": "params", "default_model_path": "params", "load_model": "params",
    "plate_matrices": "plate", "wing_matrices": "plate", "clamped_frequencies_hz": "plate",
    "BuildOptions": "flight.assembly", "KiteSystem": "flight.assembly", "build": "flight.assembly",
    "ValidationReport": "validation.checks", "run_checks": "validation.checks",
    "Flight": "flight.flight", "FlightCallbacks": "flight.flight",
    "FlightSummary": "flight.simulate", "SimulationResult": "flight.simulate", "simulate": "flight.simulate",
    "Wind": "wind", "campaign": "campaigns.campaign", "CampaignResult": "campaigns.campaign",
    "identify": "plan.identification", "IdentifiedPointMass": "plan.identification",
}
__all__ = [*_EXPORTS, "__version__"]


def __getattr__(name: str):
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'kite_exudyn' has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(_EXPORTS))
