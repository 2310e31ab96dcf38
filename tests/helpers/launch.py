"""The launch file read as ``ros2 launch`` would, without ros2launch: its arguments, substitutions,
conditions and the processes it starts (tests/bringup/test_launch_files.py,
tests/system/test_ros2_control.py)."""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from pathlib import Path

SRC = Path(__file__).resolve().parents[2] / "src"
LAUNCH = SRC / "eh_bringup" / "launch" / "eh_loop.launch.xml"


def substitute(text: str, args: dict[str, str]) -> str:
    text = re.sub(r"\$\(find-pkg-share (\w+)\)", lambda m: str(SRC / m.group(1)), text)
    text = re.sub(r"\$\(env \w+ ([^)]*)\)", lambda m: m.group(1), text)
    text = re.sub(r"\$\(var (\w+)\)", lambda m: args[m.group(1)], text)
    # $(eval '<python expression>'), quotes inside escaped as \' (what launch's PythonExpression gets).
    return re.sub(
        r"\$\(eval '((?:[^'\\]|\\.)*)'\)",
        lambda m: str(eval(m.group(1).replace("\\'", "'"), {"__builtins__": {}}, {})),
        text,
    )


def condition(element: ET.Element, values: dict[str, str]) -> bool:
    """launch's if/unless: 'true'/'false' in any case (a Python expression's True/False too)."""
    for attribute, wanted in (("if", True), ("unless", False)):
        text = substitute(element.get(attribute, str(wanted)), values).lower()
        assert text in ("true", "false"), (attribute, text)
        if (text == "true") != wanted:
            return False
    return True


def launched(args: dict[str, str]) -> list[tuple[str, str, str, str, list[Path]]]:
    """(package, executable, arguments, name, parameter files) of every process the launch file starts
    with ``args``."""
    root = ET.parse(LAUNCH).getroot()
    values = {a.get("name", ""): a.get("default", "") for a in root.iter("arg")}
    values.update(args)
    for name, value in list(values.items()):
        values[name] = substitute(value, values)
    nodes = []
    for element in root:
        if element.tag == "let":
            values[element.get("name", "")] = substitute(element.get("value", ""), values)
        if element.tag != "node" or not condition(element, values):
            continue
        files = [Path(substitute(p.get("from", ""), values)) for p in element.iter("param") if p.get("from")]
        nodes.append(
            (
                element.get("pkg", ""),
                element.get("exec", ""),
                substitute(element.get("args", ""), values),
                element.get("name", ""),
                files,
            )
        )
    return nodes
