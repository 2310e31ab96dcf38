"""The degree-9 smoothstep and its derivatives to fourth order.

``S(u) = 126 u^5 - 420 u^6 + 540 u^7 - 315 u^8 + 70 u^9`` rises from 0 at
``u = 0`` to 1 at ``u = 1`` and its first four derivatives vanish at both
ends, which is what makes the engagement blend and the smoothed step
continuous in r and r_d1..r_d4 (the controller consumes derivatives up to
the fourth order). With ``w = u (1 - u)`` and ``w' = 1 - 2 u``:

    S'    = 630 w^4
    S''   = 2520 w^3 w'
    S'''  = 2520 w^2 (3 w'^2 - 2 w)
    S'''' = 2520 w w' (6 w'^2 - 18 w)
"""

from __future__ import annotations


def smoothstep9(u: float) -> tuple[float, float, float, float, float]:
    """``(S, S', S'', S''', S'''')`` at ``u`` (derivatives with respect to u).

    Outside ``[0, 1]`` the function is constant (0 below, 1 above) and all
    derivatives are zero.
    """
    if u <= 0.0:
        return 0.0, 0.0, 0.0, 0.0, 0.0
    if u >= 1.0:
        return 1.0, 0.0, 0.0, 0.0, 0.0
    w = u * (1.0 - u)
    dw = 1.0 - 2.0 * u
    # S(u) = 1 - S(1 - u): evaluating the polynomial on the nearer end keeps
    # the rounding error relative to the distance from that end.
    v = u if u <= 0.5 else 1.0 - u
    near = v * v * v * v * v * (126.0 + v * (-420.0 + v * (540.0 + v * (-315.0 + 70.0 * v))))
    value = near if u <= 0.5 else 1.0 - near
    w2 = w * w
    d1 = 630.0 * w2 * w2
    d2 = 2520.0 * w2 * w * dw
    d3 = 2520.0 * w2 * (3.0 * dw * dw - 2.0 * w)
    d4 = 2520.0 * w * dw * (6.0 * dw * dw - 18.0 * w)
    return value, d1, d2, d3, d4


__all__ = ["smoothstep9"]
