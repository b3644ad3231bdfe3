"""`--level`: how deep a validation reads (registry.DEPTHS). `meta` checks what metadata, parquet footers and
container headers can prove (counts, indices, spans, file pointers, codecs, hashes, stats shapes) and reads
no row value and no frame, which is what a CI job on a large corpus can afford on every change; `data` adds
the rows' values and the statistics; `full` (the default) also decodes every frame. A check a level leaves
out is reported as skipped, with what it would have read, never as passed."""

from __future__ import annotations

from .registry import beyond
from .report import Report


def left_out(rep: Report, level: str, kind: str) -> Report:
    """`rep` with every check `level` leaves out marked skipped. A code that ran at a shallower depth too
    (schema.counts from a file's footer, not each episode's rows) keeps its result, and a note names it."""
    if level == "full":
        return rep
    partly: list[str] = []
    for c in beyond(level, kind):
        for code in c.codes:
            t = rep.tallies[code]
            if t.checked == 0 and not t.failed:
                rep.skip(code, f"--level {level}: not read ({c.reads})")
            elif code not in partly:
                partly.append(code)
    if partly:
        rep.note(
            f"--level {level}: {', '.join(partly)} ran on what the level reads only; their other parts "
            "read rows or decode frames (--level full runs them)"
        )
    return rep
