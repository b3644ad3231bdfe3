"""A subprocess in which the optional modules cannot be imported, as in a core-only install: how the tests
check that a command needing an extra names it in one line (tests/project/test_extras.py and the MCAP
protobuf tests)."""

import os
import subprocess
import sys

from dataengine.base.extras import EXTRA_OF

HIDE = """
import sys, runpy
class Hide:
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in {hidden!r}:
            raise ModuleNotFoundError(f"No module named {{name!r}}", name=name)
sys.meta_path.insert(0, Hide())
sys.argv = {argv!r}
runpy.run_module({module!r}, run_name="__main__")
"""


def run_hidden(tmp_path, *argv, module="dataengine.cli", hidden=tuple(EXTRA_OF)):
    """`python -m module argv...` with the `hidden` top-level modules unimportable."""
    code = HIDE.format(hidden=set(hidden), argv=[module, *map(str, argv)], module=module)
    env = dict(os.environ, DATAENGINE_CACHE_DIR=str(tmp_path / "cache"))
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=tmp_path)
