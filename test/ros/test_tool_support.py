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

"""What the command-line tools share (ccdmp_ros.ros.tool_support): one-line messages, checked options, signals."""

import signal
import threading

import pytest

from ccdmp_ros.core.errors import CCDMPError
from ccdmp_ros.ros.tool_support import count_option, error, info, positive_option, stop_on_signals


def test_messages_go_to_stderr_as_one_line_with_the_verb(capsys):
    try:
        raise CCDMPError("bag /tmp/x has no topic /partner/pose\n  topics: /a, /b")
    except CCDMPError as exc:
        error(exc, "play")
    error(ValueError(""))  # an empty message: the type's name
    error("model file missing", "learn")
    info("recording /partner/pose (geometry_msgs/msg/PoseStamped)")
    out, err = capsys.readouterr()
    assert out == ""
    assert err.splitlines() == ["ccdmp play: error: bag /tmp/x has no topic /partner/pose",
                                "error: ValueError",
                                "ccdmp learn: error: model file missing",
                                "recording /partner/pose (geometry_msgs/msg/PoseStamped)"]


@pytest.mark.parametrize("value,expected", [("2.5", 2.5), (3, 3.0), ("1e-3", 1e-3), (" 200 ", 200.0)])
def test_a_positive_option_reads_as_a_float(value, expected):
    v = positive_option("--rate", value)
    assert v == expected and isinstance(v, float)


@pytest.mark.parametrize("value,shown", [("0", "0.0"), ("-1", "-1.0"), ("nan", "nan"), ("inf", "inf"),
                                         ("1e999", "inf"), ("-0", "-0.0"), ("fast", "'fast'"), ("", "''"),
                                         (None, "None")])
def test_a_non_positive_or_non_numeric_option_is_refused_naming_the_flag(value, shown):
    with pytest.raises(CCDMPError) as err:
        positive_option("--rate", value)
    assert str(err.value) == f"--rate {shown} must be a positive number"


@pytest.mark.parametrize("value,expected", [("1", 1), (" 12 ", 12), (10000, 10000), ("7", 7)])
def test_a_count_option_reads_as_a_whole_number(value, expected):
    assert count_option("--loops", value) == expected


@pytest.mark.parametrize("value,most,message", [
    ("0", 10000, "--loops 0 must be a whole number from 1 to 10000"),
    ("10001", 10000, "--loops 10001 must be a whole number from 1 to 10000"),
    ("6", 5, "--loops 6 must be a whole number from 1 to 5"),
    ("-3", 10000, "--loops -3 must be a whole number from 1 to 10000"),
    ("2.5", 10000, "--loops '2.5' must be a whole number from 1 to 10000"),
    ("many", 10000, "--loops 'many' must be a whole number from 1 to 10000"),
    ("", 10000, "--loops '' must be a whole number from 1 to 10000"),
])
def test_a_count_outside_its_range_or_not_whole_is_refused_naming_the_flag(value, most, message):
    with pytest.raises(CCDMPError) as err:
        count_option("--loops", value, most=most)
    assert str(err.value) == message


def test_sigint_and_sigterm_set_the_stop_event_inside_and_the_old_handlers_come_back():
    assert threading.current_thread() is threading.main_thread()
    before = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    for sig in (signal.SIGINT, signal.SIGTERM):
        stop = threading.Event()
        with stop_on_signals(stop):
            assert not stop.is_set()
            signal.raise_signal(sig)  # would end the process or raise KeyboardInterrupt outside
            assert stop.is_set()
        assert {s: signal.getsignal(s) for s in before} == before


def test_outside_the_main_thread_stop_on_signals_changes_nothing():
    before = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    seen, failures = [], []

    def run():
        try:
            with stop_on_signals(threading.Event()):
                seen.append({s: signal.getsignal(s) for s in before})
        except Exception as exc:  # noqa: B902 - reported to the test thread
            failures.append(exc)

    worker = threading.Thread(target=run)
    worker.start()
    worker.join()
    assert failures == [] and seen == [before]
