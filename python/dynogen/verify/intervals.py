"""Interval analysis of the generated step: which decisions can never go one way.

A decision that no input can take one way cannot be covered by any vector set; the
coverage gate must tell it from a gap in the vectors. `constant_conditions` proves
such decisions from the emitted C itself, for ALL inputs, ALL states and ALL
parameter values (every load is unconstrained: any real, +-inf or NaN):

    value   := interval [lo, hi] of IEEE values in the precision (+ "may be NaN"),
               -0.0 ordered below +0.0 so the sign of a zero bound is kept
    x * x   -> [+0, ...]   (a square is never negative and never -0.0)
    a op b  -> endpoint combinations in the precision's arithmetic (monotone
               rounding keeps the bounds valid), NaN when an inf-inf, 0*inf, 0/0 or
               inf/inf is possible; a divisor interval containing zeros of both
               signs gives (-inf, +inf)
    c ? a : b -> a or b if c is known, else the union
    compare -> the set of possible truth values ({true}, {false} or both); NaN
               makes every ordered comparison false
The statements are the emitter's one-operation-per-line forms (operators or its
`<prefix>sel_*`/`and`/`or`/`not` helpers); anything else gives
an unconstrained value, so the analysis can only fail to prove, never prove wrongly
(and the coverage run cross-checks it: a decision proved constant but observed both
ways is an error).

On the current generator it proves no decision constant (the Gaussians of (25) use
exp_neg, which has only the clamp its argument can reach), and the coverage gate accepts
no dead select; the analysis stays as the guard against a generator change that adds
one.
"""
from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

_DT = {"f64": np.float64, "f32": np.float32}


def _key(v) -> tuple:
    """Total order with -0.0 < +0.0."""
    return (float(v), float(np.copysign(1.0, v)))


@dataclass(frozen=True)
class Iv:
    lo: float
    hi: float
    nan: bool = False

    @property
    def empty(self) -> bool:                      # only NaN possible
        return _key(self.lo) > _key(self.hi)

    def has(self, pred) -> bool:
        return not self.empty and pred(self)

    def contains_zero(self) -> bool:
        return not self.empty and self.lo <= 0.0 <= self.hi

    def has_inf(self) -> bool:
        return not self.empty and (np.isinf(self.lo) or np.isinf(self.hi))

    def __str__(self) -> str:
        rng = "{}" if self.empty else f"[{float(self.lo)!r}, {float(self.hi)!r}]"
        return rng + (" or NaN" if self.nan else "")


def _hull(values, nan: bool, dt) -> Iv:
    vals = [v for v in values if not np.isnan(v)]
    if not vals:
        return Iv(dt(np.inf), dt(-np.inf), True)
    lo = min(vals, key=_key)
    hi = max(vals, key=_key)
    return Iv(lo, hi, nan or len(vals) < len(values))


def top(dt) -> Iv:
    return Iv(dt(-np.inf), dt(np.inf), True)


def point(v, dt) -> Iv:
    v = dt(v)
    return Iv(v, v, bool(np.isnan(v)))


def union(a: Iv, b: Iv, dt) -> Iv:
    vals = [v for iv in (a, b) if not iv.empty for v in (iv.lo, iv.hi)]
    return _hull(vals, a.nan or b.nan, dt) if vals else Iv(dt(np.inf), dt(-np.inf), a.nan or b.nan)


def binary(op: str, a: Iv, b: Iv, dt, square: bool = False) -> Iv:
    if a.empty or b.empty:
        return Iv(dt(np.inf), dt(-np.inf), True)
    nan = a.nan or b.nan
    with np.errstate(all="ignore"):
        if square:
            ends = [a.lo * a.lo, a.hi * a.hi]
            iv = _hull(ends, nan, dt)
            if a.contains_zero():
                iv = Iv(dt(0.0), iv.hi, iv.nan)
            return iv
        if op == "+":
            ends = [a.lo + b.lo, a.hi + b.hi]
            nan = nan or (a.has(lambda x: x.hi == np.inf) and b.has(lambda x: x.lo == -np.inf)) \
                or (a.has(lambda x: x.lo == -np.inf) and b.has(lambda x: x.hi == np.inf))
            # zero signs: -0 + -0 = -0, otherwise an exact zero sum is +0
            ends += [a.lo + b.hi, a.hi + b.lo]
            return _hull(ends, nan, dt)
        if op == "-":
            return binary("+", a, Iv(-b.hi, -b.lo, b.nan), dt)
        if op == "*":
            ends = [a.lo * b.lo, a.lo * b.hi, a.hi * b.lo, a.hi * b.hi]
            nan = nan or (a.contains_zero() and b.has_inf()) or (b.contains_zero() and a.has_inf())
            return _hull(_zero_limits(ends, dt), nan, dt)
        if op == "/":
            nan = nan or (a.contains_zero() and b.contains_zero()) or (a.has_inf() and b.has_inf())
            if b.contains_zero() and _key(b.lo) < _key(dt(0.0)) and _key(b.hi) >= _key(dt(0.0)):
                return Iv(dt(-np.inf), dt(np.inf), nan)       # zeros of both signs (or -0 and +x)
            ends = [a.lo / b.lo, a.lo / b.hi, a.hi / b.lo, a.hi / b.hi]
            return _hull(_zero_limits(ends, dt), nan, dt)
    raise ValueError(op)


def _zero_limits(ends: list, dt) -> list:
    """Endpoint products and quotients with a NaN among them (0 * inf, inf / inf): the
    values next to that corner are finite * 0 or finite / inf, signed zeros, which no
    other corner need give (x * 0.0 for any finite x is a zero): add both."""
    if any(np.isnan(v) for v in ends):
        ends = ends + [dt(-0.0), dt(0.0)]
    return ends


def negate(a: Iv, dt) -> Iv:
    if a.empty:
        return a
    return Iv(-a.hi, -a.lo, a.nan)


TRUE, FALSE = frozenset({True}), frozenset({False})
BOTH = frozenset({True, False})


def compare(op: str, a: Iv, b: Iv) -> frozenset:
    if a.empty or b.empty:
        return FALSE if op != "!=" else TRUE
    nan = a.nan or b.nan
    out = set()
    if op == "<":
        if a.lo < b.hi:
            out.add(True)
        if a.hi >= b.lo or nan:
            out.add(False)
    elif op == "<=":
        if a.lo <= b.hi:
            out.add(True)
        if a.hi > b.lo or nan:
            out.add(False)
    elif op in ("==", "!="):
        overlap = a.lo <= b.hi and b.lo <= a.hi
        single = a.lo == a.hi == b.lo == b.hi and not nan
        eq = set()
        if overlap:
            eq.add(True)
        if not single:
            eq.add(False)
        out = eq if op == "==" else {not v for v in eq}
    return frozenset(out) if out else BOTH


_NUM = re.compile(r"^\(?(-?(?:\d+\.\d*|\.\d+|\d+)(?:e[-+]?\d+)?)f?\)?$")
_IDENT = re.compile(r"^[A-Za-z_]\w*$")
_CALL = re.compile(r"^(?:\w*_)?(?P<kind>sel|selu|selc|and|or|not)_f(?:32|64)\((?P<args>[^()]*(?:\([^()]*\)[^()]*)*)\)$")
_DECL = re.compile(r"^\s*const (?P<type>\w+) (?P<name>\w+) = (?P<expr>.+);\s*$")


def step_body(text: str, precision: str, function: str | None = None) -> list[str]:
    """Lines of the step function body in a generated source: `function` (default: the
    first `void <prefix>_step_<precision>(` of the file)."""
    lines = text.split("\n")
    head = re.compile(rf"^void {re.escape(function)}\(" if function else
                      rf"^void \w+_step_{precision}\(")
    start = next(i for i, ln in enumerate(lines) if head.match(ln))
    end = next(i for i in range(start, len(lines)) if lines[i] == "}")
    return lines[start:end]


def analyse(text: str, precision: str,
            function: str | None = None) -> tuple[dict[str, Iv], dict[str, frozenset]]:
    """(real locals -> interval, bool locals -> possible values) of the step function."""
    dt = _DT[precision]
    reals: dict[str, Iv] = {}
    bools: dict[str, frozenset] = {}

    def operand(tok: str) -> Iv:
        tok = tok.strip()
        m = _NUM.match(tok)
        if m:
            return point(float(m.group(1)), dt)
        if tok in reals:
            return reals[tok]
        return top(dt)

    def cond(tok: str) -> frozenset:
        return bools.get(tok.strip(), BOTH)

    defs: dict[str, tuple[str, str, str]] = {}          # bool local -> (op, left, right)

    def branch(c: str, tok: str, truth: bool) -> Iv:
        """The interval of operand `tok` where condition `c` has the value `truth`."""
        iv = operand(tok)
        if c not in defs or iv.empty:
            return iv
        op, left, right = defs[c]
        if tok not in (left, right) or op not in ("<", "<="):
            return iv
        other = operand(right if tok == left else left)
        if other.empty:
            return iv
        # truth: left < right (no NaN); not truth: left >= right, or a NaN
        below = (tok == left) == truth          # tok is the smaller side
        lo, hi, nan = iv.lo, iv.hi, iv.nan
        if truth:
            nan = False
            if below:
                hi = min(hi, other.hi, key=_key)
            else:
                lo = max(lo, other.lo, key=_key)
        elif not other.nan:
            if below:
                hi = min(hi, other.hi, key=_key)
            else:
                lo = max(lo, other.lo, key=_key)
        return Iv(lo, hi, nan)

    for line in step_body(text, precision, function):
        m = _DECL.match(line)
        if not m:
            continue
        name, expr, typ = m.group("name"), m.group("expr").strip(), m.group("type")
        call = _CALL.match(expr)
        if call:                                   # the emitter's helper calls
            kind, args = call.group("kind"), [a.strip() for a in call.group("args").split(",")]
            if kind in ("and", "or") and len(args) == 2:
                expr = f"({args[0]} {'&&' if kind == 'and' else '||'} {args[1]})"
            elif kind == "not" and len(args) == 1:
                expr = f"!{args[0]}"
            elif kind in ("sel", "selc") and len(args) == 3:
                expr = f"{args[0]} ? {args[1]} : {args[2]}"
            elif kind == "selu":
                continue
        if typ not in ("bool", "float64_t", "float32_t"):
            continue
        if typ == "bool" and " ? " in expr:
            c, rest = expr.split(" ? ", 1)
            a, b = rest.split(" : ", 1)
            x, y = cond(a), cond(b)
            cc = cond(c)
            bools[name] = x if cc == TRUE else y if cc == FALSE else x | y
            continue
        if typ == "bool":
            e = expr[1:-1] if expr.startswith("(") and expr.endswith(")") else expr
            mm = re.match(r"^(\S+) (<=|<|==|!=|&&|\|\|) (\S+)$", e)
            if expr.startswith("!") and _IDENT.match(expr[1:]):
                bools[name] = frozenset(not v for v in cond(expr[1:]))
            elif mm and mm.group(2) in ("&&", "||"):
                x, y = cond(mm.group(1)), cond(mm.group(3))
                f = (lambda p, q: p and q) if mm.group(2) == "&&" else (lambda p, q: p or q)
                bools[name] = frozenset(f(p, q) for p in x for q in y)
            elif mm:
                bools[name] = compare(mm.group(2), operand(mm.group(1)), operand(mm.group(3)))
                defs[name] = (mm.group(2), mm.group(1), mm.group(3))
            else:
                bools[name] = BOTH
            continue
        sel = re.match(r"^(\w+) \? (\S+) : (\S+)$", expr)
        bin_ = re.match(r"^(\S+) ([-+*/]) (\S+)$", expr)
        if sel:
            c = cond(sel.group(1))
            a, b = branch(sel.group(1), sel.group(2), True), branch(sel.group(1), sel.group(3), False)
            reals[name] = a if c == TRUE else b if c == FALSE else union(a, b, dt)
        elif bin_:
            x, op, y = bin_.groups()
            reals[name] = binary(op, operand(x), operand(y), dt, square=(op == "*" and x == y))
        elif expr.startswith("-") and _IDENT.match(expr[1:]):
            reals[name] = negate(operand(expr[1:]), dt)
        else:
            reals[name] = operand(expr) if _NUM.match(expr) else top(dt)
    return reals, bools


def constant_conditions(text: str, precision: str, function: str | None = None) -> dict[str, dict]:
    """bool locals of the step that are provably constant: name -> {value, why}."""
    reals, bools = analyse(text, precision, function)
    out = {}
    for line in step_body(text, precision, function):
        m = _DECL.match(line)
        if not m or m.group("type") != "bool":
            continue
        name = m.group("name")
        vals = bools.get(name, BOTH)
        if len(vals) == 1:
            e = m.group("expr").strip()
            inner = e[1:-1] if e.startswith("(") else e
            mm = re.match(r"^(\S+) (<=|<|==|!=) (\S+)$", inner)
            why = ""
            if mm:
                def show(tok):
                    tok = tok.strip()
                    return f"{tok} in {reals[tok]}" if tok in reals else tok
                why = f"{show(mm.group(1))}, {show(mm.group(3))}"
            out[name] = {"value": next(iter(vals)), "why": why}
    return out
