"""stdout holds only a command's own output, and a reader that goes away ends it quietly."""

import subprocess
import sys

import pytest


def test_taichis_start_up_banner_stays_off_stdout():
    code = "from opiga_ti import kernels; kernels.init('cpu'); print('only this')"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout == "only this\n"


def test_a_closed_pipe_ends_the_command_quietly():
    proc = subprocess.Popen(
        [sys.executable, "-m", "opiga_ti.sweep", "--list"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    proc.stdout.close()  # the reader is gone before the listing is written (`| head -0`)
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=120) == 141  # 128 + SIGPIPE, as a C tool reports it
    assert err == ""


COMMANDS = ("sweep", "bench", "calibrate", "figures", "render")


@pytest.mark.parametrize("command", COMMANDS)
def test_every_command_tells_its_version_and_its_defaults(command, capsys):
    import importlib

    from opiga_ti import __version__

    main = importlib.import_module(f"opiga_ti.{command}").main
    with pytest.raises(SystemExit) as done:
        main(["--version"])
    assert done.value.code == 0
    assert capsys.readouterr().out == f"opiga-ti {__version__}\n"
    with pytest.raises(SystemExit):
        main(["--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert ("(default: " in text) == (command != "figures")  # figures: a folder, no options
    assert "(default: None)" not in text and "(default: [])" not in text
