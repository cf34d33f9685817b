"""Procedural terrain with the statistics of real elevation models.

Real DEMs are close to fractal: their radially averaged 2-D power spectrum falls as a power of
the wavenumber, P(k) ~ k^-beta, beta = 8 - 2 D for a surface of fractal dimension D; landscapes
measure D of about 2.1 to 2.5, so beta of 3 to 3.8, flattening out beyond the largest
landforms. ``fractal_surface`` synthesises such a field in the Fourier domain
(random phases, that amplitude law, inverse FFT), which is the standard way to draw one and
needs nothing beyond numpy. Ridges come from folding a second field (1 - |f|, squared: sharp
crests, rounded valleys), a tilt adds the long rises that climb over hundreds of metres, and
``Relief`` scales and places the result round a mission so that its start stays flyable.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from fwcli.world import geometry as geo

CELL_M = 10.0
"""Grid spacing of the synthesised fields (and of the terrain meshes built from them)."""


def fractal_surface(rng: np.random.Generator, shape: tuple[int, int], cell_m: float, beta: float,
                    corner_m: float) -> np.ndarray:
    """A zero-mean, unit-variance field on a ``shape`` grid of ``cell_m`` spacing whose power
    spectrum is (k^2 + k0^2)^(-beta / 2), k0 = 1 / ``corner_m``: fractal below the corner
    wavelength, flat above it. Synthesised on a grid twice the size and cropped, so the FFT's
    wrap-around does not show."""
    ny, nx = (2 * s for s in shape)
    ky = np.fft.fftfreq(ny, d=cell_m)[:, None]
    kx = np.fft.rfftfreq(nx, d=cell_m)[None, :]
    amplitude = (kx**2 + ky**2 + corner_m**-2) ** (-beta / 4)
    amplitude[0, 0] = 0.0
    phase = rng.uniform(0.0, 2 * math.pi, amplitude.shape)
    field = np.fft.irfft2(amplitude * np.exp(1j * phase), s=(ny, nx))[: shape[0], : shape[1]]
    field -= field.mean()
    return field / max(float(field.std()), 1e-12)


def spectral_slope(z: np.ndarray, cell_m: float, k_band: tuple[float, float]) -> float:
    """The log-log slope of the radially averaged power spectrum of ``z`` within ``k_band``
    (cycles per metre): -beta for a fractal field. For checking a surface, and a DEM."""
    ny, nx = z.shape
    window = np.hanning(ny)[:, None] * np.hanning(nx)[None, :]
    power = np.abs(np.fft.fft2((z - z.mean()) * window)) ** 2
    k = np.hypot(np.fft.fftfreq(ny, d=cell_m)[:, None], np.fft.fftfreq(nx, d=cell_m)[None, :])
    inside = (k >= k_band[0]) & (k <= k_band[1])
    edges = np.geomspace(k_band[0], k_band[1], 13)
    which = np.digitize(k[inside], edges)
    logk, logp = [], []
    for b in range(1, len(edges)):
        sel = which == b
        if sel.any():
            logk.append(math.log(float(k[inside][sel].mean())))
            logp.append(math.log(float(power[inside][sel].mean())))
    return float(np.polyfit(logk, logp, 1)[0])


@dataclass(frozen=True)
class Relief:
    """How a terrain is drawn: its spectrum (``beta``, ``corner_m``), the share of ridged relief,
    its standard deviation, and a rise of ``grade`` towards ``grade_deg`` (0 = east)."""

    beta: float
    corner_m: float
    ridged: float
    sigma_m: float
    grade: float
    grade_deg: float

    @classmethod
    def draw(cls, rng: np.random.Generator, sigma_m: float) -> Relief:
        return cls(beta=round(float(rng.uniform(3.0, 3.8)), 3), corner_m=round(float(rng.uniform(300.0, 1500.0)), 1),
                   ridged=round(float(rng.uniform(0.0, 0.7)), 3), sigma_m=round(sigma_m, 2),
                   grade=round(float(rng.uniform(0.0, 0.06)), 4), grade_deg=round(float(rng.uniform(0.0, 360.0)), 1))

    def record(self) -> dict:
        return {f"relief_{k}": v for k, v in asdict(self).items()}

    def heights(self, rng: np.random.Generator, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
        """Heights (m) on the grid (ys x xs), zero-mean before the rise."""
        shape = (len(ys), len(xs))
        smooth = fractal_surface(rng, shape, CELL_M, self.beta, self.corner_m)
        ridges = (1.0 - np.abs(fractal_surface(rng, shape, CELL_M, self.beta, self.corner_m))) ** 2
        ridges = (ridges - ridges.mean()) / max(float(ridges.std()), 1e-12)
        z = self.sigma_m * ((1.0 - self.ridged) * smooth + self.ridged * ridges)
        a = math.radians(self.grade_deg)
        gx, gy = np.meshgrid(xs, ys)
        return z + self.grade * (gx * math.cos(a) + gy * math.sin(a))


def level_near(z: np.ndarray, xs: np.ndarray, ys: np.ndarray, centre: np.ndarray, level: float,
               inner_m: float, outer_m: float) -> np.ndarray:
    """``z`` brought to ``level`` within ``inner_m`` of ``centre``, blending back to itself by
    ``outer_m``: a plain round a start or target, so that neither sits in a hillside."""
    gx, gy = np.meshgrid(xs, ys)
    r = np.hypot(gx - centre[0], gy - centre[1])
    w = geo.smoothstep((r - inner_m) / (outer_m - inner_m))
    return level + (z - level) * w


def sample(z: np.ndarray, xs: np.ndarray, ys: np.ndarray, x: float, y: float) -> float:
    """Bilinear height of the grid at (x, y) (what the heightfield mesh holds there)."""
    i = float(np.clip((x - xs[0]) / (xs[1] - xs[0]), 0, len(xs) - 1.000001))
    j = float(np.clip((y - ys[0]) / (ys[1] - ys[0]), 0, len(ys) - 1.000001))
    i0, j0 = int(i), int(j)
    fx, fy = i - i0, j - j0
    return float((1 - fy) * ((1 - fx) * z[j0, i0] + fx * z[j0, i0 + 1])
                 + fy * ((1 - fx) * z[j0 + 1, i0] + fx * z[j0 + 1, i0 + 1]))
