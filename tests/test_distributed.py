"""Sweeps on Dask (``reduction.distributed``) and the order-independence that makes them exact.

A configuration's full-order result must not depend on which configurations ran before it in the
same process (every eigensolve warm-starts from the same component-mode synthesis, the joint
columns of the components' factors are solved in one block up front), only on the others of its
lockstep group, so a Dask sweep whose workers each take some of the serial run's groups gives the
serial run's bits at the same threads.
"""

import contextlib
import functools
import json
import re
import sys
import threading

import numpy as np
import pytest
from models import spacecraft

from fe import ModelError
from reduction import coupled, distributed
from reduction import sweep as sweep_module
from reduction.cli import main
from reduction.factor import cpu_count, pinned_threads
from reduction.settings import settings_of
from reduction.study import full_order_sweep
from reduction.sweep import Sweep


@pytest.fixture(scope="module")
def craft():
    # rotor 726 DOFs: above the dense limit, so its start basis is its modes + attachments
    return spacecraft(30, clock=(0.0, 60.0, 120.0, 250.0), evaluate=[30.0, 195.0])


def _arrays(fo) -> dict:
    out = {"f": fo.frequencies_hz, "gain": fo.gain, "F_e_G": fo.F_e_G, "sel": fo.selected,
           "X": fo.X_targets, "scale": fo.gain_scale}
    if fo.modes.Phi is not None:
        out["Phi"] = fo.modes.Phi
    for pair, z in (fo.zeros or {}).items():
        out[f"zeros{pair}"] = z.omega2
    return out


def _same_bits(a, b) -> None:
    assert a.config == b.config and a.design == b.design
    A, B = _arrays(a), _arrays(b)
    assert A.keys() == B.keys()
    for k in A:
        assert np.array_equal(A[k], B[k]), f"{a.config}: {k} differs"


@pytest.mark.parametrize("solver", ["lanczos", "warm"])
def test_a_configuration_gives_the_same_bits_whatever_ran_before_it(craft, solver):
    s = settings_of(craft, {"eigensolver": solver})
    configs = [{"clock": c} for c in (0.0, 60.0, 120.0, 250.0)]
    with pinned_threads(1):
        forward = Sweep(craft, s, 4)
        ahead = [forward.full_order(c) for c in configs]
        backward = Sweep(craft, s, 4)
        behind = [backward.full_order(c) for c in reversed(configs)][::-1]
    for a, b in zip(ahead, behind, strict=True):
        _same_bits(a, b)
    if solver == "warm":  # warm-started from the synthesis, not Lanczos
        assert forward.start is not None and forward.start.info["rotor"]["modes"] > 0
        assert all(fo.modes.method == "subspace" for fo in ahead)


@pytest.mark.parametrize("solver", ["lanczos", "warm"])
def test_a_sweep_on_two_streams_gives_the_bits_of_one_stream_at_one_thread(craft, solver,
                                                                           monkeypatch):
    if cpu_count() < 2:
        pytest.skip("streams need two cores")
    s = settings_of(craft, {"eigensolver": solver})
    threads = []
    # every component "large": before the streams, its solves and its warm-start basis run side
    # by side with the others' (ComponentFactors.map), as the Galileo rotor's and stator's do
    monkeypatch.setattr(coupled, "_THREADED_FROM", 100)

    class Recorded(Sweep):
        def full_orders(self, configs, design=True, progress=None):
            threads.append((threading.current_thread().name, cpu_count()))
            return super().full_orders(configs, design, progress)

    factory = functools.partial(Recorded, group=2)
    jobs = [([{"clock": 0.0}], True)] * 2
    with pinned_threads(1):  # pinned: one group at a time, on this thread
        designs, evals, sweep = full_order_sweep(craft, s, sweep_factory=factory)
        assert sweep.stream_count(jobs) == 1
    assert {name for name, _ in threads} == {threading.current_thread().name}
    threads.clear()
    monkeypatch.setenv("EPA_SWEEP_STREAMS", "2")
    s_designs, s_evals, sweep = full_order_sweep(craft, s, sweep_factory=factory)
    # the 4 designs and 2 evaluations are 3 groups of 2, on two stream threads of one thread each
    assert len(threads) == 3 and all(name.startswith("sweep-stream") for name, _ in threads)
    assert {count for _, count in threads} == {1}
    for a, b in zip(designs + evals, s_designs + s_evals, strict=True):
        _same_bits(a, b)
    # the components were factorised before the streams, and the first configuration says so
    assert s_designs[0].timings_s["factorisation"] == sweep.factorisation_s > 0
    monkeypatch.setenv("EPA_SWEEP_STREAMS", "1")
    assert sweep.stream_count(jobs) == 1


def test_an_attachment_flexibility_that_fails_ahead_is_computed_again_by_its_reduction(
        craft, monkeypatch):
    """A failure of the work ahead (no memory beside the streams, say) is not the study's:
    the reduction computes the attachment flexibility itself, with the same result."""
    if cpu_count() < 2:
        pytest.skip("streams need two cores")
    from reduction import projection
    from reduction import study as st

    real, calls = projection.attachment_flexibility, []

    def flaky(system, name, F_a):
        calls.append((threading.current_thread().name, name))
        if threading.current_thread().name == "sweep-ahead":
            raise MemoryError("no room beside the streams")
        return real(system, name, F_a)

    over = {"methods": ["pa", "epa-component"]}  # (two: side by side, at one thread each)
    with pinned_threads(1):
        one = st.run_study(craft, over)
    monkeypatch.setattr(projection, "attachment_flexibility", flaky)
    monkeypatch.setenv("EPA_SWEEP_STREAMS", "2")
    two = st.run_study(craft, over)
    assert two.sweep._ahead_thread is not None
    assert {n for t, n in calls if t == "sweep-ahead"} == {"rotor", "stator"}
    assert {n for t, n in calls if t != "sweep-ahead"} == {"rotor", "stator"}
    for name, ca in one.models["epa-component"].components.items():
        assert np.array_equal(ca.V, two.models["epa-component"].components[name].V), name


def test_where_two_streams_of_its_groups_do_not_fit_two_of_smaller_groups_run(craft,
                                                                             monkeypatch):
    """Sweep.stream_plan: two streams of the lockstep groups where they fit, else of the
    largest smaller groups that do (the 1e6-DOF model on 24 GiB: two of 2), else one stream
    of the setting's groups; the halved groups give the bits of a serial run with them."""
    if cpu_count() < 2:
        pytest.skip("streams need two cores")
    monkeypatch.setenv("EPA_SWEEP_STREAMS", "2")
    s = settings_of(craft)
    sw = Sweep(craft, s, 6)
    assert sw.group == s.lockstep == 4
    per = craft.p * sweep_module.COLUMNS_IN_FLIGHT * 8 / sweep_module.STREAM_SHARE

    def available(nbytes):
        monkeypatch.setattr(sweep_module, "_available_bytes", lambda: int(nbytes))

    for nbytes, plan in ((2 * 4 * per + 8, (2, 4)), (2 * 4 * per - 8, (2, 2)),
                         (2 * 2 * per - 8, (2, 1)), (2 * per - 8, (1, 4))):
        available(nbytes)
        assert sw.stream_plan(6) == plan, nbytes / per
    with pinned_threads(1):
        assert sw.stream_plan(6) == (1, 4)
    available(2 * 4 * per - 8)
    two = full_order_sweep(craft, s)
    with pinned_threads(1):
        one = full_order_sweep(craft, s, sweep_factory=functools.partial(Sweep, group=2))
    for a, b in zip(one[0] + one[1], two[0] + two[1], strict=True):
        _same_bits(a, b)
    assert two[0][0].modes.info["lockstep"]["group"] == 2


def test_reductions_side_by_side_give_the_bits_of_one_at_a_time_at_one_thread(craft,
                                                                              monkeypatch):
    if cpu_count() < 2:
        pytest.skip("side by side needs two cores")
    from reduction import study as st

    over = {"methods": ["pa", "epa-system", "epa-component", "cb"]}
    names = []
    real = st.REDUCTORS["cb"]

    class Recorded(real):
        def reduce(self, *a, **k):
            names.append((threading.current_thread().name, cpu_count()))
            return super().reduce(*a, **k)

    monkeypatch.setitem(st.REDUCTORS, "cb", Recorded)
    from reduction import craig_bampton

    built, real_bases = [], craig_bampton.cb_bases

    def recorded_bases(*a, **k):
        built.append(threading.current_thread().name)
        return real_bases(*a, **k)

    monkeypatch.setattr(craig_bampton, "cb_bases", recorded_bases)
    with pinned_threads(1):
        one = st.run_study(craft, over)
    monkeypatch.setenv("EPA_SWEEP_STREAMS", "2")
    two = st.run_study(craft, over)
    assert names[0][0] == threading.current_thread().name
    assert names[1][0].startswith("reduce") and names[1][1] == 1  # beside the others
    # Craig-Bampton's bases need the sweep's factorisations and warm start only: on two
    # streams they were built ahead, beside the configurations (the same bits below)
    assert built == [threading.current_thread().name, "sweep-ahead"]
    # the component-level attachment flexibilities were computed ahead, beside the warm start
    # (one MKL thread of its own): the bits of one reduction at one thread all the same
    assert one.sweep._ahead_thread is None and two.sweep._ahead_thread is not None
    assert sorted(two.sweep.ahead) == ["rotor", "stator"]
    for m in over["methods"]:
        a, b = one.models[m], two.models[m]
        assert a.components.keys() == b.components.keys()
        for name, ca in a.components.items():
            cb = b.components[name]
            assert np.array_equal(ca.K, cb.K) and np.array_equal(ca.M, cb.M), (m, name)
            assert np.array_equal(ca.V, cb.V), (m, name)


def test_reductions_side_by_side_when_two_and_their_factorisations_fit(craft, monkeypatch):
    """The reductions' memory rule: two of them, each with REDUCTION_COLUMNS dense columns and
    one factorisation of the largest component (the sweep's factor size, 30% working memory),
    side by side when that fits in REDUCTION_SHARE of the available memory; the
    configurations' rule (COLUMNS_IN_FLIGHT columns each in STREAM_SHARE of it) before any
    factorisation."""
    if cpu_count() < 2:
        pytest.skip("side by side needs two cores")
    monkeypatch.setenv("EPA_SWEEP_STREAMS", "2")
    sw = Sweep(craft, settings_of(craft), 4)

    def available(nbytes):
        monkeypatch.setattr(sweep_module, "_available_bytes", lambda: int(nbytes))

    # no factor size known yet: two of COLUMNS_IN_FLIGHT columns in STREAM_SHARE of it
    half = 2 * craft.p * sweep_module.COLUMNS_IN_FLIGHT * 8 / sweep_module.STREAM_SHARE
    for nbytes, k in ((half + 8, 2), (half - 8, 1)):
        available(nbytes)
        assert sw.side_by_side(4) == k
    sw.factor_bytes = 1e9
    need = 2 * (craft.p * sweep_module.REDUCTION_COLUMNS * 8 + 1.3 * 1e9)
    for nbytes, k in ((need / sweep_module.REDUCTION_SHARE + 8, 2),
                      (need / sweep_module.REDUCTION_SHARE - 8, 1)):
        available(nbytes)
        assert sw.side_by_side(4) == k
    available(1e15)
    with pinned_threads(1):
        assert sw.side_by_side(4) == 1
    assert sw.side_by_side(1) == 1


@pytest.mark.parametrize("solver", ["lanczos", "warm"])
def test_dask_sweep_with_two_workers_is_bit_identical_to_the_serial_run(craft, solver):
    pytest.importorskip("distributed")
    s = settings_of(craft, {"eigensolver": solver})
    # groups of 2 (statics and zeros in lockstep): the 4 designs are two tasks, one per worker
    with pinned_threads(1):
        designs, evals, _ = full_order_sweep(craft, s,
                                             sweep_factory=functools.partial(Sweep, group=2))
    with distributed.cluster(workers=2, threads=1) as client:
        factory = functools.partial(distributed.DaskSweep, client=client, group=2,
                                    recipe=distributed.SystemRecipe.of(craft), threads=1)
        d_designs, d_evals, sweep = full_order_sweep(craft, s, sweep_factory=factory)
        assert len(client.scheduler_info()["workers"]) == 2
    assert [fo.config for fo in d_designs + d_evals] == [fo.config for fo in designs + evals]
    for a, b in zip(designs + evals, d_designs + d_evals, strict=True):
        _same_bits(a, b)
        assert a.modes.info["lockstep"] == b.modes.info["lockstep"] == {
            "group": 2, "batches": a.modes.info["lockstep"]["batches"]}
    assert sweep.shift is not None and sweep.shift < 0  # fixed by the driver


def test_missing_dask_is_an_error_naming_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed -> ImportError
    with pytest.raises(ModelError, match=r"epa-reduction\[dask\]"), \
            distributed.cluster(workers=2):
        pass


def test_system_recipe_rebuilds_from_a_function_or_ships_the_system(craft):
    assert distributed.SystemRecipe.of(craft)() is craft
    built = distributed.SystemRecipe(spacecraft, (8,))()
    assert built.p == spacecraft(8).p


@pytest.fixture(scope="module")
def paper_model(tmp_path_factory):
    d = tmp_path_factory.mktemp("galileo-paper")
    assert main(["galileo", "--size", "paper", "--write-model", str(d)]) == 0
    text = (d / "system.toml").read_text()
    text = re.sub(r"clock = \[[^\]]*\]", "clock = [0.0, 120.0, 240.0]", text, count=1)
    text = re.sub(r"evaluate = \[[^\]]*\]", "evaluate = [60.0]", text, count=1)
    (d / "system.toml").write_text(text)
    return d / "system.toml"


def test_epa_reduce_with_workers_writes_the_serial_results(paper_model, tmp_path):
    pytest.importorskip("distributed")
    runs = {}
    for name, extra in (("serial", []), ("dask", ["--workers", "2"])):
        out = tmp_path / name
        assert main(["reduce", str(paper_model), "--out", str(out), "--no-plots", "--threads",
                     "1", *extra]) == 0
        runs[name] = json.loads((out / "summary.json").read_text())["results"]
    assert [r["at"] for r in runs["dask"]] == [r["at"] for r in runs["serial"]]
    for a, b in zip(runs["serial"], runs["dask"], strict=True):
        assert a["full"] == b["full"]  # every full-order number, to the last bit


def test_epa_reduce_threads_beyond_the_cores_are_the_cores_with_a_warning(paper_model,
                                                                         tmp_path, capsys,
                                                                         monkeypatch):
    """More threads than cores only oversubscribe them: the cores' count, and a warning."""
    from reduction import factor

    seen, original = [], factor.pinned_threads

    def recorded(n):
        seen.append(n)
        return original(n)

    monkeypatch.setattr(factor, "pinned_threads", recorded)
    out = tmp_path / "o"
    assert main(["reduce", str(paper_model), "--out", str(out), "--no-plots", "--methods",
                 "pa", "--threads", "100000"]) == 0
    err = capsys.readouterr().err
    assert f"--threads 100000: this machine has {cpu_count()} core(s); using {cpu_count()}" \
        in err
    assert seen and seen[0] == cpu_count()
    assert (out / "summary.json").exists()


def test_epa_reduce_workers_beyond_the_cores_are_the_cores_with_a_warning(paper_model,
                                                                         tmp_path, capsys,
                                                                         monkeypatch):
    """--workers 1000000000 ran the machine out of memory (each worker loads the model): the
    cores' count of local workers, and a warning, before any cluster starts."""
    from reduction import distributed

    seen = []

    @contextlib.contextmanager
    def recorded(workers, scheduler, threads, progress=None):
        seen.append(workers)
        raise distributed.ModelError("stop here")
        yield  # pragma: no cover

    monkeypatch.setattr(distributed, "cluster", recorded)
    code = main(["reduce", str(paper_model), "--out", str(tmp_path / "o"), "--no-plots",
                 "--workers", "1000000000"])
    err = capsys.readouterr().err
    assert code == 2 and "stop here" in err
    assert f"--workers 1000000000: this machine has {cpu_count()} core(s); using " \
           f"{cpu_count()}" in err
    assert seen == [cpu_count()]


def test_epa_reduce_workers_without_dask_is_an_input_error(paper_model, tmp_path, monkeypatch,
                                                          capsys):
    monkeypatch.setitem(sys.modules, "distributed", None)
    code = main(["reduce", str(paper_model), "--out", str(tmp_path / "o"), "--workers", "2"])
    assert code == 2
    assert "pip install 'epa-reduction[dask]'" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def _serve(answer):
    """A TCP service on a free local port, on a daemon thread: each connection gets ``answer``
    (bytes, then closed) or, with ``None``, is held open without a word."""
    import socket

    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(8)
    held = []

    def run():
        while True:
            conn, _ = srv.accept()
            if answer is None:
                held.append(conn)
            else:
                conn.recv(4096)
                conn.sendall(answer)
                conn.close()

    threading.Thread(target=run, daemon=True).start()
    return f"tcp://127.0.0.1:{srv.getsockname()[1]}"


@pytest.mark.parametrize("answer, message", [
    (None, r"no answer 3 s after connecting: not a Dask scheduler"),
    (b"HTTP/1.1 400 Bad Request\r\nContent-Length: 0\r\n\r\n",
     r"answers, but not as a Dask scheduler \("),
], ids=["silent", "http"])
def test_a_scheduler_address_of_another_service_is_an_input_error_not_a_hang(
        tmp_path, capsys, monkeypatch, answer, message):
    """A port that accepts and never answers hung `epa reduce --scheduler` for good; a web
    server's reply was read as a 3 EiB frame (an internal MemoryError, exit 3)."""
    pytest.importorskip("distributed")
    import dask
    from arm import write_arm

    monkeypatch.setitem(dask.config.config["distributed"]["comm"]["timeouts"], "connect", "1s")
    address = _serve(answer)
    system = write_arm(tmp_path / "model")
    code = main(["reduce", str(system), "--out", str(tmp_path / "out"), "--scheduler", address])
    err = capsys.readouterr().err
    assert code == 2 and not (tmp_path / "out").exists(), err
    assert err.startswith(f"epa: error: --scheduler {address}: ") and re.search(message, err), err


def test_a_running_scheduler_passes_the_check_and_a_worker_is_named():
    distributed_ = pytest.importorskip("distributed")
    with distributed_.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                   dashboard_address=None) as lc:
        distributed._check_scheduler(lc.scheduler_address)
        worker = next(iter(lc.scheduler_info["workers"]))
        with pytest.raises(ModelError, match=r"answers as a Dask Worker, not a scheduler"):
            distributed._check_scheduler(worker)


def test_a_task_lost_with_its_cluster_is_an_error_naming_the_cluster():
    """The scheduler gone mid-run was 'epa: internal error: FutureCancelledError ... a bug in
    epa' (exit 3); a task's own error still comes as raised on the worker."""
    pytest.importorskip("distributed")
    from types import SimpleNamespace

    from distributed.client import FutureCancelledError

    def future(error):
        def result():
            raise error
        return SimpleNamespace(result=result)

    driver = SimpleNamespace(client=SimpleNamespace(scheduler=SimpleNamespace(
        address="tcp://10.0.0.5:8786")))
    lost = FutureCancelledError("x", reason="scheduler-connection-lost")
    with pytest.raises(ModelError, match=r"the Dask cluster tcp://10.0.0.5:8786 lost a "
                                         r"configuration's task \(FutureCancelledError"):
        distributed.DaskSweep._result(driver, future(lost))
    with pytest.raises(ModelError, match=r"bad input on a worker"):
        distributed.DaskSweep._result(driver, future(ModelError("bad input on a worker")))


def test_a_scheduler_without_workers_is_given_time_then_an_error_naming_the_wait(
        tmp_path, capsys, monkeypatch):
    """A running scheduler without a worker gave Dask's 'No valid workers found' after 30 s,
    naming nothing (fuzz round 8): the wait is said, and so is its end (EPA_WORKER_WAIT)."""
    distributed_ = pytest.importorskip("distributed")
    from arm import write_arm

    system = write_arm(tmp_path / "model")
    with distributed_.LocalCluster(n_workers=0, processes=False,
                                   dashboard_address=None) as lc:
        monkeypatch.setenv("EPA_WORKER_WAIT", "0.5")
        code = main(["reduce", str(system), "--out", str(tmp_path / "out"), "--scheduler",
                     lc.scheduler_address])
    err = capsys.readouterr().err
    assert code == 2 and not (tmp_path / "out").exists(), err
    assert "waiting up to 0.5 s for one (EPA_WORKER_WAIT)" in err, err
    assert (f"epa: error: --scheduler {lc.scheduler_address}: no worker joined the scheduler "
            "within 0.5 s") in err, err
    for bad in ("-1", "abc", "inf"):
        monkeypatch.setenv("EPA_WORKER_WAIT", bad)
        assert main(["reduce", str(system), "--out", str(tmp_path / "out")]) == 2
        assert f"EPA_WORKER_WAIT='{bad}': expected a number of seconds >= 0" in \
            capsys.readouterr().err


def test_a_system_file_recipe_builds_from_any_working_folder(tmp_path, monkeypatch):
    """A worker started in another folder (dask-jobqueue's, `dask worker` run elsewhere) had
    'system file not found' for a relative path that exists where `epa reduce` ran (fuzz
    round 15): the recipe carries the absolute path."""
    from arm import write_arm

    from reduction import read_system
    from reduction.distributed import SystemRecipe

    path = write_arm(tmp_path / "model")
    monkeypatch.chdir(tmp_path)
    recipe = SystemRecipe.of_file(path.relative_to(tmp_path))
    monkeypatch.chdir(tmp_path.parent)
    assert recipe().components.keys() == read_system(path).components.keys()


def test_a_worker_refuses_a_system_file_edited_after_the_driver_read_it(tmp_path):
    """A component file edited a second after `epa reduce --workers 2` started: the workers
    rebuilt the edited model, the driver reduced the original, and the output mixed the two
    (kept-mode errors of 6e-2), exit 0 (fuzz round 15). The recipe carries the driver's
    SHA-256 of every file, and a worker whose files differ stops, naming the file."""
    from arm import write_arm

    from reduction import read_system
    from reduction.distributed import SystemRecipe

    path = write_arm(tmp_path / "model")
    system = read_system(path)
    recipe = SystemRecipe.of_file(path, system.file_sha256)
    assert recipe().components.keys() == system.components.keys()  # unchanged: builds
    link = path.parent / "link1.toml"
    link.write_text(link.read_text() + "\n# edited\n")
    with pytest.raises(ModelError, match=r"link1.toml: changed during the run \(its SHA-256 "
                                         r"is not the one epa read at the start"):
        recipe()


def test_craig_bampton_is_built_ahead_only_for_a_model_small_beside_the_memory(craft,
                                                                               monkeypatch):
    """Craig-Bampton's bases beside the streams add their interior modes and solves to the
    streams' groups, which are sized to the memory available when they start: built ahead
    only where the study's estimate is at most CB_AHEAD_SHARE of the memory available, else in
    its reduction (the attachment flexibilities still ahead)."""
    if cpu_count() < 2:
        pytest.skip("streams need two cores")
    from reduction import craig_bampton
    from reduction import study as st
    from reduction.sweep import STUDY_BYTES_PER_DOF

    built, real_bases = [], craig_bampton.cb_bases

    def recorded_bases(*a, **k):
        built.append(threading.current_thread().name)
        return real_bases(*a, **k)

    monkeypatch.setattr(craig_bampton, "cb_bases", recorded_bases)
    monkeypatch.setenv("EPA_SWEEP_STREAMS", "2")
    edge = craft.p * STUDY_BYTES_PER_DOF / sweep_module.CB_AHEAD_SHARE
    over = {"methods": ["epa-component", "cb"]}
    for free, where in ((edge * 1.01, "sweep-ahead"), (edge * 0.99, "reduce")):
        monkeypatch.setattr(sweep_module, "_available_bytes", lambda free=free: int(free))
        built.clear()
        s = st.run_study(craft, over)
        assert len(built) == 1 and built[0].startswith(where), (free, built)
        assert s.sweep._ahead_thread is not None  # (the attachment flexibilities: ahead)
