"""The LLM generator of GAT: the NN of Algorithm 1 played by a chat model behind any
OpenAI-compatible endpoint.

Each call of :meth:`LLMGenerator.plan` (and of the generator protocol's ``propose``) is line 9 of
Algorithm 1 of the paper, ``S_nn <- NN(G, S_c, L_c)``: the model is given the rules of the domain,
the scene (targets, surfaces, approach positions, distances G, dwell times), the analytical
model's (AM) feedback on its last proposal and the current best sequence S_c with its length L_c,
and answers with a task sequence in the JSON form of :mod:`gat_sim.tasks`.

Expert knowledge transfer (the paper's fine-tuning of the NN on the AM's output) takes the
in-context form here: :meth:`LLMGenerator.learn` stores (the model's last proposal, the AM's
repaired sequence) as an example, and the next prompts show the last ``max_examples`` such
corrections. No weights change, so ``learn`` returns None (there is no training loss); the
transfer shows in the proposals getting closer to the repaired sequences.

Pipeline of one proposal:

1. Messages: system prompt (rules, output format), user prompt (scene, corrections, feedback,
   S_c, L_c), built by :mod:`planners.generators.llm_prompt`.
2. Structured output: ``response_format`` ``json_schema`` (strict); when the server rejects it (an
   HTTP 400/422 on a request with a response format), ``json_object``, then whatever further kinds
   ``LLMConfig.response_formats`` lists (``text``). The fallback is remembered for the generator's
   life and recorded in the cache, so a replay takes the same path.
3. Transport: the ``openai`` client with its own retries off; this module retries timeouts,
   connection errors, HTTP 429 and 5xx up to ``max_retries`` times with exponential backoff
   (``backoff_initial_s * 2**attempt``, capped at ``backoff_max_s``), then raises
   :class:`LLMUnavailableError`. Other HTTP errors raise :class:`LLMRequestError` at once.
4. Validation: pydantic, then :func:`gat_sim.tasks.sequence_from_json`, then every target must
   exist in the scene. A bad reply is answered with the error text and the model asked again, up
   to ``max_reprompts`` times; then :class:`LLMReplyError` (carrying every raw reply). Exception:
   when the last reply is well formed and only names unknown targets, the sequence is returned
   with ``LLMProposal.unknown_targets`` set, because "only existing targets" is a rule of the
   logic level, which counts and repairs it like any other violation (the LLM's logic errors are
   what Fig. 5 of the paper measures).
5. Cache (:mod:`planners.generators.llm_cache`): ``live`` never touches it; ``record`` serves
   entries it has and records the calls it makes (delete the folder to record afresh); ``replay``
   serves entries only, needs no server and no ``openai`` package, and raises
   :class:`LLMCacheMissError` naming the key on a miss.
6. Latency: every call's wall-clock time is measured and recorded; ``LLMProposal.latency_s`` is the
   sum over the calls that produced the proposal (on replay, the recorded times), which is what a
   run charges to the task clock (the paper reports 5 to 12 s of API latency per call with GPT-4).
   Backoff sleeps and failed attempts are in ``wall_s`` only.

Configuration (:class:`LLMConfig`), read when the generator is constructed, never at import:

=========================  ===========================  =============================================
field                      environment variable         fallback / default
=========================  ===========================  =============================================
``base_url``               ``GAT_SIM_LLM_BASE_URL``     ``OPENAI_BASE_URL``; else the client default
``model``                  ``GAT_SIM_LLM_MODEL``        ``OPENAI_MODEL``; required
``api_key``                ``GAT_SIM_LLM_API_KEY``      ``OPENAI_API_KEY``; a placeholder for local
                                                        servers that ignore it
``timeout_s``              ``GAT_SIM_LLM_TIMEOUT_S``    60 s per request
``max_retries``            ``GAT_SIM_LLM_MAX_RETRIES``  3
``temperature``            ``GAT_SIM_LLM_TEMPERATURE``  0.7
``cache_dir``              ``GAT_SIM_LLM_CACHE_DIR``    none (needed by record and replay)
``mode``                   ``GAT_SIM_LLM_MODE``         ``live`` (``record``, ``replay``)

``backend``                ``GAT_SIM_LLM_BACKEND``      ``openai`` (``llama_cpp``: a model in process)
=========================  ===========================  =============================================

A local model instead of a hosted one: ``backend="llama_cpp"`` runs a GGUF model in this process
(:mod:`planners.generators.llm_local`, SmolLM2-135M by default; its name and weights' SHA-256 go in
every request and record), or serve one over HTTP; ``docs/llm.md`` has both recipes.

Reply size: a reply longer than ``max_reply_chars`` (:data:`~planners.generators.llm_config.MAX_REPLY_CHARS`)
is cut to that length before it is stored, rejected, and quoted back in the re-prompt only up to
:data:`~planners.generators.llm_config.ECHO_REPLY_CHARS` characters; every rejected reply is quoted
no further than that. After the last re-prompt it raises :class:`LLMReplyTooLargeError`.
"""

from __future__ import annotations

import dataclasses
import logging
import time
from collections import Counter, deque
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from gat_sim.tasks import Subtask
from planners.generators.llm_cache import CacheEntry, LLMCache, request_key
from planners.generators.llm_config import (
    ECHO_REPLY_CHARS,
    INSTALL_HINT,
    PLACEHOLDER_KEY,
    CacheMode,
    LLMCacheMissError,
    LLMConfig,
    LLMConfigError,
    LLMDependencyError,
    LLMError,
    LLMReplyError,
    LLMReplyTooLargeError,
    LLMRequestError,
    LLMUnavailableError,
)
from planners.generators.llm_patrol import (
    order_of,
    parse_order_reply,
    patrol_response_format,
    patrol_system_prompt,
    patrol_user_prompt,
)
from planners.generators.llm_prompt import (
    PromptFeedback,
    PromptScene,
    ReplyError,
    compact_sequence,
    local_max_tokens,
    parse_reply,
    response_format,
    system_prompt,
    user_prompt,
)
from planners.generators.llm_scene import prompt_feedback, prompt_scene

__all__ = [
    "CacheMode",
    "LLMCacheMissError",
    "LLMConfig",
    "LLMDependencyError",
    "LLMError",
    "LLMGenerator",
    "LLMProposal",
    "LLMReplyError",
    "LLMReplyTooLargeError",
    "LLMRequestError",
    "LLMUnavailableError",
    "prompt_feedback",
    "prompt_scene",
]

if TYPE_CHECKING:  # the protocol's types; imported for annotations only
    from planners.generators.base import Feedback
    from planners.problem import PlanningProblem

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class LLMProposal:
    """One proposal with how it was obtained.

    Attributes:
        sequence: The proposed task sequence S_nn.
        latency_s: Sum of the measured (or, on replay, recorded) latencies of the calls that made
            it, in [s]: the planning time to charge to the task clock.
        wall_s: Wall-clock time spent in this proposal in [s] (retries and backoff included).
        calls: Calls that produced a reply or a format refusal (re-prompts included).
        reprompts: Re-prompts after invalid replies.
        cache_hits: Calls served from the cache.
        response_format: The structured-output kind the server accepted.
        unknown_targets: Targets the last reply named that the scene lacks (left for the logic
            level to repair), empty when all exist.
        raw_replies: Raw reply texts, oldest first.
        keys: Cache keys of the calls, oldest first.
    """

    sequence: tuple[Subtask, ...]
    latency_s: float
    wall_s: float
    calls: int
    reprompts: int
    cache_hits: int
    response_format: str
    unknown_targets: tuple[str, ...] = ()
    raw_replies: tuple[str, ...] = ()
    keys: tuple[str, ...] = ()


class _Transient(Exception):
    """A failure worth retrying (timeout, connection, HTTP 429, 5xx)."""


# --------------------------------------------------------------------------- generator


class LLMGenerator:
    """Task-sequence generator backed by a chat model on an OpenAI-compatible endpoint.

    Args:
        config: The configuration; None reads it from the environment now
            (:meth:`LLMConfig.from_env`).
        transport: For ``backend="llama_cpp"``, the in-process model to call (shared between
            generators keeps its prompt cache warm); None loads the default one when a call may
            be needed (live, record). Its weights' SHA-256 must be the config's when both are set.

    Raises:
        LLMDependencyError: pydantic (any mode), openai (openai backend; live, record) or
            llama_cpp (llama_cpp backend; live, record) is not installed.
        LLMConfigError: the configuration is invalid, or the transport's weights are not the
            config's.
    """

    name = "llm"

    def __init__(self, config: LLMConfig | None = None, *, transport: Any = None) -> None:
        self.config = LLMConfig.from_env() if config is None else config
        try:
            import pydantic  # noqa: F401 (checked now, used by the reply parser)
        except ImportError as err:
            raise LLMDependencyError(
                f"the LLM generator validates replies with pydantic: {INSTALL_HINT}"
            ) from err
        self._client: Any = None
        self._local: Any = None
        self._scene: PromptScene | None = None
        if self.config.backend == "llama_cpp":
            self._local = self._make_local(transport)
        elif self.config.mode is not CacheMode.REPLAY:
            self._client = self._make_client()
        self._cache = None if self.config.cache_dir is None else LLMCache(self.config.cache_dir)
        self._format_index = 0
        self._occurrences: Counter[str] = Counter()
        self._examples: deque[tuple[str, str]] = deque(maxlen=max(self.config.max_examples, 1))
        self._example_of: LLMProposal | None = None
        self.last_proposal: LLMProposal | None = None
        self.total_latency_s = 0.0
        #: Wall-clock time spent in proposals [s] (a replay's is near zero; its latency is not).
        self.total_wall_s = 0.0

    def __repr__(self) -> str:
        c = self.config
        return f"LLMGenerator(model={c.model!r}, base_url={c.base_url!r}, mode={c.mode.value!r})"

    # ----------------------------------------------------------------- public

    @property
    def examples(self) -> tuple[tuple[str, str], ...]:
        """The in-context corrections (proposal, repaired), compact notation, oldest first."""
        return tuple(self._examples) if self.config.max_examples else ()

    def plan(
        self,
        scene: PromptScene,
        *,
        feedback: PromptFeedback | None = None,
        best_sequence: Sequence[Subtask] | None = None,
        best_length_m: float | None = None,
        rng: np.random.Generator | None = None,
    ) -> LLMProposal:
        """Ask the model for a task sequence (line 9 of Algorithm 1).

        Args:
            scene: The scene.
            feedback: The AM's verdict on the previous proposal.
            best_sequence: S_c, the current best sequence.
            best_length_m: L_c in [m].
            rng: Source of the per-call seed (exactly one draw per call of ``plan``); None sends
                no seed.

        Returns:
            The proposal; also kept as :attr:`last_proposal`.

        Raises:
            LLMReplyError: the replies stayed malformed after ``max_reprompts`` re-prompts.
            LLMUnavailableError: every attempt of a call failed transiently.
            LLMRequestError: the server refused the request (4xx).
            LLMCacheMissError: replay mode and the call is not recorded.
        """
        t0 = time.perf_counter()
        seed = None if rng is None else int(rng.integers(0, 2**31 - 1))
        if not self.config.send_seed:
            seed = None
        self._scene = scene
        messages = self.messages(
            scene, feedback=feedback, best_sequence=best_sequence, best_length_m=best_length_m
        )
        limit = self.config.max_reply_chars
        longest = 0
        raw: list[str] = []
        errors: list[str] = []
        keys: list[str] = []
        latency = 0.0
        hits = 0
        calls = 0
        for attempt in range(self.config.max_reprompts + 1):
            entry, hit, n_calls, call_latency, call_keys = self._complete(messages, seed)
            calls += n_calls
            hits += hit
            latency += call_latency
            keys.extend(call_keys)
            raw.append(entry.content)
            cut = entry.reply_chars is not None and entry.reply_chars > len(entry.content)
            try:
                if cut:
                    longest = max(longest, entry.reply_chars or 0)
                    raise ReplyError(
                        f"the reply was {entry.reply_chars} characters, over the limit of {limit}; "
                        "it was cut and not read: answer with the JSON object only"
                    )
                sequence = self._parse(entry.content, scene)
                unknown: tuple[str, ...] = ()
            except ReplyError as err:
                if entry.finish_reason == "length":
                    err = ReplyError(
                        f"{err} (the reply was cut off at the token limit: write it more compactly)",
                        unknown_targets=err.unknown_targets,
                        sequence=err.sequence,
                    )
                errors.append(str(err))
                last = attempt == self.config.max_reprompts
                if last and err.sequence is not None:
                    sequence, unknown = err.sequence, err.unknown_targets
                elif last and cut:
                    raise LLMReplyTooLargeError(
                        f"the model's replies stayed over {limit} characters (longest "
                        f"{longest}) after {attempt} re-prompts",
                        raw_replies=raw,
                        errors=errors,
                        reply_chars=longest,
                        limit_chars=limit,
                    ) from None
                elif last:
                    raise LLMReplyError(
                        f"the model's reply stayed invalid after {attempt} re-prompts: {err}",
                        raw_replies=raw,
                        errors=errors,
                    ) from None
                else:
                    log.info("LLM reply rejected (%s); re-prompting", err)
                    messages = [
                        *messages,
                        {"role": "assistant", "content": _echo(entry.content)},
                        {
                            "role": "user",
                            "content": f"Your reply was not accepted: {err}. Reply again with the "
                            "complete corrected JSON object.",
                        },
                    ]
                    continue
            proposal = LLMProposal(
                sequence=tuple(sequence),
                latency_s=latency,
                wall_s=time.perf_counter() - t0,
                calls=calls,
                reprompts=attempt,
                cache_hits=hits,
                response_format=self.config.response_formats[self._format_index],
                unknown_targets=unknown,
                raw_replies=tuple(raw),
                keys=tuple(keys),
            )
            self.last_proposal = proposal
            self.total_latency_s += latency
            self.total_wall_s += proposal.wall_s
            return proposal
        raise LLMError("unreachable: the re-prompt loop returns or raises")  # pragma: no cover

    def propose(
        self, problem: PlanningProblem, feedback: Feedback, rng: np.random.Generator
    ) -> list[Subtask]:
        """A candidate sequence for ``problem`` (the :class:`planners.generators.base.Generator`
        protocol): :meth:`plan` on :func:`prompt_scene` and :func:`prompt_feedback`, with S_c and
        L_c from ``feedback``. The full record of the call is :attr:`last_proposal`.
        """
        proposal = self.plan(
            prompt_scene(problem),
            feedback=prompt_feedback(feedback),
            best_sequence=feedback.best_sequence or None,
            best_length_m=feedback.best_length_m,
            rng=rng,
        )
        return list(proposal.sequence)

    def learn(self, problem: PlanningProblem, target: list[Subtask]) -> None:
        """Expert knowledge transfer, in context: keep (last proposal, ``target``) as an example.

        The next prompts show it under "Corrections the analytical model made". A second call for
        the same proposal (the GAT loop calls again on a reduced problem after the temporal level
        dropped targets) replaces the first. Returns None: nothing is trained, so there is no loss.
        """
        del problem  # the example is self-contained (ids and order)
        self.add_example(target)
        return None

    def add_example(self, repaired: Sequence[Subtask]) -> None:
        """Store the AM's repair of the last proposal as an in-context example (knowledge transfer).

        Args:
            repaired: The AM's repaired (and optimised) sequence S_am.
        """
        if not self.config.max_examples:
            return
        last = self.last_proposal
        proposal = self._write(last.sequence) if last is not None else "(no proposal)"
        if last is not None and self._example_of is last and self._examples:
            self._examples.pop()  # a second repair of the same proposal replaces the first
        example = (proposal, self._write(repaired))
        if example in self._examples:
            self._examples.remove(example)  # shown once, as the most recent
        self._examples.append(example)
        self._example_of = last

    def messages(
        self,
        scene: PromptScene,
        *,
        feedback: PromptFeedback | None = None,
        best_sequence: Sequence[Subtask] | None = None,
        best_length_m: float | None = None,
    ) -> list[dict[str, str]]:
        """The system and user messages of one call (what :meth:`plan` sends first)."""
        if self._compact(scene):
            system = patrol_system_prompt(scene)
            user = patrol_user_prompt(
                scene,
                best_sequence=best_sequence,
                best_length_m=best_length_m,
                feedback=feedback,
                examples=self.examples,
                neighbours_k=self.config.neighbours_k,
            )
        else:
            system = system_prompt(scene)
            user = user_prompt(
                scene,
                best_sequence=best_sequence,
                best_length_m=best_length_m,
                feedback=feedback,
                examples=self.examples,
                matrix_max_nodes=self.config.matrix_max_nodes,
                neighbours_k=self.config.neighbours_k,
            )
        return [{"role": "system", "content": system}, {"role": "user", "content": user}]

    # ----------------------------------------------------------------- internals

    def _compact(self, scene: PromptScene) -> bool:
        return self.config.compact_patrol and scene.is_patrol and bool(scene.targets)

    def _parse(self, content: str, scene: PromptScene) -> list[Subtask]:
        if self._compact(scene):
            return parse_order_reply(content, scene)
        return parse_reply(content, scene)

    def _write(self, sequence: Sequence[Subtask]) -> str:
        scene = self._scene
        if scene is not None and self._compact(scene):
            return order_of(sequence, scene)
        return compact_sequence(sequence)

    def _make_local(self, transport: Any) -> Any:
        c = self.config
        if transport is None and c.mode is CacheMode.REPLAY:
            return None  # a replay calls nothing: no llama_cpp, no weights
        if transport is None:
            from planners.generators.llm_local import LocalLlama

            transport = LocalLlama()
        sha = getattr(transport, "weights_sha256", None)
        if c.weights_sha256 is not None and sha != c.weights_sha256:
            raise LLMConfigError(
                f"the local model's weights have sha256 {sha}, the config names {c.weights_sha256}"
            )
        if c.weights_sha256 is None and sha is not None:
            # Every request names the weights it was answered by, whether the caller said so or not.
            self.config = dataclasses.replace(c, weights_sha256=sha)
        return transport

    def _make_client(self) -> Any:
        try:
            import openai
        except ImportError as err:
            raise LLMDependencyError(
                f"the LLM generator needs the openai client: {INSTALL_HINT}"
            ) from err
        c = self.config
        return openai.OpenAI(
            base_url=c.base_url,
            api_key=c.api_key or PLACEHOLDER_KEY,
            timeout=c.timeout_s,
            max_retries=0,  # retried here, bounded and logged, so latency and attempts are known.
        )

    def _material(self, messages: list[dict[str, str]], seed: int | None) -> dict[str, Any]:
        kind = self.config.response_formats[self._format_index]
        scene = self._scene
        max_tokens = self.config.max_tokens
        if scene is not None and self._compact(scene):
            fmt = patrol_response_format(kind, scene)
        else:
            # A local model's schema and reply are bounded (response_format's docstring).
            local = self.config.backend == "llama_cpp" and scene is not None
            fmt = response_format(kind, scene if local else None)
            if local and max_tokens is None:
                assert scene is not None
                max_tokens = local_max_tokens(scene)
        material: dict[str, Any] = {
            "model": self.config.model,
            "messages": messages,
            "response_format": fmt,
            "temperature": self.config.temperature,
            "seed": seed,
            "max_tokens": max_tokens,
        }
        if self.config.weights_sha256 is not None:
            material["weights_sha256"] = self.config.weights_sha256
        return material

    def _complete(
        self, messages: list[dict[str, str]], seed: int | None
    ) -> tuple[CacheEntry, int, int, float, list[str]]:
        """One reply, falling back through the response formats; returns
        (entry, calls served from the cache, calls, summed latency [s], keys)."""
        hits, calls, latency = 0, 0, 0.0
        keys: list[str] = []
        refusals: list[str] = []
        while True:
            material = self._material(messages, seed)
            base = request_key(material)
            key = request_key({**material, "occurrence": self._occurrences[base]})
            keys.append(key)
            entry: CacheEntry | None = None
            hit = False
            if self._cache is not None and self.config.mode is not CacheMode.LIVE:
                entry = self._cache.get(key)
                hit = entry is not None
                if entry is None and self.config.mode is CacheMode.REPLAY:
                    raise LLMCacheMissError(key, self._cache.cache_dir)
            if entry is None:
                entry = self._request_with_retries(material, key)
                if self._cache is not None and self.config.mode is CacheMode.RECORD:
                    self._cache.put(entry)
            self._occurrences[base] += 1
            calls += 1
            hits += hit
            latency += entry.latency_s
            if entry.outcome == "reply":
                return entry, hits, calls, latency, keys
            kind = self.config.response_formats[self._format_index]
            refusals.append(f"{kind}: {entry.error}")
            if self._format_index + 1 >= len(self.config.response_formats):
                raise LLMRequestError(
                    "the server refused every response format tried ("
                    + "; ".join(refusals)
                    + f"); configured: {', '.join(self.config.response_formats)}"
                )
            self._format_index += 1
            log.warning(
                "server refused response_format %s (%s); falling back to %s",
                kind,
                entry.error,
                self.config.response_formats[self._format_index],
            )

    def _request_with_retries(self, material: dict[str, Any], key: str) -> CacheEntry:
        c = self.config
        attempts = c.max_retries + 1
        last = ""
        for attempt in range(attempts):
            try:
                return self._request(material, key)
            except _Transient as err:
                last = str(err)
                if attempt + 1 < attempts:
                    pause = min(c.backoff_max_s, c.backoff_initial_s * 2.0**attempt)
                    log.warning(
                        "LLM call failed (%s); retry %d/%d in %.2f s",
                        last,
                        attempt + 1,
                        c.max_retries,
                        pause,
                    )
                    time.sleep(pause)
        raise LLMUnavailableError(
            f"the LLM endpoint {c.base_url or '(openai default)'} failed {attempts} times; last: {last}",
            attempts=attempts,
            last_error=last,
        )

    def _request(self, material: dict[str, Any], key: str) -> CacheEntry:
        if self.config.backend == "llama_cpp":
            return self._request_local(material, key)
        import openai

        kwargs: dict[str, Any] = {
            "model": material["model"],
            "messages": material["messages"],
            "temperature": material["temperature"],
            "timeout": self.config.timeout_s,
        }
        if material["response_format"] is not None:
            kwargs["response_format"] = material["response_format"]
        if material["seed"] is not None:
            kwargs["seed"] = material["seed"]
        if material["max_tokens"] is not None:
            kwargs["max_tokens"] = material["max_tokens"]
        t0 = time.perf_counter()
        try:
            response = self._client.chat.completions.create(**kwargs)
        except (openai.APITimeoutError, openai.APIConnectionError) as err:
            raise _Transient(f"{type(err).__name__}: {err}") from None
        except openai.APIStatusError as err:
            status = err.status_code
            if status == 429 or status >= 500:
                raise _Transient(f"HTTP {status}: {err.message}") from None
            if status in (400, 422) and material["response_format"] is not None:
                return CacheEntry(
                    key=key,
                    request=material,
                    outcome="refused",
                    latency_s=time.perf_counter() - t0,
                    error=f"HTTP {status}: {err.message}",
                )
            raise LLMRequestError(
                f"the LLM endpoint refused the request: HTTP {status}: {err.message}"
            ) from None
        latency = time.perf_counter() - t0
        if not response.choices:
            raise _Transient("the server answered with no choices")
        choice = response.choices[0]
        content = choice.message.content or ""
        refusal = getattr(choice.message, "refusal", None)
        if not content and refusal:
            # A model-level refusal is a reply the parser rejects, so the model gets re-prompted.
            content = f"(refusal) {refusal}"
        usage = response.usage.model_dump() if getattr(response, "usage", None) else None
        return self._entry(key, material, content, latency, choice.finish_reason, usage)

    def _request_local(self, material: dict[str, Any], key: str) -> CacheEntry:
        if self._local is None:  # pragma: no cover (replay never calls; others load one)
            raise LLMConfigError("no local model loaded")
        t0 = time.perf_counter()
        out = self._local.complete(material)
        latency = time.perf_counter() - t0
        # As for a server's message: no content is an empty reply, which the parser re-prompts.
        content = out.content or ""
        return self._entry(key, material, content, latency, out.finish_reason, out.usage)

    def _entry(
        self,
        key: str,
        material: dict[str, Any],
        content: str,
        latency_s: float,
        finish_reason: str | None,
        usage: Any,
    ) -> CacheEntry:
        limit = self.config.max_reply_chars
        cut = len(content) > limit
        if cut:
            log.warning("LLM reply of %d characters cut to the limit of %d", len(content), limit)
        return CacheEntry(
            key=key,
            request=material,
            outcome="reply",
            content=content[:limit],
            latency_s=latency_s,
            finish_reason=finish_reason,
            usage=usage,
            reply_chars=len(content) if cut else None,
        )


def _echo(content: str) -> str:
    """A rejected reply as quoted back in the re-prompt: at most ECHO_REPLY_CHARS characters."""
    if len(content) <= ECHO_REPLY_CHARS:
        return content
    return content[:ECHO_REPLY_CHARS] + f" [... {len(content) - ECHO_REPLY_CHARS} characters cut]"
