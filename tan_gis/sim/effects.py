"""Photometric "other epoch" effects on rendered frames (geometry untouched).

Effects are given as a spec string, ``"gamma=1.3,blur=1.2,season=autumn"``, applied in the
order of :data:`EFFECTS`. All randomness comes from the ``seed`` argument.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable, Mapping
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

from tan_gis._errors import ValidationError
from tan_gis.sim.noise import fractal_noise

__all__ = ["EFFECTS", "SEASON_CHANGES", "apply_effects", "parse_effects"]

Image = NDArray[np.uint8]

#: Seasonal changes: vegetation hue (OpenCV hue units, 0–180), saturation and value factors.
SEASON_CHANGES: dict[str, dict[str, float]] = {
    "autumn": {"hue": 18.0, "sat": 0.75, "val": 1.05},
    "dry": {"hue": 24.0, "sat": 0.45, "val": 1.25},
    "snow": {"hue": 0.0, "sat": 0.1, "val": 2.2},
}


def _season(img: Image, kind: str, seed: int) -> Image:
    """Move vegetation towards another season and add a low-sun illumination gradient.

    Vegetation is found from the image itself (greenish hue, some saturation), so the change
    applies to any ortho; roads, water and roofs keep their colour and all edges stay put.
    """
    if kind not in SEASON_CHANGES:
        raise ValidationError(f"effect season={kind!r}: expected one of {sorted(SEASON_CHANGES)}")
    c = SEASON_CHANGES[kind]
    rgb = img[..., :3]
    hsv = cv2.cvtColor(np.ascontiguousarray(rgb), cv2.COLOR_RGB2HSV).astype(np.float32)
    hue, sat, val = hsv[..., 0], hsv[..., 1], hsv[..., 2]
    veg = ((hue > 25) & (hue < 95) & (sat > 35)).astype(np.float32)
    veg = np.asarray(cv2.GaussianBlur(veg, (0, 0), 1.5), dtype=np.float32)
    if kind == "snow":
        bare = ((sat < 80) & (val > 60) & (val < 200)).astype(np.float32)
        cover = np.clip(veg + 0.6 * bare, 0, 1)
        snow = (
            np.full_like(rgb, 236, dtype=np.float32)
            * (0.92 + 0.08 * fractal_noise(0, 0, rgb.shape[1], rgb.shape[0], [40, 10], seed))[..., None]
        )
        out = rgb.astype(np.float32) * (1 - cover[..., None]) + snow * cover[..., None]
    else:
        hsv[..., 0] = np.where(veg > 0.01, hue - (hue - c["hue"]) * veg * 0.85, hue)
        hsv[..., 1] = sat * (1 - veg + veg * c["sat"])
        hsv[..., 2] = np.clip(val * (1 - veg + veg * c["val"]), 0, 255)
        out = cv2.cvtColor(hsv.astype(np.uint8), cv2.COLOR_HSV2RGB).astype(np.float32)
    # Low sun: a brightness ramp across the frame in a random direction.
    rng = np.random.default_rng(seed)
    a = rng.uniform(0, 2 * math.pi)
    yy, xx = np.mgrid[0 : rgb.shape[0], 0 : rgb.shape[1]].astype(np.float32)
    t = (xx / rgb.shape[1] - 0.5) * math.cos(a) + (yy / rgb.shape[0] - 0.5) * math.sin(a)
    out *= (0.85 + 0.35 * (t + 0.5))[..., None]
    res = img.copy()
    res[..., :3] = np.clip(out, 0, 255).astype(np.uint8)
    return res


def _clouds(img: Image, coverage: float, seed: int) -> Image:
    if not 0 <= coverage <= 1:
        raise ValidationError(f"effect clouds={coverage}: expected a fraction in [0, 1]")
    h, w = img.shape[:2]
    cell = max(h, w) / 3.0
    n = fractal_noise(0, 0, w, h, [cell, cell / 2, cell / 4, cell / 8], seed)
    thresh = np.quantile(n, 1 - coverage) if coverage > 0 else np.inf
    alpha = np.clip((n - thresh) / 0.06, 0, 1)
    shadow = np.roll(np.roll(alpha, int(0.04 * h), axis=0), int(0.05 * w), axis=1) * 0.45
    out = img.astype(np.float32) * (1 - shadow[..., None])
    out = out * (1 - alpha[..., None]) + 242.0 * alpha[..., None]
    return np.clip(out, 0, 255).astype(np.uint8)


def _shadows(img: Image, fraction: float, seed: int) -> Image:
    if not 0 <= fraction <= 1:
        raise ValidationError(f"effect shadows={fraction}: expected a fraction in [0, 1]")
    h, w = img.shape[:2]
    cell = max(h, w) / 4.0
    n = fractal_noise(0, 0, w, h, [cell, cell / 2, cell / 4], seed + 1)
    thresh = np.quantile(n, 1 - fraction) if fraction > 0 else np.inf
    dark = np.clip((n - thresh) / 0.05, 0, 1) * 0.5
    return np.clip(img.astype(np.float32) * (1 - dark[..., None]), 0, 255).astype(np.uint8)


def _lut(img: Image, f: Callable[[NDArray[np.float64]], NDArray[np.float64]]) -> Image:
    table = np.clip(f(np.arange(256, dtype=np.float64)), 0, 255).astype(np.uint8)
    return np.asarray(cv2.LUT(img, table), dtype=np.uint8)


def _gamma(img: Image, g: float, seed: int) -> Image:
    if g <= 0:
        raise ValidationError(f"effect gamma={g}: expected > 0")
    return _lut(img, lambda v: 255.0 * (v / 255.0) ** g)


def _contrast(img: Image, c: float, seed: int) -> Image:
    mean = float(img.mean())
    return np.clip((img.astype(np.float32) - mean) * c + mean, 0, 255).astype(np.uint8)


def _brightness(img: Image, b: float, seed: int) -> Image:
    return np.clip(img.astype(np.float32) * b, 0, 255).astype(np.uint8)


def _colour(img: Image, gains: tuple[float, ...], seed: int) -> Image:
    if img.shape[2] < 3:
        return img
    return np.clip(img.astype(np.float32) * np.asarray(gains[:3], dtype=np.float32), 0, 255).astype(np.uint8)


#: Largest blur sigma (pixels): beyond it a frame holds no detail, and the filter's cost grows
#: with the sigma.
_MAX_BLUR_PX = 100.0


def _blur(img: Image, sigma: float, seed: int) -> Image:
    if not 0 <= sigma <= _MAX_BLUR_PX:
        raise ValidationError(f"effect blur={sigma}: expected a sigma in 0..{_MAX_BLUR_PX:g} pixels")
    if sigma == 0:
        return img
    out = np.asarray(cv2.GaussianBlur(img, (0, 0), sigma), dtype=np.uint8)
    return out.reshape(img.shape)


def _noise(img: Image, sigma: float, seed: int) -> Image:
    rng = np.random.default_rng(seed + 2)
    return np.clip(img.astype(np.float32) + rng.normal(0, sigma, img.shape), 0, 255).astype(np.uint8)


def _jpeg(img: Image, quality: float, seed: int) -> Image:
    q = int(quality)
    if not 1 <= q <= 100:
        raise ValidationError(f"effect jpeg={quality}: expected a quality in 1..100")
    bgr = img[..., ::-1] if img.shape[2] == 3 else img
    _, buf = cv2.imencode(".jpg", np.ascontiguousarray(bgr), [cv2.IMWRITE_JPEG_QUALITY, q])
    dec = np.asarray(cv2.imdecode(buf, cv2.IMREAD_UNCHANGED), dtype=np.uint8)
    dec = dec.reshape(img.shape[0], img.shape[1], -1)
    return dec[..., ::-1] if img.shape[2] == 3 else dec


#: Effect name → (parser of its value, function). Applied in this order.
EFFECTS: dict[str, tuple[Callable[[str], Any], Callable[[Image, Any, int], Image]]] = {
    "season": (str, _season),
    "gamma": (float, _gamma),
    "contrast": (float, _contrast),
    "brightness": (float, _brightness),
    "colour": (lambda s: tuple(float(x) for x in s.split(":")), _colour),
    "shadows": (float, _shadows),
    "clouds": (float, _clouds),
    "blur": (float, _blur),
    "noise": (float, _noise),
    "jpeg": (float, _jpeg),
}


def parse_effects(spec: str | Mapping[str, Any] | None) -> dict[str, Any]:
    """Parse ``"gamma=1.3,blur=1.2"`` (or a mapping) into ``{name: value}``, validating names."""
    if spec is None or spec == "":
        return {}
    items: dict[str, Any] = {}
    pairs = (
        spec.items()
        if isinstance(spec, Mapping)
        else (p.split("=", 1) if "=" in p else (p, None) for p in spec.split(","))
    )
    for key, raw in pairs:
        key = str(key).strip()
        if key not in EFFECTS:
            raise ValidationError(
                f"unknown effect {key!r}; expected any of {', '.join(EFFECTS)} as name=value"
            )
        if raw is None:
            raise ValidationError(f"effect {key!r} needs a value, e.g. {key}=1.2")
        parse = EFFECTS[key][0]
        try:
            items[key] = parse(raw.strip()) if isinstance(raw, str) else raw
        except ValueError:
            raise ValidationError(f"effect {key}={raw!r}: not a valid value") from None
        if key == "colour" and len(items[key]) != 3:
            raise ValidationError(f"effect colour={raw!r}: expected three gains r:g:b")
        values = items[key] if key == "colour" else (items[key],) if key != "season" else ()
        if not all(
            isinstance(v, numbers.Real) and not isinstance(v, bool) and math.isfinite(v) for v in values
        ):
            raise ValidationError(f"effect {key}={raw!r}: expected finite numbers")
        if key in _NON_NEGATIVE and min(values) < 0:
            raise ValidationError(f"effect {key}={raw!r}: expected a value >= 0")
    return items


#: Effects whose values (gains, a noise sigma) cannot be negative.
_NON_NEGATIVE = ("contrast", "brightness", "colour", "noise")


def apply_effects(image: Image, spec: str | Mapping[str, Any] | None, *, seed: int = 0) -> Image:
    """Apply photometric effects to an ``(rows, cols, bands)`` uint8 image; returns a new image."""
    effects = parse_effects(spec)
    img = np.ascontiguousarray(image)
    if img.ndim == 2:
        img = img[..., None]
    for name, (_, fn) in EFFECTS.items():
        if name in effects:
            img = fn(img, effects[name], seed)
            if img.ndim == 2:
                img = img[..., None]
    return img
