"""Checkpoints: one self-verifying msgpack file with every piece of state a run needs to resume.

Layout of ``checkpoint/state.msgpack``: a SHA-256 digest of the payload, a newline, then the
msgpack payload. Numpy arrays are stored with dtype and shape, so learner pytrees, curriculum
states and env states all round-trip bit-exactly. A truncated or edited file fails the digest
check and is reported as corrupt instead of resuming from garbage.
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Any

import flax.serialization
import jax
import msgpack
import numpy as np

from safe_curricula.errors import CheckpointError
from safe_curricula.experiment.io import atomic_write_bytes, storage

FILENAME = "state.msgpack"
_ARRAY_EXT = 1


def _encode(obj: Any) -> Any:
    if isinstance(obj, (np.ndarray, jax.Array)):
        array = np.asarray(obj)
        header = msgpack.packb([array.dtype.str, list(array.shape)])
        return msgpack.ExtType(_ARRAY_EXT, header + array.tobytes())
    if isinstance(obj, np.generic):
        return obj.item()
    raise TypeError(f"cannot checkpoint object of type {type(obj).__name__}")


def _decode(code: int, data: bytes) -> Any:
    if code != _ARRAY_EXT:
        return msgpack.ExtType(code, data)
    unpacker = msgpack.Unpacker(raw=False)
    unpacker.feed(data)
    dtype, shape = next(unpacker)
    offset = unpacker.tell()
    return np.frombuffer(data[offset:], dtype=np.dtype(dtype)).reshape(shape).copy()


def save_checkpoint(directory: Path, payload: dict[str, Any]) -> None:
    body = msgpack.packb(payload, default=_encode, use_bin_type=True)
    digest = hashlib.sha256(body).hexdigest().encode()
    atomic_write_bytes(directory / FILENAME, digest + b"\n" + body)


def load_checkpoint(directory: Path) -> dict[str, Any]:
    path = directory / FILENAME
    if not path.is_file():
        raise CheckpointError(f"no checkpoint at '{path}': start the run without --resume")
    with storage(path, "read"):
        data = path.read_bytes()
    digest, _, body = data.partition(b"\n")
    if hashlib.sha256(body).hexdigest().encode() != digest:
        raise CheckpointError(f"checkpoint '{path}' is corrupt (checksum mismatch): delete it to restart the run")
    try:
        return msgpack.unpackb(body, ext_hook=_decode, raw=False, strict_map_key=False)
    except (ValueError, msgpack.UnpackException) as exc:
        raise CheckpointError(f"checkpoint '{path}' cannot be decoded ({exc}): delete it to restart the run") from None


def pytree_to_plain(tree: Any) -> Any:
    """A learner-state pytree as nested dicts of numpy arrays (flax's state-dict convention)."""
    return jax.tree.map(np.asarray, flax.serialization.to_state_dict(tree))


def pytree_from_plain(template: Any, plain: Any) -> Any:
    try:
        return flax.serialization.from_state_dict(template, plain)
    except (KeyError, ValueError, TypeError) as exc:
        raise CheckpointError(f"checkpoint does not match this learner's state ({exc})") from None
