"""The dialogue on the tablet beside the person (pure, time-explicit): 'Do you need help?', then for a 'no'
'Are you sure you are fine?'.

need_help: yes → help; no → confirm_no; no answer by the deadline → help.
confirm_no ("Are you sure you do not need help?"): yes → fine (staff are informed with lower severity);
no → help; no answer by the deadline → help.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

HELP, FINE = "help", "fine"


class DialogueError(Exception):
    """An answer while no question is open."""


@dataclass
class Dialogue:
    answer_timeout: float  # [s]
    confirm_timeout: float  # [s]
    state: str = "asking"
    question: str = "need_help"
    deadline: float = 0.0
    answer: str | None = None
    outcome: str | None = None

    @classmethod
    def start(cls, t: float, answer_timeout: float, confirm_timeout: float) -> Dialogue:
        return cls(answer_timeout, confirm_timeout, deadline=t + answer_timeout)

    @property
    def open(self) -> bool:
        return self.state in ("asking", "confirming")

    def give(self, answer: str, t: float) -> str | None:
        """Take ``answer`` ('yes' | 'no') at ``t`` [s]; the outcome (HELP | FINE) when the dialogue is over, else None."""
        if not self.open:
            raise DialogueError(f"no question is open (the dialogue is {self.state})")
        if answer not in ("yes", "no"):
            raise ValueError(f"answer must be 'yes' or 'no', not {answer!r}")
        self.answer = answer
        if self.question == "need_help":
            if answer == "yes":
                return self._end("answered", HELP)
            self.state, self.question, self.deadline = "confirming", "confirm_no", t + self.confirm_timeout
            self.answer = None
            return None
        return self._end("answered", FINE if answer == "yes" else HELP)

    def step(self, t: float) -> str | None:
        """HELP when the open question's deadline passed at ``t`` [s] without an answer, else None."""
        if self.open and t >= self.deadline:
            return self._end("timed_out", HELP)
        return None

    def _end(self, state: str, outcome: str) -> str:
        self.state, self.outcome = state, outcome
        return outcome

    def view(self) -> dict[str, Any]:
        return {"state": self.state, "question": self.question, "deadline": self.deadline, "answer": self.answer}
