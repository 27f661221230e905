"""Planar calibration targets: their geometry, corners and triangle meshes (numpy).

Two targets, both printed on a white plate:

- :class:`Checkerboard`: ``rows x cols`` squares of side ``square`` (world
  units), alternately black and white, with a white ``margin`` around them;
  its measured points are the ``(rows - 1) x (cols - 1)`` inner corners, as
  ``cv2.findChessboardCorners`` and Kalibr's ``checkerboard`` target count
  them.
- :class:`SquareGrid`: ``rows x cols`` black squares of side ``square``
  separated by white gaps ``gap`` (the layout of Kalibr's ``aprilgrid`` without
  the tags), with a white ``margin``; its measured points are the four
  corners of every square.  (Tags are not drawn: there is no tag family, so a
  detector must identify the squares by their layout.)

Target frame
------------
Right-handed, in world units: ``x`` along the columns, ``y`` along the rows,
``z`` into the plate; the printed side faces ``-z`` (the camera looks at the
target along ``+z``, as OpenCV's calibration pictures it).  The origin is the
first measured point: the checkerboard's inner corner between squares
``(0, 0)`` and ``(1, 1)``, the grid's first square's first corner.  Square
``(r, c)`` (row ``r`` along ``y``, column ``c`` along ``x``) of the
checkerboard is black when ``r + c`` is even, so square ``(0, 0)`` is black.

Corner ids
----------
*Checkerboard*: inner corner ``(i, j)`` (``i`` along ``y``, ``j`` along
``x``) is id ``i * (cols - 1) + j`` at ``(j s, i s, 0)``: OpenCV's object
points in row-major order, ``patternSize = (cols - 1, rows - 1)``; Kalibr's
``targetCols = cols - 1``, ``targetRows = rows - 1`` with the same ids (Kalibr
puts corner ``(r, c)`` at ``(r s, c s, 0)``: its target frame has ``x`` and
``y`` swapped, a reflection in the plane, which a planar target's pose
absorbs).
*Square grid*: the corners form a ``(2 rows) x (2 cols)`` grid of points;
point ``(i, j)`` is id ``i * (2 cols) + j`` at ``(X_j, Y_i, 0)`` with ``X_j =
(j // 2) (square + gap) + (j % 2) square`` (and ``Y_i`` likewise).

The mesh
--------
:meth:`Checkerboard.mesh` tiles the plate with the rectilinear grid of every
edge (square edges and the margin's), each cell two triangles wound so that
their normal is ``-z`` (Mitsuba's one-sided BSDFs face it): black cells and
white cells in two face lists over one vertex array.  The cells share their
vertices, so the edges are exact: every inner corner is a vertex, and a
renderer draws the edges where the geometry puts them, at any resolution.

Examples
--------
>>> b = Checkerboard(rows=4, cols=5, square=0.5)
>>> b.pattern_size, b.corners().shape
((4, 3), (12, 3))
>>> b.corners()[[0, 1, 4]].tolist()
[[0.0, 0.0, 0.0], [0.5, 0.0, 0.0], [0.0, 0.5, 0.0]]
>>> V, black, white = b.mesh()
>>> len(black), len(white)          # two triangles a cell: 10 black; 10 white and 22 of margin
(20, 64)
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from numbers import Integral

import numpy as np

from ..errors import UsageError

__all__ = ["Checkerboard", "SquareGrid", "TARGET_KINDS", "make_target"]


def _count(name, value, lo):
    if isinstance(value, bool) or not isinstance(value, (Integral, np.integer)) or value < lo:
        raise UsageError(f"{name}: expected an integer >= {lo}, got {value!r}")
    return int(value)


def _length(name, value, positive=True):
    try:
        v = float(value)
    except (TypeError, ValueError) as e:
        raise UsageError(f"{name}: expected a number, got {value!r}") from e
    if not math.isfinite(v) or (v <= 0.0 if positive else v < 0.0):
        raise UsageError(f"{name}: expected a {'positive' if positive else 'non-negative'} "
                         f"finite number, got {value!r}")
    return v


class _PlateTarget:
    """What both targets share: a plate tiled by a rectilinear grid of cells."""

    kind = ""

    def _check(self, least: int) -> None:
        """Check ``rows``, ``cols`` (at least ``least``), ``square`` and
        ``margin`` (default: one square), in place (a frozen dataclass)."""
        object.__setattr__(self, "rows", _count("rows", self.rows, least))
        object.__setattr__(self, "cols", _count("cols", self.cols, least))
        object.__setattr__(self, "square", _length("square", self.square))
        m = self.square if self.margin is None else _length("margin", self.margin, False)
        object.__setattr__(self, "margin", m)

    def _framed(self, xs, ys):
        """The edges ``xs, ys`` with the margin's added, an all-white colour grid
        of their cells and the index of the first cell inside the margin."""
        m = self.margin
        if m > 0:
            xs = np.r_[xs[0] - m, xs, xs[-1] + m]
            ys = np.r_[ys[0] - m, ys, ys[-1] + m]
        return xs, ys, np.zeros((len(ys) - 1, len(xs) - 1), dtype=bool), int(m > 0)

    def edges(self):
        """``(xs, ys, black)``: the grid's edge coordinates along ``x`` and ``y``
        (ascending, target frame) and the colour of each cell, ``black[r, c]``
        for the cell between ``ys[r], ys[r + 1]`` and ``xs[c], xs[c + 1]``."""
        raise NotImplementedError

    def plate(self) -> np.ndarray:
        """The plate's four corners (target frame, (4, 3)), counter-clockwise in ``x, y``."""
        xs, ys, _ = self.edges()
        return np.array([[xs[0], ys[0], 0.0], [xs[-1], ys[0], 0.0], [xs[-1], ys[-1], 0.0],
                         [xs[0], ys[-1], 0.0]])

    @property
    def centre(self) -> np.ndarray:
        """The plate's centre (target frame)."""
        return self.plate().mean(axis=0)

    @property
    def corner_count(self) -> int:
        return len(self.corners())

    def mesh(self):
        """``(V, black, white)``: vertices (M, 3), target frame, and the black
        and white cells' triangles (K, 3) (vertex indices, normal ``-z``)."""
        xs, ys, black = self.edges()
        nx = len(xs)
        X, Y = np.meshgrid(xs, ys)
        V = np.c_[X.ravel(), Y.ravel(), np.zeros(X.size)]
        r, c = np.nonzero(np.ones_like(black))
        a = r * nx + c
        b, cc, d = a + 1, a + nx + 1, a + nx
        # (a, cc, b), (a, d, cc): the normal (b - a) x (cc - a) reversed, i.e. -z
        tris = np.stack([np.c_[a, cc, b], np.c_[a, d, cc]], axis=1)      # (cells, 2, 3)
        is_black = black[r, c]
        return (V, tris[is_black].reshape(-1, 3).astype(np.int64),
                tris[~is_black].reshape(-1, 3).astype(np.int64))

    def describe(self) -> dict:
        """The target as a JSON-ready dict (kind, sizes, corner layout)."""
        raise NotImplementedError


@dataclass(frozen=True)
class Checkerboard(_PlateTarget):
    """A checkerboard of ``rows x cols`` squares (module notes).

    Parameters
    ----------
    rows, cols : int
        Squares along ``y`` and ``x`` (at least 3 each: 2 x 2 inner corners).
    square : float
        The squares' side, world units.
    margin : float, optional
        The white border around the squares, world units (default: one square).

    Examples
    --------
    >>> Checkerboard(rows=3, cols=4).pattern_size          # inner corners per row, per column
    (3, 2)
    """

    rows: int = 7
    cols: int = 9
    square: float = 0.35
    margin: float | None = None
    kind = "checkerboard"

    def __post_init__(self):
        self._check(3)

    @property
    def pattern_size(self) -> tuple[int, int]:
        """OpenCV's ``patternSize``: inner corners per row and per column,
        ``(cols - 1, rows - 1)``."""
        return (self.cols - 1, self.rows - 1)

    def corners(self) -> np.ndarray:
        """The inner corners (target frame, (N, 3)), by id (module notes)."""
        nj, ni = self.pattern_size
        i, j = np.divmod(np.arange(ni * nj), nj)
        return np.c_[j * self.square, i * self.square, np.zeros(ni * nj)]

    def edges(self):
        s = self.square
        xs, ys, black, k = self._framed((np.arange(self.cols + 1) - 1.0) * s,
                                        (np.arange(self.rows + 1) - 1.0) * s)
        r, c = np.mgrid[0:self.rows, 0:self.cols]
        black[k:k + self.rows, k:k + self.cols] = (r + c) % 2 == 0
        return xs, ys, black

    def describe(self) -> dict:
        return {"kind": self.kind, "rows": self.rows, "cols": self.cols, "square": self.square,
                "margin": self.margin, "pattern_size": list(self.pattern_size),
                "corners": self.corner_count,
                "layout": "squares rows x cols (rows along y, cols along x), square (0, 0) "
                          "black; the measured points are the inner corners, id i * (cols - 1) "
                          "+ j at (j square, i square, 0) in the target frame (x along the "
                          "columns, y along the rows, z into the plate, printed side facing -z)"}


@dataclass(frozen=True)
class SquareGrid(_PlateTarget):
    """A grid of ``rows x cols`` black squares separated by white gaps (module notes).

    Parameters
    ----------
    rows, cols : int
        Squares along ``y`` and ``x`` (at least 1 each).
    square : float
        The squares' side, world units.
    gap : float, optional
        The white space between neighbouring squares, world units (default:
        0.3 squares, Kalibr's aprilgrid default ``tagSpacing``).
    margin : float, optional
        The white border around the grid, world units (default: one square).

    Examples
    --------
    >>> g = SquareGrid(rows=1, cols=2, square=1.0, gap=0.5)
    >>> g.corners()[:4, 0].tolist(), g.corner_count          # x: square, gap, square
    ([0.0, 1.0, 1.5, 2.5], 8)
    """

    rows: int = 5
    cols: int = 6
    square: float = 0.35
    gap: float | None = None
    margin: float | None = None
    kind = "squares"

    def __post_init__(self):
        self._check(1)
        g = 0.3 * self.square if self.gap is None else _length("gap", self.gap)
        object.__setattr__(self, "gap", g)

    def _axis(self, n):
        k = np.arange(2 * n)
        return (k // 2) * (self.square + self.gap) + (k % 2) * self.square

    def corners(self) -> np.ndarray:
        """The squares' corners (target frame, (4 rows cols, 3)), by id (module notes)."""
        X, Y = np.meshgrid(self._axis(self.cols), self._axis(self.rows))
        return np.c_[X.ravel(), Y.ravel(), np.zeros(X.size)]

    def edges(self):
        xs, ys, black, k = self._framed(self._axis(self.cols), self._axis(self.rows))
        # the cells of the squares: every other cell, starting with the first inside the margin
        black[k:k + 2 * self.rows - 1:2, k:k + 2 * self.cols - 1:2] = True
        return xs, ys, black

    def describe(self) -> dict:
        return {"kind": self.kind, "rows": self.rows, "cols": self.cols, "square": self.square,
                "gap": self.gap, "margin": self.margin, "corners": self.corner_count,
                "layout": "rows x cols black squares (rows along y, cols along x); the measured "
                          "points are every square's corners, a (2 rows) x (2 cols) grid of "
                          "points, id i * (2 cols) + j, in the target frame (x along the "
                          "columns, y along the rows, z into the plate, printed side facing -z)"}


#: The target kinds by name (the CLI's ``--target``).
TARGET_KINDS = {"checkerboard": Checkerboard, "squares": SquareGrid}


def make_target(kind: str, **params):
    """A target by kind name (:data:`TARGET_KINDS`) and its parameters;
    ``None`` parameters take their defaults; :class:`~raycga.errors.UsageError`
    (a ``ValueError``) for a bad one.

    >>> make_target("squares", rows=2, cols=3, square=1.0, gap=None).corner_count
    24
    """
    if kind not in TARGET_KINDS:
        raise UsageError(f"target: expected one of {', '.join(TARGET_KINDS)}, got {kind!r}")
    cls = TARGET_KINDS[kind]
    params = {k: v for k, v in params.items() if v is not None}
    unknown = set(params) - set(cls.__dataclass_fields__)
    if unknown:
        raise UsageError(f"target {kind}: takes no {', '.join(sorted(unknown))}")
    return cls(**params)
