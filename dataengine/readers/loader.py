"""Training data loader: mixture-weighted 64-step chunks with multi-view frames, future frames, masks and
normalisation, read from converted datasets (and the `mixture.json` of `dataengine mix`).

One sample at step n of an episode (paper, Sections 4.1, 4.4, 4.5); V = 3 canonical views (primary,
wrist_left, wrist_right), H = W = `image_size` (default 224), D = 80, T = 64 (`chunk`):

    images          uint8   (V, 3, H, W)   the frame of each view at n (zeros where the view is missing)
    image_mask      bool    (V,)           the view exists in the dataset
    future_images   uint8   (V, 2, 3, H, W) frames at n + 32 and n + 64 (`future_offsets`)
    future_mask     bool    (V, 2)         q: the future frame exists (past the episode end: False, zeros)
    state           float32 (D,)           s_n, normalised; masked dims exactly 0
    state_mask      bool    (D,)
    actions         float32 (T, D)         X = a_n .. a_{n+T-1}, normalised; 0 where masked or padded
    action_mask     bool    (T, D)         the profile's action mask and not padding
    action_is_pad   bool    (T,)           steps past the episode end (LeRobot's convention)
    profile_id, embodiment_id  int64       indices into the mixture's profiles and embodiments
    control_hz      float32
    n               int64                  the step, for traceability with
    episode_uid     str                    the manifest row it came from
    task            str                    the language instruction
    embodiment      str                    the profile's embodiment name
    control         str                    its supervision kind (contract `control.supervision`)

`collate` stacks these into a batch (strings as lists); `make_dataloader` builds a torch DataLoader.
The manipulation / body split of the 80 dims is `SPLIT`, from the layout (58 + 22).

Normalisation (per profile and dim, from meta/normalization.json): q01/q99 -> [-1, 1] by default, or
mean/std; dims whose layout segment says `identity` (6-D rotation, gripper) pass through; masked dims are 0.
`denormalize` is the exact inverse on unmasked dims.

Video frames are decoded on demand: each worker keeps an LRU of open PyAV containers and seeks to the
keyframe before the wanted frame (our files have a keyframe every 2 frames), decodes forward to it and
resizes with OpenCV. Nothing is decoded from an episode's start per sample.
"""

from __future__ import annotations

import json
from collections import OrderedDict
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from dataengine.base import forksafe  # noqa: F401 - registers its fork hook
from dataengine.base.errors import EngineError
from dataengine.core.layout import canonical_layout
from dataengine.dataset.normalization import Normalizer, project_rotations  # noqa: F401  (the loader's public API)

VIEWS = ("primary", "wrist_left", "wrist_right")
CHUNK = 64
FUTURE = (32, 64)
_LAY = canonical_layout()
SPLIT = {"manipulation": slice(0, _LAY.group_slice("right").stop), "body": _LAY.group_slice("body")}


# --- datasets on disk ------------------------------------------------------------------------------------


@dataclass
class Episode:
    index: int
    uid: str
    length: int
    data: Path
    data_row: int  # the episode's first row in `data` (a packed file holds many episodes)
    videos: dict[str, tuple[Path, float]]  # view -> (file, from_timestamp)
    task: str
    masked: tuple[tuple[str, int], ...] = ()  # (state|action, slot) masked for this episode (manifest)

    def masks(self, state_mask: np.ndarray, action_mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The profile's masks less the slots masked for this episode alone (one suspect channel)."""
        if not self.masked:
            return state_mask, action_mask
        sm, am = state_mask.copy(), action_mask.copy()
        for feature, d in self.masked:
            (sm if feature == "state" else am)[d] = False
        return sm, am


@dataclass
class Profile:
    name: str
    root: Path
    embodiment: str
    fps: float
    episodes: list[Episode]
    state_norm: Normalizer
    action_norm: Normalizer
    state_mask: np.ndarray
    action_mask: np.ndarray
    control: str = ""  # the contract's supervision kind ("joint", "ee", ...), for the model's prompt
    normalization: dict | None = None  # meta/normalization.json as read (checkpoints embed it)


def open_profile(root: Path, mode: str = "quantile") -> Profile:
    from dataengine.dataset.meta import DatasetMeta

    ds = DatasetMeta(root)
    try:
        norm = ds.normalization
        eps = ds.episodes
        rows = ds.manifest_columns(["episode_uid", "episode_index", "status"])
    except EngineError as e:
        raise EngineError(f"{ds.root}: not a converted dataset with statistics ({e})") from None
    uid = {r["episode_index"]: r["episode_uid"] for r in rows if r["status"] == "retained"}
    masked = _masked_slots(ds)
    episodes = [
        Episode(
            e.index,
            uid.get(e.index, ""),
            e.length,
            e.data_path,
            e.data_row,
            {v: (span.path, span.from_timestamp) for v, span in e.videos.items() if v in VIEWS},
            e.task,
            masked.get(e.index, ()),
        )
        for e in eps
    ]
    prof = ds.profile
    return Profile(
        prof.name,
        ds.root,
        prof.embodiment,
        ds.fps,
        episodes,
        Normalizer(norm, "observation.state", mode),
        Normalizer(norm, "action", mode),
        prof.state_mask,
        prof.action_mask,
        str(prof.control.get("supervision", "")),
        norm,
    )


def _masked_slots(ds) -> dict[int, tuple[tuple[str, int], ...]]:
    """episode_index -> the slots the manifest masked for it (a dataset written before masking has none)."""
    try:
        rows = ds.manifest_columns(["episode_index", "status", "masked_slots"])
    except EngineError:
        return {}
    return {
        r["episode_index"]: tuple((m["feature"], int(m["slot"])) for m in json.loads(r["masked_slots"]))
        for r in rows
        if r["status"] == "retained" and r.get("masked_slots")
    }


class _LRU(OrderedDict):
    def __init__(self, size: int, opener, closer=None):
        super().__init__()
        self.size, self.opener, self.closer = size, opener, closer

    def get_or_open(self, key):
        if key in self:
            self.move_to_end(key)
            return self[key]
        value = self.opener(key)
        self[key] = value
        while len(self) > self.size:
            _, old = self.popitem(last=False)
            if self.closer:
                self.closer(old)
        return value


class FrameReader:
    """Frames by index from our AV1 files, through an LRU of open containers (one per worker)."""

    def __init__(self, size: int = 224, cache: int = 16):
        import av

        self.size = size
        self._av = av
        self.files = _LRU(cache, lambda p: av.open(str(p)), lambda c: c.close())
        self.decoded = 0  # frames decoded, for the benchmark

    def frames(self, path: Path, indices: list[int], fps: float, from_ts: float) -> dict[int, np.ndarray]:
        """{index: (3, size, size) uint8} for the wanted indices that exist (ascending decode)."""
        try:
            return self._frames(path, indices, fps, from_ts)
        except (OSError, EOFError, ValueError, self._av.error.FFmpegError) as e:  # damaged: name the file
            broken = self.files.pop(path, None)
            if broken is not None:
                broken.close()
            raise EngineError(f"{path}: cannot decode frames {sorted(set(indices))[:4]} ({e})") from None

    def _frames(self, path: Path, indices: list[int], fps: float, from_ts: float) -> dict[int, np.ndarray]:
        import cv2

        c = self.files.get_or_open(path)
        s = c.streams.video[0]
        out: dict[int, np.ndarray] = {}
        for k in sorted(set(indices)):
            target = int(round((from_ts + k / fps) / s.time_base))
            c.seek(target, stream=s, backward=True, any_frame=False)
            for frame in c.decode(s):
                self.decoded += 1
                if frame.pts is None or frame.pts < target - 1:
                    continue
                if abs(frame.pts - target) <= 1:
                    img = frame.to_ndarray(format="rgb24")
                    if img.shape[0] != self.size or img.shape[1] != self.size:
                        img = cv2.resize(img, (self.size, self.size), interpolation=cv2.INTER_AREA)
                    out[k] = np.ascontiguousarray(img.transpose(2, 0, 1))
                break
        return out


class _Rows:
    """Per-worker cache of episode arrays (state, action), read once per episode from the row groups that
    hold it."""

    def __init__(self, cache: int = 64):
        from dataengine.dataset.meta import EpisodeRows

        self.reader = EpisodeRows()
        self.cache = _LRU(cache, lambda key: self._read(*key))

    def _read(self, data: Path, data_row: int, length: int, index: int):
        from dataengine.dataset.meta import EpisodeMeta, vectors

        meta = EpisodeMeta(index, length, "", 0, 0, data, data_row, {})
        t = self.reader.read(meta, ["observation.state", "action"])
        return vectors(t, "observation.state"), vectors(t, "action")

    def get(self, ep: Episode):
        return self.cache.get_or_open((ep.data, ep.data_row, ep.length, ep.index))


class SampleBuilder:
    """Builds one sample (see the module docstring); holds the per-worker caches."""

    frame_reader = None  # a FrameReader class to use instead (benchmarks swap in a naive one)

    def __init__(self, profiles: list[Profile], image_size: int = 224, chunk: int = CHUNK, future=FUTURE):
        self.profiles, self.size, self.chunk, self.future = profiles, image_size, chunk, tuple(future)
        self.embodiments = sorted({p.embodiment for p in profiles})
        self._frames: FrameReader | None = None
        self._rows: _Rows | None = None

    def _caches(self):
        if self._frames is None:  # opened lazily: each DataLoader worker gets its own
            self._frames, self._rows = (self.frame_reader or FrameReader)(self.size), _Rows()
        return self._frames, self._rows

    def build(self, pi: int, ei: int, n: int) -> dict:
        p = self.profiles[pi]
        ep = p.episodes[ei]
        frames, rows = self._caches()
        st, ac = rows.get(ep)
        d, T, L = st.shape[1], self.chunk, ep.length
        steps = n + np.arange(T)
        pad = steps >= L
        chunk = np.zeros((T, d))
        chunk[~pad] = ac[steps[~pad]]
        smask, emask = ep.masks(p.state_mask, p.action_mask)
        amask = emask[None, :] & ~pad[:, None]
        actions = np.where(amask, p.action_norm.normalize(chunk), 0.0)
        V, S = len(VIEWS), self.size
        images = np.zeros((V, 3, S, S), dtype=np.uint8)
        future = np.zeros((V, len(self.future), 3, S, S), dtype=np.uint8)
        image_mask = np.zeros(V, dtype=bool)
        future_mask = np.zeros((V, len(self.future)), dtype=bool)
        for v, view in enumerate(VIEWS):
            if view not in ep.videos:
                continue
            path, from_ts = ep.videos[view]
            want = [n] + [n + f for f in self.future if n + f < L]
            got = frames.frames(path, want, p.fps, from_ts)
            if n in got:
                images[v], image_mask[v] = got[n], True
            for j, f in enumerate(self.future):
                if n + f in got:
                    future[v, j], future_mask[v, j] = got[n + f], True
        return {
            "images": images,
            "image_mask": image_mask,
            "future_images": future,
            "future_mask": future_mask,
            "state": p.state_norm.normalize(st[n], smask).astype(np.float32),
            "state_mask": smask.copy(),
            "actions": actions.astype(np.float32),
            "action_mask": amask,
            "action_is_pad": pad,
            "profile_id": np.int64(pi),
            "embodiment_id": np.int64(self.embodiments.index(p.embodiment)),
            "control_hz": np.float32(p.fps),
            "n": np.int64(n),
            "episode_uid": ep.uid,
            "task": ep.task,
            "embodiment": p.embodiment,
            "control": p.control,
        }


# --- datasets ---------------------------------------------------------------------------------------------


def _torch_dataset_bases():
    from torch.utils.data import Dataset, IterableDataset

    return Dataset, IterableDataset


def _profiles_from(source, mode: str) -> tuple[list[Profile], np.ndarray]:
    """Datasets (one or more dataset directories), a mixture.json or a built corpus's directory -> profiles
    and their probabilities."""
    paths = [Path(s) for s in (source if isinstance(source, (list, tuple)) else [source])]
    if len(paths) == 1 and (paths[0] / "corpus.json").is_file():  # a built corpus: its mixture
        paths = [paths[0] / "mixture.json"]
    if len(paths) == 1 and paths[0].suffix == ".json":
        try:
            mix = json.loads(paths[0].read_text())
        except (OSError, ValueError) as e:
            raise EngineError(f"{paths[0]}: cannot read the mixture ({e})") from None
        profiles = [open_profile(Path(q["dataset"]), mode) for q in mix["profiles"]]
        probs = np.array([q["probability"] for q in mix["profiles"]], dtype=np.float64)
    else:
        profiles = [open_profile(p, mode) for p in paths]
        hours = np.array([sum(e.length for e in p.episodes) / p.fps for p in profiles])
        probs = hours / hours.sum() if hours.sum() else np.full(len(profiles), 1 / max(len(profiles), 1))
    for p in profiles:
        if not p.episodes:
            raise EngineError(f"{p.root}: profile {p.name} has no episodes to sample")
    return profiles, probs / probs.sum()


class EpisodeDataset(_torch_dataset_bases()[0]):
    """Map-style: every (profile, episode, n) of the datasets, in order; for evaluation and inspection."""

    def __init__(self, source, image_size: int = 224, mode: str = "quantile", chunk: int = CHUNK):
        self.profiles, _ = _profiles_from(source, mode)
        self.builder = SampleBuilder(self.profiles, image_size, chunk)
        self.index = [
            (pi, ei, ep.length) for pi, p in enumerate(self.profiles) for ei, ep in enumerate(p.episodes)
        ]
        self.offsets = np.cumsum([0] + [n for _, _, n in self.index])

    def __len__(self) -> int:
        return int(self.offsets[-1])

    def locate(self, i: int) -> tuple[int, int, int]:
        if not 0 <= i < len(self):
            raise IndexError(i)
        k = int(np.searchsorted(self.offsets, i, side="right") - 1)
        pi, ei, _ = self.index[k]
        return pi, ei, int(i - self.offsets[k])

    def __getitem__(self, i: int) -> dict:
        return self.builder.build(*self.locate(i))


class MixtureIterableDataset(_torch_dataset_bases()[1]):
    """An endless stream following the mixture: profile by its probability, episode by its number of valid
    start frames, then n uniformly. One global sequence is drawn from (seed, epoch); stream s of
    S = world_size x num_workers takes its elements s, s + S, s + 2S, ..., so ranks and workers are disjoint,
    deterministic, and together are exactly the single-process stream."""

    BLOCK = 4096

    def __init__(
        self,
        source,
        seed: int = 0,
        epoch: int = 0,
        rank: int = 0,
        world_size: int = 1,
        image_size: int = 224,
        mode: str = "quantile",
        chunk: int = CHUNK,
        limit: int | None = None,
        holdout: float = 0.0,
    ):
        self.profiles, self.probs = _profiles_from(source, mode)
        self.builder = SampleBuilder(self.profiles, image_size, chunk)
        self.seed, self.epoch, self.rank, self.world = seed, epoch, rank, world_size
        self.limit = limit  # samples per stream (None: endless)
        if not 0.0 <= holdout < 1.0:
            raise ValueError(f"holdout {holdout}: a fraction of each dataset's episodes in [0, 1)")
        self.holdout = holdout
        self._ep_p = []
        for p in self.profiles:
            w = np.array([e.length for e in p.episodes], dtype=np.float64)
            w[len(w) - self.held_out_count(len(w)) :] = 0.0  # never drawn
            self._ep_p.append(w / w.sum())

    def held_out_count(self, episodes: int) -> int:
        """How many of a dataset's episodes are held out: the last floor(holdout x n), at most n - 1."""
        return min(int(self.holdout * episodes), episodes - 1)

    def held_out(self) -> list[tuple[int, int]]:
        """(profile, episode) of every held-out episode: the last ones of each dataset, in its order."""
        out = []
        for pi, p in enumerate(self.profiles):
            n = len(p.episodes)
            out += [(pi, ei) for ei in range(n - self.held_out_count(n), n)]
        return out

    def set_epoch(self, epoch: int) -> None:
        self.epoch = epoch

    def draws(self, stream: int, streams: int):
        """(profile, episode, n) of one stream, without building samples."""
        rng = np.random.default_rng([self.seed, self.epoch])
        produced = 0
        pos = 0
        while self.limit is None or produced < self.limit:
            u = rng.random((self.BLOCK, 3))  # one block of the global sequence: every stream draws it alike
            mine = np.flatnonzero((pos + np.arange(self.BLOCK)) % streams == stream)
            pos += self.BLOCK
            cum = np.cumsum(self.probs)
            for k in mine:
                pi = min(int(np.searchsorted(cum, u[k, 0], side="right")), len(self.profiles) - 1)
                w = self._ep_p[pi]
                ei = min(int(np.searchsorted(np.cumsum(w), u[k, 1], side="right")), len(w) - 1)
                n = min(
                    int(u[k, 2] * self.profiles[pi].episodes[ei].length),
                    self.profiles[pi].episodes[ei].length - 1,
                )
                yield pi, ei, n
                produced += 1
                if self.limit is not None and produced >= self.limit:
                    return

    def _stream(self) -> tuple[int, int]:
        from torch.utils.data import get_worker_info

        wi = get_worker_info()
        nw, w = (wi.num_workers, wi.id) if wi is not None else (1, 0)
        return self.rank * nw + w, self.world * nw

    def __iter__(self):
        stream, streams = self._stream()
        for pi, ei, n in self.draws(stream, streams):
            yield self.builder.build(pi, ei, n)


def collate(samples: list[dict]) -> dict:
    """Stack a list of samples into a batch of tensors; strings become lists."""
    import torch

    out = {}
    for key in samples[0]:
        values = [s[key] for s in samples]
        if isinstance(values[0], str):
            out[key] = values
        else:
            out[key] = torch.from_numpy(np.stack(values))
    return out


SOCKET_ROOM = 107 - 40  # AF_UNIX paths hold 107 bytes; multiprocessing's `pymp-XXXX/listener-XXXX` adds ~40


def _long_tempdir() -> bool:
    import tempfile

    return len(tempfile.gettempdir()) > SOCKET_ROOM


def _worker_start_method() -> str:
    """forkserver, or spawn where the temporary directory's path is too long for forkserver's Unix socket:
    a cluster job's long TMPDIR."""
    return "spawn" if _long_tempdir() else "forkserver"


def _short_worker_tempdir(_worker_id: int) -> None:
    """A worker sends its tensors' file descriptors through a Unix socket under its temporary directory:
    under a long TMPDIR it keeps that socket under /tmp."""
    import tempfile

    tempfile.tempdir = "/tmp"


def make_dataloader(
    source,
    batch_size: int = 8,
    num_workers: int = 2,
    seed: int = 0,
    epoch: int = 0,
    rank: int = 0,
    world_size: int = 1,
    image_size: int = 224,
    mode: str = "quantile",
    pin_memory: bool = False,
    prefetch_factor: int | None = 2,
    limit: int | None = None,
):
    """A DataLoader over MixtureIterableDataset (a mixture.json or dataset directories)."""
    from torch.utils.data import DataLoader

    ds = MixtureIterableDataset(source, seed, epoch, rank, world_size, image_size, mode, limit=limit)
    return DataLoader(
        ds,
        batch_size=batch_size,
        num_workers=num_workers,
        collate_fn=collate,
        pin_memory=pin_memory,
        prefetch_factor=prefetch_factor if num_workers > 0 else None,
        persistent_workers=num_workers > 0,
        multiprocessing_context=_worker_start_method() if num_workers > 0 else None,
        worker_init_fn=_short_worker_tempdir if num_workers > 0 and _long_tempdir() else None,
    )
