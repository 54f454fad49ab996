"""Rayleigh-Ritz frequencies of a C-F-F-F plate in exact rational arithmetic: the reference the plate tests use.

Independent of :mod:`kite_exudyn.plate` in every step: the basis is w = sum q_ij x^i y^j in physical coordinates
(i = 2..n+1, j = 0..m-1: w = w_x = 0 on the clamp x = 0; the module scales x/a, y/b), the stiffness and mass
integrals are evaluated from the Kirchhoff bilinear form (SPEC §3) term by term as exact fractions of the inputs'
binary values (``Fraction(float)``), and the eigenvalues are found without a floating-point eigensolver: the number
of eigenvalues of (K, M) below lambda is the number of negative pivots of K - lambda M (Sylvester's law of inertia;
symmetric elimination in exact arithmetic), so bisection on lambda brackets each eigenvalue by a certified interval.
Only the final sqrt(lambda) / (2 pi) is taken in floating point (relative rounding ~1e-16).

As a script it prints the frequencies of a model's wing, e.g. the root-clamped default wing on 11 x 7 functions
(the converged reference quoted in tests/test_plate.py, 1.30756 Hz; 13 min of CPU for that first mode)::

    python tests/support/exact_ritz.py --clamp root --n 11 --m 7 --modes 1
"""

from __future__ import annotations

import argparse
import math
from fractions import Fraction

__all__ = ["plate_matrices_exact", "count_below", "eigenvalue_bracket", "frequencies_hz"]


def _deriv(p: int, k: int) -> tuple[int, int]:
    """d^k/dt^k t^p = c t^(p-k): (c, p - k); c = 0 when k > p."""
    c = 1
    for j in range(k):
        c *= p - j
    return c, p - k


def _integral(p: int, length: Fraction) -> Fraction:
    """int_0^L t^p dt for p >= 0."""
    return length ** (p + 1) / (p + 1)


def plate_matrices_exact(a, b, thickness, youngs, nu, mass, n: int, m: int):
    """(K, M) as lists of lists of Fractions: stiffness (N m) and mass (kg) matrices of the n x m monomial basis on
    the a x b plate (clamp along x = 0, the edge of length b), D = E h^3 / (12 (1 - nu^2)), mu = mass / (a b)."""
    a, b, h, E, nu, mass = (Fraction(v) for v in (a, b, thickness, youngs, nu, mass))
    D = E * h ** 3 / (12 * (1 - nu ** 2))
    mu = mass / (a * b)
    funcs = [(i, j) for i in range(2, n + 2) for j in range(m)]

    def term(f, g, dfx, dfy, dgx, dgy):
        (c1, p1), (c2, p2) = _deriv(f[0], dfx), _deriv(g[0], dgx)
        (c3, q1), (c4, q2) = _deriv(f[1], dfy), _deriv(g[1], dgy)
        c = c1 * c2 * c3 * c4
        if c == 0:
            return Fraction(0)
        return c * _integral(p1 + p2, a) * _integral(q1 + q2, b)

    K, M = [], []
    for f in funcs:
        K.append([D * (term(f, g, 2, 0, 2, 0) + term(f, g, 0, 2, 0, 2)
                       + nu * (term(f, g, 2, 0, 0, 2) + term(f, g, 0, 2, 2, 0))
                       + 2 * (1 - nu) * term(f, g, 1, 1, 1, 1)) for g in funcs])
        M.append([mu * term(f, g, 0, 0, 0, 0) for g in funcs])
    return K, M


def count_below(K, M, lam: Fraction) -> int | None:
    """How many eigenvalues of K v = lambda M v lie below ``lam``: the negative pivots of K - lam M, eliminated
    symmetrically in exact arithmetic (Sylvester). None when a pivot is exactly zero (nudge ``lam``)."""
    A = [[k - lam * mm for k, mm in zip(rk, rm)] for rk, rm in zip(K, M)]
    size, negative = len(A), 0
    for p in range(size):
        piv = A[p][p]
        if piv == 0:
            return None
        negative += piv < 0
        row = A[p]
        for i in range(p + 1, size):
            f = A[i][p] / piv
            if f:
                Ai = A[i]
                for j in range(p + 1, size):
                    Ai[j] -= f * row[j]
    return negative


def _count(K, M, lam: Fraction) -> int:
    c = count_below(K, M, lam)
    while c is None:                       # an exact zero pivot: the count just above lam
        lam += lam * Fraction(1, 10 ** 30)
        c = count_below(K, M, lam)
    return c


def eigenvalue_bracket(K, M, k: int, rel: float = 1e-13, guess: tuple[float, float] | None = None):
    """(lo, hi) Fractions with lo <= lambda_k < hi (k = 0 the lowest) and hi - lo <= rel x hi, certified by the
    inertia counts. ``guess``: a bracket to try first (kept only if the counts confirm it)."""
    lo = hi = None
    if guess is not None:
        g_lo, g_hi = Fraction(guess[0]), Fraction(guess[1])
        if _count(K, M, g_lo) <= k < _count(K, M, g_hi):
            lo, hi = g_lo, g_hi
    if lo is None:
        lo, hi = Fraction(0), Fraction(1)
        while _count(K, M, hi) <= k:
            lo, hi = hi, hi * 4
    tol = Fraction(rel)
    while hi - lo > tol * hi:
        mid = (lo + hi) / 2
        if _count(K, M, mid) <= k:
            lo = mid
        else:
            hi = mid
    return lo, hi


def frequencies_hz(a, b, thickness, youngs, nu, mass, n: int, m: int, modes: int = 5, rel: float = 1e-13,
                   guesses=None) -> list[float]:
    """The lowest ``modes`` natural frequencies (Hz) of the clamped plate, each from a certified bracket of its
    eigenvalue of relative width ``rel`` (the frequency to rel / 2). ``guesses``: frequencies (Hz) to bracket
    first (e.g. a floating-point solve; the counts check them)."""
    K, M = plate_matrices_exact(a, b, thickness, youngs, nu, mass, n, m)
    out = []
    for k in range(modes):
        guess = None
        if guesses is not None:
            lam = (2 * math.pi * guesses[k]) ** 2
            guess = (lam * (1 - 1e-7), lam * (1 + 1e-7))
        lo, hi = eigenvalue_bracket(K, M, k, rel, guess)
        out.append(math.sqrt(float((lo + hi) / 2)) / (2 * math.pi))
    return out


def main() -> None:
    import sys
    import time
    from pathlib import Path
    sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
    from kite_exudyn.params import load_model
    from kite_exudyn.validation.checks import cfff_plate_frequencies_hz

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", default=None, help="model file (default: the built-in model)")
    ap.add_argument("--clamp", choices=["paper", "root"], default=None, help="the wing's clamp reading")
    ap.add_argument("--n", type=int, default=3, help="functions away from the clamp")
    ap.add_argument("--m", type=int, default=3, help="functions along the clamp")
    ap.add_argument("--modes", type=int, default=5)
    args = ap.parse_args()
    model = load_model(args.model) if args.model else load_model()
    if args.clamp:
        model = model.replace(wing__clamp=args.clamp)
    w = model.wing
    a, b = w.plate_extents_m
    t0 = time.perf_counter()
    # a floating-point solve of the same space (Legendre basis, well conditioned where the monomials are not) only
    # proposes brackets; the exact counts accept or replace them
    guess = cfff_plate_frequencies_hz(a, b, w.flexural_rigidity_N_m, w.poisson_ratio, w.mass_kg / (a * b),
                                      args.n, args.m)
    f = frequencies_hz(a, b, w.thickness_m, w.youngs_modulus_Pa, w.poisson_ratio, w.mass_kg, args.n, args.m,
                       args.modes, guesses=guess)
    print(f"{model.source}, clamp {w.clamp!r}, plate {a} x {b} m, {args.n} x {args.m} functions, exact arithmetic "
          f"({time.perf_counter() - t0:.1f} s):")
    print("  " + ", ".join(f"{x:.6g}" for x in f) + " Hz")


if __name__ == "__main__":
    main()
