"""Test session set-up: Exudyn loaded as a flight loads it (:func:`kite_exudyn.engine.load_exudyn`: the fast build)
before any test module imports ``exudyn`` itself. In-process flights and the CLI's subprocesses then run the same
build, as users' do, and the resume tests can compare them bit for bit (the two builds agree to ~4e-12 m, not to
the bit)."""

from kite_exudyn.engine import load_exudyn

load_exudyn()
