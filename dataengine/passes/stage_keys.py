"""The content keys of what decides an episode's staged files (incremental rebuilds: `passes.reuse`), never
mtimes or names:
- **data**: the sha256 of its retained rows' values (state, action, masks, timestamps, source times), every
  column but the three numbering ones;
- **a view**: the sha256 of the camera's contract entry, the camera checks left on, the source frames the
  retained steps show, the data key (the frozen-camera check reads the motion) and the encoder build, then
  with the source's sha256 (its bytes) mixed in (`with_source`).

Pass 1 records them in the manifest (`stage_keys`), pass 2 in each staged part's done record. STAGE_VERSION
is raised whenever staging writes other bytes for the same inputs, so nothing an older engine wrote is taken
for a newer one's.
"""

from __future__ import annotations

import hashlib
import json
from types import SimpleNamespace

import numpy as np

from dataengine.dataset import format as fmt
from dataengine.passes.rows import rows_table

STAGE_VERSION = "1"
INDEX_COLUMNS = ("episode_index", "index", "task_index")  # rewritten for the episode's new place
CAMERA_CHECKS = ("t0_camera_black", "t0_camera_frozen", "t0_camera_stereo_pair")


def data_key(table) -> str:
    """sha256 of a staged data table's values, its numbering columns aside: equal for the rows staged from
    the source and for the same rows read back from a packed file."""
    h = hashlib.sha256(STAGE_VERSION.encode())
    for name in table.column_names:
        if name in INDEX_COLUMNS:
            continue
        col = table.column(name).combine_chunks()
        values = col.flatten() if hasattr(col, "flatten") else col
        h.update(name.encode())
        h.update(np.ascontiguousarray(values.to_numpy(zero_copy_only=False)).tobytes())
    return h.hexdigest()


def view_keys(lc, o, retained: tuple[int, int], data: str) -> dict[str, str]:
    """video key -> the view's key before the source's sha256 is mixed in (`with_source`)."""
    c = lc.contract
    if not c.cameras:
        return {}
    from dataengine.dataset.encoder_facts import encoder_build

    a, b = retained
    checks = sorted(set(CAMERA_CHECKS) - set(c.tiers.disable))
    head = json.dumps([STAGE_VERSION, encoder_build(), c.source.control_hz, checks, data]).encode()
    out = {}
    for cam in c.cameras:
        m = o.synced.cameras.get(cam.view)
        if m is None:
            continue
        h = hashlib.sha256(head)
        h.update(json.dumps(cam.model_dump(mode="json"), sort_keys=True).encode())
        h.update(np.ascontiguousarray(m.index[a:b], np.int64).tobytes())
        out[fmt.view_key(cam.view)] = h.hexdigest()
    return out


def with_source(view: str, source_sha256: str | None) -> str | None:
    if view is None or source_sha256 is None:
        return None
    return hashlib.sha256(f"{view}|{source_sha256}".encode()).hexdigest()


def stage_keys(lc, o, retained: tuple[int, int]) -> str | None:
    """Pass 1: the manifest's `stage_keys` of one retained episode (JSON {part key: key})."""
    if o.canonical is None:
        return None
    zero = SimpleNamespace(retained=tuple(retained), episode_index=0, from_index=0, task_index=0)
    data = data_key(rows_table(o.canonical, o.synced, zero, lc.contract.source.control_hz))
    return json.dumps({"data": data, **view_keys(lc, o, retained, data)}, sort_keys=True)


def wanted(stage_keys_json: str | None, source_sha256: str | None) -> dict[str, str] | None:
    """The manifest row's keys as reuse.parquet holds them (the views with the source's sha256 mixed in)."""
    if not stage_keys_json:
        return None
    keys = json.loads(stage_keys_json)
    out = {k: (v if k == "data" else with_source(v, source_sha256)) for k, v in keys.items()}
    return None if None in out.values() else out
