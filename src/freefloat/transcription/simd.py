"""Compiled node Functions that evaluate a batch of nodes at once, in the processor's vectors.

CasADi generates straight-line scalar C for an SX Function: one statement per operation, on
local variables (``a0012=(a0007*a0011);``). The node Functions of a collocation NLP are
evaluated at hundreds of nodes with the same code, so the same statements can run on a batch
of nodes side by side: declared as GCC/Clang vector types (``vector_size``), each local holds
one value per node, and the compiler emits one AVX2 or AVX-512 instruction where the scalar code
had one instruction per node. :func:`batched_source` rewrites the generated C that way; the
batched Function takes ``batch`` columns (nodes) per input and returns ``batch`` columns per
output, in the memory layout CasADi's ``map`` uses, so ``f_batched.map(n / batch)`` is
``f.map(n)``.

The arithmetic is the scalar code's, operation for operation (``-ffp-contract=off``: no fused
multiply-adds that the scalar code does not have), so the results are the same to the last bit.
Measured on the 7-joint satellite arm's node Hessian (276k operations, 208 nodes, gcc 12 -O1,
AMD EPYC): 28-35 ms scalar, 8.6-10.1 ms for batches of 4 (AVX2), 6.4-8.2 ms for batches of 8
(AVX-512), each compiled in about 30 s like the scalar code. Without a vector instruction set
(plain x86-64, SSE2), gcc lowers the vectors itself: 2x faster code but a compile of 2.5 to 5.5
minutes, so no batch is used there (:func:`native_batch`).

This module reads and writes text only and imports nothing of freefloat, so that the
background compile process (:mod:`freefloat.transcription.jit`) can load it by its path.
"""

from __future__ import annotations

import os
import platform
import re
import sys
from dataclasses import dataclass


@dataclass(frozen=True)
class Batch:
    """How many nodes one call of a compiled node Function evaluates, and the compiler flags of
    the vector instructions that width needs (``width`` 1: scalar code, no flags)."""

    width: int
    flags: tuple[str, ...] = ()


SCALAR = Batch(1)

WIDTHS = {
    4: ("avx2", ("-mavx2", "-ffp-contract=off")),
    8: ("avx512f", ("-mavx512f", "-ffp-contract=off")),
}
"""Batch width -> the x86-64 CPU feature (``/proc/cpuinfo`` flag) it needs and its flags."""


def cpu_features() -> frozenset[str]:
    """The CPU's feature flags as Linux reports them (empty elsewhere or when unreadable)."""
    if not sys.platform.startswith("linux"):
        return frozenset()
    try:
        with open("/proc/cpuinfo", encoding="utf-8", errors="replace") as info:
            for line in info:
                if line.startswith("flags"):
                    return frozenset(line.partition(":")[2].split())
    except OSError:
        pass
    return frozenset()


def supported(width: int) -> bool:
    """Whether this machine runs batches of ``width`` (1 always)."""
    if width == 1:
        return True
    if width not in WIDTHS or platform.machine().lower() not in ("x86_64", "amd64"):
        return False
    return WIDTHS[width][0] in cpu_features()


def batch_of(width: int) -> Batch:
    """The :class:`Batch` of ``width`` (call :func:`supported` first)."""
    return SCALAR if width == 1 else Batch(width, WIDTHS[width][1])


def native_batch() -> Batch:
    """The widest batch this machine runs: 8 with AVX-512, 4 with AVX2, else 1.

    ``FREEFLOAT_NODE_BATCH`` (``1``, ``4`` or ``8``) overrides it where supported.
    """
    wanted = os.environ.get("FREEFLOAT_NODE_BATCH", "").strip()
    if wanted.isdigit() and supported(int(wanted)):
        return batch_of(int(wanted))
    for width in sorted(WIDTHS, reverse=True):
        if supported(width):
            return batch_of(width)
    return SCALAR


# -- the rewrite of the generated C ----------------------------------------------------------

_LOCAL = r"a\d+"
_NUMBER = r"-?(?:\d+\.\d*|\.\d+|\d+)(?:e[-+]?\d+)?"
_DECLARATION = re.compile(rf"\s*casadi_real ({_LOCAL}(?:, {_LOCAL})*);")
_LOAD = re.compile(rf"\s*({_LOCAL})=arg\[(\d+)\]\? arg\[\2\]\[(\d+)\] : 0;")
_STORE = re.compile(rf"\s*if \(res\[(\d+)\]!=0\) res\[\1\]\[(\d+)\]=({_LOCAL});")
_CONSTANT = re.compile(rf"\s*({_LOCAL})=({_NUMBER});")
_ARITHMETIC = re.compile(
    rf"\s*{_LOCAL}=(?:{_LOCAL}|\((?:-{_LOCAL}|(?:{_LOCAL}|{_NUMBER})[-+*/](?:{_LOCAL}|{_NUMBER}))\));"
)
_COMPARISON = re.compile(rf"\s*({_LOCAL})=\(({_LOCAL})(<=|<|==|!=|&&|\|\|)({_LOCAL})\);")
_NOT = re.compile(rf"\s*({_LOCAL})=\(!({_LOCAL})\);")
_IF_ELSE_ZERO = re.compile(rf"\s*({_LOCAL})=\(({_LOCAL})\?({_LOCAL}):0\);")
_CALL = re.compile(rf"\s*({_LOCAL})=([A-Za-z_]\w*)\(({_LOCAL}(?:,{_LOCAL})*)\);")
_DENSE_COLUMN = re.compile(r"static const casadi_int (casadi_s\d+)\[(\d+)\] = \{([^}]*)\};")

MATH_FUNCTIONS = frozenset(
    {
        "sin",
        "cos",
        "tan",
        "asin",
        "acos",
        "atan",
        "sinh",
        "cosh",
        "tanh",
        "asinh",
        "acosh",
        "atanh",
        "exp",
        "expm1",
        "log",
        "log1p",
        "log10",
        "sqrt",
        "cbrt",
        "fabs",
        "floor",
        "ceil",
        "erf",
        "atan2",
        "pow",
        "hypot",
        "fmod",
        "fmin",
        "fmax",
        "copysign",
    }
)
"""C library functions a batched statement may call (lane by lane); besides these, the
``casadi_*`` helpers the generated file defines."""

_COMPARISON_NAMES = {"<": "lt", "<=": "le", "==": "eq", "!=": "ne", "&&": "and", "||": "or"}


def batched_source(source: str, width: int) -> str | None:
    """``source`` (CasADi's C for one SX Function) rewritten to evaluate ``width`` nodes a call.

    Every input and output becomes ``width`` columns (the ``k``-th node's values ``n`` entries
    after the ``(k-1)``-th, ``n`` the scalar size). Returns None, and the caller compiles the
    scalar code, where the file is not one this rewrite knows statement by statement: more
    than one function body, a work vector, an input or output that is not a dense column, or
    a statement of another form.
    """
    if width < 2 or source.count("static int casadi_f") != 1:
        return None
    head, marker, rest = source.partition("static int casadi_f0(")
    if not marker:
        return None
    signature, brace, rest = rest.partition("{\n")
    body, end, tail = rest.partition("\n}\n")
    if not (brace and end):
        return None
    sizes = _dense_columns(head)
    if sizes is None:
        return None
    inputs = _port_sizes(tail, "sparsity_in", sizes)
    outputs = _port_sizes(tail, "sparsity_out", sizes)
    if inputs is None or outputs is None:
        return None
    helpers = set(re.findall(r"casadi_real (casadi_\w+)\(", head))
    lines: list[str] = []
    calls: dict[str, int] = {}
    comparisons: set[str] = set()
    for line in body.split("\n"):
        rewritten = _statement(line, width, inputs, outputs, helpers, calls, comparisons)
        if rewritten is None:
            return None
        lines.append(rewritten)
    head = _DENSE_COLUMN.sub(lambda m: _widened(m, width), head)
    prelude = _prelude(width, calls, comparisons)
    return head + prelude + marker + signature + brace + "\n".join(lines) + end + tail


def _dense_columns(head: str) -> dict[str, int] | None:
    """The sparsity patterns of the file: name -> rows, when each is a dense column."""
    found: dict[str, int] = {}
    for name, _, values in _DENSE_COLUMN.findall(head):
        numbers = [int(v) for v in values.split(",")]
        if len(numbers) != 3 or numbers[1] != 1 or numbers[2] != 1:
            return None
        found[name] = numbers[0]
    return found


def _port_sizes(tail: str, which: str, sizes: dict[str, int]) -> dict[int, int] | None:
    match = re.search(rf"_{which}\(casadi_int i\) \{{\s*switch \(i\) \{{(.*?)\}}", tail, re.S)
    if match is None:
        return None
    cases = re.findall(r"case (\d+): return (casadi_s\d+);", match.group(1))
    if not all(pattern in sizes for _, pattern in cases):
        return None
    return {int(i): sizes[pattern] for i, pattern in cases}


def _widened(match: re.Match, width: int) -> str:
    rows = match.group(3).split(",")[0].strip()
    return f"static const casadi_int {match.group(1)}[3] = {{{rows}, {width}, 1}};"


def _statement(
    line: str,
    width: int,
    inputs: dict[int, int],
    outputs: dict[int, int],
    helpers: set[str],
    calls: dict[str, int],
    comparisons: set[str],
) -> str | None:
    stripped = line.strip()
    if not stripped or stripped == "return 0;" or _ARITHMETIC.fullmatch(line):
        return line  # the vector type's own operators (a scalar operand is broadcast)
    if match := _DECLARATION.fullmatch(line):
        return f"  freefloat_batch_t {match.group(1)};"
    if match := _CONSTANT.fullmatch(line):
        return f"  {match.group(1)}=FREEFLOAT_BROADCAST({match.group(2)});"
    if match := _LOAD.fullmatch(line):
        local, port, index = match.group(1), int(match.group(2)), int(match.group(3))
        if port not in inputs:
            return None
        lanes = ", ".join(f"arg[{port}][{index + k * inputs[port]}]" for k in range(width))
        return f"  {local}=arg[{port}] ? (freefloat_batch_t){{{lanes}}} : FREEFLOAT_BROADCAST(0.);"
    if match := _STORE.fullmatch(line):
        port, index, local = int(match.group(1)), int(match.group(2)), match.group(3)
        if port not in outputs:
            return None
        lanes = " ".join(
            f"res[{port}][{index + k * outputs[port]}]={local}[{k}];" for k in range(width)
        )
        return f"  if (res[{port}]!=0) {{ {lanes} }}"
    if match := _COMPARISON.fullmatch(line):
        name = _COMPARISON_NAMES[match.group(3)]
        comparisons.add(match.group(3))
        return f"  {match.group(1)}=freefloat_batch_{name}({match.group(2)},{match.group(4)});"
    if match := _NOT.fullmatch(line):
        comparisons.add("!")
        return f"  {match.group(1)}=freefloat_batch_not({match.group(2)});"
    if match := _IF_ELSE_ZERO.fullmatch(line):
        comparisons.add("?")
        return (
            f"  {match.group(1)}=freefloat_batch_if_else_zero({match.group(2)},{match.group(3)});"
        )
    if match := _CALL.fullmatch(line):
        name, arguments = match.group(2), match.group(3)
        if name not in MATH_FUNCTIONS and name not in helpers:
            return None
        arity = arguments.count(",") + 1
        if calls.setdefault(name, arity) != arity:
            return None
        return f"  {match.group(1)}=freefloat_batch_{name}({arguments});"
    return None


def _prelude(width: int, calls: dict[str, int], comparisons: set[str]) -> str:
    """The vector type, the broadcast, and a lane-by-lane wrapper of each function called."""
    lanes = f"for (int k = 0; k < {width}; ++k)"
    parts = [
        f"typedef casadi_real freefloat_batch_t __attribute__((vector_size({8 * width})));",
        "#define FREEFLOAT_BROADCAST(x) ((freefloat_batch_t){0} + (casadi_real)(x))",
    ]
    for name, arity in sorted(calls.items()):
        if name == "casadi_sq":
            parts.append(
                "static inline freefloat_batch_t freefloat_batch_casadi_sq(freefloat_batch_t x) "
                "{ return x*x; }"
            )
            continue
        names = "xyzw"[:arity]
        params = ", ".join(f"freefloat_batch_t {p}" for p in names)
        args = ", ".join(f"{p}[k]" for p in names)
        parts.append(
            f"static inline freefloat_batch_t freefloat_batch_{name}({params}) "
            f"{{ freefloat_batch_t r; {lanes} r[k] = {name}({args}); return r; }}"
        )
    operators = {"<": "<", "<=": "<=", "==": "==", "!=": "!=", "&&": "&&", "||": "||"}
    for symbol in sorted(comparisons):
        if symbol in operators:
            name = _COMPARISON_NAMES[symbol]
            parts.append(
                f"static inline freefloat_batch_t freefloat_batch_{name}(freefloat_batch_t x, "
                f"freefloat_batch_t y) {{ freefloat_batch_t r; {lanes} r[k] = x[k] {symbol} y[k]; "
                "return r; }"
            )
        elif symbol == "!":
            parts.append(
                "static inline freefloat_batch_t freefloat_batch_not(freefloat_batch_t x) "
                f"{{ freefloat_batch_t r; {lanes} r[k] = !x[k]; return r; }}"
            )
        else:
            parts.append(
                "static inline freefloat_batch_t freefloat_batch_if_else_zero(freefloat_batch_t c, "
                f"freefloat_batch_t x) {{ freefloat_batch_t r; {lanes} r[k] = c[k] ? x[k] : 0; "
                "return r; }"
            )
    return "\n".join(parts) + "\n\n"


def rewrite_file(path: str, width: int) -> bool:
    """Rewrite the C file at ``path`` in place by :func:`batched_source`; False (the file left
    as it is, scalar) where the rewrite does not apply."""
    with open(path, encoding="utf-8") as source:
        text = batched_source(source.read(), width)
    if text is None:
        return False
    with open(path, "w", encoding="utf-8") as target:
        target.write(text)
    return True
