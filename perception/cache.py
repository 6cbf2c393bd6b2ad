"""Exact per-frame caches of perception output: an in-memory LRU per process, and an SQLite file on disk that every run
of a sweep shares.

Perception is frozen, so with YOLO detections and SAM or box masks a frame's detections are a pure function of its
pixels (and of the perception settings), and MiniThor renders the very same frame whenever an agent comes back to a
pose of the same object spawn: a FloorPlan has 25 ALFRED pose sets x ~100 reachable cells x 4 headings x 4 horizons.
One run re-meets about half of its frames; the next run of the same scene meets mostly frames an earlier run has
already perceived, which the disk cache hands back instead of running YOLO and SAM again.

Keys: `frame_key()`, a digest of the frame's bytes. The disk cache keeps one SQLite file per perception setting: the
file's name is a digest of `namespace`, everything the output depends on (weights' SHA-256, thresholds, mask source,
precision, device, package versions and the source of the perception code), so runs with other settings never share
entries. The output was checked to be independent of the batch a frame comes in and of the thread count
at 1 and 2 threads, in fp32 and bf16 (tests/test_perception.py); it can differ at float rounding between CPU kinds,
hence the CPU model in the namespace. Any edit of perception/yolo_sam.py starts a new cache file, and so does a new
DISK_FORMAT, the version of this file's stored layout.
"""

import hashlib
import struct
import zlib
from collections import OrderedDict
from pathlib import Path

import numpy as np

from envs.disk_store import SqliteStore, cache_dir

DISK_FORMAT = 2  # bump when pack_detection() or the file's layout changes (2: envs.disk_store's table)


def default_cache_dir() -> Path:
    """$THOR_PICKUP_CACHE, else $XDG_CACHE_HOME/thor-pickup/perception (~/.cache/thor-pickup/perception)."""
    return cache_dir("perception")


def frame_key(frame):
    """Exact cache key of a frame: a 128-bit BLAKE2 digest of its bytes and shape."""
    frame = np.ascontiguousarray(frame)
    return hashlib.blake2b(frame.data, digest_size=16, person=str(frame.shape).encode()[:16]).digest()


class DetectionCache:
    """Bounded LRU of per-frame detection dicts (masks bit-packed, ~2 KB per 128x128 mask), keyed by frame_key()."""

    def __init__(self, max_bytes=512 * 2**20):
        self.max_bytes, self.bytes, self.hits, self.lookups = int(max_bytes), 0, 0, 0
        self._items = OrderedDict()

    def __len__(self):
        return len(self._items)

    def get(self, key):
        self.lookups += 1
        item = self._items.get(key)
        if item is None:
            return None
        self.hits += 1
        self._items.move_to_end(key)
        d, shape, _ = item
        return dict(d, masks=np.unpackbits(d["masks"], axis=-1, count=shape[-1]).astype(bool).reshape(shape))

    def put(self, key, det):
        masks = np.asarray(det["masks"], bool)
        packed = dict(det, masks=np.packbits(masks, axis=-1))
        size = packed["masks"].nbytes + packed["boxes"].nbytes + packed["match"].nbytes + 256
        if key in self._items:
            self.bytes -= self._items.pop(key)[2]
        self._items[key] = (packed, masks.shape, size)
        self.bytes += size
        while self.bytes > self.max_bytes and self._items:
            self.bytes -= self._items.popitem(last=False)[1][2]

    def hit_rate(self):
        return self.hits / self.lookups if self.lookups else 0.0


def pack_detection(det) -> bytes:
    """A detection dict as compressed bytes: a header (N, T, H, W, the labels) and the arrays' raw bytes (masks
    bit-packed). Plain data: reading it back runs no pickle. ~20x faster to read than an .npz."""
    masks = np.asarray(det["masks"], bool)
    boxes, scores, match = det["boxes"], det["scores"], det["match"]
    if not (boxes.dtype == scores.dtype == np.float32 and match.dtype == bool):
        raise TypeError(
            f"want float32 boxes and scores and a bool match, got {boxes.dtype}, {scores.dtype}, {match.dtype}"
        )
    n, t = match.shape
    h, w = masks.shape[1:] if masks.ndim == 3 else (0, 0)
    labels = "\n".join(det["labels"]).encode()
    header = struct.pack("<5I", n, t, h, w, len(labels)) + labels
    body = [np.ascontiguousarray(a).tobytes() for a in (boxes, scores, match, np.packbits(masks, axis=-1))]
    return zlib.compress(header + b"".join(body), 1)


def unpack_detection(blob: bytes) -> dict:
    """pack_detection()'s inverse: the same arrays, dtypes and shapes; labels a list of str."""
    raw = zlib.decompress(blob)
    n, t, h, w, n_labels = struct.unpack_from("<5I", raw)
    at = struct.calcsize("<5I")
    labels = raw[at : at + n_labels].decode().split("\n") if n else []
    at += n_labels
    out = dict(labels=labels)
    for name, dtype, shape in (("boxes", np.float32, (n, 4)), ("scores", np.float32, (n,)), ("match", bool, (n, t))):
        a = np.frombuffer(raw, dtype, count=int(np.prod(shape)), offset=at).reshape(shape)
        out[name], at = a.copy(), at + a.nbytes
    packed = np.frombuffer(raw, np.uint8, offset=at).reshape(n, h, -1 if n and h else 0)
    out["masks"] = np.unpackbits(packed, axis=-1, count=w).astype(bool).reshape(n, h, w)
    return out


class DiskDetectionCache:
    """Detection dicts by frame_key() in `directory`/detections-<digest of namespace>.sqlite, an envs.disk_store
    SqliteStore that concurrent runs share (~0.6 KB a frame: 385k frames took 230 MB in the Table I sweep)."""

    def __init__(self, directory, namespace: dict, timeout=120.0):
        self.hits = self.lookups = 0
        self.store = SqliteStore(
            directory, "detections", namespace, DISK_FORMAT, what="perception cache",
            fix="or pass another --perception-cache-dir, or '' to run without one",
            fallback="perception goes on without it, with the same results", timeout=timeout,
        )  # fmt: skip
        self.path = self.store.path

    @property
    def failed(self):
        """The error that switched the cache off during a run, or None."""
        return self.store.failed

    def get_many(self, keys) -> dict:
        """{key: detection dict} for the keys that are stored."""
        keys = list(dict.fromkeys(keys))
        if not keys or self.failed:
            return {}
        self.lookups += len(keys)
        try:
            found = {k: unpack_detection(v) for k, v in self.store.get_many(keys).items()}
        except (zlib.error, struct.error, ValueError) as e:  # a damaged entry
            self.store.off(e)
            return {}
        self.hits += len(found)
        return found

    def put_many(self, items: dict) -> None:
        """Store {key: detection dict} in one transaction (a key another process stored first is kept as it is)."""
        if items and not self.failed:
            self.store.put_many({k: pack_detection(d) for k, d in items.items()})

    def __len__(self):
        return len(self.store)

    def size_mb(self) -> float:
        """The file's size with its write-ahead log, MB."""
        return self.store.size_mb()

    def hit_rate(self):
        return self.hits / self.lookups if self.lookups else 0.0
