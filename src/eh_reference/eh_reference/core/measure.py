"""Measurements of the reference core: integration error, attractor statistics, sample cost.

Run ``.venv/bin/python -m eh_reference.core.measure`` to print them; the
tests use the same functions to check the figures of NOTES.md.

Peak values on a chaotic attractor grow with the length of the record
(rare, large excursions), so peaks are reported two ways: the median over
consecutive windows of ``window`` seconds (NOTES.md's figures match 5 s
windows) and the maximum over the whole record.
"""

from __future__ import annotations

import dataclasses
import statistics
import time

import numpy as np
import numpy.typing as npt

from .chen import ChenReference
from .config import ReferenceConfig
from .factory import make_reference

SAMPLE_PERIOD = 1e-3
"""Control period [s] at which the reference is sampled here (the controller's 1 kHz)."""


def sample_chen(config: ReferenceConfig, duration: float) -> npt.NDArray[np.float64]:
    """(n, 5) array of r [m], r_d1..r_d4 [m/s^k] of the bare attractor every 1 ms over ``duration`` [s]."""
    reference = ChenReference(config)
    count = round(duration / SAMPLE_PERIOD)
    rows = np.empty((count, 5))
    for i in range(count):
        s = reference.sample(i * SAMPLE_PERIOD)
        rows[i] = (s.r, s.r_d1, s.r_d2, s.r_d3, s.r_d4)
    return rows


@dataclasses.dataclass(frozen=True)
class AttractorStatistics:
    """Statistics of the scaled attractor (units m, m/s, ..., m/s^4; Hz).

    window_peaks: median over windows of max |r^(k)|, k = 0..4.
    record_peaks: max |r^(k)| over the whole record.
    rms: RMS of r [m]. power_99_frequency: frequency [Hz] below which 99 % of the power of r lies.
    """

    duration: float
    window: float
    rms: float
    window_peaks: tuple[float, float, float, float, float]
    record_peaks: tuple[float, float, float, float, float]
    power_99_frequency: float


def attractor_statistics(
    config: ReferenceConfig, duration: float, window: float = 5.0
) -> AttractorStatistics:
    """Statistics of ``duration`` [s] of the attractor after its warm-up, peaks per ``window`` [s]."""
    rows = sample_chen(config, duration)
    per_window = round(window / SAMPLE_PERIOD)
    windows = len(rows) // per_window
    if windows < 1:
        raise ValueError(f"duration {duration} s is shorter than one window of {window} s")
    peaks = np.abs(rows[: windows * per_window]).reshape(windows, per_window, 5).max(axis=1)
    position = rows[:, 0]
    power = np.abs(np.fft.rfft(position)) ** 2
    cumulative = np.cumsum(power) / power.sum()
    frequencies = np.fft.rfftfreq(len(position), SAMPLE_PERIOD)
    median_peaks = np.median(peaks, axis=0)
    record_peaks = np.abs(rows).max(axis=0)
    return AttractorStatistics(
        duration=duration,
        window=window,
        rms=float(np.sqrt(np.mean(position**2))),
        window_peaks=(
            float(median_peaks[0]),
            float(median_peaks[1]),
            float(median_peaks[2]),
            float(median_peaks[3]),
            float(median_peaks[4]),
        ),
        record_peaks=(
            float(record_peaks[0]),
            float(record_peaks[1]),
            float(record_peaks[2]),
            float(record_peaks[3]),
            float(record_peaks[4]),
        ),
        power_99_frequency=float(frequencies[int(np.searchsorted(cumulative, 0.99))]),
    )


def step_halving_error(config: ReferenceConfig, horizon: float) -> tuple[float, float]:
    """Max |change| of r [m] and of r_d4 [m/s^4] over ``horizon`` [s] when ``chen_step`` is halved.

    Both runs start from the same on-attractor state (the end of the
    configured warm-up), so only the integration error is compared.
    """
    start = ChenReference(config).initial_state
    coarse = sample_chen(dataclasses.replace(config, chen_seed=start, chen_warm_up_time=0.0), horizon)
    fine = sample_chen(
        dataclasses.replace(config, chen_seed=start, chen_warm_up_time=0.0, chen_step=config.chen_step / 2),
        horizon,
    )
    difference = np.abs(coarse - fine).max(axis=0)
    return float(difference[0]), float(difference[4])


def sample_cost(config: ReferenceConfig, samples: int = 20000, repeats: int = 5) -> float:
    """Median wall time [s] of one ``sample`` call at 1 ms steps of ``make_reference(config)``.

    Each repeat starts a fresh generator (after its warm-up and the
    compilation), so the engagement blend is included.
    """
    costs = []
    for _ in range(repeats):
        reference = make_reference(config)
        times = [i * SAMPLE_PERIOD for i in range(samples)]
        begin = time.perf_counter()
        for t in times:
            reference.sample(t)
        costs.append((time.perf_counter() - begin) / samples)
    return statistics.median(costs)


def main() -> None:
    """Print the integration error, the sample cost and the attractor statistics of the defaults."""
    config = ReferenceConfig()
    print(f"Chen reference: RK4, chen_step = {config.chen_step:g} s")
    for horizon in (1.0, 10.0):
        err_r, err_d4 = step_halving_error(config, horizon)
        print(
            f"  step halving over {horizon:g} s: max |dr| = {err_r:.2e} m, max |dr''''| = {err_d4:.2e} m/s^4"
        )
    cost = sample_cost(config) * 1e6
    print(f"  sample cost: {cost:.2f} us median per 1 ms sample (blend {config.blend_time:g} s included)")
    stats = attractor_statistics(config, 300.0)
    names = ("|r| [m]", "|r'| [m/s]", "|r''| [m/s^2]", "|r'''| [m/s^3]", "|r''''| [m/s^4]")
    frequency = stats.power_99_frequency
    print(
        f"  over {stats.duration:g} s: RMS r = {stats.rms * 1e3:.1f} mm, 99 % power below {frequency:.2f} Hz"
    )
    for name, window_peak, record_peak in zip(names, stats.window_peaks, stats.record_peaks, strict=True):
        window = f"{window_peak:.3g} (median of {stats.window:g} s windows)"
        print(f"  peak {name}: {window}, {record_peak:.3g} (whole record)")


if __name__ == "__main__":
    main()
