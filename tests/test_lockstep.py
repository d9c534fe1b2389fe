"""Several configurations' solves as one (``reduction.lockstep``, ``coupled.solve_together``).

A group's statics and zeros run as turn-taking tasks whose block solves meet: the solutions
must be those of each configuration's own solves (to the round-off of a wider block), the
eigensolves untouched, the batches the ``j``-th solve of every running task, and a failing task
must neither hang the others nor lose its error.
"""

import numpy as np
import pytest
from models import spacecraft

from reduction import coupled, eigen
from reduction.compare import typed_zeros
from reduction.factor import Factor, blas_threads, thread_state
from reduction.lockstep import Lockstep
from reduction.settings import settings_of
from reduction.sweep import Sweep
from reduction.system import assemble


class _Dense(Factor):
    backend = "dense"

    def __init__(self, A):
        super().__init__(A.shape[0], spd=True)
        self.A = A

    def _solve(self, b):
        return np.linalg.solve(self.A, b)


def _spd(n, seed):
    R = np.random.default_rng(seed).standard_normal((n, n))
    return R @ R.T + n * np.eye(n)


def test_tasks_meet_at_their_solves_in_order_and_get_their_own_solutions():
    factors = [_Dense(_spd(12, s)) for s in range(3)]
    depth = [3, 1, 2]  # solves per task: the batches shrink as tasks end
    batches = []

    def solve_many(fs, B):
        batches.append([(factors.index(f), b.shape[1]) for f, b in zip(fs, B, strict=True)])
        return [f.solve(b) for f, b in zip(fs, B, strict=True)]

    ls = Lockstep(solve_many)
    trace = []

    def task(k):
        f = ls.factor(k, factors[k])
        x = np.ones((12, k + 1))
        for j in range(depth[k]):
            trace.append((k, j))
            x = f.solve(x)
        return x

    out = ls.run([task] * 3)
    assert batches == [[(0, 1), (1, 2), (2, 3)], [(0, 1), (2, 3)], [(0, 1)]]
    assert ls.batches == 3
    # one at a time and in order: every task's j-th step before any task's (j+1)-th
    assert trace == [(0, 0), (1, 0), (2, 0), (0, 1), (2, 1), (0, 2)]
    for k, x in enumerate(out):
        ref = np.ones((12, k + 1))
        for _ in range(depth[k]):
            ref = np.linalg.solve(factors[k].A, ref)
        assert np.allclose(x, ref, rtol=1e-13, atol=0)
    assert all(ls.clock(k) >= 0 for k in range(3))


def test_a_failing_task_raises_and_the_others_finish():
    f = _Dense(_spd(6, 0))
    done = []
    ls = Lockstep(lambda fs, B: [g.solve(b) for g, b in zip(fs, B, strict=True)])

    def task(k):
        g = ls.factor(k, f)
        g.solve(np.ones(6))
        if k == 1:
            raise ValueError("task 1 fails after its first solve")
        g.solve(np.ones(6))
        done.append(k)
        return k

    with pytest.raises(ValueError, match="task 1 fails"):
        ls.run([task] * 3)
    assert sorted(done) == [0, 2]


def test_a_failing_batch_reaches_every_waiting_task():
    def broken(fs, B):
        raise np.linalg.LinAlgError("singular")

    ls = Lockstep(broken)
    reached = []

    def task(k):
        try:
            ls.factor(k, _Dense(np.eye(3))).solve(np.ones(3))
        except np.linalg.LinAlgError:
            reached.append(k)
            raise

    with pytest.raises(np.linalg.LinAlgError):
        ls.run([task] * 2)
    assert reached == [0, 1]


def test_a_task_inside_blas_threads_does_not_change_the_others_thread_counts():
    """A task that waits inside ``blas_threads(1)`` must not leave the next task (or the caller)
    on one thread: each task's counts are its own, as in a serial run."""
    start = thread_state()[1:]
    if not start[0] or max(start[0]) < 2:
        pytest.skip("OpenBLAS runs on one thread here: nothing to tell apart")
    f = _Dense(np.eye(4))
    seen = {}
    ls = Lockstep(lambda fs, B: [g.solve(b) for g, b in zip(fs, B, strict=True)])

    def task(k):
        g = ls.factor(k, f)
        seen[(k, "before")] = thread_state()[1]
        with blas_threads(1):
            g.solve(np.ones(4))
            seen[(k, "inside")] = thread_state()[1]
        g.solve(np.ones(4))
        seen[(k, "after")] = thread_state()[1]

    ls.run([task] * 3)
    for k in range(3):
        assert seen[(k, "before")] == seen[(k, "after")] == start[0]
        assert set(seen[(k, "inside")]) == {1}
    assert thread_state()[1:] == start


@pytest.fixture(scope="module")
def craft():
    return spacecraft(30, clock=(0.0, 60.0, 120.0, 250.0), evaluate=[30.0, 195.0])


def test_solve_together_equals_each_configurations_own_solve(craft):
    asm0 = assemble(craft, {"clock": 0.0})
    parts = coupled.component_factors(craft, eigen.default_shift(asm0.K, asm0.M))
    rng = np.random.default_rng(1)
    asms = [assemble(craft, {"clock": c}) for c in (0.0, 37.5, 211.0)]
    fs = [parts.at(a) for a in asms]
    B = [rng.standard_normal((a.n, w)) for a, w in zip(asms, (2, 1, 3), strict=True)]
    X = coupled.solve_together(fs, B)
    for f, b, x, a in zip(fs, B, X, asms, strict=True):
        own = f.solve(b)
        assert x.shape == b.shape
        assert np.abs(x - own).max() <= 1e-12 * np.abs(own).max()
        A = (a.K - parts.sigma * a.M).tocsr()
        assert np.linalg.norm(A @ x - b) <= 1e-12 * abs(A).sum(axis=1).max() * np.linalg.norm(x)
    other = coupled.component_factors(craft, parts.sigma)
    with pytest.raises(ValueError, match="do not share"):
        coupled.solve_together([fs[0], other.at(asms[1])], B[:2])
    parts.free()
    other.free()


def test_a_group_in_lockstep_gives_each_configurations_own_results(craft):
    s = settings_of(craft, {"zeros_at": "all"})
    configs = [{"clock": c} for c in (0.0, 60.0, 120.0, 250.0, 30.0)]
    alone = Sweep(craft, s, 6, group=1).run(configs)
    grouped = Sweep(craft, s, 6, group=3).run(configs)  # groups of 3 and 2
    for a, b in zip(alone, grouped, strict=True):
        assert "lockstep" not in a.modes.info
        assert b.modes.info["lockstep"]["group"] == (3 if b.config["clock"] in (0, 60, 120) else 2)
        # the eigensolves do not batch: the same bits
        assert np.array_equal(a.frequencies_hz, b.frequencies_hz)
        assert np.array_equal(a.selected, b.selected)
        # the Krylov steps' solves were wider blocks: round-off only, and the same depth
        assert a.modes.info["statics_blocks"] == b.modes.info["statics_blocks"]
        assert np.abs(a.gain - b.gain).max() <= 1e-11 * np.abs(a.gain).max()
        assert np.abs(a.F_e_G - b.F_e_G).max() <= 1e-10 * np.abs(a.F_e_G).max()
        assert a.zeros.keys() == b.zeros.keys() and a.zeros
        for p, z in a.zeros.items():  # the zeros in the band, those at w = 0 left out
            assert (z is None) == (b.zeros[p] is None)
            za, zb = ([(x.kind, x.s) for x in typed_zeros(y, s.band_hz)] for y in (z, b.zeros[p]))
            assert [k for k, _ in za] == [k for k, _ in zb] and za
            assert np.allclose([v for _, v in za], [v for _, v in zb], rtol=1e-10)
        assert set(b.timings_s) == set(a.timings_s)
        assert all(v >= 0 for v in b.timings_s.values())
