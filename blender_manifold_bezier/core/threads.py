"""Worker threads for independent blocks of numpy work (numpy releases the GIL inside its loops on large arrays,
so blocks run in parallel on several CPUs)."""

import os
import threading
from concurrent.futures import ThreadPoolExecutor

import numpy as np

#: worker threads; None: one per CPU, at most 8.
THREADS = None
#: numbers (points × point_dim, all tracks together) per block of tracks fitted on a worker thread: about 50 tracks
#: of 10 000 rotation keys. The SO(3) path (`so3_tracks`) shares one factorization over a block and works in blocks
#: of knots that stay in cache, so it wants many tracks a call; the other paths cost about the same per key at this
#: size as in blocks of a few tracks.
TRACK_BLOCK = 2_000_000

_worker = threading.local()  # .active: this thread is one of `run`'s workers


def workers(blocks, blocks_per_worker=1):
    """Threads worth starting for `blocks` independent blocks, each worker getting at least `blocks_per_worker`;
    1 on a worker thread of `run` (the CPUs are busy with its siblings: a nested pool only adds contention for the
    GIL; measured on 100 bones × 10 000 frames, the fit 15–20 % faster without nesting)."""
    if getattr(_worker, "active", False):
        return 1
    limit = THREADS if THREADS is not None else min(os.cpu_count() or 1, 8)
    return max(1, min(int(limit), blocks // blocks_per_worker))


def run(job, items, blocks_per_worker=1):
    """[job(item) for item in items], on worker threads when there are enough items."""
    items = list(items)
    count = workers(len(items), blocks_per_worker)
    if count > 1:
        with ThreadPoolExecutor(count, initializer=_mark_worker) as pool:
            return list(pool.map(job, items))
    return [job(item) for item in items]


def _mark_worker():
    _worker.active = True


def track_blocks(count, track_size):
    """Slices of consecutive tracks, ``count`` tracks of ``track_size`` numbers each, of about TRACK_BLOCK numbers
    a slice (at least one track)."""
    per_block = max(1, TRACK_BLOCK // max(int(track_size), 1))
    return [slice(start, start + per_block) for start in range(0, count, per_block)]


def by_blocks(job, tracks):
    """job(block) for consecutive blocks of ``tracks`` (m, ...), on worker threads; job returns a tuple of arrays
    with the tracks on their first axis, and the blocks' outputs are concatenated back along it."""
    blocks = track_blocks(len(tracks), tracks[0].size if len(tracks) else 1)
    return tuple(np.concatenate(outputs) for outputs in zip(*run(lambda block: job(tracks[block]), blocks)))
