"""The training mixture over profiles (paper, Section 5): p~_i = h_i ** alpha, p = CapNorm(p~; cap).

A profile is one converted dataset (one source subset with one embodiment and control configuration); h_i
is its cleaned hours, from what was written. CapNorm normalises, caps every probability at `cap` and gives
the excess to the uncapped profiles in proportion to their weights, until none exceeds the cap. It is
computed exactly by water-filling: with the profiles sorted by weight, the capped set is a prefix, and the
uncapped ones share 1 - |capped| * cap in proportion to their weights.

`mixture.json` is what a training job consumes: per profile its dataset, embodiment, hours, episodes and
frames, raw weight, probability, whether it is capped, its stats and normalisation files and contract sha256,
and a sha256 over all of it.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np

from dataengine.base.errors import EngineError


class MixtureError(EngineError):
    """An impossible mixture (e.g. a cap below 1 / number of profiles); usage error, exit 2."""


def capnorm(weights, cap: float) -> tuple[np.ndarray, np.ndarray]:
    """(probabilities, capped flags). Raises MixtureError when no distribution can respect the cap."""
    w = np.asarray(weights, dtype=np.float64)
    n = len(w)
    if n == 0:
        raise MixtureError("mixture: no profiles")
    if (w <= 0).any() or not np.isfinite(w).all():
        raise MixtureError("mixture: every profile needs a positive, finite weight (hours > 0)")
    if not 0 < cap <= 1:
        raise MixtureError(f"mixture: --cap must be in (0, 1], got {cap}")
    if n * cap < 1 - 1e-12:
        raise MixtureError(
            f"mixture: cap {cap} is infeasible for {n} profile(s): at least {int(np.ceil(1 / cap - 1e-12))} are "
            f"needed for the capped probabilities to sum to 1 (raise --cap to at least {np.ceil(1000 / n) / 1000:g})"
        )
    order = np.argsort(-w, kind="stable")
    capped = np.zeros(n, dtype=bool)
    for k in range(n + 1):  # k largest capped; the rest share what is left in proportion to their weight
        rest = order[k:]
        left = 1.0 - k * cap
        if len(rest) == 0:
            break
        share = w[rest] * (left / w[rest].sum())
        if share.max() <= cap * (1 + 1e-12):
            break
        capped[order[k]] = True
    p = np.where(capped, cap, 0.0)
    rest = ~capped
    if rest.any():
        p[rest] = w[rest] * ((1.0 - capped.sum() * cap) / w[rest].sum())
    return p, p >= cap * (1 - 1e-12)  # at the cap, whether water-filling put it there or its weight did


def _check_statistics(ds) -> None:
    """The statistics training will read must parse and hold both features, or the mixture is refused
    here rather than at the first training step."""
    from dataengine.dataset import format as fmt
    from dataengine.dataset.normalization import Normalizer

    try:
        ds.stats  # noqa: B018  (parsed here so a damaged file is refused now)
        for feature in ("observation.state", "action"):
            for mode in ("quantile", "mean_std"):
                Normalizer(ds.normalization, feature, mode)
    except (EngineError, ValueError, KeyError, TypeError) as e:
        raise MixtureError(
            f"{ds.root}: {fmt.STATS} or {fmt.NORMALIZATION} is unreadable ({type(e).__name__}: {e}); "
            f"run `dataengine stats {ds.root}`"
        ) from None


def _profile(root: Path, alpha: float) -> dict:
    from dataengine.dataset import format as fmt
    from dataengine.dataset.meta import DatasetMeta

    try:
        ds = DatasetMeta(root)
        sha = ds.contract_sha256
    except EngineError as e:
        raise MixtureError(f"{root}: not a converted dataset ({e})") from None
    name = ds.profile.name
    if ds.total_frames == 0:
        raise MixtureError(f"{root}: profile {name} has no retained frames; leave it out of the mixture")
    for rel in (fmt.STATS, fmt.NORMALIZATION):
        if not ds.path(rel).is_file():
            raise MixtureError(f"{root}: {rel} is missing (run `dataengine stats {root}`)")
    _check_statistics(ds)
    return {
        "profile": name,
        "dataset": str(ds.root.resolve()),
        "embodiment": ds.profile.embodiment,
        "hours": ds.hours,
        "episodes": ds.total_episodes,
        "frames": ds.total_frames,
        "control_hz": ds.fps,
        "raw_weight": ds.hours**alpha,
        "stats": str(ds.path(fmt.STATS).resolve()),
        "normalization": str(ds.path(fmt.NORMALIZATION).resolve()),
        "contract_sha256": sha,
    }


def corpus_datasets(paths: list[Path]) -> list[Path]:
    """Each path as it is, or a built corpus's directory as its profiles that built and validated."""
    out = []
    for p in map(Path, paths):
        state = p / "corpus.json"
        if state.is_file():
            try:
                profiles = json.loads(state.read_text())["profiles"].values()
            except (OSError, ValueError, KeyError) as e:
                raise MixtureError(f"{state}: unreadable ({e})") from None
            out += [Path(q["dataset"]) for q in profiles if q["status"] == "done" and q["frames"]]
        else:
            out.append(p)
    return out


def build(datasets: list[Path], alpha: float = 0.4, cap: float = 0.2) -> dict:
    """The mixture over these datasets (or built corpus directories)."""
    profiles = [_profile(Path(d), alpha) for d in corpus_datasets(datasets)]
    names = [p["profile"] for p in profiles]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise MixtureError(f"mixture: profile {dup[0]!r} appears twice; each dataset must be its own profile")
    p, capped = capnorm([q["raw_weight"] for q in profiles], cap)
    for q, pi, ci in zip(profiles, p, capped, strict=True):
        q["probability"] = float(pi)
        q["capped"] = bool(ci)
    doc = {"alpha": alpha, "cap": cap, "rule": "p = CapNorm(hours ** alpha; cap)", "profiles": profiles}
    doc["sha256"] = hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()
    return doc
