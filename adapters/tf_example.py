"""`tf.train.Example`, the record type of TFDS/RLDS shards, as protobuf messages without TensorFlow.

The message types are declared here from their public wire schema (tensorflow/core/example/feature.proto
and example.proto: field numbers and types, nothing else) and built with protobuf's descriptor pool, so
parsing runs in protobuf's C implementation.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

_PACKAGE = "dataengine.tfexample"  # our own package name: no clash with a real tensorflow in the process


@lru_cache(maxsize=1)
def example_class():
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

    F = descriptor_pb2.FieldDescriptorProto
    fd = descriptor_pb2.FileDescriptorProto(
        name="dataengine_tf_example.proto", package=_PACKAGE, syntax="proto3"
    )

    def message(name: str, *fields: tuple[str, int, int, int, str | None], oneof: str | None = None):
        m = fd.message_type.add(name=name)
        if oneof:
            m.oneof_decl.add(name=oneof)
        for fname, number, ftype, label, type_name in fields:
            f = m.field.add(name=fname, number=number, type=ftype, label=label)
            if type_name:
                f.type_name = f".{_PACKAGE}.{type_name}"
            if oneof:
                f.oneof_index = 0
        return m

    rep, opt = F.LABEL_REPEATED, F.LABEL_OPTIONAL
    message("BytesList", ("value", 1, F.TYPE_BYTES, rep, None))
    message("FloatList", ("value", 1, F.TYPE_FLOAT, rep, None))  # packed: proto3's default
    message("Int64List", ("value", 1, F.TYPE_INT64, rep, None))
    message(
        "Feature",
        ("bytes_list", 1, F.TYPE_MESSAGE, opt, "BytesList"),
        ("float_list", 2, F.TYPE_MESSAGE, opt, "FloatList"),
        ("int64_list", 3, F.TYPE_MESSAGE, opt, "Int64List"),
        oneof="kind",
    )
    features = message("Features", ("feature", 1, F.TYPE_MESSAGE, rep, "Features.FeatureEntry"))
    entry = features.nested_type.add(name="FeatureEntry")
    entry.options.map_entry = True
    entry.field.add(name="key", number=1, type=F.TYPE_STRING, label=opt)
    entry.field.add(name="value", number=2, type=F.TYPE_MESSAGE, label=opt, type_name=f".{_PACKAGE}.Feature")
    message("Example", ("features", 1, F.TYPE_MESSAGE, opt, "Features"))
    pool = descriptor_pool.DescriptorPool()
    pool.Add(fd)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(f"{_PACKAGE}.Example"))


def parse_example(data: bytes) -> dict:
    """feature name -> np.ndarray (float32 or int64) or list[bytes]."""
    ex = example_class()()
    ex.ParseFromString(data)
    out: dict = {}
    for name, feat in ex.features.feature.items():
        kind = feat.WhichOneof("kind")
        if kind == "float_list":
            out[name] = np.asarray(feat.float_list.value, dtype=np.float32)
        elif kind == "int64_list":
            out[name] = np.asarray(feat.int64_list.value, dtype=np.int64)
        elif kind == "bytes_list":
            out[name] = list(feat.bytes_list.value)
        else:
            out[name] = np.zeros(0, dtype=np.float32)  # a feature with no values
    return out


def build_example(values: dict) -> bytes:
    """The inverse of parse_example (for tests and fixtures): floats, ints or bytes per feature."""
    ex = example_class()()
    for name, v in values.items():
        feat = ex.features.feature[name]
        if isinstance(v, list) and (not v or isinstance(v[0], bytes)):
            feat.bytes_list.value.extend(v)
        elif np.asarray(v).dtype.kind in "iub":
            feat.int64_list.value.extend(np.asarray(v, dtype=np.int64).ravel().tolist())
        else:
            feat.float_list.value.extend(np.asarray(v, dtype=np.float32).ravel().tolist())
    return ex.SerializeToString()
