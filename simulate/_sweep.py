"""The sweep: every active pellet steps once, on one or several threads.

A sweep moves pellets that are far enough apart at the same time, with a
bed that does not depend on the thread count (a synchronous sublattice
scheme): the lattice is cut into cells of ``cell`` voxels (at least the box
size ``S`` plus one) in ``z`` and ``y``, ``ncz`` by ``ncy`` of them; each
active pellet belongs to the cell of its anchor at the start of the sweep;
the sweep runs four colour phases, ``(cz % 2, cy % 2)``, and in a phase
every cell of that colour steps its pellets, in their order in ``active``,
while the others wait. A pellet moves at most one voxel in its step and
touches only grid rows within one voxel of its box, so two cells of one
colour (two cells apart) never touch the same grid row (nor word); every
pellet draws from its own random stream (``prng[p]``), and the counters are
summed per cell. So each pellet's step sees the same grid and the same
random numbers whichever thread runs it and whatever ran beside it.

Threads: before each sweep, thread 0 cuts each colour's occupied cells, in
y-major order, into one run per thread of nearly equal pellet counts (a slab
of the column per thread, so that a thread keeps its pellets' rows and grid
lines in its own core's cache from phase to phase); in a phase each thread
steps the cells of its run, then takes what is left of the others' (one
atomic counter per run: each cell is taken by exactly one thread). Which
thread steps a cell never changes the bed. The threads are Python threads
started once per call (:class:`simulate._pack` keeps a pool; the kernels
release the GIL) and meet at a spinning barrier (:mod:`simulate._sync`)
after each phase: a phase is a few tens of microseconds of work, and a
parallel region started per phase (numba's ``prange``, tried first) cost
as much as the work and made two threads slower than one.
"""

from __future__ import annotations

import numpy as np
from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic

from ._jit import JIT_FLAGS
from ._kernels import P_K, P_K_REST, P_REBOUND, P_TAP_REBOUND, ST_SWEEPS, _attempt
from ._sync import atomic_add, barrier, new_barrier

__all__ = ["new_sweep_state", "run_sweeps", "sweep_worker"]




@intrinsic
def _borrow(typingctx, arr):
    """The same array with no reference count (a null meminfo).

    Numba increments and decrements the (atomic) reference count of every
    array argument of every call it does not inline, and fails to prune
    those pairs in the large kernels of the hot loop: that was about a
    quarter of the packing time. A borrowed array is only passed down while
    its owner holds a reference (the arguments of :func:`_cell_steps`, held
    by :func:`sweep_worker`), and is never returned or stored.
    """
    if not isinstance(arr, types.Array):
        return None

    def codegen(context, builder, signature, args):
        return builder.insert_value(args[0], cgutils.get_null_value(args[0].type.elements[0]), 0)

    return arr(arr), codegen


def new_sweep_state(n_cells: int, S: int, n_max: int, n_stats: int,
                    threads: int) -> dict[str, np.ndarray]:
    """Scratch arrays for :func:`sweep_worker`, shared by its threads: per
    cell (a cell's are used only by the thread that runs it), per pellet
    slot, and the bins of ``threads`` threads."""
    return {
        "scratch": np.zeros((n_cells, S, S), np.uint64),
        "sbox": np.zeros((n_cells, 4), np.int64),
        "qnew": np.zeros((n_cells, 4)),
        "fv": np.zeros((n_cells, 7)),
        "cstats": np.zeros((n_cells, n_stats), np.int64),
        "cell_of": np.zeros(max(n_max, 1), np.int64),
        "order": np.zeros(max(n_max, 1), np.int64),
        "start": np.zeros(n_cells + 1, np.int64),
        "fill": np.zeros(n_cells, np.int64),
        "n_colour": np.zeros(4, np.int64),
        "bin_cells": np.zeros((4, threads, n_cells), np.int64),
        "bin_fill": np.zeros((4, threads), np.int64),
        # the next cell of each bin to be taken, one counter per cache line
        "claim": np.zeros(4 * threads * 8, np.int64),
        "result": np.zeros((threads, 2), np.int64),
    }


@njit(**JIT_FLAGS)
def _bin_cells(active, n_active, anchor, S, cell, ncy, n_cells, cell_of, order, start, fill,
               n_colour, bin_cells, bin_fill, claim):
    """Sort the active pellets by cell (stable: ``active`` order within a
    cell), count the occupied cells of each colour, and cut each colour's
    cells, in y-major order, into the runs of the
    ``bin_cells.shape[1]`` threads (see the module's docstring), resetting
    their counters ``claim``. The cells of a phase are independent, so
    neither order nor run changes the bed."""
    for c in range(n_cells + 1):
        start[c] = 0
    for j in range(n_active):
        p = active[j]
        c = ((anchor[p, 0] + S) // cell) * ncy + (anchor[p, 1] + S) // cell
        cell_of[j] = c
        start[c + 1] += 1
    for c in range(n_cells):
        start[c + 1] += start[c]
        fill[c] = start[c]
    for j in range(n_active):
        c = cell_of[j]
        order[fill[c]] = active[j]
        fill[c] += 1
    # the runs: each colour's cells in y-major order (cy, then cz), cut into
    # runs of nearly equal pellet counts
    nb = bin_cells.shape[1]
    ncz = n_cells // ncy
    for k in range(4):
        n_colour[k] = 0
        total = 0
        for cy in range(k % 2, ncy, 2):
            for cz in range(k // 2, ncz, 2):
                load = start[cz * ncy + cy + 1] - start[cz * ncy + cy]
                if load > 0:
                    n_colour[k] += 1
                    total += load
        for b in range(nb):
            bin_fill[k, b] = 0
        b = 0
        acc = 0
        for cy in range(k % 2, ncy, 2):
            for cz in range(k // 2, ncz, 2):
                c = cz * ncy + cy
                load = start[c + 1] - start[c]
                if load == 0:
                    continue
                # move on to the next bin once this one holds its share, or
                # when this cell would take it further past its share than short of it
                while b < nb - 1 and 2 * (acc + load) * nb > (2 * b + 2) * total + load * nb:
                    b += 1
                bin_cells[k, b, bin_fill[k, b]] = c
                bin_fill[k, b] += 1
                acc += load
        for b in range(nb):
            claim[(k * nb + b) * 8] = 0


@njit(**JIT_FLAGS)
def sweep_worker(t, threads, bar, spins, grid, rows, rbox, anchor, quat, zmin, count, guide, force,
                 torque, held, active, n_active, check_from, prng, params, dirs, kind, sparams, template,
                 max_sweeps, mode, cell, ncy, scratch, sbox, qnew, fv, cstats, cell_of, order,
                 start, fill, n_colour, bin_cells, bin_fill, claim, result):
    """Thread ``t`` of ``threads`` (all calling this at once on the same
    arrays, meeting at ``bar``, see :func:`simulate._sync.barrier` for
    ``spins``): up to ``max_sweeps`` sweeps, one step per
    active pellet each.

    ``mode`` 0: settling, with the rebounding probability; stops early once
    every active particle has gone ``K`` attempts without a new lowest
    height (``zmin``), counting only ``active[check_from:]`` (the pellets
    the criterion watches). ``mode`` 1: tapping, with the tapping rebounding
    probability, exactly ``max_sweeps`` sweeps. ``mode`` 2: coming to rest,
    no upward moves, stops once every active particle has gone ``K_rest``
    attempts without a new lowest height. Thread 0 sorts the pellets into
    cells and bins before each sweep; every thread then steps the cells of
    its bin in each phase. Counters are added to ``cstats`` (per cell).
    ``result[t]`` gets ``(sweeps_done, settled)``, or ``(-1, 0)`` if the
    barrier was aborted.
    """
    S = rows.shape[1]
    n_cells = start.shape[0] - 1
    K = int(params[P_K]) if mode == 0 else int(params[P_K_REST])
    if mode == 0:
        rebound = params[P_REBOUND]
    elif mode == 1:
        rebound = params[P_TAP_REBOUND]
    else:
        rebound = 0.0
    done = 0
    settled = False
    occupied = np.zeros(4, np.bool_)
    while done < max_sweeps:
        if t == 0:
            _bin_cells(active, n_active, anchor, S, cell, ncy, n_cells, cell_of, order, start,
                       fill, n_colour, bin_cells, bin_fill, claim)
        if not barrier(bar, threads, spins):
            result[t, 0], result[t, 1] = -1, 0
            return
        # this thread's copy: thread 0 rewrites n_colour for the next sweep as
        # soon as it has passed this sweep's last barrier
        for k in range(4):
            occupied[k] = n_colour[k] > 0
        for k in range(4):
            if not occupied[k]:
                continue
            # the cells of this thread's bin, then what is left of the others'
            # (nearest bins first), each cell taken by exactly one thread
            for d in range(2 * threads - 1):
                b = t + (d + 1) // 2 if d % 2 == 0 else t - (d + 1) // 2
                if b < 0 or b >= threads:
                    continue
                j = (k * threads + b) * 8
                while True:
                    i = atomic_add(claim, j, 1)
                    if i >= bin_fill[k, b]:
                        break
                    _cell_steps(bin_cells[k, b, i], start, order, grid, rows, rbox, anchor,
                                quat, zmin, count, guide, force, torque, held, prng, cstats,
                                params, dirs, kind, sparams, template, scratch, sbox, qnew, fv,
                                rebound)
            if not barrier(bar, threads, spins):
                result[t, 0], result[t, 1] = -1, 0
                return
        done += 1
        if t == 0:
            cstats[0, ST_SWEEPS] += 1
        if mode != 1:
            # every thread reads the same counts (all written before the barrier)
            settled = True
            for j in range(check_from, n_active):
                if count[active[j]] < K:
                    settled = False
                    break
            if settled:
                break
    result[t, 0], result[t, 1] = done, 1 if settled else 0


@njit(**JIT_FLAGS)
def _cell_steps(c, start, order, grid, rows, rbox, anchor, quat, zmin, count, guide, force,
                torque, held, prng, cstats, params, dirs, kind, sparams, template, scratch, sbox, qnew,
                fv, rebound):
    """One step of every pellet of cell ``c``, on borrowed arrays (see
    :func:`_borrow`): every array here is held by :func:`sweep_worker`."""
    grid, rows, rbox, anchor, quat = (_borrow(grid), _borrow(rows), _borrow(rbox),
                                      _borrow(anchor), _borrow(quat))
    zmin, count, guide, force, torque = (_borrow(zmin), _borrow(count), _borrow(guide),
                                         _borrow(force), _borrow(torque))
    start, order, prng, cstats = _borrow(start), _borrow(order), _borrow(prng), _borrow(cstats)
    held = _borrow(held)
    params, dirs, sparams, template = (_borrow(params), _borrow(dirs), _borrow(sparams),
                                       _borrow(template))
    scratch, sbox, qnew, fv = _borrow(scratch), _borrow(sbox), _borrow(qnew), _borrow(fv)
    st, sc, sb, qn, f = cstats[c], scratch[c], sbox[c], qnew[c], fv[c]
    for j in range(start[c], start[c + 1]):
        p = order[j]
        moves = _attempt(p, grid, rows, rbox, anchor, quat, guide, force, torque, held, rebound,
                         params, dirs, kind, sparams, template, sc, sb, qn, f, prng[p], st)
        if anchor[p, 0] < zmin[p]:
            zmin[p] = anchor[p, 0]
            count[p] = 0
        else:
            count[p] += moves


def run_sweeps(grid, rows, rbox, anchor, quat, zmin, count, guide, force, torque, held, active,
               n_active, check_from, prng, stats, params, dirs, kind, sparams, template,
               max_sweeps, mode, cell, ncz, ncy):
    """:func:`sweep_worker` on the calling thread alone, with fresh scratch
    arrays; counters added to ``stats``. Returns ``(sweeps_done, settled)``."""
    ss = new_sweep_state(ncz * ncy, rows.shape[1], rows.shape[0], stats.shape[0], 1)
    sweep_worker(0, 1, new_barrier(), 0, grid, rows, rbox, anchor, quat, zmin, count, guide,
                 force, torque, held, active, n_active, check_from, prng, params, dirs, kind,
                 sparams, template, max_sweeps, mode, cell, ncy, ss["scratch"], ss["sbox"],
                 ss["qnew"], ss["fv"], ss["cstats"], ss["cell_of"], ss["order"], ss["start"],
                 ss["fill"], ss["n_colour"], ss["bin_cells"], ss["bin_fill"],
                 ss["claim"], ss["result"])
    stats += ss["cstats"].sum(axis=0)
    return int(ss["result"][0, 0]), bool(ss["result"][0, 1])
