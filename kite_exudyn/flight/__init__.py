"""One high-fidelity flight of the kiteplane, and everything only a flight needs.

Modules, bottom up: :mod:`kite_exudyn.flight.assembly` (the Exudyn system: fuselage, Rayleigh-Ritz wings, clamps, tether) and
:mod:`kite_exudyn.flight.loads` (the compiled flight-load pass), :mod:`kite_exudyn.flight.trim` (the full-model trim the flight starts from),
:mod:`kite_exudyn.flight.tracking` (the LQR that tracks a plan), :mod:`kite_exudyn.flight.attitude_design` (the surfaces-mode gains),
:mod:`kite_exudyn.flight.sampler` (state -> channels), :mod:`kite_exudyn.flight.blueprint` / :mod:`kite_exudyn.flight.recording` (the rerun recording),
:mod:`kite_exudyn.flight.flight` (:class:`~kite_exudyn.flight.flight.Flight`: build, fly in checkpointed chunks), :mod:`kite_exudyn.flight.simulate`
(:func:`~kite_exudyn.flight.simulate.simulate`: a flight into a run folder), :mod:`kite_exudyn.flight.figures` (the paper's flight figures).
"""
