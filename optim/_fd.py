"""Central finite differences of pointwise laws in (x, u), vectorised over points (planar and 3-D models)."""

from __future__ import annotations

import numpy as np


def fd_jacobian(fun, x, u, nx, eps=1e-6):
    """fd_jacobian(fun, x[P, nx], u[P, nu], nx) -> (value[P, k], d/dx[P, k, nx], d/du[P, k, nu]).

    Central differences of a pointwise law, vectorised over the P points; steps eps * max(1, |w_i|)
    (relative error ~1e-9).
    """
    x = np.atleast_2d(np.asarray(x, dtype=float))
    u = np.atleast_2d(np.asarray(u, dtype=float))
    w = np.concatenate([x, u], axis=1)
    P, n = w.shape
    h = eps * np.maximum(1.0, np.abs(w))
    W = np.repeat(w[None, :, :], 2 * n + 1, axis=0)
    for i in range(n):
        W[1 + 2 * i, :, i] += h[:, i]
        W[2 + 2 * i, :, i] -= h[:, i]
    F = np.asarray(fun(W[..., :nx], W[..., nx:]))
    if F.ndim == 2:
        F = F[..., None]
    J = np.empty((P, F.shape[-1], n))
    for i in range(n):
        J[:, :, i] = (F[1 + 2 * i] - F[2 + 2 * i]) / (2 * h[:, i, None])
    return F[0], J[:, :, :nx], J[:, :, nx:]


def fd_hessian(fun, x, u, nx, eps=1e-4):
    """fd_hessian(fun, x[P, nx], u[P, nu], nx) -> H[P, k, nx+nu, nx+nu]: second derivatives of each output
    by central differences (steps eps * max(1, |w_i|); truncation and rounding ~1e-8 relative)."""
    x = np.atleast_2d(np.asarray(x, dtype=float))
    u = np.atleast_2d(np.asarray(u, dtype=float))
    w = np.concatenate([x, u], axis=1)
    P, n = w.shape
    h = eps * np.maximum(1.0, np.abs(w))
    pairs = [(i, j) for i in range(n) for j in range(i, n)]
    W = np.repeat(w[None, :, :], 1 + 4 * len(pairs), axis=0)
    for k, (i, j) in enumerate(pairs):
        for q, (si, sj) in enumerate(((1, 1), (1, -1), (-1, 1), (-1, -1))):
            W[1 + 4 * k + q, :, i] += si * h[:, i]
            W[1 + 4 * k + q, :, j] += sj * h[:, j]
    F = np.asarray(fun(W[..., :nx], W[..., nx:]))
    if F.ndim == 2:
        F = F[..., None]
    H = np.empty((P, F.shape[-1], n, n))
    for k, (i, j) in enumerate(pairs):
        d = (F[1 + 4 * k] - F[2 + 4 * k] - F[3 + 4 * k] + F[4 + 4 * k]) / (4 * h[:, i, None] * h[:, j, None])
        H[:, :, i, j] = d
        H[:, :, j, i] = d
    return H
