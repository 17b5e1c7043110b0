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
The ``ccdmp`` command line as the tests run it: the real console script in a subprocess, or in process.

:func:`ccdmp` runs the installed command (the end-to-end tests: what a user's shell runs, with its
exit status and streams); :func:`ccdmp_in_process`, :func:`ccdmp_main` and :func:`refused_in_process`
run ``ccdmp_ros.cli.main`` in the test's process (the tests about the command line itself:
arguments, refusals, files), which costs no interpreter start-up. :func:`refused` checks the one-line
refusal every verb gives.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
import contextlib
import io
import os
import subprocess
import sys

from ccdmp_ros.cli import main
from helpers.domains import ros_env
from helpers.nodes import log_file, REPO

BIN = os.path.dirname(sys.executable)


def console_script(name: str) -> str:
    """Return the path of the installed console script ``name`` (the test fails if it is missing)."""
    path = os.path.join(BIN, name)
    assert os.path.exists(path), f"console script {name} is not installed in {BIN}"
    return path


def ccdmp(*args, domain=None, umask=None, cwd=None, timeout=120):
    """
    Run the real ``ccdmp`` command in a subprocess; return the CompletedProcess (text streams).

    ``domain``: the ROS domain of the verbs that talk DDS (none: the environment as it is, for the
    verbs that do not); ``umask``: the child's umask; ``cwd``: default the package root.
    """
    env = ros_env(domain) if domain is not None else dict(os.environ)
    env["PYTHONPATH"] = REPO + os.pathsep + env.get("PYTHONPATH", "")
    return subprocess.run([console_script("ccdmp"), *[str(a) for a in args]], env=env, capture_output=True, text=True,
                          timeout=timeout, cwd=cwd or REPO,
                          preexec_fn=(lambda: os.umask(umask)) if umask is not None else None)


def ccdmp_in_process(*args, umask=None):
    """
    Run ``ccdmp args`` in this process as :func:`ccdmp` runs it in a subprocess; return a CompletedProcess.

    For the verbs that talk no DDS (``learn``, ``rollout``): the same ``main``, the same exit status and
    streams, without an interpreter's start-up. ``umask``: this process's umask while it runs.
    """
    out, err = io.StringIO(), io.StringIO()
    old_umask = os.umask(umask) if umask is not None else None
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                rc = main([str(a) for a in args])
            except SystemExit as exc:  # argparse's exits
                rc = exc.code
    finally:
        if old_umask is not None:
            os.umask(old_umask)
    return subprocess.CompletedProcess(["ccdmp", *map(str, args)], rc, out.getvalue(), err.getvalue())


def ccdmp_all(*calls, domain=None):
    """Run independent ``ccdmp`` calls (argument tuples) side by side; return their CompletedProcesses in order."""
    with ThreadPoolExecutor(max_workers=len(calls)) as pool:
        return list(pool.map(lambda args: ccdmp(*args, domain=domain), calls))


def refused(r, verb, *words):
    """Check a refusal: exit 2, one line ``ccdmp <verb>: error: ...`` with ``words``, no traceback, no output."""
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2, (r.returncode, r.stdout, r.stderr)
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    assert lines[0].startswith(f"ccdmp {verb}: error: "), lines
    for w in words:
        assert w in lines[0], (w, lines[0])
    assert r.stdout == ""
    return lines[0]


def ccdmp_main(argv):
    """Run ``ccdmp argv`` in-process (paths may be Path objects); return the exit status."""
    return main([str(a) for a in argv])


def refused_in_process(capsys, argv, verb, *words):
    """Run ``ccdmp argv`` in-process; check exit 2 and one line ``ccdmp <verb>: error: ...`` with ``words``."""
    rc = main([str(a) for a in argv])
    cap = capsys.readouterr()
    lines = cap.err.strip().splitlines()
    assert rc == 2 and len(lines) == 1 and cap.out == "", (rc, cap.err, cap.out)
    assert lines[0].startswith(f"ccdmp {verb}: error: "), lines
    for w in words:
        assert w in lines[0], (w, lines[0])
    return lines[0]


def start_exe(name, domain, *ros_args):
    """Start a node's console script with ``--ros-args *ros_args`` on ``domain``; output into a log file."""
    log = log_file(name)
    cmd = [console_script(name)] + (["--ros-args", *ros_args] if ros_args else [])
    proc = subprocess.Popen(cmd, env=ros_env(domain), stdout=log, stderr=subprocess.STDOUT, cwd=REPO)
    proc.log_path = log.name
    return proc


def content(*paths):
    """Return the bytes of every file below ``paths`` (files or folders), to check that nothing changed."""
    out = {}
    for p in paths:
        p = str(p)
        walk = [(os.path.dirname(p), [], [os.path.basename(p)])] if os.path.isfile(p) else os.walk(p)
        for base, _dirs, names in walk:
            for n in names:
                with open(os.path.join(base, n), "rb") as f:
                    out[os.path.join(base, n)] = f.read()
    return out


def one_line_error(e, *words):
    """Check that the exception (or text) ``e`` is one line naming every one of ``words`` (any case)."""
    msg = str(e)
    assert msg and "\n" not in msg, f"not one line: {msg!r}"
    for w in words:
        assert w.lower() in msg.lower(), f"{w!r} not in {msg!r}"
