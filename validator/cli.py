"""`dataengine-validate` entry point; the checks are not implemented yet."""

import sys


def main() -> None:
    print("dataengine-validate: not yet available (the validator lands with its own issue)", file=sys.stderr)
    sys.exit(2)
