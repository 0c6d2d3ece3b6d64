"""Ball arithmetic (python-flint's arb) for rigorous decisions on constants with transcendental parts.

A sympy constant such as cos(157/200) is exact but not rational; exact symbolic algebra on many of
them is slow. arb evaluates it as a ball guaranteed to contain the true value, and polynomial
operations on balls keep that guarantee, so a sign that is certain for the ball is certain for the
number. Undecided balls fall back to the exact engines.

Evaluators are compiled: the sympy expressions are translated once into a straight-line program
(identical subtrees share one register; ``cse = True`` adds sympy's common-subexpression
elimination), constant subexpressions (rationals, cos(157/200), pi) are evaluated once per working
precision, and each call only runs the program on the given balls. Every instruction is an arb
operation, so the result is still a rigorous enclosure of the exact value over the given balls.
"""

from __future__ import annotations

import operator
from collections.abc import Mapping, Sequence

import sympy as sp

from nlverify.model.system import as_sympy
from flint import arb, arb_mat, ctx

__all__ = ["ArbEvaluator", "MatrixArbEvaluator", "Program", "Unsupported", "ball_routh_hurwitz", "ball_matrix",
           "int_power"]


class Unsupported(Exception):
    """The expression uses a function the interval evaluator does not know."""


def int_power(x: arb, k: int) -> arb:
    """x**k (k >= 0) enclosing the exact range {t**k : t in x}, from the ends of x.

    arb's own ``x**k`` is a mid-radius power: [-h, h]**2 gives nan (exponent taken through log)
    and [-h, 2h]*[-h, 2h] includes negative numbers. t**k is monotone between its critical point
    0, so the range is the hull of the two end powers, plus 0 when k is even and x may hold 0.
    """
    if k == 0:
        return arb(1)
    if k == 1:
        return x
    if not x.is_finite():
        return x ** k
    lo, hi = x.lower(), x.upper()  # exact arb numbers: the ends of the ball
    a, b = lo, hi
    for _ in range(k - 1):
        a, b = a * lo, b * hi
    out = a.union(b)
    if k % 2 == 0 and not (x > 0 or x < 0):
        out = out.union(arb(0))
    return out


def _neg_power(x: arb, k: int) -> arb:
    return 1 / int_power(x, k)


def _root(x: arb, _unused) -> arb:
    return x.sqrt()


_UNARY = {
    sp.sin: arb.sin, sp.cos: arb.cos, sp.tan: arb.tan, sp.exp: arb.exp, sp.log: arb.log, sp.atan: arb.atan,
    sp.sinh: arb.sinh, sp.cosh: arb.cosh, sp.tanh: arb.tanh, sp.Abs: abs,
}
# a register holds an arb (or, for exponents, a Python int); instructions are (fn, a, b) -> fn(r[a], r[b])
_UNARY2 = {f: (lambda g: (lambda x, _unused: g(x)))(g) for f, g in _UNARY.items()}
_ADD, _MUL, _POW, _DIV = operator.add, operator.mul, operator.pow, operator.truediv


class Program:
    """Straight-line ball programs for several sympy expressions sharing their subexpressions.

    ``run(inputs)`` takes one arb per variable (in ``variables`` order) and returns one arb per
    expression. Registers: constants first (rebuilt when ``ctx.prec`` changes), then the
    inputs, then one register per instruction.
    """

    def __init__(self, exprs: Sequence[sp.Expr], variables: Sequence[sp.Symbol], cse: bool = False) -> None:
        self.variables = tuple(variables)
        exprs = [as_sympy(e) for e in exprs]
        free = set().union(*(e.free_symbols for e in exprs)) if exprs else set()
        extra = free - set(self.variables)
        if extra:
            raise Unsupported(f"unexpected symbols {sorted(map(str, extra))} (parameters must be substituted)")
        self._const_ops: list = []   # (fn, a, b) over constant registers only
        self._ops: list = []          # instructions that depend on the inputs
        self._const_seed: list = []   # callables producing the constant leaves at the current precision
        self._memo: dict = {}
        self._consts: list | None = None
        self._prec = None
        replacements, reduced = (sp.cse(exprs, symbols=sp.numbered_symbols("_cse", cls=sp.Dummy), order="none")
                                 if cse and exprs else ([], exprs))
        # leaves and constant instructions are numbered apart, inputs/instructions after them;
        # references are ('c', i) or ('v', i) until _link fixes the register numbers
        self._vars = {v: ("v", i) for i, v in enumerate(self.variables)}
        self._nvar = len(self.variables)
        for sym, sub in replacements:
            self._memo[sym] = self._node(sub)
        self.outputs = [self._node(e) for e in reduced]
        self._link()

    # -- compilation ------------------------------------------------------------------------------
    def _leaf(self, make) -> tuple:
        self._const_seed.append(make)
        return ("c", len(self._const_seed) - 1)

    def _emit(self, fn, a: tuple, b: tuple) -> tuple:
        if a[0] in "ck" and b[0] in "ck":  # a constant subexpression: evaluated once per precision
            self._const_ops.append((fn, a, b))
            return ("k", len(self._const_ops) - 1)
        self._ops.append((fn, a, b))
        return ("o", len(self._ops) - 1)

    def _node(self, e: sp.Basic) -> tuple:
        got = self._memo.get(e)
        if got is None:
            got = self._memo[e] = self._build(e)
        return got

    def _build(self, e: sp.Basic) -> tuple:
        if e.is_Symbol:
            ref = self._vars.get(e)
            if ref is None:
                raise Unsupported(f"unexpected symbol {e} (parameters must be substituted)")
            return ref
        if e.is_Integer:
            k = int(e)
            return self._leaf(lambda: arb(k))
        if e.is_Rational:
            p, q = int(e.p), int(e.q)
            return self._leaf(lambda: arb(p) / arb(q))
        if e is sp.pi:
            return self._leaf(arb.pi)
        if e is sp.E:
            return self._leaf(lambda: arb(1).exp())
        if e.is_Float:
            raise Unsupported("a floating-point constant (exact inputs are expected)")
        if e.is_Add or e.is_Mul:
            fn = _ADD if e.is_Add else _MUL
            args = [self._node(a) for a in e.args]
            out = args[0]
            for a in args[1:]:
                out = self._emit(fn, out, a)
            return out
        if e.is_Pow:
            base, exp = e.args
            b = self._node(base)
            if exp.is_Integer:
                k = int(exp)
                if k == 0:
                    return self._leaf(lambda: arb(1))
                if k == 1:
                    return b
                return self._emit(int_power if k > 0 else _neg_power, b, self._int(abs(k)))
            if exp == sp.Rational(1, 2):
                return self._emit(_root, b, b)
            return self._emit(_POW, b, self._node(exp))
        fn = _UNARY2.get(e.func)
        if fn is not None and len(e.args) == 1:
            a = self._node(e.args[0])
            return self._emit(fn, a, a)
        raise Unsupported(f"cannot evaluate {e.func.__name__} in interval arithmetic")

    def _int(self, k: int) -> tuple:
        return self._leaf(lambda: k)

    def _link(self) -> None:
        nc, nk, nv = len(self._const_seed), len(self._const_ops), self._nvar
        base = {"c": 0, "k": nc, "v": nc + nk, "o": nc + nk + nv}
        # constant instructions see only constant registers: their own numbering is the same
        fix = lambda ref: base[ref[0]] + ref[1]
        self._const_ops = [(fn, fix(a), fix(b)) for fn, a, b in self._const_ops]
        self._ops = [(fn, fix(a), fix(b)) for fn, a, b in self._ops]
        self._out = [fix(r) for r in self.outputs]
        # only inputs the expressions use are read: a missing unused value is no error
        used = {r for _, a, b in self._ops for r in (a, b)} | set(self._out)
        self._needed = [(i, v) for i, v in enumerate(self.variables) if base["v"] + i in used]
        self._width = nc + nk + nv

    def _constants(self) -> list:
        if self._consts is None or self._prec != ctx.prec:
            regs = [make() for make in self._const_seed]
            for fn, a, b in self._const_ops:
                regs.append(fn(regs[a], regs[b]))
            self._consts, self._prec = regs, ctx.prec
        return self._consts

    @property
    def size(self) -> int:
        """Instructions run per call (constants excluded)."""
        return len(self._ops)

    # -- evaluation ----------------------------------------------------------------------------------
    def run(self, inputs: Sequence[arb]) -> list[arb]:
        if len(inputs) != self._nvar:
            raise ValueError(f"expected {self._nvar} input balls (one per variable), received {len(inputs)}")
        r = self._constants() + list(inputs)
        for fn, a, b in self._ops:
            r.append(fn(r[a], r[b]))
        return [r[i] for i in self._out]

    def run_mapping(self, values: Mapping[sp.Symbol, arb]) -> list[arb]:
        inputs = [arb(0)] * self._nvar
        for i, v in self._needed:
            inputs[i] = values[v]
        return self.run(inputs)


class ArbEvaluator:
    """A sympy expression (numbers only besides the box variables) evaluated in ball arithmetic."""

    def __init__(self, expr: sp.Expr, variables: Sequence[sp.Symbol], cse: bool = False) -> None:
        self.expr = as_sympy(expr)
        self.variables = tuple(variables)
        self.program = Program([self.expr], self.variables, cse)

    def __call__(self, values: Mapping[sp.Symbol, arb]) -> arb:
        return self.program.run_mapping(values)[0]

    def at(self, inputs: Sequence[arb]) -> arb:
        """The value for one ball per variable, in ``variables`` order (no mapping lookups)."""
        return self.program.run(inputs)[0]


class MatrixArbEvaluator:
    """A sympy matrix evaluated entry by entry through one shared program (one cse over all entries)."""

    def __init__(self, matrix: sp.MatrixBase, variables: Sequence[sp.Symbol], cse: bool = True,
                 symmetric: bool = False) -> None:
        m = sp.Matrix(matrix)
        self.shape, self.variables, self.symmetric = m.shape, tuple(variables), symmetric
        rows, cols = m.shape
        if symmetric:
            if rows != cols:
                raise ValueError(f"a symmetric evaluator needs a square matrix, received {rows}x{cols}")
            self._cells = [(i, j) for i in range(rows) for j in range(i, cols)]
        else:
            self._cells = [(i, j) for i in range(rows) for j in range(cols)]
        self.program = Program([m[i, j] for i, j in self._cells], self.variables, cse)

    def _assemble(self, flat: list[arb]) -> list[list[arb]]:
        rows, cols = self.shape
        out = [[None] * cols for _ in range(rows)]
        for (i, j), x in zip(self._cells, flat):
            out[i][j] = x
            if self.symmetric:
                out[j][i] = x  # the upper triangle stands for the lower one: the matrix is symmetric
        return out

    def __call__(self, values: Mapping[sp.Symbol, arb]) -> list[list[arb]]:
        return self._assemble(self.program.run_mapping(values))

    def at(self, inputs: Sequence[arb]) -> list[list[arb]]:
        return self._assemble(self.program.run(inputs))


def ball_matrix(matrix: sp.MatrixBase) -> list[list[arb]]:
    """A constant sympy matrix as balls (at the current precision)."""
    return MatrixArbEvaluator(matrix, (), cse=False)({})


def ball_routh_hurwitz(matrix: sp.MatrixBase, prec: int = 320) -> bool | None:
    """Is the constant matrix Hurwitz? Decided when every Hurwitz determinant of the
    characteristic polynomial has a certain sign in ball arithmetic; None otherwise (or when an
    entry cannot be evaluated), so the caller falls back to exact algebra."""
    n = sp.Matrix(matrix).rows
    if n == 0:
        return True
    old = ctx.prec
    ctx.prec = prec
    try:
        try:
            balls = ball_matrix(matrix)
        except (Unsupported, KeyError):
            return None
        if not all(x.is_finite() for row in balls for x in row):
            return None
        coeffs = arb_mat(balls).charpoly().coeffs()[::-1]  # leading (monic) first

        def coef(k: int):
            return coeffs[k] if 0 <= k <= n else arb(0)

        for k in range(1, n + 1):
            minor = arb_mat([[coef(2 * (j + 1) - (i + 1)) for j in range(k)] for i in range(k)]).det()
            if minor < 0:
                return False
            if not minor > 0:
                return None
        return True
    finally:
        ctx.prec = old
