"""Procedural terrain: a seeded fractal height field as a :class:`~tan_gis.imagery.DEM`."""

from __future__ import annotations

import numpy as np
from affine import Affine

from tan_gis._errors import ValidationError
from tan_gis.frames.crs import to_projected, utm_crs_for
from tan_gis.imagery.dem import DEM

__all__ = ["fractal_terrain"]


def fractal_terrain(
    lat_deg: float,
    lon_deg: float,
    *,
    size_m: float = 10_000.0,
    cell_m: float = 30.0,
    base_height_m: float = 100.0,
    relief_m: float = 150.0,
    beta: float = 3.2,
    seed: int = 0,
) -> DEM:
    """A square fractal DEM centred on a point, in the point's UTM zone.

    Spectral synthesis: white noise filtered by a power law ``|k|^(−β/2)`` in the Fourier
    domain (β ≈ 3 gives natural-looking hills), scaled to ``relief_m`` peak-to-peak above
    ``base_height_m``. Heights are ellipsoidal metres. Deterministic for a seed.

    Parameters
    ----------
    lat_deg, lon_deg : float
        Centre, WGS84 degrees.
    size_m, cell_m : float
        Side length and cell size in metres.
    base_height_m, relief_m : float
        Lowest height and peak-to-peak relief, metres.
    beta : float
        Spectral exponent (larger is smoother).
    seed : int
        Seed of the random generator.
    """
    if size_m <= 0 or cell_m <= 0 or size_m / cell_m < 2 or size_m / cell_m > 20_000:
        raise ValidationError(
            f"terrain needs 2 to 20000 cells per side, got size {size_m} m / cell {cell_m} m"
        )
    n = round(size_m / cell_m)
    rng = np.random.default_rng(seed)
    kx = np.fft.fftfreq(n)[None, :]
    ky = np.fft.fftfreq(n)[:, None]
    k = np.hypot(kx, ky)
    k[0, 0] = 1.0
    spectrum = np.fft.fft2(rng.standard_normal((n, n))) * k ** (-beta / 2.0)
    spectrum[0, 0] = 0.0
    z = np.real(np.fft.ifft2(spectrum))
    z = (z - z.min()) / max(float(np.ptp(z)), 1e-12)
    heights = base_height_m + relief_m * z
    crs = utm_crs_for(lat_deg, lon_deg)
    e, nn = to_projected(lat_deg, lon_deg, crs)
    half = n * cell_m / 2.0
    transform = Affine(cell_m, 0.0, float(e) - half, 0.0, -cell_m, float(nn) + half)
    return DEM(heights, transform, crs, name=f"fractal terrain (seed {seed})")
