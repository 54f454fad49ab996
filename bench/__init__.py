"""Benchmarks of kite_exudyn; run them all with ``python -m bench`` (see bench/run.py)."""
