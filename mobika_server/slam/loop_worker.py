"""The loop search in a child process (``python -m mobika_server.slam.loop_worker``), spoken to by pickles on pipes."""

from __future__ import annotations

import contextlib
import os
import pickle
import select
import subprocess
import sys
from pathlib import Path
from typing import BinaryIO

import numpy as np

from .config import SlamConfig
from .loop_closure import LoopSearch, LoopSearcher

PACKAGE_ROOT = Path(__file__).resolve().parents[2]  # where this mobika_server is imported from
CLOSE_TIMEOUT = 5.0  # [s] for an idle worker to end once its input is closed, before it is killed


class LoopWorker:
    """A child process that holds a :class:`LoopSearcher` (its pending closures, local maps and the keyframe clouds
    sent so far) and answers one search at a time; a child that dies is an error, not a silent sequential build."""

    def __init__(self, cfg: SlamConfig) -> None:
        path = os.pathsep.join(filter(None, (str(PACKAGE_ROOT), os.environ.get("PYTHONPATH"))))
        env = dict(os.environ, PYTHONPATH=path)
        self._proc = subprocess.Popen(
            [sys.executable, "-m", "mobika_server.slam.loop_worker"], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
            env=env,
        )
        self._send(cfg)
        self.busy = False

    def submit(self, k: int, poses: np.ndarray, travel: np.ndarray, clouds: list[np.ndarray]) -> None:
        """Start keyframe k's search; ``clouds`` are the keyframe clouds the worker has not been sent yet."""
        assert not self.busy, "one search at a time"
        self._send((k, poses, travel, clouds))
        self.busy = True

    def ready(self) -> bool:
        """Whether the search started last has answered (or the worker ended)."""
        return self.busy and bool(select.select([self._proc.stdout], [], [], 0)[0])

    def result(self) -> LoopSearch:
        """Wait for the search started last."""
        self.busy = False
        try:
            out = pickle.load(self._proc.stdout)
        except EOFError:
            raise RuntimeError(f"the loop-search worker ended (exit code {self._proc.wait()})") from None
        if isinstance(out, BaseException):
            raise out
        return out

    def close(self) -> None:
        """End the worker, bounded: at once while a search runs (a build stopped halfway wants no answer, and one
        left unread would block the child's write), else by closing its input."""
        if self._proc.poll() is None:
            if self.busy:
                self._proc.kill()
            with contextlib.suppress(OSError):
                self._proc.stdin.close()
            try:
                self._proc.wait(CLOSE_TIMEOUT)
            except subprocess.TimeoutExpired:
                self._proc.kill()
                self._proc.wait()
        with contextlib.suppress(OSError):
            self._proc.stdin.close()
        self._proc.stdout.close()

    def _send(self, obj: object) -> None:
        pickle.dump(obj, self._proc.stdin, pickle.HIGHEST_PROTOCOL)
        self._proc.stdin.flush()


def serve(inp: BinaryIO, out: BinaryIO) -> None:
    """The worker's loop: a config, then (k, poses, travel, new clouds) per search, answered by its LoopSearch."""
    searcher = LoopSearcher(pickle.load(inp), [])
    while True:
        try:
            k, poses, travel, clouds = pickle.load(inp)
        except EOFError:
            return
        searcher.clouds.extend(clouds)
        try:
            answer: object = searcher.search(k, poses, travel)
        except Exception as exc:  # handed to the parent, which raises it
            answer = exc
        pickle.dump(answer, out, pickle.HIGHEST_PROTOCOL)
        out.flush()


if __name__ == "__main__":
    answers = os.fdopen(os.dup(1), "wb")
    os.dup2(2, 1)  # whatever else prints goes to stderr, not into the answers
    serve(sys.stdin.buffer, answers)
