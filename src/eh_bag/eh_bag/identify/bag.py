"""``eh-bag identify`` on a bag: read the run (the streaming reader), identify it, check the design, write the
files."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from eh_bag.design_check import check_design
from eh_bag.identify.checks import check_arrays
from eh_bag.identify.core import identify_arrays
from eh_bag.identify.errors import FitError, IdentifyError
from eh_bag.identify.plantfile import load_base, plant_document, write_plant_yaml
from eh_bag.identify.plot import plot_identification
from eh_bag.identify.types import Identification, RunArrays
from eh_bag.stream import run_arrays
from eh_msgs_py.params import ParameterError


def arrays_from_bag(bag: Path | str, progress: bool = True) -> RunArrays:
    """The run of a bag on the command ticks; BagError naming each topic that is missing.

    Read by the streaming reader (:func:`eh_bag.stream.run_arrays`): an even grid of the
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
    data = arrays_from_bag(bag, progress)
    try:
        result = identify_arrays(data, base)
    except IdentifyError as err:
        raise type(err)(f"{bag}: {err}") from None
    except (np.linalg.LinAlgError, ValueError) as err:
        raise FitError(f"{bag}: the fit failed ({' '.join(str(err).split())})") from None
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
