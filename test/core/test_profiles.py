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

"""Gains over the leader's progress: linear between samples, held beyond, refused when not positive."""
from hypothesis import given, settings, strategies as st
import numpy as np
import pytest

from ccdmp_ros.core.errors import CCDMPError
from ccdmp_ros.core.profiles import AmplitudeProfile, ProgressProfile, TempoProfile

PROGRESS = [0.0, 0.25, 0.5, 1.0]
GAIN = [1.0, 1.5, 0.5, 0.8]


def test_the_gain_is_linear_between_samples_and_held_beyond_them():
    profile = AmplitudeProfile(PROGRESS, GAIN)
    assert [profile(s) for s in PROGRESS] == GAIN
    assert profile(0.125) == pytest.approx(1.25, rel=1e-15)
    assert profile(0.3) == pytest.approx(1.5 - 0.05 * 4.0, rel=1e-15)  # slope -4 on [0.25, 0.5]
    assert profile(0.75) == pytest.approx(0.65, rel=1e-15)
    # outside the demonstration the gain is held at its end values
    assert profile(-3.0) == 1.0 and profile(-1e-12) == 1.0
    assert profile(1.0 + 1e-12) == 0.8 and profile(40.0) == 0.8
    assert isinstance(profile(0.3), float)


@settings(max_examples=50, deadline=None)
@given(st.lists(st.floats(-0.5, 1.5, allow_nan=False), min_size=1, max_size=30))
def test_the_online_call_and_the_vectorised_reading_agree(points):
    profile = TempoProfile(PROGRESS, GAIN)
    online = np.array([profile(s) for s in points])
    assert np.allclose(profile.at(np.array(points)), online, rtol=1e-14, atol=0.0)
    assert np.all(online >= min(GAIN)) and np.all(online <= max(GAIN)), "never outside its samples"


def test_one_sample_is_a_constant_gain_everywhere():
    profile = TempoProfile([0.4], [1.2])
    assert [profile(s) for s in (-1.0, 0.4, 0.41, 7.0)] == [1.2] * 4
    assert np.array_equal(profile.at(np.array([-1.0, 0.4, 7.0])), [1.2] * 3)
    assert profile.is_constant
    assert TempoProfile([0.0, 1.0], [1.0, 1.0]).is_constant
    assert not TempoProfile([0.0, 1.0], [1.0, 1.0 + 1e-9]).is_constant


@pytest.mark.parametrize("cls, name", [(AmplitudeProfile, "amplitude profile"), (TempoProfile, "tempo profile")])
@pytest.mark.parametrize("progress, gain, words", [
    ([0.0, 0.5, 1.0], [1.0, 0.0, 1.0], "gains finite and positive"),
    ([0.0, 0.5, 1.0], [1.0, -0.2, 1.0], "gains finite and positive"),
    ([0.0, 0.5, 1.0], [1.0, np.inf, 1.0], "gains finite and positive"),
    ([0.0, np.nan, 1.0], [1.0, 1.0, 1.0], "progress must be finite"),
    ([0.0, 0.5, 0.5], [1.0, 1.0, 1.0], "progress must be strictly increasing"),
    ([0.0, 0.7, 0.5], [1.0, 1.0, 1.0], "progress must be strictly increasing"),
    ([0.0, 0.5], [1.0, 1.0, 1.0], "progress and gain must be 1-D arrays of the same length"),
    ([], [], "progress and gain must be 1-D arrays of the same length"),
])
def test_bad_profiles_are_refused_with_the_profiles_name(cls, name, progress, gain, words):
    with pytest.raises(CCDMPError) as e:
        cls(progress, gain)
    assert str(e.value).startswith(f"{name}: ") and words in str(e.value) and "\n" not in str(e.value)


def test_a_plain_profile_takes_the_name_it_is_given():
    with pytest.raises(CCDMPError, match="^gain schedule: progress must be strictly increasing$"):
        ProgressProfile([1.0, 0.0], [1.0, 1.0], "gain schedule")
