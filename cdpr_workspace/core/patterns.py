"""Motion patterns: which platform motions are controlled, and their sizes."""

from __future__ import annotations

import enum


class MotionPattern(str, enum.Enum):
    """Controlled degrees of freedom of the platform (rotations R, translations T)."""

    T2 = "2T"
    R1T2 = "1R2T"
    T3 = "3T"
    R2T3 = "2R3T"
    R3T3 = "3R3T"

    @property
    def planar(self) -> bool:
        """True for patterns in the plane (2-vectors)."""
        return self in (MotionPattern.T2, MotionPattern.R1T2)

    @property
    def position_dim(self) -> int:
        """Number of translational coordinates (2 or 3)."""
        return 2 if self.planar else 3

    @property
    def dof(self) -> int:
        """n: rows of the (projected) structure matrix."""
        return {"2T": 2, "1R2T": 3, "3T": 3, "2R3T": 5, "3R3T": 6}[self.value]

    @property
    def min_cables(self) -> int:
        """Wrench closure needs at least n + 1 cables."""
        return self.dof + 1

    @property
    def degree(self) -> int:
        """Degree in r of every maximal minor (rank of the r-dependent part)."""
        return {"2T": 1, "1R2T": 2, "3T": 1, "2R3T": 3, "3R3T": 3}[self.value]

    @classmethod
    def parse(cls, text: str) -> "MotionPattern":
        """Parse a pattern name such as '3R3T' (case-insensitive)."""
        for pattern in cls:
            if pattern.value.lower() == str(text).strip().lower():
                return pattern
        names = ", ".join(p.value for p in cls)
        raise ValueError(f"unknown motion pattern {text!r}; use one of {names}")
