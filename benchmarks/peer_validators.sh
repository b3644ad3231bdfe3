#!/usr/bin/env bash
# The community's LeRobot validators beside ours (not part of CI): lerobot-doctor 0.2.0, robovet 0.2.2 and
# physlint 0.4.0 in one venv, lerobot-lint 0.1.1 in another (it pins lerobot 0.4.4 and its torch). None is
# ever our dependency. benchmarks/peer_validators.py plants the defects and prints the tables.
#   usage: bash benchmarks/peer_validators.sh [--limit N]
set -euo pipefail
cd "$(dirname "$0")/.."
PEER=${PEER_VENV:-build/peer-venv}
LINT=${LINT_VENV:-build/lint-venv}
if [ ! -x "$PEER/bin/robovet" ]; then
  python3 -m venv "$PEER"
  "$PEER/bin/pip" install -q lerobot-doctor==0.2.0 robovet==0.2.2 "physlint[video]==0.4.0"
fi
if [ ! -x "$LINT/bin/lelint" ]; then
  python3 -m venv "$LINT"
  "$LINT/bin/pip" install -q lerobot-lint==0.1.1
fi
make install >/dev/null
OMP_NUM_THREADS=1 .venv/bin/python benchmarks/peer_validators.py --peer-bin "$PEER/bin" --lint-bin "$LINT/bin" "$@"
