"""What a forked process must not inherit. PyAV converts every frame of a thread (`to_ndarray`,
`reformat`) through one shared VideoReformatter; a process forked after its parent converted on that
thread inherits it, with libswscale's slice threads that did not survive the fork, and its first
conversion waits on them forever (seen as a local pool whose workers all hang in `reformat`), as would
freeing it. A forked child therefore sets the inherited one aside, never used or freed, and makes its own. Registered on import by every module that forks
or converts frames (executors, video, the loader); harmless where PyAV was never imported.
"""

import os
import sys

_INHERITED: list = []  # the parent's reformatters: freeing one would wait on the threads too


def _drop_shared_reformatter() -> None:
    frame = sys.modules.get("av.video.frame")
    local = getattr(frame, "_thread_local", None)  # PyAV's own name: absent in another version, nothing to do
    if local is not None and getattr(local, "reformatter", None) is not None:
        _INHERITED.append(local.reformatter)
        local.reformatter = None


os.register_at_fork(after_in_child=_drop_shared_reformatter)
