"""The identification's exceptions.

Each is an :class:`eh_bag.storage.BagError` (eh_bag's exception for a bag that cannot be read, written or
analysed; eh_bag has no errors module of its own), so ``eh-bag`` prints it as one line and exits 2, and a
caller that handles a bag's errors (the season's windows, the stream) handles these too.
"""

from __future__ import annotations

from eh_bag.storage import BagError


class IdentifyError(BagError):
    """The identification of a run failed; the message names the bag or file and the problem."""


class NotIdentifiableError(IdentifyError):
    """The run cannot be identified: too short, the valve never commanded or saturated, the piston
    hardly moving."""


class PlantFileError(IdentifyError):
    """The base plant file is not valid, or the identified plant is not (then nothing is written)."""
