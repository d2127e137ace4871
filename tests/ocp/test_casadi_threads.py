"""The casadi backend holds MUMPS's OpenBLAS to one thread during a solve, and only then."""

from __future__ import annotations

import ctypes
import os
from pathlib import Path

import casadi as ca

from solver.ocp.casadi_backend import CASADI_OPENBLAS, _one_blas_thread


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
