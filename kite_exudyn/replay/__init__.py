"""Replay of a measured flight (the Ampyx AP2) on the rigid derivative aircraft: the aircraft in Exudyn
(:mod:`kite_exudyn.replay.rigid_aircraft`) and the windowed replay with its errors per phase (:mod:`kite_exudyn.replay.replay`).
"""
