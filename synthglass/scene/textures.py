"""Procedural textures made with numpy (no downloaded assets).

Every texture is (size, size, 3) float32, linear RGB in [0, 1], and tiles seamlessly (noise
lattices wrap around), so a renderer may repeat it every `Material.texture_size_m` metres.
Each function draws from the `rng` it is given and nothing else; colour ranges, option sets and
jitter amounts come from the `MaterialsConfig` it is given.
"""

from __future__ import annotations

import numpy as np

from synthglass.family_schema import MaterialsConfig


def _smoothstep(t: np.ndarray) -> np.ndarray:
    return t * t * (3.0 - 2.0 * t)


def _interpolation(size: int, cells: int):
    """Lattice indices (i0, i1) and smooth weights t of `size` pixels over `cells` wrapped cells."""
    position = np.arange(size) * (cells / size)
    first = np.floor(position).astype(np.int64)
    return first % cells, (first + 1) % cells, _smoothstep(position - first).astype(np.float32)


def value_noise(rng: np.random.Generator, size: int, cells_x: int, cells_y: int | None = None) -> np.ndarray:
    """(size, size) float32 tileable value noise in [0, 1]: a random lattice, smoothly interpolated."""
    cells_y = cells_x if cells_y is None else cells_y
    lattice = rng.random((cells_y, cells_x)).astype(np.float32)
    x0, x1, tx = _interpolation(size, cells_x)
    y0, y1, ty = _interpolation(size, cells_y)
    rows = lattice[:, x0] * (1 - tx) + lattice[:, x1] * tx  # (cells_y, size), separable
    return rows[y0] * (1 - ty)[:, None] + rows[y1] * ty[:, None]


def fractal_noise(rng: np.random.Generator, size: int, cells: int = 4, octaves: int = 4,
                  stretch: tuple[int, int] = (1, 1)) -> np.ndarray:
    """(size, size) float32 sum of octaves of value noise (halving amplitude), normalised to [0, 1].

    `stretch` = (sx, sy) multiplies the lattice cells along x and y (anisotropic grain).
    """
    total = np.zeros((size, size), dtype=np.float32)
    amplitude, weight = 1.0, 0.0
    for octave in range(octaves):
        count = cells * 2**octave
        if count > size:
            break
        total += amplitude * value_noise(rng, size, count * stretch[0], count * stretch[1])
        weight += amplitude
        amplitude *= 0.5
    total /= weight
    low, high = float(total.min()), float(total.max())
    return (total - low) / max(high - low, 1e-6)


def _colorize(mix: np.ndarray, dark, light) -> np.ndarray:
    dark = np.asarray(dark, dtype=np.float32)
    light = np.asarray(light, dtype=np.float32)
    return np.clip(dark + mix[..., None] * (light - dark), 0.0, 1.0).astype(np.float32)


def _jitter_color(rng: np.random.Generator, color, amount: float) -> np.ndarray:
    return np.clip(np.asarray(color, dtype=np.float32) * (1.0 + amount * rng.uniform(-1, 1, 3)), 0, 1)


def plaster(rng: np.random.Generator, size: int, color) -> np.ndarray:
    """A painted plaster wall: the colour with low-contrast mottling."""
    mottle = fractal_noise(rng, size, cells=4, octaves=5)
    return np.clip(np.asarray(color, np.float32) * (0.93 + 0.14 * mottle[..., None]), 0, 1).astype(np.float32)


def wood_planks(rng: np.random.Generator, size: int, config: MaterialsConfig, boards: int = 6) -> np.ndarray:
    """Floor boards along x: per-board tone, stretched grain rings, dark joints (covers `boards`)."""
    base = _jitter_color(rng, (0.35, 0.2, 0.09), config.wood_jitter)
    rows = np.arange(size) * boards // size
    tone = 0.75 + 0.5 * rng.random(boards)
    grain_noise = fractal_noise(rng, size, cells=2, octaves=3, stretch=(1, 8))
    v = np.arange(size)[:, None] / size * boards * 6.0
    rings = 0.5 + 0.5 * np.sin(2 * np.pi * (v + 4.0 * grain_noise))
    shade = tone[rows][:, None] * (0.8 + 0.35 * rings)
    joints = (np.arange(size) * boards % size) < max(1, size // 128)
    shade[joints, :] *= 0.45
    # Staggered butt joints: one per board at a random position.
    for board, column in enumerate(rng.integers(0, size, boards)):
        board_rows = rows == board
        shade[board_rows, column: column + max(1, size // 128)] *= 0.5
    return np.clip(base * shade[..., None], 0, 1).astype(np.float32)


def tiles(rng: np.random.Generator, size: int, config: MaterialsConfig, count: int = 4,
          grout=0.02) -> np.ndarray:
    """Square tiles (count x count) with grout lines and a per-tile colour variation."""
    base = _jitter_color(rng, config.tile_colors.sample(rng), config.tile_jitter)
    index = np.arange(size) * count // size
    variation = 0.9 + 0.2 * rng.random((count, count))
    shade = variation[np.ix_(index, index)] * (0.95 + 0.1 * fractal_noise(rng, size, 8, 3))
    image = base * shade[..., None]
    local = (np.arange(size) * count % size) / size
    line = (local < grout * count) | (local > 1 - grout * count)
    grout_color = np.asarray((0.35, 0.34, 0.32), np.float32)
    image[line, :] = grout_color
    image[:, line] = grout_color
    return np.clip(image, 0, 1).astype(np.float32)


def brick(rng: np.random.Generator, size: int, config: MaterialsConfig, rows: int = 8) -> np.ndarray:
    """Running-bond brick: rows of bricks two rows high per brick length, offset every other row."""
    base = _jitter_color(rng, (0.42, 0.16, 0.09), config.brick_jitter)
    per_row = rows // 2
    y = np.arange(size)
    row = y * rows // size
    x = np.arange(size)[None, :] + (row[:, None] % 2) * (size // (2 * per_row))
    column = (x * per_row // size) % per_row
    variation = 0.75 + 0.5 * rng.random((rows, per_row))
    shade = variation[row[:, None], column] * (0.85 + 0.3 * fractal_noise(rng, size, 8, 3))
    image = base * shade[..., None]
    mortar_h = ((y * rows) % size) < max(1, size // 64)
    mortar_v = ((x * per_row) % size) < max(1, size // 64)
    mortar = mortar_h[:, None] | mortar_v
    image[mortar] = (0.55, 0.53, 0.5)
    return np.clip(image, 0, 1).astype(np.float32)


def carpet(rng: np.random.Generator, size: int, config: MaterialsConfig) -> np.ndarray:
    """Carpet: fine high-contrast fibre noise over a slowly varying colour."""
    base = _jitter_color(rng, config.carpet_colors.sample(rng), config.carpet_jitter)
    fibre = rng.random((size, size)).astype(np.float32)
    slow = fractal_noise(rng, size, cells=4, octaves=2)
    shade = 0.7 + 0.35 * fibre + 0.2 * slow
    return np.clip(base * shade[..., None], 0, 1).astype(np.float32)


def concrete(rng: np.random.Generator, size: int, config: MaterialsConfig) -> np.ndarray:
    """Polished concrete: grey fractal noise with darker pits."""
    grey = config.concrete_grey.sample(rng)
    noise = fractal_noise(rng, size, cells=4, octaves=6)
    pits = rng.random((size, size)) < 0.004
    shade = 0.85 + 0.3 * noise
    shade[pits] *= 0.5
    return np.clip(grey * shade[..., None] * np.float32((1.0, 0.98, 0.95)), 0, 1).astype(np.float32)


def grass(rng: np.random.Generator, size: int) -> np.ndarray:
    noise = fractal_noise(rng, size, cells=4, octaves=5)
    return _colorize(noise, (0.03, 0.08, 0.02), (0.12, 0.22, 0.05))


def asphalt(rng: np.random.Generator, size: int) -> np.ndarray:
    grain = rng.random((size, size)).astype(np.float32)
    noise = fractal_noise(rng, size, cells=4, octaves=3)
    return _colorize(0.6 * noise + 0.4 * grain, (0.04, 0.04, 0.045), (0.12, 0.12, 0.12))


def facade(rng: np.random.Generator, size: int, config: MaterialsConfig, floors: int = 4,
           bays: int = 4) -> np.ndarray:
    """A building face: `floors` x `bays` dark windows on a wall colour (covers 4 storeys)."""
    wall = _jitter_color(rng, config.facade_colors.sample(rng), config.facade_jitter)
    image = np.broadcast_to(wall, (size, size, 3)).copy()
    image *= (0.9 + 0.2 * fractal_noise(rng, size, 4, 3))[..., None]
    y = (np.arange(size) * floors % size) / size
    x = (np.arange(size) * bays % size) / size
    window = ((y > 0.3) & (y < 0.85))[:, None] & ((x > 0.15) & (x < 0.85))[None, :]
    glass = _jitter_color(rng, (0.08, 0.1, 0.13), config.facade_window_jitter)
    image[window] = glass
    return np.clip(image, 0, 1).astype(np.float32)


def mean_color(texture: np.ndarray) -> tuple[float, float, float]:
    """The average colour of a texture (used as its plain-colour stand-in)."""
    return tuple(float(c) for c in texture.reshape(-1, 3).mean(axis=0))
