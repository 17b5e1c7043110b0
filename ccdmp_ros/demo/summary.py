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
The demo's summary: distances to the handover pose, the goal stream's rate and the latencies.

Everything is computed from what the demo's node sent (the partner stream: stamp, pose) and
received (the tracker's output and the goals: arrival time in ns, header stamp in s, pose), all on
one machine's system clock.
"""
import numpy as np

from ccdmp_ros.core.poses import angle_between, compose, to_frame

#: A goal counts as "while the partner streams" up to this long after the last partner message (s).
STREAM_END_SLACK_S = 0.005
#: The frame-following error is measured over the last this many seconds of the partner stream.
FOLLOW_WINDOW_S = 1.0


def percentile_ms(x, q):
    """Return the ``q``-th percentile of ``x`` (s) in ms, rounded to 1 us; None for no samples."""
    return round(float(np.percentile(x, q)) * 1e3, 3) if len(x) else None


def _stats_ms(x, *qs):
    return {f"p{q}": percentile_ms(x, q) for q in qs}


def goal_stream(goals):
    """
    ``(arrivals (n,) s, periods (n-1,) s, rate Hz)`` of the goals as the demo received them.

    The periods are the arrivals'; the rate counts the goals received over the node's own clock
    (their stamps: the ticks it ran), so a receiver that the machine holds back and that then gets
    a burst does not lower it, while a goal that never arrived does.
    """
    arrivals = np.array([g[0] for g in goals], dtype=np.int64) * 1e-9
    stamps = np.array([g[1] for g in goals], dtype=float)
    return arrivals, np.diff(arrivals), (len(stamps) - 1) / (stamps[-1] - stamps[0])


def latencies(sent, leader, goals):
    """
    Latency, partner publish -> the goal that used it, and its parts.

    The goal's header stamp is the ROS time of the ccdmp step that computed it; that step used the
    latest ``/ccdmp/leader_pose`` received before it, and each leader pose carries the stamp of the
    partner message it tracks (the partner's publish time: stamps are "now"). The demo's node
    subscribes to the tracker's output like ccdmp does, on the same machine, so it receives each
    pose at about the same time; for each goal the latest leader pose that reached the demo
    before the goal's stamp is taken;
    latency = goal arrival at the demo - that partner stamp. It includes the two fixed-rate
    sampling stages (tracker timer, ccdmp timer: up to a period each) besides transport; near a
    tie of the two timers the match can be one sample off. Only goals while the partner streams
    count: after it stops, the tracker republishes its last sample (old stamp) until that goes
    stale, which is not latency.

    Returns
    -------
    dict
        ``latency``, ``transport`` (ccdmp publish -> demo receive), ``tracker_hop`` (partner
        publish -> tracker output received), all in s; ``used`` (index of the leader pose each
        goal used, -1 for none) and ``streaming`` (goals that count).

    """
    arrivals = np.array([g[0] for g in goals], dtype=np.int64) * 1e-9
    lead_arr = np.array([m[0] for m in leader], dtype=np.int64)
    lead_stamp = np.array([m[1] for m in leader])
    goal_stamp = np.array([int(round(g[1] * 1e9)) for g in goals], dtype=np.int64)
    first_s, last_s = sent[0][0], sent[-1][0] + STREAM_END_SLACK_S
    idx = np.searchsorted(lead_arr, goal_stamp, side="right") - 1
    use = (idx >= 0) & (goal_stamp * 1e-9 >= first_s) & (goal_stamp * 1e-9 <= last_s)
    lead_s = lead_arr * 1e-9
    in_run = (lead_s >= first_s) & (lead_s <= last_s)
    return {"latency": arrivals[use] - lead_stamp[idx[use]],
            "transport": arrivals - goal_stamp * 1e-9,
            "tracker_hop": lead_s[in_run] - lead_stamp[in_run],
            "used": idx, "streaming": use, "goal_stamp_s": goal_stamp * 1e-9}


def follow_errors(leader, goals, lat, offset, last_s):
    """
    Frame following while the partner still moves.

    Each goal of the last :data:`FOLLOW_WINDOW_S` against the leader pose it used composed with ``offset`` (m),
    independent of lag.
    """
    sel = np.flatnonzero(lat["streaming"] & (lat["goal_stamp_s"] > last_s - FOLLOW_WINDOW_S))
    idx = lat["used"]
    return [float(np.linalg.norm(goals[j][2][:3] - compose(leader[idx[j]][2], offset)[:3])) for j in sel]


def _floats(values):
    return [float(v) for v in values]


def summarise(sent, leader, goals, offset, learn) -> dict:
    """
    Distances, rate and latency from what the demo's node sent and received.

    Parameters
    ----------
    sent : list of (stamp s, pose (7,))
        The partner stream.
    leader, goals : list of (arrival ns, stamp s, pose (7,))
        What arrived on the tracker's output and on the goal topic.
    offset : ndarray (7,)
        The demonstrated handover pose in the partner's frame.
    learn : dict
        The learner's reply, copied in.

    """
    final_partner = sent[-1][1]
    handover = compose(final_partner, offset)
    final_goal = goals[-1][2]
    _, periods, rate = goal_stream(goals)
    lat = latencies(sent, leader, goals)
    follow = follow_errors(leader, goals, lat, offset, sent[-1][0])
    return {
        "final_distance_m": float(np.linalg.norm(final_goal[:3] - handover[:3])),
        "final_angle_deg": float(np.degrees(angle_between(final_goal[3:], handover[3:]))),
        "final_local_offset": _floats(to_frame(final_partner, final_goal)[:3]),
        "demonstrated_offset": _floats(offset[:3]),
        "handover_pose": _floats(handover),
        "final_goal": _floats(final_goal),
        "final_partner": _floats(final_partner),
        "start_goal_to_handover_m": float(np.linalg.norm(goals[0][2][:3] - handover[:3])),
        "follow_error_last_s_max_m": max(follow) if follow else None,
        "goals": len(goals),
        "partner_messages": len(sent),
        "rate_hz": float(rate),
        "period_ms": {**_stats_ms(periods, 50, 99), "max": percentile_ms(periods, 100)},
        "latency_ms": {**_stats_ms(lat["latency"], 50, 99), "samples": int(len(lat["latency"])),
                       "definition": "goal arrival - stamp of the partner pose the goal used, "
                                     "while the partner streams"},
        "latency_components_ms": {
            "partner_to_tracker_output_p50": percentile_ms(lat["tracker_hop"], 50),
            "partner_to_tracker_output_p99": percentile_ms(lat["tracker_hop"], 99),
            "goal_transport_p50": percentile_ms(lat["transport"], 50),
            "goal_transport_p99": percentile_ms(lat["transport"], 99)},
        "learn": learn,
    }
