"""Decoding a model's reply as JSON, with every way the decoder can fail as one typed error.

The three reply parsers (the task sequence, :func:`planners.generators.llm_prompt.parse_reply`;
the patrol order, :func:`planners.generators.llm_patrol.parse_order_reply`; the grounding,
:func:`planners.grounding.llm.spec_from_reply`) read untrusted text. ``json.loads`` refuses it
not only with ``JSONDecodeError``: arrays nested some thousand levels deep raise
``RecursionError``, an integer of more digits than ``sys.get_int_max_str_digits()`` (4,300 by
default) raises a plain ``ValueError``, and content that is not text (a transport's ``None``)
raises ``TypeError``. :func:`loads_reply` turns each into a :class:`ReplyJSONError`, which each
parser turns into its own typed error (a re-prompt, or the grounding's fallback to the grammar).
"""

from __future__ import annotations

import json
import sys
from typing import Any

from gat_sim.errors import GatSimError

__all__ = ["ReplyJSONError", "loads_reply"]


class ReplyJSONError(GatSimError, ValueError):
    """A reply that is not decodable JSON.

    Attributes:
        reason: Why, in words a model can act on (``JSONDecodeError.msg`` for a syntax error).
        position: ``" at line L column C"`` for a syntax error, else ``""``.
    """

    def __init__(self, reason: str, position: str = "") -> None:
        super().__init__(f"{reason}{position}")
        self.reason = reason
        self.position = position


def loads_reply(content: object) -> Any:
    """``json.loads(content)`` for a model's reply.

    Raises:
        ReplyJSONError: ``content`` is not text, is not JSON, nests arrays or objects deeper than
            the decoder can follow, or holds an integer too long to convert.
    """
    if not isinstance(content, str):
        raise ReplyJSONError(f"no text, got {type(content).__name__}")
    try:
        return json.loads(content)
    except json.JSONDecodeError as err:
        raise ReplyJSONError(err.msg, f" at line {err.lineno} column {err.colno}") from None
    except RecursionError:
        raise ReplyJSONError("arrays or objects nested too deeply") from None
    except ValueError:  # the only other ValueError of the decoder: int()'s digit limit
        raise ReplyJSONError(
            f"a number of more than {sys.get_int_max_str_digits()} digits"
        ) from None
