"""One retained episode's rows as the dataset stores them: the canonical state and action of its cut (the
base pose relative to its first frame), the masks, the times, and its numbering."""

from __future__ import annotations

import numpy as np
import pyarrow as pa

from dataengine.core.layout import canonical_layout
from dataengine.episode.canonicalize import rebase


def rows_table(ce, se, p, fps: float) -> pa.Table:
    """The staged rows of a retained episode: `p` (an episode_writer.Placement) gives its cut and numbering."""
    lay = canonical_layout()
    a, b = p.retained
    n = b - a
    bp = lay.slice("body.base_pose")
    state, action = ce.state.copy(), ce.action.copy()
    if ce.state_mask[bp].all():  # base pose relative to the first retained frame, state and action alike
        ref_pose = state[a, bp].copy()
        state = rebase(state, a, lay, ref_pose)
        if ce.action_mask[bp].all():
            action = rebase(action, a, lay, ref_pose)
    # + 0.0 turns -0.0 (e.g. an inverted gripper range at its end) into +0.0: no sign on a zero
    state, action = state[a:b].astype(np.float32) + 0.0, action[a:b].astype(np.float32) + 0.0
    fi = np.arange(n, dtype=np.int64)

    def vec(x):
        return pa.FixedSizeListArray.from_arrays(pa.array(x.ravel()), lay.dims)

    return pa.table(
        {
            "observation.state": vec(state),
            "action": vec(action),
            "observation.state_mask": vec(np.tile(ce.state_mask, n)),
            "action_mask": vec(np.tile(ce.action_mask, n)),
            "timestamp": pa.array((fi / fps).astype(np.float32)),
            "frame_index": pa.array(fi),
            "episode_index": pa.array(np.full(n, p.episode_index, dtype=np.int64)),
            "index": pa.array(p.from_index + fi),
            "task_index": pa.array(np.full(n, p.task_index, dtype=np.int64)),
            "source_timestamp_ns": pa.array(se.grid_ns[a:b].astype(np.int64)),
        }
    )
