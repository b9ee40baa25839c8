"""Every bad input in docs/bad-inputs.md gives the documented one-line error (exit 2), or the
documented ConfigError from Python: the table is the test's data, so it stays true."""

import re
import shlex
from pathlib import Path

import numpy as np
import pytest

from opiga_ti import ConfigError, SimConfig, simulate
from opiga_ti.controllers import BUILT_IN, REGISTRY
from opiga_ti.core.cli import run_cli
from opiga_ti.world import environments
from opiga_ti.world.layouts import Layout

TABLE = Path(__file__).resolve().parents[2] / "docs" / "bad-inputs.md"


@pytest.fixture(autouse=True)
def only_the_packages_extensions(monkeypatch):
    """The messages are those of a plain install: no plugin or layout file registered."""
    for name in set(REGISTRY) - set(BUILT_IN):
        monkeypatch.delitem(REGISTRY, name)
    for name in set(environments.REGISTRY) - set(environments.PAPER):
        monkeypatch.delitem(environments.REGISTRY, name)


ROW = re.compile(r"^\| *(\d+) *\| *(.+?) *\| *`(.+?)` *\| *`(.+?)` *\|$")


def documented_cases() -> list[tuple[str, str, str]]:
    """(command, input, message) of every row of the table."""
    rows = [ROW.match(line) for line in TABLE.read_text().splitlines()]
    return [m.group(2, 3, 4) for m in rows if m]


def _main(command: str):
    from opiga_ti.figures import build as figures
    from opiga_ti.tools import bench, render, sweep

    return {"sweep": sweep.main, "bench": bench.main, "render": render.main}.get(
        command, figures.main
    )


def outcome(command: str, text: str, tmp_path: Path, monkeypatch, capsys) -> str:
    """What one documented input gives: the stderr line of a command (which must exit 2,
    print one line and nothing on stdout), or a ConfigError's message from Python."""
    (tmp_path / "a-file").write_text("a file, not a folder")
    text = text.replace("{tmp}", str(tmp_path)).replace("{file}", str(tmp_path / "a-file"))
    if command == "python":
        names = {"SimConfig": SimConfig, "simulate": simulate, "Layout": Layout, "np": np}
        with pytest.raises(ConfigError) as info:
            eval(text, names)  # noqa: S307 - the table's own expressions
        return str(info.value)
    if command == "sweep --config":
        (tmp_path / "bad.toml").write_text(text + "\n")
        args = ["--experiment", "encounters", "--preset", "quick", "--config"]
        argv = [*args, str(tmp_path / "bad.toml"), "--out", str(tmp_path / "o")]
        command = "sweep"
    else:
        argv = shlex.split(text)
        while argv and re.fullmatch(r"[A-Z_]+=.*", argv[0]):
            monkeypatch.setenv(*argv.pop(0).split("=", 1))
    if command == "sweep":
        argv += ["--no-progress", "--no-figures"]
    capsys.readouterr()
    code = run_cli(_main(command), argv)
    out, err = capsys.readouterr()
    assert code == 2 and out == "" and err.count("\n") == 1, (code, out, err)
    assert err.startswith("error: ") and "Traceback" not in err
    return err.strip()


def test_the_table_covers_every_command_and_enough_inputs():
    commands = {c.split()[0] for c, _, _ in documented_cases()}
    assert commands == {"sweep", "bench", "render", "figures", "python"}
    assert len(documented_cases()) >= 25


@pytest.mark.parametrize("command, text, message", documented_cases())
def test_a_bad_input_gives_its_documented_error(
    command, text, message, tmp_path, monkeypatch, capsys
):
    got = outcome(command, text, tmp_path, monkeypatch, capsys)
    expected = message.replace("{tmp}", str(tmp_path)).replace("{file}", str(tmp_path / "a-file"))
    assert got == expected
