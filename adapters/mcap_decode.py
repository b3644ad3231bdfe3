"""Decoders for self-describing MCAP channels: JSON, protobuf and ROS 2 CDR, from the file's own schemas.

They implement the `mcap` library's `DecoderFactory` interface, so any `mcap` reader can use them, and add a
batch form for the readers here: JSON parses a whole topic in one `json.loads` call (a list of its messages),
protobuf builds the message class from the FileDescriptorSet in the channel's schema record (protobuf's
descriptor pool and message factory; no generated code, no .proto compiler), CDR goes through rosbags with the
types registered from the ros2msg schema.

A schema that does not parse or a message that does not decode raises `DecodeError`, one line naming the
schema or the message's position in the topic.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable, Sequence
from typing import Any

from mcap.decoder import DecoderFactory

ENCODINGS = ("json", "protobuf", "cdr")  # message encodings read here


class DecodeError(ValueError):
    pass


_PROTO_CLASSES: dict[tuple[str, bytes], type] = {}  # (type name, schema digest) -> message class


def proto_class(name: str, data: bytes) -> type:
    """The protobuf message class `name` from a serialized FileDescriptorSet (the Foxglove convention)."""
    key = (name, hashlib.sha256(data).digest())
    cls = _PROTO_CLASSES.get(key)
    if cls is not None:
        return cls
    try:
        from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
    except ImportError:  # an optional dependency; the engine refuses such a source before reading it
        raise DecodeError("protobuf messages need the protobuf package, which is not installed") from None

    try:
        fds = descriptor_pb2.FileDescriptorSet.FromString(bytes(data))
        pool = descriptor_pool.DescriptorPool()  # one per schema: two schemas may define a file differently
        message_factory.GetMessages(list(fds.file), pool=pool)  # adds the files in dependency order
    except Exception as e:  # DecodeError, TypeError (a bad descriptor), KeyError (a missing dependency)
        raise DecodeError(
            f"schema {name!r} is not a usable FileDescriptorSet: {type(e).__name__}: {e}"
        ) from None
    try:
        cls = message_factory.GetMessageClass(pool.FindMessageTypeByName(name))
    except KeyError:
        files = ", ".join(f.name for f in fds.file) or "none"
        raise DecodeError(
            f"schema {name!r}: its FileDescriptorSet ({files}) does not define {name}"
        ) from None
    _PROTO_CLASSES[key] = cls
    return cls


def _json_all(raws: Sequence[bytes]) -> list:
    try:
        return json.loads(b"[" + b",".join(raws) + b"]")  # one parse for the topic
    except ValueError:
        for k, r in enumerate(raws):  # name the first message that is not JSON
            try:
                json.loads(r)
            except ValueError as e:
                raise DecodeError(f"message {k} is not JSON: {e}") from None
        raise


def _proto_all(cls: type, raws: Sequence[bytes]) -> list:
    parse = cls.FromString
    try:
        return [parse(r) for r in raws]
    except Exception:
        for k, r in enumerate(raws):
            try:
                parse(r)
            except Exception as e:
                raise DecodeError(f"message {k} does not decode as {cls.DESCRIPTOR.full_name}: {e}") from None
        raise


class MessageDecoders(DecoderFactory):
    """JSON, protobuf and (with a rosbags typestore) ROS 2 CDR decoders for MCAP channels."""

    def __init__(self, typestore=None):
        self.typestore = typestore

    def batch_decoder(self, encoding: str, schema) -> Callable[[Sequence[bytes]], list] | None:
        """A decoder of all messages of one channel at once, or None when the encoding is not read here.
        Raises DecodeError for a schema it cannot use."""
        name = schema.name if schema is not None else ""
        if encoding == "json":
            return _json_all
        if encoding == "protobuf":
            if schema is None or schema.encoding != "protobuf":
                raise DecodeError(f"a protobuf channel needs a protobuf schema, not {_enc(schema)}")
            cls = proto_class(name, schema.data)
            return lambda raws: _proto_all(cls, raws)
        if encoding == "cdr":
            if self.typestore is None or schema is None or schema.encoding != "ros2msg":
                raise DecodeError(f"a CDR channel needs a ros2msg schema, not {_enc(schema)}")
            store = self.typestore

            def cdr_all(raws):
                try:
                    return [store.deserialize_cdr(r, name) for r in raws]
                except Exception as e:
                    raise DecodeError(f"cannot decode {name}: {type(e).__name__}: {e}") from None

            return cdr_all
        return None

    def decoder_for(self, message_encoding: str, schema) -> Callable[[bytes], Any] | None:
        """The `mcap` DecoderFactory interface: one message at a time."""
        batch = self.batch_decoder(message_encoding, schema)
        return None if batch is None else (lambda data: batch([data])[0])


def _enc(schema) -> str:
    return "no schema" if schema is None else f"a {schema.encoding or 'self-describing'} schema"
