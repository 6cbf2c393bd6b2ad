"""The pickupable object types (their sizes, colours and where their pose sits), AI2-THOR's objectIds and
the segmentation colour of an id."""

import hashlib

# pickupable types: (width x, height y, depth z) in metres, RGB, and whether the pose is the box centre (else bottom)
OBJECTS = {
    "Apple": ((0.09, 0.09, 0.09), (200, 30, 30), True),
    "Tomato": ((0.08, 0.07, 0.08), (240, 70, 40), True),
    "Potato": ((0.10, 0.07, 0.07), (150, 110, 60), True),
    "Egg": ((0.05, 0.06, 0.05), (250, 240, 210), True),
    "Lettuce": ((0.16, 0.16, 0.16), (90, 200, 60), True),
    "Bread": ((0.30, 0.12, 0.13), (215, 160, 90), True),
    "Mug": ((0.10, 0.10, 0.10), (40, 90, 220), False),
    "Cup": ((0.08, 0.10, 0.08), (120, 200, 240), False),
    "Bowl": ((0.15, 0.07, 0.15), (250, 150, 20), False),
    "Plate": ((0.25, 0.03, 0.25), (245, 245, 245), False),
    "Pot": ((0.30, 0.20, 0.30), (70, 70, 80), False),
    "Pan": ((0.30, 0.05, 0.45), (25, 25, 25), False),
    "Kettle": ((0.20, 0.25, 0.20), (190, 190, 200), False),
    "Knife": ((0.03, 0.02, 0.30), (160, 170, 180), True),
    "ButterKnife": ((0.02, 0.015, 0.22), (210, 200, 150), True),
    "Fork": ((0.03, 0.015, 0.19), (130, 130, 230), True),
    "Spoon": ((0.03, 0.015, 0.18), (230, 130, 230), True),
    "Spatula": ((0.06, 0.02, 0.30), (250, 90, 160), True),
    "Ladle": ((0.08, 0.03, 0.30), (120, 60, 160), True),
    "SaltShaker": ((0.04, 0.10, 0.04), (225, 225, 190), False),
    "PepperShaker": ((0.04, 0.10, 0.04), (60, 40, 30), False),
    "SoapBottle": ((0.07, 0.18, 0.07), (30, 170, 130), False),
    "DishSponge": ((0.10, 0.04, 0.06), (250, 230, 40), False),
    "WineBottle": ((0.08, 0.32, 0.08), (20, 90, 40), False),
    "Glassbottle": ((0.08, 0.25, 0.08), (110, 220, 190), False),
    "Vase": ((0.12, 0.25, 0.12), (150, 60, 200), False),
    "CreditCard": ((0.08, 0.01, 0.05), (255, 200, 0), False),
    "CellPhone": ((0.07, 0.015, 0.14), (10, 10, 60), False),
    "PaperTowelRoll": ((0.12, 0.25, 0.12), (235, 235, 255), False),
    "Statue": ((0.10, 0.25, 0.10), (200, 170, 40), False),
    "Book": ((0.20, 0.04, 0.25), (160, 20, 80), False),
    # in FloorPlan8, 13, 17 and 23 only (so FloorPlan1-4's v1 frames are unchanged)
    "SprayBottle": ((0.08, 0.25, 0.08), (40, 140, 200), False),
    "Pen": ((0.015, 0.015, 0.14), (30, 30, 160), True),
    "Pencil": ((0.01, 0.01, 0.17), (240, 200, 30), True),
}
DEFAULT_OBJECT = ((0.10, 0.10, 0.10), (255, 0, 255), True)


def object_id(object_type, x, y, z):
    """AI2-THOR's objectId: `Mug|-00.67|+00.77|-00.84` (sign always, two digits before the point)."""
    return f"{object_type}|{x:+06.2f}|{y:+06.2f}|{z:+06.2f}"


def _seg_colour(object_id_):
    return tuple(hashlib.md5(object_id_.encode()).digest()[:3])
