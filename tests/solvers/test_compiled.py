"""The compiled-NLP cache: keys, fallback without a compiler, identical optima."""

from __future__ import annotations

import contextlib
import dataclasses
import os
import subprocess
import sys
import time

import numpy as np
import pytest

from sstopt.ascent import ascent_problem
from sstopt.config.loader import load_case
from sstopt.problem.brachistochrone import brachistochrone_problem as brachistochrone
from sstopt.solvers import background, compiled
from sstopt.solvers.collocation import RadauMesh, clear_cache, transcribe

pytestmark = pytest.mark.skipif(compiled.compiler_identity(compiled.compiler()) is None,
                                reason="no C compiler")


@pytest.fixture
def cache(tmp_path, monkeypatch):
    """A private cache directory; the in-process transcription cache is emptied around."""
    monkeypatch.setenv("SSTOPT_CACHE_DIR", str(tmp_path))
    clear_cache()
    background.reset_accounting()    # the jobs of another cache
    yield tmp_path
    clear_cache()


def _key(problem, intervals=4, degree=3):
    tr = transcribe(problem, RadauMesh.uniform(intervals, degree), compile_mode="cached")
    return tr.stats["compile"]["key"]


def test_key_changes_with_structure_scales_and_mesh(cache):
    pr = brachistochrone()
    k0 = _key(pr)
    assert _key(pr) == k0                                   # deterministic
    assert _key(dataclasses.replace(pr, structure_key=None)) == k0   # the graph decides
    assert _key(pr, intervals=5) != k0
    assert _key(pr, degree=4) != k0
    scaled = dataclasses.replace(pr, x_scale=[2.0 * s for s in pr.x_scale],
                                 structure_key=("other",))
    assert _key(scaled) != k0
    slow = dataclasses.replace(pr, tf_guess=2.0 * pr.tf_guess, structure_key=("other2",))
    assert _key(slow) != k0


def test_key_covers_compiler_and_casadi_version(monkeypatch):
    base = compiled.cache_key("graph", "cc 1")
    assert compiled.cache_key("graph", "cc 2") != base
    assert compiled.cache_key("graph2", "cc 1") != base
    monkeypatch.setattr(compiled, "CFLAGS", ("-O2", "-fPIC", "-shared"))
    assert compiled.cache_key("graph", "cc 1") != base
    monkeypatch.setattr(compiled.ca, "__version__", "0.0.0")
    assert compiled.cache_key("graph", "cc 1") != base


def test_fallback_without_compiler(cache, monkeypatch):
    monkeypatch.setenv("SSTOPT_CC", "no-such-compiler-sstopt")
    pr = brachistochrone()
    tr = transcribe(pr, RadauMesh.uniform(6, 3), compile_mode="sync")
    assert not tr.stats["compile"]["compiled"]
    assert tr.stats["compile"]["reason"] == "no C compiler"
    res = tr.solve(tr.pack(pr.initial_guess()))
    assert res.success
    assert not list(cache.glob("nlp/*.so"))


def test_off_by_environment(cache, monkeypatch):
    monkeypatch.setenv("SSTOPT_COMPILE", "off")
    tr = transcribe(brachistochrone(), RadauMesh.uniform(6, 3))
    assert tr.stats["compile"] == {"compiled": False, "mode": "off",
                                   "reason": "compilation off"}


def test_compiled_and_symbolic_optima_identical(cache):
    """One 8-interval ascent NLP solved both ways from the energy-state guess."""
    pr = ascent_problem(load_case("baseline"))
    mesh = RadauMesh.uniform(8, 5)
    sym = transcribe(pr, mesh, compile_mode="off")
    comp = transcribe(pr, mesh, compile_mode="sync")
    assert comp.stats["compile"]["compiled"], comp.stats["compile"]
    assert not sym.stats["compile"]["compiled"]
    so = compiled.object_path(comp.stats["compile"]["key"])
    assert so.exists() and so.with_suffix(".json").exists()
    w0 = sym.pack(pr.initial_guess())
    a, b = sym.solve(w0), comp.solve(w0)
    assert a.success and b.success
    assert abs(a.objective - b.objective) < 1e-10
    assert np.max(np.abs(a.w - b.w)) < 1e-8
    # A new process would load the object: the same key finds it without compiling.
    clear_cache()
    again = transcribe(pr, mesh, compile_mode="cached")
    assert again.stats["compile"]["compiled"] and "compile_s" not in again.stats["compile"]


def test_async_queues_and_background_compiles(cache, monkeypatch):
    started = []
    monkeypatch.setattr(background, "_spawn_worker", started.append)
    pr = brachistochrone()
    mesh = RadauMesh.uniform(3, 3)
    tr = transcribe(pr, mesh, compile_mode="async")
    info = tr.stats["compile"]
    assert not info["compiled"] and info["queued"]
    assert started == ["sstopt.solvers.compiled"]
    assert (cache / "compiling.lock").exists()
    compiled._drain_queue()                     # what the background process runs
    assert compiled.object_path(info["key"]).exists()
    assert not (cache / "compiling.lock").exists()
    # the in-process transcription switches to the compiled functions on its next use
    tr2 = transcribe(pr, mesh, compile_mode="async")
    assert tr2.stats["compile"]["compiled"]
    assert tr2.solve(tr2.pack(pr.initial_guess())).success


def _fake_compiler(path, version: str):
    path.write_text(f"#!/bin/sh\necho 'fakecc {version}'\n")
    path.chmod(0o755)


def test_compiler_identity_is_remembered_by_the_compiler_files_stamp(cache, monkeypatch):
    """A fresh process reads ``cc --version`` from the cache; a changed compiler is run again."""
    cc = cache / "fakecc"
    _fake_compiler(cc, "1.0")
    compiled.compiler_identity.cache_clear()
    try:
        first = compiled.compiler_identity(str(cc))
        assert first == f"{cc}: fakecc 1.0"
        assert (cache / compiled.IDENTITIES_FILE).exists()
        compiled.compiler_identity.cache_clear()        # as a fresh process

        def no_run(*args, **kwargs):
            raise AssertionError("cc --version was run although its answer is remembered")

        with monkeypatch.context() as m:
            m.setattr(subprocess, "run", no_run)
            assert compiled.compiler_identity(str(cc)) == first
        _fake_compiler(cc, "2.0.1")                     # upgraded in place: a new stamp
        compiled.compiler_identity.cache_clear()
        assert compiled.compiler_identity(str(cc)) == f"{cc}: fakecc 2.0.1"
    finally:
        compiled.compiler_identity.cache_clear()


def test_an_nlp_too_large_to_pay_back_is_not_queued(cache, monkeypatch):
    started = []
    monkeypatch.setattr(background, "_spawn_worker", started.append)
    monkeypatch.setattr(compiled, "COMPILE_MAX_BYTES", 1000)
    info = transcribe(brachistochrone(), RadauMesh.uniform(3, 3),
                      compile_mode="async").stats["compile"]
    assert info["size"] > 1000
    assert not info["compiled"] and "queued" not in info
    assert "would not pay" in info["reason"]
    assert started == [] and not list(cache.glob("queue/*"))


def _dead_pid() -> int:
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


def test_a_job_whose_owners_have_gone_is_dropped_unrun(cache, monkeypatch):
    monkeypatch.setattr(background, "_spawn_worker", lambda module, *args: None)
    tr = transcribe(brachistochrone(), RadauMesh.uniform(3, 3), compile_mode="async")
    key = tr.stats["compile"]["key"]
    queue = cache / "queue"
    owner = queue / f"{key}.{os.getpid()}.owner"
    assert owner.exists()
    owner.rename(queue / f"{key}.{_dead_pid()}.owner")     # the asking process has exited
    ran = []
    background.drain(queue, cache / "compiling.lock", lambda job, alive: ran.append(job))
    assert ran == []
    assert not list(queue.iterdir())
    assert not compiled.object_path(key).exists()


def test_the_worker_runs_at_idle_priority():
    code = ("import os; from sstopt.solvers import background; background.lower_priority(); "
            "print(os.sched_getscheduler(0) == os.SCHED_IDLE or os.nice(0) == 19)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, timeout=60)
    assert out.stdout.strip() == "True"


def test_a_job_is_promoted_once_its_symbolic_solves_have_cost_what_compiling_does(
        cache, monkeypatch):
    """The accounting of :func:`compiled.note_use`, and the two workers' shares of the queue."""
    started = []
    monkeypatch.setattr(background, "_spawn_worker", lambda *a: started.append(a))
    info = transcribe(brachistochrone(), RadauMesh.uniform(3, 3),
                      compile_mode="async").stats["compile"]
    key, queue = info["key"], cache / "queue"
    assert started == [("sstopt.solvers.compiled",)]
    cost = background.compile_cost_s(info["size"])
    assert cost > background.COMPILE_S_FIXED
    # solves whose savings (SAVED_FRACTION of their CPU) stay below the cost: idle priority
    assert not compiled.note_use(info, 0.9 * cost / compiled.SAVED_FRACTION)
    assert not background.promoted(queue, key) and len(started) == 1
    ran = []
    assert compiled.note_use(info, 0.2 * cost / compiled.SAVED_FRACTION)   # now it pays
    assert info["promoted"] and background.promoted(queue, key)
    assert started[-1] == ("sstopt.solvers.compiled", "--pays")
    assert background.pays_lock(cache / "compiling.lock").exists()
    assert not compiled.note_use(info, 100.0)                              # once only
    # the idle worker leaves a promoted job alone (not dropped), the other one runs it
    background.drain(queue, cache / "compiling.lock", lambda job, alive: ran.append("idle"))
    assert ran == [] and (queue / f"{key}.casadi").exists()
    background.drain(queue, cache / "compiling.lock",
                     lambda job, alive: ran.append(alive()), pays=True)
    assert ran == [True] and not list(queue.iterdir())


_SLOW_CC = """#!/bin/sh
if [ "$1" = --version ]; then echo 'slowcc 1'; exit 0; fi
echo $$ >> {log}
sleep 120
"""


def _policy(pid: int) -> int:
    return os.sched_getscheduler(pid)


def test_the_workers_share_the_callers_session_and_a_promoted_job_leaves_idle_priority(
        cache, monkeypatch):
    """The workers and compilers: their own process group, the caller's session (a new session
    is a new scheduling autogroup, which SCHED_IDLE does not yield to); a promoted job is taken
    from the idle compiler and compiled at the normal priority."""
    log = cache / "cc.pids"
    cc = cache / "slowcc"
    cc.write_text(_SLOW_CC.format(log=log))
    cc.chmod(0o755)
    monkeypatch.setenv("SSTOPT_CC", str(cc))
    compiled.compiler_identity.cache_clear()
    lock = cache / "compiling.lock"
    try:
        info = transcribe(brachistochrone(), RadauMesh.uniform(3, 3),
                          compile_mode="async").stats["compile"]
        assert info["queued"]
        assert _wait_for(lambda: log.exists() and log.read_text().strip(), 120)
        idle_cc = int(log.read_text().split()[0])
        worker = int(lock.read_text())
        for pid in (worker, idle_cc):
            assert os.getsid(pid) == os.getsid(0)               # the caller's session
            assert os.getpgid(pid) == pid != os.getpgid(0)      # a group of its own
            assert _policy(pid) == os.SCHED_IDLE
        monkeypatch.setattr(background, "COMPILE_S_FIXED", 0.0)
        monkeypatch.setattr(background, "COMPILE_S_PER_CHAR", 0.0)
        assert compiled.note_use(info, 1.0)
        assert _wait_for(lambda: len(log.read_text().split()) == 2, 120)
        pays_cc = int(log.read_text().split()[1])
        assert _wait_for(lambda: _gone(idle_cc), 30)           # the idle compile was dropped
        assert _policy(pays_cc) == os.SCHED_OTHER
        assert os.getsid(pays_cc) == os.getsid(0) and os.getpgid(pays_cc) == pays_cc
        assert (cache / "queue" / f"{info['key']}.casadi").exists()
    finally:
        for f in (cache / "queue").glob("*.owner"):
            f.unlink()                                          # no owner: the workers stop
        assert _wait_for(lambda: not lock.exists(), 30)
        assert _wait_for(lambda: not background.pays_lock(lock).exists(), 30)
        compiled.compiler_identity.cache_clear()


_OWNER = """
import sys
from sstopt.problem.brachistochrone import brachistochrone_problem
from sstopt.solvers.collocation import RadauMesh, transcribe
info = transcribe(brachistochrone_problem(), RadauMesh.uniform(3, 3),
                  compile_mode="async").stats["compile"]
print(info.get("queued"), flush=True)
sys.stdin.read()
"""


def _wait_for(predicate, timeout: float) -> bool:
    t_end = time.monotonic() + timeout
    while time.monotonic() < t_end:
        if predicate():
            return True
        time.sleep(0.1)
    return predicate()


def _gone(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    return background._start_time(pid) is None


def test_the_compiler_stops_when_the_last_process_that_asked_has_gone(cache):
    """Two owners of one job: the first exits (the compile goes on), the second exits (it stops)."""
    mark, child = cache / "cc.pid", cache / "cc1.pid"
    cc = cache / "slowcc"
    # a driver that runs its work in a child, as cc runs cc1, as and ld
    cc.write_text(f"#!/bin/sh\nif [ \"$1\" = --version ]; then echo 'slowcc 1'; exit 0; fi\n"
                  f"sleep 120 &\necho $! > {child}\necho $$ > {mark}\nwait\n")
    cc.chmod(0o755)
    env = {**os.environ, "SSTOPT_CACHE_DIR": str(cache), "SSTOPT_CC": str(cc)}
    (cache / "compiling.lock").touch()           # the owners then start no worker themselves
    owners = []
    try:
        for _ in range(2):
            owners.append(subprocess.Popen([sys.executable, "-c", _OWNER], env=env, text=True,
                                           stdin=subprocess.PIPE, stdout=subprocess.PIPE))
            assert owners[-1].stdout.readline().strip() == "True"
        worker = subprocess.Popen([sys.executable, "-c", "from sstopt.solvers import compiled; "
                                   "compiled._drain_queue()"], env=env)
        assert _wait_for(lambda: mark.exists() and mark.read_text().strip(), 120)
        cc_pid, cc1_pid = int(mark.read_text()), int(child.read_text())
        owners[0].stdin.close()
        owners[0].wait(timeout=60)
        time.sleep(3 * background.OWNER_POLL_S + 0.5)
        assert worker.poll() is None and not _gone(cc_pid)      # the other owner still waits
        assert not _gone(cc1_pid)
        owners[1].stdin.close()
        owners[1].wait(timeout=60)
        assert worker.wait(timeout=30) == 0
        assert _wait_for(lambda: _gone(cc_pid), 10)
        assert _wait_for(lambda: _gone(cc1_pid), 10)            # and its child with it
        assert not list(cache.glob("queue/*")), list(cache.glob("queue/*"))
        assert not list(cache.glob("nlp/*.so")) and not list(cache.glob("nlp/*.failed"))
        assert not (cache / "compiling.lock").exists()
    finally:
        for p in owners:
            p.kill()
        for f in (mark, child):
            if f.exists() and f.read_text().strip():
                with contextlib.suppress(ProcessLookupError):
                    os.kill(int(f.read_text()), 9)


def test_a_later_symbolic_solver_of_an_nlp_reuses_the_first_ones_derivatives(cache):
    """The warm-start variant built with the cold one's derivative functions iterates exactly
    as one that derives its own (the same functions)."""
    pr = brachistochrone()
    mesh = RadauMesh.uniform(6, 3)
    tr = transcribe(pr, mesh, compile_mode="off")
    cold = tr.solve(tr.pack(pr.initial_guess()))
    assert cold.success
    shared = tr.stats["derivatives"]
    assert set(shared) == set(compiled.DERIVATIVES)
    warm_args = dict(start="primal-dual", lam_w0=cold.lam_w, lam_g0=cold.lam_g)
    w1 = cold.w * (1 + 1e-3)
    with_shared = tr.solve(w1, **warm_args)
    assert tr.stats["derivatives"] is shared
    clear_cache()
    own = transcribe(pr, mesh, compile_mode="off")
    alone = own.solve(w1, **warm_args)                # this NLP's first solver: derives its own
    assert own.stats["derivatives"] is not shared
    assert with_shared.iterations == alone.iterations > 0
    np.testing.assert_array_equal(with_shared.w, alone.w)
    np.testing.assert_array_equal(with_shared.lam_g, alone.lam_g)


def test_the_savings_add_up_over_processes_until_compiling_pays(cache, monkeypatch):
    """Each process's symbolic solves add to the job's ``.saved``; a later process promotes it."""
    started = []
    monkeypatch.setattr(background, "_spawn_worker", lambda *a: started.append(a))
    pr, mesh = brachistochrone(), RadauMesh.uniform(3, 3)
    info = transcribe(pr, mesh, compile_mode="async").stats["compile"]
    key, queue = info["key"], cache / "queue"
    share = 0.6 * background.compile_cost_s(info["size"]) / compiled.SAVED_FRACTION
    assert not compiled.note_use(info, share)                   # the first run: not yet
    saved = float((queue / f"{key}{background.SAVED}").read_text())
    assert saved == pytest.approx(0.6 * background.compile_cost_s(info["size"]))
    background.reset_accounting()                                 # as a new process
    clear_cache()
    info = transcribe(pr, mesh, compile_mode="async").stats["compile"]
    assert compiled.note_use(info, share)                       # its share completes the cost
    assert background.promoted(queue, key) and started[-1][-1] == "--pays"
    background.drain(queue, cache / "compiling.lock",
                     lambda job, alive: None, pays=True)          # compiled: nothing to count
    assert not (queue / f"{key}{background.SAVED}").exists()


def test_processes_that_share_a_job_share_its_cost(cache, monkeypatch):
    """With two owners (a sweep's two workers) half the cost in one of them promotes the job."""
    monkeypatch.setattr(background, "_spawn_worker", lambda *a: None)
    info = transcribe(brachistochrone(), RadauMesh.uniform(3, 3),
                      compile_mode="async").stats["compile"]
    key, queue = info["key"], cache / "queue"
    other = os.getppid()                                          # a live process
    (queue / f"{key}.{other}.owner").write_text(background._start_time(other) or "")
    half = 0.55 * background.compile_cost_s(info["size"]) / compiled.SAVED_FRACTION
    assert compiled.note_use(info, half)
    assert background.promoted(queue, key)


def test_the_queue_is_looked_at_once_per_step_of_the_savings(cache, monkeypatch):
    """Between two looks (owners counted, ``.saved`` written) the savings grow by
    ``LOOK_STEP`` of the compile cost: small evaluations do not scan the queue each time."""
    monkeypatch.setattr(background, "_spawn_worker", lambda *a: None)
    info = transcribe(brachistochrone(), RadauMesh.uniform(3, 3),
                      compile_mode="async").stats["compile"]
    key, queue = info["key"], cache / "queue"
    saved_file = queue / f"{key}{background.SAVED}"
    cost = background.compile_cost_s(info["size"])
    tiny = 0.1 * background.LOOK_STEP * cost / compiled.SAVED_FRACTION
    assert not compiled.note_use(info, tiny)                     # the first call looks
    first = float(saved_file.read_text())
    assert first == pytest.approx(0.1 * background.LOOK_STEP * cost)
    for _ in range(5):
        assert not compiled.note_use(info, tiny)
    assert float(saved_file.read_text()) == first                # not looked at meanwhile
    for _ in range(6):
        assert not compiled.note_use(info, tiny)                 # the step is passed
    assert float(saved_file.read_text()) > 1.0 * background.LOOK_STEP * cost
