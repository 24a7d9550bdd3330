"""The barrier and atomics the threads of one bed meet at (simulate._sync)."""

import threading

import numpy as np
from numba import njit

from simulate._sync import SPINS, abort, atomic_add, barrier, new_barrier


@njit(nogil=True)
def _rounds(t, threads, bar, spins, out, rounds):
    """Each round every thread writes its cell of the round's row, meets the
    others, then reads the whole row: a thread that passed the barrier early
    would read a cell not yet written (-1). Returns the wrong reads."""
    wrong = 0
    for r in range(rounds):
        out[r, t] = r * threads + t
        if not barrier(bar, threads, spins):
            return -1
        for u in range(threads):
            if out[r, u] != r * threads + u:
                wrong += 1
    return wrong


@njit(nogil=True)
def _count(counter, n):
    for _ in range(n):
        atomic_add(counter, 0, 1)


def _run(threads, spins, rounds=3000):
    out = np.full((rounds, threads), -1, np.int64)
    bar = new_barrier()
    wrong = [None] * threads

    def one(t):
        wrong[t] = _rounds(t, threads, bar, spins, out, rounds)

    pool = [threading.Thread(target=one, args=(t,)) for t in range(threads)]
    for th in pool:
        th.start()
    for th in pool:
        th.join()
    return wrong, out


def test_no_thread_passes_the_barrier_before_all_arrive():
    # spinning only, sleeping at once (spins 0), and more threads than cores
    for threads, spins in ((2, SPINS), (3, 0), (5, 10)):
        wrong, out = _run(threads, spins)
        assert wrong == [0] * threads
        assert (out == np.arange(out.size).reshape(out.shape)).all()


def test_atomic_add_loses_no_increment_across_threads():
    counter = np.zeros(8, np.int64)
    pool = [threading.Thread(target=_count, args=(counter, 100_000)) for _ in range(4)]
    for th in pool:
        th.start()
    for th in pool:
        th.join()
    assert counter[0] == 400_000


def test_abort_lets_waiting_threads_go():
    # three threads expected, two come: they wait (spinning, then asleep)
    # until the barrier is aborted, and then report it
    bar = new_barrier()
    out = np.full((1, 3), -1, np.int64)
    got = [None, None]

    def one(t):
        got[t] = _rounds(t, 3, bar, 100, out, 1)

    pool = [threading.Thread(target=one, args=(t,)) for t in range(2)]
    for th in pool:
        th.start()
    abort(bar)
    for th in pool:
        th.join(timeout=120)
    assert [th.is_alive() for th in pool] == [False, False]
    assert got == [-1, -1]
