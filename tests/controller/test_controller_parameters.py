"""The controller's parameters are declared once, as data (eh_controller.parameters): the docs' table
is generated from that list and current, eh-bringup's list of what the node declares
(node_parameters.yaml) holds the same names, and the dataclass groups are among them."""

from __future__ import annotations

import pytest
import yaml

from eh_controller import parameters
from eh_msgs_py.params import ParameterError


def test_the_docs_parameter_table_is_current() -> None:
    """``python -m eh_controller.parameters --write`` after changing a parameter; one row each."""
    assert parameters.main(["--check"]) == 0
    text = parameters.docs_path().read_text(encoding="utf-8")
    for name in parameters.declared_specs():
        assert f"| `{name}` |" in text, name


def test_the_bringups_list_of_declared_names_is_the_same_list() -> None:
    from eh_bringup.node_parameters import SCHEMA_FILE
    from eh_msgs_py.config import config_file

    listed = yaml.safe_load(config_file("eh_bringup", SCHEMA_FILE).read_text(encoding="utf-8"))
    assert set(listed["controller_node"]) == set(parameters.declared_specs())
    for group in ("limits.", "plausibility.", "joint_limits.", "envelope."):
        assert any(name.startswith(group) for name in parameters.declared_specs()), group


def test_the_checks_refuse_what_the_node_refuses() -> None:
    values = {name: default for name, (default, _) in parameters.parameter_specs().items()}
    parameters.check_values(values)
    for name, value, fragment in (
        ("timing", "fast", "timing"),
        ("controller_kind", "nosuch", "controller_kind"),
        ("busy_tail_s", 9e-4, "busy_tail_s"),
        ("stale_timeout_s", 100.0, "stale_timeout_s"),
    ):
        with pytest.raises(ParameterError, match=fragment):
            parameters.check_values({**values, name: value})
