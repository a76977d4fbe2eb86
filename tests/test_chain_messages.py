"""Error messages of the sensing and actuation chains, and of `omniadapt inspect`, as a user reads them.

A scenario's or campaign's message names its section once and the key once ("[actuation] delay_samples = -1: ..."),
the way [robot] and [controller] messages do; the Python API names the option ("actuation.delay_samples"). The
delay of either chain is checked against the horizon by one rule, whose message gives the longest delay allowed.
"""

from __future__ import annotations

import math
import re

import pytest

from omniadapt._checks import check_delay
from omniadapt.campaign import CampaignError, parse_campaign
from omniadapt.cli.main import main
from omniadapt.scenario import ROBOT_PRESETS, ScenarioError, parse_scenario
from omniadapt.simulation import Actuation, Sensing

SAMPLED = {"mode": "sampled", "t_final": 0.05, "sample_time": 1e-3, "seed": 1, "u_max": 12.0}


def _scenario_error(section: str, table: dict, simulation: dict | None = None) -> str:
    with pytest.raises(ScenarioError) as info:
        parse_scenario({"simulation": simulation or SAMPLED, section: table})
    return str(info.value)


# Bad values of every key of each section: each message is one line, "[section] <key>...", the section named once.
BAD = [("actuation", {"delay_samples": -1}, "delay_samples"), ("actuation", {"delay_samples": 10 ** 10},
                                                               "delay_samples"),
       ("actuation", {"delay_samples": 50}, "delay_samples"), ("actuation", {"pwm_levels": 1}, "pwm_levels"),
       ("actuation", {"pwm_levels": 0}, "pwm_levels"), ("actuation", {"deadband": -0.5}, "deadband"),
       ("actuation", {"deadband": math.inf}, "deadband"), ("actuation", {"deadband": math.nan}, "deadband"),
       ("sensing", {"delay_samples": -2}, "delay_samples"), ("sensing", {"delay_samples": 60}, "delay_samples"),
       ("sensing", {"encoder_cpr": 0}, "encoder_cpr"), ("sensing", {"pose_rate": -1.0}, "pose_rate"),
       ("sensing", {"pose_rate": 1e9}, "pose_rate"), ("sensing", {"pose_latency": 0.01}, "pose_latency"),
       ("sensing", {"pose_rate": 100.0, "pose_latency": 0.06}, "pose_latency"),
       ("sensing", {"pose_rate": 100.0, "pose_std": [0.1, -0.1, 0.0]}, "pose_std"),
       ("sensing", {"imu_std": 1e7}, "imu_std"), ("sensing", {"imu_bias": 0.1}, "imu_bias"),
       ("sensing", {"estimator": "ekf"}, "estimator"), ("sensing", {"cutoff": 0.0}, "cutoff"),
       ("sensing", {"estimator": "alpha_beta", "cutoff": 600.0}, "cutoff"),
       ("sensing", {"process_std": -1.0}, "process_std")]


@pytest.mark.parametrize(("section", "table", "key"), BAD)
def test_a_bad_chain_value_names_its_section_and_key_once(section, table, key):
    message = _scenario_error(section, table)
    assert message.startswith(f"[{section}] {key}"), message
    assert f"{section}." not in message and message.count(f"[{section}]") == 1, message
    assert "\n" not in message


def test_the_seed_message_names_the_noisy_key_and_lists_keep_their_toml_form():
    no_seed = {k: v for k, v in SAMPLED.items() if k != "seed"}
    assert _scenario_error("sensing", {"imu_std": 0.1}, no_seed).startswith("[sensing] imu_std draws noise: set "
                                                                            "[simulation] seed")
    assert _scenario_error("sensing", {"pose_std": [1, 2]}).startswith("[sensing] pose_std = [1, 2]: must be")
    assert _scenario_error("sensing", {"pose_std": "x"}) == \
        "[sensing] pose_std = 'x': must be a number or a list of numbers"


def test_both_chains_ask_for_the_sampled_mode_in_one_form():
    for chain in ("sensing", "actuation"):
        message = _scenario_error(chain, {"delay_samples": 2}, {"t_final": 1.0})
        assert message.startswith(f"[{chain}] needs [simulation] mode = \"sampled\": "), message


def test_an_actuation_delay_past_the_horizon_is_refused_when_the_scenario_is_read():
    assert _scenario_error("actuation", {"delay_samples": 50}) == (
        "[actuation] delay_samples = 50: 50 x 0.001 s = 0.05 s reaches past t_final = 0.05 s, so the plant would "
        "never receive a command; give at most 49 samples (or a longer t_final)")
    assert parse_scenario({"simulation": SAMPLED, "actuation": {"delay_samples": 49}}).options["actuation"] == \
        Actuation(delay_samples=49)


def test_a_bad_horizon_is_not_blamed_on_a_chain():
    """t_final <= 0 is [simulation]'s to refuse (simulate does, naming t_final): no chain reaches past it."""
    for t_final in (-1.0, 0.0):
        sim = {**SAMPLED, "t_final": t_final}
        parse_scenario({"simulation": sim, "sensing": {"encoder_cpr": 100, "pose_rate": 10.0}})
        parse_scenario({"simulation": sim, "actuation": {"delay_samples": 3}})


@pytest.mark.parametrize(("sample_time", "t_final"), [(1e-3, 0.05), (0.1, 1.0), (0.05, 0.05), (3e-3, 0.01),
                                                      (0.002, 20.0), (1e-4, 0.3)])
def test_one_delay_rule_for_both_chains_whose_longest_allowed_delay_passes(sample_time, t_final):
    k = math.ceil(t_final / sample_time) + 1  # surely too long
    with pytest.raises(ValueError, match=r"give at most \d+ samples") as info:
        check_delay("x.delay_samples", k, sample_time, t_final, "nothing arrives")
    most = int(re.search(r"give at most (\d+) samples", str(info.value)).group(1))
    check_delay("x.delay_samples", most, sample_time, t_final, "nothing arrives")  # the longest allowed passes
    assert most * sample_time < t_final <= (most + 1) * sample_time
    with pytest.raises(ValueError):
        check_delay("x.delay_samples", most + 1, sample_time, t_final, "nothing arrives")
    # the two chains say it in one form, each naming its own key
    forms = []
    for name, chain in (("sensing", lambda: Sensing(delay_samples=most + 1).check(sample_time, t_final)),
                        ("actuation", lambda: Actuation(delay_samples=most + 1).check_horizon(sample_time, t_final))):
        with pytest.raises(ValueError) as info:
            chain()
        text = str(info.value)
        assert text.startswith(f"{name}.delay_samples = {most + 1}: ") and f"give at most {most} samples" in text
        forms.append(text.split(", so ")[0].removeprefix(name))
    assert forms[0] == forms[1]


def _campaign_error(**tables) -> str:
    data = {"controllers": ["proposed"], "runs": 2, "seed": 1, "simulation": {"mode": "sampled", "t_final": 0.05},
            **tables}
    with pytest.raises(CampaignError) as info:
        parse_campaign(data)
    return str(info.value)


def test_a_campaign_names_the_section_of_what_its_runs_refuse():
    assert _campaign_error(actuation={"delay_samples": 100}).startswith("[actuation] delay_samples = 100: ")
    assert _campaign_error(actuation={"pwm_levels": 255}).startswith("[actuation] pwm_levels = 255 needs u_max")
    drawn = _campaign_error(uncertain={"sensing": {"delay_samples": {"dist": "choice", "values": [0, 100]}}})
    assert drawn.startswith("[uncertain] at the medians (sensing.delay_samples = 100) the proposed run cannot be "
                            "built: [sensing] delay_samples = 100: "), drawn
    assert "[simulation] [" not in drawn
    gain = _campaign_error(uncertain={"proposed": {"k_s": {"dist": "uniform", "low": -1.0, "high": 1.0}}})
    assert gain.startswith("[uncertain] at the medians (proposed.k_s = 0)") and "[controller] k_s = 0.0" in gain


def test_a_campaign_refuses_both_chains_in_continuous_mode_in_one_form():
    continuous = {"mode": "continuous", "t_final": 0.05}
    forms = []
    for chain in ("sensing", "actuation"):
        message = _campaign_error(simulation=continuous, uncertain={
            chain: {"delay_samples": {"dist": "choice", "values": [0, 1]}}})
        assert message == f"[uncertain] {chain}: needs [simulation] mode = \"sampled\" (the {chain} chain acts " \
                          "once per sample)"
        forms.append(message.replace(chain, "<chain>"))
    assert forms[0] == forms[1]


def test_cli_a_command_delay_past_the_horizon_is_one_line_naming_the_key(tmp_path, capsys):
    path = tmp_path / "s.toml"
    path.write_text('[simulation]\nmode = "sampled"\nt_final = 0.05\n[actuation]\ndelay_samples = 50\n')
    assert main(["simulate", str(path), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("omniadapt: error: [actuation] delay_samples = 50: "), err
    assert not (tmp_path / "o").exists()


# ------------------------------------------------------------------------------------------------ inspect
@pytest.mark.parametrize("name", ["bogus", "PAPER", "missing.xml", "missing.toml", ""])
def test_inspect_an_unknown_robot_names_the_presets_and_the_file_kinds(name, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["inspect", name]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    for accepted in (*ROBOT_PRESETS, ".xml", ".urdf", ".toml"):
        assert accepted in err[0], err[0]


def test_inspect_help_lists_every_preset(capsys):
    with pytest.raises(SystemExit):
        main(["inspect", "-h"])
    out = capsys.readouterr().out
    assert all(preset in out for preset in ROBOT_PRESETS)


def test_inspect_refuses_model_file_options_on_an_analytic_robot(capsys):
    for args in (["paper", "--timestep", "1e-3"], ["omni4", "--integrator", "rk4"], ["mecanum4", "--sample-time",
                                                                                     "0.01"]):
        assert main(["inspect", *args]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith(f"omniadapt: error: {args[1]}: {args[0]} is an analytic robot")


def test_inspect_a_scenario_without_robot_says_what_to_inspect_instead(tmp_path, capsys):
    mjcf = tmp_path / "s.toml"
    mjcf.write_text('[plant]\nkind = "mjcf"\nfile = "robot.xml"\n')
    plain = tmp_path / "p.toml"
    plain.write_text('[simulation]\nt_final = 1.0\n')
    assert main(["inspect", str(mjcf)]) == 2
    assert capsys.readouterr().err.strip().endswith(f"omniadapt inspect {tmp_path / 'robot.xml'}")
    assert main(["inspect", str(plain)]) == 2
    assert capsys.readouterr().err.strip().endswith("omniadapt inspect paper")
