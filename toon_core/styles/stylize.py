"""stylize(): passes in, an RGBA picture out, for any style.

The frame is the unit of shared work: :func:`stylize_many` makes one
:class:`FrameWork` over the foreground's bounding box (plus a margin for lines), and
every product several styles need (the shading, the line pairs and coverages, the
anti-aliased fill) is computed once on it, keyed by a small frozen spec derived from
the parameters (:class:`ShadingSpec`, :class:`OuterLinesSpec`, :class:`InnerLinesSpec`,
:class:`LineCoverageSpec`).  The rest of the picture is background.

How a style plugs in
--------------------
Styles are found through a table keyed by parameters type
(:mod:`toon_core.styles.registry`), never by an ``isinstance`` chain.  A new
style ``hatch`` needs three things:

1. A frozen parameters class in ``params.py``, ``HatchParams(StyleParams)`` with
   ``style: ClassVar[str] = "hatch"``, listed in ``STYLE_CLASSES`` and ``PRESETS``.
2. A module ``toon_core/styles/hatch.py`` that ends with
   ``register_style(HatchParams, draw=draw)`` (``from .registry import register_style``), where
   ``draw(work, params, out) -> None`` fills EVERY pixel of ``out``, an (h, w, 4) float32
   RGBA canvas (display-referred, straight alpha) over ``work.passes`` (the frame's
   foreground box).  ``work`` is the frame's :class:`FrameWork`: ``work.passes``,
   ``work.shading(params)``, ``work.outer(params)`` / ``work.inner(params)`` /
   ``work.lines(params)`` (float32 (h, w) line coverage in [0, 1], anti-aliased unless
   ``params.antialias`` is off; zeros when that line kind is off), ``work.fill(params)``
   (float32 (h, w) coverage of the foreground, fractional at silhouettes),
   ``work.ink(pairs, params)`` (coverage of lines given as marked 4-neighbour pairs, see
   :mod:`toon_core.styles.antialias`) and ``work.cached(key, compute)`` for a style's own
   products that several styles of one frame may share (``key``: a frozen spec or a tuple
   starting with a name of your own).  Helpers to finish a canvas are in
   :mod:`toon_core.styles.compose`.
3. The module's name added to the import of style modules below
   (``from . import hatch, pen, sketch, toon``), so that it registers itself.

The lookup (:func:`toon_core.styles.registry.style_entry`) walks the
parameters' MRO, so a subclass of a registered class is drawn by the base's
style unless it registers its own (``SketchParams`` subclasses ``ToonParams``
and registers its own).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Callable, Mapping

import numpy as np

from ..errors import ParameterError
from ..passes import Passes
from . import hatch, pen, sketch, toon  # noqa: F401  (style modules register themselves on import)
from .antialias import foreground_coverage, line_coverage, silhouette_positions_at
from .compose import union
from .intensity import Shading, resolve_shading, shade, warn_if_uncoloured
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
    style : a preset name ("toon", "debug", "sketch", "pen", "hatch") or a parameters object.
    **overrides : parameters changed from the preset, e.g. ``layers=60``.

    Returns
    -------
    (H, W, 4) float32 RGBA, display-referred (sRGB-encoded) in [0, 1], row 0 at the top.
    """
    return stylize_many(passes, {"image": _params(style, overrides)})["image"]


def stylize_many(passes: Passes, styles: Mapping[str, str | StyleParams]) -> dict[str, np.ndarray]:
    """Several pictures from the same passes: ``{name: style}`` -> ``{name: rgba}``.

    What several styles need (shading, line pairs and coverages, the fill) is computed
    once, on the foreground's bounding box; outside it every picture is background.
    (:class:`FramePictures` draws them one at a time, for callers that write each
    before asking for the next.)
    """
    frame = FramePictures(passes, styles)
    return {name: frame.picture(name) for name in frame.names}


class FramePictures:
    """The pictures of one frame in several styles, drawn one at a time over shared work.

    ``FramePictures(passes, {name: style})`` checks the styles and plans the work;
    ``picture(name)`` draws one (H, W, 4) float32 RGBA picture.  The frame's shared products
    (:class:`FrameWork`) are kept between pictures, the pictures are not: a caller that
    writes each picture before drawing the next holds one canvas at a time, and one style
    failing leaves the others to be drawn.
    """

    def __init__(self, passes: Passes, styles: Mapping[str, str | StyleParams]):
        if not isinstance(styles, Mapping) or not styles:
            raise ParameterError(
                f"stylize_many needs a non-empty mapping of names to styles, e.g. {{'toon': 'toon', "
                f"'lines': ToonParams(layers=3)}}, got {styles!r}"
            )
        self.passes = passes
        self.styles = {name: _params(style, {}) for name, style in styles.items()}
        warn_if_uncoloured(passes)  # black materials: say why, once per frame
        widest = max(p.line_width for p in self.styles.values())
        self.box = foreground_box(passes.foreground, 1 + widest)
        self.work = None
        if self.box is not None:
            self.work = FrameWork(passes.crop(*self.box))
            self.work.line_plan = LinePlan.of(self.styles.values())

    @property
    def names(self) -> list[str]:
        return list(self.styles)

    def picture(self, name: str) -> np.ndarray:
        """The (H, W, 4) float32 RGBA picture of style ``name``."""
        params = self.styles[name]
        canvas = np.empty((*self.passes.shape, 4), np.float32)
        background = (0, 0, 0, 0) if params.transparent else (*getattr(params, "paper_colour", (1, 1, 1)), 1)
        if self.box is None:
            canvas[...] = background
            return canvas
        rows, cols = self.box
        canvas[: rows.start] = canvas[rows.stop:] = background
        canvas[rows, : cols.start] = canvas[rows, cols.stop:] = background
        style_entry(params).draw(self.work, params, canvas[rows, cols])
        return canvas


SMOOTHING_BLOCK_ROWS = 128
"""Rows the NumPy light smoothing works through at a time (its temporaries stay in cache; same result)."""


def foreground_box(foreground: np.ndarray, margin: int) -> tuple[slice, slice] | None:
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


def _params(style: str | StyleParams, overrides: dict) -> StyleParams:
    if isinstance(style, StyleParams):
        return style.replace(**overrides) if overrides else style
    if isinstance(style, str):
        return preset(style, **overrides)
    raise ParameterError(f"style must be a preset name or a parameters object, got {style!r}")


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


# The specs of the frame's shared products: the parameters each depends on, and nothing else.
# ``FrameWork.cached`` keys its results by them, so two styles asking for the same product
# (the same shading, the same lines) compute it once.


def _spec_of(spec_type, params: StyleParams, **derived):
    """``spec_type`` filled from the fields of ``params`` of the same names (and ``derived``)."""
    names = {f.name for f in dataclasses.fields(spec_type)} - set(derived)
    return spec_type(**{name: getattr(params, name) for name in names}, **derived)


@dataclass(frozen=True)
class ShadingSpec:
    """The light a style quantises: its resolved shading mode and light smoothing (scene only)."""

    mode: str
    light_smoothing: int

    @classmethod
    def of(cls, passes: Passes, params: StyleParams) -> "ShadingSpec":
        mode = resolve_shading(passes, params.shading)
        return cls(mode, params.light_smoothing if mode == "scene" else 0)


@dataclass(frozen=True)
class OuterLinesSpec:
    """The pairs crossing an outer line: depth jumps, silhouettes, object (and material) changes."""

    depth_threshold: float
    depth_threshold_mode: str
    object_lines: bool
    material_lines: bool

    @classmethod
    def of(cls, params: StyleParams) -> "OuterLinesSpec":
        return _spec_of(cls, params)


@dataclass(frozen=True)
class InnerLinesSpec:
    """The pairs crossing an inner line: creases past ``normal_threshold``, continued (hysteresis)
    through pairs past ``continue_threshold`` (None: no hysteresis)."""

    normal_threshold: float
    continue_threshold: float | None

    @classmethod
    def of(cls, params: StyleParams) -> "InnerLinesSpec":
        weak = None
        if params.inner_hysteresis < 1:
            weak = weak_threshold(params.normal_threshold, params.inner_hysteresis)
        return cls(params.normal_threshold, weak)

    @property
    def widest(self) -> float:
        """The cosine below which a pair may belong to the line (as ``inner_line_pairs`` decides)."""
        weak = self.continue_threshold
        return weak if weak is not None and weak > self.normal_threshold else self.normal_threshold


@dataclass(frozen=True)
class LineCoverageSpec:
    """The coverage of one kind of line (``lines``: an outer or inner spec) at a width."""

    lines: OuterLinesSpec | InnerLinesSpec
    line_width: int
    antialias: bool


@dataclass(frozen=True)
class LinePlan:
    """What the light smoothing collects for the lines of a frame's styles
    (:class:`~toon_core.styles.smoothing.LineCandidates`): the creases below the widest inner-line
    threshold of those with inner lines (None if none has), the steps at the first relative depth
    threshold, the object changes if any draws object lines.  (The styles decide, not the
    parameters the shading is first asked for with: sketch's toon picture has no lines of its own.)"""

    crease_threshold: float | None
    depth_threshold: float | None
    object_lines: bool

    @classmethod
    def of(cls, styles) -> "LinePlan":
        styles = list(styles)
        inner = [InnerLinesSpec.of(p).widest for p in styles if p.inner_lines]
        relative = [p.depth_threshold for p in styles if p.depth_threshold_mode == "relative"]
        return cls(max(inner) if inner else None, relative[0] if relative else None,
                   any(p.object_lines for p in styles))


class FrameWork:
    """The products several styles of one frame share, each computed once when first asked for.

    ``passes`` are the frame's (its foreground box, as stylize_many gives them).  Results are
    cached by the spec of the parameters they depend on; the arrays returned are shared:
    do not modify them.
    """

    def __init__(self, passes: Passes, *, alpha_coverage: bool | None = None):
        self.passes = passes
        self.alpha_coverage = _has_coverage(passes.alpha) if alpha_coverage is None else alpha_coverage
        """True when the frame's alpha pass has levels between 0 and 1 (then it is the silhouettes' coverage)."""
        self.line_plan: LinePlan | None = None
        """What the light smoothing collects for the lines; None: what the style that first asks
        for the shading needs."""
        self._cache: dict[Any, Any] = {}
        self._candidates: LineCandidates | None = None  # the lines' candidates, from the light smoothing

    def cached(self, key: Any, compute: Callable[[], Any]) -> Any:
        """``compute()``, once per ``key`` (a frozen spec, or a tuple starting with a name of your own)."""
        if key not in self._cache:
            self._cache[key] = compute()
        return self._cache[key]

    def shading(self, params: StyleParams) -> Shading:
        """The frame lit by a style's shading mode (light smoothing applies to scene shading)."""
        spec = ShadingSpec.of(self.passes, params)
        return self.cached(spec, lambda: shade(self.passes, spec.mode, light_smoothing=spec.light_smoothing,
                                               block_rows=SMOOTHING_BLOCK_ROWS, candidates=self._candidates_for(params, spec.light_smoothing)))

    def _candidates_for(self, params: StyleParams, smoothing: int) -> LineCandidates | None:
        """A collector of the lines' candidates for the first smoothed light: the smoothing's tests
        compute the normals' products, the steps in inverse depth and the object ids' comparisons
        that the inner and outer lines need (the compiled smoothing leaves it empty: then the
        lines search by themselves)."""
        if smoothing <= 0 or self._candidates is not None:
            return None
        plan = self.line_plan or LinePlan.of([params])
        self._candidates = LineCandidates(self.passes.shape, crease_threshold=plan.crease_threshold,
                                          depth_threshold=plan.depth_threshold,
                                          identity_changes=plan.object_lines and self.passes.object_id is not None)
        return self._candidates

    def antialiased(self, params: StyleParams) -> bool:
        """Whether the style's lines carry fractional coverage (not in the debug view)."""
        return params.antialias and not getattr(params, "debug", False)

    def outer_pairs(self, params: StyleParams) -> dict:
        """Pairs crossing an outer line: depth jumps, silhouettes, object (and material) changes."""
        spec = OuterLinesSpec.of(params)
        return self.cached(spec, lambda: self._outer_pairs(spec))

    def _outer_pairs(self, spec: OuterLinesSpec) -> dict:
        identities = []
        if spec.object_lines and self.passes.object_id is not None:
            identities.append(self.passes.object_id)
        if spec.material_lines and self.passes.material_id is not None:
            identities.append(self.passes.material_id)
        return outer_line_pairs(
            self.passes.depth,
            self.passes.foreground,
            threshold=spec.depth_threshold,
            mode=spec.depth_threshold_mode,
            identities=tuple(identities),
            silhouettes=self._silhouettes(),
            **self._outer_candidates(spec, identities),
        )

    def _silhouettes(self) -> dict:
        """The foreground's silhouette pairs (outer lines and the anti-aliased fill both start from them)."""
        return self.cached(("silhouettes",), lambda: silhouette_pairs(self.passes.foreground))

    def _outer_candidates(self, spec: OuterLinesSpec, identities: list) -> dict:
        """The outer lines' candidates and object changes the light smoothing found, where it has run
        with the same threshold (``outer_line_pairs``' ``candidates`` and ``changes``)."""
        found = self._candidates
        if found is None or not found.done:
            return {}
        known = {}
        if spec.depth_threshold_mode == "relative" and found.depth_threshold == np.float32(spec.depth_threshold):
            known["candidates"] = found.pairs("steps")
        if found.identity_changes:  # the smoothing's identity is the object id (identity_of)
            known["changes"] = tuple(found.pairs("changes") if ids is self.passes.object_id else None
                                     for ids in identities)
        return known

    def inner_pairs(self, params: StyleParams) -> dict:
        """Pairs crossing an inner line (creases, with hysteresis)."""
        spec = InnerLinesSpec.of(params)
        return self.cached(spec, lambda: inner_line_pairs(
            self.passes.normal,
            self.passes.foreground,
            depth=self.passes.depth,
            threshold=spec.normal_threshold,
            continue_threshold=spec.continue_threshold,
            candidates=self._inner_candidates(spec),
        ))

    def _inner_candidates(self, spec: InnerLinesSpec) -> dict | None:
        """The inner lines' candidates the light smoothing found, if it has run with a wide enough test."""
        found = self._candidates
        if found is None or found.pairs("creases") is None:
            return None
        return found.pairs("creases") if np.float32(spec.widest) <= found.crease_threshold else None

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
        spec = LineCoverageSpec(OuterLinesSpec.of(params), params.line_width, smooth)
        return self.cached(spec, lambda: self._outer(params, spec))

    def _outer(self, params: StyleParams, spec: LineCoverageSpec) -> np.ndarray:
        positions = None
        if spec.antialias and self.alpha_coverage:  # the silhouette's position between pixels, from the alpha pass
            positions = silhouette_positions_at(self.passes.foreground, self.passes.alpha)
        return self._coverage(self.outer_pairs(params), spec.line_width, spec.antialias, "edge", positions)

    def inner(self, params: StyleParams, *, antialias: bool | None = None) -> np.ndarray:
        """(h, w) inner line coverage: float32 when anti-aliased, else bool; all 0 when off."""
        if not params.inner_lines:
            return np.zeros(self.passes.shape, bool)
        smooth = self.antialiased(params) if antialias is None else antialias
        spec = LineCoverageSpec(InnerLinesSpec.of(params), params.line_width, smooth)
        return self.cached(spec, lambda: self._coverage(self.inner_pairs(params), spec.line_width,
                                                        spec.antialias, "edge"))

    def lines(self, params: StyleParams) -> np.ndarray:
        """(h, w) coverage of every line the style draws (outer and inner, where on)."""
        return union(self.outer(params), self.inner(params))

    def fill(self, params: StyleParams) -> np.ndarray:
        """(h, w) coverage of the foreground: the alpha pass's where it has levels between
        0 and 1, else silhouettes anti-aliased from the foreground mask (bool when not
        anti-aliased).  Foreground pixels have coverage >= 0.5, background ones < 0.5."""
        if not params.antialias:
            return self.passes.foreground
        return self.cached(("fill", self.alpha_coverage), self._fill)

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
