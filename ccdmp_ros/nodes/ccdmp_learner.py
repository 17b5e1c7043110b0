# Copyright 2026 ccdmp_ros maintainers
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
Node ``ccdmp_learner``: fits CCDMP models from recorded demonstrations, records new ones.

Parameters
----------
bag_path : string
    rosbag2 bag (folder, .db3 or .mcap) to learn from; set by ``record_stop``.
leader_topic : string, default ``/partner/pose``
    Leader PoseStamped topic in the bag (and to record). Empty: no leader; only for
    ``discrete-periodic``, whose follower trajectory is then decomposed into a discrete leader
    and a periodic follower.
follower_topic : string, default ``/robot/pose``
mode : string, default ``discrete-discrete``
    ``discrete-discrete``, ``discrete-periodic``, ``periodic-discrete`` or ``periodic-periodic``.
n_basis : integer, default 30
    Basis functions per primitive, in [2, 1000].
output_path : string, default empty
    Model file to write, inside ``model_dir`` (a relative path is relative to the working
    directory, like ``model_dir``: ``ccdmp_models/handover.yaml``); empty: a new file
    ``model-<mode>-<date>-<time>.yaml`` under ``model_dir``. A path that leaves ``model_dir``
    (absolute elsewhere, ``..``, a symlink pointing out; compared with every symlink resolved)
    is refused at ``learn``, and so is one naming the bag learnt from.
model_dir : string, default ``ccdmp_models``
    The only folder the node writes into: new models and recorded bags (relative paths are
    relative to the working directory of the node); created when needed. A folder that is a
    file, cannot be created or is read-only is refused: at start-up (exit 2 with the reason), when
    set, and at ``learn`` / ``record_start`` if it became so since.
smoothing_s : double, default 0.0
    Savitzky-Golay window of the derivatives in seconds; 0: the default (2 % of the
    demonstration's duration, at most 0.1 s).
leader_scaling : string, default ``rotation``
follower_scaling : string, default ``approach``
    Spatial scaling of a discrete leader and follower (``approach``, ``uniform``, ``rotation``,
    ``per-axis``, ``none``; see :mod:`ccdmp_ros.core.discrete_dmp`).
bag_paths : string array, default empty
    Several demonstrations: the bags learned together, one demonstration each (then ``bag_path``
    is not used); ``collect_recordings`` true makes every ``record_stop`` append its bag. Set it to
    ``[]`` to learn from ``bag_path`` alone again.
collect_recordings : bool, default false
leader_frame : string, default ``pose``
    How the follower hangs on the leader (``pose``, ``heading``, ``position``;
    :mod:`ccdmp_ros.core.leader_frame`).
leader_cutoff_hz : double, default 0.0
    Low-pass cut-off of the leader's orientation (0: none).
follower_end : string, default ``rest``
    Where the follower's local motion ends (``rest``, ``closest``, ``clip``).
follower_position_only : bool, default false
    The follower's stream carries no orientation (a skeleton keypoint published with an identity
    quaternion): none is learned, the robot keeps its own.
clean_recordings : bool, default false
    Clean the bags' pose streams as :mod:`ccdmp_ros.io.recordings` cleans a motion-capture export
    (dropouts and re-sent frames filled up to 0.1 s, tracking jumps above 10 m/s dropped); the
    import reports are then ``follower_import`` / ``leader_import`` in the answer.

Services (std_srvs/srv/Trigger)
-------------------------------
``/ccdmp_learner/learn``
    Fits with :func:`ccdmp_ros.io.jobs.learn_to_file` from ``bag_path``. Success: ``message`` is
    the JSON object of ``ccdmp learn``. Failure (bad bag, missing topic, too short or
    non-periodic demonstration, an ``output_path`` outside ``model_dir``, an unusable
    ``model_dir``, ...): ``success`` false and a one-line reason (logged as one line too); the
    node keeps serving. The node never writes a model itself: ``jobs`` writes atomically and only after a
    successful fit, so a failed fit leaves an existing ``output_path`` untouched.
``/ccdmp_learner/record_start`` / ``/ccdmp_learner/record_stop``
    Record ``leader_topic`` and ``follower_topic`` live (serialized messages, as received, with
    the node's ROS time as log time) into a new bag ``demo-<date>-<time>`` under ``model_dir``,
    written and committed every :data:`FLUSH_S` as it goes (a learner killed while recording
    leaves the demonstration up to then: a bag folder without ``metadata.yaml`` that reads as its
    lone ``.db3``); ``record_stop`` finishes it and sets ``bag_path`` to it. It fails (removes the
    bag and leaves ``bag_path`` alone) when a recorded topic got no message. A recording still
    open at shutdown is finished too. ``record_start`` says which topics have publishers (and warns
    at once about one that has none); each topic enters the bag at its first message with the QoS
    its publishers offered. ``record_stop`` answers JSON: ``bag``, ``messages`` (per topic),
    ``duration_s`` and ``topics``: per topic ``messages``, ``publishers`` (at the start),
    ``duration_s``, ``first_after_s`` (its first message after ``record_start``: a publisher matched
    late shows here and is warned about) and ``starts_moving`` / ``ends_moving`` (faster than
    :data:`MOVING_SPEED_M_S` over the first or last :data:`END_WINDOW_S`).

Threading
---------
The fit is CPU-bound and runs inside the ``learn`` service callback: rclpy offers no deferred
service response, and an ``async`` callback awaiting a worker thread busy-loops the
single-threaded executor and starves every other callback. So the node's own executor
(services and parameters) is busy for the duration of a fit -- and only it: the learner is its
own process, and the recording subscriptions live on a second node (``ccdmp_learner_recorder``,
the node's ``background_nodes``) spun by a second executor in its own thread, so a recording
keeps every message while a fit runs; a third thread writes the recording into its bag.
``MultiThreadedExecutor`` is avoided on purpose (it loses messages of high-rate streams; see
:mod:`ccdmp_ros.ros.executor`).

"""

from __future__ import annotations

from collections import deque
import json
import os
import shutil
import sys
import threading
import time
import traceback

from geometry_msgs.msg import PoseStamped
from rclpy.node import Node
from rclpy.qos import ReliabilityPolicy
from std_srvs.srv import Trigger

from ccdmp_ros.core.discrete_dmp import SCALING_MODES
from ccdmp_ros.core.errors import CCDMPError, first_line
from ccdmp_ros.core.leader_frame import ATTACHMENTS, FOLLOWER_ENDS, MAX_CUTOFF_HZ
from ccdmp_ros.io.files import check_inside, ensure_folder, folder_problem
from ccdmp_ros.io.recordings import ImportOptions
from ccdmp_ros.ros.executor import node_main
from ccdmp_ros.ros.parameters import (check_int_range, check_non_empty, check_non_negative, check_one_of, check_topic,
                                      DescribedParameters, ParamSpec, StringListSpec)
from ccdmp_ros.ros.qos import bag_qos_of_publishers, recording_qos

NODE_NAME = "ccdmp_learner"
RECORDER_NAME = "ccdmp_learner_recorder"
POSE_TYPE = "geometry_msgs/msg/PoseStamped"
MODES = ("discrete-discrete", "discrete-periodic", "periodic-discrete", "periodic-periodic")


def _model_dir_problem(folder: str) -> str | None:
    """Check of ``model_dir``: a writable folder, or one that can be created (nothing is created here)."""
    problem = folder_problem(folder)
    return None if problem is None else f"must be a writable folder: {problem}"


def _check_bag_paths(v) -> str | None:
    """Check of ``bag_paths``: distinct, non-empty paths (their existence is checked at ``learn``)."""
    paths = list(v or [])
    if any(not str(p).strip() for p in paths):
        return "must not contain an empty path"
    if len(set(paths)) != len(paths):
        return "names a bag twice: each bag is one demonstration"
    return None


PARAMS = (
    ParamSpec("bag_path", "", "Bag to learn from (set by record_stop).",
              constraints="bag folder, .db3 or .mcap, or empty"),
    ParamSpec("leader_topic", "/partner/pose",
              "Leader PoseStamped topic (empty: decompose the follower, discrete-periodic).",
              check_topic(allow_empty=True), constraints="topic name or empty"),
    ParamSpec("follower_topic", "robot/pose", "Follower PoseStamped topic.", check_topic(),
              constraints="topic name"),
    ParamSpec("mode", "discrete-discrete", "Leader-follower primitive kinds.",
              check_one_of(*MODES), constraints=", ".join(MODES)),
    ParamSpec("n_basis", 30, "Basis functions per primitive.", check_int_range(2, 1000),
              constraints="integer in [2, 1000]"),
    ParamSpec("output_path", "", "Model file to write, inside model_dir (empty: a new file under model_dir).",
              constraints="file path inside model_dir, or empty"),
    ParamSpec("model_dir", "ccdmp_models", "Folder of new models and recorded bags (the only one written to).",
              lambda v: check_non_empty(v) or _model_dir_problem(v),
              constraints="folder path: a folder, or one that can be created; writable"),
    ParamSpec("smoothing_s", 0.0, "Derivative smoothing window in s (0: 2 % of the duration, at most 0.1 s).",
              check_non_negative(10.0), constraints="0 <= smoothing_s <= 10"),
    ParamSpec("leader_scaling", "rotation", "Spatial scaling of a discrete leader.",
              check_one_of(*SCALING_MODES), constraints=", ".join(SCALING_MODES)),
    ParamSpec("follower_scaling", "approach", "Spatial scaling of a discrete follower in the leader's frame.",
              check_one_of(*SCALING_MODES), constraints=", ".join(SCALING_MODES)),
    StringListSpec("bag_paths", [], "Bags learned together, one demonstration each (empty: bag_path alone).",
                   _check_bag_paths, constraints="list of bag folders, .db3 or .mcap files; empty: bag_path"),
    ParamSpec("collect_recordings", False, "record_stop also appends its bag to bag_paths (several demonstrations).",
              constraints="true or false"),
    ParamSpec("leader_frame", "pose", "How the follower hangs on the leader: pose, heading or position.",
              check_one_of(*ATTACHMENTS), constraints=", ".join(ATTACHMENTS)),
    ParamSpec("leader_cutoff_hz", 0.0, "Low-pass of the leader's orientation in Hz (0: none).",
              check_non_negative(MAX_CUTOFF_HZ), constraints=f"0 <= leader_cutoff_hz <= {MAX_CUTOFF_HZ:g}"),
    ParamSpec("follower_end", "rest", "Where the follower's local motion ends: rest, closest or clip.",
              check_one_of(*FOLLOWER_ENDS), constraints=", ".join(FOLLOWER_ENDS)),
    ParamSpec("follower_position_only", False, "The follower was tracked without orientation: none is learned.",
              constraints="true or false"),
    ParamSpec("clean_recordings", False, "Clean the bags' pose streams as motion capture (dropouts, re-sent "
              "frames, tracking jumps; the import's default bounds).", constraints="true or false"),
)


def _new_path(folder: str, stem: str, suffix: str = "") -> str:
    """Return a path ``folder/stem-<date>-<time>[-n]suffix`` that does not exist (not even as a dangling symlink)."""
    base = os.path.join(folder, f"{stem}-{time.strftime('%Y%m%d-%H%M%S')}")
    path, n = base + suffix, 1
    while os.path.lexists(path):
        n += 1
        path = f"{base}-{n}{suffix}"
    return path


#: s: how often a recording in progress is written into its bag and committed. A learner killed while
#: recording keeps the demonstration up to the last of these (the bag then has no metadata.yaml and
#: reads as its lone .db3).
FLUSH_S = 0.25
#: Messages kept from each end of a recorded topic, to tell whether it starts or ends in motion.
END_MESSAGES = 50
#: s: the window at each end over which the speed is measured.
END_WINDOW_S = 0.1
#: m/s: faster than this over an end's window is "in motion" (a hand at rest jitters at mm/s).
MOVING_SPEED_M_S = 0.05
#: s: a first message later than this after record_start is reported (the publisher matched late).
LATE_FIRST_S = 0.5


def _end_speed(ends, first: bool) -> float | None:
    """Return the speed (m/s) over the first (or last) END_WINDOW_S of ``ends`` [(log ns, raw)], None if too short."""
    import numpy as np

    from msg_adapters import decode_pose_stamped

    rows = list(ends) if first else list(ends)[::-1]
    if len(rows) < 2:
        return None
    out = np.zeros(7)
    t0 = rows[0][0]
    decode_pose_stamped(rows[0][1], out)
    p0 = out[:3].copy()
    for ns, raw in rows[1:]:
        if abs(ns - t0) * 1e-9 >= END_WINDOW_S:
            decode_pose_stamped(raw, out)
            return float(np.linalg.norm(out[:3] - p0) / (abs(ns - t0) * 1e-9))
    return None


def topic_report(rec, topic: str) -> dict:
    """Return what ``record_stop`` says of a recorded topic: count, span, first message, in motion at the ends."""
    heads, tails = rec.heads[topic], rec.tails[topic]
    n = rec.counts[topic]
    report = {"messages": n, "publishers": rec.publishers[topic]}
    if n:
        first_s = (heads[0][0] - rec.start_ns) * 1e-9
        report.update(duration_s=round((tails[-1][0] - heads[0][0]) * 1e-9, 3), first_after_s=round(first_s, 3))
        for end, speed in (("starts_moving", _end_speed(heads, True)), ("ends_moving", _end_speed(tails, False))):
            report[end] = None if speed is None else bool(speed > MOVING_SPEED_M_S)
    return report


class _Recording:
    """
    A recording in progress, written into its bag as it goes by a thread of its own.

    The recorder's callbacks append ``(topic, log time ns, raw)`` to :attr:`pending` (atomic under
    the GIL: no lock on the 1 kHz path); the writer thread creates the bag (sqlite3 objects may only
    be used in the thread that created them) and every :data:`FLUSH_S` writes what arrived and
    commits it, so nothing but the last moment is lost when the process is killed, and a long
    recording does not pile up in memory.
    """

    def __init__(self, path, topics, qos, publishers_of, start_ns: int):
        self.path = path
        self.topics = topics
        self.qos = qos
        self.publishers_of = publishers_of  # topic -> the graph's publisher infos (their offered QoS)
        self.publishers = {t: len(publishers_of(t)) for t in topics}
        self._added = set()
        self.start_ns = start_ns
        self.subs = []
        self.pending: deque[tuple[str, int, bytes]] = deque()
        self.counts = dict.fromkeys(topics, 0)
        self.heads = {t: [] for t in topics}  # the first END_MESSAGES (log ns, raw) of each topic
        self.tails = {t: deque(maxlen=END_MESSAGES) for t in topics}  # and the last
        self.error: CCDMPError | None = None
        self.t_start = time.monotonic()
        self._stop = threading.Event()
        self._opened = threading.Event()
        self._thread = threading.Thread(target=self._run, name="ccdmp-recording", daemon=True)

    def start(self) -> None:
        """Create the bag and start writing; raise CCDMPError when the bag cannot be created."""
        self._thread.start()
        self._opened.wait()
        if self.error is not None:
            self._thread.join()
            raise self.error

    def finish(self) -> None:
        """Write what is left and close the bag (``metadata.yaml``); raise CCDMPError if writing failed."""
        self._stop.set()
        self._thread.join()
        if self.error is not None:
            raise self.error

    def _run(self) -> None:
        from ccdmp_ros.io.bags import RawBagWriter

        writer = None
        try:
            writer = RawBagWriter(self.path)
            writer.flush()
            self._opened.set()
            while not self._stop.wait(FLUSH_S):
                self._write(writer)
            self._write(writer)
            writer.close()
            writer = None
        except (CCDMPError, OSError) as exc:
            self.error = exc if isinstance(exc, CCDMPError) else CCDMPError(f"{exc.filename or ''} {exc.strerror}")
        except Exception as exc:  # noqa: B902 - the storage's own errors (sqlite3, rosbags): record_stop reports them
            self.error = CCDMPError(f"{self.path}: {type(exc).__name__}: {first_line(exc)}")
        finally:
            if writer is not None:
                try:
                    writer.close()  # what was committed stays readable
                except Exception:  # noqa: B902 - already failing: the first error is the one reported
                    pass
            self._opened.set()

    def _add_topic(self, writer, topic: str) -> None:
        """Add ``topic`` to the bag at its first message, with what its publishers offered (as ros2 bag record)."""
        from ccdmp_ros.io.bags import default_qos

        offered = bag_qos_of_publishers(self.publishers_of(topic))
        best_effort = self.qos[topic].reliability == ReliabilityPolicy.BEST_EFFORT
        writer.add_topic(topic, POSE_TYPE, qos=offered or [default_qos(best_effort=best_effort)])
        self._added.add(topic)

    def _write(self, writer) -> None:
        pending, counts = self.pending, self.counts
        while pending:
            topic, ns, raw = pending.popleft()
            if topic not in self._added:
                self._add_topic(writer, topic)
            writer.write(topic, ns, raw)
            counts[topic] += 1
            if counts[topic] <= END_MESSAGES:
                self.heads[topic].append((ns, raw))
            self.tails[topic].append((ns, raw))
        writer.flush()


class LearnerNode(Node):
    """
    The ``ccdmp_learner`` node (see the module docstring).

    Parameters
    ----------
    **kwargs
        Passed to :class:`rclpy.node.Node` (e.g. ``parameter_overrides``, ``context``).

    Attributes
    ----------
    recorder : rclpy.node.Node
        Node ``ccdmp_learner_recorder`` holding the recording subscriptions; spin it in a
        separate executor (as :func:`main` does) so that recording goes on during fits.

    """

    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, **kwargs)
        self.params = DescribedParameters(self, PARAMS)
        self.recorder = Node(RECORDER_NAME, context=self.context,
                             start_parameter_services=False,
                             parameter_overrides=[p for p in kwargs.get("parameter_overrides")
                                                  or [] if p.name == "use_sim_time"])
        #: spun by an executor of its own in a second thread (ccdmp_ros.ros.executor.run_node)
        self.background_nodes = (self.recorder,)
        self._recording: _Recording | None = None
        self._fitting = False
        self.create_service(Trigger, "~/learn", self._srv_learn)
        self.create_service(Trigger, "~/record_start", self._srv_record_start)
        self.create_service(Trigger, "~/record_stop", self._srv_record_stop)
        self.get_logger().info(f"ready; models and recordings go to {self.params['model_dir']}")

    def topics(self) -> tuple[str, str]:
        """
        Return the leader and follower topics as full names.

        A relative ``robot/pose`` is the robot's own stream in this node's namespace; an empty
        leader topic stays empty.
        """
        p = self.params
        return (self.resolve_topic_name(p["leader_topic"]) if p["leader_topic"] else "",
                self.resolve_topic_name(p["follower_topic"]))

    # ------------------------------------------------------------------ learn
    def learn(self) -> tuple[bool, str]:
        """Fit from the current parameters. Returns (success, JSON object or one-line reason)."""
        from ccdmp_ros.io import jobs

        p = self.params
        problem = self._learn_problem()
        if problem is not None:
            return False, problem
        follower, leader = self._sources()
        try:
            # a made-up name is claimed when written: two learners sharing model_dir never take the same one
            result = jobs.learn_to_file(p["mode"], follower=follower, leader=leader,
                                        n_basis=p["n_basis"], output=self._output_path(),
                                        leader_scaling=p["leader_scaling"],
                                        follower_scaling=p["follower_scaling"],
                                        smoothing_s=p["smoothing_s"] or None, new_name=not p["output_path"],
                                        leader_frame=p["leader_frame"],
                                        leader_cutoff_hz=p["leader_cutoff_hz"] or None,
                                        follower_end=p["follower_end"],
                                        position_only=p["follower_position_only"] or None,
                                        import_options=ImportOptions(clean=True) if p["clean_recordings"] else None)
        except CCDMPError as exc:
            return False, first_line(exc)
        except OSError as exc:  # a file system refusal the checks did not foresee: the reason, no traceback
            return False, " ".join(f"fit failed: {exc.filename or ''} {exc.strerror or first_line(exc)}".split())
        except Exception as exc:  # noqa: B902 - the node must keep serving
            self.get_logger().error(traceback.format_exc())
            return False, f"fit failed ({type(exc).__name__}): {first_line(exc)}"
        return True, json.dumps(result, default=_json_default)

    def _learn_problem(self) -> str | None:
        """Return why a learn cannot start with the current parameters, or None."""
        p = self.params
        if self._recording is not None:
            return "a recording is in progress: call /ccdmp_learner/record_stop first"
        bags = self._bags()
        if not bags:
            return "bag_path is empty: record a demonstration or set bag_path"
        for bag in bags:
            if not os.path.exists(bag):
                return f"bag {bag!r} does not exist"
        if not p["leader_topic"] and p["mode"] != "discrete-periodic":
            return (f"leader_topic is empty, which only mode discrete-periodic supports "
                    f"(decomposition), not {p['mode']}")
        return None

    def _sources(self) -> tuple:
        """Return the follower and leader sources (``BAG:TOPIC``; lists for several bags, no leader: None)."""
        bags = self._bags()
        leader_topic, follower_topic = self.topics()
        followers = [f"{b}:{follower_topic}" for b in bags]
        leaders = [f"{b}:{leader_topic}" for b in bags] if leader_topic else None
        if len(bags) == 1:
            return followers[0], None if leaders is None else leaders[0]
        return followers, leaders

    def _bags(self) -> list[str]:
        """Return the bags to learn from: ``bag_paths`` (one demonstration each), else ``bag_path`` (or none)."""
        p = self.params
        return list(p["bag_paths"]) or ([p["bag_path"]] if p["bag_path"] else [])

    def _output_path(self) -> str:
        """
        Return the model file to write: ``output_path``, or a new name under ``model_dir``.

        ``model_dir`` is created if missing; an output that is not inside it is refused (CCDMPError).
        """
        p = self.params
        model_dir = ensure_folder(p["model_dir"], "model_dir")
        output = p["output_path"] or _new_path(p["model_dir"], f"model-{p['mode']}", ".yaml")
        check_inside(model_dir, output, "output_path")
        return output

    def _srv_learn(self, request, response):
        if self._fitting:
            response.success, response.message = False, "a fit is already running"
            return response
        self._fitting = True
        t0 = time.monotonic()
        try:
            response.success, response.message = self.learn()
        finally:
            self._fitting = False
        log = self.get_logger()
        if response.success:
            log.info(f"learned in {time.monotonic() - t0:.2f} s: {response.message}")
        else:
            log.error(f"learn failed: {response.message}")
        return response

    # ------------------------------------------------------------------ recording
    def _srv_record_start(self, request, response):
        if self._recording is not None:
            response.success = False
            response.message = f"already recording into {self._recording.path}"
            return response
        p = self.params
        topics = [t for t in self.topics() if t]
        try:
            model_dir = ensure_folder(p["model_dir"], "model_dir")
            path = _new_path(p["model_dir"], "demo")
            check_inside(model_dir, path, "recording")
        except CCDMPError as exc:
            response.success, response.message = False, first_line(exc)
            self.get_logger().error(f"record_start: {response.message}")
            return response
        qos = {t: recording_qos(self.recorder, t) for t in topics}
        rec = _Recording(path, topics, qos, self.recorder.get_publishers_info_by_topic,
                         self.recorder.get_clock().now().nanoseconds)
        try:
            rec.start()
        except CCDMPError as exc:
            response.success, response.message = False, f"cannot record into {path}: {first_line(exc)}"
            self.get_logger().error(f"record_start: {response.message}")
            return response
        clock = self.recorder.get_clock()

        def make_cb(topic):
            append = rec.pending.append

            def cb(raw):
                # list.append is atomic under the GIL: no lock on the 1 kHz path
                append((topic, clock.now().nanoseconds, raw))
            return cb

        for t in topics:
            rec.subs.append(self.recorder.create_subscription(PoseStamped, t, make_cb(t), qos[t],
                                                              raw=True))
        self._recording = rec
        response.success = True
        response.message = self._announce(rec)
        return response

    def _announce(self, rec) -> str:
        """Say what is recorded and who publishes it; warn at once about a topic nobody publishes yet."""
        heard = [f"{t} ({n} publisher{'s' if n != 1 else ''})" if n else f"{t} (no publisher yet)"
                 for t, n in rec.publishers.items()]
        message = f"recording {', '.join(heard)} into {rec.path}"
        self.get_logger().info(message)
        missing = [t for t, n in rec.publishers.items() if not n]
        if missing:
            self.get_logger().warning(f"record_start: nothing publishes {', '.join(missing)} yet: start it now, or the "
                                      f"demonstration misses its beginning (record_stop says when each topic began)")
        return message

    def _srv_record_stop(self, request, response):
        rec = self._recording
        if rec is None:
            response.success, response.message = False, "not recording"
            return response
        self._recording = None
        for s in rec.subs:
            self.recorder.destroy_subscription(s)
        duration = time.monotonic() - rec.t_start
        try:
            rec.finish()
        except CCDMPError as exc:  # the bag keeps what was committed before
            response.success = False
            response.message = f"cannot write {rec.path}: {first_line(exc)}; bag_path unchanged"
        else:
            empty = [t for t in rec.topics if rec.counts[t] == 0]
            if empty:
                shutil.rmtree(rec.path, ignore_errors=True)
                response.success = False
                response.message = (f"no message received on {', '.join(empty)} while recording; "
                                    f"nothing written, bag_path unchanged")
            else:
                self.params.set_parameter("bag_path", rec.path)
                if self.params["collect_recordings"]:
                    self.params.set_parameter("bag_paths", [*self.params["bag_paths"], rec.path])
                response.success = True
                topics = {t: topic_report(rec, t) for t in rec.topics}
                response.message = json.dumps({"bag": rec.path, "messages": rec.counts,
                                               "duration_s": round(duration, 3), "topics": topics})
                self._warn_about(topics)
        if response.success:
            self.get_logger().info(f"record_stop: {response.message}")
        else:
            self.get_logger().error(f"record_stop: {response.message}")
        return response

    def _warn_about(self, topics: dict) -> None:
        """Warn about a topic that began late or a demonstration that starts or ends in motion."""
        log = self.get_logger()
        for t, r in topics.items():
            if r.get("first_after_s", 0.0) > LATE_FIRST_S:
                log.warning(f"record_stop: the first message on {t} came {r['first_after_s']:.2f} s after record_start "
                            f"(its publisher matched late): the demonstration's beginning is missing there")
            moving = [end for end in ("starts", "ends") if r.get(f"{end}_moving")]
            if moving:
                log.warning(f"record_stop: {t} {' and '.join(moving)} in motion (over {MOVING_SPEED_M_S:g} m/s): "
                            f"see follower_end, or record from rest to rest")

    def close(self) -> None:
        """Finish an open recording (its bag kept if it got messages), destroy the recorder."""
        rec, self._recording = self._recording, None
        if rec is not None:
            for s in rec.subs:
                self.recorder.destroy_subscription(s)
            try:
                rec.finish()
            except CCDMPError as exc:
                self.get_logger().error(f"recording at shutdown: {first_line(exc)}")
            else:
                if any(rec.counts.values()):
                    self.get_logger().info(f"recording saved to {rec.path} at shutdown")
                else:
                    shutil.rmtree(rec.path, ignore_errors=True)
        self.recorder.destroy_node()


def _json_default(obj):
    import numpy as np

    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    return str(obj)


def main(args=None) -> None:
    """
    Run ``ccdmp_learner`` until SIGINT/SIGTERM (exit 2 on a bad parameter).

    Two executors: the learner node (services, parameters; fits block it) in the main thread,
    the recorder node (its ``background_nodes``) in a second thread.
    """
    sys.exit(node_main(LearnerNode, args=args, executor="single", name=NODE_NAME))


if __name__ == "__main__":
    main()
