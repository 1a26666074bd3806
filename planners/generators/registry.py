"""The generators by name: the one registry the command line, the suites and the agent use.

``nn`` is the offline numpy network (pretrained weights shipped in the package); ``llm`` is the
LLM generator for an OpenAI-compatible endpoint, configured from the environment
(:meth:`planners.generators.llm.LLMConfig.from_env`). Each is imported only when it is made, so
naming the registry costs nothing.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Literal, get_args

from gat_sim.errors import UnknownNameError
from planners.generators.base import Generator

__all__ = ["GENERATOR_NAMES", "GeneratorName", "make_generator"]

#: A generator's registry name.
GeneratorName = Literal["nn", "llm"]
#: The registry's names, in the order the command line lists them (the first is the default).
GENERATOR_NAMES: tuple[str, ...] = get_args(GeneratorName)


def _nn() -> Generator:
    from planners.generators.nn import NNGenerator

    return NNGenerator.pretrained()


def _llm() -> Generator:
    from planners.generators.llm import LLMConfig, LLMGenerator

    return LLMGenerator(LLMConfig.from_env())


_FACTORIES: dict[str, Callable[[], Generator]] = {"nn": _nn, "llm": _llm}


def make_generator(name: str) -> Generator:
    """A fresh generator called ``name`` (one of :data:`GENERATOR_NAMES`).

    Raises:
        UnknownNameError: no such generator; the message lists the valid names.
    """
    factory = _FACTORIES.get(name)
    if factory is None:
        raise UnknownNameError("generator", name, list(GENERATOR_NAMES))
    return factory()
