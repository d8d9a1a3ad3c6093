"""numpy's own float64 ``exp`` and ``log`` inner loops, as addresses a compiled loop can call.

The compiled sensor pipeline (:mod:`.kernels`) must take exp and log from numpy (its SIMD
versions differ from any other in the last bit for some inputs). Called from Python between
the loops, they were five numpy calls a control tick, each ~10-20 us inside the trial, where
the physics leaves the caches cold (the first call after a cold start costs that whatever the
array's size). The same loops called from inside one compiled call cost what their arithmetic
does.

A ufunc's inner loops are the ``functions`` table of its C object (``PyUFuncObject`` in
numpy's ``ufuncobject.h``: after the object header, ``int nin, nout, nargs, identity``, then
``functions``, ``data``, ``int ntypes, reserved1``, ``name``, ``types``). :func:`unary_loop`
reads the first ``d->d`` entry there, the one numpy's type resolution picks, only after the
header it read has the ufunc's own name, argument count and type list; anything else gives
None and the pipeline keeps calling numpy. :func:`unary_loop_matches` then compares the loop,
called as numpy calls it, with numpy's results before the pipeline uses it.
"""

from __future__ import annotations

import ctypes
from typing import NamedTuple

import numpy as np

_HEAD = 16  # PyObject_HEAD: ob_refcnt, ob_type
_P = ctypes.sizeof(ctypes.c_void_p)
_LOOP = ctypes.CFUNCTYPE(
    None,
    ctypes.POINTER(ctypes.c_void_p),
    ctypes.POINTER(ctypes.c_ssize_t),
    ctypes.POINTER(ctypes.c_ssize_t),
    ctypes.c_void_p,
)


class Loop(NamedTuple):
    """A unary inner loop: ``fn(char **args, npy_intp *dims, npy_intp *steps, void *data)``."""

    fn: int
    data: int


def unary_loop(uf: np.ufunc) -> Loop | None:
    """``uf``'s float64 -> float64 inner loop, or None where its C object does not read as
    numpy's ``PyUFuncObject`` (module docstring)."""
    if _P != 8 or uf.nin != 1 or uf.nout != 1:
        return None
    base = id(uf)

    def at(off: int, t: type[ctypes.c_int] | type[ctypes.c_void_p]) -> int:
        return int(t.from_address(base + off).value or 0)

    nin, nout, nargs = (at(_HEAD + 4 * i, ctypes.c_int) for i in range(3))
    funcs, data = at(_HEAD + 16, ctypes.c_void_p), at(_HEAD + 16 + _P, ctypes.c_void_p)
    ntypes = at(_HEAD + 16 + 2 * _P, ctypes.c_int)
    name_p = at(_HEAD + 24 + 2 * _P, ctypes.c_void_p)
    types_p = at(_HEAD + 24 + 3 * _P, ctypes.c_void_p)
    if (nin, nout, nargs, ntypes) != (1, 1, 2, uf.ntypes) or not (funcs and name_p and types_p):
        return None
    if ctypes.string_at(name_p) != uf.__name__.encode():
        return None
    codes = ctypes.string_at(types_p, 2 * ntypes)
    if codes != bytes(np.dtype(c).num for t in uf.types for c in (t[0], t[-1])):
        return None
    want = bytes([np.dtype(np.float64).num] * 2)
    for i in range(ntypes):
        if codes[2 * i : 2 * i + 2] == want:
            fn = ctypes.c_void_p.from_address(funcs + _P * i).value
            d = ctypes.c_void_p.from_address(data + _P * i).value if data else None
            return Loop(int(fn), int(d or 0)) if fn else None
    return None


def call_unary(loop: Loop, x: np.ndarray, out: np.ndarray) -> None:
    """``loop`` over 1-d float64 ``x`` into ``out`` (their own strides), as numpy calls it."""
    args = (ctypes.c_void_p * 2)(x.ctypes.data, out.ctypes.data)
    dims = (ctypes.c_ssize_t * 1)(x.shape[0])
    steps = (ctypes.c_ssize_t * 2)(x.strides[0], out.strides[0])
    _LOOP(loop.fn)(args, dims, steps, loop.data or None)


def unary_loop_matches(uf: np.ufunc, loop: Loop, x: np.ndarray, out_stride: int = 1) -> bool:
    """Whether ``loop`` gives ``uf``'s bits on ``x`` (1-d, contiguous), writing into a
    contiguous or every ``out_stride``-th element of a buffer as the pipeline does."""
    want = np.zeros(x.shape[0] * out_stride)
    with np.errstate(all="ignore"):
        uf(x, out=want[::out_stride])
    got = np.zeros_like(want)
    call_unary(loop, x, got[::out_stride])
    return bool(np.array_equal(got.view(np.int64), want.view(np.int64)))
