"""Fiber centerlines: the coil helix and its moving frame, and the closest-point projection.

The helix (docs/model.md, "Geometry and mesh") for handedness h = ±1: c(θ) = (R cos θ, h R sin θ, p θ / 2π), θ ∈ [0, 2πN].
All lengths in mm, angles in radians.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["Helix", "Straight"]


@dataclass(frozen=True)
class Helix:
    """Helical centerline of radius R (mm), pitch p (mm/turn), handedness h, N turns."""

    radius: float
    pitch: float
    handedness: int
    turns: float

    @property
    def k(self) -> float:
        """mm/rad, axial rise per radian p / 2π."""
        return self.pitch / (2.0 * math.pi)

    @property
    def param_end(self) -> float:
        """rad, θ at the top end face, 2πN."""
        return 2.0 * math.pi * self.turns

    @property
    def speed(self) -> float:
        """mm/rad, |dc/dθ| = sqrt(R² + k²)."""
        return math.hypot(self.radius, self.k)

    @property
    def fiber_length(self) -> float:
        """mm, arc length of the centerline."""
        return self.speed * self.param_end

    def point(self, theta: np.ndarray) -> np.ndarray:
        """c(θ), shape (..., 3)."""
        theta = np.asarray(theta, dtype=float)
        R, h = self.radius, self.handedness
        return np.stack([R * np.cos(theta), h * R * np.sin(theta), self.k * theta], axis=-1)

    def frame(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Frenet frame (t, n, b) at θ: unit tangent, principal normal (towards the axis),
        binormal b = t × n. Each of shape (..., 3); (n, b, t) is right-handed."""
        theta = np.asarray(theta, dtype=float)
        R, h, k = self.radius, self.handedness, self.k
        c, s = np.cos(theta), np.sin(theta)
        t = np.stack([-R * s, h * R * c, k * np.ones_like(theta)], axis=-1) / self.speed
        n = np.stack([-c, -h * s, np.zeros_like(theta)], axis=-1)
        b = np.cross(t, n)
        return t, n, b

    def section_to_space(self, theta: np.ndarray, s1: np.ndarray, s2: np.ndarray) -> np.ndarray:
        """X = c(θ) + s1 n(θ) + s2 b(θ): a point of the normal cross-section at θ."""
        t, n, b = self.frame(theta)
        return self.point(theta) + np.asarray(s1)[..., None] * n + np.asarray(s2)[..., None] * b

    def closest_param(self, X: np.ndarray, theta0: np.ndarray, iterations: int = 8) -> np.ndarray:
        """θ* minimising |X - c(θ)| near θ0 (Newton on (X - c)·c' = 0), for points of the tube."""
        X = np.asarray(X, dtype=float)
        th = np.array(theta0, dtype=float, copy=True)
        R, h, k = self.radius, self.handedness, self.k
        for _ in range(iterations):
            c, s = np.cos(th), np.sin(th)
            d = X - self.point(th)
            dc = np.stack([-R * s, h * R * c, k * np.ones_like(th)], axis=-1)
            ddc = np.stack([-R * c, -h * R * s, np.zeros_like(th)], axis=-1)
            g = np.einsum("...i,...i", d, dc)
            dg = -np.einsum("...i,...i", dc, dc) + np.einsum("...i,...i", d, ddc)
            th = th - g / dg
        return th


@dataclass(frozen=True)
class Straight:
    """Straight centerline along +z from z = 0 to z = length (mm): the precursor fiber."""

    length: float

    @property
    def param_end(self) -> float:
        return self.length

    def point(self, z: np.ndarray) -> np.ndarray:
        z = np.asarray(z, dtype=float)
        return np.stack([np.zeros_like(z), np.zeros_like(z), z], axis=-1)

    def frame(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        z = np.asarray(z, dtype=float)
        one = np.ones(z.shape + (1,))
        return one * [0.0, 0.0, 1.0], one * [1.0, 0.0, 0.0], one * [0.0, 1.0, 0.0]

    def section_to_space(self, z: np.ndarray, s1: np.ndarray, s2: np.ndarray) -> np.ndarray:
        return np.stack([np.asarray(s1, dtype=float), np.asarray(s2, dtype=float),
                         np.asarray(z, dtype=float)], axis=-1)

    def closest_param(self, X: np.ndarray, param0: np.ndarray, iterations: int = 0) -> np.ndarray:
        return np.clip(np.asarray(X)[..., 2], 0.0, self.length)
