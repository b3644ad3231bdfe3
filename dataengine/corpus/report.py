"""Corpus report: a static HTML page with matplotlib plots of what was converted and why.

`dataengine report DATASET... -o report/ [--mixture mixture.json] [--validation report.json]` writes
`report/index.html` and its PNGs: hours per profile and the mixture (as in the paper's Figure 4), retained vs
rejected episodes with rejection reasons by tier, trimmed seconds, per-dim distributions of state and action
for the unmasked slots by segment, control rates, and the validator's summary when its JSON report is given.
Everything is read from the datasets' own files.
"""

from __future__ import annotations

import html
import json
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from dataengine.base.atomic import write_bytes, write_text
from dataengine.base.errors import EngineError
from dataengine.core.layout import canonical_layout

MAX_FRAMES = 20_000  # per dataset, for the distributions (evenly spaced rows)
TIER_COLORS = {0: "#9e9e9e", 1: "#e4572e", 2: "#f3a712", 3: "#4c8bf5"}


@dataclass
class Profile:
    name: str
    path: Path
    embodiment: str
    fps: float
    frames: int
    hours: float
    retained: int
    rejected: int
    reasons: Counter = field(default_factory=Counter)  # (tier, code) -> episodes
    trim_prefix_s: float = 0.0
    trim_suffix_s: float = 0.0
    state: np.ndarray | None = None
    action: np.ndarray | None = None
    state_mask: np.ndarray | None = None
    action_mask: np.ndarray | None = None
    layout: dict | None = None
    robot: dict = field(default_factory=dict)  # name, arms, base


def _load(root: Path) -> Profile:
    from dataengine.dataset.meta import DatasetMeta, EpisodeRows, vectors

    ds = DatasetMeta(root)
    # the columns it counts, not every row's JSON findings and diagnostics (a corpus's are gigabytes)
    rows = ds.manifest_columns(["status", "tier", "reason", "trim_prefix", "trim_suffix"])
    fps = ds.fps
    p = Profile(
        ds.profile.name,
        ds.root,
        ds.profile.embodiment,
        fps,
        ds.total_frames,
        ds.hours,
        sum(r["status"] == "retained" for r in rows),
        sum(r["status"] != "retained" for r in rows),
    )
    for r in rows:
        if r["status"] != "retained":
            p.reasons[(int(r["tier"]) if r["tier"] is not None else 0, r["reason"] or "unknown")] += 1
        else:
            p.trim_prefix_s += (r["trim_prefix"] or 0) / fps
            p.trim_suffix_s += (r["trim_suffix"] or 0) / fps
    p.layout = ds.layout
    p.robot = ds.profile.robot
    p.state_mask, p.action_mask = ds.profile.state_mask, ds.profile.action_mask
    eps = ds.episodes
    if eps:  # every step-th frame, at most MAX_FRAMES, episode by episode
        step = max(1, sum(e.length for e in eps) // MAX_FRAMES)
        reader, st, ac, offset = EpisodeRows(), [], [], 0
        for e in eps:
            t = reader.read(e, ["observation.state", "action"])
            take = np.arange((-offset) % step, e.length, step)
            st.append(vectors(t, "observation.state")[take])
            ac.append(vectors(t, "action")[take])
            offset += e.length
        p.state, p.action = np.concatenate(st), np.concatenate(ac)
        import pyarrow as pa

        pa.default_memory_pool().release_unused()  # the episodes' columns were read and dropped
    return p


def _fig():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _png(plt, fig, tight: bool = True) -> bytes:
    import io

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, bbox_inches="tight" if tight else None)
    plt.close(fig)
    return buf.getvalue()


def _save(plt, fig, path: Path, tight: bool = True) -> None:
    write_bytes(path, _png(plt, fig, tight))


def _hours_and_mixture(profiles: list[Profile], mixture: dict | None, out: Path) -> None:
    plt = _fig()
    fig, axes = plt.subplots(1, 2, figsize=(11, max(3, 0.45 * len(profiles) + 1.5)), layout="constrained")
    order = sorted(profiles, key=lambda p: p.hours)
    axes[0].barh([p.name for p in order], [p.hours for p in order], color="#4c8bf5")
    axes[0].set_xlabel("cleaned hours")
    axes[0].set_title("(a) hours per profile")
    for i, p in enumerate(order):
        axes[0].text(p.hours, i, f" {p.hours * 60:.1f} min", va="center", fontsize=8)
    if mixture:
        probs = {q["profile"]: q["probability"] for q in mixture["profiles"]}
        names = sorted(probs, key=lambda n: -probs[n])
        axes[1].pie(
            [probs[n] for n in names],
            labels=[f"{n}\n{probs[n]:.1%}" for n in names],
            startangle=90,
            counterclock=False,
            textprops={"fontsize": 8},
        )
        axes[1].set_title(f"(b) training mixture: CapNorm(h^{mixture['alpha']}; {mixture['cap']})")
    else:
        axes[1].axis("off")
        axes[1].text(0.5, 0.5, "no mixture given", ha="center")
    _save(plt, fig, out / "hours_mixture.png")


def _episodes(profiles: list[Profile], out: Path) -> None:
    plt = _fig()
    fig, axes = plt.subplots(1, 2, figsize=(11, max(3, 0.45 * len(profiles) + 1.5)), layout="constrained")
    names = [p.name for p in profiles]
    kept = [p.retained for p in profiles]
    rej = [p.rejected for p in profiles]
    axes[0].barh(names, kept, color="#3bb273", label="retained")
    axes[0].barh(names, rej, left=kept, color="#e4572e", label="rejected")
    axes[0].set_xlabel("episodes")
    axes[0].set_title("retained vs rejected")
    axes[0].legend(loc="best", fontsize=8)
    total: Counter = Counter()
    for p in profiles:
        total.update(p.reasons)
    if total:
        items = sorted(total.items(), key=lambda kv: (kv[0][0], -kv[1]))
        axes[1].barh(
            [code for (_, code), _ in items],
            [n for _, n in items],
            color=[TIER_COLORS.get(t, "#777") for (t, _), _ in items],
        )
        axes[1].invert_yaxis()
        axes[1].set_xlabel("rejected episodes")
        handles = [plt.Rectangle((0, 0), 1, 1, color=c) for c in TIER_COLORS.values()]
        axes[1].legend(handles, [f"tier {t}" for t in TIER_COLORS], fontsize=8, loc="lower right")
    else:
        axes[1].text(0.5, 0.5, "no rejections", ha="center")
        axes[1].axis("off")
    axes[1].set_title("rejection reasons by tier")
    _save(plt, fig, out / "episodes.png")


def _trims_and_rates(profiles: list[Profile], out: Path) -> None:
    plt = _fig()
    fig, axes = plt.subplots(1, 2, figsize=(11, max(3, 0.45 * len(profiles) + 1.5)), layout="constrained")
    names = [p.name for p in profiles]
    pre = [p.trim_prefix_s for p in profiles]
    axes[0].barh(names, pre, color="#9b5de5", label="stationary prefix")
    axes[0].barh(
        names, [p.trim_suffix_s for p in profiles], left=pre, color="#f15bb5", label="stationary suffix"
    )
    axes[0].set_xlabel("trimmed seconds (retained episodes)")
    axes[0].set_title("Tier 3 trims")
    axes[0].legend(loc="best", fontsize=8)
    axes[1].barh(names, [p.fps for p in profiles], color="#00bbf9")
    axes[1].set_xlabel("control rate, Hz")
    axes[1].set_title("control rates")
    _save(plt, fig, out / "trims_rates.png")


def _distributions(p: Profile) -> tuple[str, bytes] | None:
    """(file name, PNG) of the profile's per-slot histograms, rendered while its sample is in memory."""
    if p.state is None or not len(p.state):
        return None
    plt = _fig()
    segs = [
        s
        for s in p.layout["segments"]
        if p.state_mask[s["start"] : s["stop"]].any() or p.action_mask[s["start"] : s["stop"]].any()
    ]
    cells = [
        (s, k) for s in segs for k in range(s["start"], s["stop"]) if p.state_mask[k] or p.action_mask[k]
    ]
    cols = 6
    rows = int(np.ceil(len(cells) / cols))
    # a fixed grid: constrained layout and tight bounding boxes over ~60 axes cost seconds
    fig, axes = plt.subplots(rows, cols, figsize=(2.2 * cols, 1.8 * rows + 0.8), squeeze=False)
    fig.subplots_adjust(
        left=0.02, right=0.98, bottom=0.3 / (1.8 * rows + 0.8), top=1 - 0.75 / (1.8 * rows + 0.8)
    )
    fig.subplots_adjust(wspace=0.12, hspace=0.55)
    for ax in axes.ravel():
        ax.axis("off")
    for ax, (s, k) in zip(axes.ravel(), cells, strict=False):
        ax.axis("on")
        comp = s["components"][k - s["start"]] if s["components"] else str(k - s["start"])
        data = [x for x, m in ((p.state[:, k], p.state_mask[k]), (p.action[:, k], p.action_mask[k])) if m]
        lo = min(float(np.nanmin(d)) for d in data)
        hi = max(float(np.nanmax(d)) for d in data)
        bins = np.linspace(lo, hi if hi > lo else lo + 1e-6, 40)
        # one filled step artist per series (np.histogram + stairs), not 40 bar patches: 5x faster to draw
        for x, m, color, alpha, label in (
            (p.state[:, k], p.state_mask[k], "#4c8bf5", 0.6, "state"),
            (p.action[:, k], p.action_mask[k], "#e4572e", 0.5, "action"),
        ):
            if m:
                counts, _ = np.histogram(x[np.isfinite(x)], bins=bins)
                ax.stairs(counts, bins, fill=True, color=color, alpha=alpha, label=label)
        ax.set_title(f"{s['name']}.{comp}", fontsize=8)
        ax.tick_params(labelsize=6)
        ax.set_yticks([])
    axes.ravel()[0].legend(fontsize=6)
    fig.suptitle(f"{p.name}: state (blue) and action (red) per unmasked slot", fontsize=10)
    return f"dist_{p.name}.png", _png(plt, fig, tight=False)


def embodiment_rows(profiles: list[Profile]) -> list[list]:
    """The paper's Figure 4(b) as a table: per embodiment, its arms, mobility, control rate(s) and hours."""
    by: dict[str, list[Profile]] = {}
    for p in profiles:
        by.setdefault(p.embodiment, []).append(p)
    rows = []
    for emb, ps in sorted(by.items(), key=lambda kv: -sum(p.hours for p in kv[1])):
        r = ps[0].robot
        m, lay = ps[0].state_mask, canonical_layout()
        # the arms the data has (a contract's robot.arms says 1 for a base with none)
        arms = sum(
            bool(m[lay.slice(f"{s}.joints")].any() or m[lay.slice(f"{s}.eef_pos")].any())
            for s in ("left", "right")
        )
        base = r.get("base") or "?"
        rates = sorted({p.fps for p in ps})
        rows.append(
            [
                emb,
                {2: "bimanual", 1: "single arm"}.get(arms, "no arm"),
                "mobile"
                if base in ("omni", "differential", "legged")
                else "fixed"
                if base == "fixed"
                else "?",
                base,
                ", ".join(f"{x:g}" for x in rates),
                f"{sum(p.hours for p in ps):.4f}",
                len(ps),
            ]
        )
    return rows


def _table(headers: list[str], rows: list[list]) -> str:
    head = "".join(f"<th>{html.escape(str(h))}</th>" for h in headers)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in r) + "</tr>" for r in rows)
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


CSS = """body{font-family:system-ui,sans-serif;margin:24px auto;max-width:1150px;color:#222}
h1{font-size:22px}h2{font-size:17px;margin-top:28px;border-bottom:1px solid #ddd}
table{border-collapse:collapse;font-size:13px}td,th{border:1px solid #ddd;padding:3px 8px;text-align:right}
th{background:#f4f4f4}td:first-child,th:first-child{text-align:left}img{max-width:100%}
.ok{color:#2a9d4b;font-weight:600}.bad{color:#d62828;font-weight:600}.muted{color:#777}"""


def _same_datasets(file: Path, theirs: list[str], ours: list[Path]) -> None:
    """A mixture or validator report shown beside these datasets must be about them."""
    have = {Path(d).resolve() for d in theirs if d}
    missing = [str(d) for d in ours if Path(d).resolve() not in have]
    if missing:
        raise EngineError(
            f"{file}: is not about {', '.join(missing)} (it covers {len(have)} other dataset(s))"
        )


def build(
    datasets: list[Path],
    out: Path,
    mixture_file: Path | None = None,
    validation_file: Path | None = None,
    profile_validations: list[Path] | None = None,
) -> Path:
    """`validation_file`: one validator report over the datasets (`report --validation`);
    `profile_validations`: one per dataset, as `corpus build` writes them (OUTPUT/validation/NAME.json)."""
    out = Path(out)
    profiles, rendered = [], {}
    for d in datasets:  # one profile's frame sample in memory at a time: a corpus has dozens
        p = _load(Path(d))
        rendered[p.name] = _distributions(p)
        p.state = p.action = None
        profiles.append(p)
    mixture = None
    if mixture_file is not None:
        mixture = _read_report(mixture_file, "the mixture")
        _same_datasets(mixture_file, [q.get("dataset", "") for q in mixture.get("profiles", [])], datasets)
    validation = None
    if validation_file is not None:
        validation = _read_report(validation_file, "the validator report")
        _same_datasets(validation_file, validation.get("datasets", []), datasets)
    if profile_validations:
        validation = _merged_validations(profile_validations)
    out.mkdir(parents=True, exist_ok=True)  # only once every input has been read
    _hours_and_mixture(profiles, mixture, out)
    _episodes(profiles, out)
    _trims_and_rates(profiles, out)
    dists = []
    for p in profiles:
        png = rendered[p.name]
        if png is not None:
            write_bytes(out / png[0], png[1])
        dists.append((p.name, png[0] if png else None))
    parts = _overview_html(profiles, mixture)
    for name, img in dists:
        parts.append(
            f"<img src='{img}' alt='distributions {html.escape(name)}'>"
            if img
            else f"<p>{name}: no frames</p>"
        )
    parts += _validation_html(validation)
    page = f"<!doctype html><html><head><meta charset='utf-8'><title>MM-ABC corpus report</title><style>{CSS}</style></head><body>{''.join(parts)}</body></html>\n"
    write_text(out / "index.html", page)
    return out / "index.html"


def _read_report(file: Path, what: str) -> dict:
    try:
        return json.loads(Path(file).read_text())
    except (OSError, ValueError) as e:
        raise EngineError(f"{file}: cannot read {what} ({e})") from None


def _overview_html(profiles: list, mixture: dict | None) -> list[str]:
    """The page up to the distributions: totals, one row per profile, embodiments, the figures' headings."""
    probs = {q["profile"]: q for q in (mixture or {}).get("profiles", [])}
    total_h = sum(p.hours for p in profiles)
    rows = [
        [
            p.name,
            p.embodiment,
            f"{p.hours:.4f}",
            p.frames,
            p.retained,
            p.rejected,
            f"{p.trim_prefix_s + p.trim_suffix_s:.1f}",
            f"{p.fps:g}",
            f"{probs[p.name]['probability']:.1%}" + (" (capped)" if probs[p.name]["capped"] else "")
            if p.name in probs
            else "–",
        ]
        for p in profiles
    ]
    return [
        f"<h1>MM-ABC corpus report</h1><p>{len(profiles)} profile(s), {total_h:.4f} cleaned hours, "
        f"{sum(p.frames for p in profiles)} frames, {sum(p.retained for p in profiles)} retained and "
        f"{sum(p.rejected for p in profiles)} rejected episodes.</p>",
        _table(
            [
                "profile",
                "embodiment",
                "hours",
                "frames",
                "retained",
                "rejected",
                "trimmed s",
                "control Hz",
                "p",
            ],
            rows,
        ),
        "<h2>Embodiments</h2>",
        _table(
            ["embodiment", "arms", "mobility", "base", "control Hz", "hours", "profiles"],
            embodiment_rows(profiles),
        ),
        "<h2>Hours and training mixture</h2><img src='hours_mixture.png' alt='hours and mixture'>",
        "<h2>Episodes and rejection reasons</h2><img src='episodes.png' alt='episodes'>",
        "<h2>Trims and control rates</h2><img src='trims_rates.png' alt='trims and rates'>",
        "<h2>Distributions of the unmasked slots</h2>",
    ]


def _merged_validations(files: list[Path]) -> dict:
    """One verdict over per-profile validator reports: each check's counts summed, failed where any
    profile failed it, each failure named by its profile; `profiles`: each one's own verdict."""
    merged: dict = {"ok": True, "checks": {}, "failures": [], "profiles": []}
    for f in files:
        rep = _read_report(f, "a profile's validator report")
        name = Path(f).stem
        merged["ok"] &= bool(rep.get("ok"))
        merged["profiles"].append((name, bool(rep.get("ok")), rep.get("episodes_checked", 0)))
        for code, v in rep.get("checks", {}).items():
            m = merged["checks"].setdefault(code, {"checked": 0, "failed": 0, "status": v["status"]})
            m["checked"] += v["checked"]
            m["failed"] += v["failed"]
            if v["status"] == "failed" or m["status"] == "skipped":
                m["status"] = v["status"]
        merged["failures"] += [{**x, "where": f"{name}: {x['where']}"} for x in rep.get("failures", [])]
    return merged


def _validation_html(validation: dict | None) -> list[str]:
    """The validator's verdict, its checks and its first failures, or a note that none was given."""
    parts = ["<h2>Validation</h2>"]
    if not validation:
        parts.append("<p class='muted'>no validator report given (--validation report.json)</p>")
        return parts
    ok = validation.get("ok")
    if validation.get("profiles"):  # a corpus: each profile's own verdict first
        parts.append(
            _table(
                ["profile", "verdict", "episodes checked"],
                [[n, "valid" if good else "INVALID", k] for n, good, k in validation["profiles"]],
            )
        )
    parts.append(
        f"<p class='{'ok' if ok else 'bad'}'>{'valid' if ok else 'INVALID'}</p>"
        + _table(
            ["check", "checked", "failed", "status"],
            [[c, v["checked"], v["failed"], v["status"]] for c, v in validation["checks"].items()],
        )
    )
    for f in validation.get("failures", [])[:50]:
        parts.append(
            f"<p class='bad'>{html.escape(f['check'])}: episode {f['episode']}: {html.escape(f['where'])}</p>"
        )
    return parts
