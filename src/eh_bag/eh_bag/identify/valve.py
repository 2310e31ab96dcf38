"""The servovalve fits, eqs. (7) and (6) by output (simulation) error on the spool, from ARX start values."""

from __future__ import annotations

import math

import numpy as np
from scipy.signal import cont2discrete, lfilter, lfiltic, ss2tf

from eh_bag.identify.lsq import Fit, solve
from eh_bag.identify.types import FloatArray, RunArrays


def segments(data: RunArrays, shortest: int = 10) -> list[slice]:
    """The gap-free stretches (x4 and u present) of at least ``shortest`` samples."""
    present = np.isfinite(data.x4) & np.isfinite(data.u)
    edges = np.flatnonzero(np.diff(np.concatenate([[0], present.astype(np.int8), [0]])))
    return [slice(int(a), int(b)) for a, b in zip(edges[::2], edges[1::2], strict=True) if b - a >= shortest]


def _simulate_valve(b: FloatArray, a: FloatArray, x4: FloatArray, u: FloatArray) -> FloatArray:
    """x4 of the discrete valve (b, a) driven by u, started on the first recorded samples."""
    order = a.size - 1
    past_y = x4[order - 1 :: -1] if order else np.empty(0)
    past_u = u[order - 1 :: -1] if order else np.empty(0)
    zi = lfiltic(b, a, past_y, past_u)
    out, _ = lfilter(b, a, u[order:], zi=zi)
    return np.concatenate([x4[:order], out])


def _valve_residual(b: FloatArray, a: FloatArray, data: RunArrays, parts: list[slice]) -> FloatArray:
    """Simulated minus measured x4 over every gap-free stretch (each started on its own samples)."""
    return np.concatenate([_simulate_valve(b, a, data.x4[p], data.u[p]) - data.x4[p] for p in parts])


def first_order_valve(ka: float, tau: float, period: float) -> tuple[FloatArray, FloatArray]:
    """ZOH of eq. (7): x4[k+1] = e x4[k] + Ka (1 - e) u[k], e = exp(-T / tau), as lfilter (b, a)."""
    e = math.exp(-period / tau)
    return np.array([0.0, ka * (1.0 - e)]), np.array([1.0, -e])


def second_order_valve(an: float, bn: float, cn: float, period: float) -> tuple[FloatArray, FloatArray]:
    """ZOH of eq. (6) as lfilter (b, a) from x4 to u (exact for a held input)."""
    system = (np.array([[0.0, 1.0], [-an, -bn]]), np.array([[0.0], [cn]]), np.array([[1.0, 0.0]]), 0.0)
    ad, bd, cd, dd, _ = cont2discrete(system, period, method="zoh")
    num, den = ss2tf(ad, bd, cd, dd)
    return np.asarray(num[0], dtype=float), np.asarray(den, dtype=float)


def _arx(data: RunArrays, order: int) -> tuple[FloatArray, FloatArray]:
    """Linear ARX x4[k] = sum a_i x4[k-i] + sum b_i u[k-i] (equation error), as lfilter (b, a)."""
    n = data.t.size
    rows = [data.x4[order - i : n - i] for i in range(1, order + 1)]
    rows += [data.u[order - i : n - i] for i in range(1, order + 1)]
    columns = np.column_stack(rows)
    target = data.x4[order:]
    ok = np.isfinite(columns).all(axis=1) & np.isfinite(target)
    coef, *_ = np.linalg.lstsq(columns[ok], target[ok], rcond=None)
    a = np.concatenate([[1.0], -coef[:order]])
    b = np.concatenate([[0.0], coef[order:]])
    return b, a


def arx_valve_parameters(b: FloatArray, a: FloatArray, period: float) -> tuple[float, float, float]:
    """(an, bn, cn) of eq. (6) from a second-order ARX: the poles s = ln(z)/T and the DC gain."""
    poles = np.log(np.roots(a).astype(complex)) / period
    an = float(np.real(poles[0] * poles[1]))
    bn = float(-np.real(poles[0] + poles[1]))
    gain = float(np.sum(b) / np.sum(a))
    return an, bn, gain * an


VALVE_FIRST = ("Ka", "tau")
VALVE_SECOND = ("an", "bn", "cn")


def fit_valve(data: RunArrays, base: dict[str, float]) -> tuple[Fit, Fit, dict[str, float]]:
    """Eqs. (7) and (6) by output error on x4; returns both fits and the ARX start values."""
    period = data.period
    b2, a2 = _arx(data, 2)
    try:
        an0, bn0, cn0 = arx_valve_parameters(b2, a2, period)
        if not (an0 > 0 and bn0 > 0 and cn0 > 0):
            raise ValueError
    except (ValueError, FloatingPointError):
        an0, bn0, cn0 = base["an"], base["bn"], base["cn"]
    b1, a1 = _arx(data, 1)
    pole = -a1[1]
    tau0 = -period / math.log(pole) if 0.0 < pole < 1.0 else base["tau"]
    ka0 = float(np.sum(b1) / np.sum(a1)) if 0.0 < pole < 1.0 else base["Ka"]

    parts = segments(data)

    def residual_first(p: FloatArray) -> FloatArray:
        b, a = first_order_valve(p[0], p[1], period)
        return np.asarray(_valve_residual(b, a, data, parts), dtype=float)

    def residual_second(p: FloatArray) -> FloatArray:
        b, a = second_order_valve(p[0], p[1], p[2], period)
        return np.asarray(_valve_residual(b, a, data, parts), dtype=float)

    inf = np.inf
    first = solve(residual_first, np.array([ka0, tau0]), ([1e-6, 1e-5], [inf, 1.0]))
    second = solve(residual_second, np.array([an0, bn0, cn0]), ([1.0, 0.0, 1e-6], [inf, inf, inf]))
    arx = {"an_arx": an0, "bn_arx": bn0, "cn_arx": cn0, "Ka_arx": ka0, "tau_arx": tau0}
    return first, second, arx
