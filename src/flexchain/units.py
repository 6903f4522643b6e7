"""Physical constants flexchain uses (SI units)."""

__all__ = ["STANDARD_GRAVITY"]

#: Standard gravity, m/s², along −z of the world frame.
STANDARD_GRAVITY = 9.80665
