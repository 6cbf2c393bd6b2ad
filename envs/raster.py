"""MiniThor v2's renderer: convex polygons into a face-id buffer by depth, then one pass over the pixels that turns the
buffer into RGB, instance ids, depth and segmentation colours (issue 35). Compiled with numba, one thread.

Why its own module: at AI2-THOR-like frame sizes (256 px) the numpy renderer spent most of a step in whole-frame
temporaries (a gather, a texture pass and a clip per channel); here each pixel is visited once.

What it computes, the way a GPU rasterizer does:
  - `draw_polygons`: each front-facing camera-space polygon is clipped at the near plane, projected, and covers the
    pixels whose centres lie inside it (edge functions); a covered pixel takes the polygon's face id where the face's
    inverse depth (its plane, `minithor.camera._planes`: 1/depth = a*xn + b*yn + c) is larger than the buffer's. So
    order never matters, and RGB, depth and masks all come from the same face ids: they agree pixel for pixel.
  - `shade_runs`: per pixel, its face's lit colour times 1 + contrast x the face texture's pattern at the surface
    point (envs/appearance.py describes the materials), from a pose's static scene cached as runs of one face id
    (`encode_runs`: ~6 KB a pose at 256 px, so a kitchen's every pose fits); `shade_and_look_up` the objects' pixels
    over it and, in the same pass, every pixel's instance and optionally its depth (the segmentation colours are
    drawn by Event when read).

v1 keeps its OpenCV renderer in envs/minithor/render.py, bit for bit (tests/test_minithor_v1_frozen.py).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

# texture indices: appearance.TEXTURES = ("plain", "noise", "stripes", "checker", "dots", "grain")
NOISE, STRIPES, CHECKER, DOTS, GRAIN = 1, 2, 3, 4, 5
# float32 constants, so that the per-pixel arithmetic stays in float32 as the tables are
ZERO, HALF, QUARTER, ONE, TWO = (np.float32(x) for x in (0.0, 0.5, 0.25, 1.0, 2.0))
MAX_RGB = np.float32(255.0)
MIN_INV_DEPTH = np.float32(1e-6)  # 1/depth below this (a pixel 1e6 m away, or nothing) is clamped
DOT_RADIUS_SQ = np.float32(0.09)  # a dot covers the centre of its cell to radius 0.3 (in periods)
DOT_BACKGROUND = np.float32(-0.3)  # the pattern between dots
GRAIN_WOBBLE = np.float32(0.8)  # how far the grain's rings are pushed by the noise (in periods)
MAX_VERTICES = 8  # a quad clipped by one plane has at most 5 corners


@njit(cache=True, nogil=True)
def _clip_project(quad, near, f, half_w, half_h, us, vs):
    """Clip one camera-space polygon (k, 3) at z = near (Sutherland-Hodgman) and project its corners to pixel
    coordinates in us, vs; the number of corners left (0: all behind the camera)."""
    n = quad.shape[0]
    m = 0
    for i in range(n):
        ax, ay, az = quad[i, 0], quad[i, 1], quad[i, 2]
        j = (i + 1) % n
        bx, by, bz = quad[j, 0], quad[j, 1], quad[j, 2]
        if az >= near:
            us[m] = half_w + f * ax / az
            vs[m] = half_h - f * ay / az
            m += 1
        if (az >= near) != (bz >= near):
            t = (near - az) / (bz - az)
            us[m] = half_w + f * (ax + t * (bx - ax)) / near
            vs[m] = half_h - f * (ay + t * (by - ay)) / near
            m += 1
    return m


@njit(cache=True, nogil=True)
def draw_polygons(buf, planes, quads, face_ids, xn, yn, f, near):
    """Draw camera-space polygons quads (n, k, 3) of face_ids (n,) into the face-id buffer buf (H, W) where they are
    nearer than what it holds; planes (faces, 3) float32 are every face id's inverse-depth planes (id 0, nothing,
    has a zero plane: infinitely far). Returns how many pixels were written.

    A pixel is covered when its centre is inside every edge (edge function >= 0); row by row, each edge bounds the
    covered run from one side, so only the covered pixels are visited."""
    height, width = buf.shape
    half_w, half_h = width / 2.0, height / 2.0
    us, vs = np.empty(MAX_VERTICES), np.empty(MAX_VERTICES)
    ea, eb, ec = np.empty(MAX_VERTICES), np.empty(MAX_VERTICES), np.empty(MAX_VERTICES)
    written = 0
    for q in range(quads.shape[0]):
        m = _clip_project(quads[q], near, f, half_w, half_h, us, vs)
        if m < 3:
            continue
        area = 0.0
        for i in range(m):
            j = (i + 1) % m
            area += us[i] * vs[j] - us[j] * vs[i]
        if area == 0.0:
            continue
        sign = 1.0 if area > 0 else -1.0
        for i in range(m):  # edge i as ea * x + eb * y + ec >= 0 inside
            j = (i + 1) % m
            ea[i] = -sign * (vs[j] - vs[i])
            eb[i] = sign * (us[j] - us[i])
            ec[i] = -(ea[i] * us[i] + eb[i] * vs[i])
        y0 = max(int(np.floor(vs[:m].min() - 0.5)), 0)
        y1 = min(int(math.ceil(vs[:m].max() - 0.5)), height - 1)
        fid = face_ids[q]
        pa, pb, pc = planes[fid, 0], planes[fid, 1], planes[fid, 2]
        for y in range(y0, y1 + 1):
            py = y + 0.5
            lo, hi = 0.0, width - 0.5  # the pixel centres x + 0.5 in [lo, hi] are covered
            for i in range(m):
                rest = eb[i] * py + ec[i]
                if ea[i] > 0.0:
                    lo = max(lo, -rest / ea[i])
                elif ea[i] < 0.0:
                    hi = min(hi, -rest / ea[i])
                elif rest < 0.0:
                    hi = -1.0
            x0 = max(int(math.ceil(lo - 0.5)), 0)
            x1 = min(int(np.floor(hi - 0.5)), width - 1)
            row_b = pb * yn[y] + pc
            for x in range(x0, x1 + 1):
                old = buf[y, x]
                if pa * xn[x] + row_b > planes[old, 0] * xn[x] + planes[old, 1] * yn[y] + planes[old, 2]:
                    buf[y, x] = fid
                    written += 1
    return written


@njit(cache=True, nogil=True)
def encode_runs(buf):
    """A face-id buffer (H, W) as runs of one id in row-major order: (starts (runs + 1,) int32, the last the pixel
    count; ids (runs,) int16). A pose's static scene has about a thousand runs at 256 px: some 6 KB instead of 128."""
    flat = buf.ravel()
    n = 1
    for i in range(1, flat.size):
        if flat[i] != flat[i - 1]:
            n += 1
    starts, ids = np.empty(n + 1, np.int32), np.empty(n, np.int16)
    starts[0], ids[0], r = 0, flat[0], 0
    for i in range(1, flat.size):
        if flat[i] != flat[i - 1]:
            r += 1
            starts[r], ids[r] = i, flat[i]
    starts[n] = flat.size
    return starts, ids


@njit(cache=True, nogil=True)
def decode_runs(starts, ids, buf):
    """encode_runs' runs back into the face-id buffer buf (H, W)."""
    flat = buf.ravel()
    for r in range(ids.size):
        fid = ids[r]
        for i in range(starts[r], starts[r + 1]):  # a loop, not a slice: a slice per run costs twice the fill
            flat[i] = fid


@njit(cache=True, nogil=True, fastmath=True)
def _value_noise(table, u, v):
    """Smooth noise in [-1, 1]: the 256 x 256 lattice's values at the four corners of (u, v)'s cell, blended."""
    fu, fv = np.floor(u), np.floor(v)
    iu, iv = np.int32(fu) & 255, np.int32(fv) & 255
    tu, tv = u - fu, v - fv
    row, row1, iv1 = iu * 256, ((iu + 1) & 255) * 256, (iv + 1) & 255
    a, b = table[row + iv], table[row1 + iv]
    c, d = table[row + iv1], table[row1 + iv1]
    return (a + (b - a) * tu) * (ONE - tv) + (c + (d - c) * tu) * tv


@njit(cache=True, nogil=True, fastmath=True)
def _wave(t):
    """sin(2 pi t) to within 0.06, from two parabolas per period (the grain's rings need no libm sine)."""
    t = t - np.floor(t)  # [0, 1)
    s = ONE if t < HALF else -ONE
    t = t - HALF if t >= HALF else t  # [0, 0.5): one hump
    return s * (np.float32(16.0) * t * (HALF - t))


# fastmath without reassociation or approximate reciprocals: a run's vectorised loop then computes what the
# one-pixel-at-a-time arithmetic does (the texture's floor() boundaries fall on the same pixels)
RUN_MATH = {"nnan", "ninf", "nsz", "contract", "afn"}


# inline="always": a run's helpers compiled into their caller, without a call per run (the static scene at 256 px has
# about 1,200 runs; their calls cost 15 % of its shading). Inlined code takes its caller's fast-math flags, so every
# caller of these is compiled with RUN_MATH.
INLINE = dict(cache=True, nogil=True, fastmath=RUN_MATH, inline="always")


@njit(**INLINE)
def _run_pattern(kind, xn, x0, x1, pa, pby, pc, c0, c1, c2y, c3, c4, c5, c6y, c7, table, u, v, out):
    """out[x0:x1] = one face's texture pattern at a run of pixels x0..x1-1 of one row (pby, c2y, c6y: the row's
    terms; u, v: scratch). First the surface coordinates, then the pattern in one loop per texture kind, so that
    each loop vectorises; the arithmetic and its order are a lone pixel's: 1/depth = pa xn + pb yn + pc, then
    u = c0 + depth (c1 xn + c2 yn + c3), v likewise."""
    for i in range(x0, x1):
        z = ONE / max(pa * xn[i] + pby + pc, MIN_INV_DEPTH)
        u[i] = c0 + z * (c1 * xn[i] + c2y + c3)
        v[i] = c4 + z * (c5 * xn[i] + c6y + c7)
    if kind == NOISE:
        for i in range(x0, x1):
            out[i] = _value_noise(table, u[i], v[i])
    elif kind == STRIPES:
        for i in range(x0, x1):
            out[i] = ONE if (np.int32(np.floor(TWO * u[i])) & 1) == 0 else -ONE
    elif kind == CHECKER:
        for i in range(x0, x1):
            out[i] = ONE if ((np.int32(np.floor(u[i])) + np.int32(np.floor(v[i]))) & 1) == 0 else -ONE
    elif kind == DOTS:
        for i in range(x0, x1):
            du, dv = u[i] - np.floor(u[i]) - HALF, v[i] - np.floor(v[i]) - HALF
            out[i] = ONE if du * du + dv * dv < DOT_RADIUS_SQ else DOT_BACKGROUND
    elif kind == GRAIN:
        for i in range(x0, x1):
            out[i] = _wave(u[i] + GRAIN_WOBBLE * _value_noise(table, QUARTER * u[i], HALF * v[i]))
    else:
        out[x0:x1] = ZERO


@njit(**INLINE)
def _colour(k, r, g, b, value):
    """A pixel's RGB for its face's pattern value: lit colour times 1 + contrast x value, clipped to 0..255."""
    factor = ONE + k * value
    return (np.uint8(min(max(r * factor, ZERO), MAX_RGB)), np.uint8(min(max(g * factor, ZERO), MAX_RGB)),
            np.uint8(min(max(b * factor, ZERO), MAX_RGB)))  # fmt: skip


@njit(**INLINE)
def _two_colour_run(kind, y, x0, x1, pa, pby, pc, c0, c1, c2y, c3, c4, c5, c6y, c7, k, r, g, b, xn, u, v, rgb):
    """rgb[y, x0:x1] for a plain, striped or checkered face: its pattern is 0 or +-1, so its pixels take one of two
    colours, each computed once (exactly what the per-pixel arithmetic gives: 1 + k * +-1 and 1 + k * 0 round the
    same with or without a fused multiply-add). The surface coordinates are computed as _run_pattern does."""
    if kind == 0:
        r0, g0, b0 = _colour(k, r, g, b, ZERO)
        for i in range(x0, x1):
            rgb[y, i, 0], rgb[y, i, 1], rgb[y, i, 2] = r0, g0, b0
        return
    for i in range(x0, x1):
        z = ONE / max(pa * xn[i] + pby + pc, MIN_INV_DEPTH)
        u[i] = c0 + z * (c1 * xn[i] + c2y + c3)
        v[i] = c4 + z * (c5 * xn[i] + c6y + c7)
    r1, g1, b1 = _colour(k, r, g, b, ONE)
    r2, g2, b2 = _colour(k, r, g, b, -ONE)
    if kind == STRIPES:
        for i in range(x0, x1):
            even = (np.int32(np.floor(TWO * u[i])) & 1) == 0
            rgb[y, i, 0], rgb[y, i, 1], rgb[y, i, 2] = (r1, g1, b1) if even else (r2, g2, b2)
    else:  # CHECKER
        for i in range(x0, x1):
            even = ((np.int32(np.floor(u[i])) + np.int32(np.floor(v[i]))) & 1) == 0
            rgb[y, i, 0], rgb[y, i, 1], rgb[y, i, 2] = (r1, g1, b1) if even else (r2, g2, b2)


@njit(**INLINE)
def _shade_run(y, x, end, fid, planes, xn, yy, lit, texture, contrast, c, noise_table, u, v, pattern, rgb):
    """rgb[y, x:end] of a run of face fid in row y (yy: its normalised coordinate): the face's lit colour times
    1 + contrast x its texture's pattern. A run reads its face's tables once and its pattern in one loop."""
    kind = texture[fid]
    k, r, g, b = contrast[fid], lit[fid, 0], lit[fid, 1], lit[fid, 2]
    if kind == 0 or kind == STRIPES or kind == CHECKER:  # two colours at most: each computed once, then chosen
        _two_colour_run(kind, y, x, end, planes[fid, 0], planes[fid, 1] * yy, planes[fid, 2],
                        c[fid, 0], c[fid, 1], c[fid, 2] * yy, c[fid, 3],
                        c[fid, 4], c[fid, 5], c[fid, 6] * yy, c[fid, 7], k, r, g, b, xn, u, v, rgb)  # fmt: skip
        return
    _run_pattern(kind, xn, x, end, planes[fid, 0], planes[fid, 1] * yy, planes[fid, 2],
                 c[fid, 0], c[fid, 1], c[fid, 2] * yy, c[fid, 3],
                 c[fid, 4], c[fid, 5], c[fid, 6] * yy, c[fid, 7], noise_table, u, v, pattern)  # fmt: skip
    for i in range(x, end):
        factor = ONE + k * pattern[i]
        rgb[y, i, 0] = np.uint8(min(max(r * factor, ZERO), MAX_RGB))
        rgb[y, i, 1] = np.uint8(min(max(g * factor, ZERO), MAX_RGB))
        rgb[y, i, 2] = np.uint8(min(max(b * factor, ZERO), MAX_RGB))


# the same, called (not inlined) from shade_and_look_up, whose own arithmetic (depth) must stay exact
_shade_run_called = njit(cache=True, nogil=True, fastmath=RUN_MATH)(_shade_run.py_func)


@njit(cache=True, nogil=True, fastmath=RUN_MATH)
def shade_runs(starts, ids, planes, xn, yn, lit, texture, contrast, coefficients, noise_table, rgb):
    """RGB (H, W, 3) uint8 of a whole face-id buffer given as encode_runs' runs (a cached static scene): per pixel,
    its face's lit colour times 1 + contrast x its texture's pattern at the pixel's surface point. lit (faces, 3),
    texture, contrast and coefficients (faces, 8: texture_coefficients) are per face id."""
    width = rgb.shape[1]
    pattern, u, v = np.empty(width, np.float32), np.empty(width, np.float32), np.empty(width, np.float32)
    y, row_start = 0, 0
    for r in range(ids.size):
        start, stop, fid = starts[r], starts[r + 1], ids[r]
        while start < stop:  # a run in row-major order may span rows: shade it row by row
            while start >= row_start + width:
                y, row_start = y + 1, row_start + width
            x = start - row_start
            end = min(width, x + stop - start)
            if fid >= 1:
                _shade_run(y, x, end, fid, planes, xn, yn[y], lit, texture, contrast, coefficients, noise_table,
                           u, v, pattern, rgb)  # fmt: skip
            start += end - x


@njit(cache=True, nogil=True)  # fast-math lives in _shade_run only: the depth is exact float32 arithmetic
def shade_and_look_up(buf, planes, xn, yn, lit, texture, contrast, coefficients, noise_table, first_face, rgb,
                      face_inst, inst, counts, depth, far):  # fmt: skip
    """shade_runs() of the pixels of buf (H, W) whose face id is first_face or more (the others keep what rgb holds),
    and, per pixel of the whole buffer in the same pass: counts (instances + 1) of its face's instance (face_inst);
    inst (H, W) that instance and depth (H, W) from its face's plane (far where nothing is drawn), each only when it
    has the frame's shape (pass a (1, 1) array to skip it). Row by row, in runs of one face id."""
    height, width = buf.shape
    pattern, u, v = np.empty(width, np.float32), np.empty(width, np.float32), np.empty(width, np.float32)
    want_inst, want_depth = inst.shape[0] == height, depth.shape[0] == height
    for y in range(height):
        x = 0
        while x < width:
            fid = buf[y, x]
            end = x + 1
            while end < width and buf[y, end] == fid:
                end += 1
            if fid >= first_face:
                _shade_run_called(y, x, end, fid, planes, xn, yn[y], lit, texture, contrast, coefficients, noise_table,
                           u, v, pattern, rgb)  # fmt: skip
            k = face_inst[fid]
            counts[k] += end - x
            if want_inst:
                inst[y, x:end] = k
            if want_depth:
                _depth_run(y, x, end, fid, planes, xn, yn, far, depth)
            x = end


@njit(cache=True, nogil=True)
def _depth_run(y, x, end, fid, planes, xn, yn, far, depth):
    """depth[y, x:end] from face fid's plane, in exact float32 arithmetic (no fast-math: depth is pinned)."""
    pa, row = planes[fid, 0], planes[fid, 1] * yn[y]
    pc = planes[fid, 2]
    for i in range(x, end):
        inv = pa * xn[i] + row + pc
        depth[y, i] = ONE / max(inv, MIN_INV_DEPTH) if inv > 0 else far


@njit(cache=True, nogil=True)
def texture_coefficients(rows, t1, t2, origins, period, cam, rot, out):
    """Per face of rows (face ids; out (faces, 8) float32, its other rows untouched): the texture coordinates (u, v),
    in periods, as u = k0 + z (k1 xn + k2 yn + k3) of a pixel's normalised coordinates (xn, yn) and depth z: the
    surface point is cam + z (xn r0 + yn r1 + r2), rot's rows r, and u = (point - origin) . t1 / period (v likewise
    with t2)."""
    for i in rows:
        for col, axis in ((0, t1), (4, t2)):
            inv_period = 1.0 / period[i]
            k0 = 0.0
            for d in range(3):
                k0 += (cam[d] - origins[i, d]) * axis[i, d]
            out[i, col] = k0 * inv_period
            for r in range(3):
                dot = 0.0
                for d in range(3):
                    dot += axis[i, d] * rot[r, d]
                out[i, col + 1 + r] = dot * inv_period
