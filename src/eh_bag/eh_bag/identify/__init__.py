"""``eh-bag identify``: estimate the paper's plant parameters from a recorded run.

The model is the Sec. II / IV plant (Loukianov et al. 2009; ``shared/paper/NOTES.md``):

    x1' = x2                                                     (1)
    m x2' = -ks x1 - bd x2 + La x3 - M(t) - Fr(x2)               (2), (8)
    x3' = -alpha x2 - beta x3 + gamma sqrt(Ps - sgn(x4) x3) x4   (5), (8)
    x4' = -(1/tau) x4 + (Ka/tau) u                               (7), design model (8)
    x4'' = -an x4 - bn x4' + cn u                                (6), simulation plant
    M(t) = M0 + A sin(omega t + phi),  Fr of eq. (46)

It is fitted in three independent parts, each with
:func:`scipy.optimize.least_squares`:

- mechanics, eq. (2): equation error in integral form. Over two periods,
  m (x2[k+1] - x2[k-1]) = int (La x3 - ks x1 - bd x2 - M - Fr) dt, the
  integral by Simpson's rule (no derivative of a measured signal is
  formed). Unknowns m, ks, bd, the load M0, A, omega, phi, and the friction
  levels Fs, Fc and Stribeck velocity vs; start values from a linear fit at
  the base vs, with omega at the peak of the residual's spectrum. The
  periods in the stick band are left out (:func:`eh_bag.identify.signals.slip_mask`). The
  stick-band half-width and the piston area La come from the base file (La
  is geometry, and only ratios to La are identifiable: the equation is
  homogeneous in (m, ks, bd, La, M, Fr)).
- pressure, eq. (5): the same integral form, linear in alpha, beta, gamma;
  the supply pressure Ps comes from the base file (it is set on the pump).
- servovalve, eqs. (6)-(7): simulation (output) error on the spool
  position. The ZOH discretisation of a linear valve is exact, so the
  model's x4 is ``scipy.signal.lfilter`` of the recorded u; start values
  from the linear ARX fit, whose poles give an, bn, cn.

Both equation-error fits are two-stage least squares with instruments
lagged by :data:`eh_bag.identify.lsq.INSTRUMENT_LAG` samples (:func:`eh_bag.identify.lsq.solve`): with sensor
noise, plain least squares is biased (measured on a 20 s Chen run with the
'rig' sensors, ``python -m eh_bringup.bench identify``: m -38 %, alpha and
gamma -13 %; two-stage: -0.5 %). Choices and
their measured effect: docs/identification.md. A simulation-error fit of
the mechanics and pressure would integrate the plant 20 000 periods per
Jacobian column and, open-loop, drifts (the valve integrates into
position), so it is used for the valve only.

Confidence intervals are 95 % (1.96 sigma) from the Jacobian at the
solution, cov = s^2 (J^T J)^-1 (J^T P_Z J for 2SLS), with the residual
variance inflated by the residual's correlation time (residuals of
overlapping two-period integrals at 1 kHz are not independent). A
parameter whose interval is wider than :data:`eh_bag.identify.trust.EXCITED_RELATIVE_CI` of its
value is reported as not excited (or buried in noise) by the run and keeps
its base value in the written plant file; m, ks, bd are also reported
when two of them correlate above :data:`eh_bag.identify.trust.SEPARATION_CORRELATION`.

An estimate that ends on a bound of its fit, or whose fit describes its data poorly (nrmse above
:data:`~eh_bag.identify.trust.POOR_FIT_NRMSE_OUTPUT_ERROR` for the valve fits,
:data:`~eh_bag.identify.trust.POOR_FIT_NRMSE_EQUATION_ERROR` for the others), is named and not
written either; the design model's Ka and tau then come from the second-order valve fit (cn/an,
bn/an) when that one is trusted (:func:`~eh_bag.identify.trust.flag_fit_quality`, issue 31).
``eh-bag identify`` then checks the design for the identified plant before recommending it
(:mod:`eh_bag.design_check`).

The modules, one job each:

- :mod:`~eh_bag.identify.types`: the run's arrays, an estimate, the result; plant-file fields and units
- :mod:`~eh_bag.identify.errors`: the exceptions (each an :class:`eh_bag.storage.BagError`)
- :mod:`~eh_bag.identify.checks`: can the run be identified at all
- :mod:`~eh_bag.identify.lsq`: least squares with intervals, the two-stage instruments
- :mod:`~eh_bag.identify.signals`: two-period integrals, masks, noise level, velocities
- :mod:`~eh_bag.identify.mechanics`, :mod:`~eh_bag.identify.pressure`, :mod:`~eh_bag.identify.valve`:
  the three fits
- :mod:`~eh_bag.identify.trust`: which estimates to trust, what the plant file gets instead
- :mod:`~eh_bag.identify.core`: the whole identification of a run's arrays
- :mod:`~eh_bag.identify.plantfile`: the base plant file in, the identified plant file out
- :mod:`~eh_bag.identify.output`, :mod:`~eh_bag.identify.plot`: the result as text, JSON, figure
- :mod:`~eh_bag.identify.bag`: ``eh-bag identify`` on a bag (read, identify, check the design, write)
- :mod:`~eh_bag.identify.synthetic`: runs of a changed plant with known parameters (tests, benchmark)
"""

from __future__ import annotations

from eh_bag.identify.bag import arrays_from_bag, identify_bag
from eh_bag.identify.checks import check_arrays
from eh_bag.identify.core import identify_arrays
from eh_bag.identify.errors import IdentifyError, NotIdentifiableError, PlantFileError
from eh_bag.identify.lsq import CI_SIGMAS
from eh_bag.identify.output import format_identification, identification_document
from eh_bag.identify.plantfile import base_values, load_base, plant_document, write_plant_yaml
from eh_bag.identify.plot import plot_identification
from eh_bag.identify.signals import VELOCITY_WINDOW, velocity_from_position
from eh_bag.identify.types import PLANT_FIELDS, UNITS, Estimate, FloatArray, Identification, RunArrays

__all__ = [
    "CI_SIGMAS",
    "PLANT_FIELDS",
    "UNITS",
    "VELOCITY_WINDOW",
    "Estimate",
    "FloatArray",
    "Identification",
    "IdentifyError",
    "NotIdentifiableError",
    "PlantFileError",
    "RunArrays",
    "arrays_from_bag",
    "base_values",
    "check_arrays",
    "format_identification",
    "identification_document",
    "identify_arrays",
    "identify_bag",
    "load_base",
    "plant_document",
    "plot_identification",
    "velocity_from_position",
    "write_plant_yaml",
]
