"""A sweep's memory budget (``--memory-budget``): what its combinations hold however they
are chunked, the least work a chunk needs, and how many workers have room, so that a
sweep is refused before anything is built when the budget cannot hold it, and its chunks
are sized to what is left."""

from __future__ import annotations

from avoidctl.analysis.sweep.grid import BUILD_BYTES, Grid
from avoidctl.analysis.sweep.workers import Workers
from avoidctl.errors import InputError
from avoidctl.records import distance_log

DEFAULT_BUDGET_MB = 1024
STATE_BYTES = 8 * 6  # s, until, first, count, intensity sum, endurance
SORT_BYTES = 8 * 8  # the combinations sorted by group and curve, and each group's chunking
CHUNK_BYTES = 8 * 36  # a combination's settings gathered and the temporaries of a frame
# of the budget, kept from the chunks: what building and stepping leave in Python's memory
# beyond what a sweep of one combination does (some 2 MB measured, building 1,200)
RESERVE_BYTES = 4 << 20


def held_bytes(count: int, each: int, workers: int) -> int:
    """What the combinations hold however they are chunked: their numbers (``each``
    bytes a combination), one log's figures and the combinations' sorting here (or, while
    the grid is built, what building takes: ``BUILD_BYTES``); with a pool or a cluster,
    also each worker's copy of the numbers and the state of the chunks being stepped."""
    here = count * (each + max(STATE_BYTES + SORT_BYTES, BUILD_BYTES))
    return here if workers == 1 else here + count * (workers * each + STATE_BYTES + SORT_BYTES)


def smallest_chunk() -> int:
    """The work of a chunk of one combination: its settings and state, and its column of
    n for a block's distances (as many as its rows, at most)."""
    return CHUNK_BYTES + 8 * distance_log.BLOCK_ROWS


def check_budget(
    count: int,
    budget_mb: float,
    each: int = Grid.BYTES_PER_COMBINATION,
    workers: int = 1,
    fewer: str = "use fewer --workers",
) -> None:
    """An error when what the combinations hold (``held_bytes``) and the smallest chunk
    of work of each worker do not fit the budget; ``fewer``: how to have fewer workers."""
    need = held_bytes(count, each, workers) + RESERVE_BYTES + workers * smallest_chunk()
    if need > budget_mb * 2**20:
        by = f" (with {workers} workers, each holding a copy)" if workers > 1 else ""
        fewer = f", or {fewer}" if workers > 1 else ""
        raise InputError(
            f"{count:,} combinations need about {need / 2**20:,.0f} MB for their settings, "
            f"state and work{by}; --memory-budget is {budget_mb:,g} MB: raise it or sweep "
            f"fewer values{fewer}"
        )


def budgeted(
    workers: Workers, count: int, budget_mb: float, each: int = Grid.BYTES_PER_COMBINATION
) -> Workers:
    """The workers the budget has room for: the default count cut to as many as have room
    for their copy of the combinations' numbers (a count the user chose is kept, and
    refused when there is no room for it)."""
    room = [
        n
        for n in range(1, workers.count + 1)
        if held_bytes(count, each, n) + RESERVE_BYTES + n * smallest_chunk() <= budget_mb * 2**20
    ]
    workers = workers.within(max(room, default=1))
    check_budget(count, budget_mb, each, workers.count, workers.fewer)
    return workers
