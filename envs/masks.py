"""Boxes from instance masks, as AI2-THOR's instance_detections2D gives them: shared by MiniThor's Event and the
pickup task's ground truth (envs/thor.py), so that --backend thor needs nothing of the stand-in simulator."""


def first_last_true(present):
    """The first and the last True index in each row of a 2-D bool array whose rows all hold a True."""
    return present.argmax(1), present.shape[1] - 1 - present[:, ::-1].argmax(1)
