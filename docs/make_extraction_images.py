"""Draw extracted features over real images for docs/images (road mask, centrelines, junctions).

python docs/make_extraction_images.py
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from tan_gis.features.extract import extract_features
from tan_gis.imagery import read_image

DATA = Path(__file__).resolve().parents[2] / "shared" / "data"
OUT = Path(__file__).resolve().parent / "images"


def draw(name: str, path: Path) -> None:
    fs = extract_features(read_image(path))
    img = fs.image  # the image the chain worked on (at the working resolution)
    rgb = img.data if img.data.shape[2] == 3 else np.repeat(img.data, 3, axis=2)
    vis = (rgb[..., ::-1] * 255).astype(np.uint8).copy()
    tint = vis.copy()
    tint[fs.road_mask] = (0, 0, 255)
    vis = cv2.addWeighted(vis, 0.7, tint, 0.3, 0)
    inv = ~img.transform

    def px(xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
        c, r = inv @ (xs, ys)
        return np.round(np.column_stack([c, r]) * 4).astype(np.int32)

    for layer, colour in (
        ("vegetation_edges", (0, 200, 0)),
        ("shorelines", (255, 160, 0)),
        ("road_centrelines", (0, 255, 255)),
    ):
        for g in fs.layers[layer].geometry:
            xy = np.asarray(g.coords)
            cv2.polylines(vis, [px(xy[:, 0], xy[:, 1])], False, colour, 2, cv2.LINE_AA, shift=2)
    for p, n in zip(fs.layers["intersections"].geometry, fs.layers["intersections"].n_branches, strict=True):
        c = px(np.array([p.x]), np.array([p.y]))[0]
        cv2.circle(vis, (int(c[0]), int(c[1])), 4 * (3 + int(n)), (255, 0, 255), 2, cv2.LINE_AA, shift=2)
    if vis.shape[1] > 1000:
        vis = cv2.resize(vis, (vis.shape[1] // 2, vis.shape[0] // 2), interpolation=cv2.INTER_AREA)
    cv2.imwrite(str(OUT / f"extract_{name}.png"), vis)


if __name__ == "__main__":
    OUT.mkdir(exist_ok=True)
    for name, rel in (
        ("bali", "orthophotos/bali_pix4d_0p35m.tif"),
        ("colorado", "orthophotos/colorado_hro_0p15m.tif"),
        ("vegas", "spacenet_vegas_gray/road_mask_input.tif"),
    ):
        if (DATA / rel).exists():
            draw(name, DATA / rel)
    print(f"wrote {OUT}")
