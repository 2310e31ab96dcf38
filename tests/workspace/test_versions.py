"""One version for the workspace: every package.xml and setup.py, and the newest CHANGELOG.md entry."""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = sorted(p.parent for p in (ROOT / "src").glob("*/package.xml"))
SEMVER = re.compile(r"^\d+\.\d+\.\d+$")


def package_xml_version(pkg: Path) -> str:
    version = ET.parse(pkg / "package.xml").getroot().findtext("version")
    assert version is not None, f"{pkg.name}/package.xml has no <version>"
    return version.strip()


def setup_py_version(pkg: Path) -> str:
    found = re.findall(
        r"""^\s*version\s*=\s*['"]([^'"]+)['"]""", (pkg / "setup.py").read_text(), re.MULTILINE
    )
    assert len(found) == 1, f"{pkg.name}/setup.py: expected one version=..., found {found}"
    return str(found[0])


def newest_changelog_version(text: str) -> str:
    """The first released ``## [X.Y.Z]`` heading of a Keep a Changelog file (Unreleased skipped)."""
    for match in re.finditer(r"^## \[([^\]]+)\]", text, re.MULTILINE):
        if match.group(1).lower() != "unreleased":
            return match.group(1)
    raise AssertionError("CHANGELOG.md has no released version heading")


def test_every_package_has_the_same_version() -> None:
    assert len(PACKAGES) == 7
    versions = {pkg.name: (package_xml_version(pkg), setup_py_version(pkg)) for pkg in PACKAGES}
    flat = {v for pair in versions.values() for v in pair}
    assert len(flat) == 1, versions
    assert SEMVER.match(flat.pop())


def test_versions_match_the_newest_changelog_entry() -> None:
    newest = newest_changelog_version((ROOT / "CHANGELOG.md").read_text(encoding="utf-8"))
    for pkg in PACKAGES:
        assert package_xml_version(pkg) == newest, pkg.name
        assert setup_py_version(pkg) == newest, pkg.name


def test_newest_changelog_version_parser() -> None:
    text = "# Changelog\n\n## [Unreleased]\n\n## [1.2.3] - 2026-01-01\n\n## [1.2.2] - 2025-01-01\n"
    assert newest_changelog_version(text) == "1.2.3"
