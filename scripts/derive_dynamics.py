"""Derive the HHA plant's Lagrange dynamics symbolically and generate plain Python.

Run ``python scripts/derive_dynamics.py`` (needs sympy) to regenerate
``hha_plant/_generated_dynamics.py`` and the same hot-path terms in C,
``hha_plant/c/hha_dynamics.c`` and ``hha_plant/c/hha_dynamics.h`` (sympy's C99
printer on the same common-subexpression elimination, so the C evaluates the same
floating-point operations in the same order as the Python); ``--check`` exits
non-zero when a committed file differs from what this script generates.

The geometry is documented in ``hha_plant/README.md``. In short, in the
upper-arm frame {O1} (x1 along the upper arm, y1 normal to it in the vertical
plane of motion):

* slip tube S2 slides along y1 = 0 with its centre A = (q2, 0);
* slip tube S1 slides along y1 = -h, facing S2, from motor M1 at
  Q = (xQ, -h): its centre C = (xQ - q1, -h);
* the elbow handspike (right triangle R-B-C, right angle at R) is pinned to
  S1 at C; leg AB (length l2) joins S2 at A to the handspike at B; the loop
  A-B-C closes with |BC| = l6, which fixes the handspike angle phi as a
  function of sigma = q1 + q2 alone;
* the forearm (beam C-D along C->R, motor M3 at G, orbit) is bolted to the
  handspike; slip tube S3 slides along it, F = G + q3 * u_f;
* the wrist is a slider-crank: crank DE (l10) pivots at the forearm tip D,
  rod EF (l11) joins it to S3 at F; the hand DI (l15) is rigid with the crank
  and carries the payload m9 at I. The crank angle theta is a function of
  s = |DF| = l5 - lCG - q3 alone.

Generalized coordinates are q = (q1, q2, q3). phi(sigma) and theta(s) are
closed-form; the kinetic energy is written with symbols for phi, dphi/dsigma,
theta, dtheta/ds, and derivatives with respect to q use the chain rule, so
the generated code stays compact.
"""

from __future__ import annotations

import argparse
import difflib
import re
import sys
from pathlib import Path

import sympy as sp
from sympy.printing.c import C99CodePrinter
from sympy.printing.precedence import PRECEDENCE
from sympy.printing.printer import Printer
from sympy.printing.pycode import PythonCodePrinter

OUTPUT = Path(__file__).resolve().parent.parent / "hha_plant" / "_generated_dynamics.py"
C_DIR = OUTPUT.parent / "c"

COEFF_NAMES = (
    "g_sin",  # g * sin(incline), m/s^2
    "g_cos",  # g * cos(incline), m/s^2
    "xQ",  # x1 of motor M1's centre Q, m
    "h",  # spacing of the two upper-arm orbits, m
    "l2",
    "l3",
    "l5",
    "l6",
    "lCG",
    "l10",
    "l11",
    "l15",
    "l30",
    "beta",  # angle B-C-R of the handspike, rad
    "hand_offset",  # angle from crank DE to hand DI, rad
    "m_s1",
    "m_s2",
    "m_s3",
    "m_ab",
    "m_cb",
    "m_rb",
    "m_cd",
    "m_g",
    "i_g",
    "m_de",
    "m_ef",
    "m_di",
    "m_pay",
)

#: Filled by ``derive()`` with the hot-path expressions that ``emit_c`` prints.
C_EXPRESSIONS: dict[str, list] = {}

POINT_NAMES = ("O", "Q", "A", "N", "C", "M", "B", "R", "D", "G", "F", "H", "E", "I")


def _u(angle: sp.Expr) -> sp.Matrix:
    return sp.Matrix([sp.cos(angle), sp.sin(angle)])


def derive() -> str:
    """Return the generated module's source text."""
    c = {name: sp.Symbol(name, real=True) for name in COEFF_NAMES}
    q1, q2, q3 = sp.symbols("q1 q2 q3", real=True)
    dq1, dq2, dq3 = sp.symbols("dq1 dq2 dq3", real=True)
    q = (q1, q2, q3)
    dq = sp.Matrix([dq1, dq2, dq3])
    phi, phi1, phi2 = sp.symbols("phi phi1 phi2", real=True)
    th, th1, th2 = sp.symbols("th th1 th2", real=True)
    sigma, s = sp.symbols("sigma s", positive=True)

    # ---- closed-form linkage angles -------------------------------------------------
    dx = c["xQ"] - sigma
    r = sp.sqrt(dx**2 + c["h"] ** 2)
    acos_arg = (c["l2"] ** 2 - r**2 - c["l6"] ** 2) / (2 * r * c["l6"])
    Phi = sp.atan2(-c["h"], dx) + sp.acos(acos_arg)
    Phi1 = sp.diff(Phi, sigma)
    Phi2 = sp.diff(Phi1, sigma)
    cos_theta = (s**2 + c["l10"] ** 2 - c["l11"] ** 2) / (2 * s * c["l10"])
    Theta = sp.acos(cos_theta)
    Theta1 = sp.diff(Theta, s)
    Theta2 = sp.diff(Theta1, s)

    # ---- geometry in {O1} as functions of (q, phi, theta) ---------------------------
    C = sp.Matrix([c["xQ"] - q1, -c["h"]])
    A = sp.Matrix([q2, 0])
    B = C + c["l6"] * _u(phi)
    a_f = phi - c["beta"]  # forearm direction C->R->D
    u_f = _u(a_f)
    R = C + c["l3"] * u_f
    D = C + c["l5"] * u_f
    G = C + c["lCG"] * u_f
    F = G + q3 * u_f
    a_c = a_f + sp.pi - th  # crank D->E, measured from D->F
    E = D + c["l10"] * _u(a_c)
    a_h = a_c + c["hand_offset"]
    I = D + c["l15"] * _u(a_h)  # noqa: E741 (the paper names the point I)

    # chain rule: d/dq_i of an expression in (q, phi, phi1, th, th1)
    def dq_total(expr: sp.Expr, i: int) -> sp.Expr:
        out = sp.diff(expr, q[i])
        if i in (0, 1):  # sigma = q1 + q2
            out += sp.diff(expr, phi) * phi1 + sp.diff(expr, phi1) * phi2
        else:  # s = l5 - lCG - q3
            out -= sp.diff(expr, th) * th1 + sp.diff(expr, th1) * th2
        return out

    def jac(vec: sp.Matrix) -> sp.Matrix:
        return sp.Matrix([[dq_total(vec[k], i) for i in range(3)] for k in range(vec.shape[0])])

    def ang_jac(angle: sp.Expr) -> sp.Matrix:
        return sp.Matrix([[dq_total(angle, i) for i in range(3)]])

    def rod(p0: sp.Matrix, p1: sp.Matrix, mass: sp.Symbol, length: sp.Expr, angle: sp.Expr):
        return ((p0 + p1) / 2, mass, mass * length**2 / 12, angle)

    def rod_by_points(p0: sp.Matrix, p1: sp.Matrix, mass: sp.Symbol) -> list:
        """A uniform rod whose angle is not a coordinate: exactly equivalent (same mass,
        centre and inertia about it) to mass/6 at each end and 2 mass/3 at the middle."""
        return [
            (p0, mass / 6, 0, None),
            ((p0 + p1) / 2, 2 * mass / 3, 0, None),
            (p1, mass / 6, 0, None),
        ]

    bodies = [
        (C, c["m_s1"], 0, None),  # slip tube S1 translates
        (A, c["m_s2"], 0, None),  # slip tube S2 translates
        *rod_by_points(A, B, c["m_ab"]),  # leg AB
        rod(C, B, c["m_cb"], c["l6"], phi),  # handspike bar CB
        rod(R, B, c["m_rb"], sp.sqrt(c["l6"] ** 2 - c["l3"] ** 2), phi),  # handspike bar RB
        rod(C, D, c["m_cd"], c["l5"], phi),  # forearm beam C-R-D
        (G, c["m_g"], c["i_g"], phi),  # motor M3 and forearm pedestal
        (F, c["m_s3"], c["m_s3"] * (2 * c["l30"]) ** 2 / 12, phi),  # slip tube S3
        rod(D, E, c["m_de"], c["l10"], a_c),  # wrist crank DE
        rod(D, I, c["m_di"], c["l15"], a_c),  # hand DI (rigid with the crank)
        (I, c["m_pay"], 0, None),  # payload m9
        *rod_by_points(E, F, c["m_ef"]),  # rod EF
    ]

    # Hot path (integrator): Lagrange in the redundant coordinates u = (q1, q2, q3, phi, th),
    # where every body is a plain function of u, then mapped to q with the loop-closure
    # Jacobian T = du/dq and its bias b = dT/dt dq:  M = T^T Mu T, h = T^T (Mu b + hu),
    # G = T^T Gu. h equals the Christoffel C(q, dq) dq below (a test checks it).
    u = (q1, q2, q3, phi, th)
    du = sp.Matrix(sp.symbols("du1:6", real=True))

    def ujac(vec: sp.Matrix) -> sp.Matrix:
        return sp.Matrix([[sp.diff(vec[k], x) for x in u] for k in range(vec.shape[0])])

    def ubias(expr: sp.Expr) -> sp.Expr:
        return sum(sp.diff(expr, u[k]) * du[k] for k in range(5))

    Mu = sp.zeros(5, 5)
    hu = sp.zeros(5, 1)
    Gu = sp.zeros(5, 1)
    Mq = sp.zeros(3, 3)
    V = sp.Integer(0)
    for com, mass, inertia, angle in bodies:
        Ju = ujac(com)
        Mu += mass * (Ju.T * Ju)
        vel = Ju * du
        hu += mass * (Ju.T * sp.Matrix([ubias(vel[0]), ubias(vel[1])]))
        Jv = jac(com)
        Mq += mass * (Jv.T * Jv)
        if angle is not None and inertia != 0:
            Jwu = ujac(sp.Matrix([angle]))
            Mu += inertia * (Jwu.T * Jwu)
            hu += inertia * Jwu.T * ubias((Jwu * du)[0])
            Jw = ang_jac(angle)
            Mq += inertia * (Jw.T * Jw)
        V += mass * (c["g_sin"] * com[0] + c["g_cos"] * com[1])
    Gu = sp.Matrix([sp.diff(V, x) for x in u])
    T = sp.Matrix([[1, 0, 0], [0, 1, 0], [0, 0, 1], [phi1, phi1, 0], [0, 0, -th1]])
    sig_dot = dq[0] + dq[1]
    b = sp.Matrix([0, 0, 0, phi2 * sig_dot**2, th2 * dq[2] ** 2])
    du_of_dq = dict(zip(du, T * dq, strict=True))
    hot = {
        "M": T.T * Mu * T,
        "h": T.T * (Mu * b + hu.subs(du_of_dq)),
        "G": T.T * Gu,
    }
    Gq = [dq_total(V, i) for i in range(3)]
    dM = [[[dq_total(Mq[i, j], k) for k in range(3)] for j in range(3)] for i in range(3)]
    Cq = sp.zeros(3, 3)
    for i in range(3):
        for j in range(3):
            Cq[i, j] = sum(
                sp.Rational(1, 2) * (dM[i][j][k] + dM[i][k][j] - dM[j][k][i]) * dq[k]
                for k in range(3)
            )

    points = {
        "O": sp.Matrix([0, 0]),
        "Q": sp.Matrix([c["xQ"], -c["h"]]),
        "A": A,
        "N": A - sp.Matrix([sp.Symbol("l1"), 0]),
        "C": C,
        "M": C + sp.Matrix([sp.Symbol("l1"), 0]),
        "B": B,
        "R": R,
        "D": D,
        "G": G,
        "F": F,
        "H": F - c["l30"] * u_f,
        "E": E,
        "I": I,
    }
    assert tuple(points) == POINT_NAMES

    return _emit(
        c=c,
        q=q,
        dq=(dq1, dq2, dq3),
        Phi=(Phi, Phi1, Phi2, acos_arg),
        Theta=(Theta, Theta1, Theta2, cos_theta),
        Mq=Mq,
        Cq=Cq,
        hot=hot,
        Gq=Gq,
        V=V,
        points=points,
        jac_I=jac(I),
        sigma=sigma,
        s=s,
        syms=(phi, phi1, phi2, th, th1, th2),
    )


def _integer_power(printer: Printer, expr: sp.Pow, one: str) -> str | None:
    """``x**n`` for n = +-2..4 as a product, ``(x*x)`` or ``(1/(x*x))``, the same text in
    Python and C (libm's ``pow`` costs 3/4 of the C step, and a C compiler would rewrite
    ``pow(x, 2)`` into ``x*x`` anyway, which rounds differently from ``pow``); None for
    other exponents."""
    n = expr.exp
    if not (n.is_Integer and 2 <= abs(int(n)) <= 4):
        return None
    base = printer.parenthesize(expr.base, PRECEDENCE["Pow"])
    product = "*".join([base] * abs(int(n)))
    return f"({product})" if n > 0 else f"({one}/({product}))"


class _PyPrinter(PythonCodePrinter):
    """sympy's Python printer with integer powers as products (``_integer_power``)."""

    def _print_Pow(self, expr: sp.Pow, rational: bool = False) -> str:  # noqa: N802
        return _integer_power(self, expr, "1") or super()._print_Pow(expr, rational)


_PY_PRINTER = _PyPrinter({"fully_qualified_modules": False})


def _code(expr: sp.Expr) -> str:
    return _PY_PRINTER.doprint(expr)


class _CPrinter(C99CodePrinter):
    """sympy's C99 printer, rounding like the Python printer's code: integer powers as
    the same products (``_integer_power``), ``x**(-1/2)`` as ``1.0/sqrt(x)``
    (``pow(x, -0.5)`` rounds differently), any other ``pow`` called through ``hha_pow``
    (a volatile pointer to libm's pow, which Python's ``**`` calls too, so the compiler
    cannot rewrite it), and pi as a literal (M_PI is not C99)."""

    def _print_Pow(self, expr: sp.Pow) -> str:  # noqa: N802 (sympy printer hook)
        if expr.exp == sp.Rational(-1, 2):
            return f"1.0/sqrt({self._print(expr.base)})"
        product = _integer_power(self, expr, "1.0")
        if product is not None:
            return product
        text = super()._print_Pow(expr)
        return "hha_pow(" + text[4:] if text.startswith("pow(") else text

    def _print_Pi(self, expr: sp.Expr) -> str:  # noqa: N802 (sympy printer hook)
        return "HHA_PI"


def _c_function(name: str, args: list[str], doc: str, preamble: list[str],
                exprs: list[sp.Expr], coeffs: list[str],
                constants: list[str]) -> list[str]:  # fmt: skip
    """Emit one C function writing ``exprs`` to ``out[]``, CSE as in ``_function``.

    Common subexpressions of the coefficients alone (``pow(l6, 2)``, ...) are the same
    doubles on every call: they are computed once per parameter set by
    ``hha_dynamics_constants`` (their C lines are appended to ``constants``) and read
    from ``k[]`` here; that changes when they are evaluated, not what they are."""
    printer = _CPrinter()
    replacements, reduced = sp.cse(exprs, symbols=sp.numbered_symbols("x"), optimizations="basic")
    known = {sp.Symbol(n, real=True) for n in coeffs}
    fixed: dict[sp.Symbol, int] = {}
    for sym, val in replacements:
        if val.free_symbols <= known | set(fixed):
            fixed[sym] = len(constants)
            constants.append(f"{name}_{sym}")
    body: list[str] = []
    for sym, val in replacements:
        if sym in fixed:
            body.append(f"    const double {sym} = k[{fixed[sym]}];")
        else:
            body.append(f"    const double {sym} = {printer.doprint(val)};")
    for i, e in enumerate(reduced):
        body.append(f"    out[{i}] = {printer.doprint(e)};")
    variable = [v for s_, v in replacements if s_ not in fixed] + list(reduced)
    used_names = {str(u) for e in variable for u in e.free_symbols}
    used_names |= {"l5", "lCG"} if preamble else set()
    signature = ", ".join(
        [*(f"double {a}" for a in args), "const double *c", "const double *k", "double *out"]
    )
    lines = [f"/* {doc} */", f"void {name}({signature}) {{"]
    lines += [f"    const double {n} = c[{i}];" for i, n in enumerate(coeffs) if n in used_names]
    if not fixed:
        lines.append("    (void)k;")
    lines += [f"    {line}" for line in preamble]
    lines += body
    lines.append("}")
    constant_lines = []
    for sym, val in replacements:
        if sym in fixed:
            text = printer.doprint(val)
            for other in fixed:  # refer to earlier constants by their prefixed names
                text = re.sub(rf"\b{other}\b", f"{name}_{other}", text)
            constant_lines.append(f"    const double {name}_{sym} = {text};")
            constant_lines.append(f"    k[{fixed[sym]}] = {name}_{sym};")
    return lines, constant_lines


def emit_c(exprs: dict[str, list[sp.Expr]]) -> tuple[str, str]:
    """The C source and header of the hot-path terms: (hha_dynamics.c, hha_dynamics.h)."""
    coeffs = list(COEFF_NAMES)
    header = [
        "/* Generated by scripts/derive_dynamics.py from the Lagrangian of the HHA. Do not edit.",
        " * The C twin of upper_linkage, wrist_linkage and dynamics_terms in",
        " * hha_plant/_generated_dynamics.py: same expressions, same order of operations.",
        " * c is ArmParams.coefficients, indexed by the HHA_C_* constants. */",
        "#ifndef HHA_DYNAMICS_H",
        "#define HHA_DYNAMICS_H",
        "",
        f"#define HHA_N_COEFF {len(coeffs)}",
        *(f"#define HHA_C_{n.upper()} {i}" for i, n in enumerate(coeffs)),
        "",
        "/* k = the coefficient-only subexpressions of c, computed once per parameter set. */",
        "void hha_dynamics_constants(const double *c, double *k);",
        "void hha_upper_linkage(double sigma, const double *c, const double *k, double *out);",
        "void hha_wrist_linkage(double s, const double *c, const double *k, double *out);",
        "void hha_dynamics_terms(double q1, double q2, double q3, double dq1, double dq2,",
        "                        double dq3, const double *c, const double *k, double *out);",
        "",
        "#endif",
        "",
    ]
    source = [
        "/* Generated by scripts/derive_dynamics.py from the Lagrangian of the HHA. Do not edit.",
        " * See hha_dynamics.h. Output arrays: upper_linkage/wrist_linkage (angle, first and",
        " * second derivative, acos argument); dynamics_terms (m11, m12, m13, m22, m23, m33,",
        " * C(q, dq) dq (3), G(q) (3)). */",
        "#include <math.h>",
        "",
        '#include "hha_dynamics.h"',
        "",
        "#define HHA_PI 3.141592653589793",
        "",
        "/* libm's pow, called as Python's ** calls it (never rewritten by the compiler). */",
        "static double (*volatile hha_pow)(double, double) = pow;",
        "",
    ]
    constants: list[str] = []
    functions: list[str] = []
    constant_code: list[str] = []
    preamble = [
        "double up[4], wr[4];",
        "hha_upper_linkage(q1 + q2, c, k, up);",
        "hha_wrist_linkage(l5 - lCG - q3, c, k, wr);",
        "const double phi = up[0], phi1 = up[1], phi2 = up[2];",
        "const double th = wr[0], th1 = wr[1], th2 = wr[2];",
    ]
    for name, args, key, pre in (
        ("hha_upper_linkage", ["sigma"], "upper", []),
        ("hha_wrist_linkage", ["s"], "wrist", []),
        ("hha_dynamics_terms", ["q1", "q2", "q3", "dq1", "dq2", "dq3"], "terms", preamble),
    ):
        lines, code = _c_function(name, args, exprs[f"doc_{key}"], pre, exprs[key], coeffs,
                                  constants)  # fmt: skip
        functions += [*lines, ""]
        constant_code += code
    used = {n for n in coeffs if any(re.search(rf"\b{n}\b", line.split("=", 1)[1])
                                     for line in constant_code)}  # fmt: skip
    source += [
        "/* The coefficient-only common subexpressions, k[0..HHA_N_CONST-1]. */",
        "void hha_dynamics_constants(const double *c, double *k) {",
        *(f"    const double {n} = c[{i}];" for i, n in enumerate(coeffs) if n in used),
        *constant_code,
        "}",
        "",
        *functions[:-1],
    ]
    header[header.index("") + 1:header.index("") + 1] = []
    header.insert(header.index(f"#define HHA_N_COEFF {len(coeffs)}") + 1,
                  f"#define HHA_N_CONST {len(constants)}")  # fmt: skip
    source.append("")
    return "\n".join(source), "\n".join(header)


def _function(
    name: str,
    args: str,
    doc: str,
    preamble: list[str],
    exprs: list[sp.Expr],
    coeffs: list[str],
) -> list[str]:
    """Emit one function computing ``exprs`` with common subexpressions shared."""
    replacements, reduced = sp.cse(exprs, symbols=sp.numbered_symbols("x"), optimizations="basic")
    used = set().union(
        *(e.free_symbols for e in reduced), *(v.free_symbols for _, v in replacements)
    )
    used_names = {str(u) for u in used}
    lines = [f"def {name}({args}):", f'    """{doc}"""']
    if any(n in used_names for n in coeffs) or preamble:
        lines.append(f"    {', '.join(coeffs)} = c")
    lines.extend(f"    {line}" for line in preamble)
    for sym, val in replacements:
        lines.append(f"    {sym} = {_code(val)}")
    lines.append("    return (")
    for e in reduced:
        lines.append(f"        {_code(e)},")
    lines.append("    )")
    return lines


def _emit(**kw) -> str:
    c = kw["c"]
    coeffs = list(COEFF_NAMES)
    phi, phi1, phi2, th, th1, th2 = kw["syms"]
    sigma, s = kw["sigma"], kw["s"]
    linkage_pre = [
        "phi, phi1, phi2, _ = upper_linkage(q1 + q2, c)",
        "th, th1, th2, _ = wrist_linkage(l5 - lCG - q3, c)",
    ]
    Mq, Cq, Gq = kw["Mq"], kw["Cq"], kw["Gq"]
    m_entries = [Mq[0, 0], Mq[0, 1], Mq[0, 2], Mq[1, 1], Mq[1, 2], Mq[2, 2]]
    c_entries = [Cq[i, j] for i in range(3) for j in range(3)]
    out: list[str] = [
        '"""Generated by scripts/derive_dynamics.py from the Lagrangian of the HHA. Do not edit.',
        "",
        "Plain-Python scalar code (math module only) so that it runs fast inside the FMU",
        "without numpy. ``c`` is the coefficient tuple ``ArmParams.coefficients`` in the",
        "order of ``COEFF_NAMES``. Matrices are returned as flat tuples: the mass matrix",
        "as (m11, m12, m13, m22, m23, m33), the Coriolis matrix row-major.",
        '"""',
        "",
        "# ruff: noqa",
        "from math import acos, atan2, cos, pi, sin, sqrt",
        "",
        f"COEFF_NAMES = {tuple(COEFF_NAMES)!r}",
        f"POINT_NAMES = {POINT_NAMES!r}",
        "",
        "",
    ]
    ph, ph1, ph2, arg = kw["Phi"]
    t0, t1, t2, carg = kw["Theta"]
    hot_terms = (
        [kw["hot"]["M"][i, j] for i, j in ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))]
        + [kw["hot"]["h"][i] for i in range(3)]
        + [kw["hot"]["G"][i] for i in range(3)]
    )
    C_EXPRESSIONS.update(
        upper=[ph, ph1, ph2, arg], wrist=[t0, t1, t2, carg], terms=hot_terms,
        doc_upper="Handspike angle phi (rad), dphi/dsigma, d2phi/dsigma2 and the acos argument.",
        doc_wrist="Crank angle theta (rad), dtheta/ds, d2theta/ds2 and cos(theta).",
        doc_terms="M(q) entries (6, kg), C(q, dq) dq (3, N), G(q) (3, N).",
    )  # fmt: skip
    out += _function(
        "upper_linkage",
        "sigma, c",
        "Handspike angle phi (rad) and its first two derivatives w.r.t. sigma = q1 + q2 "
        "(rad/m, rad/m^2), and the loop-closure acos argument (1 or -1 = singular).",
        [],
        [ph, ph1, ph2, arg],
        coeffs,
    )
    out += ["", ""]
    out += _function(
        "wrist_linkage",
        "s, c",
        "Crank angle theta (rad) and its first two derivatives w.r.t. s = |DF| "
        "(rad/m, rad/m^2), and cos(theta) (1 or -1 = dead point).",
        [],
        [t0, t1, t2, carg],
        coeffs,
    )
    out += ["", ""]
    _ = (phi, phi1, phi2, th, th1, th2, sigma, s, c)
    out += _function(
        "dynamics_terms",
        "q1, q2, q3, dq1, dq2, dq3, c",
        "Mass matrix entries (6, kg), Coriolis times velocity C(q, dq) dq (3, N) and "
        "gravity G(q) (3, N) in one pass.",
        linkage_pre,
        hot_terms,
        coeffs,
    )
    out += ["", ""]
    out += _function(
        "mass_entries",
        "q1, q2, q3, c",
        "Mass matrix M(q) as (m11, m12, m13, m22, m23, m33), kg.",
        linkage_pre,
        m_entries,
        coeffs,
    )
    out += ["", ""]
    out += _function(
        "coriolis_entries",
        "q1, q2, q3, dq1, dq2, dq3, c",
        "Coriolis/centripetal matrix C(q, dq) from the Christoffel symbols, row-major, kg/s.",
        linkage_pre,
        c_entries,
        coeffs,
    )
    out += ["", ""]
    out += _function(
        "gravity_entries",
        "q1, q2, q3, c",
        "Gravity vector G(q) = dV/dq, N.",
        linkage_pre,
        list(Gq),
        coeffs,
    )
    out += ["", ""]
    out += _function(
        "potential_energy",
        "q1, q2, q3, c",
        "Gravitational potential energy V(q), J (zero at y0 = 0 through O).",
        linkage_pre,
        [kw["V"]],
        coeffs,
    )
    out += ["", ""]
    pts = kw["points"]
    flat = [pts[n][k] for n in POINT_NAMES for k in range(2)]
    out += _function(
        "point_coordinates",
        "q1, q2, q3, c, l1",
        "Coordinates (x1, y1) in {O1}, m, of POINT_NAMES, flattened.",
        linkage_pre,
        flat,
        coeffs,
    )
    out += ["", ""]
    JI = kw["jac_I"]
    out += _function(
        "wrist_point_jacobian",
        "q1, q2, q3, c",
        "Jacobian d(x1, y1)_I / dq of the payload point I in {O1}, row-major 2x3, m/m.",
        linkage_pre,
        [JI[i, j] for i in range(2) for j in range(3)],
        coeffs,
    )
    out.append("")
    text = "\n".join(out)
    # the preamble names phi.. are referenced by symbol name in the expressions
    return text


def generated_files() -> dict[Path, str]:
    """Every generated file and the text this script gives it."""
    python = derive()
    source, header = emit_c(C_EXPRESSIONS)
    return {OUTPUT: python, C_DIR / "hha_dynamics.c": source, C_DIR / "hha_dynamics.h": header}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="compare, do not write")
    args = parser.parse_args(argv)
    stale = 0
    for path, text in generated_files().items():
        if args.check:
            current = path.read_text() if path.exists() else ""
            if current != text:
                stale += 1
                sys.stdout.writelines(
                    difflib.unified_diff(
                        current.splitlines(True), text.splitlines(True), "committed", "generated"
                    )
                )
            else:
                print(f"{path.name} is up to date")
            continue
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
        print(f"wrote {path} ({len(text.splitlines())} lines)")
    return 1 if stale else 0


if __name__ == "__main__":
    raise SystemExit(main())
