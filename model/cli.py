"""`mmabc` entry point; training and inference are not implemented yet."""

import sys


def main() -> None:
    print("mmabc: not yet available (the model lands with its own issue)", file=sys.stderr)
    sys.exit(2)
