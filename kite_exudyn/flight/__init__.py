"""One high-fidelity flight of the kiteplane, and everything only a flight needs.

Modules, bottom up: :mod:`.assembly` (the Exudyn system: fuselage, Rayleigh-Ritz wings, clamps, tether) and
:mod:`.loads` (the compiled flight-load pass), :mod:`.trim` (the full-model trim the flight starts from),
:mod:`.tracking` (the LQR that tracks a plan), :mod:`.attitude_design` (the surfaces-mode gains),
:mod:`.sampler` (state -> channels), :mod:`.blueprint` / :mod:`.recording` (the rerun recording),
:mod:`.flight` (:class:`~.flight.Flight`: build, fly in checkpointed chunks), :mod:`.simulate`
(:func:`~.simulate.simulate`: a flight into a run folder), :mod:`.figures` (the paper's flight figures).
"""
