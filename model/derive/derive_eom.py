#!/usr/bin/env python3
"""Derives the ballbot's full 3D equations of motion from its Lagrangian and writes Rust code.

    python3 model/derive/derive_eom.py > model/src/eom/generated.rs

Conventions (paper Sections 2.1-2.2, Eq. 1-8; also documented at `model::eom`):
  q = [x, y, phi_x, phi_y, phi_z], R = Rz(phi_z) Ry(phi_y) Rx(phi_x), world z up;
  ball centre (x, y, r_b), body CoM at ball centre + R [0, 0, l];
  ball angular velocity (world) w_ball = [-y'/r_b, x'/r_b, 0];
  wheel i: n_i = [-cos a cos(i b), -cos a sin(i b), sin a] (body axes),
           xi_i' = (r_b / r_w) n_i . (R^T w_ball - w_body).
Lagrangian L = T_ball + T_body + T_wheels - V, V = m_a g l cos(phi_x) cos(phi_y).

Outputs, for M(q) q'' + N(q, q') = J(q)^T tau:
  M (5x5, symmetric), N (5) = M'(q) q' - dT/dq + dV/dq, J = d xi' / d q' (3x5),
  Jw = d w_body / d q' (3x5, body angular velocity, body axes),
  Jr = d (R' e_z) / d q' (3x5, velocity of the body point at unit height above the ball centre),
  energy T + V.
The output is deterministic: same sympy version, same bytes. A test regenerates and diffs it.
"""
import sympy as sp

x, y, phx, phy, phz = sp.symbols("q0 q1 q2 q3 q4", real=True)
dx, dy, dphx, dphy, dphz = sp.symbols("dq0 dq1 dq2 dq3 dq4", real=True)
q = sp.Matrix([x, y, phx, phy, phz])
dq = sp.Matrix([dx, dy, dphx, dphy, dphz])
m_a, m_b, j_b, j_ax, j_ay, j_az, j_w, r_b, r_w, l, g = sp.symbols(
    "m_a m_b j_b j_ax j_ay j_az j_w r_b r_w l g", positive=True)
ca, sa = sp.symbols("ca sa", positive=True)
cb = sp.symbols("cb0 cb1 cb2", real=True)
sb = sp.symbols("sb0 sb1 sb2", real=True)


def rust_code(expr):
    """Rust f64 expression for a sympy expression of +, *, integer powers, sin and cos.

    Written by hand because sympy 1.14's Rust printer drops the parentheses of sums inside
    products with a rational coefficient ("(1/2)*a*(b + c)" printed as "(1_f64/2.0)*a*b + c").
    Every compound operand is parenthesised, so precedence never depends on the printer.
    """
    if expr.is_Symbol:
        return expr.name
    if expr.is_Integer or expr.is_Rational or expr.is_Float:
        value = float(expr)
        text = repr(value)
        return f"({text})" if value < 0 else text
    if expr.is_Add:
        return "(" + " + ".join(rust_code(a) for a in expr.args) + ")"
    if expr.is_Mul:
        return "(" + " * ".join(rust_code(a) for a in expr.args) + ")"
    if expr.is_Pow:
        base, exp = rust_code(expr.base), expr.exp
        if exp == -1:
            return f"{base}.recip()"
        if exp.is_integer:
            return f"{base}.powi({int(exp)})"
        if exp == sp.Rational(1, 2):
            return f"{base}.sqrt()"
        return f"{base}.powf({rust_code(exp)})"
    if isinstance(expr, (sp.sin, sp.cos)):
        return f"{rust_code(expr.args[0])}.{type(expr).__name__}()"
    raise ValueError(f"cannot print {expr!r}")


def rot_x(a):
    return sp.Matrix([[1, 0, 0], [0, sp.cos(a), -sp.sin(a)], [0, sp.sin(a), sp.cos(a)]])


def rot_y(a):
    return sp.Matrix([[sp.cos(a), 0, sp.sin(a)], [0, 1, 0], [-sp.sin(a), 0, sp.cos(a)]])


def rot_z(a):
    return sp.Matrix([[sp.cos(a), -sp.sin(a), 0], [sp.sin(a), sp.cos(a), 0], [0, 0, 1]])


def time_derivative(expr):
    return sum((sp.diff(expr, qi) * dqi for qi, dqi in zip(q, dq)), sp.zeros(*expr.shape))


R = rot_z(phz) * rot_y(phy) * rot_x(phx)
# Body angular velocity in body axes: skew(w) = R^T R'.
W = (R.T * time_derivative(R)).applyfunc(sp.trigsimp)
w_body = sp.Matrix([W[2, 1], W[0, 2], W[1, 0]])
e_z = sp.Matrix([0, 0, 1])
v_ball = sp.Matrix([dx, dy, 0])
rdot_ez = time_derivative(R * e_z)
v_body = v_ball + l * rdot_ez
w_ball = sp.Matrix([-dy / r_b, dx / r_b, 0])
w_rel = R.T * w_ball - w_body
xi = sp.Matrix([
    (r_b / r_w) * sp.Matrix([-ca * cb[i], -ca * sb[i], sa]).dot(w_rel) for i in range(3)
])

Jv = v_body.jacobian(dq)
Jw = w_body.jacobian(dq)
Jxi = xi.jacobian(dq)
Jr = rdot_ez.jacobian(dq)
I_body = sp.diag(j_ax, j_ay, j_az)
M_ball = sp.diag(m_b + j_b / r_b**2, m_b + j_b / r_b**2, 0, 0, 0)
M = M_ball + m_a * Jv.T * Jv + Jw.T * I_body * Jw + j_w * Jxi.T * Jxi
V = m_a * g * l * sp.cos(phx) * sp.cos(phy)

Mdq = M * dq
D = [Mdq.diff(qk) for qk in q]  # D[k] = d(M q')/dq_k with q' held constant
N = sp.zeros(5, 1)
for i in range(5):
    mdot_dq = sum((D[k][i] * dq[k] for k in range(5)), 0)
    dT_dqi = sp.Rational(1, 2) * dq.dot(D[i])
    N[i] = mdot_dq - dT_dqi + sp.diff(V, q[i])
T = sp.Rational(1, 2) * dq.dot(Mdq)


TRIG = {f(a): sp.Symbol(f"{f.__name__[0]}{a.name}") for a in (phx, phy, phz) for f in (sp.sin, sp.cos)}


def emit(name, doc, outputs, args):
    """Writes one Rust function computing `outputs` (a list of (rust_lvalue, expr)).

    The sines and cosines of the three angles become inputs, each pair computed once with
    `sin_cos`.
    """
    exprs = [e.subs(TRIG) for _, e in outputs]
    subs, reduced = sp.cse(exprs, symbols=sp.numbered_symbols("t"), optimizations="basic")
    lines = [f"/// {doc}", "#[allow(clippy::all, unused_variables, unused_parens)]",
             "#[rustfmt::skip]", f"pub(crate) fn {name}({args}, out: &mut Out{name.title()}) {{"]
    lines.append("    let Coefficients { m_a, m_b, j_b, j_ax, j_ay, j_az, j_w, r_b, r_w, l, g, ca, sa, cb: [cb0, cb1, cb2], sb: [sb0, sb1, sb2] } = *c;")
    lines.append("    let [q0, q1, q2, q3, q4] = *q;")
    lines.append("    let ((sq2, cq2), (sq3, cq3), (sq4, cq4)) = (q2.sin_cos(), q3.sin_cos(), q4.sin_cos());")
    if "dq" in args:
        lines.append("    let [dq0, dq1, dq2, dq3, dq4] = *dq;")
    for s, e in subs:
        lines.append(f"    let {s} = {rust_code(e)};")
    for (lv, _), e in zip(outputs, reduced):
        lines.append(f"    out.{lv} = {rust_code(e)};")
    lines.append("}")
    return "\n".join(lines)


def mat(name, A, sym=False):
    return [(f"{name}[{i}][{j}]", A[i, j]) for i in range(A.rows) for j in range(A.cols)
            if not sym or j >= i]


print("// @generated by model/derive/derive_eom.py from the ballbot Lagrangian. Do not edit.")
print("// Regenerate: python3 model/derive/derive_eom.py > model/src/eom/generated.rs")
print("use super::{Coefficients, OutDynamics, OutEnergy, OutKinematics};")
print()
print(emit("dynamics",
           "Mass matrix M (upper triangle), bias N and wheel Jacobian J at (q, q') (Eq. 9).",
           mat("m", M, sym=True) + [(f"n[{i}]", N[i]) for i in range(5)] + mat("j", Jxi),
           "c: &Coefficients, q: &[f64; 5], dq: &[f64; 5]"))
print()
print(emit("kinematics",
           "Body angular-velocity Jacobian Jw and unit-height point-velocity Jacobian Jr at q.",
           mat("jw", Jw) + mat("jr", Jr), "c: &Coefficients, q: &[f64; 5]"))
print()
print(emit("energy", "Kinetic and potential energy at (q, q') (Eq. 5-7).",
           [("kinetic", T), ("potential", V)], "c: &Coefficients, q: &[f64; 5], dq: &[f64; 5]"))
