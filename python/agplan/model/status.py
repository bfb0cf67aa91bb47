"""How a planner run ended: the core's Status enum (cpp/include/agplan/types.hpp) as a
Python enum whose members are also their names as strings, so that a status compares
equal to the word result.json holds (`res.status == "solved"`) and is written as that word.

Feasibility is not a status: it is the verifier's verdict, `PlanResult.feasible`."""
from __future__ import annotations

from enum import Enum

from .fields import one_of

__all__ = ["Status"]


class Status(str, Enum):
    """solved: the planner ran its budget and returns its best plan; timeout: a time
    budget ran out, best plan so far; interrupted: cancelled (Ctrl-C, SIGTERM), best plan
    so far; invalid_input: the request failed validation, nothing planned (plan() raises
    ValueError instead); no_solution: the planner found no plan at all."""
    solved = "solved"
    timeout = "timeout"
    interrupted = "interrupted"
    invalid_input = "invalid_input"
    no_solution = "no_solution"

    def __str__(self) -> str:
        return self.value

    def __format__(self, spec: str) -> str:
        return format(self.value, spec)

    @classmethod
    def of(cls, status) -> "Status":
        """A Status from the core's enum, a Status, or its name."""
        return cls(one_of("status", getattr(status, "name", status), (s.value for s in cls)))

    @property
    def has_plan(self) -> bool:
        """Whether a run that ended so hands back a plan (the core's has_plan)."""
        from .. import _core
        return bool(_core.has_plan(self.core))

    @property
    def core(self):
        """The core's enum member of the same name."""
        from .. import _core
        return _core.Status.__members__[self.value]
