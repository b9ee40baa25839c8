"""Regimes and calibration: the shipped profile loads, a tiny calibration runs end to end
and writes a profile the sweep then uses, and bad regimes, profiles and knobs are refused."""

import json

import pytest

from opiga_ti import ConfigError, SimConfig, calibrate, sweep
from opiga_ti.cli import run_cli
from opiga_ti.regimes import PROFILE_PATH, in_regime, load_profile


def test_the_shipped_profile_loads_and_puts_a_config_in_the_paper_regime():
    profile = load_profile()
    assert profile["headings"] == "compass4" and 0 < profile["recognition_per_s"] < 1
    assert profile["fit_trials"] >= 60 and profile["check_trials"] >= 100
    paper = in_regime(SimConfig(), "paper")
    assert paper.robot.headings == "compass4"
    assert paper.robot.recognition_per_s == profile["recognition_per_s"]
    assert in_regime(paper, "ideal") == SimConfig()


def test_a_tiny_calibration_writes_a_profile_the_sweep_then_loads(tmp_path, capsys):
    out = tmp_path / "profile.toml"
    args = ["--trials", "3", "--check-trials", "2", "--duration", "60", "--target", "1.0"]
    assert run_cli(calibrate.main, [*args, "--no-progress", "--out", str(out)]) == 0
    assert "recognition_per_s" in capsys.readouterr().out
    profile = load_profile(out)
    assert (profile["fit_trials"], profile["check_trials"], profile["target_collected"]) == (
        3,
        2,
        1,
    )
    assert 1e-5 <= profile["recognition_per_s"] <= 0.1
    run = tmp_path / "run"
    flags = ["--experiment", "encounters", "--preset", "quick", "--trials", "1"]
    flags += ["--regime", "paper", "--profile", str(out), "--out", str(run)]
    assert run_cli(sweep.main, ["--no-progress", "--no-figures", *flags]) == 0
    manifest = json.loads((run / "encounters" / "manifest.json").read_text())
    assert manifest["regime"] == "paper"
    assert manifest["profile"]["recognition_per_s"] == profile["recognition_per_s"]
    robot = manifest["resolved_config"]["sim"]["robot"]
    assert robot["recognition_per_s"] == profile["recognition_per_s"]
    assert robot["headings"] == "compass4"


def test_the_presets_run_in_their_regimes_and_a_config_file_still_wins(tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text("duration_s = 3.0\n[robot]\nrecognition_per_s = 0.5\n")
    for preset, regime in (("paper", "paper"), ("quick", "ideal")):
        run = tmp_path / preset
        flags = ["--experiment", "encounters", "--preset", preset, "--trials", "1"]
        flags += ["--config", str(cfg), "--out", str(run)]
        assert run_cli(sweep.main, ["--no-progress", "--no-figures", *flags]) == 0
        manifest = json.loads((run / "encounters" / "manifest.json").read_text())
        assert manifest["regime"] == regime
        robot = manifest["resolved_config"]["sim"]["robot"]
        assert robot["recognition_per_s"] == 0.5  # the file's value, over the regime's
        assert robot["headings"] == ("compass4" if regime == "paper" else "continuous")


@pytest.mark.parametrize(
    "main, args, words",
    [
        (sweep.main, ["--regime", "webots"], "unknown regime 'webots'; choose one of paper, ideal"),
        (sweep.main, ["--profile", "{tmp}/none.toml"], "profile {tmp}/none.toml not found"),
        (sweep.main, ["--profile", "{tmp}/bad.toml"], "recognition_per_s must be a float"),
        (sweep.main, ["--regime", "ideal", "--profile", str(PROFILE_PATH)], "needs regime paper"),
        (calibrate.main, ["--regime", "webots"], "unknown regime 'webots'"),
        (calibrate.main, ["--trials", "0"], "--trials must be >= 1, got 0"),
        (calibrate.main, ["--bracket", "0.1", "0.01"], "--bracket needs 0 < LO < HI <= 1"),
        (calibrate.main, ["--target", "nan"], "--target must be positive"),
        (calibrate.main, ["--out", "{tmp}/bad.toml/x"], "is not a folder"),
    ],
)
def test_bad_regimes_profiles_and_knobs_are_one_line_errors(main, args, words, tmp_path, capsys):
    (tmp_path / "bad.toml").write_text('[profile]\nrecognition_per_s = "often"\n')
    args = [a.replace("{tmp}", str(tmp_path)) for a in args]
    extra = ["--no-progress", "--no-figures", "--out", str(tmp_path / "o")]
    code = run_cli(main, args + (extra if main is sweep.main else []))
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and err.startswith("error: ")
    assert words.replace("{tmp}", str(tmp_path)) in err, err


def test_a_knob_out_of_range_is_refused_from_python():
    with pytest.raises(ConfigError, match="robot.recognition_per_s must lie in"):
        SimConfig(robot={"recognition_per_s": -0.1})
