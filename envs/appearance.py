"""MiniThor v2's look (issue 29): no single colour names a type, as in AI2-THOR.

What it mirrors: AI2-THOR ships several models and materials per type and randomizes them with its own actions,
`RandomizeMaterials` (each object a material of its kind; also walls, floors and counters) and `RandomizeLighting`
(brightness and colour per light). MiniThor's handlers of those actions (envs/minithor/actions.py) draw from here:

  - shapes that follow the type (SHAPES): round types are ellipsoids or cylinders, plates and pans discs, so a mask
    differs from its box; every shape is FACES_PER_OBJECT planar quads (padding quads have no area and are culled);
  - materials (MATERIALS): a colour and a procedural texture (plain, noise, stripes, checker, dots, grain); each
    type has several (TYPE_COLOURS), shared between types as real ones are (a red apple, a red tomato, a red mug);
    an object instance draws its own, with a little colour jitter;
  - structure materials for the floor, walls, ceiling and counters (STRUCTURE_COLOURS), textured;
  - lighting: an ambient and a key light (direction, brightness, colour), flat-shaded per face.

Everything is a table per face (colour, texture) and a per-pixel pattern from the surface point, so RGB is a
function of the same face-id buffer as depth and instance segmentation: they agree pixel for pixel. The renderer
(envs/raster.py) evaluates the textures per pixel, compiled; tests/test_raster.py holds their numpy reference.
"""

from __future__ import annotations

import colorsys
import functools
import math

import numpy as np

FACES_PER_OBJECT = 32  # the roundest shape's quads (an 8 x 4 ellipsoid); boxes and cylinders are padded
SPHERE_SEGMENTS = (8, 4)  # longitudes, latitudes
CYLINDER_SIDES = 10

SHAPES = {
    **dict.fromkeys(["Apple", "Tomato", "Potato", "Egg", "Lettuce"], "ellipsoid"),
    **dict.fromkeys(
        [
            "Mug",
            "Cup",
            "Pot",
            "Kettle",
            "SaltShaker",
            "PepperShaker",
            "SoapBottle",
            "WineBottle",
            "Glassbottle",
            "Vase",
            "PaperTowelRoll",
            "SprayBottle",
            "Bowl",
        ],
        "cylinder",
    ),  # fmt: skip
    **dict.fromkeys(["Plate", "Pan"], "disc"),
}  # every other type is a box

# name -> RGB; the colours types share
COLOURS = {
    "red": (190, 35, 35), "darkred": (125, 25, 30), "orange": (230, 120, 35), "yellow": (230, 195, 50),
    "cream": (230, 220, 185), "white": (238, 238, 232), "lightgrey": (185, 185, 190), "steel": (145, 150, 160),
    "darkgrey": (75, 75, 80), "black": (32, 32, 34), "brown": (115, 72, 40), "tan": (195, 155, 100),
    "green": (80, 160, 60), "darkgreen": (35, 90, 45), "blue": (45, 80, 190), "lightblue": (130, 180, 225),
    "purple": (120, 60, 150), "pink": (225, 130, 170), "teal": (40, 150, 140),
}  # fmt: skip
TEXTURES = ("plain", "noise", "stripes", "checker", "dots", "grain")

# type -> (colours it may have, textures it may have)
FRUIT, DISHES, METAL, PLASTIC = ("plain", "noise", "dots"), ("plain", "stripes", "dots", "checker"), ("plain", "grain"), TEXTURES  # fmt: skip
TYPE_COLOURS = {
    "Apple": (("red", "darkred", "green", "yellow"), FRUIT),
    "Tomato": (("red", "darkred", "orange"), FRUIT),
    "Potato": (("tan", "brown", "cream"), FRUIT),
    "Egg": (("cream", "white", "tan"), FRUIT),
    "Lettuce": (("green", "darkgreen", "yellow"), FRUIT),
    "Bread": (("tan", "brown", "cream", "orange"), ("noise", "grain")),
    "Mug": (("red", "blue", "white", "black", "green", "yellow"), DISHES),
    "Cup": (("white", "lightblue", "red", "lightgrey", "teal"), DISHES),
    "Bowl": (("white", "orange", "blue", "red", "green", "cream"), DISHES),
    "Plate": (("white", "cream", "lightblue", "lightgrey", "darkgrey"), DISHES),
    "Pot": (("darkgrey", "steel", "black", "red"), METAL),
    "Pan": (("black", "darkgrey", "steel", "brown"), METAL),
    "Kettle": (("steel", "white", "red", "black"), METAL),
    "Knife": (("steel", "lightgrey", "black"), METAL),
    "ButterKnife": (("steel", "lightgrey", "cream"), METAL),
    "Fork": (("steel", "lightgrey", "black"), METAL),
    "Spoon": (("steel", "lightgrey", "black"), METAL),
    "Spatula": (("black", "red", "steel", "green"), PLASTIC),
    "Ladle": (("steel", "black", "red"), METAL),
    "SaltShaker": (("white", "lightgrey", "steel"), DISHES),
    "PepperShaker": (("black", "darkgrey", "steel"), DISHES),
    "SoapBottle": (("teal", "blue", "pink", "white", "green"), PLASTIC),
    "DishSponge": (("yellow", "green", "pink", "blue"), ("noise", "dots")),
    "WineBottle": (("darkgreen", "darkred", "black"), ("plain", "stripes")),
    "Glassbottle": (("lightblue", "green", "teal"), ("plain", "stripes")),
    "Vase": (("purple", "blue", "white", "red"), DISHES),
    "CreditCard": (("yellow", "blue", "black", "red"), PLASTIC),
    "CellPhone": (("black", "darkgrey", "white"), ("plain", "checker")),
    "PaperTowelRoll": (("white", "cream"), ("plain", "dots", "stripes")),
    "Statue": (("yellow", "steel", "white", "brown"), ("plain", "noise")),
    "Book": (("darkred", "blue", "green", "purple", "tan"), ("plain", "stripes", "noise")),
    "SprayBottle": (("blue", "white", "teal"), PLASTIC),
    "Pen": (("blue", "black", "red"), ("plain",)),
    "Pencil": (("yellow", "red"), ("plain", "stripes")),
}
DEFAULT_COLOURS = (tuple(COLOURS), TEXTURES)
# what a structure may be made of: (RGB, texture, texture period in metres, contrast)
STRUCTURE_COLOURS = {
    "Floor": [((120, 80, 50), "grain", 0.12, 0.25), ((205, 160, 110), "grain", 0.15, 0.2),
              ((215, 210, 195), "checker", 0.4, 0.12), ((120, 120, 125), "noise", 0.1, 0.2),
              ((160, 95, 70), "checker", 0.3, 0.15)],
    "Wall": [((200, 205, 195), "noise", 0.2, 0.05), ((230, 225, 205), "plain", 1.0, 0.0),
             ((170, 190, 205), "noise", 0.25, 0.06), ((190, 205, 175), "stripes", 0.3, 0.05),
             ((225, 200, 185), "noise", 0.2, 0.05)],
    "Ceiling": [((235, 235, 235), "plain", 1.0, 0.0)],
    "Counter": [((225, 225, 220), "noise", 0.03, 0.18), ((60, 60, 65), "noise", 0.02, 0.35),
                ((175, 130, 85), "grain", 0.1, 0.2), ((200, 185, 160), "plain", 1.0, 0.0),
                ((120, 125, 120), "noise", 0.025, 0.3)],
}  # fmt: skip
RECEPTACLE_TEXTURE = ("noise", 0.05, 0.08)  # receptacles keep their colour, with a faint texture
OBJECT_PERIOD = (0.025, 0.06)  # the texture period of an object's material (metres), drawn per instance
OBJECT_CONTRAST = (0.1, 0.3)
COLOUR_JITTER = 0.1  # each channel scaled by 1 +- this, per instance
# the light before any RandomizeLighting: white, from above and to the side
AMBIENT_LEVEL, KEY_LEVEL = 0.62, 0.48  # a face turned from the key light gets the ambient, one facing it both
DEFAULT_LIGHT = dict(direction=(0.35, 0.85, 0.4), key=(KEY_LEVEL,) * 3, ambient=(AMBIENT_LEVEL,) * 3)


def _pad(corners, normals):
    """Quads (k, 4, 3) and normals (k, 3) padded to FACES_PER_OBJECT with area-less quads (normal 0: culled)."""
    n = FACES_PER_OBJECT - len(corners)
    corners = np.concatenate([corners, np.repeat(corners[:1, :1], n, 0).repeat(4, 1)])
    return corners, np.concatenate([normals, np.zeros((n, 3))])


def _place(local, centre, yaw):
    c, s = math.cos(math.radians(yaw)), math.sin(math.radians(yaw))
    rot = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])  # as minithor.geometry._box_corners
    return np.asarray(centre, float) + local @ rot.T, rot


def _quad_normals(quads, centre):
    """Outward unit normals of planar quads of a convex shape around centre (from the diagonals' cross product)."""
    n = np.cross(quads[:, 2] - quads[:, 0], quads[:, 3] - quads[:, 1])
    norm = np.linalg.norm(n, axis=1, keepdims=True)
    n = n / np.maximum(norm, 1e-12)
    outward = np.einsum("ij,ij->i", n, quads.mean(1) - centre) >= 0
    return np.where(outward[:, None], n, -n)


def ellipsoid_quads(size):
    """An ellipsoid of this (x, y, z) size around the origin as longitude x latitude quads (the poles' rows are
    triangles, a quad with a repeated corner)."""
    n_lon, n_lat = SPHERE_SEGMENTS
    lon = np.linspace(0, 2 * math.pi, n_lon + 1)
    lat = np.linspace(-math.pi / 2, math.pi / 2, n_lat + 1)
    pts = np.stack(
        [np.cos(lat)[:, None] * np.cos(lon), np.repeat(np.sin(lat)[:, None], n_lon + 1, 1), np.cos(lat)[:, None] * np.sin(lon)],
        -1,
    ) * (np.asarray(size) / 2)  # fmt: skip
    quads = [[pts[i, j], pts[i, j + 1], pts[i + 1, j + 1], pts[i + 1, j]] for i in range(n_lat) for j in range(n_lon)]
    return np.array(quads)


def cylinder_quads(size):
    """An upright cylinder of this (x, y, z) size around the origin: side quads and each cap as a fan of quads."""
    a = np.linspace(0, 2 * math.pi, CYLINDER_SIDES + 1)[:-1]
    rim = np.stack([np.cos(a) * size[0] / 2, np.zeros_like(a), np.sin(a) * size[2] / 2], 1)
    low, high = rim - (0, size[1] / 2, 0), rim + (0, size[1] / 2, 0)
    quads = [[low[k], low[(k + 1) % len(a)], high[(k + 1) % len(a)], high[k]] for k in range(len(a))]
    for cap in (low, high):
        quads += [[cap[0], cap[k], cap[k + 1], cap[min(k + 2, len(a) - 1)]] for k in range(1, len(a) - 1, 2)]
    return np.array(quads)


@functools.lru_cache(maxsize=None)
def _local_shape(shape, size):
    """A shape's quads and outward normals around the origin, padded to FACES_PER_OBJECT (kept per shape, size)."""
    local = ellipsoid_quads(size) if shape == "ellipsoid" else cylinder_quads(size)
    return _pad(local, _quad_normals(local, np.zeros(3)))


def shape_faces(object_type, centre, size, yaw):
    """The FACES_PER_OBJECT quads (F, 4, 3) and outward normals (F, 3) of an object of this type, size and yaw
    (degrees) centred at centre; None for a box (the caller draws its box, padded)."""
    shape = SHAPES.get(object_type)
    if shape is None:
        return None
    quads, normals = _local_shape(shape, tuple(float(x) for x in size))
    placed, rot = _place(quads.reshape(-1, 3), centre, yaw)
    return placed.reshape(-1, 4, 3), normals @ rot.T


def pad_box(corners, normals):
    """A box's 6 faces padded to FACES_PER_OBJECT."""
    return _pad(np.asarray(corners, float), np.asarray(normals, float))


# -- materials ----------------------------------------------------------------------------------------------------
def draw_object_material(object_type, rng):
    """One instance's material: (RGB float, texture index, period m, contrast)."""
    colours, textures = TYPE_COLOURS.get(object_type, DEFAULT_COLOURS)
    rgb = np.array(COLOURS[colours[rng.integers(len(colours))]], float)
    rgb = np.clip(rgb * (1 + rng.uniform(-COLOUR_JITTER, COLOUR_JITTER, 3)), 0, 255)
    texture = TEXTURES.index(textures[rng.integers(len(textures))])
    return rgb, texture, rng.uniform(*OBJECT_PERIOD), rng.uniform(*OBJECT_CONTRAST)


def draw_structure_material(structure, rng):
    """A floor, wall, ceiling or counter material: (RGB float, texture index, period m, contrast); rng None: the
    structure's first (its original)."""
    choices = STRUCTURE_COLOURS[structure]
    rgb, texture, period, contrast = choices[0 if rng is None else rng.integers(len(choices))]
    return np.array(rgb, float), TEXTURES.index(texture), period, contrast


def draw_lighting(rng, brightness=(0.5, 1.5), randomizeColor=True, hue=(0.0, 1.0), saturation=(0.5, 1.0),
                  synchronized=False):  # fmt: skip
    """RandomizeLighting's draw, AI2-THOR's arguments: a brightness (and with randomizeColor a colour of hue and
    saturation in these ranges, full value) for each of MiniThor's two lights, the key and the ambient one (one
    draw for both when synchronized), and a key direction (MiniThor's stand-in for AI2-THOR's fixed lamps)."""

    def one_light():
        b = rng.uniform(*brightness)
        rgb = (
            colorsys.hsv_to_rgb(rng.uniform(*hue) % 1.0, rng.uniform(*saturation), 1.0) if randomizeColor else (1, 1, 1)
        )
        return b * np.array(rgb)

    key = one_light()
    ambient = key if synchronized else one_light()
    azimuth, elevation = rng.uniform(0, 2 * math.pi), rng.uniform(math.radians(30), math.radians(80))
    direction = (math.cos(elevation) * math.sin(azimuth), math.sin(elevation), math.cos(elevation) * math.cos(azimuth))
    return dict(direction=direction, key=KEY_LEVEL * key, ambient=AMBIENT_LEVEL * ambient)


def face_light(normals, lighting):
    """Per face RGB light (n, 3): ambient plus the key light by max(0, n . direction); area-less faces get the
    ambient only."""
    lambert = np.maximum(normals @ np.asarray(lighting["direction"]), 0.0)
    return np.asarray(lighting["ambient"])[None] + lambert[:, None] * np.asarray(lighting["key"])[None]


# -- textures -----------------------------------------------------------------------------------------------------
NOISE_TABLE = np.random.default_rng(29).uniform(-1, 1, 256 * 256).astype(np.float32)  # value noise lattice, tiled


def tangents(normals):
    """Two unit surface axes per face normal (n, 3) -> (n, 3), (n, 3), for the texture coordinates."""
    helper = np.where(np.abs(normals[:, 1:2]) > 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    t1 = np.cross(normals, helper)
    t1 /= np.maximum(np.linalg.norm(t1, axis=1, keepdims=True), 1e-12)
    return t1, np.cross(normals, t1)
