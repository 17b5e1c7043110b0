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

"""The shipped parameter files agree with themselves: the learner records the leader the tracker follows."""

import os

import pytest
import yaml

from helpers.code_shape import ROOT

CONFIGS = sorted(f for f in os.listdir(os.path.join(ROOT, "config")) if f.endswith(".yaml"))


@pytest.mark.parametrize("name", CONFIGS)
def test_the_learner_records_what_the_tracker_follows(name):
    """
    The learner's leader topic is the tracker's output, or the tracker's only partner topic.

    A learner recording one of several partner sources (motion capture) while the tracker follows another
    (vision, when the markers are occluded) got "no message received" after a whole demonstration.
    """
    with open(os.path.join(ROOT, "config", name)) as f:
        doc = yaml.safe_load(f)
    tracker = doc["/**/leader_tracker"]["ros__parameters"]
    learner = doc.get("/**/ccdmp_learner", {}).get("ros__parameters", {})
    leader = learner.get("leader_topic", "/partner/pose")
    if leader == "":
        return  # a decomposed demonstration: no leader is recorded
    follows = [tracker["output_topic"]] + (tracker["partner_topics"] if len(tracker["partner_topics"]) == 1 else [])
    assert leader in follows, (name, leader, follows)
