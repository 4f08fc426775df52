"""The nominal NMPC's terminal set Z̄_N: the maximal output-admissible set of the terminal law.

For the linearisation at upright, x⁺ = A x + B u, under the LQR law u = K x whose cost-to-go is
the terminal weight P̄_N, the maximal output-admissible set (Gilbert and Tan, 1991) of the
symmetric constraints |C x| ≤ b is

    O_∞ = {x : |C (A + B K)^k x| ≤ b,  k = 0, 1, …},

positively invariant under the law and admissible by construction. With ρ(A + B K) < 1 and
(A + B K, C) observable it is a bounded polytope given by finitely many k: the first t* for
which every row of step t* + 1 is implied by the rows of steps 0..t* (one LP per row). Rows
implied by the others are then dropped.

The T-NMPC takes C = [the constrained state rows; K] and b = the bounds tightened by the tube's
limit T_∞ (every later stage's tightening is at most that), so a nominal terminal state in O_∞
admits the terminal law for ever within the tightened constraints, on the linearisation.
"""
from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from interfaces.paths import cache_dir

CACHE_DIR = cache_dir("terminal_set")


@dataclass(frozen=True)
class TerminalSet:
    """{x : |H x| ≤ h}, one row per ± pair."""

    rows: np.ndarray          # (m, n)
    bounds: np.ndarray        # (m,)
    determined_at_step: int   # t*

    def contains(self, x: np.ndarray, tol: float = 1e-9) -> bool:
        return bool(np.all(np.abs(self.rows @ x) <= self.bounds + tol))


def _max_along(direction: np.ndarray, rows: np.ndarray, bounds: np.ndarray) -> float:
    """max cᵀx s.t. |rows x| ≤ bounds (an LP)."""
    from scipy.optimize import linprog

    a_ub = np.vstack([rows, -rows])
    b_ub = np.concatenate([bounds, bounds])
    result = linprog(-direction, A_ub=a_ub, b_ub=b_ub, bounds=[(None, None)] * rows.shape[1],
                     method="highs")
    if result.status == 3:
        return np.inf
    if result.status != 0:
        raise RuntimeError(f"terminal set LP failed: {result.message}")
    return float(-result.fun)


def cached_maximal_admissible_set(a_cl: np.ndarray, c: np.ndarray, b: np.ndarray,
                                  cache_dir: Path | None = CACHE_DIR) -> TerminalSet:
    """maximal_admissible_set, solved once (hundreds of LPs: seconds, tens of seconds on a
    loaded machine, every time a node starts) and loaded from the cache after, keyed by the
    exact data it is solved from."""
    if cache_dir is None:
        return maximal_admissible_set(a_cl, c, b)
    digest = hashlib.sha256()
    for x in (a_cl, c, b):
        digest.update(np.ascontiguousarray(x, dtype=float).tobytes())
        digest.update(str(np.shape(x)).encode())
    path = Path(cache_dir) / f"{digest.hexdigest()[:24]}.npz"
    if path.is_file():
        data = np.load(path)
        return TerminalSet(data["rows"], data["bounds"], int(data["step"]))
    result = maximal_admissible_set(a_cl, c, b)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(f".{os.getpid()}.tmp.npz")
    np.savez(tmp, rows=result.rows, bounds=result.bounds, step=result.determined_at_step)
    tmp.replace(path)
    return result


def maximal_admissible_set(a_cl: np.ndarray, c: np.ndarray, b: np.ndarray,
                           max_steps: int = 1000, tol: float = 1e-9) -> TerminalSet:
    """O_∞ of x⁺ = a_cl x under |c x| ≤ b (b > 0), without redundant rows."""
    b = np.asarray(b, dtype=float)
    if np.any(b <= 0.0):
        raise ValueError(f"the terminal set's bounds must be positive, got {b}")
    rows, bounds = c.copy(), b.copy()
    power = a_cl.copy()
    for step in range(max_steps):
        candidates = c @ power
        if all(_max_along(r, rows, bounds) <= bj + tol for r, bj in zip(candidates, b)):
            return TerminalSet(*_prune(rows, bounds, tol), determined_at_step=step)
        rows, bounds = np.vstack([rows, candidates]), np.concatenate([bounds, b])
        power = a_cl @ power
    raise RuntimeError(f"the terminal set is not finitely determined within {max_steps} steps "
                       "(is the terminal law stable?)")


def _prune(rows: np.ndarray, bounds: np.ndarray, tol: float) -> tuple[np.ndarray, np.ndarray]:
    """Drop rows implied by the others (scaled to unit bound first)."""
    scaled = rows / bounds[:, None]
    keep = list(range(len(scaled)))
    for i in reversed(range(len(scaled))):
        others = [j for j in keep if j != i]
        if others and _max_along(scaled[i], scaled[others], np.ones(len(others))) <= 1.0 + tol:
            keep = others
    return rows[keep], bounds[keep]
