"""Calling CasADi functions from Python without conversion overhead.

A plain call converts every argument between numpy and CasADi and costs ~15 µs even for a tiny
compiled function; through a FunctionBuffer bound to preallocated numpy arrays it costs
~0.2 µs. Arrays are flat and column-major (CasADi's layout); ``view`` gives the matrix shape.
Outputs of one function can be bound as inputs of another, so phases share memory.
"""
from __future__ import annotations

import numpy as np


class BufferedFunction:
    """A CasADi Function with numpy arrays bound to every (dense) input and output."""

    def __init__(self, function) -> None:
        self.function = function
        self._buffer, self._evaluate = function.buffer()
        self.inputs: dict[str, np.ndarray] = {}
        self.outputs: dict[str, np.ndarray] = {}
        self._shapes: dict[str, tuple[int, int]] = {}
        for i, name in enumerate(function.name_in()):
            self.bind_input(name, np.zeros(function.sparsity_in(i).nnz()))
            self._shapes[name] = function.sparsity_in(i).shape
        for i, name in enumerate(function.name_out()):
            sp = function.sparsity_out(i)
            if not sp.is_dense():
                raise ValueError(f"{function.name()}: output '{name}' must be dense")
            array = np.zeros(sp.nnz())
            self.outputs[name] = array
            self._shapes["out:" + name] = sp.shape
            self._buffer.set_res(i, memoryview(array))

    def bind_input(self, name: str, array: np.ndarray) -> None:
        """Make ``array`` (flat, float64, contiguous) the storage of input ``name``."""
        index = self.function.index_in(name)
        if array.dtype != np.float64 or not array.flags["C_CONTIGUOUS"] or array.ndim != 1:
            raise ValueError(f"input '{name}' needs a flat contiguous float64 array")
        if array.size != self.function.sparsity_in(index).nnz():
            raise ValueError(f"input '{name}' needs {self.function.sparsity_in(index).nnz()} "
                             f"values, got {array.size}")
        self.inputs[name] = array
        self._buffer.set_arg(index, memoryview(array))

    def bind_output(self, name: str, array: np.ndarray) -> None:
        """Make ``array`` (flat, float64, contiguous) the storage of output ``name``."""
        index = self.function.index_out(name)
        if array.dtype != np.float64 or not array.flags["C_CONTIGUOUS"] or array.ndim != 1 \
                or array.size != self.function.sparsity_out(index).nnz():
            raise ValueError(f"output '{name}' needs a flat contiguous float64 array of "
                             f"{self.function.sparsity_out(index).nnz()} values")
        self.outputs[name] = array
        self._buffer.set_res(index, memoryview(array))

    def __call__(self) -> None:
        self._evaluate()

    def view(self, name: str, output: bool = True) -> np.ndarray:
        """The matrix shape of an input or output (a view, column-major)."""
        array = self.outputs[name] if output else self.inputs[name]
        shape = self._shapes[("out:" + name) if output else name]
        return array.reshape(shape, order="F")
