"""CasADi's straight-line C, cut into small functions, computes what the whole function did."""

from __future__ import annotations

import ctypes
import re
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from solver.native.library import compile_library
from solver.native.straight_line import split_source
from solver.ocp.casadi_cache import (
    COMPILE_FLAGS,
    UNCUT_FLAGS,
    WHOLE_MAX_CHARS,
    compile_flags,
    generated_source,
)

_HEAD = (
    "static int casadi_f0(const casadi_real** arg, casadi_real** res, casadi_int* iw, "
    "casadi_real* w, int mem) {"
)


def _tangled() -> ca.Function:
    """An SX function of a few thousand operations whose locals CasADi reuses, with sparse
    and dense outputs, a comparison and the inline helpers (casadi_sq, fmin, sign)."""
    x, y = ca.SX.sym("x", 6), ca.SX.sym("y", 3)
    terms = [x[i] * y[i % 3] + ca.sin(x[(i + 1) % 6]) for i in range(6)]
    for round_ in range(6):
        terms = [
            ca.if_else(t > 0.1 * round_, ca.sqrt(t**2 + 1.0), ca.fmin(t, -0.5) * ca.cos(u))
            + ca.sign(u) * u**2 / (1.0 + terms[(k + 2) % 6] ** 2)
            for k, (t, u) in enumerate(zip(terms, terms[1:] + terms[:1], strict=True))
        ]
    hessian = ca.hessian(sum(terms), ca.vertcat(x, y))[0]
    return ca.Function("tangled", [x, y], [ca.vertcat(*terms), hessian])


def test_the_cut_function_computes_what_casadi_s_did(tmp_path: Path) -> None:
    function = _tangled()
    source = generated_source(function)
    statements = len(re.findall(r"^  (a\d+=|if \(res)", source, flags=re.M))
    split = split_source(source, statements=7)
    assert split.functions == ("casadi_f0",)
    assert split.pieces == -(-statements // 7) > 100
    library = compile_library(split.source, tmp_path, "tangled", flags=COMPILE_FLAGS)
    compiled = ca.external("tangled", str(library))
    rng = np.random.default_rng(7)
    for _ in range(5):
        x, y = rng.standard_normal(6), rng.standard_normal(3)
        for fast, reference in zip(compiled(x, y), function(x, y), strict=True):
            a, b = np.asarray(ca.densify(fast)), np.asarray(ca.densify(reference))
            assert np.all(np.isfinite(b))
            np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12 * max(1.0, np.abs(b).max()))


_PASSING = f"""#define casadi_real double
#define casadi_int long long
{_HEAD}
  casadi_real a0000, a0001, a0002;
  a0000=arg[0]? arg[0][0] : 0;
  a0001=(a0000*a0000);
  a0000=3.;
  a0002=(a0000+1.);
  if (res[0]!=0) res[0][0]=a0001;
  if (res[0]!=0) res[0][1]=a0002;
  return 0;
}}
int entry(const casadi_real** arg, casadi_real** res) {{ return casadi_f0(arg, res, 0, 0, 0); }}
"""


def _pieces(source: str) -> list[str]:
    return re.findall(r"_piece\d+\(.*?\{\n(.*?)\n\}", source, flags=re.S)


def _run(source: str, tmp_path: Path, stem: str, x: float) -> list[float]:
    library = ctypes.CDLL(str(compile_library(source, tmp_path, stem, flags=COMPILE_FLAGS)))
    argument, result = (ctypes.c_double * 1)(x), (ctypes.c_double * 2)()
    arg = (ctypes.POINTER(ctypes.c_double) * 1)(argument)
    res = (ctypes.POINTER(ctypes.c_double) * 1)(result)
    assert library.entry(arg, res) == 0
    return list(result)


def test_only_what_a_later_piece_reads_crosses_a_cut(tmp_path: Path) -> None:
    """a0001 passes through the middle piece untouched; a0000 is written again in it before
    anything reads it, so the first piece does not store it; nothing is stored at the end."""
    split = split_source(_PASSING, statements=2)
    first, middle, last = _pieces(split.source)
    assert re.findall(r"a\[\d\]=a\d+;", first) == ["a[1]=a0001;"]
    assert re.findall(r"a\d+=a\[\d\];", middle) == []
    assert re.findall(r"a\[\d\]=a\d+;", middle) == ["a[2]=a0002;"]
    assert re.findall(r"a\d+=a\[\d\];", last) == ["a0001=a[1];", "a0002=a[2];"]
    assert re.findall(r"a\[\d\]=a\d+;", last) == []
    assert _run(split.source, tmp_path, "split", 1.5) == [2.25, 4.0]
    assert _run(_PASSING, tmp_path, "whole", 1.5) == [2.25, 4.0]


@pytest.mark.parametrize(
    "statement",
    [
        "  a0002=w[0];",  # the work vector
        "  if (casadi_f1(arg, res, iw, w, 0)) return 1;",  # another generated function
        "  for (i=0; i<2; ++i) a0002=a0001;",  # a loop
        "  a0002=(a0001+a0003);",  # a local read before anything wrote it
    ],
)
def test_a_function_that_is_not_plain_straight_line_is_left_whole(statement: str) -> None:
    source = _PASSING.replace(
        "  if (res[0]!=0) res[0][0]", f"{statement}\n  if (res[0]!=0) res[0][0]"
    ).replace("a0001, a0002;", "a0001, a0002, a0003;")
    split = split_source(source, statements=2)
    assert split.source == source
    assert split.functions == ()
    assert split.pieces == 0


def test_a_short_function_is_left_whole_and_a_piece_needs_a_statement() -> None:
    assert split_source(_PASSING, statements=6).source == _PASSING
    with pytest.raises(ValueError, match="at least one statement, got 0"):
        split_source(_PASSING, statements=0)


def test_a_large_source_with_nothing_cut_is_compiled_as_before_the_cut() -> None:
    """-O1 on a whole stage Hessian takes minutes: a source the cut cannot handle (here the
    work vector in every statement) goes to gcc at -O0 once it is large, at -O1 while small."""
    statement = "  a0002=w[0];\n"
    repeats = WHOLE_MAX_CHARS // len(statement) + 1
    large = _PASSING.replace("  a0000=3.;\n", statement * repeats)
    assert len(large) > WHOLE_MAX_CHARS
    split = split_source(large, statements=2)
    assert split.functions == ()
    assert compile_flags(split, len(large)) == UNCUT_FLAGS
    small = split_source(_PASSING.replace("  a0000=3.;\n", statement), statements=2)
    assert compile_flags(small, len(_PASSING)) == COMPILE_FLAGS
    cut = split_source(_PASSING, statements=2)
    assert cut.functions == ("casadi_f0",)
    assert compile_flags(cut, 10 * WHOLE_MAX_CHARS) == COMPILE_FLAGS
