"""Perfect communication: every vehicle knows the others' states, instantly and always (the
paper's assumption; the formation strategies then read the fleet's state directly)."""

from __future__ import annotations

from typing import ClassVar, Literal

from pydantic import Field

from shoal.communication.base import LINKS, Link


@LINKS.register
class PerfectLink(Link):
    """No delay, no loss, unlimited range."""

    name: ClassVar[str] = "perfect"
    type: Literal["perfect"] = Field("perfect", description="link model")
