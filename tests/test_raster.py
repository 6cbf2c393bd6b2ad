"""MiniThor v2's compiled renderer (envs/raster.py): coverage and depth order on hand-made polygons, the near-plane
clip, and its per-pixel shading against a numpy reference of the same texture definitions (below) on a real frame."""

import numpy as np

from envs import appearance, minithor, minithor_tools, raster
from envs.minithor import Controller

# an 8 x 8 frame at a 90-degree field of view: f = (8 / 2) / tan(45) = 4
SIZE, F = 8, 4.0
XN = ((np.arange(SIZE) + 0.5 - SIZE / 2) / F).astype(np.float32)
YN = (-(np.arange(SIZE) + 0.5 - SIZE / 2) / F).astype(np.float32)


def square(x0, x1, y0, y1, z):
    """A camera-space quad at depth z facing the camera (normal -z), and its inverse-depth plane."""
    quad = np.array([[[x0, y0, z], [x1, y0, z], [x1, y1, z], [x0, y1, z]]], float)
    planes, front = minithor._planes(quad, np.array([[0.0, 0.0, -1.0]]), np.zeros(3), np.eye(3))
    assert front.all()
    return quad, planes.astype(np.float32)


def draw(quads, planes, buf=None):
    buf = np.zeros((SIZE, SIZE), np.int32) if buf is None else buf
    all_planes = np.concatenate([np.zeros((1, 3), np.float32), *planes])
    ids = np.arange(1, len(quads) + 1, dtype=np.int32)
    written = raster.draw_polygons(buf, all_planes, np.concatenate(quads), ids, XN, YN, F, minithor.NEAR)
    return buf, written


# -- the numpy reference of raster.shade_runs and raster.texture_coefficients: whole-array, written independently ---------
def _value_noise(u, v):
    """Smooth noise in [-1, 1]: the lattice values (NOISE_TABLE) at the four corners of (u, v)'s cell, blended."""
    fu, fv = np.floor(u), np.floor(v)
    iu, iv = fu.astype(np.int64) & 255, fv.astype(np.int64) & 255
    fu, fv = u - fu, v - fv
    row, row1 = iu * 256, ((iu + 1) & 255) * 256
    iv1 = (iv + 1) & 255
    a, b = appearance.NOISE_TABLE[row + iv], appearance.NOISE_TABLE[row1 + iv]
    c, d = appearance.NOISE_TABLE[row + iv1], appearance.NOISE_TABLE[row1 + iv1]
    return (a + (b - a) * fu) * (1 - fv) + (c + (d - c) * fu) * fv


SIGNS = np.array([1.0, -1.0], np.float32)


def wave(t):
    """sin(2 pi t) to within 0.06 (float32) from two parabolas per period: the grain's rings, with no libm sine."""
    t = (t - np.floor(t)).astype(np.float32)
    hump = np.where(t >= 0.5, t - np.float32(0.5), t)
    return np.where(t < 0.5, np.float32(1.0), np.float32(-1.0)) * (np.float32(16.0) * hump * (np.float32(0.5) - hump))


def pattern(texture, u, v):
    """The texture's value in [-1, 1] (float32) at surface coordinates (u, v), in periods."""
    name = appearance.TEXTURES[texture]
    if name == "noise":
        return _value_noise(u, v)
    if name == "stripes":
        return SIGNS[(np.floor(2 * u).astype(np.int64) & 1)]
    if name == "checker":
        return SIGNS[(np.floor(u).astype(np.int64) + np.floor(v).astype(np.int64)) & 1]
    if name == "dots":
        du, dv = u - np.floor(u) - 0.5, v - np.floor(v) - 0.5
        return np.where(du * du + dv * dv < 0.09, np.float32(1.0), np.float32(-0.3))
    if name == "grain":
        return wave(u + 0.8 * _value_noise(0.25 * u, 0.5 * v))
    return np.zeros_like(u)


def texture_coefficients(t1, t2, origins, period, cam, rot):
    """Per face (n, 8): the texture coordinates (u, v), in periods, as u = k0 + z (k1 xn + k2 yn + k3) of a pixel's
    normalised coordinates (xn, yn) and depth z: the surface point is cam + z (xn r0 + yn r1 + r2), rot's rows r,
    and u = (point - origin) . t1 / period (v likewise with t2)."""
    out = np.empty((len(t1), 8), np.float32)
    for col, axis in ((0, t1), (4, t2)):
        out[:, col] = (cam @ axis.T - np.einsum("ij,ij->i", origins, axis)) / period
        out[:, col + 1 : col + 4] = (axis @ rot.T) / period[:, None]
    return out


def textured_rgb(lit, texture, contrast, coefficients, ids, depth, xn, yn):
    """RGB (m, 3) uint8 of m pixels of face ids at depth, normalised coordinates (xn, yn): the face's lit colour
    times 1 + contrast x its texture's pattern at the pixel's surface point."""
    factor = np.ones(len(ids), np.float32)
    kinds = np.take(texture, ids)
    textured = np.flatnonzero(kinds)  # 0 is plain
    if len(textured):
        f, z, x, y = np.take(ids, textured), depth[textured], xn[textured], yn[textured]
        c = np.take(coefficients, f, axis=0)
        u = c[:, 0] + z * (c[:, 1] * x + c[:, 2] * y + c[:, 3])
        v = c[:, 4] + z * (c[:, 5] * x + c[:, 6] * y + c[:, 7])
        kind_of = kinds[textured]
        value = np.zeros(len(f), np.float32)
        for k in np.flatnonzero(np.bincount(kind_of, minlength=len(appearance.TEXTURES))):
            sel = np.flatnonzero(kind_of == k)
            value[sel] = pattern(k, u[sel], v[sel]) if len(sel) < len(f) else pattern(k, u, v)
        factor[textured] = 1.0 + np.take(contrast, f) * value
    out = np.take(lit, ids, axis=0) * factor[:, None]
    return np.clip(out, 0, 255).astype(np.uint8)


def test_a_square_covers_the_pixels_whose_centres_it_holds():
    # x, y in [-1, 1] at z = 2 project to u, v in [2, 6]: pixel centres 2.5 .. 5.5, so columns and rows 2..5
    quad, plane = square(-1, 1, -1, 1, 2.0)
    buf, written = draw([quad], [plane])
    expected = np.zeros((SIZE, SIZE), np.int32)
    expected[2:6, 2:6] = 1
    assert written == 16 and (buf == expected).all()
    # plane: 1/depth = c everywhere on a fronto-parallel face
    assert np.allclose(plane, [[0.0, 0.0, 0.5]])


def test_the_nearer_face_wins_whatever_the_drawing_order():
    far, far_plane = square(-1, 1, -1, 1, 2.0)  # columns/rows 2..5
    near, near_plane = square(0, 2, 0, 2, 1.0)  # u, v in [4, 12] -> columns 4..7, rows 0..3 (v = 4 - 4y)
    for order in ((0, 1), (1, 0)):
        quads, planes = [[far, near][k] for k in order], [[far_plane, near_plane][k] for k in order]
        buf, _ = draw(quads, planes)
        near_id = order.index(1) + 1
        far_id = order.index(0) + 1
        assert (buf[0:4, 4:8] == near_id).all()
        assert (buf[4:6, 2:6] == far_id).all() and (buf[2:4, 2:4] == far_id).all()
        assert (buf == 0).sum() == 64 - 16 - 16 + 4  # the two squares overlap on rows 2..3, columns 4..5


def test_a_polygon_through_the_near_plane_is_clipped_not_dropped():
    # a floor quad from behind the camera to 3 m ahead, 1 m below: it covers the frame's lower rows
    quad = np.array([[[-5, -1, -1.0], [5, -1, -1.0], [5, -1, 3.0], [-5, -1, 3.0]]])
    planes, front = minithor._planes(quad, np.array([[0.0, 1.0, 0.0]]), np.zeros(3), np.eye(3))
    assert front.all()
    buf, _ = draw([quad], [planes.astype(np.float32)])
    # a pixel row is covered where its ray meets y = -1 within 3 m: yn <= -1/3 (rows with centre v >= 4 + 4/3)
    covered_rows = np.flatnonzero(buf.any(1))
    assert covered_rows.tolist() == [5, 6, 7] and buf[5:].all()


def test_shading_matches_the_numpy_reference_on_a_v2_frame():
    c = Controller(scene="FloorPlan1", width=96, height=96, minithorVersion="v2")
    c.step(action="TeleportFull", **minithor_tools.busiest_pose(c, tries=20))  # objects of many materials in view
    c.step(action="RandomizeMaterials")
    buf, planes, cam = c._render()
    frame = c.last_event.frame
    _, rot = minithor._camera(c._position, c._yaw, c._horizon)
    lit, t1, t2, origins = c._look_tables()
    m = c._materials
    coefficients = texture_coefficients(t1, t2, origins, m["period"], cam, rot)
    inv = c._inv_depth(buf, planes).ravel()
    xn = np.broadcast_to(c._xn[None, :], buf.shape).ravel()
    yn = np.broadcast_to(c._yn, buf.shape).ravel()
    reference = textured_rgb(lit, m["texture"], m["contrast"], coefficients, buf.ravel(),
                                        1.0 / np.maximum(inv, 1e-6), xn, yn).reshape(frame.shape)  # fmt: skip
    assert len(np.unique(m["texture"][buf])) >= 4  # several textures in view, so the test sees them
    difference = np.abs(frame.astype(int) - reference)
    assert difference.max() <= 1 and (difference > 0).mean() < 0.01  # float32 rounding at a truncation


def test_compiled_texture_coefficients_match_the_reference():
    rng = np.random.default_rng(0)
    normals = rng.normal(size=(40, 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    t1, t2 = appearance.tangents(normals)
    origins, period = rng.normal(size=(40, 3)), rng.uniform(0.02, 0.4, 40).astype(np.float32)
    cam, rot = minithor._camera(np.array([1.0, 0.9, -2.0]), 90.0, 30.0)
    out = np.empty((40, 8), np.float32)
    raster.texture_coefficients(np.arange(40), t1, t2, origins, period, cam, rot, out)
    assert np.allclose(out, texture_coefficients(t1, t2, origins, period, cam, rot), rtol=1e-5, atol=1e-5)
    some = np.full((40, 8), -7.0, np.float32)  # only the rows asked for are written
    raster.texture_coefficients(np.array([3, 5]), t1, t2, origins, period, cam, rot, some)
    assert (some[[3, 5]] == out[[3, 5]]).all() and (np.delete(some, [3, 5], 0) == -7.0).all()


def test_a_buffer_round_trips_through_its_runs():
    buf = np.array([[1, 1, 2], [2, 2, 0]], np.int32)  # row-major: 1 1 | 2 2 2 | 0 (a run may span rows)
    starts, ids = raster.encode_runs(buf)
    assert starts.tolist() == [0, 2, 5, 6] and ids.tolist() == [1, 2, 0] and ids.dtype == np.int16
    out = np.full_like(buf, -1)
    raster.decode_runs(starts, ids, out)
    assert (out == buf).all()


def test_the_static_scenes_are_kept_as_runs_within_the_byte_budget(monkeypatch):
    c = Controller(scene="FloorPlan1", width=64, height=64, minithorVersion="v2")
    cache = c._cache
    cache.clear()
    cache.nbytes = 0
    for action in ("RotateLeft", "LookDown", "RotateLeft", "LookUp"):
        c.step(action=action)
    entries = list(cache.values())
    assert len(entries) >= 3 and cache.nbytes == sum(a.nbytes for entry in entries for a in entry)  # runs, planes
    # each entry decodes to the pose's static buffer; over budget, the least recently used go first
    buf, _ = c._static()
    assert buf.dtype == np.int32 and buf.shape == (64, 64) and (buf > 0).any()
    newest = next(reversed(cache))
    monkeypatch.setattr(minithor.render, "CACHE_BYTES", 1)
    c.step(action="RotateRight")  # a pose already seen: a hit, nothing added
    c.step(action="MoveAhead")
    assert len(cache) == 1 and next(iter(cache)) != newest  # only the newest pose's runs stay
    assert cache.nbytes == sum(a.nbytes for entry in cache.values() for a in entry)
