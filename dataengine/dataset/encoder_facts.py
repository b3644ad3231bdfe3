"""What our AV1 encoder really runs, for info.json: the effective SVT-AV1 preset, read from the encoder's
own log, and the SVT-AV1 and PyAV versions. The preset asked for is not always the one that runs: SVT-AV1
3.0 (inside LeRobot 0.4.4's PyAV 15.1) runs preset 12 as 10, and 4.3 (PyAV 18.1) runs it as 11.

SVT-AV1 reads its log level (SVT_LOG) once per process and logs from C to file descriptor 2, so the facts
come from a one-frame encode in a child process, cached on disk per PyAV build (DATAENGINE_CACHE_DIR, else
~/.cache/dataengine). A fact that cannot be read is left out, never guessed.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from functools import lru_cache
from pathlib import Path

PROBE = """
import fractions, numpy, av
c = av.CodecContext.create("libsvtav1", "w")
c.width, c.height, c.pix_fmt, c.time_base = 64, 64, "yuv420p", fractions.Fraction(1, 30)
c.options = {"preset": %r, "crf": "30", "svtav1-params": "lp=1"}
f = av.VideoFrame.from_ndarray(numpy.zeros((64, 64, 3), numpy.uint8), format="rgb24").reformat(format="yuv420p")
c.encode(f)
c.encode(None)
"""
VERSION = re.compile(r"SVT-AV1 Encoder Lib v?(\d+\.\d+\.\d+)")
PRESET = re.compile(r"preset / tune / pred struct\s*:\s*(-?\d+)")


def _cache_file() -> Path:
    root = os.environ.get("DATAENGINE_CACHE_DIR") or str(Path.home() / ".cache" / "dataengine")
    return Path(root) / "encoder-facts.json"


def encoder_build() -> str:
    """The PyAV and libavcodec versions: what, with the preset, decides the bytes of an encode."""
    import av

    libs = getattr(av, "library_versions", {}) or {}
    return f"pyav {av.__version__} libavcodec {'.'.join(map(str, libs.get('libavcodec', ())))}"


def _probe(preset: str) -> dict:
    env = dict(os.environ, SVT_LOG="3")
    try:
        r = subprocess.run(
            [sys.executable, "-c", PROBE % preset], capture_output=True, text=True, env=env, timeout=60
        )
    except (OSError, subprocess.TimeoutExpired):
        return {}
    out = {}
    if m := VERSION.search(r.stderr):
        out["video.svt_av1"] = m.group(1)
    if m := PRESET.search(r.stderr):
        out["video.preset"] = int(m.group(1))
    return out


@lru_cache(maxsize=8)
def svt_facts(preset: str) -> dict:
    """{video.preset (the effective one), video.svt_av1, video.pyav} for our encoder at `preset`, plus
    video.preset_requested where SVT-AV1 runs another preset than the one asked for."""
    import av

    key = f"{encoder_build()} preset {preset}"
    path = _cache_file()
    try:
        cache = json.loads(path.read_text())
    except (OSError, ValueError):
        cache = {}
    facts = cache.get(key)
    if not isinstance(facts, dict):
        facts = _probe(preset)
        if facts:  # a failed probe is not remembered: the next write tries again
            cache[key] = facts
            try:
                path.parent.mkdir(parents=True, exist_ok=True)
                tmp = path.with_name(f".{path.name}.{os.getpid()}")
                tmp.write_text(json.dumps(cache, indent=1, sort_keys=True))
                tmp.replace(path)
            except OSError:
                pass  # a read-only cache: probe again next time
    # one key order whether the facts came from the probe or the cache: info.json's bytes must not depend on it
    out = {k: facts[k] for k in ("video.preset", "video.svt_av1") if k in facts}
    if "video.preset" in out and str(out["video.preset"]) != str(preset):
        out["video.preset_requested"] = int(preset)
    return {**out, "video.pyav": av.__version__}
