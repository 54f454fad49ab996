"""The cross-validation of the engine against the paper's analytic expressions: the checks (:mod:`kite_exudyn.validation.checks`:
energies, clamped and free-free frequencies, conservation) and their recording (:mod:`kite_exudyn.validation.recording`).
"""
