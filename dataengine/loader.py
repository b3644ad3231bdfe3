"""The training loader's public home: `from dataengine.loader import make_dataloader` (and the rest of
`dataengine.readers.loader`), kept stable for training jobs and the `model` package."""

from .readers.loader import *  # noqa: F403
