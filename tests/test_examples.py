"""The Python-API example scripts in models/ run (shortened) and print their tables."""

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("script,header", [("models/stiff_wing_comparison.py", "f1 (Hz)"),
                                           ("models/wind_speed_sweep.py", "power (W)")])
def test_example_script_runs_quick(script, header, tmp_path):
    args = [sys.executable, str(ROOT / script), "--quick"]
    if "stiff" in script:
        args += ["--logs", str(tmp_path)]
    r = subprocess.run(args, capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert r.returncode == 0, r.stderr[-2000:]
    assert header in r.stdout
    assert len([ln for ln in r.stdout.splitlines() if ln.strip()]) >= 3     # header + two rows


def test_stiffer_wing_is_stiffer():
    """Frequencies scale with sqrt(E): a physics check of the API's model.replace round trip."""
    import kite_exudyn as kx
    m = kx.load_model()
    f1 = kx.clamped_frequencies_hz(kx.wing_matrices(m.wing))
    f4 = kx.clamped_frequencies_hz(kx.wing_matrices(m.replace(wing__youngs_modulus_Pa=4e8).wing))
    # E x 4 (a power of two) scales K_e exactly, so the eigen-solve repeats the same arithmetic scaled: only the
    # rounding of the few operations outside it (D, the square root) remains, ~4 eps; 1e-12
    assert f4 == pytest.approx(2 * f1, rel=1e-12)
