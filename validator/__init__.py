"""Independent validator of written datasets (`dataengine-validate`).

It reads only a dataset directory (meta/info.json, meta/canonical.json, meta/contract.yaml, the manifest,
parquet and video) plus `contracts/` as data, and re-implements what it must check (6-D decoding,
statistics) from the paper's definitions. It never imports `dataengine`, `adapters` or `model`: a bug in
the engine must not be mirrored in its checker. The checks land with the validator issue.
"""
