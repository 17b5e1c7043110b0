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

"""The `ccdmp` command as a whole: a module per verb, help for every option, --version, one-line errors."""

import argparse
import importlib
import json
import subprocess
import sys

import pytest

from ccdmp_ros.cli import build_parser, main, VERBS
from ccdmp_ros.core.errors import CCDMPError
from helpers.cli import ccdmp


def test_each_verb_has_its_module_with_a_keyword_job(files, tmp_path, capsys):
    """
    Every verb has its module ``ccdmp_ros.cli.<verb>`` with a keyword job.

    Each has ``add_arguments``, ``main`` and a job taking keyword arguments that returns what the command prints.
    """
    from ccdmp_ros.cli import build_parser, demo, experiments, learn, rollout, run, VERBS

    assert list(VERBS) == ["learn", "rollout", "convert", "demo", "experiments", "play", "record", "call", "run",
                           "param", "topic", "bag"]
    for module, job in ((learn, learn.learn), (rollout, rollout.rollout), (demo, demo.run),
                        (experiments, experiments.run), (run, run.run)):
        assert callable(module.add_arguments) and callable(job)
    parser = build_parser()
    assert parser.parse_args(["demo"]).func is demo.main
    assert parser.parse_args(["experiments", "--only", "wiping"]).func is experiments.main
    assert parser.parse_args(["rollout", "m.yaml", "-o", "x.csv"]).func is rollout.main

    model = tmp_path / "kw.yaml"
    res = learn.learn("discrete-discrete", files["follower_csv"], model, leader=files["leader_csv"], basis=30,
                      follower_scaling="approach")
    assert main(["learn", "--mode", "discrete-discrete", "--leader", files["leader_csv"],
                 "--follower", files["follower_csv"], "-o", str(model)]) == 0
    assert json.loads(capsys.readouterr().out.strip().splitlines()[-1]) == res
    out = tmp_path / "kw.csv"
    r = rollout.rollout(model, out, duration=3.0, dt=0.01)
    assert r["samples"] > 100 and out.is_file()


def test_a_chained_error_prints_only_its_first_line(tmp_path, capsys, monkeypatch):
    """
    Errors are chained (``raise ...

    from exc``) and may carry detail lines: the command prints one line ``ccdmp <verb>: error: <first line>``, exits 2.
    """
    from ccdmp_ros.io import jobs

    def refuse(*args, **kwargs):
        try:
            raise ValueError("the cause")
        except ValueError as exc:
            raise CCDMPError("follower.csv: row 3: t is not increasing\ndetail on a second line") from exc

    monkeypatch.setattr(jobs, "learn_to_file", refuse)
    rc = main(["learn", "--mode", "discrete-discrete", "--follower", "follower.csv", "-o", str(tmp_path / "m.yaml")])
    err = capsys.readouterr().err
    assert rc == 2 and err == "ccdmp learn: error: follower.csv: row 3: t is not increasing\n", err


def _walk(parser, path=()):
    """Yield ``(path, action)`` for every action of ``parser`` and of all its subparsers."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            helps = {a.dest: a.help for a in action._choices_actions}
            for name, sub in action.choices.items():
                yield path + (name,), ("subcommand", helps.get(name))
                yield from _walk(sub, path + (name,))
        else:
            yield path, action


def test_every_option_of_every_verb_has_help():
    parser = build_parser()
    missing, seen = [], set()
    for path, action in _walk(parser):
        if isinstance(action, tuple):
            seen.add(path)
            if not action[1] or action[1] == argparse.SUPPRESS:
                missing.append(" ".join(path) + " (the verb)")
            continue
        if not action.help or action.help == argparse.SUPPRESS or not action.help.strip():
            missing.append(" ".join(path) + " " + ("/".join(action.option_strings) or action.dest))
    assert not missing, f"without help: {missing}"
    expected = {(v,) for v in VERBS} | {("param", s) for s in ("get", "set", "list", "describe")} | {
        ("topic", "list"), ("topic", "echo"), ("bag", "info")}
    assert expected <= seen, expected - seen
    # the options named in the issue have help that says what they do
    texts = {(p, tuple(a.option_strings)): a.help for p, a in _walk(parser) if not isinstance(a, tuple)}
    assert "discrete-periodic" in texts[(("learn",), ("--mode",))]
    assert "start" in texts[(("rollout",), ("--follower-start",))]
    assert "goal" in texts[(("rollout",), ("--leader-goal",))]
    assert "folder" in texts[(("demo",), ("--out",))]


def test_help_of_every_verb_exits_0_and_version_is_the_package_version(capsys):
    from importlib.metadata import version

    # the installed command, end to end
    r = ccdmp("--version")
    assert r.returncode == 0 and r.stdout.strip() == f"ccdmp {version('ccdmp_ros')}", (r.stdout, r.stderr)
    assert version("ccdmp_ros") == importlib.import_module("ccdmp_ros").__version__
    r = ccdmp("learn", "--help")
    assert r.returncode == 0 and r.stdout.startswith("usage: ccdmp learn"), r.stderr
    # every verb's help, in process (the same parser; no interpreter start-up per verb)
    for path in [(), *[(v,) for v in VERBS], ("param", "set"), ("topic", "echo"), ("bag", "info")]:
        with pytest.raises(SystemExit) as exit_:
            main([*path, "--help"])
        out = capsys.readouterr()
        assert exit_.value.code == 0 and out.out.startswith("usage: ccdmp"), (path, out.err)
    with pytest.raises(SystemExit) as exit_:
        main(["param", "frobnicate"])
    err = capsys.readouterr().err
    assert exit_.value.code == 2 and "Traceback" not in err and len(err.strip().splitlines()) == 1, err


def test_bad_arguments_are_one_line_with_exit_2():
    for args, verb, words in (
            (["rollout", "m.yaml", "-o", "x.csv", "--dt", "abc"], "rollout", ["--dt", "abc"]),
            (["learn", "--mode", "bogus", "--follower", "f.csv", "-o", "m.yaml"], "learn", ["--mode", "bogus"]),
            (["param", "get"], "param get", ["NODE", "NAME"]),
            (["topic", "echo", "/a", "--count", "many"], "topic echo", ["--count"]),
            (["bag", "info"], "bag info", ["BAG"]),
            ([], "", ["VERB"])):
        r = ccdmp(*args)
        lines = r.stderr.strip().splitlines()
        assert r.returncode == 2 and len(lines) == 1 and "Traceback" not in r.stderr, (args, r.stderr)
        assert lines[0].startswith(" ".join(["ccdmp", verb]).strip() + ": error: "), lines
        assert all(w in lines[0] for w in words), (words, lines)


def test_an_unexpected_failure_is_one_line_too(monkeypatch, capsys):
    from ccdmp_ros import cli
    from ccdmp_ros.cli import bag

    def broken(path):
        raise RuntimeError("something inside\nbroke")

    monkeypatch.setattr(bag, "info", broken)
    monkeypatch.delenv("CCDMP_DEBUG", raising=False)
    assert cli.main(["bag", "info", "x"]) == 2
    assert capsys.readouterr().err == ("ccdmp bag: error: RuntimeError: something inside broke "
                                       "(CCDMP_DEBUG=1 shows the traceback)\n")
    monkeypatch.setenv("CCDMP_DEBUG", "1")
    with pytest.raises(RuntimeError):
        cli.main(["bag", "info", "x"])


def test_the_command_line_starts_without_scipy():
    """Every ``ccdmp`` call builds every verb's parser: scipy (0.5 s) is imported only by a verb that needs it."""
    code = ("import sys\nfrom ccdmp_ros.cli import main\n"
            "try:\n    main(['learn', '--help'])\nexcept SystemExit:\n    pass\n"
            "assert 'scipy' not in sys.modules, sorted(m for m in sys.modules if m.startswith('scipy'))[:3]\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
