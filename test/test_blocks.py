"""The block encoding (binding) and the CDR encoders, byte for byte, without ROS.

Each CDR check compares against mcap_ros2's serializer (an independent
implementation of the same XCDR1 rules) on messages whose strings and
sequences have every length mod 4 and 8, so a wrong alignment shows.
"""

import array
import re

import numpy as np
import pytest
from mcap_ros2._dynamic import serialize_dynamic

from bearing_sim_ros.io import blocks, cdr
from bearing_sim_ros.io.ros_types import SCHEMAS

ENCODERS = {t: serialize_dynamic(t, SCHEMAS[t])[t] for t in SCHEMAS}


def reference(type_name, fields):
    fields = dict(fields)
    if type_name == blocks.TYPE:
        fields["data"] = array.array("d", np.asarray(fields["data"], dtype=float).tobytes())
    return bytes(ENCODERS[type_name](fields))


def stamp(sec=7, nanosec=123):
    return {"sec": sec, "nanosec": nanosec}


@pytest.mark.parametrize("n,c", [(1, 1), (3, 2), (960, 2), (5, 3)])
def test_encode_decode_round_trip_and_layout(n, c):
    rng = np.random.default_rng(n * 10 + c)
    x = rng.normal(size=(n, c))
    enc = blocks.encode(1.25, 48000.0, 17, 3, x)
    dims = enc["layout"]["dim"]
    assert dims == [{"label": "sample", "size": n, "stride": n * c},
                    {"label": "channel", "size": c, "stride": c}]
    assert enc["layout"]["data_offset"] == 4 == blocks.DATA_OFFSET
    assert enc["data"][:4].tolist() == [1.25, 48000.0, 17.0, 3.0]
    assert np.array_equal(enc["data"][4:], x.ravel())
    d = blocks.decode(enc)
    assert (d.t0, d.sample_rate, d.seq, d.dropped) == (1.25, 48000.0, 17, 3)
    assert isinstance(d.seq, int) and isinstance(d.dropped, int)
    assert np.array_equal(d.samples, x)
    assert np.allclose(d.t, 1.25 + np.arange(n) / 48000.0, rtol=0, atol=1e-15)
    assert d.t_end == pytest.approx(1.25 + n / 48000.0, abs=1e-15)
    # The same bytes through CDR and back, without any message object.
    wire = cdr.encode(blocks.TYPE, enc)
    assert wire == reference(blocks.TYPE, enc)
    back = blocks.decode_cdr(wire)
    assert (back.t0, back.sample_rate, back.seq, back.dropped) == (1.25, 48000.0, 17, 3)
    assert np.array_equal(back.samples, x)


def test_a_single_channel_may_be_given_as_a_vector():
    d = blocks.decode(blocks.encode(0.0, 10.0, 0, 0, np.arange(4.0)))
    assert d.samples.shape == (4, 1) and d.samples[:, 0].tolist() == [0.0, 1.0, 2.0, 3.0]


def test_decode_reads_message_objects_too():
    class Dim:
        def __init__(self, label, size, stride):
            self.label, self.size, self.stride = label, size, stride

    class Layout:
        dim = [Dim("sample", 2, 4), Dim("channel", 2, 2)]
        data_offset = 4

    class Msg:
        layout = Layout()
        data = [0.5, 100.0, 2.0, 1.0, 1.0, 2.0, 3.0, 4.0]

    d = blocks.decode(Msg())
    assert (d.t0, d.seq, d.dropped) == (0.5, 2, 1) and d.samples.tolist() == [[1, 2], [3, 4]]


def _enc(**layout):
    enc = blocks.encode(0.0, 10.0, 0, 0, np.zeros((3, 2)))
    enc["layout"].update(layout)
    return enc


@pytest.mark.parametrize("mutate,match", [
    (lambda e: e["layout"].update(dim=e["layout"]["dim"][:1]), "expected"),
    (lambda e: e["layout"]["dim"][0].update(label="row"), "expected"),
    (lambda e: e["layout"]["dim"][1].update(label="col"), "expected"),
    (lambda e: e["layout"].update(data_offset=3), "offset"),
    (lambda e: e["layout"]["dim"][0].update(stride=5), "strides"),
    (lambda e: e["layout"]["dim"][1].update(stride=1), "strides"),
    (lambda e: e.update(data=e["data"][:-1]), "data has 9 values, layout says 10"),
])
def test_layouts_that_break_the_encoding_are_refused(mutate, match):
    enc = _enc()
    mutate(enc)
    with pytest.raises(blocks.BlockFormatError, match=match):
        blocks.decode(enc)


def test_truncated_or_foreign_cdr_is_refused():
    wire = cdr.encode(blocks.TYPE, blocks.encode(0.0, 10.0, 0, 0, np.ones((4, 2))))
    with pytest.raises(blocks.BlockFormatError, match="little-endian"):
        blocks.decode_cdr(b"\x01\x00" + wire[2:])           # big-endian header
    with pytest.raises(blocks.BlockFormatError, match="little-endian"):
        blocks.decode_cdr(wire[:7])
    with pytest.raises(blocks.BlockFormatError, match="declares 12 values"):
        blocks.decode_cdr(wire[:-8])
    with pytest.raises(blocks.BlockFormatError, match="ends inside its layout"):
        blocks.decode_cdr(wire[:30])
    many = bytearray(wire)
    many[4:8] = (17).to_bytes(4, "little")
    with pytest.raises(blocks.BlockFormatError, match="17 entries"):
        blocks.decode_cdr(bytes(many))
    # The largest count that is allowed gets as far as reading the dims (and runs out).
    sixteen = bytearray(wire)
    sixteen[4:8] = (16).to_bytes(4, "little")
    with pytest.raises(blocks.BlockFormatError, match="ends inside its layout"):
        blocks.decode_cdr(bytes(sixteen))
    # Eight bytes are a header and a count of 0: long enough to be CDR, not a block.
    with pytest.raises(blocks.BlockFormatError, match="ends inside its layout"):
        blocks.decode_cdr(b"\x00\x01\x00\x00" + bytes(4))


def test_every_truncation_is_refused_with_the_right_reason():
    """Cut a block's CDR at every byte: inside the layout, then inside the data."""
    x = np.arange(8.0).reshape(4, 2)
    wire = cdr.encode(blocks.TYPE, blocks.encode(0.5, 10.0, 1, 0, x))
    layout_end = len(wire) - 12 * 8 - 4        # 12 doubles, 4 bytes of padding before them
    assert wire[layout_end - 4:layout_end] == (12).to_bytes(4, "little")   # the data length
    for cut in range(8, layout_end):
        with pytest.raises(blocks.BlockFormatError, match="ends inside its layout"):
            blocks.decode_cdr(wire[:cut])
    for cut in range(layout_end, len(wire)):
        with pytest.raises(blocks.BlockFormatError, match="declares 12 values"):
            blocks.decode_cdr(wire[:cut])
    assert np.array_equal(blocks.decode_cdr(wire).samples, x)


def test_every_byte_of_a_length_field_counts():
    """A label length with its high byte set sends the reader past the end."""
    wire = bytearray(cdr.encode(blocks.TYPE, blocks.encode(0.0, 10.0, 0, 0, np.ones((2, 2)))))
    assert wire[8:12] == (7).to_bytes(4, "little")      # len("sample") + NUL
    wire[11] = 1
    with pytest.raises(blocks.BlockFormatError, match="ends inside its layout"):
        blocks.decode_cdr(bytes(wire))


def test_a_decoded_block_is_a_value_that_cannot_be_changed():
    d = blocks.decode(blocks.encode(0.0, 10.0, 3, 0, np.ones((2, 2))))
    with pytest.raises(AttributeError):
        d.seq = 4


@pytest.mark.parametrize("label", ["", "a", "ab", "abc", "abcd", "abcdefg"])
def test_odd_labels_align_like_the_reference(label):
    enc = blocks.encode(0.0, 1.0, 0, 0, np.arange(6.0).reshape(3, 2))
    enc["layout"]["dim"][0]["label"] = label
    wire = cdr.encode(blocks.TYPE, enc)
    assert wire == reference(blocks.TYPE, enc)
    # decode_cdr reads the label back exactly (and refuses it: it is not "sample").
    with pytest.raises(blocks.BlockFormatError, match=re.escape(f"('{label}', 3, 6)")):
        blocks.decode_cdr(wire)


def test_empty_data_is_encoded_like_the_reference():
    f = {"layout": {"dim": [], "data_offset": 0}, "data": np.zeros(0)}
    assert cdr.encode(blocks.TYPE, f) == reference(blocks.TYPE, f)


@pytest.mark.parametrize("frame", ["", "x", "imu_ab", "right_imu"])
def test_imu_bytes_match_the_reference(frame):
    rng = np.random.default_rng(len(frame))
    f = {"header": {"stamp": stamp(3, 999_999_999), "frame_id": frame},
         "orientation": dict(zip("xyzw", rng.normal(size=4))),
         "orientation_covariance": rng.normal(size=9).tolist(),
         "angular_velocity": dict(zip("xyz", rng.normal(size=3))),
         "angular_velocity_covariance": rng.normal(size=9).tolist(),
         "linear_acceleration": dict(zip("xyz", rng.normal(size=3))),
         "linear_acceleration_covariance": rng.normal(size=9).tolist()}
    assert cdr.encode("sensor_msgs/msg/Imu", f) == reference("sensor_msgs/msg/Imu", f)


@pytest.mark.parametrize("names,pos,vel,eff", [
    ([], [], [], []),
    (["shaft"], [1.5], [2.5], [0.0]),
    (["a", "bcd", "efgh"], [], [1.0], [2.0, 3.0]),
    (["abcde", "x"], [0.1, 0.2, 0.3], [], [4.0]),
])
def test_joint_state_bytes_match_the_reference(names, pos, vel, eff):
    f = {"header": {"stamp": stamp(), "frame_id": "ab"}, "name": names, "position": pos,
         "velocity": vel, "effort": eff}
    assert cdr.encode("sensor_msgs/msg/JointState", f) == \
        reference("sensor_msgs/msg/JointState", f)


@pytest.mark.parametrize("n_status", [0, 1, 3])
def test_diagnostic_array_bytes_match_the_reference(n_status):
    status = [{"level": k % 4, "name": "n" * (k + 1), "message": "msg" * k,
               "hardware_id": "/bearing_sim" + "x" * k,
               "values": [{"key": f"k{j}" * (j + 1), "value": str(j * 1.5)} for j in range(k + 1)]}
              for k in range(n_status)]
    f = {"header": {"stamp": stamp(0, 5), "frame_id": ""}, "status": status}
    assert cdr.encode("diagnostic_msgs/msg/DiagnosticArray", f) == \
        reference("diagnostic_msgs/msg/DiagnosticArray", f)


def test_clock_bytes_match_the_reference():
    for sec, ns in ((0, 0), (1, 5), (2**31 - 1, 999_999_999), (-3, 7)):
        f = {"clock": stamp(sec, ns)}
        assert cdr.encode("rosgraph_msgs/msg/Clock", f) == \
            reference("rosgraph_msgs/msg/Clock", f)
