"""What perception can name in a kitchen: the THOR object types a COCO-pretrained YOLOv5 would detect there, in one
list, with the groups the encoding's channels are made of (perception/encoding.py).

The paper's detector is YOLOv5 pre-trained on COCO, whose 80 classes include much of a kitchen besides the small things
an episode asks for: refrigerator, microwave, oven, sink, toaster, dining table, chair, bottle, vase, potted plant. So
the vocabulary is the 19 target types (TARGETS, the order of the MiniThor detector's first classes) and every THOR type
of FloorPlan1-20 that has a COCO class (THOR_TO_COCO), grouped as
  - target types: what an episode may ask for (envs.thor.DEFAULT_TARGETS);
  - other pickupables: the other small movable things COCO names (bottles, vases);
  - structure: the appliances and furniture that show the room (fridge, stove, sink, table, chairs, plants).
The project's MiniThor detector predicts THOR types directly (its classes are VOCABULARY, or TARGETS for the older
19-class detector); the official COCO detector (yolov5su.pt) goes through THOR_TO_COCO, so its "cup" counts for both Mug
and Cup, and types COCO lacks (THOR_WITHOUT_COCO: Bread, Egg, Pan, ...) are never detected by it.
"""

import functools

# the episode's target types (envs.thor.DEFAULT_TARGETS, tested equal), in the MiniThor detector's class order
TARGETS = (
    "Mug", "Apple", "Knife", "Bread", "Book", "Fork", "CellPhone", "Pot", "Cup", "Egg", "Tomato", "Potato",
    "Spatula", "Spoon", "ButterKnife", "Kettle", "Plate", "Bowl", "Pan",
)  # fmt: skip
OTHER_PICKUPABLES = ("Vase", "Bottle", "WineBottle", "Glassbottle", "SoapBottle", "SprayBottle")
STRUCTURE = (
    "Fridge", "Microwave", "Toaster", "StoveBurner", "Sink", "SinkBasin", "DiningTable", "Chair", "Stool", "HousePlant",
)  # fmt: skip
VOCABULARY = TARGETS + OTHER_PICKUPABLES + STRUCTURE  # the vocabulary detector's classes, in this order

# THOR objectType -> the COCO class the official detector gives it (the vocabulary's types that COCO has)
THOR_TO_COCO = {
    "Mug": "cup", "Cup": "cup", "Apple": "apple", "Knife": "knife", "ButterKnife": "knife", "Fork": "fork",
    "Spoon": "spoon", "Bowl": "bowl", "CellPhone": "cell phone", "Book": "book",
    "Vase": "vase", "Bottle": "bottle", "WineBottle": "bottle", "Glassbottle": "bottle", "SoapBottle": "bottle",
    "SprayBottle": "bottle",
    "Fridge": "refrigerator", "Microwave": "microwave", "Toaster": "toaster", "StoveBurner": "oven", "Sink": "sink",
    "SinkBasin": "sink", "DiningTable": "dining table", "Chair": "chair", "Stool": "chair", "HousePlant": "potted plant",
}  # fmt: skip
THOR_WITHOUT_COCO = tuple(t for t in VOCABULARY if t not in THOR_TO_COCO)  # target types only: Bread, Pot, Egg, ...

GROUPS = {
    "target_types": TARGETS,
    "pickupables": TARGETS + OTHER_PICKUPABLES,
    "structure": STRUCTURE,
    "vocabulary": VOCABULARY,
}


@functools.lru_cache(maxsize=None)  # called per detection and frame by the encoding: the same few labels
def label_types(label):
    """The THOR types a detector label stands for: every THOR type of that COCO class for a COCO name ("cup": Mug and
    Cup), else the label itself (a THOR type: the MiniThor detectors, ground truth)."""
    return tuple(t for t, coco in THOR_TO_COCO.items() if coco == label) or (label,)


@functools.lru_cache(maxsize=None)
def in_group(label, group):
    """Whether a detector label counts for a group of GROUPS (a COCO name: when one of its THOR types does)."""
    return any(t in GROUPS[group] for t in label_types(label))
