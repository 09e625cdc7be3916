"""The grid of a ``heightmap`` terrain: read from a ``.npy``, a greyscale ``.png`` or inline rows; checked.

Row = z, column = x, spanning the terrain square; 2..1024 a side, square,
every value finite.  A bad grid is one :class:`UserError` naming the key
(and the cell).
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from arakne.game.errors import UserError

MIN_SIDE = 2
MAX_SIDE = 1024


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, (bool, np.bool_))


def check_grid(value: Any, file: str | None, path: str) -> np.ndarray:
    """``value`` (a 2-D numpy array or a list of rows) as a checked (R, R) float64 grid.

    Raises
    ------
    UserError
        Naming ``path`` (and ``path[i][j]`` for a bad cell): not 2-D, ragged,
        not square, a side outside 2..1024, a value that is not a finite number.
    """
    if isinstance(value, np.ndarray):
        if value.ndim != 2:
            raise UserError(file, path, "a heightmap is a 2-D grid (rows of numbers)",
                            got=f"an array of shape {value.shape}")
        if not (np.issubdtype(value.dtype, np.number) and not np.issubdtype(value.dtype, np.complexfloating)) \
                or value.dtype == np.bool_:
            raise UserError(file, path, "a heightmap holds numbers", got=f"an array of {value.dtype}")
        arr = np.array(value, dtype=np.float64)
    elif isinstance(value, (list, tuple)):
        if not value or not all(isinstance(row, (list, tuple)) for row in value):
            bad = next((i for i, row in enumerate(value) if not isinstance(row, (list, tuple))), None)
            where = path if bad is None else f"{path}[{bad}]"
            raise UserError(file, where, "a heightmap is a list of rows, each a list of numbers",
                            got=value if bad is None else value[bad])
        width = len(value[0])
        for i, row in enumerate(value):
            if len(row) != width:
                raise UserError(file, f"{path}[{i}]", f"ragged grid: this row has {len(row)} values, "
                                f"row 0 has {width}")
            for j, v in enumerate(row):
                if not _is_number(v) or not math.isfinite(float(v)):
                    raise UserError(file, f"{path}[{i}][{j}]", "must be a finite number", got=v)
        arr = np.array(value, dtype=np.float64).reshape(len(value), width)
    else:
        raise UserError(file, path, "a heightmap is a .npy or .png path, a list of rows or a 2-D array",
                        got=value)
    rows, cols = arr.shape
    if rows != cols:
        raise UserError(file, path, f"a heightmap is square (it spans the terrain square), got {rows} rows "
                        f"of {cols}")
    if not MIN_SIDE <= rows <= MAX_SIDE:
        raise UserError(file, path, f"a heightmap has {MIN_SIDE}..{MAX_SIDE} values a side", got=rows)
    bad = np.argwhere(~np.isfinite(arr))
    if len(bad):
        i, j = map(int, bad[0])
        raise UserError(file, f"{path}[{i}][{j}]", "must be a finite number", got=float(arr[i, j]))
    return np.ascontiguousarray(arr)


def _png(p: Path, file: str | None, path: str) -> np.ndarray:
    from PIL import Image, UnidentifiedImageError

    try:
        with Image.open(p) as im:
            mode = im.mode
            if mode == "L":
                top = 255.0
            elif mode in ("I;16", "I;16B", "I;16L", "I"):
                top = 65535.0
            else:
                raise UserError(file, path, "a heightmap .png is 8- or 16-bit greyscale", got=f"mode {mode}")
            arr = np.asarray(im, dtype=np.float64)
    except (OSError, UnidentifiedImageError, ValueError) as err:
        raise UserError(file, path, f"cannot read the .png: {err}", got=str(p)) from None
    return arr / top


def load_heights(value: Any, scale: float, file: str | None, path: str) -> np.ndarray:
    """The grid a level's ``heights`` stands for.

    A string is a ``.npy`` file (heights in metres) or an 8/16-bit greyscale
    ``.png`` (0..1, times ``scale``), relative to the level file's folder
    (the current folder for a level built in code).
    """
    if isinstance(value, (str, os.PathLike)):
        p = Path(value)
        if not p.is_absolute() and file and Path(file).parent != Path(""):
            p = Path(file).parent / p
        if not p.is_file():
            raise UserError(file, path, "no such file", got=str(value))
        suffix = p.suffix.lower()
        if suffix == ".npy":
            try:
                arr = np.load(p, allow_pickle=False)
            except (OSError, ValueError) as err:
                raise UserError(file, path, f"cannot read the .npy: {err}", got=str(value)) from None
        elif suffix == ".png":
            arr = _png(p, file, path) * float(scale)
        else:
            raise UserError(file, path, "a heightmap file is a .npy or a .png", got=str(value))
        return check_grid(arr, file, path)
    return check_grid(value, file, path)
