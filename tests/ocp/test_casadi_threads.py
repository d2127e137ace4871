"""The casadi backend holds MUMPS's OpenBLAS to one thread during a solve, and only then; its
stage derivatives are evaluated on EVALUATION_THREADS threads with the serial results."""

from __future__ import annotations

import ctypes
import os
from pathlib import Path

import casadi as ca
import numpy as np
from solved import problem, solved

from solver.ocp import casadi_backend
from solver.ocp.casadi_backend import CASADI_OPENBLAS, _one_blas_thread
from solver.ocp.casadi_cache import FunctionCache
from solver.ocp.casadi_jerk import JerkRows


def test_mumps_openblas_runs_one_thread_inside_and_its_count_is_restored() -> None:
    x = ca.MX.sym("x")
    ca.nlpsol("s", "ipopt", {"x": x, "f": x**2}, {"ipopt.sb": "yes", "print_time": False})
    blas = ctypes.CDLL(CASADI_OPENBLAS, mode=os.RTLD_NOLOAD | os.RTLD_LAZY)  # MUMPS's copy
    blas.openblas_set_num_threads(2)
    with _one_blas_thread():
        assert blas.openblas_get_num_threads() == 1
    assert blas.openblas_get_num_threads() == 2
    maps = Path("/proc/self/maps").read_text().splitlines()
    copies = {line.split()[-1] for line in maps if "tp-openblas" in line}
    assert len(copies) == 1, copies  # no second OpenBLAS loaded by the helper


def _derivatives(threads: int, monkeypatch) -> tuple[list[ca.Function], int, int]:
    """The default sit's jac_g, grad_f and hess_lag with the stage maps on ``threads``
    threads (CasADi's SX functions, no cache), and the NLP's sizes (x, g)."""
    monkeypatch.setattr(casadi_backend, "EVALUATION_THREADS", threads)
    sit = problem("sit")
    nlp = casadi_backend._Transcription(sit, solved("sit"), FunctionCache(None), JerkRows.of(sit))
    functions = [nlp.jacobian_function(), nlp.gradient_function(), nlp.hessian_function()]
    return functions, nlp.x.numel(), nlp.g.numel()


def test_threaded_stage_maps_give_the_serial_derivatives_bit_for_bit(monkeypatch) -> None:
    serial, nx, ng = _derivatives(1, monkeypatch)
    threaded, _, _ = _derivatives(2, monkeypatch)
    for function in threaded:  # the stage map runs on its threads (a ThreadMap of a Map)
        classes = [inner.class_name() for inner in function.find_functions()]
        assert "ThreadMap" in classes, (function.name(), classes)
    assert all("ThreadMap" not in [g.class_name() for g in f.find_functions()] for f in serial)
    rng = np.random.default_rng(15)
    x = 0.01 * rng.standard_normal(nx)
    lam_g = rng.standard_normal(ng)
    arguments = [[x, np.zeros(0)], [x, np.zeros(0)], [x, np.zeros(0), 0.7, lam_g]]
    for one, two, args in zip(serial, threaded, arguments, strict=True):
        for a, b in zip(one.call(args), two.call(args), strict=True):
            assert a.sparsity() == b.sparsity()
            a_nz, b_nz = np.asarray(a.nonzeros()), np.asarray(b.nonzeros())
            assert np.any(a_nz != 0.0)
            np.testing.assert_array_equal(a_nz, b_nz)
