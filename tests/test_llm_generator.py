"""The LLM generator against a scripted stub of an OpenAI-compatible server on loopback.

The stub is a tiny ``http.server`` on 127.0.0.1 with an ephemeral port, implementing
``POST /v1/chat/completions``. Each request takes the next step of a script (a reply, an HTTP
error, a delay); a request after the script is exhausted gets HTTP 500, so every request loop is
bounded by the generator's own limits. Nothing here reaches beyond loopback.
"""

from __future__ import annotations

import itertools
import json
import sys
import threading
import time
from collections.abc import Callable, Iterator
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any

import numpy as np
import pytest

from gat_sim.errors import PlanningError
from gat_sim.tasks import Op, Subtask, sequence_to_json
from planners.generators.llm import (
    CacheMode,
    LLMCacheMissError,
    LLMConfig,
    LLMConfigError,
    LLMDependencyError,
    LLMGenerator,
    LLMReplyError,
    LLMRequestError,
    LLMUnavailableError,
)
from planners.generators.llm_prompt import RULES, PromptFeedback, PromptScene, SceneTarget

Step = dict[str, Any] | Callable[[dict[str, Any]], dict[str, Any]]

SCENE = PromptScene(
    start_xy_m=(0.0, 0.0),
    targets=(
        SceneTarget(
            "chair_03", (1.0, 2.0), (("chair_03/back", 12.5), ("chair_03/seat", 8.0)), kind="chair"
        ),
        SceneTarget("table_01", (4.0, 0.5), (("table_01/top", 20.0),), known=False, kind="table"),
    ),
    distances_m=np.array([[0.0, 2.4, 4.1], [2.4, 0.0, 3.5], [4.1, 3.5, 0.0]]),
)
GOOD = [
    Subtask(Op.NAVIGATE, target="chair_03"),
    Subtask(Op.UVC_ON),
    Subtask(Op.DISINFECT, target="chair_03/back", dwell_s=12.5),
    Subtask(Op.DISINFECT, target="chair_03/seat", dwell_s=8.0),
    Subtask(Op.UVC_OFF),
    Subtask(Op.NAVIGATE, target="table_01"),
    Subtask(Op.PERCEIVE, target="table_01"),
    Subtask(Op.UVC_ON),
    Subtask(Op.DISINFECT, target="table_01/top", dwell_s=20.0),
    Subtask(Op.UVC_OFF),
]
GOOD_TEXT = json.dumps({"sequence": sequence_to_json(GOOD)})


def reply(content: str, delay_s: float = 0.0) -> dict[str, Any]:
    return {"status": 200, "content": content, "delay_s": delay_s}


def error(status: int, message: str) -> dict[str, Any]:
    return {"status": status, "error": message}


class StubServer:
    """Scripted OpenAI-compatible chat server; records every request body it receives."""

    def __init__(self, script: list[Step]) -> None:
        self.script = list(script)
        self.requests: list[dict[str, Any]] = []
        self._lock = threading.Lock()
        stub = self

        class Handler(BaseHTTPRequestHandler):
            def log_message(self, *args: object) -> None:  # keep pytest output clean
                pass

            def do_POST(self) -> None:
                body = json.loads(self.rfile.read(int(self.headers.get("Content-Length", 0))))
                with stub._lock:
                    stub.requests.append(body)
                    step = stub.script.pop(0) if stub.script else error(500, "script exhausted")
                if callable(step):
                    step = step(body)
                time.sleep(step.get("delay_s", 0.0))
                if self.path != "/v1/chat/completions":
                    step = error(404, f"no route {self.path}")
                if step["status"] == 200:
                    payload = {
                        "id": "chatcmpl-stub",
                        "object": "chat.completion",
                        "created": 0,
                        "model": body["model"],
                        "choices": [
                            {
                                "index": 0,
                                "message": {"role": "assistant", "content": step["content"]},
                                "finish_reason": "stop",
                            }
                        ],
                        "usage": {"prompt_tokens": 10, "completion_tokens": 5, "total_tokens": 15},
                    }
                else:
                    payload = {"error": {"message": step["error"], "type": "invalid_request_error"}}
                data = json.dumps(payload).encode()
                try:
                    self.send_response(step["status"])
                    self.send_header("Content-Type", "application/json")
                    self.send_header("Content-Length", str(len(data)))
                    self.end_headers()
                    self.wfile.write(data)
                except (BrokenPipeError, ConnectionResetError):
                    pass  # the client timed out and hung up: that is the point of the delay

        self.httpd = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.httpd.daemon_threads = True
        self.httpd.block_on_close = False
        self.thread = threading.Thread(
            target=self.httpd.serve_forever, kwargs={"poll_interval": 0.02}, daemon=True
        )
        self.thread.start()

    @property
    def base_url(self) -> str:
        return f"http://127.0.0.1:{self.httpd.server_address[1]}/v1"

    def stop(self) -> None:
        self.httpd.shutdown()
        self.httpd.server_close()


@pytest.fixture(autouse=True)
def _no_proxies(monkeypatch):
    """Loopback only: a proxy set in the environment must not carry the stub's traffic elsewhere."""
    for name in (
        "HTTP_PROXY",
        "HTTPS_PROXY",
        "ALL_PROXY",
        "http_proxy",
        "https_proxy",
        "all_proxy",
    ):
        monkeypatch.delenv(name, raising=False)
    monkeypatch.setenv("NO_PROXY", "127.0.0.1,localhost")


@pytest.fixture
def stub() -> Iterator[Callable[[list[Step]], StubServer]]:
    servers: list[StubServer] = []

    def start(script: list[Step]) -> StubServer:
        servers.append(StubServer(script))
        return servers[-1]

    yield start
    for s in servers:
        s.stop()


def generator(server: StubServer | None, **overrides: Any) -> LLMGenerator:
    values: dict[str, Any] = {
        "model": "stub-model",
        "base_url": None if server is None else server.base_url,
        "timeout_s": 2.0,
        "max_retries": 2,
        "backoff_initial_s": 0.01,
        "backoff_max_s": 0.02,
        "temperature": 0.0,
    }
    values.update(overrides)
    return LLMGenerator(LLMConfig(**values))


def test_a_valid_reply_becomes_the_proposed_sequence(stub):
    server = stub([reply(GOOD_TEXT)])
    proposal = generator(server).plan(SCENE, rng=np.random.default_rng(0))
    assert list(proposal.sequence) == GOOD
    assert proposal.calls == 1 and proposal.reprompts == 0 and proposal.cache_hits == 0
    assert proposal.response_format == "json_schema"
    assert 0.0 < proposal.latency_s <= proposal.wall_s
    (request,) = server.requests
    assert request["model"] == "stub-model"
    assert request["response_format"]["type"] == "json_schema"
    assert request["response_format"]["json_schema"]["strict"] is True
    assert isinstance(request["seed"], int)
    assert [m["role"] for m in request["messages"]] == ["system", "user"]
    assert "lamp_off_while_navigating" in request["messages"][0]["content"]
    assert (
        "table_01 | table | (4.00,0.50) | unknown | table_01/top 20.0"
        in request["messages"][1]["content"]
    )


def test_the_prompt_carries_the_feedback_and_the_best_sequence(stub):
    server = stub([reply(GOOD_TEXT)])
    feedback = PromptFeedback(
        iteration=3,
        proposal_length_m=12.0,
        violations={"lamp_off_at_end": 1, "each_surface_once": 0},
        violation_notes=("position 9: lamp still on at the end",),
    )
    generator(server).plan(SCENE, feedback=feedback, best_sequence=GOOD[:5], best_length_m=4.8)
    user = server.requests[0]["messages"][1]["content"]
    assert "iteration 3" in user and "L_nn = 12.00 m" in user and "L_c = 4.80 m" in user
    assert "lamp_off_at_end x1" in user and "each_surface_once" not in user
    assert "position 9: lamp still on at the end" in user
    assert (
        "NAVIGATE chair_03; UVC_ON; DISINFECT chair_03/back 12.5; DISINFECT chair_03/seat 8; UVC_OFF"
        in user
    )


def test_malformed_json_is_answered_with_the_error_and_the_next_valid_reply_is_taken(stub):
    server = stub(
        [reply('{"sequence": [{"op": "NAVIGATE", "target": "chair_03"'), reply(GOOD_TEXT)]
    )
    proposal = generator(server).plan(SCENE)
    assert list(proposal.sequence) == GOOD
    assert proposal.reprompts == 1 and proposal.calls == 2
    second = server.requests[1]["messages"]
    assert [m["role"] for m in second] == ["system", "user", "assistant", "user"]
    assert second[2]["content"].startswith('{"sequence": [{"op": "NAVIGATE"')
    assert "not valid JSON" in second[3]["content"]


def test_unknown_targets_are_reported_by_name_in_the_re_prompt(stub):
    bad = GOOD_TEXT.replace('"chair_03"', '"chiar_03"').replace("table_01/top", "sofa_9/seat")
    server = stub([reply(bad), reply(GOOD_TEXT)])
    proposal = generator(server).plan(SCENE)
    assert list(proposal.sequence) == GOOD and proposal.unknown_targets == ()
    told = server.requests[1]["messages"][3]["content"]
    assert "unknown targets: chiar_03, sofa_9/seat" in told
    assert "chiar_03 -> chair_03?" in told


def test_unknown_targets_left_after_the_last_re_prompt_are_passed_on_to_the_logic_level(stub):
    bad = GOOD_TEXT.replace("table_01/top", "sofa_9/seat")
    server = stub([reply(bad)])
    proposal = generator(server, max_reprompts=0).plan(SCENE)
    assert proposal.unknown_targets == ("sofa_9/seat",)
    assert proposal.sequence[8] == Subtask(Op.DISINFECT, target="sofa_9/seat", dwell_s=20.0)


def test_replies_that_stay_malformed_raise_a_typed_error_carrying_every_raw_reply(stub):
    server = stub(
        [reply("I think you should go to the chair."), reply('{"sequence": [{"op": "FLY"}]}')]
    )
    with pytest.raises(LLMReplyError) as info:
        generator(server, max_reprompts=1).plan(SCENE)
    assert isinstance(info.value, PlanningError)
    assert info.value.raw_replies == (
        "I think you should go to the chair.",
        '{"sequence": [{"op": "FLY"}]}',
    )
    assert info.value.raw_reply == '{"sequence": [{"op": "FLY"}]}'
    assert "not valid JSON" in info.value.errors[0] and "FLY" in info.value.errors[1]
    assert len(server.requests) == 2


def refuse_json_schema(body: dict[str, Any]) -> dict[str, Any]:
    if body.get("response_format", {}).get("type") == "json_schema":
        return error(400, "response_format type 'json_schema' is not supported")
    return reply(GOOD_TEXT)


def test_a_server_that_refuses_json_schema_gets_json_object_from_then_on(stub):
    server = stub([refuse_json_schema, refuse_json_schema, refuse_json_schema])
    gen = generator(server)
    first = gen.plan(SCENE)
    assert list(first.sequence) == GOOD and first.response_format == "json_object"
    assert [r["response_format"]["type"] for r in server.requests] == ["json_schema", "json_object"]
    second = gen.plan(SCENE)
    assert second.calls == 1 and second.response_format == "json_object"
    assert len(server.requests) == 3


def test_a_server_that_refuses_every_format_raises_a_request_error(stub):
    server = stub([error(400, "no response_format here"), error(400, "nor that")])
    with pytest.raises(LLMRequestError, match="json_schema: HTTP 400"):
        generator(server).plan(SCENE)
    assert len(server.requests) == 2


def test_a_timeout_is_retried_and_the_retry_answers(stub):
    server = stub([reply(GOOD_TEXT, delay_s=0.6), reply(GOOD_TEXT)])
    proposal = generator(server, timeout_s=0.2).plan(SCENE)
    assert list(proposal.sequence) == GOOD
    assert len(server.requests) == 2 and proposal.calls == 1
    assert proposal.latency_s < 0.2 <= proposal.wall_s  # the timed-out attempt is not latency


def test_all_retries_failing_raises_a_typed_error_after_a_bounded_number_of_attempts(stub):
    server = stub([error(503, "overloaded")] * 10)
    with pytest.raises(LLMUnavailableError) as info:
        generator(server, max_retries=2).plan(SCENE)
    assert info.value.attempts == 3 and "HTTP 503" in info.value.last_error
    assert len(server.requests) == 3


def test_a_client_error_is_not_retried(stub):
    server = stub([error(401, "bad key")] * 3)
    with pytest.raises(LLMRequestError, match="HTTP 401"):
        generator(server, response_formats=("text",)).plan(SCENE)
    assert len(server.requests) == 1


def test_a_recorded_run_replays_with_the_server_stopped(stub, tmp_path):
    server = stub([refuse_json_schema, reply("not json"), reply(GOOD_TEXT), reply(GOOD_TEXT)])
    recorder = generator(server, mode="record", cache_dir=tmp_path)
    recorded = [recorder.plan(SCENE, rng=np.random.default_rng(7)) for _ in range(2)]
    server.stop()
    assert len(list(tmp_path.glob("*.json"))) == 4  # refusal, bad reply, good reply; second call

    replayer = generator(None, mode=CacheMode.REPLAY, cache_dir=tmp_path)
    replayed = [replayer.plan(SCENE, rng=np.random.default_rng(7)) for _ in range(2)]
    for rec, rep in zip(recorded, replayed, strict=True):
        assert rep.sequence == rec.sequence
        assert rep.keys == rec.keys and rep.raw_replies == rec.raw_replies
        assert rep.latency_s == pytest.approx(rec.latency_s)
        assert rep.cache_hits == rep.calls
    assert replayed[0].reprompts == 1 and replayed[0].response_format == "json_object"


def test_identical_requests_are_recorded_as_distinct_entries(stub, tmp_path):
    other = GOOD_TEXT.replace('"chair_03/seat", "dwell_s": 8.0', '"chair_03/seat", "dwell_s": 9.0')
    server = stub([reply(GOOD_TEXT), reply(other)])
    recorder = generator(server, mode="record", cache_dir=tmp_path, send_seed=False)
    a, b = recorder.plan(SCENE), recorder.plan(SCENE)
    assert a.keys != b.keys and a.sequence != b.sequence
    replayer = generator(None, mode="replay", cache_dir=tmp_path, send_seed=False)
    assert [replayer.plan(SCENE).sequence for _ in range(2)] == [a.sequence, b.sequence]


def test_a_replay_cache_miss_names_the_key(tmp_path):
    gen = generator(None, mode="replay", cache_dir=tmp_path)
    with pytest.raises(LLMCacheMissError) as info:
        gen.plan(SCENE, rng=np.random.default_rng(1))
    assert len(info.value.key) == 64 and info.value.key in str(info.value)
    assert str(tmp_path) in str(info.value)


def test_learned_repairs_are_shown_as_corrections_in_the_next_prompt(stub):
    shuffled = [*GOOD[5:], *GOOD[:5]]
    server = stub([reply(json.dumps({"sequence": sequence_to_json(shuffled)})), reply(GOOD_TEXT)])
    gen = generator(server, max_examples=1)
    gen.plan(SCENE)
    gen.add_example(GOOD)
    gen.plan(SCENE)
    user = server.requests[1]["messages"][1]["content"]
    gen.add_example(GOOD)
    assert gen.examples == (
        (
            "NAVIGATE chair_03; UVC_ON; DISINFECT chair_03/back 12.5; "
            "DISINFECT chair_03/seat 8; UVC_OFF; NAVIGATE table_01; PERCEIVE table_01; "
            "UVC_ON; DISINFECT table_01/top 20; UVC_OFF",
        )
        * 2,
    )
    assert "you proposed: NAVIGATE table_01; PERCEIVE table_01" in user
    assert "repaired to: NAVIGATE chair_03; UVC_ON" in user
    assert len(gen.examples) == 1


def test_a_missing_openai_package_says_how_to_install_it(monkeypatch):
    monkeypatch.setitem(sys.modules, "openai", None)
    with pytest.raises(LLMDependencyError, match=r"pip install 'gat-sim\[llm\]'"):
        generator(None, base_url="http://127.0.0.1:9/v1")


def test_replay_needs_no_openai_package(monkeypatch, tmp_path):
    monkeypatch.setitem(sys.modules, "openai", None)
    assert generator(None, mode="replay", cache_dir=tmp_path).config.mode is CacheMode.REPLAY


def test_config_reads_gat_sim_variables_before_openai_ones_and_overrides_win(tmp_path):
    env = {
        "GAT_SIM_LLM_MODEL": "local-model",
        "OPENAI_MODEL": "gpt-4o",
        "OPENAI_BASE_URL": "http://127.0.0.1:8080/v1",
        "OPENAI_API_KEY": "sk-secret",
        "GAT_SIM_LLM_TIMEOUT_S": "5",
        "GAT_SIM_LLM_MODE": "replay",
        "GAT_SIM_LLM_CACHE_DIR": str(tmp_path),
    }
    config = LLMConfig.from_env(env, temperature=0.1, max_retries=None)
    assert config.model == "local-model" and config.base_url == "http://127.0.0.1:8080/v1"
    assert config.api_key == "sk-secret" and "sk-secret" not in repr(config)
    assert config.timeout_s == 5.0 and config.temperature == 0.1 and config.max_retries == 3
    assert config.mode is CacheMode.REPLAY and config.cache_dir == tmp_path


def test_config_from_the_environment_can_name_a_local_models_weights(tmp_path):
    # A replay from the environment must build the keys its recording built, and a local
    # recording's keys hold the weights' hash.
    sha = "ab" * 32
    env = {
        "GAT_SIM_LLM_MODEL": "m",
        "GAT_SIM_LLM_MODE": "replay",
        "GAT_SIM_LLM_CACHE_DIR": str(tmp_path),
        "GAT_SIM_LLM_WEIGHTS_SHA256": sha,
    }
    assert LLMConfig.from_env(env).weights_sha256 == sha
    with pytest.raises(LLMConfigError, match="64 lowercase hex"):
        LLMConfig.from_env({**env, "GAT_SIM_LLM_WEIGHTS_SHA256": "XYZ"})


@pytest.mark.parametrize(
    ("env", "overrides", "message"),
    [
        ({}, {}, "set GAT_SIM_LLM_MODEL"),
        ({"GAT_SIM_LLM_MODEL": "m", "GAT_SIM_LLM_MODE": "tape"}, {}, "valid: live, record, replay"),
        ({"GAT_SIM_LLM_MODEL": "m", "GAT_SIM_LLM_MODE": "record"}, {}, "needs cache_dir"),
        ({"GAT_SIM_LLM_MODEL": "m", "GAT_SIM_LLM_TIMEOUT_S": "soon"}, {}, "'soon' is not a number"),
        ({"GAT_SIM_LLM_MODEL": "m"}, {}, "no base_url and no api_key"),
        (
            {"GAT_SIM_LLM_MODEL": "m"},
            {"base_url": "http://127.0.0.1:1/v1", "temperature": 3.0},
            "in [0, 2]",
        ),
        (
            {"GAT_SIM_LLM_MODEL": "m"},
            {"response_formats": ("xml",)},
            "json_schema, json_object, text",
        ),
        ({"GAT_SIM_LLM_MODEL": "m"}, {"retries": 2}, "unknown LLMConfig fields ['retries']"),
    ],
)
def test_bad_configuration_is_refused_with_the_valid_values(env, overrides, message):
    with pytest.raises(PlanningError) as info:
        LLMConfig.from_env(env, **overrides)
    assert message in str(info.value)


# --------------------------------------------------------------------------- the GAT protocol


def problem_of_scene():
    from planners.problem import PlanningProblem, SurfaceTask, TargetObject

    targets = (
        TargetObject(
            "chair_03",
            (1.0, 2.0, 0.0),
            (SurfaceTask("chair_03/back", 12.5), SurfaceTask("chair_03/seat", 8.0)),
        ),
        TargetObject(
            "table_01", (4.0, 0.5, 0.0), (SurfaceTask("table_01/top", 20.0),), known=False
        ),
    )
    return PlanningProblem.euclidean(targets)


def test_the_generator_implements_the_gat_protocol_on_a_planning_problem(stub):
    from planners.generators.base import Feedback, Generator
    from planners.logic import verify

    problem = problem_of_scene()
    server = stub([reply(GOOD_TEXT.replace('"table_01/top"', '"table_01/legs"'))])
    gen = generator(server, max_reprompts=0)
    assert isinstance(gen, Generator)
    feedback = Feedback(iteration=0, best_sequence=tuple(GOOD[5:] + GOOD[:5]), best_length_m=9.9)
    proposal = gen.propose(problem, feedback, np.random.default_rng(0))
    assert proposal[8] == Subtask(Op.DISINFECT, target="table_01/legs", dwell_s=20.0)
    assert gen.last_proposal.unknown_targets == ("table_01/legs",)
    # The unknown surface is the logic level's to count, by the rule name the prompt uses.
    assert {v.rule for v in verify(proposal, problem)} >= {"known_target"}
    user = server.requests[0]["messages"][1]["content"]
    assert "table_01 | (4.00,0.50) | unknown | table_01/top 20.0" in user
    assert "Distance matrix G [m], rows and columns: start chair_03 table_01" in user
    assert "L_c = 9.90 m" in user and "S_c" in user and "Feedback" not in user


def test_feedback_of_the_loop_is_shown_by_rule_with_positions(stub):
    from planners.generators.base import Feedback
    from planners.logic import verify

    problem = problem_of_scene()
    bad = [s for s in GOOD if s.op is not Op.UVC_OFF]  # lamp left on while driving and at the end
    violations = tuple(verify(bad, problem))
    server = stub([reply(GOOD_TEXT)])
    fb = Feedback(
        iteration=2,
        best_sequence=tuple(GOOD),
        best_length_m=7.7,
        last_sequence=tuple(bad),
        last_length_m=8.1,
        last_violations=violations,
        gradients={"logic": float(len(violations)), "temporal": 30.0},
        dropped={"rack_02": "time budget"},
    )
    generator(server).propose(problem, fb, np.random.default_rng(0))
    user = server.requests[0]["messages"][1]["content"]
    assert "lamp_off_while_navigating x1" in user and "lamp_off_at_end x1" in user
    assert (
        "  - lamp_off_while_navigating: position 4: NAVIGATE to 'table_01' with the lamp on" in user
    )
    assert "over the time budget by 30 s" in user and "rack_02 (time budget)" in user


def test_learn_keeps_the_repair_in_context_and_reports_no_loss(stub):
    from planners.generators.base import Feedback

    problem = problem_of_scene()
    shuffled = [*GOOD[5:], *GOOD[:5]]
    server = stub([reply(json.dumps({"sequence": sequence_to_json(shuffled)})), reply(GOOD_TEXT)])
    gen = generator(server)
    rng = np.random.default_rng(0)
    gen.propose(problem, Feedback(), rng)
    assert gen.learn(problem, GOOD) is None
    assert gen.learn(problem, GOOD[:5]) is None  # the same proposal repaired again: replaces
    assert gen.examples == (
        (
            "NAVIGATE table_01; PERCEIVE table_01; UVC_ON; DISINFECT table_01/top 20; UVC_OFF; "
            "NAVIGATE chair_03; UVC_ON; DISINFECT chair_03/back 12.5; DISINFECT chair_03/seat 8; UVC_OFF",
            "NAVIGATE chair_03; UVC_ON; DISINFECT chair_03/back 12.5; DISINFECT chair_03/seat 8; UVC_OFF",
        ),
    )
    gen.propose(problem, Feedback(iteration=1), rng)
    assert (
        "repaired to: NAVIGATE chair_03; UVC_ON; DISINFECT chair_03/back 12.5"
        in (server.requests[1]["messages"][1]["content"])
    )


def test_the_prompt_rules_are_the_logic_levels_rules():
    from gat_sim.rules import PLAN_RULES

    assert set(RULES) == {r.value for r in PLAN_RULES}


class ExactSolver:
    """Brute-force spatial level for tiny problems, so this test does not depend on planners.spatial."""

    @staticmethod
    def _length(dist, order, closed):
        nodes = [*order, order[0]] if closed else list(order)
        return sum(dist[a, b] for a, b in itertools.pairwise(nodes))

    def christofides(self, dist, *, closed):
        return list(range(len(dist)))

    def local_search(self, dist, order, *, closed, seed):
        tails = itertools.permutations(range(1, len(dist)))
        return min(([0, *t] for t in tails), key=lambda o: self._length(dist, o, closed))


def test_the_gat_loop_runs_on_the_llm_generator_and_reaches_zero_logic_violations(stub):
    from planners.gat import GATConfig, run_gat

    problem = problem_of_scene()
    bad = [s for s in GOOD if s.op is not Op.UVC_OFF]
    server = stub([reply(json.dumps({"sequence": sequence_to_json(bad)}))] + [reply(GOOD_TEXT)] * 5)
    result = run_gat(problem, generator(server), GATConfig(k_max=3, seed=0), solver=ExactSolver())
    assert result.history[0].violations["logic"] > 0
    assert result.history[-1].violations["logic"] == 0
    assert len(server.requests) == len(result.history) <= 4


def test_a_reply_over_the_size_limit_is_cut_stored_cut_and_never_echoed_whole(stub, tmp_path):
    from planners.generators.llm_config import ECHO_REPLY_CHARS, LLMReplyTooLargeError

    huge = '{"sequence": [' + '{"op": "UVC_ON"}, ' * 20_000 + "]}"  # about 360 k characters
    server = stub([reply(huge), reply(huge)])
    gen = generator(
        server, max_reprompts=1, mode="record", cache_dir=tmp_path, max_reply_chars=10_000
    )
    with pytest.raises(LLMReplyTooLargeError) as info:
        gen.plan(SCENE)
    assert info.value.reply_chars == len(huge) and info.value.limit_chars == 10_000
    assert f"{len(huge)} characters, over the limit of 10000" in info.value.errors[0]
    # The re-prompt quotes the cut reply's head only, not the whole reply.
    second = server.requests[1]["messages"]
    assert second[2]["role"] == "assistant"
    assert len(second[2]["content"]) < ECHO_REPLY_CHARS + 100
    assert len(json.dumps(server.requests[1])) < len(json.dumps(server.requests[0])) + 3_000
    entries = [json.loads(p.read_text()) for p in tmp_path.glob("*.json")]
    assert len(entries) == 2
    assert all(len(e["content"]) == 10_000 and e["reply_chars"] == len(huge) for e in entries)


def test_a_short_reply_after_a_cut_one_is_accepted(stub):
    from planners.generators.llm_config import MAX_REPLY_CHARS

    server = stub([reply("x" * (MAX_REPLY_CHARS + 1)), reply(GOOD_TEXT)])
    proposal = generator(server, max_reprompts=1).plan(SCENE)
    assert list(proposal.sequence) == GOOD and proposal.reprompts == 1
    assert len(proposal.raw_replies[0]) == MAX_REPLY_CHARS  # the documented default


def test_the_gat_loop_re_prompts_a_reply_the_decoder_refuses_and_one_with_an_over_long_dwell(stub):
    from planners.gat import GATConfig, run_gat

    deep = "[" * 20_000 + "]" * 20_000  # RecursionError inside json.loads
    huge = GOOD_TEXT.replace("12.5", "1e308")  # planned as inf s before the bound
    server = stub([reply(deep), reply(huge), reply(GOOD_TEXT)])
    result = run_gat(
        problem_of_scene(), generator(server, max_reprompts=2), GATConfig(k_max=3, seed=0),
        solver=ExactSolver(),
    )  # fmt: skip
    told = [r["messages"][-1]["content"] for r in server.requests[1:]]
    assert "the reply is not valid JSON (arrays or objects nested too deeply)" in told[0]
    assert "subtask 2: dwell_s must be at most 86400 s, the longest time budget" in told[1]
    assert len(server.requests) == 3 and len(result.history) == 1
    assert result.history[0].violations["logic"] == 0
    assert [s.dwell_s for s in result.sequence if s.op is Op.DISINFECT] == [12.5, 8.0, 20.0]
    doc = json.dumps(result.to_json(), allow_nan=False)  # a finite plan: valid JSON
    assert json.loads(doc)["planned_time_s"] == result.time.total_s < 100.0
