"""stylize(): passes in, an RGBA picture out, for any style.

The work happens on the foreground's bounding box (plus a margin for lines);
the rest of the picture is background.  Several styles made from the same
passes share their intermediate results (shading, lines) through
:func:`stylize_many`.

How a style plugs in
--------------------
Styles are found through a table keyed by parameters type
(:mod:`toon_core.styles.registry`), never by an ``isinstance`` chain.  A new
style ``hatch`` needs three things:

1. A frozen parameters class in ``params.py``, ``HatchParams(StyleParams)`` with
   ``style: ClassVar[str] = "hatch"``, listed in ``STYLE_CLASSES`` and ``PRESETS``.
2. A module ``toon_core/styles/hatch.py`` that ends with::

       register_style(HatchParams, draw=draw, neighbourhood=neighbourhood)

   (``from .registry import register_style``), where

   - ``draw(work, params, out) -> None`` fills EVERY pixel of ``out``, an
     (h, w, 4) float32 RGBA canvas (display-referred, straight alpha) over
     ``work.passes``, the passes of one strip of rows cropped with a halo.
     ``work`` is a :class:`SharedWork`: ``work.passes``, ``work.shading(params)``,
     ``work.outer(params)`` / ``work.inner(params)`` / ``work.lines(params)``
     (float32 (h, w) line coverage in [0, 1], anti-aliased unless
     ``params.antialias`` is off; zeros when that line kind is off),
     ``work.fill(params)`` (float32 (h, w) coverage of the foreground, fractional
     at silhouettes), ``work.ink(pairs, params)`` (coverage of lines given as
     marked 4-neighbour pairs, see :mod:`toon_core.styles.antialias`) and
     ``work.cached(key, compute)`` for results several styles of one frame may
     share.  Helpers to finish a canvas are in :mod:`toon_core.styles.compose`
     (``ink_on_paper(out, ink, transparent=...)`` draws black ink coverage on
     white paper or on transparency).
   - ``neighbourhood(params) -> int`` is how many rows above and below an output
     row the style reads BEYOND the shared work (shading and lines already count
     their own rows); 0 if it only combines shared results pixel by pixel.  Get
     it wrong and ``tests/core/test_strips.py`` fails: strips must give exactly
     the picture computed whole.  (Optionally ``halo(params) -> int`` instead:
     the rows the strips need in all, for a style that combines the shading and
     the lines pixel by pixel, as toon does; the lines are computed on a window
     of their own, ``line_rows(params)`` around each strip.)
3. The module's name added to the import of style modules below
   (``from . import hatch, pen, sketch, toon``), so that it registers itself.

The lookup (:func:`toon_core.styles.registry.style_entry`) walks the
parameters' MRO, so a subclass of a registered class is drawn by the base's
style unless it registers its own (``SketchParams`` subclasses ``ToonParams``
and registers its own).
"""

from __future__ import annotations

from typing import Any, Callable, Mapping

import numpy as np

from ..errors import ParameterError
from ..passes import Passes
from . import hatch, pen, sketch, toon  # noqa: F401  (style modules register themselves on import)
from .intensity import Shading, resolve_shading, shade, warn_if_uncoloured
from .antialias import SMOOTHING_REACH, foreground_coverage, line_coverage, silhouette_positions_at
from .compose import union
from .neighbours import mark_pairs, widen
from .outlines import inner_line_pairs, outer_line_pairs, silhouette_pairs, weak_threshold
from .params import StyleParams, preset
from .registry import style_entry
from .smoothing import LineCandidates


def stylize(passes: Passes, style: str | StyleParams = "toon", **overrides: Any) -> np.ndarray:
    """One stylized picture.

    Parameters
    ----------
    passes : the frame's passes.
    style : a preset name ("toon", "debug", "sketch", "pen") or a parameters object.
    **overrides : parameters changed from the preset, e.g. ``layers=60``.

    Returns
    -------
    (H, W, 4) float32 RGBA, display-referred (sRGB-encoded) in [0, 1], row 0 at the top.
    """
    return stylize_many(passes, {"image": _params(style, overrides)})["image"]


STRIP_ROWS = 128
"""Rows processed at a time: small enough that temporaries stay in cache and are reused."""


def stylize_many(passes: Passes, styles: Mapping[str, str | StyleParams]) -> dict[str, np.ndarray]:
    """Several pictures from the same passes: ``{name: style}`` -> ``{name: rgba}``.

    Intermediate results shared by styles (shading, line masks) are computed once.
    The foreground's bounding box is processed in strips of rows, each read with
    enough rows around it that every neighbourhood is complete: the result is the
    same as processing it whole.
    """
    if not isinstance(styles, Mapping) or not styles:
        raise ParameterError(
            f"stylize_many needs a non-empty mapping of names to styles, e.g. {{'toon': 'toon', "
            f"'lines': ToonParams(layers=3)}}, got {styles!r}"
        )
    resolved = {name: _params(style, {}) for name, style in styles.items()}
    entries = {name: style_entry(params) for name, params in resolved.items()}
    warn_if_uncoloured(passes)  # black materials: say why, once per call
    height, width = passes.shape
    widest = max((p.line_width for p in resolved.values()), default=1)
    box = _foreground_box(passes.foreground, 1 + widest)
    canvases = {}
    for name, params in resolved.items():
        canvas = np.empty((height, width, 4), np.float32)
        background = (0, 0, 0, 0) if params.transparent else (*getattr(params, "paper_colour", (1, 1, 1)), 1)
        if box is None:
            canvas[...] = background
        else:
            rows, cols = box
            canvas[: rows.start] = canvas[rows.stop:] = background
            canvas[rows, : cols.start] = canvas[rows, cols.stop:] = background
        canvases[name] = canvas
    if box is None:
        return canvases
    rows, cols = box
    alpha_coverage = _has_coverage(None if passes.alpha is None else passes.alpha[rows, cols])
    halo = max(_halo(entries[name], p) for name, p in resolved.items())
    # the lines (pairs, coverages, the fill) are computed once on the whole box, lazily, and each
    # strip reads its rows: their cost follows the lines' length, so strips would only repeat the
    # rows their windows overlap (and inner lines with hysteresis depend on whole lines anyway)
    whole = SharedWork(passes.crop(rows, cols), alpha_coverage=alpha_coverage)
    whole.line_plan = _line_plan(resolved.values())
    buffer = np.empty((min(STRIP_ROWS + 2 * halo, rows.stop - rows.start), cols.stop - cols.start, 4), np.float32)
    for start in range(rows.start, rows.stop, STRIP_ROWS):
        stop = min(start + STRIP_ROWS, rows.stop)
        low, high = max(start - halo, rows.start), min(stop + halo, rows.stop)
        work = SharedWork(passes.crop(slice(low, high), cols), alpha_coverage=alpha_coverage,
                          lines=(whole, low - rows.start))
        work.kept_rows = slice(start - low, stop - low)
        for name, params in resolved.items():
            strip = buffer[: high - low]  # one canvas reused by every strip (fresh pages cost time)
            entries[name].draw(work, params, strip)
            canvases[name][start:stop, cols] = strip[start - low:stop - low]
    return canvases


def _halo(entry, params: StyleParams) -> int:
    if entry.halo is not None:
        return entry.halo(params)
    return shared_rows(params) + entry.neighbourhood(params)


def line_rows(params: StyleParams) -> int:
    """How far (in rows) a style's outer and inner lines and silhouettes look: pairs, width, smoothing."""
    rows = 2 * params.line_width + 4
    if params.antialias:
        rows += SMOOTHING_REACH + 1  # anti-aliased lines straighten their points along the line
    return rows


def shared_rows(params: StyleParams) -> int:
    """How far (in rows) the shared work of a strip looks for a style: the coverage of lines it
    inks itself (``work.ink``), their width and their smoothing.

    (The light smoothing, and the outer and inner lines, are computed once on the
    whole foreground box: stylize_many hands each strip its rows.)"""
    return line_rows(params)


def _has_coverage(alpha: np.ndarray | None) -> bool:
    """Whether an alpha pass has levels between 0 and 1 (else it says only inside or outside)."""
    if alpha is None:
        return False
    step = max(1, 65536 // max(alpha.shape[1], 1))  # blocks of rows: stops at the first level found
    for low in range(0, alpha.shape[0], step):
        block = alpha[low:low + step]
        if np.any((block > 0) & (block < 1)):
            return True
    return False


def _inner_key(params: StyleParams) -> tuple:
    weak = None
    if params.inner_hysteresis < 1:
        weak = weak_threshold(params.normal_threshold, params.inner_hysteresis)
    return ("inner pairs", params.normal_threshold, weak)


def _line_plan(styles) -> dict:
    """What the light smoothing collects for the lines of these styles' parameters
    (:class:`~toon_core.styles.smoothing.LineCandidates`): the creases below the widest inner-line
    threshold of those with inner lines (none if none has), the steps at the first relative depth
    threshold, the object changes if any draws object lines.  (The style, not the parameters it
    first asks for the shading with, decides: sketch's toon picture has no lines of its own.)"""
    styles = list(styles)
    inner = [_widest(p.normal_threshold, _inner_key(p)[2]) for p in styles if p.inner_lines]
    relative = [p.depth_threshold for p in styles if p.depth_threshold_mode == "relative"]
    return {
        "crease_threshold": max(inner) if inner else None,
        "depth_threshold": relative[0] if relative else None,
        "object_lines": any(p.object_lines for p in styles),
    }


def _widest(threshold: float, weak: float | None) -> float:
    """The cosine below which a pair may belong to an inner line (as ``inner_line_pairs`` decides)."""
    return weak if weak is not None and weak > threshold else threshold


def _crop_pairs(pairs: dict, low: int, high: int) -> dict:
    """The pairs of rows [low, high) out of pair images over more rows."""
    return {
        0: tuple(mark[low:high - 1] for mark in pairs[0]),
        1: tuple(mark[low:high] for mark in pairs[1]),
    }


def _params(style: str | StyleParams, overrides: dict) -> StyleParams:
    if isinstance(style, StyleParams):
        return style.replace(**overrides) if overrides else style
    if isinstance(style, str):
        return preset(style, **overrides)
    raise ParameterError(f"style must be a preset name or a parameters object, got {style!r}")


def _foreground_box(foreground: np.ndarray, margin: int):
    """(rows, cols) slices around the foreground, grown by ``margin``; None when empty."""
    rows = np.flatnonzero(foreground.any(axis=1))
    if rows.size == 0:
        return None
    cols = np.flatnonzero(foreground.any(axis=0))
    height, width = foreground.shape
    return (
        slice(max(rows[0] - margin, 0), min(rows[-1] + 1 + margin, height)),
        slice(max(cols[0] - margin, 0), min(cols[-1] + 1 + margin, width)),
    )


class SharedWork:
    """Lazily computed results that several styles of one strip may share.

    Every result is computed from ``passes`` (one strip's passes) and cached by
    the parameters it depends on, so two styles with the same line settings
    compute their lines once.
    """

    def __init__(self, passes: Passes | None, *, alpha_coverage: bool | None = None,
                 lines: "tuple[Passes | SharedWork, int] | None" = None):
        self.passes = passes
        if alpha_coverage is None:
            alpha_coverage = _has_coverage(passes.alpha) if passes is not None else False
        self.alpha_coverage = alpha_coverage
        """True when the frame's alpha pass has levels between 0 and 1 (then it is the silhouettes' coverage).

        Decided once per frame by stylize_many, so every strip draws alike."""
        self._cache: dict[tuple, Any] = {}
        self._candidates: LineCandidates | None = None  # the lines' candidates, from the light smoothing
        self.line_plan: dict | None = None
        """What the light smoothing collects for the lines (see :func:`_line_plan`); None: what the
        style that first asks for the shading needs."""
        self.kept_rows: slice | None = None
        """The rows of ``passes`` the picture keeps (the others are the halo, read for neighbourhoods
        only), or None for all.  A style that works pixel by pixel may leave the others' pixels
        unfinished (any value) to save work; everything it reads from them stays exact."""
        self.line_work = self
        """Where the lines are computed: this work, or one over a taller window of rows
        (``lines = (passes or a SharedWork over them, first row of ours in theirs)``): stylize_many
        gives every strip the work over the whole foreground box, so lines are computed once."""
        self._line_rows = None
        if lines is not None:
            line_passes, offset = lines
            self.line_work = (line_passes if isinstance(line_passes, SharedWork)
                              else SharedWork(line_passes, alpha_coverage=self.alpha_coverage))
            self._line_rows = (offset, offset + passes.shape[0])

    def _windowed(self, key: tuple, compute: Callable[[], Any], *, pairs: bool = False) -> Any:
        """``compute()`` of the line work, cut to our rows (cached under ``key``)."""
        if self.line_work is self:
            return self._get(key, compute)
        low, high = self._line_rows
        if pairs:
            return self._get(("rows of",) + key, lambda: _crop_pairs(compute(), low, high))
        return self._get(("rows of",) + key, lambda: compute()[low:high])

    def per_frame(self, key: tuple, compute: "Callable[[SharedWork], np.ndarray]") -> np.ndarray:
        """Our rows of ``compute(work)`` run once per frame on the work over the whole foreground box.

        For a style's own per-pixel results that do not depend on the strip (computing
        them once on the whole box saves each strip's halo and partial blocks).  Cached
        under ``key`` (a tuple starting with a name of your own); the array returned is
        shared: do not modify it."""
        return self._windowed(key, lambda: self.line_work.cached(key, lambda: compute(self.line_work)))

    def cached(self, key: tuple, compute: Callable[[], Any]) -> Any:
        """``compute()``, once per ``key`` (a tuple starting with a name of your own)."""
        if key not in self._cache:
            self._cache[key] = compute()
        return self._cache[key]

    _get = cached

    def shading(self, params: StyleParams) -> Shading:
        """The frame lit by a style's shading mode (light smoothing applies to scene shading).

        A strip's shading is its rows of the shading of the whole foreground box,
        whose light is smoothed once per frame, in blocks of rows: every row of a
        strip is lit exactly, without a halo of its own for the smoothing."""
        mode = resolve_shading(self.passes, params.shading)
        smoothing = params.light_smoothing if mode == "scene" else 0
        key = ("shading", mode, smoothing)
        if self.line_work is not self:
            low, high = self._line_rows
            return self._get(key, lambda: self.line_work.shading(params).rows(slice(low, high)))
        return self._get(key, lambda: shade(self.passes, mode, light_smoothing=smoothing,
                                            block_rows=STRIP_ROWS,
                                            candidates=self._candidates_for(params, smoothing)))

    def _candidates_for(self, params: StyleParams, smoothing: int) -> LineCandidates | None:
        """A collector of the lines' candidates for the first smoothed light (one per work): the
        smoothing's tests compute the normals' products, the steps in inverse depth and the object
        ids' comparisons that the inner and outer lines need."""
        if smoothing <= 0 or self._candidates is not None:
            return None
        plan = self.line_plan or _line_plan([params])
        self._candidates = LineCandidates(self.passes.shape, crease_threshold=plan["crease_threshold"],
                                          depth_threshold=plan["depth_threshold"],
                                          identity_changes=plan["object_lines"] and self.passes.object_id is not None)
        return self._candidates

    def antialiased(self, params: StyleParams) -> bool:
        """Whether the style's lines carry fractional coverage (not in the debug view)."""
        return params.antialias and not getattr(params, "debug", False)

    def outer_pairs(self, params: StyleParams) -> dict:
        """Pairs crossing an outer line: depth jumps, silhouettes, object (and material) changes."""
        key = ("outer pairs", params.depth_threshold, params.depth_threshold_mode,
               params.object_lines, params.material_lines)
        return self._windowed(key, lambda: self.line_work._outer_pairs(params), pairs=True)

    def _outer_pairs(self, params: StyleParams) -> dict:
        identities = []
        if params.object_lines and self.passes.object_id is not None:
            identities.append(self.passes.object_id)
        if params.material_lines and self.passes.material_id is not None:
            identities.append(self.passes.material_id)
        key = ("outer pairs", params.depth_threshold, params.depth_threshold_mode,
               params.object_lines, params.material_lines)
        return self._get(key, lambda: outer_line_pairs(
            self.passes.depth,
            self.passes.foreground,
            threshold=params.depth_threshold,
            mode=params.depth_threshold_mode,
            identities=tuple(identities),
            silhouettes=self._silhouettes(),
            **self._outer_candidates(params, identities),
        ))

    def _silhouettes(self) -> dict:
        """The foreground's silhouette pairs (outer lines and the anti-aliased fill both start from them)."""
        return self._get(("silhouettes",), lambda: silhouette_pairs(self.passes.foreground))

    def _outer_candidates(self, params: StyleParams, identities: list) -> dict:
        """The outer lines' candidates and object changes the light smoothing found, where it has run
        with the same threshold (``outer_line_pairs``' ``candidates`` and ``changes``)."""
        found = self._candidates
        if found is None or not found.done:
            return {}
        known = {}
        if params.depth_threshold_mode == "relative" and found.depth_threshold == np.float32(params.depth_threshold):
            known["candidates"] = found.pairs("steps")
        if found.identity_changes:  # the smoothing's identity is the object id (identity_of)
            known["changes"] = tuple(found.pairs("changes") if ids is self.passes.object_id else None
                                     for ids in identities)
        return known

    def inner_pairs(self, params: StyleParams) -> dict:
        """Pairs crossing an inner line (creases, with hysteresis)."""
        return self._windowed(("window",) + _inner_key(params), lambda: self.line_work._inner_pairs(params),
                              pairs=True)

    def _inner_pairs(self, params: StyleParams) -> dict:
        key = _inner_key(params)
        weak = key[2]
        return self._get(key, lambda: inner_line_pairs(
            self.passes.normal,
            self.passes.foreground,
            depth=self.passes.depth,
            threshold=params.normal_threshold,
            continue_threshold=weak,
            candidates=self._inner_candidates(params.normal_threshold, weak),
        ))

    def _inner_candidates(self, threshold: float, weak: float | None) -> dict | None:
        """The inner lines' candidates the light smoothing found, if it has run with a wide enough test."""
        found = self._candidates
        if found is None or found.pairs("creases") is None:
            return None
        return found.pairs("creases") if np.float32(_widest(threshold, weak)) <= found.crease_threshold else None

    def _coverage(self, pairs: dict, width: int, antialias: bool, centre: str, positions=None) -> np.ndarray:
        if antialias:
            return line_coverage(self.passes.shape, pairs, width, centre=centre, positions=positions,
                                 crossed=getattr(pairs, "crossed", None))
        return widen(mark_pairs(self.passes.shape, pairs), width)

    def outer(self, params: StyleParams, *, antialias: bool | None = None) -> np.ndarray:
        """(h, w) outer line coverage: float32 when anti-aliased, else bool; all 0 when off."""
        if not params.outer_lines:
            return np.zeros(self.passes.shape, bool)
        smooth = self.antialiased(params) if antialias is None else antialias
        key = ("outer", params.depth_threshold, params.depth_threshold_mode, params.object_lines,
               params.material_lines, params.line_width, smooth)
        return self._windowed(key, lambda: self.line_work._outer(params, smooth, key))

    def _outer(self, params: StyleParams, smooth: bool, key: tuple) -> np.ndarray:
        positions = None
        if smooth and self.alpha_coverage:  # the silhouette's position between pixels, from the alpha pass
            positions = silhouette_positions_at(self.passes.foreground, self.passes.alpha)
        return self._get(key, lambda: self._coverage(self._outer_pairs(params), params.line_width, smooth, "edge",
                                                     positions))

    def inner(self, params: StyleParams, *, antialias: bool | None = None) -> np.ndarray:
        """(h, w) inner line coverage: float32 when anti-aliased, else bool; all 0 when off."""
        if not params.inner_lines:
            return np.zeros(self.passes.shape, bool)
        smooth = self.antialiased(params) if antialias is None else antialias
        key = ("inner", params.normal_threshold, params.inner_hysteresis, params.line_width, smooth)
        return self._windowed(key, lambda: self.line_work._get(key, lambda: self.line_work._coverage(
            self.line_work._inner_pairs(params), params.line_width, smooth, "edge")))

    def lines(self, params: StyleParams) -> np.ndarray:
        """(h, w) coverage of every line the style draws (outer and inner, where on)."""
        return union(self.outer(params), self.inner(params))

    def fill(self, params: StyleParams) -> np.ndarray:
        """(h, w) coverage of the foreground: the alpha pass's where it has levels between
        0 and 1, else silhouettes anti-aliased from the foreground mask (bool when not
        anti-aliased).  Foreground pixels have coverage >= 0.5, background ones < 0.5."""
        if not params.antialias:
            return self.passes.foreground
        key = ("fill", self.alpha_coverage)
        return self._windowed(key, lambda: self.line_work._get(key, self.line_work._fill))

    def _fill(self) -> np.ndarray:
        foreground = self.passes.foreground
        if not self.alpha_coverage:
            return foreground_coverage(foreground, silhouettes=self._silhouettes())
        alpha = np.clip(self.passes.alpha, np.float32(0), np.float32(1))
        inside = np.maximum(alpha, np.float32(0.5))
        outside = np.minimum(alpha, np.float32(0.499))
        return np.where(foreground, inside, outside)

    def ink(self, pairs: dict, params: StyleParams, *, centre: str = "edge", width: int | None = None) -> np.ndarray:
        """(h, w) coverage of lines given as marked pairs (``neighbours.mark_pairs``' input),
        ``width`` (default ``params.line_width``) pixels wide, along the edge between the
        pixels of each pair, on the marked side (``centre="edge"``, see
        :mod:`toon_core.styles.antialias`) or through the marked pixels (``"marks"``)."""
        return self._coverage(pairs, params.line_width if width is None else width, params.antialias, centre)


_SharedWork = SharedWork  # the name older code used
