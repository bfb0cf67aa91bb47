"""Angles: the one wrap of an angle (or an angle difference) that every module uses."""
from __future__ import annotations

import numpy as np

__all__ = ["wrap"]


def wrap(a):
    """`a` wrapped to [-pi, pi): scalars stay scalars, arrays are wrapped elementwise."""
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi
