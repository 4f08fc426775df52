"""The command line: at most 12 verbs, each action's every option in its help, nothing passed
through unseen, and the previous release's verbs said in the new spelling."""
from __future__ import annotations

import argparse
import importlib
import subprocess
import sys

import pytest

from ros_ws.cli import ALIASES, VERBS, build_parser, main, translate


def actions() -> list[tuple[str, str | None, argparse.ArgumentParser]]:
    """(verb, action or None, its parser) for every command the CLI has."""
    out = []
    for verb in VERBS:
        parser = build_parser(verb)
        sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
        verb_parser = sub.choices[verb]
        groups = [a for a in verb_parser._actions if isinstance(a, argparse._SubParsersAction)]
        if groups:
            out += [(verb, name, p) for name, p in groups[0].choices.items()]
        else:
            out.append((verb, None, verb_parser))
    return out


def test_the_help_lists_at_most_twelve_verbs():
    shown = subprocess.run([sys.executable, "-m", "ros_ws.cli", "--help"], capture_output=True,
                           text=True, timeout=60)
    assert shown.returncode == 0
    listed = [line.split()[0] for line in shown.stdout.splitlines()
              if line.startswith("    ") and line.split()[0] in VERBS]
    assert listed == list(VERBS) and len(listed) <= 12


def test_bag_lists_its_actions():
    names = {action for verb, action, _ in actions() if verb == "bag"}
    assert {"record", "replay", "info", "repair", "rerun", "report", "timeline"} <= names


def test_each_verbs_line_in_the_help_names_every_action_it_has():
    """`furuta --help`'s line for a verb with actions lists each of them (and no other)."""
    for verb, (_, _, line) in VERBS.items():
        names = {action for v, action, _ in actions() if v == verb and action is not None}
        if names:
            listed = {part.split()[0].strip(":") for part in line.split(",") if part.strip()}
            assert names == listed, (verb, names ^ listed)


@pytest.mark.parametrize("verb, action, parser", actions(),
                         ids=lambda x: x if isinstance(x, str) else "")
def test_every_option_is_in_its_help_and_no_other_is_taken(verb, action, parser, capsys):
    text = parser.format_help()
    for option in parser._actions:
        for string in option.option_strings:
            assert string in text
    if verb == "node":            # everything after its name is the node's ROS arguments
        return
    positionals = [str(a.choices[0]) if a.choices else "x" for a in parser._actions
                   if not a.option_strings and a.nargs not in ("*", "?")
                   and not isinstance(a, argparse._SubParsersAction)]
    required = [s for a in parser._actions if a.option_strings and a.required
                for s in (a.option_strings[0], "x")]
    argv = [verb, *([action] if action else []), *positionals, *required, "--no-such-option"]
    with pytest.raises(SystemExit) as refused:
        build_parser(verb).parse_args(argv)
    assert refused.value.code == 2
    assert "unrecognized arguments: --no-such-option" in capsys.readouterr().err


def test_the_benchmarks_standalone_options_are_the_clis():
    """A benchmark run as a module and as `furuta bench NAME` takes the same options."""
    from ros_ws.cli.bench import BENCHES

    for name, (module, _, _) in BENCHES.items():
        standalone = argparse.ArgumentParser()
        importlib.import_module(f"ros_ws.bench.{module}").add_arguments(standalone)
        cli = next(p for verb, action, p in actions() if verb == "bench" and action == name)
        mine = {s for a in standalone._actions for s in a.option_strings}
        assert mine <= {s for a in cli._actions for s in a.option_strings}, name


def test_the_old_verbs_say_their_new_spelling(capsys):
    assert translate(["montecarlo", "--model", "--runs", "5"]) == \
        ["study", "tube-montecarlo", "--runs", "5"]
    assert translate(["record", "--output", "b"]) == ["bag", "record", "--out", "b"]
    assert translate(["certify", "--plant-file", "r.yaml"]) == \
        ["model", "certify", "--plant", "r.yaml"]
    assert translate(["plant", "--duration", "2", "--initial-state", "0", "0.1", "0", "0"]) == \
        ["node", "plant", "--ros-args", "-p", "duration_s:=2.0", "-p",
         "initial_state:=[0.0,0.1,0.0,0.0]"]
    assert "now spelled `furuta node plant" in capsys.readouterr().err
    for old, new in ALIASES.items():
        assert new[0] in VERBS and old not in VERBS


def test_a_bad_option_value_is_one_line(capsys):
    assert main(["study", "delays", "--parallel", "0"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["furuta study delays: --parallel in [1, 50]"]


def test_a_pareto_study_with_a_scale_that_is_not_positive_is_one_line(tmp_path, capsys):
    out = tmp_path / "pareto"
    assert main(["study", "pareto", "--pendulum-rate-scales", "1", "-2", "--out", str(out)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["furuta study pareto: --pendulum-rate-scales must be positive, got "
                   "[1.0, -2.0]"]
    assert not out.exists()


def test_a_delay_study_longer_than_its_scenario_is_one_line_and_writes_nothing(tmp_path,
                                                                              capsys):
    out = tmp_path / "delays"
    assert main(["study", "delays", "--duration", "20", "--out", str(out)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["furuta study delays: the delay study's runs last at most the 6.2 "
                   "scenario's 10 s, got 20"]
    assert not out.exists()


def test_a_file_that_is_not_a_margins_json_is_one_line_and_nothing_runs(tmp_path, capsys):
    for text in ("nonsense", '{"stabilizers": {"tnmpc": {}}}'):
        path = tmp_path / "margins.json"
        path.write_text(text)
        assert main(["study", "push-limit", "--margins", str(path)]) == 1
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith(
            f"furuta study push-limit: --margins {path}: not a margins.json"), err


def test_a_ctrl_c_after_the_command_has_ended_prints_no_traceback():
    """A SIGINT that lands in the interpreter's shutdown, after the command is done (here from
    an exit hook, as a Ctrl-C just after a command ends), is ignored: no traceback, the
    command's own exit code."""
    script = ("import atexit, os, signal, time\n"
              "import ros_ws.cli as cli\n"
              "atexit.register(lambda: (os.kill(os.getpid(), signal.SIGINT), time.sleep(0.2)))\n"
              "cli.main = lambda argv=None: 0\n"
              "cli.run()\n")
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=60)
    assert done.returncode == 0 and "Traceback" not in done.stderr, done.stderr
