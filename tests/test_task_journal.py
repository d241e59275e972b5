"""The task journal: records written in call order, the ones queued together in one store transaction."""

import asyncio
from pathlib import Path

from mobika_server.store.db import Store
from mobika_server.tasks.journal import TaskJournal
from mobika_server.tasks.model import Task, TaskState


def test_records_queued_together_take_one_trip_to_the_store_and_keep_their_order(tmp_path: Path) -> None:
    async def main() -> tuple[int, int, list[str], list[str]]:
        store = Store(tmp_path / "db.sqlite3")
        await store.open()
        journal = TaskJournal(store)
        assert await journal.open() == []
        tasks = [Task("reminder", {"occurrence_id": i}) for i in range(100)]
        trips, submit = [0], store._pool.submit

        def counted(*args, **kw):  # every trip to the store's thread
            trips[0] += 1
            return submit(*args, **kw)

        store._pool.submit = counted
        for task in tasks:  # as a scheduler step queueing 100 deliveries, then ending every other one at once
            journal.record(task)
        for task in tasks[::2]:
            task.finish(TaskState.CANCELED, "canceled")
            journal.record(task)
        await journal.flush()
        made = trips[0]
        await store.close()
        again = Store(tmp_path / "db.sqlite3")
        await again.open()
        left = [t.id for t in await TaskJournal(again).open()]
        await again.close()
        return made, journal.write_errors, left, [t.id for t in tasks[1::2]]

    trips, errors, left, open_ones = asyncio.run(main())
    assert errors == 0
    assert trips <= 2, f"{trips} trips to the store's thread for 150 records"
    assert left == open_ones, "the records of the ended tasks are not the last written"
