"""Pictures a person looks at: contact sheets of samples (RGB, glass overlay, depth, centerness)."""

from __future__ import annotations

import numpy as np
from PIL import Image, ImageDraw


def colorize(values: np.ndarray, vmin: float, vmax: float, cmap: str = "viridis", mask=None) -> np.ndarray:
    """(H, W) floats -> (H, W, 3) uint8 through a matplotlib colormap; masked-out pixels black."""
    from matplotlib import colormaps

    scaled = np.clip((values - vmin) / max(vmax - vmin, 1e-12), 0.0, 1.0)
    rgb = (colormaps[cmap](scaled)[..., :3] * 255).astype(np.uint8)
    if mask is not None:
        rgb[~mask] = 0
    return rgb


def instance_colors(count: int) -> np.ndarray:
    """Distinct colours for ids 1..count (row 0 is unused), deterministic."""
    from matplotlib import colormaps

    table = colormaps["tab20"](np.arange(max(count, 1)) % 20)[:, :3]
    return np.concatenate([np.zeros((1, 3)), table])[: count + 1] * 255


def glass_overlay(rgb: np.ndarray, instances: np.ndarray, alpha: float = 0.55) -> np.ndarray:
    """The RGB image with each pane's pixels tinted in its own colour and its contour drawn."""
    colors = instance_colors(int(instances.max()))
    glass = instances > 0
    out = rgb.astype(np.float64)
    out[glass] = (1 - alpha) * out[glass] + alpha * colors[instances[glass]]
    edge = np.zeros_like(glass)
    edge[:, 1:] |= instances[:, 1:] != instances[:, :-1]
    edge[1:, :] |= instances[1:, :] != instances[:-1, :]
    out[edge & glass] = 255
    return out.astype(np.uint8)


def sample_row(rgb, instances, glass_depth, centerness, depth_max: float) -> list[np.ndarray]:
    glass = instances > 0
    return [
        rgb,
        glass_overlay(rgb, instances),
        colorize(glass_depth, 0.0, depth_max, "turbo", mask=glass),
        colorize(centerness, 0.0, 1.0, "magma", mask=glass),
    ]


def contact_sheet(rows: list[list[np.ndarray]], labels: list[str], titles: list[str], tile_width: int = 240) -> Image.Image:
    """Grid of tiles: one row per sample (label at the left of each row), one column per title."""
    if not rows:
        raise ValueError("no rows")
    height, width = rows[0][0].shape[:2]
    tile_height = round(tile_width * height / width)
    header, margin = 18, 4
    sheet = Image.new("RGB", (margin + len(titles) * (tile_width + margin),
                              header + len(rows) * (tile_height + header)), (32, 32, 32))
    draw = ImageDraw.Draw(sheet)
    for column, title in enumerate(titles):
        draw.text((margin + column * (tile_width + margin), 3), title, fill=(230, 230, 230))
    for row_index, (row, label) in enumerate(zip(rows, labels)):
        top = header + row_index * (tile_height + header)
        draw.text((margin, top + 2), label, fill=(200, 200, 200))
        for column, tile in enumerate(row):
            image = Image.fromarray(tile).resize((tile_width, tile_height), Image.NEAREST)
            sheet.paste(image, (margin + column * (tile_width + margin), top + header - 4))
    return sheet
