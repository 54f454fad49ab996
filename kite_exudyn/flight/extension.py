"""Your own items in the Exudyn system a flight builds: the ``extend=`` hook of :class:`~kite_exudyn.Flight` and
:func:`~kite_exudyn.simulate`.

``extend(ks) -> probe | None`` is called once, after the flight's system is built (for a trim start: after it is put
in its trim state) and before the first solve. It adds nodes, objects, markers, loads or sensors to ``ks.mbs``
(Exudyn's item interface, :func:`kite_exudyn.engine.load_item_interface`; the kite's own items are named on the
:class:`~kite_exudyn.flight.assembly.KiteSystem`: ``ks.body_fuselage``, ``ks.marker_fuselage``, ``ks.wings``, ...).
:func:`extend_system` then assembles the system again and puts the kite's state back: the added items start from
their own initial values, every coordinate of the kite from where it was (the added coordinates come after the
kite's, so the flight loads' indices stay valid; they are bound again all the same).

The probe, if returned, is ``probe(t_s) -> {channel: value}``, called at every sample (every
``simulation.output_step_s``) at the converged state of the step; its values become channels of the flight:
``channels.parquet`` and the recording, like the built-in ones. Every name must be registered first with
:func:`kite_exudyn.channels.register_channel` (unit, description, rerun group) and must not be a channel the
flight already writes; :func:`check_probe` refuses either in one line before the flight starts.

What the hook does not do: the trim (:func:`kite_exudyn.flight.trim.trim_full_model`) is of the kiteplane alone,
so an added mass starts the trim hold slightly out of balance; ``e_mech_J`` and the energy-balance channels count
the kite's own bodies only; a flight resumed from a checkpoint (``resume=``) must be given the same ``extend``
(its state is in the checkpoint, and a system of another size is refused).

Example (a 50 g payload hanging from the fuselage on a spring)::

    from kite_exudyn.channels import register_channel
    from kite_exudyn.engine import load_item_interface
    register_channel("payload_z_m", "m", "payload height in F_a", "kite")

    def payload(ks):
        eii = load_item_interface()
        r0 = ks.fuselage_state()[0] - [0.0, 0.0, 0.1]
        n = ks.mbs.AddNode(eii.NodePoint(referenceCoordinates=list(r0)))
        ...
        return lambda t: {"payload_z_m": ks.mbs.GetNodeOutput(n, O.Position)[2]}

    kx.simulate(model, duration_s=1.0, extend=payload)
"""

from __future__ import annotations

from typing import Callable, Mapping

import numpy as np

from ..channels import CHANNELS
from ..engine import load_exudyn

__all__ = ["Probe", "extend_system", "check_probe", "attach_probe"]

#: what ``extend`` may return: at each sample time (s), the added channels' values
Probe = Callable[[float], Mapping[str, float]]


def extend_system(ks, extend: Callable) -> Probe | None:
    """Call ``extend(ks)`` on a built flight system, assemble it again and restore the kite's state (both of
    Exudyn's initial and current configurations); returns the probe ``extend`` returned (or None).

    Raises :class:`TypeError` naming ``extend`` when it is not callable or returns something that is not."""
    if not callable(extend):
        raise TypeError(f"extend: expected a function extend(kite_system) -> probe or None, got {extend!r}")
    exu = load_exudyn()
    sd = ks.mbs.systemData
    cfgs = (exu.ConfigurationType.Initial, exu.ConfigurationType.Current)
    saved = {c: (np.asarray(sd.GetODE2Coordinates(c)), np.asarray(sd.GetODE2Coordinates_t(c)),
                 np.asarray(sd.GetODE1Coordinates(c))) for c in cfgs}
    probe = extend(ks)
    if probe is not None and not callable(probe):
        raise TypeError(f"extend: must return a function probe(t_s) -> {{channel: value}} or None, got {probe!r}")
    ks.mbs.Assemble()
    for c, (q, qt, x) in saved.items():             # the kite's coordinates first, the added ones after them
        for get, put, old in ((sd.GetODE2Coordinates, sd.SetODE2Coordinates, q),
                              (sd.GetODE2Coordinates_t, sd.SetODE2Coordinates_t, qt),
                              (sd.GetODE1Coordinates, sd.SetODE1Coordinates, x)):
            new = np.asarray(get(c), float).copy()
            new[:len(old)] = old
            put(list(new), configuration=c)
    if ks.flight is not None:
        ks.flight.bind()
        ks.flight.apply(0.0)
    return probe


def check_probe(probe: Probe, t_s: float, own_channels) -> list[str]:
    """The probe's channel names at time ``t_s`` (the built state), checked: each registered
    (:func:`kite_exudyn.channels.register_channel`), none of ``own_channels`` (those the flight writes itself),
    each value a finite number. :class:`ValueError` in one line naming the channel otherwise."""
    values = probe(t_s)
    if not isinstance(values, Mapping):
        raise ValueError(f"extend: the probe must return a mapping {{channel: value}}, got {type(values).__name__}")
    for name, v in values.items():
        if name not in CHANNELS:
            raise ValueError(f"extend: channel {name!r} is not registered "
                             "(kite_exudyn.channels.register_channel(name, unit, description, group) first)")
        if name in own_channels:
            raise ValueError(f"extend: channel {name!r} is one the flight writes itself; choose another name")
        if not np.isfinite(float(v)):
            raise ValueError(f"extend: channel {name!r} is {v!r} at t = {t_s:g} s (expected a finite number)")
    return list(values)


def attach_probe(sampler, probe: Probe) -> None:
    """Check the probe against the channels ``sampler`` (a :class:`~kite_exudyn.flight.sampler.FlightSampler`)
    writes, from one sample of the built state taken and dropped (its monitors' warnings left as they were), then
    give it the probe: from now on its values are channels of every sample."""
    warnings = sampler.warning, sampler.alpha_warning
    sampler.probe = None
    sampler.record(0.0)
    own, _ = sampler.take()
    sampler.warning, sampler.alpha_warning = warnings
    check_probe(probe, 0.0, set(own))
    sampler.probe = probe
