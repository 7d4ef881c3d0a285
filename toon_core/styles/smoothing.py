"""Smoothing the diffuse light passes without bleeding across edges.

Path tracing leaves per-pixel noise in the light passes (at 16 samples, mostly
in the indirect light: about 20-40 % in shadows).  The filter here averages the
light over a box of (2r + 1) pixels along rows, then along columns, but only
over pixels *connected* to the centre: a chain of neighbours never broken by

- the edge of the foreground,
- a change of object (``object_id``, else a non-zero object index),
- a depth discontinuity: the step in inverse depth between two neighbours is
  both large relative to the depth and much larger than the steps on either
  side (a plane has equal steps in inverse depth, however steep),
- a crease: neighbouring normals turn by more than ``CREASE_COSINE``,
- optionally, a sharp shadow edge: the light's luminance changes by more than a
  factor ``shadow_ratio`` between neighbours (more than the noise does).

So light never leaks from one object onto another, over a silhouette or around
a crease (nor, when asked, across a sharp shadow edge).  Each pass adds shifted
copies of the light weighted by whether the chain of links holds; a box of
2r + 1 is made of 3-tap boxes at strides 1, 3, 9, ... where it divides, so a
15-pixel box costs 3 pairs of taps.  Never wraps around the image borders.
"""

from __future__ import annotations

import numpy as np

from ..backends import compiled_as
from ..colour import luminance

CREASE_COSINE = np.float32(0.9)
"""Neighbours whose normals' cosine is below this (about 26 degrees) are not smoothed together."""

DEPTH_STEP = np.float32(0.01)
"""A step in inverse depth is a discontinuity only if larger than this fraction of the inverse depth..."""

DEPTH_STEP_RATIO = np.float32(3.0)
"""... and larger than this many times the smaller of the steps on either side."""

SHADOW_RATIO = 6.0
"""With ``shadow_ratio`` set: neighbours whose light differs by more than this factor (two pixels
a side) are on two sides of a shadow edge.  Off by default: a hard decision on a continuous
quantity cuts some rows and columns of a soft shadow edge and not others, which shows as streaks
and notches; the smoothed edge only widens the penumbra a little."""


def connected_neighbours(
    foreground: np.ndarray,
    depth: np.ndarray,
    normal: np.ndarray,
    axis: int,
    *,
    identity: np.ndarray | None = None,
    guide: np.ndarray | None = None,
    shadow_ratio: float = SHADOW_RATIO,
) -> np.ndarray:
    """Whether each pixel and the next one along ``axis`` lie on the same smooth surface.

    Parameters
    ----------
    foreground : (H, W) bool.
    depth : (H, W) planar depth, scene units (finite where ``foreground``).
    normal : (H, W, 3) unit normals.
    axis : 1 pairs (y, x) with (y, x + 1); 0 pairs (y, x) with (y + 1, x).
    identity : (H, W) labels (object id): different labels are never connected.
    guide : (H, W) non-negative light luminance: where the sum of two pixels on
        one side of a pair and the two on the other differ by more than a factor
        ``shadow_ratio``, the pair straddles a shadow edge (sums of two, so that
        one noisy pixel does not cut itself off).

    Returns a flat bool array over the pixels in row-major order, of length
    H * W - s (s = 1 for axis 1, W for axis 0): entry i links pixel i and i + s.
    Links across the end of a row are False.
    """
    guides = _Guides(foreground, depth, normal, identity)
    return guides.links(axis, None if guide is None else _flat(guide), shadow_ratio)


class _Guides:
    """The guides as flat contiguous arrays, made once for both axes."""

    def __init__(self, foreground, depth, normal, identity):
        self.width = foreground.shape[1]
        self.fg = _flat(foreground)
        self.normal = [_flat(normal[..., c]) for c in range(3)]
        self.identity = None if identity is None else _flat(identity)
        self.inverse = np.float32(1) / _flat(depth)  # the background's tests do not matter: no links
        # DEPTH_STEP x the inverse depth, once for both axes: max(a, b) x c == max(a c, b c) exactly
        self.scaled_inverse = self.inverse * DEPTH_STEP

    def _row_ends(self) -> tuple[slice, slice]:
        """The entries j (of the tests of links j + 1 along rows) that would read across a row's
        end: the links at x = 0 (the step before is the previous row's last) and at x = W - 2
        (the step after is the next row's first)."""
        width = self.width
        return slice(width - 1, None, width), slice((width - 3) % width, None, width)

    def spare(self) -> np.ndarray:
        """A float32 scratch array of the image's size (the same one each time)."""
        if not hasattr(self, "_spare"):
            self._spare = np.empty(self.fg.size, np.float32)
        return self._spare

    def links(self, axis: int, guide: np.ndarray | None = None, shadow_ratio: float = SHADOW_RATIO,
              found: "tuple[LineCandidates, tuple[int, int], tuple[int, int]] | None" = None) -> np.ndarray:
        """Flat links along ``axis`` (see :func:`connected_neighbours`); with ``found``
        (collector, (row, column) of these arrays in its picture, their rows it takes), the
        foreground pairs the lines test (:class:`LineCandidates`) go to it."""
        step = 1 if axis == 1 else self.width
        n = self.fg.size - step
        if not hasattr(self, "_work"):  # scratch space for both axes, allocated once
            self._work = [np.empty(self.fg.size, np.float32) for _ in range(3)]
            self._test = np.empty(self.fg.size, bool)
        cosine, term, limit = (w[:n] for w in self._work)
        test = self._test[:n]
        fg = self.fg
        linked = np.logical_and(fg[:-step], fg[step:])
        both = None  # the collector's foreground pairs (those whose first pixel is in its rows)
        if found is not None:
            collector, origin, (low, high) = found
            mine = slice(min(max(low, 0) * self.width, n), min(high * self.width, n))
            both = linked[mine].copy()
            spare = np.empty(both.size, bool)
        first, second, third = self.normal
        np.multiply(first[:-step], first[step:], out=cosine)
        cosine += np.multiply(second[:-step], second[step:], out=term)
        cosine += np.multiply(third[:-step], third[step:], out=term)
        if found is not None and collector.crease_threshold is not None:  # inner lines: the same products
            np.less(cosine[mine], collector.crease_threshold, out=spare)
            spare &= both
            collector._add("creases", axis, spare, mine.start, self.width, origin)
        if self.identity is not None:
            np.equal(self.identity[:-step], self.identity[step:], out=test)
            if found is not None and collector.identity_changes:  # outer lines: the same comparisons
                np.logical_not(test[mine], out=spare)
                spare &= both
                collector._add("changes", axis, spare, mine.start, self.width, origin)
            linked &= test
        linked &= np.greater_equal(cosine, CREASE_COSINE, out=test)
        inverse = self.inverse
        jump = np.subtract(inverse[step:], inverse[:-step], out=cosine)
        np.abs(jump, out=jump)
        if found is not None and collector.depth_threshold is not None:  # outer lines: the same steps
            t = collector.depth_threshold
            ends = slice(mine.start + step, mine.stop + step)
            with np.errstate(invalid="ignore", over="ignore"):  # as outer_line_pairs: t x each inverse depth
                first_scaled = np.multiply(inverse[mine], t, out=limit[mine])
                second_scaled = np.multiply(inverse[ends], t, out=term[mine])
                np.minimum(first_scaled, second_scaled, out=first_scaled)
                np.greater(jump[mine], first_scaled, out=spare)
            spare &= both
            collector._add("steps", axis, spare, mine.start, self.width, origin)
        # a discontinuity: a step in inverse depth larger than DEPTH_STEP of the inverse depth and
        # than DEPTH_STEP_RATIO times the steps just before and after (a plane has them equal)
        scaled = self.scaled_inverse
        np.maximum(scaled[:-step], scaled[step:], out=limit)
        if n > 2 * step:
            around = np.minimum(jump[:-2 * step], jump[2 * step:], out=term[:n - 2 * step])
            around *= DEPTH_STEP_RATIO
            if axis == 1:  # a row's first and last links have no step before / after them (no wrap)
                for ends in self._row_ends():
                    around[ends] = -np.inf
            np.maximum(limit[step:-step], around, out=limit[step:-step])
        linked &= np.less_equal(jump, limit, out=test)
        if guide is not None and jump.size > 2 * step:
            pairs = guide[:-step] + guide[step:]  # pairs[i]: pixels i and i + s
            before, after = pairs[:-2 * step], pairs[2 * step:]  # either side of the link i + s
            low = np.minimum(before, after)
            low *= np.float32(shadow_ratio)
            lit_alike = np.maximum(before, after) <= low
            if axis == 1:  # no pair before a row's first link nor after its last: not tested (no wrap)
                for ends in self._row_ends():
                    lit_alike[ends] = True
            linked[step:-step] &= lit_alike
        if axis == 1:
            linked[self.width - 1::self.width] = False  # no link from a row's end to the next row
        return linked


class LineCandidates:
    """Pairs of foreground neighbours the lines test, collected while :func:`smooth_light` computes
    the same quantities for its links, so that the lines skip their own pass over the picture:

    - ``"creases"``: the normals' cosine is below ``crease_threshold`` (the inner lines'
      candidates: ``inner_line_pairs(..., candidates=...)``);
    - ``"steps"``: the step in inverse depth exceeds ``depth_threshold`` times the smaller
      inverse depth (the outer lines' candidates in relative mode: ``outer_line_pairs(...,
      candidates=...)``);
    - ``"changes"``: the smoothing's identities differ (``identity_changes``; the outer lines'
      object changes when that identity is the object id: ``outer_line_pairs(..., changes=...)``).

    A threshold None (or ``identity_changes`` False) collects nothing of that kind.  shape : (H, W)
    of the picture smoothed.  :meth:`pairs` is None until a smoothing of the whole picture has
    filled the collector.
    """

    KINDS = ("creases", "steps", "changes")

    def __init__(self, shape: tuple[int, int], *, crease_threshold: float | None = None,
                 depth_threshold: float | None = None, identity_changes: bool = False):
        self.shape = shape
        self.crease_threshold = None if crease_threshold is None else np.float32(crease_threshold)
        self.depth_threshold = None if depth_threshold is None else np.float32(depth_threshold)
        self.identity_changes = identity_changes
        self.done = False
        self._found: dict[str, dict[int, list[np.ndarray]]] = {kind: {0: [], 1: []} for kind in self.KINDS}

    def _add(self, kind: str, axis: int, found: np.ndarray, start: int, width: int,
             origin: tuple[int, int]) -> None:
        """The pairs ``found`` (bool, entries ``start``, ``start + 1``, ... of the flat pairs of a crop
        ``width`` wide at ``origin``: entry i is pixel i and i + 1 or i + width); entries across the
        end of a row are cleared in place first."""
        if axis == 1:
            found[(width - 1 - start) % width::width] = False  # across a row's end: no pair
        index = np.flatnonzero(found)
        index += start
        picture_width = self.shape[1]
        if width == picture_width:  # the crop's rows are the picture's
            if axis == 1:
                index -= index // width
            index += (origin[0] * picture_width + origin[1]) - origin[0] * axis
        else:
            y, x = np.divmod(index, width)
            y += origin[0]
            x += origin[1]
            y *= picture_width - axis
            y += x
            index = y
        self._found[kind][axis].append(index)

    def pairs(self, kind: str) -> dict[int, np.ndarray] | None:
        """{axis: flat indices into the pair image along axis, increasing} of one kind, or None
        when that kind is not collected or the collector is not filled."""
        collected = {"creases": self.crease_threshold is not None, "steps": self.depth_threshold is not None,
                     "changes": self.identity_changes}[kind]
        if not self.done or not collected:
            return None
        found = self._found[kind]
        for axis, parts in found.items():
            if len(parts) != 1:  # joined once
                found[axis] = [np.concatenate(parts) if parts else np.zeros(0, np.intp)]
        return {axis: parts[0] for axis, parts in found.items()}


def box_stages(radius: int) -> list[tuple[int, int]]:
    """A box of 2r + 1 pixels as successive boxes: [(stride, half width), ...].

    A 3-tap box at stride 1, then at stride 3, ... while the width divides by 3,
    then the rest at the last stride: 9 = 3 x 3 needs 2 + 2 taps instead of 8.
    The stages convolve to exactly the uniform box of 2r + 1.
    """
    width, stride, stages = 2 * radius + 1, 1, []
    while width % 3 == 0 and width > 3:
        stages.append((stride, 1))
        width //= 3
        stride *= 3
    stages.append((stride, (width - 1) // 2))
    return stages


def _strided_links(linked: np.ndarray, stride: int, step: int) -> np.ndarray:
    """Flat links between pixel i and i + stride * step: all ``stride`` links between hold."""
    reach = linked
    for k in range(1, stride):
        reach = reach[:-step] & linked[k * step:]
    return reach


def linked_box_weights(linked: np.ndarray, radius: int, step: int, size: int):
    """For each offset k = 1..r, whether pixel i reaches i + k s through unbroken links, and the count.

    ``linked`` is flat (see :func:`connected_neighbours`), ``size`` the number of
    pixels.  Returns ([w_1, ..., w_r], count): w_k is bool of length
    size - k s; count (size,) uint8 (uint16 for 2r + 1 >= 256) the pixels in each window.
    """
    reach = linked
    weights = []
    count = np.ones(size, np.uint8 if 2 * radius + 1 < 256 else np.uint16)
    for k in range(1, radius + 1):
        if k > 1:
            if reach.size <= step:
                break
            reach = reach[:-step] & linked[(k - 1) * step:]
        weights.append(reach)  # bool: multiplying float32 by bool costs what float32 by float32 does
        count[:reach.size] += reach  # i gains i + k s
        count[k * step:] += reach  # i + k s gains i
    return weights, count


def linked_box_mean(values: np.ndarray, weights: list[np.ndarray], count: np.ndarray,
                    step: int, *, work: np.ndarray | None = None) -> np.ndarray:
    """Flat mean of flat ``values`` over each pixel's window of linked pixels (a new array).

    ``weights`` and ``count`` as :func:`linked_box_weights` returns them; ``work``
    is an optional scratch array of the same size.
    """
    total = np.empty_like(values)
    work = np.empty_like(values) if work is None else work
    for k, weight in enumerate(weights, start=1):
        n = weight.size
        part = work[:n]
        np.multiply(values[k * step:], weight, out=part)  # v[i + k s] where linked
        if k == 1:  # the first tap also starts the total (no copy of the values first)
            np.add(values[:n], part, out=total[:n])
            total[n:] = values[n:]
        else:
            total[:n] += part
        np.multiply(values[:n], weight, out=part)  # v[i] where linked
        total[k * step:] += part
    if not weights:
        total[:] = values
    np.divide(total, count, out=total)  # one division, not a reciprocal and a product
    return total


BLOCK_PIXELS = 1 << 17
"""Pixels per block of rows that :func:`smooth_light` works through best (its temporaries stay in L2)."""


def block_rows_for(width: int) -> int:
    """Rows of a piece of about :data:`BLOCK_PIXELS` pixels ``width`` wide (1080p: 68 rows; fewer
    rows would repeat more of the rows the boxes reach beyond each piece)."""
    return max(16, BLOCK_PIXELS // max(width, 1))


_MARGIN = 2
"""Pixels of background kept around the foreground's bounding box (the links' tests read 2 a side)."""

_PIECE_MARGIN = 1
"""Rows beyond a box's reach that a piece of a block is read with: a link's depth test reads the
step before and after it (a block reads :data:`_MARGIN`, which also decides its column crop)."""


@compiled_as("smoothing.smooth_light")
def smooth_light(
    light: np.ndarray,
    radius: int,
    *,
    foreground: np.ndarray,
    depth: np.ndarray,
    normal: np.ndarray,
    identity: np.ndarray | None = None,
    shadow_ratio: float | None = None,
    block_rows: int | None = None,
    candidates: LineCandidates | None = None,
) -> np.ndarray:
    """The light averaged over a (2r + 1)^2 box of connected pixels (rows, then columns).

    Parameters
    ----------
    light : (H, W) luminance or (H, W, 3) linear RGB light: every channel is
        averaged over the same pixels, so hue and brightness stay consistent.
    radius : box half-size in pixels; 0 returns ``light`` unchanged.
    foreground, depth, normal, identity : the guides (see :func:`connected_neighbours`).
    shadow_ratio : also stop where the light itself jumps by this factor (a sharp shadow
        edge); None (the default) stops at geometry and objects only.
    block_rows : work through blocks of this many rows (each read with the rows its
        boxes and tests reach), so that temporaries stay in cache; the result is the
        same.  None: all rows at once.
    candidates : a :class:`LineCandidates` to fill with the pairs of foreground neighbours the
        lines test (done once the call returns; left as it was when ``radius`` is 0).

    Returns float32 of the shape of ``light``; background pixels are 0.
    """
    if radius <= 0:
        return light
    if candidates is not None and candidates.done:
        candidates = None  # filled already
    smoothed = _smooth_light(light, radius, foreground, depth, normal, identity, shadow_ratio, block_rows,
                             None if candidates is None else (candidates, (0, 0), (0, foreground.shape[0])))
    if candidates is not None:
        candidates.done = True
    return smoothed


def _smooth_light(light, radius, foreground, depth, normal, identity, shadow_ratio, block_rows, found):
    """:func:`smooth_light`; ``found``: None or (collector, origin of these arrays in its picture,
    rows of these arrays it takes from them).

    Each block of ``block_rows`` rows (all rows when None), read with the rows its boxes and
    tests reach, is cropped to its foreground's columns (and 2 more each side) unless they span
    most of the width, and worked through in pieces of about :data:`BLOCK_PIXELS` pixels, each
    read with the same reach (the crop decides which pixels are flat neighbours across a row's
    end, so it is decided per block, not per piece)."""
    reach = radius + _MARGIN  # rows a box reaches, and the depth test's steps beyond its links
    height, width = foreground.shape
    if shadow_ratio is not None:  # the shadow test reads the light smoothed along rows: all at once
        return _smooth_window(light, radius, foreground, depth, normal, identity, shadow_ratio, found,
                              _columns(foreground, width))
    if block_rows is None or height <= block_rows + 2 * reach:
        block_rows = height
    out = np.empty(light.shape, np.float32)
    for low in range(0, height, block_rows):
        high = min(low + block_rows, height)
        top, bottom = (0, height) if block_rows == height else (max(low - reach, 0), min(high + reach, height))
        columns = _columns(foreground[top:bottom], width)
        if columns is None:  # no foreground: no light
            out[low:high] = 0
            continue
        piece_rows = block_rows_for(columns[1] - columns[0])
        pieces = -(-(high - low) // piece_rows)
        piece_rows = -(-(high - low) // pieces)  # even pieces
        for piece_low in range(low, high, piece_rows):
            piece_high = min(piece_low + piece_rows, high)
            piece_top = 0 if piece_low == 0 else max(piece_low - radius - _PIECE_MARGIN, top)
            piece_bottom = height if piece_high == height else min(piece_high + radius + _PIECE_MARGIN, bottom)
            window = slice(piece_top, piece_bottom)
            part = None
            if found is not None:
                collector, (row, column), _ = found
                part = (collector, (row + piece_top, column), (piece_low - piece_top, piece_high - piece_top))
            smoothed = _smooth_window(light[window], radius, foreground[window], depth[window], normal[window],
                                      None if identity is None else identity[window], None, part, columns)
            out[piece_low:piece_high] = smoothed[piece_low - piece_top:piece_high - piece_top]
    return out


def _columns(foreground: np.ndarray, width: int) -> tuple[int, int] | None:
    """The columns [left, right) a block is cropped to: its foreground's and 2 more each side, or
    all when they span most of the width (not worth copying); None without foreground."""
    columns = np.flatnonzero(np.any(foreground, axis=0))
    if columns.size == 0:
        return None
    left, right = max(columns[0] - _MARGIN, 0), min(columns[-1] + 1 + _MARGIN, width)
    if right - left > width * 7 // 8:  # not narrow enough to pay for copying the columns
        left, right = 0, width
    return left, right


def _smooth_window(light, radius, foreground, depth, normal, identity, shadow_ratio, found, columns):
    """The smoothed light of a window of rows whose columns are cropped to ``columns`` (from
    :func:`_columns`); its rows are cropped to the foreground's (and 2 more each side)."""
    # only the foreground's bounding box and 2 pixels around it (the depth test reads the step
    # before and after each link): outside it every pixel is background (0, no links)
    height, width = foreground.shape
    rows = np.flatnonzero(np.any(foreground, axis=1))
    if rows.size == 0 or columns is None:
        return np.zeros(light.shape, np.float32)
    top, bottom = max(rows[0] - _MARGIN, 0), min(rows[-1] + 1 + _MARGIN, height)
    left, right = columns
    if found is not None:
        collector, (row, column), (low, high) = found
        found = (collector, (row + top, column + left), (low - top, high - top))
    if (top, bottom, left, right) == (0, height, 0, width):
        return _smooth_box(light, radius, foreground, depth, normal, identity, shadow_ratio, found)
    out = np.zeros(light.shape, np.float32)
    box = slice(top, bottom), slice(left, right)
    out[box] = _smooth_box(light[box], radius, foreground[box], depth[box], normal[box],
                           None if identity is None else identity[box], shadow_ratio, found)
    return out


def _smooth_box(light, radius, foreground, depth, normal, identity, shadow_ratio, found=None):
    """:func:`smooth_light` over the whole of its (cropped) arrays."""
    height, width = foreground.shape
    fg = _flat(foreground)
    channels = [light] if light.ndim == 2 else [light[..., c] for c in range(light.shape[-1])]
    clean = []
    for channel in channels:
        flat = np.fmax(_flat(channel), np.float32(0))  # NaN -> 0
        np.fmin(flat, np.float32(1e6), out=flat)  # inf -> a large finite light
        clean.append(np.multiply(flat, fg, out=flat))  # background -> 0 (flat is finite now)
    guides = _Guides(foreground, depth, normal, identity)
    guide = None
    if shadow_ratio is not None:
        guide = clean[0] if len(clean) == 1 else _flat(luminance(np.stack(clean, axis=-1)))
        # the rows' guide: the light summed over 3 pixels down each column, so that a single
        # bright pixel (a firefly) does not cut itself off, while edges the rows cross stay sharp
        column_sum = guide.copy()
        if height > 1:
            column_sum[width:] += guide[:-width]
            column_sum[:-width] += guide[width:]
        guide = column_sum
    for axis in (1, 0):  # the second pass is guided by the light the first one smoothed
        step = 1 if axis == 1 else width
        linked = guides.links(axis, guide, shadow_ratio, found)
        for stride, half in box_stages(radius):  # a box of 2r + 1 as boxes of 3 at growing strides
            weights, count = linked_box_weights(_strided_links(linked, stride, step), half,
                                                stride * step, fg.size)
            clean = [linked_box_mean(c, weights, count, stride * step, work=guides.spare())
                     for c in clean]
        if guide is not None:
            guide = clean[0] if len(clean) == 1 else _flat(luminance(np.stack(clean, axis=-1)))
    if light.ndim == 2:
        return clean[0].reshape(height, width)
    out = np.moveaxis(np.empty((len(clean), height, width), np.float32), 0, -1)
    for c, channel in enumerate(clean):
        out[..., c] = channel.reshape(height, width)
    return out


def identity_of(object_id: np.ndarray | None, object_index: np.ndarray | None) -> np.ndarray | None:
    """The object labels to stop at: ``object_id``, else the object index when it is set (not all 0)."""
    if object_id is not None:
        return object_id
    if object_index is not None and np.any(object_index != object_index.flat[0]):
        return object_index
    return None


def _flat(array: np.ndarray) -> np.ndarray:
    """(H, W) -> (H * W,) row-major, a view when the rows are contiguous."""
    return np.ascontiguousarray(array).reshape(-1)
