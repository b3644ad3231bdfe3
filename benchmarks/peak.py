"""Peak memory of a benchmarked command: the driver's own high-water mark (VmHWM, polled from /proc until
it exits) and the largest process of its tree (ru_maxrss from wait4, which counts reaped children)."""

import os
import subprocess
import time
from pathlib import Path


def _hwm_kib(pid: int) -> int:
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1])
    except OSError:
        pass
    return 0


def run_measured(cmd: list[str], env=None) -> tuple[float, float, float, int, str]:
    """(seconds, driver peak MiB, largest process of the tree MiB, exit status, stderr tail)."""
    t = time.perf_counter()
    p = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env)
    peak = 0
    while True:
        peak = max(peak, _hwm_kib(p.pid))
        # WNOWAIT: the exited process stays readable in /proc for one last sample
        if os.waitid(os.P_PID, p.pid, os.WEXITED | os.WNOHANG | os.WNOWAIT) is not None:
            peak = max(peak, _hwm_kib(p.pid))
            break
        time.sleep(0.02)
    _, status, usage = os.wait4(p.pid, 0)
    wall = time.perf_counter() - t
    err = p.stderr.read().decode()[-600:]
    return wall, peak / 1024, usage.ru_maxrss / 1024, os.waitstatus_to_exitcode(status), err
