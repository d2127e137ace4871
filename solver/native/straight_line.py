"""CasADi's generated C for an SX function, cut into small functions for gcc.

CasADi generates an SX function as one straight-line C function: every statement assigns
one of a few thousand local ``double`` variables (``a0000``, ``a0001``, ... reused as the
evaluation goes on) or stores one into an output. A stage Hessian of the walk is 427,000
such statements over 6,777 variables, and gcc's optimisation is superlinear in the size of
one function: at ``-O1`` it took 102 s and 1.35 GB for that Hessian (its register
allocator alone 43 s), at ``-O0`` 21 s for code 1.9x slower.

:func:`split_source` cuts each such function into pieces of ``statements`` statements, each
its own function with its own locals; values that cross a cut go through one array on the
caller's stack. A piece loads the variables it reads before writing them (its live-ins)
and stores, at its end, those it wrote that a later piece reads before writing them (its
live-outs), found by one backward liveness pass over the pieces. The statements are
CasADi's, unchanged and in the same order, so the pieces compute exactly what the whole
function did. At 100 statements a piece the Hessian compiles at ``-O1`` in 46 s and runs as
fast as the whole function at ``-O1`` (0.71 against 1.31 ms at ``-O0``; docs/ocp.md,
"Compiled stage functions").

A function with any other statement (a call of another function, a loop, the work vector),
or one that reads a local before writing it, is left whole, as is one whose locals would
take more than ``MAX_STACK_BYTES`` of stack.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

STATEMENTS = 100  # statements per piece
MAX_STACK_BYTES = 1 << 20  # the values crossing cuts live on the caller's stack
_HEAD = re.compile(
    r"^static int (casadi_f\d+)\(const casadi_real\*\* arg, casadi_real\*\* res, "
    r"casadi_int\* iw, casadi_real\* w, int mem\) \{$"
)
_DECLARATION = re.compile(r"^  casadi_real (a\d+(?:, a\d+)*);$")
# one statement a line: an expression holds no ';' (two statements on a line are not admitted)
_ASSIGN = re.compile(r"^  (a\d+)=([^;]*);$")
_STORE = re.compile(r"^  if \(res\[(\d+)\]!=0\) res\[\1\]\[\d+\]=([^;]*);$")
_VARIABLE = re.compile(r"\ba\d+\b")
_NAME = re.compile(r"(?<![\w.])[A-Za-z_]\w*")
# What an expression may name besides the locals: the inputs, CasADi's inline helpers
# (casadi_sq, casadi_fmin, casadi_inf, ...) and C's math functions. Another generated
# function (casadi_f1, ...) takes the work vectors, so a body that calls one is left whole.
_MATH = re.compile(
    r"a?(sin|cos|tan)h?|atan2|sqrt|cbrt|exp|expm1|log|log10|log1p|pow|fabs|floor|ceil|fmod"
    r"|fmin|fmax|erf|erfinv|copysign|hypot"
)
_GENERATED_CALL = re.compile(r"casadi_f\d+$")
_DECLARED_PER_LINE = 12


@dataclass(frozen=True)
class Split:
    """A C source with its straight-line functions cut: the source, the names of the
    functions that were cut and the number of pieces made of them."""

    source: str
    functions: tuple[str, ...]
    pieces: int


def split_source(source: str, statements: int = STATEMENTS) -> Split:
    """``source`` (CasADi's generated C) with each straight-line function of more than
    ``statements`` statements cut into pieces of at most ``statements``; ValueError if
    ``statements`` < 1."""
    if statements < 1:
        raise ValueError(f"a piece needs at least one statement, got {statements}")
    lines = source.split("\n")
    out: list[str] = []
    functions: list[str] = []
    pieces = 0
    i = 0
    while i < len(lines):
        head = _HEAD.match(lines[i])
        parsed = _parse(lines, i) if head else None
        if head is None or parsed is None:
            out.append(lines[i])
            i += 1
            continue
        names, body, end = parsed
        cut = None
        if statements < len(body) and 8 * len(names) <= MAX_STACK_BYTES:
            cut = _cut(head.group(1), lines[i], names, body, statements)
        if cut is None:
            out.extend(lines[i:end])
        else:
            out.extend(cut)
            functions.append(head.group(1))
            pieces += -(-len(body) // statements)
        i = end
    return Split("\n".join(out), tuple(functions), pieces)


def _parse(lines: list[str], start: int) -> tuple[list[str], list[str], int] | None:
    """(locals, body statements, index past the closing brace) of the function whose head
    is at ``start``, or None unless its body is straight-line statements only."""
    j = start + 1
    names: list[str] = []
    while j < len(lines) and (declaration := _DECLARATION.match(lines[j])):
        names += declaration.group(1).split(", ")
        j += 1
    k = j
    while k < len(lines) and lines[k] != "  return 0;":
        line = lines[k]
        match = _ASSIGN.match(line) or _STORE.match(line)
        if match is None or not _plain(match.group(2)):
            return None
        k += 1
    if k + 1 >= len(lines) or lines[k + 1] != "}":
        return None
    return names, lines[j:k], k + 2


def _plain(expression: str) -> bool:
    """True if ``expression`` names only locals, ``arg``, inline helpers and math."""
    for name in _NAME.findall(expression):
        if _VARIABLE.fullmatch(name) or name == "arg" or _MATH.fullmatch(name):
            continue
        if name.startswith("casadi_") and not _GENERATED_CALL.match(name):
            continue
        return False
    return True


def _reads_and_writes(statement: str) -> tuple[list[str], str | None]:
    """The locals ``statement`` reads, and the one it writes (None for an output store)."""
    assign = _ASSIGN.match(statement)
    if assign is not None:
        return _VARIABLE.findall(assign.group(2)), assign.group(1)
    store = _STORE.match(statement)
    assert store is not None  # _parse admitted only these two forms
    return _VARIABLE.findall(store.group(2)), None


def _cut(
    name: str, head: str, names: list[str], body: list[str], statements: int
) -> list[str] | None:
    """The pieces of one function and the function calling them in order, or None if a
    statement reads a local before any statement wrote it (not code CasADi writes)."""
    chunks = [body[s : s + statements] for s in range(0, len(body), statements)]
    live_ins: list[set[str]] = []
    writes: list[set[str]] = []
    for chunk in chunks:
        read_first: set[str] = set()
        written: set[str] = set()
        for statement in chunk:
            reads, write = _reads_and_writes(statement)
            read_first.update(v for v in reads if v not in written)
            if write is not None:
                written.add(write)
        live_ins.append(read_first)
        writes.append(written)
    # backward pass: what each piece must leave in the array for the pieces after it
    live: set[str] = set()
    live_outs: list[set[str]] = [set() for _ in chunks]
    for c in range(len(chunks) - 1, -1, -1):
        live_outs[c] = live & writes[c]
        live = (live - writes[c]) | live_ins[c]
    if live:
        return None
    slot = {variable: index for index, variable in enumerate(names)}
    out: list[str] = []
    for c, chunk in enumerate(chunks):
        used = sorted(live_ins[c] | writes[c])
        out.append(
            f"static void {name}_piece{c}(const casadi_real** arg, casadi_real** res, "
            "casadi_real* restrict a) {"
        )
        for s in range(0, len(used), _DECLARED_PER_LINE):
            out.append("  casadi_real " + ", ".join(used[s : s + _DECLARED_PER_LINE]) + ";")
        out.extend(f"  {v}=a[{slot[v]}];" for v in sorted(live_ins[c]))
        out.extend(chunk)
        out.extend(f"  a[{slot[v]}]={v};" for v in sorted(live_outs[c]))
        out.append("}")
        out.append("")
    out.append(head)
    out.append(f"  casadi_real a[{len(names)}];")
    out.extend(f"  {name}_piece{c}(arg, res, a);" for c in range(len(chunks)))
    out.append("  return 0;")
    out.append("}")
    return out
