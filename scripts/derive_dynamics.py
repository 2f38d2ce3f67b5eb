"""Derive the HHA plant's Lagrange dynamics symbolically and generate plain Python.

Run ``python scripts/derive_dynamics.py`` (needs sympy) to regenerate
``hha_plant/generated_dynamics.py`` and the same hot-path terms in C,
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
from typing import NamedTuple

import sympy as sp
from sympy.printing.c import C99CodePrinter
from sympy.printing.precedence import PRECEDENCE
from sympy.printing.printer import Printer
from sympy.printing.pycode import PythonCodePrinter

OUTPUT = Path(__file__).resolve().parent.parent / "hha_plant" / "generated_dynamics.py"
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

POINT_NAMES = ("O", "Q", "A", "N", "C", "M", "B", "R", "D", "G", "F", "H", "E", "I")

#: A body for the energies: (centre of mass, mass, inertia about the centre, angle or None).
Body = tuple[sp.Matrix, sp.Expr | int, sp.Expr | int, sp.Expr | None]


# Immutable records as NamedTuple (a dataclass needs the module in sys.modules, and the
# regeneration test loads this script from its path).
class Symbols(NamedTuple):
    """The symbols of the derivation: coefficients, coordinates and linkage angles."""

    c: dict[str, sp.Symbol]  #: the coefficients COEFF_NAMES (units there)
    q: tuple[sp.Symbol, sp.Symbol, sp.Symbol]  #: generalized coordinates q1, q2, q3, m
    dq: sp.Matrix  #: their rates dq1, dq2, dq3, m/s
    phi: sp.Symbol  #: handspike angle, rad
    phi1: sp.Symbol  #: dphi/dsigma, rad/m
    phi2: sp.Symbol  #: d2phi/dsigma2, rad/m^2
    th: sp.Symbol  #: wrist crank angle theta, rad
    th1: sp.Symbol  #: dtheta/ds, rad/m
    th2: sp.Symbol  #: d2theta/ds2, rad/m^2
    sigma: sp.Symbol  #: q1 + q2, m
    s: sp.Symbol  #: |DF| = l5 - lCG - q3, m


class Geometry(NamedTuple):
    """Points in {O1} (m) and directions (rad) as functions of (q, phi, theta)."""

    points: dict[str, sp.Matrix]  #: C, A, B, R, D, G, F, E, I, m
    u_f: sp.Matrix  #: unit vector of the forearm C->R->D, 1
    a_c: sp.Expr  #: angle of the wrist crank D->E, rad


class Derivation(NamedTuple):
    """Every symbolic result the generated files print."""

    upper: list[sp.Expr]  #: phi(sigma), rad; its two derivatives; the acos argument, 1
    wrist: list[sp.Expr]  #: theta(s), rad; its two derivatives; cos(theta), 1
    hot_terms: list[sp.Expr]  #: M entries (6, kg), C(q, dq) dq (3, N), G(q) (3, N)
    mass: sp.Matrix  #: M(q), kg
    coriolis: sp.Matrix  #: C(q, dq) from the Christoffel symbols, kg/s
    gravity: list[sp.Expr]  #: G(q) = dV/dq, N
    potential: sp.Expr  #: V(q), J
    points: dict[str, sp.Matrix]  #: POINT_NAMES -> (x1, y1) in {O1}, m
    payload_jacobian: sp.Matrix  #: d(x1, y1)_I / dq of the payload point I, m/m


def _u(angle: sp.Expr) -> sp.Matrix:
    return sp.Matrix([sp.cos(angle), sp.sin(angle)])


def _symbols() -> Symbols:
    """Create the derivation's symbols (real; sigma and s positive)."""
    q1, q2, q3 = sp.symbols("q1 q2 q3", real=True)
    dq1, dq2, dq3 = sp.symbols("dq1 dq2 dq3", real=True)
    phi, phi1, phi2 = sp.symbols("phi phi1 phi2", real=True)
    th, th1, th2 = sp.symbols("th th1 th2", real=True)
    sigma, s = sp.symbols("sigma s", positive=True)
    return Symbols(
        c={name: sp.Symbol(name, real=True) for name in COEFF_NAMES},
        q=(q1, q2, q3),
        dq=sp.Matrix([dq1, dq2, dq3]),
        phi=phi, phi1=phi1, phi2=phi2, th=th, th1=th1, th2=th2, sigma=sigma, s=s,
    )  # fmt: skip


def _upper_linkage_angle(sym: Symbols) -> list[sp.Expr]:
    """Closed-form handspike angle phi(sigma) from the loop A-B-C, its first two
    derivatives w.r.t. sigma, and the acos argument (+-1 = singular)."""
    c, sigma = sym.c, sym.sigma
    dx = c["xQ"] - sigma
    r = sp.sqrt(dx**2 + c["h"] ** 2)
    acos_arg = (c["l2"] ** 2 - r**2 - c["l6"] ** 2) / (2 * r * c["l6"])
    Phi = sp.atan2(-c["h"], dx) + sp.acos(acos_arg)
    Phi1 = sp.diff(Phi, sigma)
    Phi2 = sp.diff(Phi1, sigma)
    return [Phi, Phi1, Phi2, acos_arg]


def _wrist_linkage_angle(sym: Symbols) -> list[sp.Expr]:
    """Closed-form crank angle theta(s) of the wrist slider-crank, its first two
    derivatives w.r.t. s, and cos(theta) (+-1 = dead point)."""
    c, s = sym.c, sym.s
    cos_theta = (s**2 + c["l10"] ** 2 - c["l11"] ** 2) / (2 * s * c["l10"])
    Theta = sp.acos(cos_theta)
    Theta1 = sp.diff(Theta, s)
    Theta2 = sp.diff(Theta1, s)
    return [Theta, Theta1, Theta2, cos_theta]


def _geometry(sym: Symbols) -> Geometry:
    """The linkage's points in {O1} as functions of (q, phi, theta)."""
    c, (q1, q2, q3) = sym.c, sym.q
    C = sp.Matrix([c["xQ"] - q1, -c["h"]])
    A = sp.Matrix([q2, 0])
    B = C + c["l6"] * _u(sym.phi)
    a_f = sym.phi - c["beta"]  # forearm direction C->R->D
    u_f = _u(a_f)
    R = C + c["l3"] * u_f
    D = C + c["l5"] * u_f
    G = C + c["lCG"] * u_f
    F = G + q3 * u_f
    a_c = a_f + sp.pi - sym.th  # crank D->E, measured from D->F
    E = D + c["l10"] * _u(a_c)
    a_h = a_c + c["hand_offset"]
    I = D + c["l15"] * _u(a_h)  # noqa: E741 (the paper names the point I)
    points = {"C": C, "A": A, "B": B, "R": R, "D": D, "G": G, "F": F, "E": E, "I": I}
    return Geometry(points=points, u_f=u_f, a_c=a_c)


def _dq_total(sym: Symbols, expr: sp.Expr, i: int) -> sp.Expr:
    """Chain rule: d/dq_i of an expression in (q, phi, phi1, th, th1)."""
    out = sp.diff(expr, sym.q[i])
    if i in (0, 1):  # sigma = q1 + q2
        out += sp.diff(expr, sym.phi) * sym.phi1 + sp.diff(expr, sym.phi1) * sym.phi2
    else:  # s = l5 - lCG - q3
        out -= sp.diff(expr, sym.th) * sym.th1 + sp.diff(expr, sym.th1) * sym.th2
    return out


def _jac(sym: Symbols, vec: sp.Matrix) -> sp.Matrix:
    """Jacobian d vec / dq (chain rule through the linkage angles)."""
    return sp.Matrix([[_dq_total(sym, vec[k], i) for i in range(3)] for k in range(vec.shape[0])])


def _ang_jac(sym: Symbols, angle: sp.Expr) -> sp.Matrix:
    """Row Jacobian d angle / dq (chain rule through the linkage angles)."""
    return sp.Matrix([[_dq_total(sym, angle, i) for i in range(3)]])


def _rod(p0: sp.Matrix, p1: sp.Matrix, mass: sp.Symbol, length: sp.Expr,
         angle: sp.Expr) -> Body:  # fmt: skip
    """A uniform rod from p0 to p1 turning with ``angle``."""
    return ((p0 + p1) / 2, mass, mass * length**2 / 12, angle)


def _rod_by_points(p0: sp.Matrix, p1: sp.Matrix, mass: sp.Symbol) -> list[Body]:
    """A uniform rod whose angle is not a coordinate: exactly equivalent (same mass,
    centre and inertia about it) to mass/6 at each end and 2 mass/3 at the middle."""
    return [
        (p0, mass / 6, 0, None),
        ((p0 + p1) / 2, 2 * mass / 3, 0, None),
        (p1, mass / 6, 0, None),
    ]


def _bodies(sym: Symbols, geo: Geometry) -> list[Body]:
    """The arm's moving bodies (hha_plant/README.md lists them)."""
    c, p, phi = sym.c, geo.points, sym.phi
    return [
        (p["C"], c["m_s1"], 0, None),  # slip tube S1 translates
        (p["A"], c["m_s2"], 0, None),  # slip tube S2 translates
        *_rod_by_points(p["A"], p["B"], c["m_ab"]),  # leg AB
        _rod(p["C"], p["B"], c["m_cb"], c["l6"], phi),  # handspike bar CB
        _rod(p["R"], p["B"], c["m_rb"], sp.sqrt(c["l6"] ** 2 - c["l3"] ** 2), phi),  # bar RB
        _rod(p["C"], p["D"], c["m_cd"], c["l5"], phi),  # forearm beam C-R-D
        (p["G"], c["m_g"], c["i_g"], phi),  # motor M3 and forearm pedestal
        (p["F"], c["m_s3"], c["m_s3"] * (2 * c["l30"]) ** 2 / 12, phi),  # slip tube S3
        _rod(p["D"], p["E"], c["m_de"], c["l10"], geo.a_c),  # wrist crank DE
        _rod(p["D"], p["I"], c["m_di"], c["l15"], geo.a_c),  # hand DI (rigid with the crank)
        (p["I"], c["m_pay"], 0, None),  # payload m9
        *_rod_by_points(p["E"], p["F"], c["m_ef"]),  # rod EF
    ]


def _potential_energy(sym: Symbols, bodies: list[Body]) -> sp.Expr:
    """Gravitational potential energy V of the bodies, zero at y0 = 0 through O."""
    V = sp.Integer(0)
    for com, mass, _, _ in bodies:
        V += mass * (sym.c["g_sin"] * com[0] + sym.c["g_cos"] * com[1])
    return V


def _mass_matrix(sym: Symbols, bodies: list[Body]) -> sp.Matrix:
    """M(q) = sum of m Jv^T Jv + I Jw^T Jw over the bodies, Jacobians w.r.t. q."""
    Mq = sp.zeros(3, 3)
    for com, mass, inertia, angle in bodies:
        Jv = _jac(sym, com)
        Mq += mass * (Jv.T * Jv)
        if angle is not None and inertia != 0:
            Jw = _ang_jac(sym, angle)
            Mq += inertia * (Jw.T * Jw)
    return Mq


def _christoffel_coriolis(sym: Symbols, Mq: sp.Matrix) -> sp.Matrix:
    """C(q, dq) from the Christoffel symbols of the first kind of M(q)."""
    dq = sym.dq
    dM = [[[_dq_total(sym, Mq[i, j], k) for k in range(3)] for j in range(3)] for i in range(3)]
    Cq = sp.zeros(3, 3)
    for i in range(3):
        for j in range(3):
            Cq[i, j] = sum(
                sp.Rational(1, 2) * (dM[i][j][k] + dM[i][k][j] - dM[j][k][i]) * dq[k]
                for k in range(3)
            )
    return Cq


def _redundant_lagrange(sym: Symbols, bodies: list[Body], V: sp.Expr,
                        du: sp.Matrix) -> tuple[sp.Matrix, sp.Matrix, sp.Matrix]:  # fmt: skip
    """Mass matrix Mu, bias forces hu (in the rates ``du``) and gravity Gu in the
    redundant coordinates u = (q1, q2, q3, phi, th), where every body is a plain function
    of u."""
    u = (*sym.q, sym.phi, sym.th)

    def ujac(vec: sp.Matrix) -> sp.Matrix:
        return sp.Matrix([[sp.diff(vec[k], x) for x in u] for k in range(vec.shape[0])])

    def ubias(expr: sp.Expr) -> sp.Expr:
        return sum(sp.diff(expr, u[k]) * du[k] for k in range(5))

    Mu = sp.zeros(5, 5)
    hu = sp.zeros(5, 1)
    for com, mass, inertia, angle in bodies:
        Ju = ujac(com)
        Mu += mass * (Ju.T * Ju)
        vel = Ju * du
        hu += mass * (Ju.T * sp.Matrix([ubias(vel[0]), ubias(vel[1])]))
        if angle is not None and inertia != 0:
            Jwu = ujac(sp.Matrix([angle]))
            Mu += inertia * (Jwu.T * Jwu)
            hu += inertia * Jwu.T * ubias((Jwu * du)[0])
    Gu = sp.Matrix([sp.diff(V, x) for x in u])
    return Mu, hu, Gu


def _hot_path_terms(sym: Symbols, bodies: list[Body], V: sp.Expr) -> list[sp.Expr]:
    """The integrator's terms: M entries (6), h = C(q, dq) dq (3) and G (3).

    Lagrange in the redundant coordinates u = (q1, q2, q3, phi, th), mapped to q with the
    loop-closure Jacobian T = du/dq and its bias b = dT/dt dq:  M = T^T Mu T,
    h = T^T (Mu b + hu), G = T^T Gu. h equals the Christoffel C(q, dq) dq (a test checks it).
    """
    du = sp.Matrix(sp.symbols("du1:6", real=True))
    Mu, hu, Gu = _redundant_lagrange(sym, bodies, V, du)
    phi1, th1, dq = sym.phi1, sym.th1, sym.dq
    T = sp.Matrix([[1, 0, 0], [0, 1, 0], [0, 0, 1], [phi1, phi1, 0], [0, 0, -th1]])
    sig_dot = dq[0] + dq[1]
    b = sp.Matrix([0, 0, 0, sym.phi2 * sig_dot**2, sym.th2 * dq[2] ** 2])
    du_of_dq = dict(zip(du, T * dq, strict=True))
    M = T.T * Mu * T
    h = T.T * (Mu * b + hu.subs(du_of_dq))
    G = T.T * Gu
    return (
        [M[i, j] for i, j in ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))]
        + [h[i] for i in range(3)]
        + [G[i] for i in range(3)]
    )


def _drawing_points(sym: Symbols, geo: Geometry) -> dict[str, sp.Matrix]:
    """Every named point of the arm (POINT_NAMES) in {O1}; l1 is the slip tubes' length."""
    c, p = sym.c, geo.points
    points = {
        "O": sp.Matrix([0, 0]),
        "Q": sp.Matrix([c["xQ"], -c["h"]]),
        "A": p["A"],
        "N": p["A"] - sp.Matrix([sp.Symbol("l1"), 0]),
        "C": p["C"],
        "M": p["C"] + sp.Matrix([sp.Symbol("l1"), 0]),
        "B": p["B"],
        "R": p["R"],
        "D": p["D"],
        "G": p["G"],
        "F": p["F"],
        "H": p["F"] - c["l30"] * geo.u_f,
        "E": p["E"],
        "I": p["I"],
    }
    assert tuple(points) == POINT_NAMES
    return points


def derive() -> Derivation:
    """Derive the arm's dynamics: linkage angles, geometry, energies and their terms."""
    sym = _symbols()
    geo = _geometry(sym)
    bodies = _bodies(sym, geo)
    V = _potential_energy(sym, bodies)
    Mq = _mass_matrix(sym, bodies)
    return Derivation(
        upper=_upper_linkage_angle(sym),
        wrist=_wrist_linkage_angle(sym),
        hot_terms=_hot_path_terms(sym, bodies, V),
        mass=Mq,
        coriolis=_christoffel_coriolis(sym, Mq),
        gravity=[_dq_total(sym, V, i) for i in range(3)],
        potential=V,
        points=_drawing_points(sym, geo),
        payload_jacobian=_jac(sym, geo.points["I"]),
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


# ---- C ------------------------------------------------------------------------------

#: The generated C functions: (name, arguments, the Derivation field, comment).
C_FUNCTIONS = (
    ("hha_upper_linkage", ["sigma"], "upper",
     "Handspike angle phi (rad), dphi/dsigma, d2phi/dsigma2 and the acos argument."),
    ("hha_wrist_linkage", ["s"], "wrist",
     "Crank angle theta (rad), dtheta/ds, d2theta/ds2 and cos(theta)."),
    ("hha_dynamics_terms", ["q1", "q2", "q3", "dq1", "dq2", "dq3"], "hot_terms",
     "M(q) entries (6, kg), C(q, dq) dq (3, N), G(q) (3, N)."),
)  # fmt: skip
#: What hha_dynamics_terms computes first: the linkage angles (the C twin of LINKAGE_PRE).
C_LINKAGE_PRE = [
    "double up[4], wr[4];",
    "hha_upper_linkage(q1 + q2, c, k, up);",
    "hha_wrist_linkage(l5 - lCG - q3, c, k, wr);",
    "const double phi = up[0], phi1 = up[1], phi2 = up[2];",
    "const double th = wr[0], th1 = wr[1], th2 = wr[2];",
]


def _c_constant_slots(name: str, replacements: list[tuple[sp.Symbol, sp.Expr]],
                      constants: list[str]) -> dict[sp.Symbol, int]:  # fmt: skip
    """The common subexpressions of the coefficients alone and their slots in ``k[]``
    (appended to ``constants`` as ``name_x<n>``); one that uses another counts too."""
    known = {sp.Symbol(n, real=True) for n in COEFF_NAMES}
    fixed: dict[sp.Symbol, int] = {}
    for sym, val in replacements:
        if val.free_symbols <= known | set(fixed):
            fixed[sym] = len(constants)
            constants.append(f"{name}_{sym}")
    return fixed


def _c_body(printer: _CPrinter, replacements: list[tuple[sp.Symbol, sp.Expr]],
            reduced: list[sp.Expr], fixed: dict[sp.Symbol, int]) -> list[str]:  # fmt: skip
    """The statements of a C function: its subexpressions (constants read from ``k[]``),
    then ``out[i] = ...``."""
    body: list[str] = []
    for sym, val in replacements:
        if sym in fixed:
            body.append(f"    const double {sym} = k[{fixed[sym]}];")
        else:
            body.append(f"    const double {sym} = {printer.doprint(val)};")
    for i, e in enumerate(reduced):
        body.append(f"    out[{i}] = {printer.doprint(e)};")
    return body


def _c_constant_lines(name: str, printer: _CPrinter,
                      replacements: list[tuple[sp.Symbol, sp.Expr]],
                      fixed: dict[sp.Symbol, int]) -> list[str]:  # fmt: skip
    """The lines of ``hha_dynamics_constants`` that compute and store ``name``'s
    constants, each referring to earlier ones by their prefixed names."""
    lines = []
    for sym, val in replacements:
        if sym in fixed:
            text = printer.doprint(val)
            for other in fixed:  # refer to earlier constants by their prefixed names
                text = re.sub(rf"\b{other}\b", f"{name}_{other}", text)
            lines.append(f"    const double {name}_{sym} = {text};")
            lines.append(f"    k[{fixed[sym]}] = {name}_{sym};")
    return lines


def _c_function(name: str, args: list[str], doc: str, preamble: list[str],
                exprs: list[sp.Expr],
                constants: list[str]) -> tuple[list[str], list[str]]:  # fmt: skip
    """Emit one C function writing ``exprs`` to ``out[]``, CSE as in ``_function``.

    Common subexpressions of the coefficients alone (``pow(l6, 2)``, ...) are the same
    doubles on every call: they are computed once per parameter set by
    ``hha_dynamics_constants`` (their names are appended to ``constants``) and read
    from ``k[]`` here; that changes when they are evaluated, not what they are.
    Returns (the function's lines, its lines of ``hha_dynamics_constants``)."""
    printer = _CPrinter()
    replacements, reduced = sp.cse(exprs, symbols=sp.numbered_symbols("x"), optimizations="basic")
    fixed = _c_constant_slots(name, replacements, constants)
    variable = [v for s_, v in replacements if s_ not in fixed] + list(reduced)
    used_names = {str(u) for e in variable for u in e.free_symbols}
    used_names |= {"l5", "lCG"} if preamble else set()
    signature = ", ".join(
        [*(f"double {a}" for a in args), "const double *c", "const double *k", "double *out"]
    )
    lines = [f"/* {doc} */", f"void {name}({signature}) {{"]
    lines += [
        f"    const double {n} = c[{i}];" for i, n in enumerate(COEFF_NAMES) if n in used_names
    ]
    if not fixed:
        lines.append("    (void)k;")
    lines += [f"    {line}" for line in preamble]
    lines += _c_body(printer, replacements, reduced, fixed)
    lines.append("}")
    return lines, _c_constant_lines(name, printer, replacements, fixed)


def _c_header(n_constants: int) -> str:
    """hha_dynamics.h: the coefficient indices, the number of constants, the prototypes."""
    return "\n".join([
        "/* Generated by scripts/derive_dynamics.py from the Lagrangian of the HHA. Do not edit.",
        " * The C twin of upper_linkage, wrist_linkage and dynamics_terms in",
        " * hha_plant/generated_dynamics.py: same expressions, same order of operations.",
        " * c is ArmParams.coefficients, indexed by the HHA_C_* constants. */",
        "#ifndef HHA_DYNAMICS_H",
        "#define HHA_DYNAMICS_H",
        "",
        f"#define HHA_N_COEFF {len(COEFF_NAMES)}",
        f"#define HHA_N_CONST {n_constants}",
        *(f"#define HHA_C_{n.upper()} {i}" for i, n in enumerate(COEFF_NAMES)),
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
    ])  # fmt: skip


def _c_source(constant_code: list[str], functions: list[list[str]]) -> str:
    """hha_dynamics.c: the prologue, hha_dynamics_constants, then ``functions``."""
    used = {n for n in COEFF_NAMES if any(re.search(rf"\b{n}\b", line.split("=", 1)[1])
                                          for line in constant_code)}  # fmt: skip
    lines = [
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
        "/* The coefficient-only common subexpressions, k[0..HHA_N_CONST-1]. */",
        "void hha_dynamics_constants(const double *c, double *k) {",
        *(f"    const double {n} = c[{i}];" for i, n in enumerate(COEFF_NAMES) if n in used),
        *constant_code,
        "}",
    ]
    for function in functions:
        lines += ["", *function]
    return "\n".join([*lines, ""])


def emit_c(derivation: Derivation) -> tuple[str, str]:
    """The C source and header of the hot-path terms: (hha_dynamics.c, hha_dynamics.h)."""
    constants: list[str] = []
    functions: list[list[str]] = []
    constant_code: list[str] = []
    for name, args, field, doc in C_FUNCTIONS:
        preamble = C_LINKAGE_PRE if field == "hot_terms" else []
        lines, code = _c_function(name, args, doc, preamble, getattr(derivation, field),
                                  constants)  # fmt: skip
        functions.append(lines)
        constant_code += code
    return _c_source(constant_code, functions), _c_header(len(constants))


# ---- Python -------------------------------------------------------------------------

#: What every function of q computes first: the linkage angles.
LINKAGE_PRE = [
    "phi, phi1, phi2, _ = upper_linkage(q1 + q2, c)",
    "th, th1, th2, _ = wrist_linkage(l5 - lCG - q3, c)",
]
PY_MODULE_HEAD = [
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
]


def _function(
    name: str,
    args: str,
    doc: str,
    preamble: list[str],
    exprs: list[sp.Expr],
) -> list[str]:
    """Emit one function computing ``exprs`` with common subexpressions shared."""
    replacements, reduced = sp.cse(exprs, symbols=sp.numbered_symbols("x"), optimizations="basic")
    used = set().union(
        *(e.free_symbols for e in reduced), *(v.free_symbols for _, v in replacements)
    )
    used_names = {str(u) for u in used}
    lines = [f"def {name}({args}):", f'    """{doc}"""']
    if any(n in used_names for n in COEFF_NAMES) or preamble:
        lines.append(f"    {', '.join(COEFF_NAMES)} = c")
    lines.extend(f"    {line}" for line in preamble)
    for sym, val in replacements:
        lines.append(f"    {sym} = {_code(val)}")
    lines.append("    return (")
    for e in reduced:
        lines.append(f"        {_code(e)},")
    lines.append("    )")
    return lines


def _python_functions(d: Derivation) -> list[tuple[str, str, str, list[str], list[sp.Expr]]]:
    """The generated Python functions, in order: (name, arguments, docstring, preamble,
    the expressions returned)."""
    M, C, J = d.mass, d.coriolis, d.payload_jacobian
    return [
        ("upper_linkage", "sigma, c",
         "Handspike angle phi (rad) and its first two derivatives w.r.t. sigma = q1 + q2 "
         "(rad/m, rad/m^2), and the loop-closure acos argument (1 or -1 = singular).",
         [], d.upper),
        ("wrist_linkage", "s, c",
         "Crank angle theta (rad) and its first two derivatives w.r.t. s = |DF| "
         "(rad/m, rad/m^2), and cos(theta) (1 or -1 = dead point).",
         [], d.wrist),
        ("dynamics_terms", "q1, q2, q3, dq1, dq2, dq3, c",
         "Mass matrix entries (6, kg), Coriolis times velocity C(q, dq) dq (3, N) and "
         "gravity G(q) (3, N) in one pass.",
         LINKAGE_PRE, d.hot_terms),
        ("mass_entries", "q1, q2, q3, c",
         "Mass matrix M(q) as (m11, m12, m13, m22, m23, m33), kg.",
         LINKAGE_PRE, [M[0, 0], M[0, 1], M[0, 2], M[1, 1], M[1, 2], M[2, 2]]),
        ("coriolis_entries", "q1, q2, q3, dq1, dq2, dq3, c",
         "Coriolis/centripetal matrix C(q, dq) from the Christoffel symbols, row-major, kg/s.",
         LINKAGE_PRE, [C[i, j] for i in range(3) for j in range(3)]),
        ("gravity_entries", "q1, q2, q3, c", "Gravity vector G(q) = dV/dq, N.",
         LINKAGE_PRE, list(d.gravity)),
        ("potential_energy", "q1, q2, q3, c",
         "Gravitational potential energy V(q), J (zero at y0 = 0 through O).",
         LINKAGE_PRE, [d.potential]),
        ("point_coordinates", "q1, q2, q3, c, l1",
         "Coordinates (x1, y1) in {O1}, m, of POINT_NAMES, flattened.",
         LINKAGE_PRE, [d.points[n][k] for n in POINT_NAMES for k in range(2)]),
        ("wrist_point_jacobian", "q1, q2, q3, c",
         "Jacobian d(x1, y1)_I / dq of the payload point I in {O1}, row-major 2x3, m/m.",
         LINKAGE_PRE, [J[i, j] for i in range(2) for j in range(3)]),
    ]  # fmt: skip


def emit_python(derivation: Derivation) -> str:
    """The generated module's source text (hha_plant/generated_dynamics.py)."""
    out = list(PY_MODULE_HEAD)
    for spec in _python_functions(derivation):
        out += ["", "", *_function(*spec)]
    out.append("")
    return "\n".join(out)


def generated_files() -> dict[Path, str]:
    """Every generated file and the text this script gives it."""
    derivation = derive()
    python = emit_python(derivation)
    source, header = emit_c(derivation)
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
