"""Simulation plant (Sec. IV, five states) and design model (eq. 8, four states).

Both advance one control period at a time with the input held (zero-order
hold) and integrate internally with fixed RK4 sub-steps.

Integrator, chosen by measurement (``python -m eh_bringup.bench.plant``,
medians per 1 ms step on the project machine): the fixed-step RK4 kernel
interpreted by CPython costs about 300 us, ten times the 30 us goal; a
general adaptive integrator (scipy ``solve_ivp``) about 660 us. The same
kernel compiled with numba (``cache=True``) costs about 7 us per step: 2 us
is the bare call into numba, 3.5 us the ten RK4 sub-steps, the rest the
Python wrapper. Exact discretisation of the linear servovalve could only
trim part of those 3.5 us (two of five states, none of the nonlinear
integration), so the compiled fixed-step RK4 is the choice. With the default
sub-step h = 0.1 ms the fastest mode of the plant (servovalve, 507 rad/s) has
|lambda h| = 0.05, well inside RK4's stability region;
``tests/plant_sim/test_plant_accuracy.py`` checks the step-halving change (measured:
1e-8 relative in position without load and friction, 2e-4 with them).

Friction (eq. 46) is a discrete-time element: its stick branch uses the sign
of the velocity increment x2(t_k) - x2(t_k - delta) over the friction sample
time delta = 0.1 ms, latched at each t_k and held until t_k + delta. The
sub-step divides delta exactly (checked by :class:`SimulationConfig`), so the
latching instants lie on the integration grid and do not move when the
sub-step is refined. The branches themselves are evaluated at the
continuous x2 of every RK4 stage. After :meth:`reset` the first increment is
0 (the velocity history is the reset velocity), so the stick branch gives
0 N until the velocity first changes. The model is discontinuous (the stick
force flips by 2 x 225 N when x2 enters the band while slowing down) and its
Stribeck branch is a negative damping, so motions that dwell in the stick
band are sensitive to tiny perturbations: a +-17 mm multisine measured a
1.2e-3 step-halving change in position, against 2e-4 for +-40 mm.

End stops (:class:`EndStops`, on by default at the shipped URDF's -/+75 mm): beyond ``lower`` or
``upper`` the piston meets a stiff, damped contact, F = k (x1 - stop) + c x2, which only pushes
(clipped at 0 while the piston leaves the stop), added to w. Inside the stroke the branch is not
taken, so a run that never reaches a stop integrates bit for bit as without stops.

Physical limits: the orifice term uses sqrt(max(0, Ps - sgn(x4) x3)), so no
flow enters a chamber whose pressure has reached the supply pressure, and
after every sub-step the load pressure is projected onto [-Ps, Ps] (the
supply pressure bounds the pressure difference across the piston). A
non-finite input raises ValueError before anything changes.
"""

from __future__ import annotations

import math
from types import ModuleType

import numpy as np
import numpy.typing as npt

from eh_plant_sim.core.parameters import DisturbanceParameters, EndStops, PlantParameters, SimulationConfig

FloatArray = npt.NDArray[np.float64]


def _kernels() -> ModuleType:
    """The compiled kernels, imported on first use so that importing this module stays fast."""
    from eh_plant_sim.core import _kernels as kernels  # noqa: PLC0415 - defer the numba import

    return kernels


def plant_array(plant: PlantParameters, end_stops: EndStops | None = None) -> FloatArray:
    """Pack ``plant`` (and its ``end_stops``; None: none, x1 unbounded) in the kernels' parameter layout."""
    k = _kernels()
    out = np.zeros(k.P_SIZE)
    if end_stops is not None and end_stops.enabled:
        out[k.P_STOPS_ON] = 1.0
        out[k.P_STOP_LOWER] = end_stops.lower
        out[k.P_STOP_UPPER] = end_stops.upper
        out[k.P_STOP_STIFFNESS] = end_stops.stiffness
        out[k.P_STOP_DAMPING] = end_stops.damping
    out[k.P_MASS] = plant.mass
    out[k.P_SPRING] = plant.spring_stiffness
    out[k.P_DAMPING] = plant.viscous_damping
    out[k.P_SUPPLY] = plant.supply_pressure
    out[k.P_AREA] = plant.piston_area
    out[k.P_ALPHA] = plant.alpha
    out[k.P_BETA] = plant.beta
    out[k.P_GAMMA] = plant.gamma
    out[k.P_KA] = plant.valve_gain
    out[k.P_TAU] = plant.valve_time_constant
    out[k.P_AN] = plant.valve_an
    out[k.P_BN] = plant.valve_bn
    out[k.P_CN] = plant.valve_cn
    return out


def disturbance_array(disturbance: DisturbanceParameters) -> FloatArray:
    """Pack ``disturbance`` in the kernels' layout, with the scale factors applied."""
    k = _kernels()
    out = np.empty(k.D_SIZE)
    friction = disturbance.friction_scale
    out[k.D_LOAD_ON] = 1.0 if disturbance.load_enabled else 0.0
    out[k.D_LOAD_OFFSET] = disturbance.load_offset
    out[k.D_LOAD_AMPLITUDE] = disturbance.load_scale * disturbance.load_amplitude
    out[k.D_LOAD_FREQUENCY] = disturbance.load_frequency
    out[k.D_FRICTION_ON] = 1.0 if disturbance.friction_enabled else 0.0
    out[k.D_STATIC] = friction * disturbance.static_friction
    out[k.D_COULOMB] = friction * disturbance.coulomb_friction
    out[k.D_STRIBECK] = disturbance.stribeck_velocity
    out[k.D_STICK] = disturbance.stick_velocity
    return out


def friction_force(velocity: float, increment_sign: float, disturbance: DisturbanceParameters) -> float:
    """Fr(x2) of eq. (46) [N], Karnopp stick-slip plus Stribeck, as read in NOTES.md.

    With vb = stick_velocity, Fs = static_friction, Fc = coulomb_friction,
    vs = stribeck_velocity (all times friction_scale for the forces):

    - x2 > vb:    Fr = (Fs - Fc) exp(-(x2 - vb) / vs) + Fc
    - x2 < -vb:   Fr = -(Fs - Fc) exp((x2 + vb) / vs) - Fc
    - |x2| <= vb: Fr = Fs sgn(increment), increment = x2(t_k) - x2(t_k - delta)

    Each slip branch equals +-Fs at the band edge, so Fr is continuous there
    whenever the increment has the sign of the motion. 0 N when disabled.
    """
    return float(_kernels().friction_force(velocity, increment_sign, disturbance_array(disturbance)))


def external_load(time: float, disturbance: DisturbanceParameters) -> float:
    """M(t) = load_offset + load_scale load_amplitude sin(load_frequency t) [N]; 0 N when disabled."""
    return float(_kernels().external_load(time, disturbance_array(disturbance)))


def disturbance_force(
    time: float, velocity: float, increment_sign: float, disturbance: DisturbanceParameters
) -> float:
    """w(x2, t) = M(t) + Fr(x2) [N], the force opposing the piston in eq. (8) and Sec. IV."""
    return external_load(time, disturbance) + friction_force(velocity, increment_sign, disturbance)


class _FixedStepPlant:
    """Shared stepping machinery; subclasses pick the servovalve model."""

    _design_model: bool
    _state_size: int

    def __init__(self, config: SimulationConfig, end_stops: EndStops | None = None) -> None:
        self._config = config
        self._kernels = _kernels()
        self._kernel = self._kernels.advance
        self.end_stops = EndStops() if end_stops is None else end_stops
        self._plant = plant_array(config.plant, self.end_stops)
        self._disturbance = disturbance_array(config.disturbance)
        self._substeps = config.substeps
        self._substep = config.substep
        self._per_sample = config.substeps_per_friction_sample
        self._period = config.control_period
        self._x = np.zeros(5)
        self._memory = np.zeros(_kernels().F_SIZE)
        self._start_time = 0.0
        self._steps = 0
        self.reset()

    def set_end_stops(self, end_stops: EndStops) -> None:
        """New end stops from the next step on (the simulator's robot_description)."""
        self.end_stops = end_stops
        self._plant[:] = plant_array(self._config.plant, end_stops)

    @property
    def config(self) -> SimulationConfig:
        """The configuration the plant was built from."""
        return self._config

    @property
    def control_period(self) -> float:
        """Zero-order-hold period advanced by one :meth:`step` [s]."""
        return self._period

    @property
    def time(self) -> float:
        """Plant time [s]: the reset time plus the periods stepped since."""
        return self._start_time + self._steps * self._period

    @property
    def state(self) -> FloatArray:
        """A copy of the state vector (SI units, see the class docstring)."""
        return self._x[: self._state_size].copy()

    def reset(self, state: npt.ArrayLike | None = None, time: float = 0.0) -> None:
        """Set the state (the configuration's initial state when None) and the time [s].

        Also clears the friction history: the first velocity increment after a
        reset is 0.
        """
        values = (
            np.asarray(self._config.initial_state[: self._state_size], dtype=float)
            if state is None
            else np.asarray(state, dtype=float)
        )
        if values.shape != (self._state_size,):
            raise ValueError(f"state: expected {self._state_size} values, got shape {values.shape}")
        if not np.all(np.isfinite(values)):
            raise ValueError(f"state: every value must be finite, got {values.tolist()}")
        if not math.isfinite(time):
            raise ValueError(f"time: must be finite, got {time!r}")
        supply = self._config.plant.supply_pressure
        if abs(values[2]) > supply:
            raise ValueError(
                f"state: load pressure x3 = {values[2]:g} Pa exceeds the supply pressure {supply:g} Pa"
            )
        self._x[:] = 0.0
        self._x[: self._state_size] = values
        self._memory[:] = (values[1], 0.0)
        self._start_time = float(time)
        self._steps = 0

    def state_derivative(
        self, state: npt.ArrayLike, u: float, time: float, increment_sign: float = 0.0
    ) -> FloatArray:
        """Right-hand side x' at (``time``, ``state``, ``u``) with the given friction increment sign."""
        values = np.zeros(5)
        values[: self._state_size] = np.asarray(state, dtype=float)
        derivative = self._kernels.rhs(
            float(time),
            *values,
            float(u),
            float(increment_sign),
            self._plant,
            self._disturbance,
            self._design_model,
        )
        return np.asarray(derivative[: self._state_size], dtype=float)

    @property
    def substeps(self) -> int:
        """Integration sub-steps per control period (the resolution of :meth:`step_switching`)."""
        return self._substeps

    def _advance(self, x: FloatArray, memory: FloatArray, u: float, offset: int, count: int) -> None:
        """``count`` sub-steps of ``x``/``memory`` in place from sub-step ``offset`` of this period."""
        ok = self._kernel(
            x,
            memory,
            float(u),
            self.time + offset * self._substep,
            count,
            self._substep,
            self._per_sample,
            self._plant,
            self._disturbance,
            self._design_model,
        )
        if not ok:
            raise ValueError(f"servovalve input u = {u!r} drives the state out of the floating-point range")

    def step(self, u: float) -> FloatArray:
        """Advance one control period with the servovalve input ``u`` [-] held; return the new state.

        Raises ValueError for a non-finite ``u`` (the state is left unchanged).
        """
        return self.step_switching(u, u, 0)

    def step_switching(self, u_held: float, u_new: float, switch_substeps: int) -> FloatArray:
        """Advance one control period: ``u_held`` for the first ``switch_substeps`` sub-steps, then
        ``u_new``; return the new state.

        A command that reaches a rig during a period acts from its arrival on, not from the
        period's start: the real-time simulator switches on the first sub-step boundary after the
        arrival (0: from the start, as :meth:`step`; ``substeps``: not in this period). The
        friction sample instants lie on the sub-step grid, so a switch anywhere on it integrates
        exactly as one call would. Raises ValueError for a non-finite input (state unchanged).
        """
        for u in (u_held, u_new):
            if not math.isfinite(u):
                raise ValueError(f"servovalve input u must be finite, got {u!r}")
        # Friction is sampled at the start of every sample interval: switch on one of those instants.
        per = self._per_sample
        switch = min(-(-max(int(switch_substeps), 0) // per) * per, self._substeps)
        if switch in (0, self._substeps):
            # One segment (the common case, and every lockstep and offline step): in place, no copies.
            self._advance(self._x, self._memory, u_new if switch == 0 else u_held, 0, self._substeps)
        else:
            x, memory = self._x.copy(), self._memory.copy()
            self._advance(x, memory, u_held, 0, switch)
            self._advance(x, memory, u_new, switch, self._substeps - switch)
            self._x[:], self._memory[:] = x, memory
        self._steps += 1
        return self._x[: self._state_size].copy()


class SimulationPlant(_FixedStepPlant):
    """The simulation plant of Sec. IV: eq. (8) with the second-order servovalve of eq. (6).

    State x = (x1 piston position [m], x2 piston velocity [m/s], x3 load
    pressure [Pa], x4 spool position [m], x5 spool velocity [m/s]):

        x1' = x2
        x2' = (-ks x1 - bd x2 + La x3 - w(x2, t)) / m
        x3' = -alpha x2 - beta x3 + gamma sqrt(Ps - sgn(x4) x3) x4
        x4' = x5
        x5' = -an x4 - bn x5 + cn u
    """

    _design_model = False
    _state_size = 5


class DesignModelPlant(_FixedStepPlant):
    """The design model of eq. (8): first-order servovalve x4' = -(1/tau) x4 + (Ka/tau) u.

    State x = (x1 [m], x2 [m/s], x3 [Pa], x4 [m]); same disturbance, limits
    and stepping as :class:`SimulationPlant` (the controller's tests use it as
    the plant the law was designed for).
    """

    _design_model = True
    _state_size = 4
