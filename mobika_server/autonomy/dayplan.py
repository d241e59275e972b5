"""The day plan (time-explicit): planned jobs on RRULE schedules, their runs, and whether each starts now."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from ..care.reminders.schedule import Recurrence
from ..care.reminders.scheduler import ReminderScheduler

OPEN = ("pending", "waiting", "paused", "running")


@dataclass
class Job:
    id: str
    body: dict[str, Any]
    recurrence: Recurrence

    @property
    def name(self) -> str:
        return self.body["name"]

    @property
    def task_type(self) -> str:
        return self.body["task"]["type"]


@dataclass
class Run:
    """One occurrence of a job: due [UNIX s], state pending | waiting | running | paused | ran | skipped | failed."""

    job_id: str
    name: str
    task_type: str
    due: float
    state: str = "pending"
    reason: str | None = None
    task_id: str | None = None
    params: dict[str, Any] = field(default_factory=dict)  # overrides for a resumed run (what is left to do)

    def view(self) -> dict[str, Any]:
        return {"job_id": self.job_id, "name": self.name, "type": self.task_type, "due": self.due,
                "state": self.state, "reason": self.reason, "task_id": self.task_id}


def decide(run: Run, t: float, window: float, hold: str | None, busy: tuple[str, int] | None, priority: int,
           superseded: bool) -> tuple[str, str | None]:
    """Whether an open run starts now: ('start' | 'wait' | 'skip', why). ``hold`` names why planned work waits
    (the battery), ``busy`` the running task (type, priority) if another runs; a paused run waits past its window
    (it resumes after charging) until the next occurrence of its job supersedes it."""
    if superseded:
        return "skip", "the next occurrence is due"
    late = t > run.due + window and run.state != "paused"
    if hold is not None:
        return ("skip", f"not started within its window: {hold}") if late else ("wait", hold)
    if busy is not None and busy[1] >= priority:
        why = f"the robot is busy with a {busy[0]} task (priority {busy[1]})"
        return ("skip", f"not started within its window: {why}") if late else ("wait", why)
    return "start", None


def paused_reason(reason: str | None, why: str) -> str:
    """A paused run's reason while it waits: what paused it (charging, or the task that preempted it), kept in
    front of why it waits now (``"preempted (by task 3f2a); the robot is busy with a emergency task (…)"``)."""
    cause = (reason or "paused").split("; ")[0]
    return f"{cause}; {why}"


class DayPlan:
    """Jobs by id and their runs by (job, due); ``due(t)`` brings runs whose time has come."""

    def __init__(self) -> None:
        self.jobs: dict[str, Job] = {}
        self.runs: dict[tuple[str, float], Run] = {}
        self._sched = ReminderScheduler()

    def set_job(self, job: Job, after: float) -> None:
        self.jobs[job.id] = job
        self._sched.set(job.id, job.recurrence, after)

    def remove_job(self, job_id: str) -> None:
        self.jobs.pop(job_id, None)
        self._sched.remove(job_id)

    def due(self, t: float) -> list[Run]:
        """New runs due by ``t`` [UNIX s] (each job's occurrences, in order)."""
        out = []
        for job_id, due in self._sched.pop_until(t):
            job = self.jobs.get(job_id)
            if job is None or not job.body.get("enabled", True) or (job_id, due) in self.runs:
                continue
            run = Run(job_id, job.name, job.task_type, due)
            self.runs[(job_id, due)] = run
            out.append(run)
        return out

    def open_runs(self) -> list[Run]:
        return sorted((r for r in self.runs.values() if r.state in OPEN), key=lambda r: r.due)

    def superseded(self, run: Run) -> bool:
        return any(r.job_id == run.job_id and r.due > run.due for r in self.runs.values())

    def between(self, t0: float, t1: float) -> list[Run]:
        """Runs due in [t0, t1), and the jobs' occurrences in it not yet due, as planned runs."""
        out = [r for r in self.runs.values() if t0 <= r.due < t1]
        have = {(r.job_id, r.due) for r in out}
        for job in self.jobs.values():
            if not job.body.get("enabled", True):
                continue
            for due in job.recurrence.between(t0 - 1e-6, t1 - 1e-6):
                if (job.id, due) not in have:
                    out.append(Run(job.id, job.name, job.task_type, due, state="planned"))
        return sorted(out, key=lambda r: (r.due, r.name))
