"""Every command the README and the docs show in code blocks parses, so the docs cannot drift from the CLI.

Console scripts (eh-sim, eh-bringup, eh-bag, container, ``python -m
eh_bringup.bench...``) are parsed by their own argparse parser without
running: the script's ``main(argv)`` is called with ``parse_args`` patched to
stop right after a successful parse. ``ros2 run`` / ``ros2 launch`` name a
package, an executable or launch file and launch arguments that must exist;
``make`` targets must be in the Makefile; ``colcon`` verbs must be real.
"""

from __future__ import annotations

import argparse
import ast
import importlib
import inspect
import re
import shlex
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NoReturn

import pytest

ROOT = Path(__file__).resolve().parents[2]
DOCS = [
    ROOT / "README.md",
    *sorted((ROOT / "docs").glob("*.md")),
    *sorted((ROOT / "src").glob("*/README.md")),
]
SHELL_LANGS = {"", "sh", "bash", "shell", "console"}
NODE_SCRIPTS = {"controller_node", "reference_node", "plant_sim_node", "recorder_node"}
COLCON_VERBS = {"build", "test", "test-result", "list", "info", "graph"}


@dataclass(frozen=True)
class Command:
    """One command line of a code block, with where it was found."""

    doc: str
    line: int
    argv: tuple[str, ...]

    def __str__(self) -> str:
        return f"{self.doc}:{self.line}: {shlex.join(self.argv)}"


def code_lines(text: str) -> Iterator[tuple[int, str]]:
    """(line number, text) of every line in a fenced shell block or an indented code block."""
    fence: str | None = None
    shell = False
    prev_blank = True
    indented = False
    for number, line in enumerate(text.splitlines(), start=1):
        stripped = line.strip()
        if fence is None:
            match = re.match(r"^\s*(`{3,}|~{3,})\s*([\w-]*)", line)
            if match:
                fence = match.group(1)
                shell = match.group(2).lower() in SHELL_LANGS
                continue
            if line.startswith("    ") and stripped and (prev_blank or indented):
                indented = True
                yield number, stripped
            else:
                indented = False
            prev_blank = not stripped
            continue
        if stripped.startswith(fence) and set(stripped) <= {fence[0]}:
            fence = None
            prev_blank = True
            continue
        if shell:
            yield number, stripped


def split_chain(tokens: list[str]) -> Iterator[list[str]]:
    """Split a token list at &&, ||, ;, | and drop sudo and leading VAR=value assignments."""
    part: list[str] = []
    for token in [*tokens, ";"]:
        if token in {"&&", "||", ";", "|"}:
            while part and (part[0] == "sudo" or re.match(r"^[A-Za-z_]\w*=", part[0])):
                part.pop(0)
            yield part
            part = []
        else:
            part.append(token)


def commands_in(text: str, name: str) -> Iterator[Command]:
    """The commands of markdown ``text``'s code blocks: continuations joined; comments, heredocs out."""
    pending = ""
    start = 0
    heredoc: str | None = None
    for number, line in code_lines(text):
        if heredoc is not None:
            if line == heredoc:
                heredoc = None
            continue
        if not pending:
            start = number
        if line.endswith("\\"):
            pending += line[:-1] + " "
            continue
        full, pending = pending + line, ""
        here = re.search(r"<<-?\s*['\"]?(\w+)", full)
        if here:
            heredoc = here.group(1)
            full = full[: here.start()]
        try:
            tokens = shlex.split(full.removeprefix("$ "), comments=True)
        except ValueError:
            continue
        for part in split_chain(tokens):
            if part:
                yield Command(name, start, tuple(part))


def console_scripts(package: str) -> dict[str, str]:
    """``name -> module:function`` of a package's setup.py (read, not executed)."""
    tree = ast.parse((ROOT / "src" / package / "setup.py").read_text(encoding="utf-8"))
    for node in ast.walk(tree):
        if isinstance(node, ast.Dict):
            for key, value in zip(node.keys, node.values, strict=True):
                if isinstance(key, ast.Constant) and key.value == "console_scripts":
                    entries: list[str] = ast.literal_eval(value)
                    return {e.split("=", 1)[0].strip(): e.split("=", 1)[1].strip() for e in entries}
    return {}


PACKAGES = sorted(p.name for p in (ROOT / "src").iterdir() if (p / "setup.py").is_file())
SCRIPTS = {name: (pkg, target) for pkg in PACKAGES for name, target in console_scripts(pkg).items()}
CHECKED_PROGRAMS = {"python", "python3", "ros2", "make", "colcon", *SCRIPTS}


def is_checked(command: Command) -> bool:
    """A command this test checks (the project's programs); cd, source, systemctl ... are not."""
    program = command.argv[0]
    return program.startswith(".venv/bin/") or program in CHECKED_PROGRAMS


ALL_COMMANDS = [
    command
    for doc in DOCS
    for command in commands_in(doc.read_text(encoding="utf-8"), str(doc.relative_to(ROOT)))
    if is_checked(command)
]


class _ParsedError(Exception):
    def __init__(self, namespace: argparse.Namespace) -> None:
        super().__init__("parsed")
        self.namespace = namespace


class DocCommandError(AssertionError):
    """A documented command that does not match the CLI."""


def parse_with_main(
    main: Callable[..., Any], argv: list[str], monkeypatch: pytest.MonkeyPatch
) -> argparse.Namespace:
    """Call ``main(argv)`` and stop it right after its argparse parse; argparse errors become failures."""
    original = argparse.ArgumentParser.parse_args

    def parse_then_stop(self: argparse.ArgumentParser, *args: Any, **kwargs: Any) -> NoReturn:
        raise _ParsedError(original(self, *args, **kwargs))

    def no_exit(self: argparse.ArgumentParser, message: str) -> NoReturn:
        raise DocCommandError(f"{self.prog}: {message}")

    with monkeypatch.context() as patch:
        patch.setattr(argparse.ArgumentParser, "parse_args", parse_then_stop)
        patch.setattr(argparse.ArgumentParser, "error", no_exit)
        try:
            main(argv)
        except _ParsedError as parsed:
            return parsed.namespace
        except SystemExit as exit_:  # --help or a parser's own exit
            if exit_.code not in (0, None):
                raise DocCommandError(f"exit {exit_.code}") from None
            return argparse.Namespace()
    raise DocCommandError("main() returned without parsing its arguments")


def check_python_module(module_name: str, argv: list[str], monkeypatch: pytest.MonkeyPatch) -> None:
    """``python -m eh_bringup.bench[.NAME] ARGS``: the module's own parser accepts ARGS."""
    if not module_name.startswith("eh_bringup.bench"):
        raise DocCommandError(f"python -m {module_name}: not a module the docs may show")
    dispatcher = module_name == "eh_bringup.bench"
    try:
        module = importlib.import_module("eh_bringup.bench.__main__" if dispatcher else module_name)
    except ModuleNotFoundError:
        raise DocCommandError(f"no module {module_name}") from None
    main = module.main
    if not inspect.signature(main).parameters:
        if argv:
            raise DocCommandError(f"python -m {module_name} takes no arguments, the doc gives {argv}")
        return
    namespace = parse_with_main(main, argv, monkeypatch)
    if dispatcher:
        names = getattr(namespace, "names", [])
        unknown = [n for n in names if n not in module.BENCHMARKS]
        if unknown:
            raise DocCommandError(f"unknown benchmark {unknown[0]!r}")
        _, extra = module.split_argv(argv)
        if extra:  # `python -m eh_bringup.bench NAME OPTIONS`: NAME's own parser takes OPTIONS
            if len(names) != 1:
                raise DocCommandError(f"options {extra} after {len(names)} benchmark names")
            check_python_module(f"eh_bringup.bench.{names[0]}", extra, monkeypatch)


def check_ros2(argv: list[str], monkeypatch: pytest.MonkeyPatch) -> None:
    """``ros2 run PKG EXE`` / ``ros2 launch PKG FILE name:=value``: package, executable, file, arguments."""
    if len(argv) < 2 or argv[1] not in {"run", "launch"}:
        return  # ros2 lifecycle / topic / ...: nothing of ours to check
    if len(argv) < 4:
        raise DocCommandError("ros2 run/launch needs a package and an executable or launch file")
    verb, package, target = argv[1], argv[2], argv[3]
    if package not in PACKAGES:
        raise DocCommandError(f"no package {package!r} in src/")
    if verb == "run":
        if target not in console_scripts(package):
            raise DocCommandError(f"package {package} has no executable {target!r}")
        rest = argv[4:]
        own = rest[: rest.index("--ros-args")] if "--ros-args" in rest else rest
        if target not in NODE_SCRIPTS:
            check_script(target, own, monkeypatch)
        return
    launch = ROOT / "src" / package / "launch" / target
    if not launch.is_file():
        raise DocCommandError(f"no launch file {target!r} in src/{package}/launch")
    declared = set(re.findall(r'<arg\s+name="([^"]+)"', launch.read_text(encoding="utf-8")))
    for arg in argv[4:]:
        name = arg.split(":=", 1)[0]
        if ":=" not in arg or name not in declared:
            raise DocCommandError(f"{target} has no launch argument {name!r}")


def check_make(argv: list[str]) -> None:
    makefile = (ROOT / "Makefile").read_text(encoding="utf-8")
    targets = set(re.findall(r"^([\w.-]+)\s*:(?!=)", makefile, flags=re.MULTILINE))
    for target in argv[1:]:
        if target.startswith("-") or "=" in target:
            continue
        if target not in targets:
            raise DocCommandError(f"the Makefile has no target {target!r}")


def check_script(name: str, argv: list[str], monkeypatch: pytest.MonkeyPatch) -> None:
    """A console script of the workspace: its main's parser accepts ``argv`` (ROS nodes: exists only)."""
    if name in NODE_SCRIPTS:
        return  # ROS nodes: their arguments are --ros-args, which rclpy parses
    module_name, function = SCRIPTS[name][1].split(":")
    main = getattr(importlib.import_module(module_name), function)
    parse_with_main(main, argv, monkeypatch)


def check_command(argv: list[str], monkeypatch: pytest.MonkeyPatch) -> bool:
    """Check one command; False when it is not one of the project's (cd, source, systemctl ...)."""
    program = argv[0].removeprefix(".venv/bin/")
    if program in {"python", "python3"}:
        if len(argv) >= 3 and argv[1] == "-m":
            check_python_module(argv[2], argv[3:], monkeypatch)
            return True
        return False
    if program in SCRIPTS:
        check_script(program, argv[1:], monkeypatch)
        return True
    if program == "ros2":
        check_ros2(argv, monkeypatch)
        return True
    if program == "make":
        check_make(argv)
        return True
    if program == "colcon":
        if len(argv) < 2 or argv[1] not in COLCON_VERBS:
            raise DocCommandError(f"colcon has no verb {argv[1:2]}")
        return True
    if argv[0].startswith(".venv/bin/") and program not in {"pytest", "ruff", "mypy", "pip"}:
        raise DocCommandError(f"{argv[0]}: not a console script of the workspace")
    return False


def test_the_docs_show_commands() -> None:
    """The collection itself works: the README's two commands and the usage blocks are found."""
    shown = {c.argv for c in ALL_COMMANDS if c.doc == "README.md"}
    assert ("make", "demo") in shown
    assert ("make", "test") in shown
    assert any(argv[:2] == (".venv/bin/eh-bag", "identify") for argv in shown)
    assert any(argv[:2] == ("ros2", "launch") for argv in shown)
    assert len(ALL_COMMANDS) >= 30


@pytest.mark.parametrize("command", ALL_COMMANDS, ids=str)
def test_documented_command_parses(command: Command, monkeypatch: pytest.MonkeyPatch) -> None:
    try:
        check_command(list(command.argv), monkeypatch)
    except DocCommandError as err:
        pytest.fail(f"{command}\n  -> {err}")


@pytest.mark.parametrize(
    "argv",
    [
        "eh-bringup run --mode realtime --no-such-option",
        ".venv/bin/eh-sim --duration",
        "eh-bag identify",
        "eh-bag frobnicate bags/reference",
        "python -m eh_bringup.bench no_such_bench",
        "python -m eh_bringup.bench.no_such_module",
        "python -m eh_bringup.bench.realtime --no-such-flag 1",
        "python -m eh_bringup.bench faults --no-such-flag 1",
        "python -m eh_bringup.bench faults plant --kills 3",
        "python -m eh_bringup.bench.reference --duration 5",
        "ros2 run eh_controller no_such_node",
        "ros2 run eh_bringup container --no-such-container-flag --ros-args -r __ns:=/eh",
        "ros2 launch eh_bringup eh_loop.launch.xml no_such_arg:=1",
        "ros2 launch eh_bringup no_such.launch.xml",
        "make no-such-target",
        "colcon frobnicate",
        "container --no-such-container-flag",
        ".venv/bin/no-such-script --help",
    ],
)
def test_a_command_the_cli_does_not_have_fails(argv: str, monkeypatch: pytest.MonkeyPatch) -> None:
    with pytest.raises(DocCommandError):
        check_command(shlex.split(argv), monkeypatch)


def test_a_good_command_passes_and_is_not_run(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    bag = tmp_path / "bag-that-must-not-be-written"
    assert check_command(["eh-bringup", "run", "--mode", "lockstep", "--bag", str(bag)], monkeypatch)
    assert not bag.exists()
    markdown = ["python", "-m", "eh_bringup.bench", "--markdown", "docs/performance.md", "plant"]
    assert check_command(markdown, monkeypatch)
    assert check_command(["python", "-m", "eh_bringup.bench", "faults", "--kills", "3"], monkeypatch)
    assert not check_command(["systemctl", "status", "eh-loop"], monkeypatch)


def test_heredocs_continuations_and_chains_are_handled() -> None:
    text = (
        "```sh\n"
        "colcon build --symlink-install && source install/setup.bash\n"
        ".venv/bin/eh-sim --duration 2 \\\n    --plot run.png   # a comment\n"
        "sudo tee /etc/x <<'CONF'\nmake not-a-command\nCONF\n"
        "```\n\n```text\nmake not-shell\n```\n\n    make indented\n"
    )
    assert [c.argv for c in commands_in(text, "x.md")] == [
        ("colcon", "build", "--symlink-install"),
        ("source", "install/setup.bash"),
        (".venv/bin/eh-sim", "--duration", "2", "--plot", "run.png"),
        ("tee", "/etc/x"),
        ("make", "indented"),
    ]
