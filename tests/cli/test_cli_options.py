"""Every numeric option of every subcommand refuses nan, inf, out-of-range and huge values
with exit 2 and one line naming the option, before any work starts."""

from __future__ import annotations

import argparse
import subprocess
import sys

import pytest

from nanonav.cli import build_parser, main
from nanonav.cli.options import finite_number, integer

BAD_ALWAYS = ("nan", "NaN", "inf", "-inf", "1e30", "9" * 25, "9" * 5000, "-5", "abc", "")


def _commands(parser: argparse.ArgumentParser, prefix: tuple[str, ...] = ()):
    """(command words, parser) for every leaf subcommand."""
    subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    if not subs:
        yield prefix, parser
        return
    for name, child in subs[0].choices.items():
        yield from _commands(child, (*prefix, name))


def _required(parser: argparse.ArgumentParser) -> list[str]:
    """Placeholder values for the required arguments (never reached: parsing fails first)."""
    out: list[str] = []
    for a in parser._actions:
        if not a.option_strings and a.dest != "help" and a.nargs != 0:
            out.append("placeholder")
        elif a.required and a.option_strings:
            out += [a.option_strings[-1], "placeholder"]
    return out


def _numeric_options():
    for words, parser in _commands(build_parser()):
        for a in parser._actions:
            assert a.type not in (int, float), (
                f"{' '.join(words)} {a.option_strings}: use a type from nanonav.cli.options")
            if isinstance(a.type, finite_number | integer):
                yield words, a.option_strings[-1], a.type, _required(parser)


OPTIONS = list(_numeric_options())


def test_the_walk_finds_the_numeric_options_of_every_subcommand() -> None:
    found = {(" ".join(w), o) for w, o, _, _ in OPTIONS}
    for expected in [("scene generate", "--size"), ("scene generate", "--seed"),
                     ("train", "--minutes"), ("train", "--threads"),
                     ("train", "--checkpoint-every"), ("bench", "--workers"),
                     ("plan", "--budget"), ("eval", "--batch"), ("demo", "--size")]:
        assert expected in found


@pytest.mark.parametrize(("words", "option", "kind", "required"), OPTIONS,
                         ids=[f"{' '.join(w)} {o}" for w, o, _, _ in OPTIONS])
def test_bad_numbers_exit_2_naming_the_option(words, option, kind, required, capsys) -> None:
    values = list(BAD_ALWAYS)
    if not kind.accepts(0):
        values.append("0")
    if isinstance(kind, integer):
        values.append("1.5")
    parser = build_parser()
    for value in values:
        code = main([*words, *required, f"{option}={value}"])
        err = capsys.readouterr().err
        assert code == 2, (option, value)
        assert err.count("\n") == 1 and f"argument {option}" in err, (option, value, err)
        assert "must be" in err
        # Refused while the command line is parsed: no subcommand has started any work.
        with pytest.raises(SystemExit):
            parser.parse_args([*words, *required, f"{option}={value}"])
        capsys.readouterr()


def test_in_range_values_parse() -> None:
    args = build_parser().parse_args(["train", "--out", "x", "--minutes", "0.5", "--threads",
                                      "2", "--seed", str(2**32 - 1)])
    assert (args.minutes, args.threads, args.seed) == (0.5, 2, 2**32 - 1)


def test_the_installed_command_refuses_an_endless_budget_while_parsing() -> None:
    """An infinite planning budget would make RRT* run forever: the installed command refuses
    it as a usage error (argparse's), before reading the scene or building a planner."""
    proc = subprocess.run([sys.executable, "-m", "nanonav.cli", "plan", "s.json", "--planner",
                           "rrtstar", "--budget", "inf"], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1
    assert "error: argument --budget: must be" in proc.stderr  # the parser's, not the run's


def test_version_prints_the_installed_version(capsys) -> None:
    from importlib.metadata import version

    assert main(["--version"]) == 0
    assert capsys.readouterr().out == f"nanonav {version('nanonav')}\n"


def test_print_config_needs_no_run_folder_but_training_does(capsys) -> None:
    assert main(["train", "--preset", "paper", "--print-config"]) == 0
    assert '"preset": "paper"' in capsys.readouterr().out
    for words in (["train", "--steps", "10"], ["train", "--resume", "--print-config"]):
        assert main(words) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "--out: give the run folder" in err


def test_descriptions_print_percent_signs_once(capsys) -> None:
    # argparse %-formats help strings, never descriptions: a "%%" there prints as it is.
    assert main(["eval", "--help"]) == 0
    text = capsys.readouterr().out
    assert "Wilson 95% interval" in text and "%%" not in text
