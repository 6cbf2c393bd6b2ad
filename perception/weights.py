"""Which weights perception runs on, and how they are fetched and checked: the project's committed MiniThor weights
per task version (TASK_WEIGHTS), the official SAM checkpoints with their SHA-256, downloads with a clear message when
offline, one-line errors for a file that is not what it should be, and the digests that label every result."""

import hashlib
import os
import urllib.request
import warnings
import zipfile
from functools import lru_cache
from pathlib import Path

import torch

from envs.tasks import DEFAULT_TASK, TASKS

WEIGHTS_DIR = Path(__file__).resolve().parent / "weights"


# the project's MiniThor weights per task version (envs/tasks.py names the files): v1's stay for its archived results
TASK_WEIGHTS = {name: (str(WEIGHTS_DIR / t.detector), str(WEIGHTS_DIR / t.segmenter)) for name, t in TASKS.items()}
DEFAULT_YOLO_WEIGHTS, DEFAULT_SAM_CHECKPOINT = TASK_WEIGHTS[DEFAULT_TASK]


def task_weights(task, yolo_weights="", sam_checkpoint=""):
    """(detector, SAM checkpoint) a run of `task` uses: the flags' files where given, else the task's committed ones
    (TASK_WEIGHTS); the scripts and every tool that rebuilds a run's perception resolve them here."""
    yolo, sam = TASK_WEIGHTS[task]
    return yolo_weights or yolo, sam_checkpoint or sam


DEFAULT_SAM_TYPE = "mini"


OFFICIAL_YOLO_URL = "https://github.com/ultralytics/assets/releases/download/v8.4.0/{name}"


ZIP_MAGIC = b"PK\x03\x04"  # torch.save (and ultralytics) .pt files are zip archives


# Official SAM checkpoints. Meta names each file with the first 6 hex digits of its MD5; Meta's README gives no
# SHA-256, so the SHA-256 and sizes below are the values reported identically by several independent projects
# (e.g. micro-sam's _CHECKSUMS); both the SHA-256 and the MD5 prefix are checked.
SAM_CHECKPOINTS = {
    "vit_b": (
        "https://dl.fbaipublicfiles.com/segment_anything/sam_vit_b_01ec64.pth",
        "ec2df62732614e57411cdcf32a23ffdf28910380d03139ee0f4fcbe91eb8c912",
        375042383,
    ),
    "vit_l": (
        "https://dl.fbaipublicfiles.com/segment_anything/sam_vit_l_0b3195.pth",
        "3adcc4315b642a4d2101128f611684e8734c41232a17c648ed1693702a49a622",
        1249524607,
    ),
    "vit_h": (
        "https://dl.fbaipublicfiles.com/segment_anything/sam_vit_h_4b8939.pth",
        "a7bf3b02f3ebf1267aba913ff637d9a2d5c33d3173bb679e46d9f338c26f262e",
        2564550879,
    ),
}


SAM_CACHE = Path(os.environ.get("SAM_CACHE", Path.home() / ".cache" / "segment_anything"))


def sam_type_of(checkpoint):
    """The SAM architecture of a checkpoint from its file name: vit_b / vit_l / vit_h where the name says so (Meta's
    sam_vit_b_01ec64.pth, ...), else the project's "mini"."""
    name = Path(checkpoint).name if checkpoint else ""  # None: random init of the mini SAM
    return next((sam_type for sam_type in SAM_CHECKPOINTS if sam_type in name), "mini")


def is_online(timeout=2.0):
    if os.environ.get("YOLO_OFFLINE", "").lower() in ("1", "true"):
        return False
    try:
        urllib.request.urlopen("https://github.com", timeout=timeout)
        return True
    except Exception:
        return False


def torch_file_problem(path, kind):
    """What is wrong with a .pt file that did not load as `kind`, in a few words (for a one-line error)."""
    with open(path, "rb") as f:
        if f.read(4) != ZIP_MAGIC:
            return "not a torch .pt file (empty, corrupt, or another kind of file)"
    try:
        zipfile.ZipFile(path).close()
    except zipfile.BadZipFile:
        return "a truncated or corrupt .pt file"
    return f"not {kind} (a .pt file of something else)"


def load_torch_file(path, kind):
    """torch.load(path, weights_only=True) (tensors and plain values; loading runs no code), or a one-line
    ValueError naming the file and what is wrong with it."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # the weights-only unpickler warns about some foreign pickles
            return torch.load(path, map_location="cpu", weights_only=True)
    except Exception:
        raise ValueError(f"SAM checkpoint '{path}': {torch_file_problem(path, kind)}") from None


def load_sam_state(sam, state, path, kind):
    """sam.load_state_dict(state), or a one-line ValueError naming the file when the weights do not fit."""
    if not isinstance(state, dict) or not all(torch.is_tensor(v) for v in state.values()):
        raise ValueError(f"SAM checkpoint '{path}': not {kind} (not a dict of tensors)")
    try:
        sam.load_state_dict(state)
    except RuntimeError:
        missing, unexpected = sam.state_dict().keys() - state.keys(), state.keys() - sam.state_dict().keys()
        what = (
            f"{len(missing)} missing and {len(unexpected)} unexpected weights"
            if missing or unexpected
            else "weights of other shapes"
        )
        raise ValueError(f"SAM checkpoint '{path}': not {kind} ({what})") from None


def file_digests(path, algorithms=("sha256",), chunk=1 << 20):
    """Hex digests of a file, one per hashlib algorithm, in one read."""
    hashes = [hashlib.new(a) for a in algorithms]
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(chunk), b""):
            for h in hashes:
                h.update(block)
    return [h.hexdigest() for h in hashes]


def file_sha256(path):
    """The SHA-256 of a file, read once per process for each version of it (the run's label and the disk cache's
    namespace both need it, and an official SAM checkpoint is up to 2.4 GB)."""
    st = os.stat(path)
    return _sha256_of(os.path.realpath(path), st.st_size, st.st_mtime_ns)


@lru_cache(maxsize=16)
def _sha256_of(realpath, size, mtime_ns):
    return file_digests(realpath)[0]


def describe_weights(yolo_weights, sam_type, sam_checkpoint):
    """One line naming the weights in use by file name and SHA-256 prefix (a result's label: a file name alone does
    not say which version of the file ran), e.g. "yolo yolov5nu_minithor.pt sha256:1a2b3c4d5e6f; sam mini ..."."""

    def one(path):
        return (
            f"{Path(path).name} sha256:{file_sha256(path)[:12]}"
            if path and os.path.isfile(path)
            else f"{path or 'random init'}"
        )

    parts = [
        f"yolo {one(yolo_weights)}" if yolo_weights else "yolo none (gt detections)",
        f"sam {sam_type} {one(sam_checkpoint)}" if sam_type else "sam none (box or gt masks)",
    ]
    return "; ".join(parts)


def download_sam_checkpoint(sam_type, cache_dir=SAM_CACHE):
    """Path of the official checkpoint in the cache, downloading it (SHA-256 checked) when missing and online."""
    url, sha256, size = SAM_CHECKPOINTS[sam_type]
    path = Path(cache_dir) / Path(url).name
    if path.exists():
        return str(path)
    if not is_online():
        raise FileNotFoundError(
            f"SAM checkpoint {path.name} ({sam_type}, {size / 2**20:.0f} MiB) not found and offline: download {url} "
            f"(sha256 {sha256}) to {path} or pass --sam-checkpoint /path/to/{path.name}."
        )
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".partial")
    print(f"downloading {url} -> {path}")
    urllib.request.urlretrieve(url, tmp)
    got_sha256, got_md5 = file_digests(tmp, ("sha256", "md5"))
    md5_prefix = path.stem.split("_")[-1]
    if got_sha256 != sha256 or not got_md5.startswith(md5_prefix):
        tmp.unlink()
        raise RuntimeError(f"{url}: checksum mismatch (sha256 {got_sha256}, expected {sha256}); file removed")
    tmp.rename(path)
    return str(path)


def weights_record(yolo_weights, sam_type, sam_checkpoint, encoding, kept_types):
    """What a policy sees through: the detector and segmenter files (path and SHA-256; None where ground truth or
    filled boxes stand in), the encoding and the types it keeps. Saved in each perception checkpoint."""

    def one(path):
        return dict(path=str(path), sha256=file_sha256(path) if path and os.path.isfile(path) else None)

    return dict(
        yolo=one(yolo_weights) if yolo_weights else None,
        sam=dict(one(sam_checkpoint), type=sam_type) if sam_type else None,
        encoding=encoding,
        kept_types=list(kept_types),
    )


def weights_mismatch(saved, now):
    """One line naming what differs between a checkpoint's weights_record and the one the run would use now, and
    the fix; None when they agree (or the checkpoint predates the record)."""
    if not saved:
        return None
    for part, flag in (("yolo", "--yolo-weights"), ("sam", "--sam-checkpoint")):
        before, after = saved.get(part), now.get(part)
        if (before or {}).get("sha256") != (after or {}).get("sha256"):
            was = f"{before['path']} (sha256 {str(before['sha256'])[:12]})" if before else "none"
            would = f"{after['path']} (sha256 {str(after['sha256'])[:12]})" if after else "none"
            return (f"the policy was trained with {part} {was} but would now see through {would}: pass {flag} "
                    "with the file it was trained with, so that new default weights do not change what it sees")  # fmt: skip
    if saved["encoding"] != now["encoding"] or list(saved["kept_types"]) != list(now["kept_types"]):
        return (f"the policy was trained on --encoding {saved['encoding']} ({len(saved['kept_types'])} types) but "
                f"would now get {now['encoding']} ({len(now['kept_types'])} types): pass --encoding {saved['encoding']}")  # fmt: skip
    return None
