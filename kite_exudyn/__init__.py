"""kite_exudyn: the flexible kiteplane of Caverly & Forbes (IEEE TCST 2018) on Exudyn.

Parameters: :func:`load_model`, :class:`Model`, :class:`ModelError`.
Structure: :mod:`kite_exudyn.plate` (Rayleigh-Ritz wing), :mod:`kite_exudyn.assembly` (Exudyn system),
:mod:`kite_exudyn.energy` (the paper's closed-form energies).
"""

from .params import Model, ModelError, default_model_path, load_model

__version__ = "0.1.0"
__all__ = ["Model", "ModelError", "default_model_path", "load_model", "__version__"]
