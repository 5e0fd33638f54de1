"""Foothold selection on known terrain: keep point feet off step edges.

A foothold is *valid* when

* the ground is level under the foot: within ``flat_radius`` of the foothold
  (8 directions, at the full and half radius) the ground height differs from
  the height at the foothold by at most ``level_tolerance``;
* the leg clears the ground at touchdown: with the hip where the reference
  puts it at touchdown, the leg is solved as two links (``thigh_length``,
  ``calf_length``) in the vertical plane along the heading, knee pointing
  backwards (Aliengo, most quadrupeds); the foothold must be within reach and
  ground higher than the foot's must stay ``leg_clearance`` below the calf
  and the thigh (the foot's own level ``LINK_MARGIN`` below them). This keeps a foot that steps down off a ledge far enough from the
  ledge for its shin not to touch the edge (the further the foot reaches
  ahead of its hip, the flatter the shin, the further it must be).

An invalid nominal foothold is moved along the heading (then sideways) to the
nearest valid point at most ``max_shift`` away, preferring the shift chosen at
the previous planner call for the same touchdown, so the foothold does not jump
from one side of an edge to the other as the nominal point slides across it.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from layered_locomotion.terrain import TerrainHeight

LEG_HALF_WIDTH = 0.02
"""Half width [m] of a leg's links plus a margin, for the ground tests beside them."""

LINK_MARGIN = 0.01
"""Least height [m] of a leg's links above the level the foot stands on."""

SURE_MARGIN = 1e-9
"""Extra margin [m] of the one-level shortcut's reach and height tests, so
that rounding never makes it accept what the sampled test rejects."""

EDGE_MARGIN = 1e-6
"""Distance [m] from a box's edge within which :meth:`GroundHeights.uniform` counts it as in a rectangle."""

_DIRECTIONS = np.array([[math.cos(a), math.sin(a)] for a in np.linspace(0.0, 2 * math.pi, 8, endpoint=False)])
_RING = np.concatenate([_DIRECTIONS, 0.5 * _DIRECTIONS])  # level test: 8 directions, full and half radius
_CALF_SAMPLES = np.linspace(0.15, 1.0, 10)  # from just above the foot (which touches) to the knee
_THIGH_SAMPLES = np.linspace(0.0, 1.0, 10)
_CHUNK = 8  # candidate footholds tested per vectorised call

BOX_LOOP_POINTS = 100
"""From this many points :class:`GroundHeights` tests them box by box (quicker
for many points), below it against every box at once (quicker for a few)."""


@functools.lru_cache(maxsize=32)
def _spaced(stop: float, count: int) -> np.ndarray:
    """``np.linspace(0.0, stop, count)``, read only, kept: a swing's path
    test asks for the same few at every call."""
    values = np.linspace(0.0, stop, count)
    values.setflags(write=False)
    return values


class GroundHeights:
    """Vectorised :class:`TerrainHeight`: heights at many points at once
    (level boxes with numpy; a terrain with pitched boxes point by point)."""

    def __init__(self, terrain: TerrainHeight) -> None:
        self.terrain = terrain
        boxes = terrain.boxes
        self.level_only = all(pitch == 0.0 for _, _, pitch in boxes)
        if boxes and self.level_only:
            lower = np.array([c[:2] - h[:2] for c, h, _ in boxes])
            upper = np.array([c[:2] + h[:2] for c, h, _ in boxes])
            self.top = np.array([c[2] + h[2] for c, h, _ in boxes])
            self._centre, self._half = 0.5 * (lower + upper), 0.5 * (upper - lower)
            self._lower, self._upper = lower, upper
            self._boxes_as_floats = [
                (float(c[0]), float(c[1]), float(h[0]), float(h[1]), float(t))
                for c, h, t in zip(self._centre, self._half, self.top)
            ]
        # The same boxes as Python floats, for one point at a time.
        self._level_boxes = [
            (float(c[0]), float(c[1]), float(h[0]), float(h[1]), float(c[2] + h[2])) for c, h, _ in boxes
        ]
        self._rectangles = [
            (float(c[0] - h[0]), float(c[1] - h[1]), float(c[0] + h[0]), float(c[1] + h[1])) for c, h, _ in boxes
        ]

    def at(self, x: float, y: float) -> float:
        """The ground height [m] at one point: :class:`TerrainHeight`'s, on Python floats."""
        if not self.level_only:
            return self.terrain(x, y)
        height = 0.0
        for cx, cy, hx, hy, top in self._level_boxes:
            if abs(x - cx) <= hx and abs(y - cy) <= hy and top > height:  # max(height, top)
                height = top
        return height

    def uniform(self, lower: np.ndarray, upper: np.ndarray) -> bool:
        """The ground is one level on the rectangle [lower, upper] (x, y) [m]:
        no box's edge is in it or within ``EDGE_MARGIN`` of it (each box
        contains it or misses it). ``False`` when unknown (pitched boxes)."""
        return self.uniform_on(float(lower[0]), float(lower[1]), float(upper[0]), float(upper[1]))

    def uniform_on(self, x0: float, y0: float, x1: float, y1: float) -> bool:
        """:meth:`uniform` on the rectangle [x0, x1] × [y0, y1] [m] given as floats."""
        if not self.terrain.boxes:
            return True
        if not self.level_only:
            return False
        x0, y0, x1, y1 = x0 - EDGE_MARGIN, y0 - EDGE_MARGIN, x1 + EDGE_MARGIN, y1 + EDGE_MARGIN
        for bx0, by0, bx1, by1 in self._rectangles:
            misses = x1 < bx0 or x0 > bx1 or y1 < by0 or y0 > by1
            if not misses and not (bx0 < x0 and x1 < bx1 and by0 < y0 and y1 < by1):
                return False
        return True

    def __call__(self, x, y) -> np.ndarray:
        x, y = np.asarray(x, float), np.asarray(y, float)
        if not self.terrain.boxes:
            return np.zeros(np.broadcast(x, y).shape)
        if not self.level_only:
            return np.vectorize(lambda a, b: self.terrain(float(a), float(b)))(x, y)
        if np.broadcast(x, y).size < BOX_LOOP_POINTS:
            px, py = x[..., None], y[..., None]
            inside = (np.abs(px - self._centre[:, 0]) <= self._half[:, 0]) & (np.abs(py - self._centre[:, 1]) <= self._half[:, 1])
            return np.maximum.reduce(np.where(inside, self.top, 0.0), axis=-1, initial=0.0)  # np.max, without its wrapper
        # Many points: box by box (numpy's reduction over a short last axis
        # is slow); the same comparisons and the same maximum.
        x, y = np.broadcast_arrays(x, y)
        height = None
        for centre_x, centre_y, half_x, half_y, top in self._boxes_as_floats:
            inside = np.abs(x - centre_x) <= half_x
            inside &= np.abs(y - centre_y) <= half_y
            level = np.where(inside, top, 0.0)
            height = level if height is None else np.maximum(height, level, out=height)
        return np.maximum(height, 0.0, out=height)


@dataclass(frozen=True)
class FootholdDecision:
    """What :meth:`FootholdSelector.select` decided for one placement, and
    the inputs it decided from.

    Attributes:
        nominal: the heuristic's foothold (x, y) [m].
        hip: the hip at touchdown [m], (3,) or (k, 3) (``None``: no leg test).
        heading: [rad]. foot_height: [m]. level: the latched ground height [m] or ``None``.
        choice: the chosen foothold (x, y) [m]; ``None`` with ``fixed``.
        fixed: a foothold [m] kept whatever the nominal point (the last choice
            of a swing with no valid point on its level), or ``None``.
    """

    nominal: np.ndarray
    hip: np.ndarray | None
    heading: float
    foot_height: float
    level: float | None
    choice: np.ndarray | None
    fixed: np.ndarray | None

    def __post_init__(self) -> None:
        # The inputs as Python floats, and the shift, for the checks at every
        # planner call (quicker than numpy for a few numbers; the same values).
        object.__setattr__(self, "_nominal", tuple(self.nominal.tolist()))
        object.__setattr__(self, "_hip", None if self.hip is None else tuple(self.hip.ravel().tolist()))
        shift = None if self.choice is None else tuple((self.choice - self.nominal).tolist())
        object.__setattr__(self, "_shift", shift)
        object.__setattr__(self, "_choice", None if self.choice is None else tuple(self.choice.tolist()))
        object.__setattr__(self, "_fixed", None if self.fixed is None else tuple(self.fixed.tolist()))

    def holds_for(
        self,
        nominal: np.ndarray,
        hip: np.ndarray | None,
        heading: float,
        *,
        foot_height: float,
        level: float | None,
        tolerance: float,
    ) -> bool:
        """The decision stands for these inputs: the same foot height and
        latched level, the nominal point and the hip within ``tolerance`` [m]
        (largest coordinate difference), the heading within ``tolerance``
        [rad] (what moves a point 1 m away by ``tolerance`` [m])."""
        x, y = np.asarray(nominal, float)[:2].tolist()
        return self.holds_at(x, y, hip, heading, foot_height=foot_height, level=level, tolerance=tolerance)

    def holds_at(
        self,
        x: float,
        y: float,
        hip: np.ndarray | None,
        heading: float,
        *,
        foot_height: float,
        level: float | None,
        tolerance: float,
    ) -> bool:
        """:meth:`holds_for` with the nominal point as two floats (x, y) [m]
        (``hip`` may be flat floats: (x, y, z) of one hip, or of several in a row)."""
        if foot_height != self.foot_height or level != self.level or (hip is None) != (self.hip is None):
            return False
        nominal_x, nominal_y = self._nominal
        if abs(heading - self.heading) > tolerance or abs(x - nominal_x) > tolerance or abs(y - nominal_y) > tolerance:
            return False
        if hip is None:
            return True
        if not isinstance(hip, tuple):
            hip = np.asarray(hip, float)
            if hip.shape != self.hip.shape:
                return False
            hip = hip.ravel().tolist()
        kept = self._hip
        if len(hip) != len(kept):
            return False
        if len(hip) == 3:  # one hip, the usual case: unrolled
            return abs(hip[0] - kept[0]) <= tolerance and abs(hip[1] - kept[1]) <= tolerance and abs(hip[2] - kept[2]) <= tolerance
        return all(abs(a - b) <= tolerance for a, b in zip(hip, kept))

    def foothold(self, nominal: np.ndarray) -> np.ndarray:
        """The foothold (x, y) [m] for the nominal point ``nominal``: the
        decided one for the same nominal point, else ``nominal`` plus the shift."""
        x, y = np.asarray(nominal, float)[:2].tolist()
        return np.array(self.foothold_at(x, y))

    def foothold_at(self, x: float, y: float) -> tuple[float, float]:
        """:meth:`foothold` for the nominal point (x, y) [m], as two floats."""
        if self.fixed is not None:
            return self._fixed
        if (x, y) == self._nominal:
            return self._choice
        return x + self._shift[0], y + self._shift[1]


class FootholdSelector:
    """See the module docstring.

    Args:
        terrain: ground heights known to the planner.
        flat_radius, level_tolerance, thigh_length, calf_length, leg_clearance,
        max_shift, max_side_shift, step: [m] (a zero leg length disables the
            leg test, ``max_shift = 0`` the adjustment; ``max_side_shift``
            ``None``: ``flat_radius``).
        reuse_tolerance: a placement's decision is reused while its nominal
            point and hip are within this [m] of those it was made with, and
            its heading within this [rad] (0: only for the same inputs).
    """

    def __init__(
        self,
        terrain: TerrainHeight,
        *,
        flat_radius: float,
        level_tolerance: float,
        thigh_length: float,
        calf_length: float,
        leg_clearance: float,
        max_shift: float,
        max_side_shift: float | None = None,
        step: float = 0.01,
        reuse_tolerance: float = 0.0,
    ) -> None:
        self.terrain = terrain
        self.heights = GroundHeights(terrain)
        self.flat_radius, self.level_tolerance = flat_radius, level_tolerance
        self._ring = _RING * flat_radius  # the level test's points around a foothold [m]
        self.thigh_length, self.calf_length, self.leg_clearance = thigh_length, calf_length, leg_clearance
        self.max_shift, self.step = max_shift, step
        self.enabled = bool(terrain.boxes) and max_shift > 0
        self.reuse_tolerance = reuse_tolerance
        self._levels: dict[tuple[str, int], float] = {}
        self._choices: dict[tuple[str, int], tuple[float, float]] = {}
        self._decisions: dict[tuple[str, int], FootholdDecision] = {}
        self._earliest = math.inf  # the earliest touchdown key kept (or less): forget_before has nothing before it
        self.decisions_made = 0
        """Searches run by :meth:`select` (the others reused a decision)."""
        def offsets(largest: float) -> np.ndarray:  # ±step, ±2 step, ... up to largest, nearest first
            steps = np.arange(self.step, largest + 1e-9, self.step)
            return np.ravel(np.column_stack([steps, -steps]))[:, None]

        self._offsets = offsets(max_shift)
        self._side_offsets = offsets(min(max_shift, flat_radius if max_side_shift is None else max_side_shift))

    def level(self, xy: np.ndarray) -> bool:
        """The ground is level within ``flat_radius`` of ``xy``."""
        x, y = float(xy[0]), float(xy[1])
        ring = _RING * self.flat_radius
        heights = self.heights(x + ring[:, 0], y + ring[:, 1])
        return bool(np.all(np.abs(heights - self.terrain(x, y)) <= self.level_tolerance))

    def knee(self, foot: np.ndarray, hip: np.ndarray, heading: float) -> np.ndarray | None:
        """Knee position [m] of a leg from ``hip`` to ``foot`` in the vertical
        plane along ``heading`` through the foot, knee backwards; ``None`` when
        out of reach. Lengths 0 disable the test (returns the foot)."""
        calf, thigh = self.calf_length, self.thigh_length
        if calf <= 0 or thigh <= 0:
            return np.asarray(foot, float)
        forward = np.array([math.cos(heading), math.sin(heading)])
        du = float((np.asarray(hip[:2]) - np.asarray(foot[:2])) @ forward)
        dw = float(hip[2] - foot[2])
        length = math.hypot(du, dw)
        if length >= calf + thigh or length <= abs(calf - thigh) or length == 0.0:
            return None
        eu, ew = du / length, dw / length
        along = (calf**2 - thigh**2 + length**2) / (2 * length)
        off = math.sqrt(max(calf**2 - along**2, 0.0))
        ku, kw = along * eu - off * ew, along * ew + off * eu  # rotated +90°: behind the foot-hip line
        return np.array([foot[0] + ku * forward[0], foot[1] + ku * forward[1], foot[2] + kw])

    def leg_clear(self, foot: np.ndarray, hip: np.ndarray, heading: float) -> bool:
        """The two-link leg reaches ``foot`` (the contact point) from ``hip``
        with its calf and thigh clear of the ground (see :meth:`valid_many`)."""
        foot = np.asarray(foot, float)
        ground = np.array([self.terrain(float(foot[0]), float(foot[1]))])
        return bool(self._legs_clear(foot[None], ground, np.asarray(hip, float), heading)[0])

    def _leg_points(
        self, feet: np.ndarray, hip: np.ndarray, heading: float, *, rows: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """(n,) within reach, and (n, samples, 3) points along the calf and the
        thigh of each two-link leg from ``hip`` (3,) or (n, 3) to ``feet`` (n, 3), knee backwards;
        with ``rows`` (indices into the n legs) those legs' only, as computed among all n."""
        calf, thigh = self.calf_length, self.thigh_length
        forward = np.array([math.cos(heading), math.sin(heading)])
        # numpy's product rounds each leg's number by the batch it is in, so
        # it is taken over all n legs; the rest is elementwise.
        du = (hip[..., :2] - feet[:, :2]) @ forward
        if rows is not None:
            du, feet = du[rows], feet[rows]
            hip = hip[rows] if hip.ndim == 2 else hip
        dw = hip[..., 2] - feet[:, 2]
        length = np.hypot(du, dw)
        reach = (length < calf + thigh) & (length > abs(calf - thigh))
        length = np.where(reach, length, 1.0)
        eu, ew = du / length, dw / length
        along = (calf**2 - thigh**2 + length**2) / (2 * length)
        off = np.sqrt(np.maximum(calf**2 - along**2, 0.0))
        ku, kw = along * eu - off * ew, along * ew + off * eu  # rotated +90°: behind the foot-hip line
        knees = np.empty((len(ku), 3))  # filled column by column: np.column_stack's values, without its wrapper
        knees[:, 0] = feet[:, 0] + ku * forward[0]
        knees[:, 1] = feet[:, 1] + ku * forward[1]
        knees[:, 2] = feet[:, 2] + kw
        points = np.concatenate(
            [
                feet[:, None] + _CALF_SAMPLES[None, :, None] * (knees - feet)[:, None],
                knees[:, None] + _THIGH_SAMPLES[None, :, None] * (hip - knees)[:, None],
            ],
            axis=1,
        )
        return reach, points

    def _legs_clear(
        self, feet: np.ndarray, ground: np.ndarray, hip: np.ndarray, heading: float, *, rows: np.ndarray | None = None
    ) -> np.ndarray:
        """(n,) booleans: each leg from ``hip`` (3,) or (n, 3) to ``feet`` (n, 3) (standing on
        ``ground`` (n,)) is within reach, and its calf and thigh (and their
        sides) stay ``leg_clearance`` above ground higher than the foot's, and
        ``LINK_MARGIN`` above the foot's own level (the calf ends at the foot);
        with ``rows`` (indices into the n legs) those legs' booleans only,
        the same as among all n (:meth:`_leg_points`)."""
        if self.calf_length <= 0 or self.thigh_length <= 0:
            return np.ones(len(feet) if rows is None else len(rows), bool)
        reach, points = self._leg_points(feet, hip, heading, rows=rows)  # (n, samples, 3)
        if rows is not None:
            ground = ground[rows]
        forward = np.array([math.cos(heading), math.sin(heading)])
        side = LEG_HALF_WIDTH * np.array([-forward[1], forward[0]])
        offsets = np.array([[0.0, 0.0], side, -side])
        heights = self.heights(points[..., 0, None] + offsets[:, 0], points[..., 1, None] + offsets[:, 1])
        higher = heights > ground[:, None, None] + self.level_tolerance
        margin = np.where(higher, self.leg_clearance, LINK_MARGIN)
        clear = np.logical_and.reduce(heights + margin <= points[..., 2, None], axis=(1, 2))
        return reach & clear

    def _valid_on_one_level(
        self, xy: np.ndarray, *, foot_height: float, hip: np.ndarray | None, heading: float, level: float | None
    ) -> bool:
        """``True`` when the foothold ``xy`` passes :meth:`valid_many` (and is
        on ``level``, if given) because the ground is one level everywhere the
        tests look (:meth:`GroundHeights.uniform` on a rectangle holding the
        level test's ring and the legs' links with their sides), and every leg
        is within reach and above it by ``SURE_MARGIN`` more than the test
        asks; ``False`` when that does not settle it. On Python floats."""
        x, y = float(xy[0]), float(xy[1])
        ground = self.heights.at(x, y)
        if level is not None and not abs(ground - level) <= self.level_tolerance:
            return False
        r = self.flat_radius
        x0, y0, x1, y1 = x - r, y - r, x + r, y + r
        calf, thigh = self.calf_length, self.thigh_length
        if hip is not None and calf > 0 and thigh > 0:
            c, s = math.cos(heading), math.sin(heading)
            foot_z, lowest = ground + foot_height, ground + LINK_MARGIN + SURE_MARGIN
            w = LEG_HALF_WIDTH
            for hx, hy, hz in np.atleast_2d(hip).tolist():
                du, dw = (hx - x) * c + (hy - y) * s, hz - foot_z
                length = math.hypot(du, dw)
                if not abs(calf - thigh) + SURE_MARGIN < length < calf + thigh - SURE_MARGIN:
                    return False
                eu, ew = du / length, dw / length
                along = (calf * calf - thigh * thigh + length * length) / (2 * length)
                off = math.sqrt(max(calf * calf - along * along, 0.0))
                ku, kw = along * eu - off * ew, along * ew + off * eu  # behind the foot-hip line
                kx, ky, kz = x + ku * c, y + ku * s, foot_z + kw
                # The links' heights are linear along them: lowest at their sampled ends.
                if min(foot_z + _CALF_SAMPLES[0] * kw, kz, hz) < lowest:
                    return False
                x0, x1 = min(x0, kx - w, hx - w, x - w), max(x1, kx + w, hx + w, x + w)
                y0, y1 = min(y0, ky - w, hy - w, y - w), max(y1, ky + w, hy + w, y + w)
        return self.heights.uniform_on(x0, y0, x1, y1)

    def valid(self, foot: np.ndarray, hip: np.ndarray | None, heading: float) -> bool:
        """``foot`` (x, y, z of the contact point) is a good foothold for a leg whose hip is at ``hip`` (3,)."""
        if not self.level(foot):
            return False
        return hip is None or self.leg_clear(foot, hip, heading)

    def valid_many(self, xy: np.ndarray, *, foot_height: float, hip: np.ndarray | None, heading: float) -> np.ndarray:
        """:meth:`valid` for the footholds at ``xy`` (n, 2), contact points at
        ``foot_height`` above the ground: (n,) booleans, vectorised; ``hip``
        (k, 3): the leg clear from each of k hip positions."""
        xy = np.atleast_2d(np.asarray(xy, float))
        ground = self.heights(xy[:, 0], xy[:, 1])
        ok = self._level_around(xy, ground)
        if hip is None:
            return ok
        return ok & self._legs_clear_at(xy, ground, foot_height=foot_height, hip=hip, heading=heading)

    def _level_around(self, xy: np.ndarray, ground: np.ndarray) -> np.ndarray:
        """(n,) booleans: the ground within ``flat_radius`` of each of ``xy``
        (n, 2) is within ``level_tolerance`` of ``ground`` (n,) there."""
        ring = self._ring
        around = self.heights(xy[:, 0, None] + ring[:, 0], xy[:, 1, None] + ring[:, 1])
        return np.logical_and.reduce(np.abs(around - ground[:, None]) <= self.level_tolerance, axis=1)

    def _legs_clear_at(
        self,
        xy: np.ndarray,
        ground: np.ndarray,
        *,
        foot_height: float,
        hip: np.ndarray,
        heading: float,
        rows: np.ndarray | None = None,
    ) -> np.ndarray:
        """(n,) booleans: :meth:`_legs_clear` for feet at ``xy`` (n, 2),
        ``foot_height`` above ``ground`` (n,), from ``hip`` (3,), or from each
        of (k, 3); with ``rows`` (indices into the n feet) those feet's only,
        the same as among all n."""
        feet = np.empty((len(xy), 3))  # np.column_stack([xy, ground + foot_height]), without its wrapper
        feet[:, :2] = xy
        feet[:, 2] = ground + foot_height
        hips = np.asarray(hip, float)
        if hips.ndim == 1:
            return self._legs_clear(feet, ground, hips, heading, rows=rows)
        # Every hip position given, each with every foothold: one (n k) batch.
        count = len(hips)
        legs = None if rows is None else (np.asarray(rows)[:, None] * count + np.arange(count)).ravel()
        clear = self._legs_clear(
            np.repeat(feet, count, axis=0), np.repeat(ground, count), np.tile(hips, (len(xy), 1)), heading, rows=legs
        )
        return np.all(clear.reshape(-1, count), axis=1)

    def select(
        self,
        name: str,
        touchdown: float,
        nominal: np.ndarray,
        heading: float,
        *,
        foot_height: float,
        hip: np.ndarray | None = None,
        latch: bool = False,
    ) -> np.ndarray:
        """The foothold (x, y) [m] for ``name``'s stance starting at ``touchdown``:
        ``nominal`` if valid, else the valid point nearest to it along the
        heading (at most ``max_shift``), then sideways (``max_side_shift``); if none (and
        ``hip`` gives several), the same with the leg test from the first hip only; if
        none, the nearest point on level ground (the leg test dropped); else ``nominal``.

        With ``latch`` (the foot is swinging towards this foothold) the first
        choice's ground height is remembered and later calls for the same
        touchdown keep the foothold on that level while a valid point exists
        there (if none is valid there, the last choice stays): the target of a
        swing never flips to the other side of an edge.

        The decision is kept for the placement (``name``, ``touchdown``) and
        reused while its inputs stay within ``reuse_tolerance`` of those it
        was made with (:class:`FootholdDecision`): the foothold is then
        ``nominal`` plus the decided shift, following the nominal point.

        Args:
            nominal: the heuristic's foothold (x, y used) [m].
            heading: the body's heading at the foothold [rad].
            foot_height: the contact point's height above the ground [m].
            hip: the hip's position at touchdown [m], (3,), or positions it
                may take, (k, 3), the expected one first: the leg must be clear
                from each, or if no point is, from the first (``None``: no leg test).
        """
        nominal = np.asarray(nominal, float)[:2]
        if not self.enabled:
            return nominal
        x, y = nominal.tolist()
        return np.array(self.select_at(name, touchdown, x, y, heading, foot_height=foot_height, hip=hip, latch=latch))

    def select_at(
        self,
        name: str,
        touchdown: float,
        x: float,
        y: float,
        heading: float,
        *,
        foot_height: float,
        hip: np.ndarray | tuple[float, ...] | None = None,
        latch: bool = False,
    ) -> tuple[float, float]:
        """:meth:`select` for the nominal point (x, y) [m] as two floats, the
        foothold as two floats (the nominal point when not :attr:`enabled`);
        ``hip`` may also be flat floats, (x, y, z) of one hip (a (3,) array
        for the search) or of several ((k, 3))."""
        if not self.enabled:
            return x, y
        key = (name, int(round(touchdown * 1e6)))
        level = self._levels.get(key)
        decision = self._decisions.get(key)
        if decision is None or not decision.holds_at(
            x, y, hip, heading, foot_height=foot_height, level=level, tolerance=self.reuse_tolerance
        ):
            if isinstance(hip, tuple):
                hip = np.array(hip) if len(hip) == 3 else np.array(hip).reshape(-1, 3)
            decision = self._decide(key, np.array([x, y]), heading, foot_height=foot_height, hip=hip, level=level)
            self._decisions[key] = decision
            self._earliest = min(self._earliest, key[1])
            self.decisions_made += 1
        choice = decision.foothold_at(x, y)
        if latch:
            if len(self._levels) > 256:
                self._levels.clear()
                self._choices.clear()
            if key not in self._levels:
                self._levels[key] = self.heights.at(*choice)
            self._choices[key] = choice
            self._earliest = min(self._earliest, key[1])
        return choice

    def forget_before(self, time: float) -> None:
        """Drop what is kept for placements touching down before ``time`` [s]."""
        limit = round(time * 1e6)
        if limit <= self._earliest:
            return
        for kept in (self._decisions, self._levels, self._choices):
            for key in [key for key in kept if key[1] < limit]:
                del kept[key]
        self._earliest = min((key[1] for kept in (self._decisions, self._levels, self._choices) for key in kept), default=math.inf)

    def _decide(
        self,
        key: tuple[str, int],
        nominal: np.ndarray,
        heading: float,
        *,
        foot_height: float,
        hip: np.ndarray | None,
        level: float | None,
    ) -> FootholdDecision:
        """The search of :meth:`select` for one placement, as a decision."""
        inputs = {
            "nominal": nominal,
            "hip": None if hip is None else np.array(hip, float),
            "heading": heading,
            "foot_height": foot_height,
            "level": level,
        }

        def first_valid(group: int, leg_hip: np.ndarray | None) -> np.ndarray | None:
            candidates, first = groups[group], starts[group]
            for begin in range(0, len(candidates), _CHUNK):  # nearest first, a few at a time
                chunk = candidates[begin : begin + _CHUNK]
                index = np.flatnonzero(level_ok[first + begin : first + begin + len(chunk)])
                if not index.size:
                    continue
                if leg_hip is not None:
                    # The leg test of the chunk (as valid_many makes it), for its candidates left.
                    clear = self._legs_clear_at(
                        chunk,
                        ground[first + begin : first + begin + len(chunk)],
                        foot_height=foot_height,
                        hip=leg_hip,
                        heading=heading,
                        rows=index,
                    )
                    index = index[clear]
                if index.size:
                    return chunk[index[0]]
            return None

        def search(leg_hip: np.ndarray | None) -> np.ndarray | None:
            for group in range(len(groups)):
                choice = first_valid(group, leg_hip)
                if choice is not None:
                    return choice
            return None

        if self._valid_on_one_level(nominal, foot_height=foot_height, hip=hip, heading=heading, level=level):
            return FootholdDecision(**inputs, choice=nominal, fixed=None)  # what the search finds first
        if self._nominal_valid(nominal, foot_height=foot_height, hip=hip, heading=heading, level=level):
            return FootholdDecision(**inputs, choice=nominal, fixed=None)  # the search's first candidate
        along = np.array([math.cos(heading), math.sin(heading)])
        across = np.array([-along[1], along[0]])
        groups = (nominal[None], nominal + self._offsets * along, nominal + self._side_offsets * across)
        starts = [0, 1, 1 + len(groups[1]), 1 + len(groups[1]) + len(groups[2])]
        # The ground tests of every candidate of every group at once
        # (elementwise: the same results as group by group, chunk by chunk).
        candidates = np.concatenate(groups)
        ground = self.heights(candidates[:, 0], candidates[:, 1])
        level_ok = self._level_around(candidates, ground)
        if level is not None:
            level_ok &= np.abs(ground - level) <= self.level_tolerance
        choice = search(hip)
        if choice is None and hip is not None and np.ndim(hip) == 2 and len(hip) > 1:
            choice = search(np.asarray(hip[0], float))  # none clear from every hip: from the expected one
        if choice is None:
            previous = self._choices.get(key)
            if previous is not None:
                # Nothing valid on the latched level: keep the last choice for
                # this swing rather than switching level mid-swing.
                return FootholdDecision(**inputs, choice=None, fixed=np.array(previous))
            # No foothold the leg reaches cleanly: at least level ground.
            choice = search(None)
        if choice is None:
            choice = nominal
        return FootholdDecision(**inputs, choice=choice, fixed=None)

    def _nominal_valid(
        self, nominal: np.ndarray, *, foot_height: float, hip: np.ndarray | None, heading: float, level: float | None
    ) -> bool:
        """The search's first candidate, ``nominal`` (2,) alone in its group,
        passes its tests (on ``level``, if given), tested as the search tests
        it (its ground, level and leg tests are elementwise; its leg test's
        chunk is itself): most searches end there, and then the other
        candidates need no test."""
        first = nominal[None]
        ground = self.heights(first[:, 0], first[:, 1])
        ok = self._level_around(first, ground)
        if level is not None:
            ok &= np.abs(ground - level) <= self.level_tolerance
        if not ok[0]:
            return False
        if hip is None:
            return True
        rows = np.zeros(1, dtype=np.intp)
        return bool(self._legs_clear_at(first, ground, foot_height=foot_height, hip=hip, heading=heading, rows=rows)[0])

    def path_height(
        self, start: np.ndarray, end: np.ndarray, heading: float, *, behind: float = 0.0, samples: int = 16
    ) -> tuple[float, float]:
        """Highest and lowest ground [m] under a swing: on the straight segment
        between two points (x, y used) and on the same segment moved back along
        ``heading`` by up to ``behind`` [m] (where the shin of a leg with its
        knee backwards passes), widened by the leg's half width."""
        back_x, back_y = -math.cos(heading), -math.sin(heading)
        side_x, side_y = LEG_HALF_WIDTH * back_y, LEG_HALF_WIDTH * -back_x
        # Ground of one level under the whole grid (a rectangle holding it):
        # every sample has the height at the start.
        (start_x, start_y), (end_x, end_y) = np.asarray(start, float)[:2].tolist(), np.asarray(end, float)[:2].tolist()
        reach = max(behind, 0.0)
        shift_x, shift_y = reach * back_x, reach * back_y
        width_x, width_y = abs(side_x), abs(side_y)
        if self.heights.uniform_on(
            min(start_x, end_x) + min(shift_x, 0.0) - width_x,
            min(start_y, end_y) + min(shift_y, 0.0) - width_y,
            max(start_x, end_x) + max(shift_x, 0.0) + width_x,
            max(start_y, end_y) + max(shift_y, 0.0) + width_y,
        ):
            level = self.heights.at(start_x, start_y)
            return level, level
        back, side = np.array([back_x, back_y]), np.array([side_x, side_y])
        s = _spaced(1.0, samples)
        xs = start[0] + s * (end[0] - start[0])
        ys = start[1] + s * (end[1] - start[1])
        shifts = _spaced(behind, 5) if behind > 0 else np.zeros(1)
        offsets = np.array([[0.0, 0.0], side, -side])
        # (samples, shifts, offsets) grid of points
        gx = xs[:, None, None] + shifts[None, :, None] * back[0] + offsets[None, None, :, 0]
        gy = ys[:, None, None] + shifts[None, :, None] * back[1] + offsets[None, None, :, 1]
        heights = self.heights(gx, gy)
        return float(heights.max()), float(heights.min())
