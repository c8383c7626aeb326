"""`asv-agent replay LOG --verify` on logs flown by the real daemon, and on damaged copies."""

import json
from pathlib import Path

import pytest

from asv_agent.cli.main import main
from asv_agent.errors import EXIT_BAD_INPUT
from asv_agent.replay.decisions import DecisionContext, redecide, replay_decisions
from asv_agent.replay.recorded import load_recorded_mission
from asv_agent.replay.resolve import card_sha256, recorded_policy, recorded_scenario
from tests.replay.conftest import read_events, write_events


def run(capsys, *argv):
    status = main(["replay", *map(str, argv)])
    captured = capsys.readouterr()
    return status, captured.out, captured.err


@pytest.mark.parametrize("flight", ["greedy_flight", "lookahead_flight", "model_flight"])
def test_verify_matches_every_decision_of_a_dry_run(flight, request, capsys):
    flown = request.getfixturevalue(flight)
    status, out, _ = run(capsys, flown.log, "--verify")
    decisions = len([e for e in read_events(flown.log) if e["event"] == "decision"])
    assert decisions >= flown.steps
    assert f"decisions: {decisions}, matched: {decisions}" in out
    assert status == 0


def test_batched_model_scores_give_the_daemons_one_at_a_time_decisions(model_flight):
    recorded = load_recorded_mission(model_flight.log)
    scenario = recorded_scenario(recorded)
    policy = recorded_policy(recorded, scenario).policy
    context = DecisionContext(scenario, recorded.start.geofence_margin_m)
    batched = replay_decisions(recorded, context, policy)
    one_by_one = redecide(recorded, context, policy, set(range(len(batched))))
    assert [one_by_one[i].ranking for i in range(len(batched))] == [d.ranking for d in batched]
    assert [one_by_one[i].state_sha256 for i in range(len(batched))] == [
        d.state_sha256 for d in batched
    ]


def tampered(flight, tmp_path, change):
    events = read_events(flight.log)
    change(events)
    return write_events(tmp_path / "tampered.jsonl", events)


def test_a_tampered_ranking_exits_1_and_shows_the_diverging_step(greedy_flight, tmp_path, capsys):
    def swap_first_two(events):
        decision = [e for e in events if e["event"] == "decision"][3]
        decision["ranking"][:2] = decision["ranking"][1::-1]

    log = tampered(greedy_flight, tmp_path, swap_first_two)
    status, out, _ = run(capsys, log, "--verify")
    decisions = len([e for e in read_events(log) if e["event"] == "decision"])
    assert status == 1
    assert f"decisions: {decisions}, matched: {decisions - 1}" in out
    assert "first divergence: decision 4 of" in out and "differs in ranking" in out
    marked = [line for line in out.splitlines() if line.startswith("* ")]
    assert [line.split()[1] for line in marked] == ["rank", "1", "2"]


def test_an_upload_of_an_action_the_ranking_did_not_offer_first_diverges(
    greedy_flight, tmp_path, capsys
):
    def upload_the_second_candidate(events):
        decision_index = [i for i, e in enumerate(events) if e["event"] == "decision"][2]
        decision = events[decision_index]
        upload = next(e for e in events[decision_index:] if e["event"] == "upload")
        upload["action"] = decision["candidates"][1]

    status, out, _ = run(
        capsys, tampered(greedy_flight, tmp_path, upload_the_second_candidate), "--verify"
    )
    assert status == 1
    assert "first divergence: decision 3 of" in out and "differs in uploads" in out


def test_a_tampered_visit_shows_in_the_states_that_follow(greedy_flight, tmp_path, capsys):
    def move_the_start(events):
        visit = next(e for e in events if e["event"] == "visit")
        visit["cell"][1] += 1  # a visitable neighbour on this lake's middle

    status, out, _ = run(capsys, tampered(greedy_flight, tmp_path, move_the_start), "--verify")
    assert status == 1
    assert "first divergence: decision 1 of" in out and "state_sha256" in out


def test_a_divergence_names_the_line_of_its_decision_counting_blank_lines(
    greedy_flight, tmp_path, capsys
):
    events = read_events(greedy_flight.log)
    index = [i for i, e in enumerate(events) if e["event"] == "decision"][3]
    events[index]["ranking"][:2] = events[index]["ranking"][1::-1]
    lines = [json.dumps(e) for e in events]
    lines[1:1] = ["", "   "]  # blank lines count as lines of the file
    log = tmp_path / "blank.jsonl"
    log.write_text("\n".join(lines) + "\n")
    status, out, _ = run(capsys, log, "--verify")
    assert status == 1
    assert "first divergence: decision 4 of" in out and f"(line {index + 3} of {log})" in out


def test_a_torn_last_line_is_reported_and_skipped(greedy_flight, tmp_path, capsys):
    log = tmp_path / "torn.jsonl"
    log.write_bytes(greedy_flight.log.read_bytes() + b'{"v":1,"seq":9999,"event":"fi')
    status, out, err = run(capsys, log, "--verify")
    decisions = len([e for e in read_events(greedy_flight.log) if e["event"] == "decision"])
    assert status == 0
    assert f"decisions: {decisions}, matched: {decisions}" in out
    lines = read_events(greedy_flight.log)
    assert f"line {len(lines) + 1}: torn event skipped" in err and str(log) in err


def _garbage_in_the_middle(lines):
    lines[2] = "{this is not json}"  # a torn line would not end in a brace
    return 3


def _no_start_event(lines):
    del lines[0]
    return None


def _newer_schema(lines):
    lines[4] = lines[4].replace('"v": 1', '"v": 99')
    return 5


def _a_ranking_that_is_not_the_eight_actions(lines):
    index = next(i for i, line in enumerate(lines) if '"decision"' in line)
    event = json.loads(lines[index])
    event["ranking"] = [0] * 8
    lines[index] = json.dumps(event)
    return index + 1


def _another_grid(lines):
    event = json.loads(lines[0])
    event["scenario_hash"] = "0" * 64
    lines[0] = json.dumps(event)
    return None


@pytest.mark.parametrize(
    ("damage", "expected"),
    [
        (_garbage_in_the_middle, "not a mission-log event"),
        (_no_start_event, "start event"),
        (_newer_schema, "schema version 99"),
        (_a_ranking_that_is_not_the_eight_actions, "decision.ranking"),
        (_another_grid, "start.scenario_hash"),
    ],
)
def test_a_bad_log_exits_2_with_one_line_naming_the_file_and_line(
    damage, expected, greedy_flight, tmp_path, capsys
):
    lines = [json.dumps(e) for e in read_events(greedy_flight.log)]
    line = damage(lines)
    log = tmp_path / "bad.jsonl"
    log.write_text("\n".join(lines) + "\n")
    status, _, err = run(capsys, log, "--verify")
    assert status == EXIT_BAD_INPUT
    assert err.count("\n") == 1 and str(log) in err and expected in err
    if line is not None:
        assert f"line {line}" in err


def test_a_missing_log_exits_2(tmp_path, capsys):
    status, _, err = run(capsys, tmp_path / "nowhere.jsonl", "--verify")
    assert status == EXIT_BAD_INPUT and "nowhere.jsonl" in err


def test_a_model_not_found_by_its_card_hash_exits_2_and_names_models_dir(
    model_flight, tmp_path, capsys
):
    def another_card(events):
        events[0]["model_card_sha256"] = "ab" * 32

    status, _, err = run(capsys, tampered(model_flight, tmp_path, another_card), "--verify")
    assert status == EXIT_BAD_INPUT
    assert "abababababab" in err and "--models-dir" in err


def test_a_moved_model_is_found_by_its_card_hash_in_models_dir(model_flight, tmp_path, capsys):
    events = read_events(model_flight.log)
    model = events[0]["config"]["policy"]
    recorded = load_recorded_mission(model_flight.log)
    if card_sha256(recorded_policy(recorded, recorded_scenario(recorded)).policy) is None:
        pytest.skip("the model loader does not report card hashes yet")
    elsewhere = tmp_path / "moved"
    elsewhere.mkdir()
    (elsewhere / "renamed.pt").write_bytes(Path(model).read_bytes())
    events[0]["config"]["policy"] = str(tmp_path / "gone.pt")
    log = write_events(tmp_path / "moved.jsonl", events)
    status, out, _ = run(capsys, log, "--verify", "--models-dir", elsewhere)
    assert status == 0 and "matched" in out


def test_a_model_recorded_without_a_card_hash_is_found_by_its_name_in_models_dir(
    model_flight, tmp_path, capsys
):
    events = read_events(model_flight.log)
    model = Path(events[0]["config"]["policy"])
    if events[0]["model_card_sha256"] is not None:
        pytest.skip("the daemon records card hashes: models are found by them")
    events[0]["config"]["policy"] = f"elsewhere/{model.name}"  # a relative path, from elsewhere
    log = write_events(tmp_path / "relative.jsonl", events)
    status, out, err = run(capsys, log, "--verify", "--models-dir", model.parent)
    assert status == 0 and "matched" in out
    assert "no model card hash" in err and str(model) in err


async def test_verify_matches_a_flight_with_rejections_fallbacks_and_repeated_decisions(
    tmp_path, capsys
):
    from asv_agent.sim.faults import FaultConfig
    from tests.mission.harness import flying

    faults = FaultConfig(rejection_probability=0.95, seed=5)
    async with flying(tmp_path, steps=3, policy="greedy", faults=faults) as flight:
        await flight.result()
    log = next((flight.data_dir / "missions").glob("*.jsonl"))
    events = read_events(log)
    steps = [e["step"] for e in events if e["event"] == "decision"]
    assert any(e["event"] == "fallback" for e in events)
    assert len(steps) > len(set(steps))  # every candidate rejected at least once: asked again
    status, out, _ = run(capsys, log, "--verify")
    assert f"decisions: {len(steps)}, matched: {len(steps)}" in out and status == 0
