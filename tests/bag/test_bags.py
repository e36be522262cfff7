"""Bags written by the engine (the graph writes the same bytes, see tests/graph): independent
readers, counts and stamps, truncation, bad files, controller replay."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from mcap.writer import Writer

from msgs_schema import contract as C
from msgs_schema import messages as M
from msgs_schema.definitions import DEFINITIONS, TYPE_HASHES
from msgs_schema.msgdef import schema_text
from tiltrotor_ros.bag.engine_bag import simulate_to_bag
from tiltrotor_ros.bag.evaluate import evaluate
from tiltrotor_ros.bag.reader import BagError, read_flight
from tiltrotor_ros.bag.replay import replay_controller
from tiltrotor_ros.engine import RunConfig

ROOT = Path(__file__).resolve().parents[2]
N = 1500


@pytest.fixture(scope="module")
def engine_bag(tmp_path_factory):
    bag = tmp_path_factory.mktemp("bags") / "walk"
    cfg = RunConfig(gait="walk", reference="circle", duration_s=N / 1000, sup_start_s=0.5)
    result = simulate_to_bag(cfg, bag)
    return bag, result


def cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "tiltrotor_ros.cli.main", *args],
        capture_output=True,
        text=True,
        timeout=120,
    )


def test_layout_is_rosbag2(engine_bag):
    bag, _ = engine_bag
    assert (bag / "metadata.yaml").is_file() and (bag / f"{bag.name}_0.mcap").is_file()


def test_rosbags_reads_every_channel(engine_bag):
    rosbags = pytest.importorskip("rosbags.highlevel")
    from rosbags.typesys import Stores, get_typestore

    bag, result = engine_bag
    with rosbags.AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as r:
        seen = {c.topic: (c.msgtype, c.msgcount) for c in r.connections}
        assert seen == {C.resolve(t.name): (t.type, N) for t in C.TOPICS}
        odom = [c for c in r.connections if c.topic == "/tiltrotor/odom"]
        pos = []
        for c, ts, raw in r.messages(connections=odom):
            m = r.deserialize(raw, c.msgtype)
            assert ts == m.header.stamp.sec * 10**9 + m.header.stamp.nanosec
            assert m.header.frame_id == "world" and m.child_frame_id == "base_link"
            pos.append((m.pose.pose.position.x, m.pose.pose.position.y, m.pose.pose.position.z))
        assert np.array_equal(np.array(pos), result.position)
        js = [c for c in r.connections if c.topic == "/tiltrotor/rotor_cmd"]
        for c, _, raw in r.messages(connections=js):
            m = r.deserialize(raw, c.msgtype)
            assert list(m.name) == ["rotor_1", "rotor_2", "rotor_3", "rotor_4"]
            assert np.array_equal(m.velocity, result.rotor_cmd[0])
            break


def test_mcap_ros2_reads_every_message(engine_bag):
    reader = pytest.importorskip("mcap_ros2.reader")
    bag, _ = engine_bag
    counts: dict[str, int] = {}
    for m in reader.read_ros2_messages(str(next(bag.glob("*.mcap")))):
        counts[m.channel.topic] = counts.get(m.channel.topic, 0) + 1
        assert set(m.channel.metadata) == {"offered_qos_profiles", "topic_type_hash"}
        assert m.schema.encoding == "ros2msg" and m.channel.message_encoding == "cdr"
        if m.channel.topic.endswith("/reference") and counts[m.channel.topic] == 1:
            assert list(m.ros_msg.joint_names) == ["x", "y", "z", "yaw"]
            assert m.ros_msg.points[0].positions[0] == pytest.approx(5.0)
    assert counts == {C.resolve(t.name): N for t in C.TOPICS}


def test_handshake_topics_hold_n_messages_with_log_time_equal_to_stamp(engine_bag):
    from mcap.reader import make_reader

    bag, _ = engine_bag
    with open(next(bag.glob("*.mcap")), "rb") as f:
        r = make_reader(f)
        summary = r.get_summary()
        assert r.get_header().profile == "ros2"
        assert summary.statistics.message_count == N * len(C.TOPICS)
        assert summary.chunk_indexes, "chunked"
        for _, _ch, msg in r.iter_messages():
            assert msg.log_time == msg.publish_time == M.stamp_of(msg.data)
        metas = {m.name for m in r.iter_metadata()}
        assert {"rosbag2", "tiltrotor"} <= metas


def test_eval_matches_the_engine(engine_bag):
    bag, result = engine_bag
    s = evaluate(read_flight(bag), 0.5)
    assert s["sup_error_m"] == result.summary()["sup_error_m"]
    assert s["steps"] == N and s["truncated"] is False and s["status"] == "ok"
    assert s["rotor_speed_min_rad_s"] > 0 and s["min_abs_det_normalized"] > 0.3


def test_eval_plots(engine_bag, tmp_path):
    pytest.importorskip("matplotlib")
    bag, _ = engine_bag
    out = cli("eval", str(bag), "--from", "0.5", "--plot", str(tmp_path), "--json")
    assert out.returncode == 0, out.stderr
    names = {Path(p).name for p in json.loads(out.stdout)["plots"]}
    assert names == {"path_xy.png", "error.png", "attitude.png", "rotor_speeds.png", "tilt.png"}


def test_truncated_bag_is_read_up_to_its_last_complete_record(engine_bag, tmp_path):
    bag, _ = engine_bag
    src = next(bag.glob("*.mcap"))
    cut = tmp_path / "cut.mcap"
    data = src.read_bytes()
    cut.write_bytes(data[: int(len(data) * 0.6)])
    f = read_flight(cut)
    assert f.truncated and 0 < f.steps < N
    out = cli("eval", str(cut), "--from", "0")
    assert out.returncode == 0 and "truncated" in out.stdout


@pytest.mark.parametrize(
    "kind", ["random", "text", "empty", "foreign_profile", "missing_topics", "absent"]
)
def test_bad_bags_give_one_line_and_exit_2(tmp_path, kind):
    p = tmp_path / "bad.mcap"
    if kind == "random":
        p.write_bytes(np.random.default_rng(1).bytes(5000))
    elif kind == "text":
        p.write_text("hello, not a bag\n" * 10)
    elif kind == "empty":
        p.write_bytes(b"")
    elif kind in ("foreign_profile", "missing_topics"):
        with open(p, "wb") as f:
            w = Writer(f)
            w.start(profile="ros2" if kind == "missing_topics" else "ros1", library="test")
            sid = w.register_schema(
                "rosgraph_msgs/msg/Clock",
                "ros2msg",
                schema_text("rosgraph_msgs/msg/Clock").encode(),
            )
            cid = w.register_channel("/clock", "cdr", sid)
            w.add_message(cid, log_time=0, data=M.clock(0), publish_time=0)
            w.finish()
    else:
        p = tmp_path / "nowhere"
    with pytest.raises(BagError):
        read_flight(p)
    out = cli("eval", str(p))
    assert out.returncode == 2
    assert len(out.stderr.strip().splitlines()) == 1 and "Traceback" not in out.stderr


def test_controller_replay_reproduces_recorded_commands(engine_bag):
    bag, _ = engine_bag
    r = replay_controller(str(bag))
    assert r.steps == N and r.exact
    out = cli("replay", str(bag), "--check", "--json")
    assert out.returncode == 0 and json.loads(out.stdout)["exact"] is True


def test_replay_detects_a_different_controller(engine_bag):
    from tiltrotor_ros.bag.replay import bag_run_config

    bag, _ = engine_bag
    cfg = bag_run_config(read_flight(bag))
    other = RunConfig(
        **{**cfg.__dict__, "controller": cfg.controller.__class__(decoupler="conventional")}
    )
    r = replay_controller(str(bag), other)
    assert not r.exact and r.mismatches > N // 2


def test_committed_sample_bag_evaluates():
    samples = sorted((ROOT / "bags").glob("sample*"))
    assert samples, "a sample bag is committed under bags/"
    for s in samples:
        out = cli("eval", str(s), "--from", "0", "--json")
        assert out.returncode == 0, out.stderr
        assert json.loads(out.stdout)["steps"] > 1000
        assert replay_controller(str(s)).exact


def test_schemas_are_rosbag2_style():
    text = schema_text("nav_msgs/msg/Odometry")
    assert text.startswith(DEFINITIONS["nav_msgs/msg/Odometry"].rstrip("\n"))
    for dep in (
        "std_msgs/Header",
        "geometry_msgs/PoseWithCovariance",
        "geometry_msgs/Vector3",
        "builtin_interfaces/Time",
    ):
        assert f"{'=' * 80}\nMSG: {dep}\n" in text
    assert all(h.startswith("RIHS01_") for h in TYPE_HASHES.values())


def test_vendored_definitions_match_the_installed_ones():
    pytest.importorskip("rclpy")
    from msgs_schema.vendor import collect, default_prefix

    prefix = default_prefix()
    if not (prefix / "share" / "nav_msgs").is_dir():
        prefix = Path(sys.prefix)
    texts, hashes = collect(prefix)
    assert texts == DEFINITIONS and hashes == TYPE_HASHES


def test_cdr_matches_rclpy_serialization():
    pytest.importorskip("rclpy")
    from nav_msgs.msg import Odometry
    from rclpy.serialization import deserialize_message, serialize_message
    from sensor_msgs.msg import JointState

    data = M.odom(
        12_000_000_007, (1.0, -2.0, 3.5), (0.9, 0.1, -0.2, 0.3), (4.0, 5.0, 6.0), (7.0, 8.0, 9.0)
    )
    m = deserialize_message(data, Odometry)
    assert (m.header.stamp.sec, m.header.stamp.nanosec) == (12, 7)
    assert (m.pose.pose.orientation.w, m.twist.twist.angular.z) == (0.9, 9.0)
    assert M.decode_odom(bytes(serialize_message(m))) == M.decode_odom(data)
    js = deserialize_message(M.rotor_cmd(5, (1.0, 2.0, 3.0, 4.0), (5.0, 6.0, 7.0, 8.0)), JointState)
    assert list(js.name) == ["rotor_1", "rotor_2", "rotor_3", "rotor_4"] and list(js.effort) == [
        5.0,
        6.0,
        7.0,
        8.0,
    ]
    assert M.decode_rotor_cmd(bytes(serialize_message(js))) == (
        5,
        (1.0, 2.0, 3.0, 4.0),
        (5.0, 6.0, 7.0, 8.0),
    )


def test_bag_writer_refuses_to_overwrite(engine_bag, tmp_path):
    bag, _ = engine_bag
    dst = tmp_path / "copy"
    shutil.copytree(bag, dst)
    out = cli("sim", "--duration", "0.1", "--bag", str(dst))
    assert out.returncode == 2 and "exists" in out.stderr
