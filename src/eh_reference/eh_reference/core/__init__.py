"""Reference core (no rclpy): Chen attractor of eq. (10), test profiles, smooth engagement.

Entry point: :func:`make_reference` builds what :class:`ReferenceConfig`
describes; every generator has ``sample(t) -> ReferenceSample`` with r [m]
and its exact derivatives r_d1..r_d4 [m/s^k].
"""

from .base import ReferenceGenerator
from .chen import ChenReference
from .config import KINDS, ReferenceConfig
from .engage import EngagedReference
from .factory import make_inner_reference, make_reference
from .profiles import HoldProfile, MultisineProfile, StepProfile, excitation_components
from .smooth import smoothstep9

__all__ = [
    "KINDS",
    "ChenReference",
    "EngagedReference",
    "HoldProfile",
    "MultisineProfile",
    "ReferenceConfig",
    "ReferenceGenerator",
    "StepProfile",
    "excitation_components",
    "make_inner_reference",
    "make_reference",
    "smoothstep9",
]
