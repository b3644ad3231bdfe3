"""The paper's corpus by source, as `project.py --mix` projects it: hours, control rate, views, and whether
pass 2 can stream-copy the views (AV1, or H.264 without B-frames, at the control rate) or must encode them.

Every figure cites `../shared/CORPUS-SOURCES.md` (section) or the paper (its data-sources list). Where a
source's hours are not published they are derived from its frames and fps, or assumed, and the basis says
which. The paper gives only the corpus total (5,166.2 cleaned hours from 12 datasets) and the release sizes,
not each source's cleaned hours (its Figure 4(a) is not in the source text), so `project.py` scales these
hours to the total: every source keeps its share of the sum. `--hours NAME=H,...` replaces any of them.

Views: the three canonical views (primary, wrist_left, wrist_right) at the source's resolution, since the
writer keeps it; a source with more cameras converts three.
"""

from __future__ import annotations

from dataclasses import dataclass

CORPUS_HOURS = 5166.2  # the paper: "5,166.2 cleaned hours from 12 datasets and 51 subsets"
ASSUMED_H = 700.0  # a source whose size is unpublished: the paper's "700-900 cleaned hours or more", low end


@dataclass(frozen=True)
class Source:
    name: str
    hours: float
    hours_basis: str
    hz: float
    copied: bool  # stream copy (True) or decode and AV1 encode (False)
    video_basis: str
    views: tuple[tuple[int, int], ...]  # (width, height) of the three converted views
    assumed: bool = False  # the codec (so copy or encode) is not published: project.py shows the other way


SOURCES = [
    Source(
        "abc130k",
        3553.0,
        "3,553 h [paper; §1, HF card]",
        30,
        True,
        "LeRobot v3.0 port, AV1 at 30 fps = the control rate [§1]",
        ((224, 224),) * 3,
    ),
    Source(
        "robocoin",
        ASSUMED_H,
        "not published (180K demonstrations [paper]): assumed",
        30,
        True,
        "v2.1, AV1 yuv420p at 30 fps (Split ALOHA) [§2]",
        ((1280, 720), (640, 480), (640, 480)),
    ),
    Source(
        "behavior_1k_2026",
        2206.0,
        "20,000 episodes [§3b] at the 2025 release's 11,909 frames an episode (119,094,660 / 10,000, 30 fps) [§3a]",
        30,
        True,
        "v3.0; codec not named on the 2026 card: AV1 assumed, as the replica does [I]; the 2025 release is "
        "libx265, which pass 2 re-encodes [§3a]",
        ((720, 720), (480, 480), (480, 480)),
        assumed=True,
    ),
    Source(
        "hy_embodied",
        2163.0,
        "2,163 h public [paper]",
        30,
        False,
        "Lance tables with embedded JPEG/PNG, not video: encoded [§4]",
        ((424, 240),) * 3,
    ),
    Source(
        "agibot_world_beta",
        2976.4,
        "2,976.4 h [paper]",
        30,
        True,
        "HDF5 + mp4, AV1 at 30 fps, head and hand cameras 640x480 [§5]",
        ((640, 480),) * 3,
    ),
    Source(
        "interndata_a1",
        7433.0,
        "7,433 h [paper]",
        30,
        True,
        "v2.1 at 30 fps [§6]; codec and size not documented: assumed LeRobot's AV1 at 640x480",
        ((640, 480),) * 3,
        assumed=True,
    ),
    Source(
        "realsource_world",
        130.0,
        "14M+ frames at 30 fps [§7]: 130 h",
        30,
        True,
        "v2.1, AV1 yuv420p, 720x1280 at 30 fps [§7]",
        ((1280, 720),) * 3,
    ),
    Source(
        "galaxea_open_world",
        500.0,
        "500+ h [paper]",
        15,
        True,
        "v2.1, AV1, 720x1280 at 15 fps = the control rate [§8]",
        ((1280, 720),) * 3,
    ),
    Source(
        "droid",
        350.0,
        "350 h [paper] (the port's 27,618,651 frames at 15 fps are 511 h [§9])",
        15,
        True,
        "LeRobot v3.0 port, AV1, 180x320 at 15 fps [§9]",
        ((320, 180),) * 3,
    ),
    Source(
        "agibot_world_2026",
        ASSUMED_H,
        "not published: assumed",
        30,
        True,
        "v2.1, AV1 (one converter template says hevc), head 400x640, hands 1056x1280 [§10]",
        ((640, 400), (1280, 1056), (1280, 1056)),
        assumed=True,
    ),
    Source(
        "hiw500",
        500.0,
        "500+ h [paper] (the port's 40,839,947 frames at 30 fps are 378 h [§11])",
        30,
        True,
        "LeRobot v3.0, AV1 g=2: head 480x1280 packed stereo, wrists 480x640 [§11]",
        ((1280, 480), (640, 480), (640, 480)),
    ),
    Source(
        "mm30",
        30.0,
        "30+ h [paper]",
        30,
        False,
        "our ROS bags, JPEG cameras: encoded; 640x480 assumed",
        ((640, 480),) * 3,
    ),
]
