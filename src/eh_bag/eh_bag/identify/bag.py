"""``eh-bag identify`` on a bag: read the run (the streaming reader), identify it, check the design, write the
files.

The command identifies the run as the stream reads it (:func:`identify_stream`): in windows of
:data:`eh_bag.stream.IDENTIFY_WINDOW_S` on the tick grid, pooled by inverse variance, as ``eh-bag season``
does, so its memory is flat in the bag's length. A run of up to 1.5 windows is one window, identified whole
(the result of :func:`identify_arrays` on :func:`arrays_from_bag`, unchanged)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from eh_bag.design_check import check_design
from eh_bag.identify.checks import check_arrays
from eh_bag.identify.errors import IdentifyError
from eh_bag.identify.plantfile import load_base, plant_document, write_plant_yaml
from eh_bag.identify.plot import plot_identification
from eh_bag.identify.types import Identification, RunArrays
from eh_bag.identify.windows import (
    WindowedIdentification,
    WindowResult,
    missing_for_identification,
    run_arrays,
)
from eh_bag.storage import BagError
from eh_bag.stream import IDENTIFY_WINDOW_S, StreamRun, iter_rows
from eh_msgs_py.params import ParameterError


def arrays_from_bag(bag: Path | str, progress: bool = True) -> RunArrays:
    """The run of a bag on the command ticks; BagError naming each topic that is missing.

    Read by the streaming reader (:func:`eh_bag.identify.windows.run_arrays`): an even grid of the
    controller's ticks, a missing tick a NaN row; in lockstep only the sample the controller answered
    (stamped exactly at the tick), in real time the newest one at or before it.
    """
    data: RunArrays = run_arrays(bag, progress)
    try:
        check_arrays(data)
    except IdentifyError as err:
        raise type(err)(f"{bag}: {err}") from None
    return data


def identify_bag(
    bag: Path | str,
    base_path: Path | str | None = None,
    out: Path | None = None,
    plot: Path | None = None,
    progress: bool = True,
    check: bool = True,
    controller: str = "bcsm-hinf",
    preset: str | None = None,
) -> Identification:
    """``eh-bag identify``: read, identify, check the design (``check``: the nominal and the identified
    design of ``controller``/``preset`` on the identified plant, :mod:`eh_bag.design_check`), then
    (only when all of that worked) write the files."""
    base = load_base(base_path)
    result = identify_stream(bag, base, progress)
    if check:
        try:
            result.design_check = check_design(plant_document(result, base), controller, preset)
        except ParameterError as err:
            raise IdentifyError(f"design check: {err}") from None
    if out is not None:
        write_plant_yaml(result, base, out, str(bag))
    if plot is not None:
        plot_identification(result, plot)
    return result


def identify_stream(
    bag: Path | str, base: dict[str, Any], progress: bool = True, window_s: float = IDENTIFY_WINDOW_S
) -> Identification:
    """The run of ``bag`` identified window by window as the stream reads it
    (windows of ``window_s``: :class:`eh_bag.identify.windows.WindowedIdentification`,
    :func:`eh_bag.identify.windows.pool_estimates`): one window's
    columns are held, and of the windows' results only the first one's curves (for ``--plot``).

    One window (a run of up to 1.5 windows): its result, or its error as ``identify_arrays`` raises it. More:
    the pooled estimates, each fit's quality 'good' when it was good in every identified window, the curves
    of the first identified window."""
    folder = Path(bag)
    run = StreamRun(folder)
    windows = WindowedIdentification(base, lambda: run.mode, window_s)
    for chunk in iter_rows(folder, run, progress=progress):
        windows.add(chunk)
        _keep_first_curves(windows.windows)
    windows.finish()
    _keep_first_curves(windows.windows)
    absent = missing_for_identification(run)
    if absent:
        raise BagError(f"{bag}: cannot identify without {', '.join(absent)}")
    if len(windows.windows) == 1 and windows.windows[0].result is None:
        raise IdentifyError(f"{bag}: {windows.windows[0].error}")
    try:
        result: Identification = windows.pooled()
    except BagError as err:
        raise IdentifyError(f"{bag}: {err}") from None
    good = [w.result for w in windows.windows if w.result is not None]
    if len(windows.windows) > 1:
        result.fit_quality = {
            part: ("good" if all(r.fit_quality.get(part) == "good" for r in good) else "poor")
            for part in good[0].fit_quality
        }
        result.curves = good[0].curves
    return result


def _keep_first_curves(windows: list[WindowResult]) -> None:
    """Drop the curves (a few MB per window) of every identified window but the first."""
    identified = [w.result for w in windows if w.result is not None]
    for result in identified[1:]:
        result.curves = {}
