"""Worker threads for independent blocks of numpy work (numpy releases the GIL inside its loops on large arrays,
so blocks run in parallel on several CPUs)."""

import os
from concurrent.futures import ThreadPoolExecutor

#: worker threads; None: one per CPU, at most 8.
THREADS = None


def workers(blocks, blocks_per_worker=1):
    """Threads worth starting for `blocks` independent blocks, each worker getting at least `blocks_per_worker`."""
    limit = THREADS if THREADS is not None else min(os.cpu_count() or 1, 8)
    return max(1, min(int(limit), blocks // blocks_per_worker))


def run(job, items, blocks_per_worker=1):
    """[job(item) for item in items], on worker threads when there are enough items."""
    items = list(items)
    count = workers(len(items), blocks_per_worker)
    if count > 1:
        with ThreadPoolExecutor(count) as pool:
            return list(pool.map(job, items))
    return [job(item) for item in items]
