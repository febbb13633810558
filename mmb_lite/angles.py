"""Angles: the one place mmb-lite wraps them."""

from __future__ import annotations

import math


def wrap_angle(a):
    """``a`` (rad; a float or an array) wrapped to [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi
