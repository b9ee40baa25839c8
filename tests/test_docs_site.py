"""The documentation site: `mkdocs build --strict` passes, every nav entry leads to a
page or a heading that exists, and the API reference covers every exported name."""

import importlib
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

import opiga_ti

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"
API_PAGE = DOCS / "api.md"
EXPORTED = [name for name in opiga_ti.__all__ if name != "__version__"]


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    """The site built with warnings as errors, in a temporary folder."""
    out = tmp_path_factory.mktemp("site")
    env = {**os.environ, "NO_MKDOCS_2_WARNING": "1"}
    done = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(out)],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, f"mkdocs build --strict failed:\n{done.stderr}"
    return out


def test_strict_build(site):
    assert (site / "index.html").is_file()
    assert (site / "api" / "index.html").is_file()


def _nav_targets(entries):
    """Every (title, target) of a nav tree as mkdocs.yml writes it."""
    for entry in entries:
        if isinstance(entry, str):
            yield None, entry
            continue
        ((title, value),) = entry.items()
        if isinstance(value, list):
            yield from _nav_targets(value)
        else:
            yield title, value


def test_nav_entries_exist(site):
    # mkdocs.yml lowers "nav link not found" to info so that nav entries can link to a
    # section of a page; this test does the check it gives up.
    nav = yaml.safe_load((ROOT / "mkdocs.yml").read_text())["nav"]
    targets = list(_nav_targets(nav))
    assert targets
    for title, target in targets:
        if "#" not in target:
            assert (DOCS / target).is_file(), f"nav entry {title!r}: no docs/{target}"
            continue
        page, anchor = target.split("#", 1)
        assert page.endswith("/"), f"nav entry {title!r}: write a section as 'page/#id'"
        html = site / page / "index.html"
        assert html.is_file(), f"nav entry {title!r}: no page {page}"
        assert f'id="{anchor}"' in html.read_text(), f"nav entry {title!r}: no #{anchor}"


def test_api_page_covers_every_export():
    lines = set(API_PAGE.read_text().splitlines())
    missing = [name for name in EXPORTED if f"::: opiga_ti.{name}" not in lines]
    assert not missing, f"docs/api.md has no '::: opiga_ti.<name>' line for {missing}"


@pytest.mark.parametrize("name", EXPORTED)
def test_every_export_has_a_docstring(name):
    doc = getattr(opiga_ti, name).__doc__
    assert doc and doc.strip(), f"opiga_ti.{name} has no docstring"
    # a dataclass without one gets its signature, "Name(field: type = ...)", as __doc__
    assert not doc.startswith(f"{name}("), f"opiga_ti.{name} has no docstring"


def test_api_page_names_only_real_objects():
    # a '::: name' line for an object that does not import would fail the build, but
    # with a long traceback; this names it
    for match in re.finditer(r"^::: (\S+)$", API_PAGE.read_text(), re.MULTILINE):
        module, _, attr = match.group(1).rpartition(".")
        assert hasattr(importlib.import_module(module), attr), match.group(1)
