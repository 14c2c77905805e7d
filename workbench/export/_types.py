"""The types of the exportable subset and their C99 forms (used by :mod:`.translate`).

=================  ================================  ==========================================
type               Python (numba)                    C99
=================  ================================  ==========================================
``F64``            float                             ``double``
``I64``            int                               ``long long``
``BOOL``           bool                              ``int`` (0 or 1)
``Arr(1)``         1-D float64 array (or view)       ``wb_a1``: ``{double *d; long long n;}``
``Arr(2)``         2-D C-contiguous float64 view     ``wb_a2``: ``{double *d; long long n0, n1;}``
``Tup(...)``       tuple                             a struct: ``wb_d4`` (``{double a[4];}``) for
                                                     a homogeneous tuple, ``wb_t3_i_d_d4``
                                                     (fields ``f0, f1, f2``) otherwise
=================  ================================  ==========================================

Scalars unify as numba does (bool < int < float); tuples element by element. The C helpers
(:data:`HELPERS`) reproduce numba's semantics where C's differ: ``max``/``min`` (Python's
order, no ``fmax``), integer powers (numba's unrolled multiplication), Python's ``//`` and
``%``, negative indices, slices.
"""
from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Scalar", "Arr", "Tup", "F64", "I64", "BOOL", "unify", "ctype", "mangle",
           "typedefs", "HELPERS", "helper_source"]


@dataclass(frozen=True)
class Scalar:
    """A scalar type: its name and rank in the numeric tower (bool < int < float)."""
    name: str
    rank: int

    def __repr__(self):
        return self.name


@dataclass(frozen=True)
class Arr:
    """A float64 array view of `ndim` dimensions (C-contiguous)."""
    ndim: int

    def __repr__(self):
        return f"array({self.ndim}d)"


@dataclass(frozen=True)
class Tup:
    """A tuple of the types `items`."""
    items: tuple

    @property
    def homogeneous(self) -> bool:
        """True for a tuple of one scalar type (a C array inside its struct)."""
        return bool(self.items) and all(isinstance(t, Scalar) for t in self.items) and \
            len(set(self.items)) == 1

    def __repr__(self):
        return "tuple(" + ", ".join(map(repr, self.items)) + ")"


BOOL = Scalar("bool", 0)
I64 = Scalar("int", 1)
F64 = Scalar("float", 2)
_SCALAR_C = {BOOL: "int", I64: "long long", F64: "double"}
_SCALAR_M = {BOOL: "b", I64: "i", F64: "d"}


def unify(a, b):
    """The common type of `a` and `b` (None if either is unknown); TypeError if none."""
    if a is None:
        return b
    if b is None or a == b:
        return a
    if isinstance(a, Scalar) and isinstance(b, Scalar):
        return a if a.rank >= b.rank else b
    if isinstance(a, Tup) and isinstance(b, Tup) and len(a.items) == len(b.items):
        return Tup(tuple(unify(x, y) for x, y in zip(a.items, b.items)))
    raise TypeError(f"{a!r} and {b!r} have no common type")


def mangle(t) -> str:
    """A short, unambiguous identifier part for type `t` (``d``, ``a1``, ``d4``, ``t3_i_d_d4``)."""
    if isinstance(t, Scalar):
        return _SCALAR_M[t]
    if isinstance(t, Arr):
        return f"a{t.ndim}"
    if isinstance(t, Tup):
        if t.homogeneous:
            return f"{_SCALAR_M[t.items[0]]}{len(t.items)}"
        return f"t{len(t.items)}_" + "_".join(mangle(x) for x in t.items)
    raise TypeError(f"no C form for {t!r}")


def ctype(t) -> str:
    """The C type name of `t`."""
    if isinstance(t, Scalar):
        return _SCALAR_C[t]
    return "wb_" + mangle(t)


def _tuple_typedef(t: Tup) -> str:
    name = ctype(t)
    if t.homogeneous:
        return f"typedef struct {{ {ctype(t.items[0])} a[{len(t.items)}]; }} {name};"
    fields = " ".join(f"{ctype(x)} f{i};" for i, x in enumerate(t.items))
    return f"typedef struct {{ {fields} }} {name};"


def _components(t, out: list) -> None:
    """The struct types `t` needs, dependencies first (appended to `out` once)."""
    if isinstance(t, Tup):
        for x in t.items:
            _components(x, out)
    if isinstance(t, (Arr, Tup)) and t not in out:
        out.append(t)


def typedefs(types) -> list:
    """C typedefs for the struct types in `types` (and those they contain), in a
    deterministic order: arrays first, then tuples in order of first use."""
    need: list = []
    for t in types:
        _components(t, need)
    arrays = sorted((t for t in need if isinstance(t, Arr)), key=lambda a: a.ndim)
    out = []
    for a in arrays:
        dims = "long long n;" if a.ndim == 1 else "long long n0; long long n1;"
        out.append(f"typedef struct {{ double *d; {dims} }} wb_a{a.ndim};")
    out += [_tuple_typedef(t) for t in need if isinstance(t, Tup)]
    return out


#: C helpers: name -> (source, names of the helpers it needs). Each is ``static`` and emitted
#: only when used.
HELPERS = {
    "wb_fmax": ("static double wb_fmax(double a, double b) { return b > a ? b : a; }", ()),
    "wb_fmin": ("static double wb_fmin(double a, double b) { return b < a ? b : a; }", ()),
    "wb_imax": ("static long long wb_imax(long long a, long long b) { return b > a ? b : a; }",
                ()),
    "wb_imin": ("static long long wb_imin(long long a, long long b) { return b < a ? b : a; }",
                ()),
    "wb_iabs": ("static long long wb_iabs(long long a) { return a < 0 ? -a : a; }", ()),
    "wb_powi": ("static double wb_powi(double x, long long n)\n{\n"
                "    /* numba's integer power: binary exponentiation from 1, inverted for n < 0 */\n"
                "    double r = 1.0;\n    long long e = n < 0 ? -n : n;\n"
                "    while (e != 0) {\n        if (e & 1) r *= x;\n        e >>= 1;\n"
                "        x *= x;\n    }\n    return n < 0 ? 1.0 / r : r;\n}", ()),
    "wb_ipow": ("static long long wb_ipow(long long x, long long n)\n{\n"
                "    long long r = 1;\n    while (n > 0) {\n        if (n & 1) r *= x;\n"
                "        n >>= 1;\n        x *= x;\n    }\n    return r;\n}", ()),
    "wb_ifloordiv": ("static long long wb_ifloordiv(long long a, long long b)\n{\n"
                     "    long long q = a / b;\n"
                     "    if ((a % b != 0) && ((a < 0) != (b < 0))) q -= 1;\n    return q;\n}",
                     ()),
    "wb_imod": ("static long long wb_imod(long long a, long long b)\n{\n"
                "    long long m = a % b;\n    if (m != 0 && ((m < 0) != (b < 0))) m += b;\n"
                "    return m;\n}", ()),
    "wb_fmod_py": ("static double wb_fmod_py(double a, double b)\n{\n"
                   "    /* Python's float %: the sign of the divisor (CPython's float_rem) */\n"
                   "    double m = fmod(a, b);\n"
                   "    if (m != 0.0) {\n        if ((b < 0.0) != (m < 0.0)) m += b;\n"
                   "    } else {\n        m *= m;\n        if (b < 0.0) m = -m;\n    }\n"
                   "    return m;\n}", ()),
    "wb_floordiv_py": ("static double wb_floordiv_py(double a, double b)\n{\n"
                       "    /* Python's float //: CPython's float_floor_div */\n"
                       "    double m = fmod(a, b);\n    double d = (a - m) / b;\n"
                       "    double f;\n"
                       "    if (m != 0.0 && ((b < 0.0) != (m < 0.0))) d -= 1.0;\n"
                       "    if (d != 0.0) {\n        f = floor(d);\n"
                       "        if (d - f > 0.5) f += 1.0;\n    } else {\n"
                       "        d *= d;\n        f = d * a / b;\n    }\n    return f;\n}", ()),
    "wb_square": ("static double wb_square(double x) { return x * x; }", ()),
    "wb_pow_half": ("static double wb_pow_half(double x)\n{\n"
                    "    /* LLVM's pow(x, 0.5): sqrt, with pow's values at -inf and -0 */\n"
                    "    return x == -INFINITY ? INFINITY : fabs(sqrt(x));\n}", ()),
    "wb_wrap": ("static long long wb_wrap(long long i, long long n) "
                "{ return i < 0 ? i + n : i; }", ()),
    "wb_slice": ("static wb_a1 wb_slice(wb_a1 a, long long lo, long long hi)\n{\n"
                 "    /* a[lo:hi] with Python's rules: negative from the end, clipped */\n"
                 "    if (lo < 0) { lo += a.n; if (lo < 0) lo = 0; } else if (lo > a.n) lo = a.n;\n"
                 "    if (hi < 0) { hi += a.n; if (hi < 0) hi = 0; } else if (hi > a.n) hi = a.n;\n"
                 "    if (hi < lo) hi = lo;\n    a.d += lo;\n    a.n = hi - lo;\n    return a;\n}",
                 ()),
    "wb_npsign": ("static double wb_npsign(double x)\n{\n"
                  "    return x > 0.0 ? 1.0 : (x < 0.0 ? -1.0 : (x == 0.0 ? 0.0 : x));\n}", ()),
}


def helper_source(names) -> list:
    """The sources of the helpers `names` and what they need, in :data:`HELPERS` order."""
    need = set()

    def add(n):
        if n not in need:
            need.add(n)
            for d in HELPERS[n][1]:
                add(d)
    for n in names:
        add(n)
    return [HELPERS[n][0] for n in HELPERS if n in need]
