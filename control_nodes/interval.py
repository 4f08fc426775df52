r"""Interval arithmetic over CasADi SX functions: a rigorous enclosure of f(X) for a box X.

``enclose(f, lo, hi)`` runs the instruction list of an SX Function once on interval registers,
each a pair of numpy arrays (so many boxes are enclosed in one pass). Every operation returns an
interval that contains the exact result for every point of its operands:

* +, −, ×, ÷, x², 2x, −x, 1/x by the endpoint rules (a divisor interval that holds 0 gives
  [−∞, ∞]), each bound then moved one float outward (``np.nextafter``), so that the rounding of
  the float operation cannot lose a point;
* sin and cos by their endpoints and the extrema the interval holds (sin = 1 at π/2 + 2πk, −1
  at −π/2 + 2πk), moved outward by ``TRANSCENDENTAL_ULPS`` floats (libm's sin and cos are
  correct to within an ulp) and clipped to [−1, 1].

This is the natural interval extension: it over-approximates (x − x over [0, 1] gives [−1, 1]),
never under-approximates. Callers tame the over-approximation with small boxes and mean-value
forms (control_nodes.tube_certificate). An operation outside the list above raises.
"""
from __future__ import annotations

import numpy as np

TRANSCENDENTAL_ULPS = 4


def _down(x: np.ndarray) -> np.ndarray:
    return np.nextafter(x, -np.inf)


def _up(x: np.ndarray) -> np.ndarray:
    return np.nextafter(x, np.inf)


def _widen(lo: np.ndarray, hi: np.ndarray, ulps: int) -> tuple[np.ndarray, np.ndarray]:
    for _ in range(ulps):
        lo, hi = _down(lo), _up(hi)
    return lo, hi


def _mul(a, b):
    products = np.stack([a[0] * b[0], a[0] * b[1], a[1] * b[0], a[1] * b[1]])
    # 0 × ∞ (an unbounded operand times an exact zero) is 0, not nan
    products = np.where(np.isnan(products), 0.0, products)
    return _down(products.min(axis=0)), _up(products.max(axis=0))


def _inv(b):
    holds_zero = (b[0] <= 0.0) & (b[1] >= 0.0)
    with np.errstate(divide="ignore"):
        lo, hi = 1.0 / b[1], 1.0 / b[0]
    return (np.where(holds_zero, -np.inf, _down(lo)), np.where(holds_zero, np.inf, _up(hi)))


def _sq(a):
    lo2, hi2 = a[0] * a[0], a[1] * a[1]
    holds_zero = (a[0] <= 0.0) & (a[1] >= 0.0)
    return (np.where(holds_zero, 0.0, _down(np.minimum(lo2, hi2))), _up(np.maximum(lo2, hi2)))


def _holds(lo, hi, phase):
    """Whether [lo, hi] holds a point phase + 2πk."""
    k = np.ceil((lo - phase) / (2.0 * np.pi))
    return phase + 2.0 * np.pi * k <= hi


def _sin(a, shift: float = 0.0):
    lo, hi = a[0] + shift, a[1] + shift
    if shift:
        lo, hi = _widen(lo, hi, 1)
    s_lo, s_hi = np.sin(lo), np.sin(hi)
    out_lo, out_hi = np.minimum(s_lo, s_hi), np.maximum(s_lo, s_hi)
    out_lo, out_hi = _widen(out_lo, out_hi, TRANSCENDENTAL_ULPS)
    wide = (hi - lo) >= 2.0 * np.pi
    out_hi = np.where(wide | _holds(lo, hi, 0.5 * np.pi), 1.0, np.minimum(out_hi, 1.0))
    out_lo = np.where(wide | _holds(lo, hi, -0.5 * np.pi), -1.0, np.maximum(out_lo, -1.0))
    return out_lo, out_hi


def enclose(function, lo, hi) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Enclosures (lo, hi) of every output of ``function`` (a casadi.Function of SX, one dense
    column vector per input and output) over the boxes [lo, hi]: ``lo[i]``, ``hi[i]`` are arrays
    (n_i, boxes) for input i. Returns per output arrays (m_j, boxes)."""
    import casadi as ca

    if not function.is_a("SXFunction"):
        raise TypeError(f"{function.name()} is not an SX function (expand it first)")
    lo = [np.atleast_2d(np.asarray(x, dtype=float)) for x in lo]
    hi = [np.atleast_2d(np.asarray(x, dtype=float)) for x in hi]
    if len(lo) != function.n_in() or len(hi) != function.n_in():
        raise ValueError(f"{function.name()} takes {function.n_in()} inputs")
    boxes = lo[0].shape[1]
    for i, (a, b) in enumerate(zip(lo, hi)):
        if a.shape != (function.nnz_in(i), boxes) or b.shape != a.shape:
            raise ValueError(f"input {i}: expected ({function.nnz_in(i)}, {boxes}), "
                             f"got {a.shape} and {b.shape}")
        if (a > b).any():
            raise ValueError(f"input {i}: a lower bound above its upper bound")
    out_lo = [np.zeros((function.nnz_out(j), boxes)) for j in range(function.n_out())]
    out_hi = [np.zeros((function.nnz_out(j), boxes)) for j in range(function.n_out())]
    work: list = [None] * function.sz_w()
    binary = {ca.OP_ADD: lambda a, b: (_down(a[0] + b[0]), _up(a[1] + b[1])),
              ca.OP_SUB: lambda a, b: (_down(a[0] - b[1]), _up(a[1] - b[0])),
              ca.OP_MUL: _mul,
              ca.OP_DIV: lambda a, b: _mul(a, _inv(b))}
    unary = {ca.OP_ASSIGN: lambda a: a,
             ca.OP_NEG: lambda a: (-a[1], -a[0]),
             ca.OP_TWICE: lambda a: (2.0 * a[0], 2.0 * a[1]),
             ca.OP_SQ: _sq,
             ca.OP_INV: _inv,
             ca.OP_SIN: _sin,
             ca.OP_COS: lambda a: _sin(a, 0.5 * np.pi)}
    for k in range(function.n_instructions()):
        op = function.instruction_id(k)
        args, res = function.instruction_input(k), function.instruction_output(k)
        if op == ca.OP_INPUT:
            work[res[0]] = (lo[args[0]][args[1]], hi[args[0]][args[1]])
        elif op == ca.OP_OUTPUT:
            out_lo[res[0]][res[1]], out_hi[res[0]][res[1]] = work[args[0]]
        elif op == ca.OP_CONST:
            c = np.full(boxes, function.instruction_constant(k))
            work[res[0]] = (c, c)
        elif op in binary:
            work[res[0]] = binary[op](work[args[0]], work[args[1]])
        elif op in unary:
            work[res[0]] = unary[op](work[args[0]])
        else:
            raise NotImplementedError(f"{function.name()}: operation {op} has no interval rule")
    return out_lo, out_hi
