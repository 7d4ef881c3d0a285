"""The surface frame of anchored strokes: world position, frame axes and their screen derivatives per pixel.

Each pixel's world position is reconstructed from its planar depth
(:func:`toon_core.camera.unprojection_coefficients`) and the strokes are the
traces, on the surfaces, of families of parallel planes fixed in the world: the
planes ``-sin(a) u + cos(a) v = k x period`` of a frame (u, v) of two world axes
chosen by the surface's normal (the two other than the normal's largest
component, :data:`FRAME_AXES`; triplanar mapping without blending).  So the
pattern is a function of the world position and the surface alone: when the
camera pans, dollies or rotates the strokes stay on the surfaces (with their
direction); a face seen head-on shows them at ``angle`` (+90, +45 degrees).
Where the normal's largest component changes (a 45 degree edge of a rounded
shape) the frame changes: the strokes keep their spacing there but not their
phase, and keep their direction too except between the +-X and the +-Z faces
(Z up, as in Blender), where it turns by 90 degrees (a visible seam on round
shapes there; a scene with another axis up shows it elsewhere).  The result
depends only on the pixel's own position, normal and depth steps: no frame-wide
statistic, so strips of rows give the same picture as the whole.

NumPy reference: the frame is chosen by arithmetic on 0/1 weights (a select by a
mask runs ten times slower), its signs flipped on the sign bits; the compiled
kernel (:mod:`toon_core.kernels.hatch`) chooses and negates plainly.
All arrays (h, w) float32 unless stated; inputs are never modified.
"""

from __future__ import annotations

import numpy as np

from .. import camera as cam


def _one_sided_steps(z: np.ndarray, out_cols: np.ndarray, out_rows: np.ndarray) -> None:
    """Per-pixel depth step to a neighbour, along columns and rows: of the two one-sided steps, the smaller.

    Across a depth jump the other side is taken, so a surface never borrows its
    neighbour's slope (one-sided at the borders).  Written into ``out_cols`` and ``out_rows``
    (contiguous, like ``z``).  Worked on the flat arrays (2-D column slices run at half speed):
    along columns the steps across the end of a row are garbage, and the first and last
    column are then set one-sided.
    """
    height, width = z.shape
    flat = np.ascontiguousarray(z).reshape(-1)
    for out, step, count, along_rows in ((out_cols, 1, width, True), (out_rows, width, height, False)):
        target = out.reshape(-1)
        if count < 2:
            target[...] = 0
            continue
        steps = np.subtract(flat[step:], flat[:-step])  # steps[i]: from pixel i to i + step
        backward, forward = steps[:-step], steps[step:]  # either side of pixel i + step
        # of f and b the one smaller in size, without a mask (which side is smaller is noise on a
        # smooth surface, and a select by a noisy mask runs ten times slower than arithmetic):
        # (f + b) / 2 - copysign(|f - b|, f + b) / 2
        inner = np.add(forward, backward, out=target[step:-step])
        spread = np.subtract(forward, backward)
        np.copysign(np.abs(spread, out=spread), inner, out=spread)
        inner -= spread
        inner *= np.float32(0.5)
        target[:step] = steps[:step]
        target[-step:] = steps[-step:]
        if along_rows:  # the first and last pixel of every row: the step inside the row
            out[:, 0] = z[:, 1] - z[:, 0]
            out[:, -1] = z[:, -1] - z[:, -2]


FRAME_AXES = ((1, 2), (0, 2), (0, 1))
"""World axes (u, v) of the stroke frame of surfaces whose normal is mostly along world X, Y, Z.

Strokes at ``angle`` are the traces of the planes ``-sin(angle) u + cos(angle) v =
k x period``.  The axes' signs (u = sign(n_x) Y, v = Z along X; u = -sign(n_y) X,
v = Z along Y; u = X, v = sign(n_z) Y along Z) make every frame right-handed about
the outward normal (u right and v up when the face is seen head-on from outside,
with Z up as in Blender): every face seen head-on shows the strokes at ``angle``,
and neighbouring faces continue them in the same direction (rotated by 0 or 180
degrees) except between the +-X faces and the +-Z ones, where they turn by 90
degrees (no choice of axis-aligned frames avoids that on all twelve edges).
"""


class SurfaceFrame:
    """What anchored strokes need, for one image (or crop) of planar depth, its normals and camera.

    depth : (h, w) planar depth; normal : (h, w, 3) unit normals, in world space
    (``normal_space="world"``) or camera space; world_to_camera, world_to_ndc :
    the image's matrices (or, for a crop, the frame's ``world_to_ndc`` with the
    crop's ``origin`` and the ``frame_shape``: then every crop computes the same bits).

    Each pixel's world position is ``P = C + z A + B`` (``C`` the camera, ``A``,
    ``B`` the world components of its ray's slope and offset, per column and per
    row for every usual camera, :func:`toon_core.camera.unprojection_coefficients`).
    Its stroke frame (u, v) is two world axes chosen by the normal's largest
    component (:data:`FRAME_AXES`): the strokes depend on the world position and
    the surface only, so they stay on the surfaces whatever the camera does.
    Their change from pixel to pixel uses the depth step on the side where the
    surface continues.  :meth:`at` computes, at chosen pixels of a block of rows,
    the frame coordinates and their screen metric.
    """

    def __init__(self, depth: np.ndarray, world_to_camera, world_to_ndc, *, normal: np.ndarray | None = None,
                 normal_space: str = "world", origin: tuple[int, int] = (0, 0),
                 frame_shape: tuple[int, int] | None = None, foreground: np.ndarray | None = None):
        if foreground is None:
            foreground = np.isfinite(depth) & (depth < 1e9)
        self.shape = depth.shape
        if normal is None:  # every surface facing the camera
            normal = np.zeros(depth.shape + (3,), np.float32)
            normal[..., 2] = 1
            normal_space = "camera"
        inverse = np.linalg.inv(np.asarray(world_to_camera, np.float64))
        rotation = inverse[:3, :3]  # camera -> world directions (row vectors)
        self.rotation, self.position = rotation, inverse[3, :3]
        self.depth, self.foreground, self.normal = depth, foreground, normal
        # camera-space normals are Blender's (+Z towards the viewer), the rotation's rows OpenEXR's (+Z forward)
        self.normal_to_world = None if normal_space == "world" else (rotation * [[1], [1], [-1]]).astype(np.float32)
        coefficients = cam.unprojection_coefficients(depth.shape, world_to_camera, world_to_ndc,
                                                     origin=origin, frame_shape=frame_shape)
        ax, bx, ay, by = (np.asarray(c, np.float64) for c in coefficients)
        self.separable = cam.separable(world_to_camera, world_to_ndc)
        if self.separable:
            steps = cam.unprojection_steps(world_to_camera, world_to_ndc, frame_shape or depth.shape)
            self.steps = tuple(np.float32(v) for v in steps)  # (ax, bx) per column, (ay, by) per row
            ax, bx, ay, by = ax[0], bx[0], ay[:, 0], by[:, 0]
            # world components: A_j = ax R0j + ay R1j + R2j, B_j = C_j + bx R0j + by R1j, as a
            # per-column and a per-row part (exact constants when they do not vary)
            self.slope = [(_constant_or(ax * rotation[0, j]), _constant_or(ay * rotation[1, j] + rotation[2, j]))
                          for j in range(3)]
            self.offset = [(_constant_or(bx * rotation[0, j]), _constant_or(by * rotation[1, j] + self.position[j]))
                           for j in range(3)]
        else:  # skewed: per-pixel coefficients and their finite differences
            full = [np.broadcast_to(c, depth.shape) for c in (ax, bx, ay, by)]
            self.full = [(full[0] * rotation[0, j] + full[2] * rotation[1, j] + rotation[2, j]).astype(np.float32)
                         for j in range(3)], \
                        [(full[1] * rotation[0, j] + full[3] * rotation[1, j] + self.position[j]).astype(np.float32)
                         for j in range(3)]
            self.full_steps = [tuple(np.gradient(c, axis=axis).astype(np.float32) for axis in (1, 0))
                               for c in full]  # d(ax, bx, ay, by) / d(column, row)

    def depth_steps(self, rows: slice = slice(None)):
        """(z, z_cols, z_rows) of the ``rows``: foreground depth (0 elsewhere) and its one-sided steps.

        Computed from those rows and one more each side, so a block of rows gets the
        same numbers as the whole image (and stays in the cache).
        """
        start, stop, _ = rows.indices(self.shape[0])
        low, high = max(start - 1, 0), min(stop + 1, self.shape[0])
        z = np.zeros((high - low, self.shape[1]), np.float32)  # (not depth x foreground: inf x 0 is NaN)
        np.copyto(z, self.depth[low:high], where=self.foreground[low:high], casting="unsafe")
        z_cols, z_rows = np.empty_like(z), np.empty_like(z)
        _one_sided_steps(z, z_cols, z_rows)
        inner = slice(start - low, stop - low)
        return z[inner], z_cols[inner], z_rows[inner]

    def _classes(self, chosen: np.ndarray, rows: slice):
        """(along_x, along_z, flip_u, flip_v) at the ``chosen`` pixels of the ``rows``, 1-D bool.

        along_x, along_z : the normal is mostly along world X (u is Y), along Z (v is Y);
        flip_u, flip_v : u, v point the other way (the frame's signs, see :data:`FRAME_AXES`).
        """
        n = self.normal[rows]
        planes = [n[..., j][chosen] for j in range(3)]
        if self.normal_to_world is not None:  # camera-space normals: into the world
            r = self.normal_to_world
            planes = [planes[0] * r[0, j] + planes[1] * r[1, j] + planes[2] * r[2, j] for j in range(3)]
        nx, ny, nz = (np.abs(p) for p in planes)
        along_z = np.greater(nz, np.maximum(nx, ny))
        along_x = np.greater(nx, ny)
        along_x &= ~along_z
        # u = sign(n_x) Y along X, -sign(n_y) X along Y, X along Z; v = Z, or sign(n_z) Y along Z
        flip_u = np.less(planes[0], 0)  # (bool logic: np.where runs ten times slower)
        flip_u &= along_x
        flip_u |= np.greater(planes[1], 0) & ~(along_x | along_z)
        flip_v = np.less(planes[2], 0)
        flip_v &= along_z
        return along_x, along_z, flip_u, flip_v

    def _grid(self, table, j, rows, shape):
        """The world component j of a (per-column, per-row) table over the ``rows``: a scalar or (rows, w)."""
        columns, per_row = table[j]
        per_row = per_row if np.isscalar(per_row) else per_row[rows, None]
        if np.isscalar(columns):
            if np.isscalar(per_row):
                return np.float32(columns + per_row)
            return np.broadcast_to(per_row + columns, shape)
        return np.broadcast_to(np.add(columns[None, :], per_row, dtype=np.float32), shape)

    def at(self, chosen: np.ndarray, rows: slice = slice(None)):
        """(u, v, u_cols, u_rows, v_cols, v_rows) at the ``chosen`` pixels (bool, the shape of the ``rows``), 1-D float32.

        u, v : the world position's coordinates along the pixel's frame axes (scene units);
        u_cols ... v_rows : their change per column and per row on screen (units/px), so a
        family of planes ``-s u + c v = const`` has the screen gradient
        ``(c v_cols - s u_cols, c v_rows - s u_rows)``.
        """
        z, z_cols, z_rows = (x[chosen] for x in self.depth_steps(rows))
        along_x, along_z, flip_u, flip_v = self._classes(chosen, rows)
        shape = chosen.shape
        r = self.rotation
        if self.separable:
            slopes = [_at(self._grid(self.slope, j, rows, shape), chosen) for j in range(3)]
            offsets = [_at(self._grid(self.offset, j, rows, shape), chosen) for j in range(3)]
            sax, sbx, say, sby = self.steps
            across = z * sax
            if sbx != 0:
                across += sbx
            down = z * say
            if sby != 0:
                down += sby
        else:
            slopes = [c[rows][chosen] for c in self.full[0]]
            offsets = [c[rows][chosen] for c in self.full[1]]
        frame = []
        for pick, first, second in ((along_x, 1, 0), (along_z, 1, 2)):  # u: Y where along X, else X; v: Y where along Z, else Z
            pick = _Pick(pick)
            slope = pick.choose(slopes[first], slopes[second])
            offset = pick.choose(offsets[first], offsets[second])
            coordinate = np.multiply(z, slope)
            if not (np.isscalar(offset) and offset == 0):  # (a camera at the origin: no offset)
                coordinate += offset
            if self.separable:  # d/dcolumn = z_cols A + (z sax + sbx) R0, d/drow = z_rows A + (z say + sby) R1
                r0 = pick.choose(np.float32(r[0, first]), np.float32(r[0, second]))
                r1 = pick.choose(np.float32(r[1, first]), np.float32(r[1, second]))
                cols = np.multiply(z_cols, slope)
                cols += across * r0
                rws = np.multiply(z_rows, slope)
                rws += down * r1
            else:
                (axc, axr), (bxc, bxr), (ayc, ayr), (byc, byr) = ((s[0][rows][chosen], s[1][rows][chosen])
                                                                  for s in self.full_steps)
                r0 = pick.choose(np.float32(r[0, first]), np.float32(r[0, second]))
                r1 = pick.choose(np.float32(r[1, first]), np.float32(r[1, second]))
                cols = z_cols * slope + (z * axc + bxc) * r0 + (z * ayc + byc) * r1
                rws = z_rows * slope + (z * axr + bxr) * r0 + (z * ayr + byr) * r1
            frame.append((coordinate, cols, rws))
        for (coordinate, cols, rws), flip in zip(frame, (flip_u, flip_v)):
            if flip.any():  # the frame's signs: negated where ``flip``
                for values in (coordinate, cols, rws):
                    np.negative(values, out=values, where=flip)
        (u, uc, ur), (v, vc, vr) = frame
        return u, v, uc, ur, vc, vr


def _at(value, chosen):
    """A scalar as it is; a (rows, w) array (or a broadcast one) at the chosen pixels."""
    return value if np.isscalar(value) else value[chosen]


class _Pick:
    """Chooses, per pixel, ``when`` where a bool mask holds and ``otherwise`` elsewhere (1-D arrays or scalars).

    Without any work where one side is never picked (a block of one kind of surface) or
    both are the same scalar.  Otherwise ``otherwise + mask x (when - otherwise)``,
    arithmetic on the mask as 0/1 (np.where runs ten times slower than a product): exact
    where the mask is 0, within a rounding of ``when`` where it is 1.
    """

    def __init__(self, mask: np.ndarray):
        picked = bool(mask.any())
        self.side = None if picked and not mask.all() else picked  # True/False: one side everywhere
        self.weight = mask.astype(np.float32) if self.side is None else None

    def choose(self, when, otherwise):
        if np.isscalar(when) and np.isscalar(otherwise) and when == otherwise:
            return np.float32(when)
        if self.side is not None:
            return when if self.side else otherwise
        if np.isscalar(when) and np.isscalar(otherwise):
            chosen = np.multiply(self.weight, np.float32(when - otherwise))
        else:
            chosen = np.multiply(self.weight, np.subtract(when, otherwise, dtype=np.float32))
        chosen += otherwise
        return chosen


def _constant_or(values: np.ndarray):
    """A float32 scalar when every value is the same (exactly, in float32), else the 1-D float32 array."""
    values = np.ascontiguousarray(values, dtype=np.float32)
    return np.float32(values[0]) if np.all(values == values[0]) else values
