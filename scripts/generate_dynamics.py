"""Generate cpp/generated_dynamics.hpp/.cpp: the paper robot's reduced dynamics (eqs 13-18) in C.

    python scripts/generate_dynamics.py [--out cpp]

The model is the rigid-body robot that :func:`mobman_pin.robot.urdf.urdf_string` writes and
:mod:`mobman_pin.robot.paper_parameters` reads back (its docstring lists the readings: the
rigid-body terms of eq 13, docs/conventions.md, reading 11; the chassis centre of mass at O
and four wheels, reading 12). In Pinocchio's coordinates Q = [x, y, phi, q1, q2, q3] (the
wheels' spin adds the constant I_sw s_w s_w^T, see below):

- kinetic energy (eq 13) T = 1/2 Q'^T D(Q) Q' with D = sum over bodies of
  m Jv^T Jv + Jw^T I Jw (Jv: the centre of mass' Jacobian, Jw: the body-frame angular one);
- potential energy (eq 14) V = g sum m z, gravity G = dV/dQ;
- Coriolis and centrifugal terms from the Christoffel symbols of D:
  c(Q, Q') = D' Q' - 1/2 d(Q'^T D Q')/dQ (eq 15);
- the projection of eq 16, Q' = S(Q) v, and eq 17: D_bar = S^T D S + sum_w I_sw s_w s_w^T,
  C_bar v + G_bar = S^T (D S' v + c(Q, S v) + G).

D_bar and C_bar v + G_bar do not depend on x, y, phi (the base is planar and gravity vertical;
tests/test_dynamics.py checks it), so they are taken at x = y = phi = 0, where S has rows
x: [1, 0], y: [0, l_p], phi: [0, 1] and S' v = [-l_p omega^2, u omega, 0, ...]. The wheels are
point masses on the chassis plus a yaw moment I_aw; their spin at s_w v = (u - side c omega)/r
(eq 3) adds I_sw s_w s_w^T to D_bar and nothing to the bias (axisymmetric wheels turning about
the chassis' y axis).

sympy's common-subexpression elimination writes three functions (D_bar; C_bar v + G_bar; both
sharing their subexpressions); every number of the robot is an entry of P, passed at run time.
"""

from __future__ import annotations

import argparse
import hashlib
import sys
from pathlib import Path

import sympy as sp
from sympy.printing.c import C99CodePrinter

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from mobman_pin.robot.paper_parameters import PARAMETER_NAMES  # noqa: E402

#: What decides the generated code: this script and the parameter list (names, meanings,
#: order) of mobman_pin/robot/paper_parameters.py; a change in either makes the output stale.
SCRIPT = Path(__file__).resolve()
N_ARM = 3
NV = 2 + N_ARM
SIDES = (1, -1, 1, -1)  # front left, front right, rear left, rear right (+1 left)


def inputs_digest() -> str:
    """SHA-256 of the generator's inputs (this script and the parameter list)."""
    digest = hashlib.sha256(SCRIPT.read_bytes())
    digest.update(repr(PARAMETER_NAMES).encode())
    return digest.hexdigest()


def _rz(a):
    return sp.Matrix([[sp.cos(a), -sp.sin(a), 0], [sp.sin(a), sp.cos(a), 0], [0, 0, 1]])


def _ry(a):
    return sp.Matrix([[sp.cos(a), 0, sp.sin(a)], [0, 1, 0], [-sp.sin(a), 0, sp.cos(a)]])


def derive() -> tuple[sp.Matrix, sp.Matrix, list[sp.Symbol], list[sp.Symbol], list[sp.Symbol]]:
    """(D_bar (NV x NV), C_bar v + G_bar (NV,), P symbols, arm q symbols, v symbols)."""
    P = {name: sp.Symbol(name, real=True) for name, _ in PARAMETER_NAMES}
    x, y, phi = sp.symbols("x y phi", real=True)
    qa = list(sp.symbols("q1:4", real=True))
    Q = [x, y, phi, *qa]
    dQ = list(sp.symbols("dx dy dphi dq1 dq2 dq3", real=True))
    ez = sp.Matrix([0, 0, 1])
    minus_ey = sp.Matrix([0, -1, 0])

    R_b = _rz(phi)
    p_b = sp.Matrix([x, y, 0])  # h_p
    # (mass, centre of mass (world), body rotation, world angular velocity, diag moments)
    bodies = []
    omega_b = ez * dQ[2]
    chassis_yaw = P["I_zp"] + 4 * P["I_aw"]  # the chassis turns about z only
    bodies.append((P["m_p"], p_b + R_b * sp.Matrix([P["x_p"], 0, 0]), R_b, omega_b,
                   (0, 0, chassis_yaw)))
    for x_w, side in zip((P["x_wf"], P["x_wf"], P["x_wr"], P["x_wr"]), SIDES):
        bodies.append((P["m_w"], p_b + R_b * sp.Matrix([x_w, side * P["y_w"], 0]), R_b,
                       omega_b, (0, 0, 0)))
    R_1 = R_b * _rz(qa[0])
    p_q1 = p_b + R_b * sp.Matrix([0, 0, P["h1"]])
    omega_1 = omega_b + R_b * ez * dQ[3]
    bodies.append((P["m1"], p_q1 + R_1 * sp.Matrix([0, 0, P["lc1"]]), R_1, omega_1,
                   (P["I_x1"], P["I_y1"], P["I_z1"])))
    R_2 = R_1 * _ry(-qa[1])  # q2 turns about -y
    p_q2 = p_q1 + R_1 * sp.Matrix([0, 0, P["l1"]])
    omega_2 = omega_1 + R_1 * minus_ey * dQ[4]
    bodies.append((P["m2"], p_q2 + R_2 * sp.Matrix([P["lc2"], 0, 0]), R_2, omega_2,
                   (P["I_x2"], P["I_y2"], P["I_z2"])))
    R_3 = R_1 * _ry(-(qa[1] + qa[2]))  # = R_2 Ry(-q3), with cos(q2 + q3) kept whole
    p_q3 = p_q2 + R_2 * sp.Matrix([P["l2"], 0, 0])
    omega_3 = omega_2 + R_2 * minus_ey * dQ[5]
    bodies.append((P["m3"], p_q3 + R_3 * sp.Matrix([P["lc3"], 0, 0]), R_3, omega_3,
                   (P["I_x3"], P["I_y3"], P["I_z3"])))

    n = len(Q)
    D = sp.zeros(n, n)
    V = sp.Integer(0)
    for mass, com, R, omega, moments in bodies:
        Jv = com.jacobian(Q)
        Jw = (R.T * omega).jacobian(dQ)  # body-frame angular velocity is linear in Q'
        D += mass * Jv.T * Jv + Jw.T * sp.diag(*moments) * Jw
        V += P["g"] * mass * com[2]
    G = sp.Matrix([sp.diff(V, c) for c in Q])
    dQv = sp.Matrix(dQ)
    D_dot = sp.zeros(n, n)
    for k in range(n):
        D_dot += D.diff(Q[k]) * dQ[k]
    c = D_dot * dQv - sp.Rational(1, 2) * sp.Matrix([(dQv.T * D.diff(qk) * dQv)[0]
                                                      for qk in Q])
    # eq 16 at x = y = phi = 0
    u, w = sp.symbols("u omega", real=True)
    dqa = list(sp.symbols("dq1:4", real=True))
    v = [u, w, *dqa]
    S0 = sp.zeros(n, NV)
    S0[0, 0], S0[1, 1], S0[2, 1] = 1, P["l_p"], 1
    for i in range(N_ARM):
        S0[3 + i, 2 + i] = 1
    S_dot_v = sp.Matrix([-P["l_p"] * w ** 2, u * w, 0, 0, 0, 0])
    at_zero = {x: 0, y: 0, phi: 0}
    velocities = dict(zip(dQ, S0 * sp.Matrix(v)))
    D0 = D.subs(at_zero)
    bias = S0.T * (D0 * S_dot_v + c.subs(at_zero).subs(velocities) + G.subs(at_zero))
    # the wheels' spin: s_w = [1/r, -side c/r, 0, ...] (eq 3), I_sw s_w s_w^T each
    spin = sp.zeros(NV, NV)
    for side in SIDES:
        s_w = sp.Matrix([1 / P["r"], -side * P["c"] / P["r"], *([0] * N_ARM)])
        spin += P["I_sw"] * s_w * s_w.T
    # no expansion or simplification: the products as derived give the fewest operations
    # after common-subexpression elimination (569 against 725 expanded)
    return S0.T * D0 * S0 + spin, bias, list(P.values()), qa, v


class _Printer(C99CodePrinter):
    """C99 with small integer powers as products (pow() is slow for x^2)."""

    def _print_Pow(self, expr):
        base, exponent = expr.as_base_exp()
        if exponent.is_Integer and 2 <= int(exponent) <= 4:
            factor = self.parenthesize(base, 100)
            return "(" + "*".join([factor] * int(exponent)) + ")"
        if exponent == -1:
            return f"1.0/{self.parenthesize(base, 100)}"
        if exponent == -2:
            factor = self.parenthesize(base, 100)
            return f"1.0/({factor}*{factor})"
        return super()._print_Pow(expr)


def _body(outputs: list[tuple[str, sp.Expr]], names: dict[str, str]) -> list[str]:
    """C statements computing each output through common subexpressions."""
    printer = _Printer()
    replacements, reduced = sp.cse([expr for _, expr in outputs],
                                   symbols=sp.numbered_symbols("t"), order="none")
    used = set().union(*(e.free_symbols for _, e in replacements),
                       *(e.free_symbols for e in reduced))
    lines = [f"  const double {s} = {src};" for s, src in names.items()
             if sp.Symbol(s, real=True) in used]
    lines += [f"  const double {s} = {printer.doprint(e)};" for s, e in replacements]
    lines += [f"  {target} = {printer.doprint(e)};" for (target, _), e in zip(outputs, reduced)]
    return lines


def generate(out: Path) -> list[Path]:
    """Write generated_dynamics.hpp/.cpp into ``out``; returns their paths."""
    D_bar, bias, P, qa, v = derive()
    digest = inputs_digest()
    stamp = (f"// GENERATED by scripts/generate_dynamics.py (sympy {sp.__version__}) from its own\n"
             "// derivation and PARAMETER_NAMES of mobman_pin/robot/paper_parameters.py;\n"
             f"// inputs sha256 {digest}.\n"
             "// Do not edit: run `python scripts/generate_dynamics.py` (a test fails when this\n"
             "// file is stale).\n")
    names = {p.name: f"P[k_{p.name}]" for p in P}
    names.update({s.name: f"q_arm[{i}]" for i, s in enumerate(qa)})
    names.update({s.name: f"v[{i}]" for i, s in enumerate(v)})
    mass = [(f"D[{a * NV + b}]", D_bar[a, b]) for a in range(NV) for b in range(a, NV)]
    mirror = [f"  D[{b * NV + a}] = D[{a * NV + b}];" for a in range(NV) for b in range(a + 1, NV)]
    force = [(f"bias[{a}]", bias[a]) for a in range(NV)]
    enum = "\n".join(f"  k_{name} = {i},  // {what}" for i, (name, what) in
                     enumerate(PARAMETER_NAMES))
    header = f"""{stamp}//
// The paper robot's reduced dynamics (eqs 13-18): D_bar(q, P) and C_bar(q, v, P) v + G_bar(q, P)
// of eq 17, for the topology of mobman_pin/robot/paper_parameters.py, every number of the
// robot an entry of P (read from its Pinocchio model by paper_parameters()). They do not depend
// on the base pose, so only the arm joints q1..q3 enter.
#pragma once

namespace mobman::generated {{

// The entries of P, as mobman_pin.robot.paper_parameters.PARAMETER_NAMES lists them.
enum Parameter : int {{
{enum}
  kParameters = {len(PARAMETER_NAMES)}
}};
inline constexpr int kArmJoints = {N_ARM};      // q1, q2, q3
inline constexpr int kVelocities = {NV};        // v = [u, omega, dq1, dq2, dq3]

// D_bar (kVelocities x kVelocities, row-major, symmetric) at the arm's q_arm (kArmJoints).
void reduced_mass(const double* P, const double* q_arm, double* D);
// C_bar v + G_bar (kVelocities) at (q_arm, v).
void reduced_bias(const double* P, const double* q_arm, const double* v, double* bias);
// Both, sharing their subexpressions.
void reduced_mass_and_bias(const double* P, const double* q_arm, const double* v, double* D,
                           double* bias);

}}  // namespace mobman::generated
"""
    parts = [stamp, '#include "generated_dynamics.hpp"\n\n#include <cmath>\n\n',
             "namespace mobman::generated {\n\nusing std::cos;\nusing std::sin;\n\n"]
    parts.append("void reduced_mass(const double* P, const double* q_arm, double* D) {\n")
    parts.append("\n".join(_body(mass, names) + mirror) + "\n}\n\n")
    parts.append("void reduced_bias(const double* P, const double* q_arm, const double* v, "
                 "double* bias) {\n")
    parts.append("\n".join(_body(force, names)) + "\n}\n\n")
    parts.append("void reduced_mass_and_bias(const double* P, const double* q_arm, "
                 "const double* v, double* D,\n                           double* bias) {\n")
    parts.append("\n".join(_body(mass + force, names) + mirror) + "\n}\n\n")
    parts.append("}  // namespace mobman::generated\n")
    out.mkdir(parents=True, exist_ok=True)
    paths = [out / "generated_dynamics.hpp", out / "generated_dynamics.cpp"]
    paths[0].write_text(header)
    paths[1].write_text("".join(parts))
    return paths


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "cpp", help="output folder")
    args = parser.parse_args()
    for path in generate(args.out):
        print(f"wrote {path} ({len(path.read_text().splitlines())} lines)")


if __name__ == "__main__":
    main()
