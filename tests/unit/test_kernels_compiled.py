"""How latcosim/kernels.py is compiled: every function of the module is either compiled by
name (``KERNELS``, ``INLINED``) or listed as Python-only, so a new kernel cannot silently run
as a Python loop; kernels calling kernels compile (each callee is a dispatcher when the caller
is compiled). Under ``NUMBA_DISABLE_JIT=1`` (mutmut, tests/README.md) every kernel is the plain
function."""

from __future__ import annotations

import inspect

import numba
import numpy as np
import pytest
from numba.core.registry import CPUDispatcher

from latcosim import kernels

JIT = not numba.config.DISABLE_JIT


def _functions() -> dict:
    """The functions defined in latcosim/kernels.py (plain or compiled), by name."""
    out = {}
    for name, value in vars(kernels).items():
        plain = getattr(value, "py_func", value)
        if inspect.isfunction(plain) and plain.__module__ == kernels.__name__:
            out[name] = value
    return out


def test_every_function_is_compiled_or_python_only():
    # Without the functions of mutmut's copy of the module (x_<name>__mutmut_*).
    names = {n for n in _functions() if "__mutmut_" not in n}
    listed = set(kernels.KERNELS) | set(kernels.INLINED) | set(kernels.PYTHON_ONLY)
    assert names == listed
    assert not set(kernels.KERNELS) & set(kernels.INLINED)


@pytest.mark.skipif(not JIT, reason="NUMBA_DISABLE_JIT: the kernels are plain functions")
def test_kernels_are_cached_dispatchers_and_helpers_inlined():
    for name in kernels.KERNELS + kernels.INLINED:
        kernel = getattr(kernels, name)
        assert isinstance(kernel, CPUDispatcher), name
        assert kernel._cache.__class__.__name__ == "FunctionCache", name
        inline = "always" if name in kernels.INLINED else "never"
        assert kernel.targetoptions.get("inline", "never") == inline, name
    for name in kernels.PYTHON_ONLY:
        assert inspect.isfunction(getattr(kernels, name)), name


@pytest.mark.skipif(not JIT, reason="NUMBA_DISABLE_JIT: the kernels are plain functions")
def test_a_kernel_calling_kernels_compiles_to_machine_code():
    """``poses`` calls ``poses_into``, which calls the inlined ``_mod``: compiled in
    nopython mode (a signature; numba fails on a callee that is a plain Python function),
    with the SUMO angle of a car heading north-east (psi = pi/4: 45 deg). Loaded from the
    cache, the callee's code comes within the caller's (``poses_into`` itself then has no
    signature)."""
    state = np.array([[1.0, 2.0, np.pi / 4.0, 0.0, 0.0]])
    out = kernels.poses(state, 2.0)
    np.testing.assert_allclose(out[:, 0], [1.0 + np.sqrt(2.0), 2.0 + np.sqrt(2.0), 45.0],
                               rtol=0, atol=1e-12)
    assert kernels.poses.signatures
