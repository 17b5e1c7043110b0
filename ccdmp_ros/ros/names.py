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

"""Names a user gives the tools: topic, service and node names, interface types, unique node names."""

from __future__ import annotations

import importlib
import itertools
import os

from ccdmp_ros.core.errors import CCDMPError

__all__ = ["normalise_name", "unique_name", "get_message_class"]

_COUNTER = itertools.count()


def unique_name(base: str) -> str:
    """Return a node name no other process or session of this process uses: ``base_<pid>_<n>``."""
    return f"{base}_{os.getpid()}_{next(_COUNTER)}"


def _valid(name: str) -> bool:
    from rclpy.exceptions import InvalidTopicNameException
    from rclpy.validate_full_topic_name import validate_full_topic_name

    try:
        validate_full_topic_name(name)
    except InvalidTopicNameException:
        return False
    return True


def normalise_name(name: str, what: str) -> str:
    """
    ``name`` made absolute (a leading ``/``) after checking it is a valid ROS name.

    Parameters
    ----------
    name : str
        A topic, service or node name as typed.
    what : str
        ``"topic"``, ``"service"`` or ``"node"``: named in the error.

    Raises
    ------
    CCDMPError
        If the name is empty or not a valid ROS name.

    """
    name = name.strip()
    if not name:
        raise CCDMPError(f"empty {what} name")
    if not name.startswith("/"):
        name = "/" + name
    if not _valid(name):
        raise CCDMPError(f"{name!r} is not a valid ROS {what} name")
    return name


def get_message_class(msgtype: str):
    """
    Import the Python class of a ROS interface type.

    Parameters
    ----------
    msgtype : str
        ``pkg/msg/Name`` (or ``pkg/srv/Name``).

    Returns
    -------
    type
        The generated message class.

    Raises
    ------
    CCDMPError
        If the type name is malformed or its package is not installed.

    Notes
    -----
    Uses ``rosidl_runtime_py.utilities.get_message`` where installed; the PyPI wheels do not
    ship it, so the same import is done here otherwise.

    """
    parts = msgtype.split("/")
    if len(parts) != 3 or not all(parts) or parts[1] not in ("msg", "srv", "action") or not parts[2][0].isupper():
        raise CCDMPError(f"{msgtype!r} is not a ROS type name (pkg/msg/Name)")
    try:
        from rosidl_runtime_py.utilities import get_message
    except ImportError:
        get_message = None
    try:
        if get_message is not None:
            return get_message(msgtype)
        pkg, kind, name = parts
        cls = getattr(importlib.import_module(f"{pkg}.{kind}"), name)
    except (ImportError, AttributeError, ValueError) as exc:
        raise CCDMPError(f"message type {msgtype} is not installed") from exc
    # a generated interface class: its metaclass imports the type support (not any attribute of a module)
    if not (isinstance(cls, type) and hasattr(cls, "__import_type_support__") or hasattr(cls, "Request")):
        raise CCDMPError(f"{msgtype!r} is not a ROS interface type")
    return cls
