"""The e-stop latch reaches the disk while the store's thread is busy with other components' work (its own lane)."""

import asyncio
import sqlite3
import threading
from pathlib import Path

from alerts_receivers import light_config
from conftest import TOKEN_ENV

from mobika_server.config import load_config
from mobika_server.runtime import Robot

FLOOR = "resident on the floor in the corridor, do not move"


def test_the_latch_is_stored_while_the_store_thread_is_held_by_a_long_query(tmp_path: Path) -> None:
    db = tmp_path / "data" / "mobika.sqlite3"

    async def main() -> None:
        robot = Robot(load_config(light_config(tmp_path)), environ=TOKEN_ENV)
        await robot.start()
        try:
            held, free = threading.Event(), threading.Event()

            def long_query(conn: sqlite3.Connection) -> None:
                held.set()
                free.wait(30.0)

            blocker = asyncio.ensure_future(robot.store.call(long_query))
            assert await asyncio.to_thread(held.wait, 10.0)
            stored = await asyncio.wait_for(robot.estop(FLOOR, "Schwester Maria"), 10.0)
            with sqlite3.connect(db) as conn:
                row = conn.execute("SELECT latched, reason, who FROM safety_latch WHERE id = 1").fetchone()
            still_held = not blocker.done()
            free.set()
            await blocker
            assert stored and still_held
            assert row == (1, FLOOR, "Schwester Maria")
            assert robot.latch.view()["estop"]
        finally:
            await robot.stop()

    asyncio.run(main())
