"""The block encoding of full-rate channels (binding; live and recorded alike).

A block of N samples of C channels travels as a ``std_msgs/Float64MultiArray``:

* ``layout.dim = [("sample", N, N*C), ("channel", C, C)]``
* ``layout.data_offset = 4``
* ``data[0:4] = [t0, sample_rate, seq, dropped]``: simulation time of the
  first sample (s), samples per second (Hz), block counter from 0, and the
  number of blocks lost before this one;
* then the samples, row-major N x C.

Blocks of one rig are contiguous: ``t0[k+1] = t0[k] + N / sample_rate``.

>>> enc = encode(0.02, 48000, 1, 0, np.array([[1.0, 2.0], [3.0, 4.0]]))
>>> enc["layout"]["dim"][0], enc["layout"]["data_offset"], enc["data"].tolist()
({'label': 'sample', 'size': 2, 'stride': 4}, 4, [0.02, 48000.0, 1.0, 0.0, 1.0, 2.0, 3.0, 4.0])
>>> decode(enc).samples.tolist()
[[1.0, 2.0], [3.0, 4.0]]
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["encode", "decode", "DecodedBlock", "BlockFormatError", "DATA_OFFSET", "HEADER",
           "TYPE"]

TYPE = "std_msgs/msg/Float64MultiArray"
HEADER = ("t0", "sample_rate", "seq", "dropped")
DATA_OFFSET = len(HEADER)


class BlockFormatError(ValueError):
    """A Float64MultiArray that does not follow the block encoding."""


@dataclass(frozen=True)
class DecodedBlock:
    """One received block."""

    t0: float            # s
    sample_rate: float   # Hz
    seq: int
    dropped: int
    samples: np.ndarray  # (N, C)

    @property
    def t(self) -> np.ndarray:
        """Time of each sample (s)."""
        return self.t0 + np.arange(self.samples.shape[0]) / self.sample_rate

    @property
    def t_end(self) -> float:
        """Time just after the last sample, the next block's t0 (s)."""
        return self.t0 + self.samples.shape[0] / self.sample_rate


def encode(t0: float, sample_rate: float, seq: int, dropped: int, samples: np.ndarray) -> dict:
    """Fields of a Float64MultiArray (plain dicts; ``data`` a float64 array)."""
    samples = np.asarray(samples, dtype=np.float64)
    if samples.ndim == 1:
        samples = samples[:, None]
    n, c = samples.shape
    data = np.empty(DATA_OFFSET + n * c)
    data[:DATA_OFFSET] = (t0, sample_rate, seq, dropped)
    data[DATA_OFFSET:] = samples.ravel()
    return {
        "layout": {
            "dim": [{"label": "sample", "size": n, "stride": n * c},
                    {"label": "channel", "size": c, "stride": c}],
            "data_offset": DATA_OFFSET,
        },
        "data": data,
    }


def decode(msg) -> DecodedBlock:
    """A block from a Float64MultiArray message or its field dict.

    Raises:
        BlockFormatError: the layout does not follow the encoding.
    """
    if isinstance(msg, dict):
        layout, data = msg["layout"], msg["data"]
        dims = [(d["label"], d["size"], d["stride"]) for d in layout["dim"]]
        offset = layout["data_offset"]
    else:
        layout, data = msg.layout, msg.data
        dims = [(d.label, d.size, d.stride) for d in layout.dim]
        offset = layout.data_offset
    if len(dims) != 2 or dims[0][0] != "sample" or dims[1][0] != "channel":
        raise BlockFormatError(f"layout.dim {dims!r}: expected [('sample', N, N*C), "
                               "('channel', C, C)]")
    (_, n, stride), (_, c, c_stride) = dims
    if offset != DATA_OFFSET or stride != n * c or c_stride != c:
        raise BlockFormatError(f"layout {dims!r} with data_offset {offset}: strides or offset "
                               "do not match the block encoding")
    arr = np.asarray(data, dtype=np.float64)
    if arr.size != DATA_OFFSET + n * c:
        raise BlockFormatError(f"data has {arr.size} values, layout says {DATA_OFFSET + n * c}")
    t0, fs, seq, dropped = arr[:DATA_OFFSET]
    return DecodedBlock(float(t0), float(fs), int(seq), int(dropped),
                        arr[DATA_OFFSET:].reshape(n, c))


def decode_cdr(data: bytes) -> DecodedBlock:
    """A block straight from its serialized Float64MultiArray (CDR, little endian).

    What ``decode`` does for a message object, without building one: a
    subscriber with ``raw=True`` saves rclpy's deserialization, and the samples
    are a view on the bytes.

    Raises:
        BlockFormatError: not a little-endian CDR Float64MultiArray in the block encoding.
    """
    buf = memoryview(data)
    if len(buf) < 8 or bytes(buf[:2]) != b"\x00\x01":
        raise BlockFormatError("not a little-endian CDR message")
    pos = 4                                    # alignment counts from here

    def u32(at: int) -> tuple[int, int]:
        at += -(at - 4) % 4
        if at + 4 > len(buf):
            raise BlockFormatError("message ends inside its layout")
        return int.from_bytes(buf[at:at + 4], "little"), at + 4

    count, pos = u32(pos)
    if count > 16:
        raise BlockFormatError(f"layout.dim has {count} entries")
    dims = []
    for _ in range(count):
        n, pos = u32(pos)
        label = bytes(buf[pos:pos + max(n - 1, 0)]).decode("utf-8", "replace")
        pos += n
        size, pos = u32(pos)
        stride, pos = u32(pos)
        dims.append((label, size, stride))
    offset, pos = u32(pos)
    length, pos = u32(pos)
    pos += -(pos - 4) % 8
    if pos + 8 * length > len(buf):
        raise BlockFormatError(f"data declares {length} values, the message holds fewer")
    arr = np.frombuffer(buf, dtype="<f8", count=length, offset=pos)
    return decode({"layout": {"dim": [{"label": a, "size": b, "stride": c} for a, b, c in dims],
                              "data_offset": offset}, "data": arr})
