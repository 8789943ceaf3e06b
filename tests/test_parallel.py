"""The process-pool workers run one BLAS / OpenMP / torch thread each, and start preloaded."""

from __future__ import annotations

import sys

from sa_arm.parallel import map_jobs

sys.path.insert(0, __file__.rsplit("/", 1)[0])


def test_pool_workers_use_one_thread_per_library() -> None:
    from _thread_probe import thread_counts

    jobs = [0, 1, 2, 3]
    for counts in map_jobs(thread_counts, jobs, backend="process", workers=2, progress=False):
        assert counts["torch"] == 1
        # threadpoolctl reads the thread count from the loaded libraries themselves.
        assert counts, "no thread pool reported"
        assert all(n == 1 for n in counts.values()), counts


def test_pool_workers_start_with_the_preloaded_modules() -> None:
    """Workers fork from a forkserver that imported :data:`WORKER_PRELOAD` once (and with it
    torch and mujoco), so no pool pays those imports again."""
    from _thread_probe import loaded_modules

    from sa_arm.parallel import WORKER_PRELOAD

    # _init_worker imports torch itself; these it does not
    names = [n for n in WORKER_PRELOAD if n != "torch"] + ["mujoco", "mink", "sa_arm.policy.motion"]
    jobs = [names, names]
    for loaded in map_jobs(loaded_modules, jobs, backend="process", workers=2, progress=False):
        assert loaded == [True] * len(names), dict(zip(names, loaded))


def test_a_script_without_a_main_guard_gets_told_to_add_one(tmp_path) -> None:
    """The pool's workers import the caller's script; without the guard each would start its
    own pool while importing. The caller gets the reason, not a bare BrokenProcessPool."""
    import subprocess

    script = tmp_path / "no_guard.py"
    script.write_text(
        "from sa_arm.parallel import map_jobs\n"
        "print(map_jobs(abs, [-1, -2, -3], backend='process', workers=2, progress=False))\n"
    )
    proc = subprocess.run(
        [sys.executable, str(script)], capture_output=True, text=True, timeout=300, cwd=tmp_path
    )
    assert proc.returncode == 1
    # the error is the last traceback line (a resource_tracker warning may follow it)
    errors = [x for x in proc.stderr.splitlines() if x.startswith("RuntimeError: ")]
    assert errors[-1].startswith("RuntimeError: a worker process died")
    assert 'put the calls under `if __name__ == "__main__":`' in errors[-1]
    guarded = tmp_path / "guarded.py"
    guarded.write_text(
        "from sa_arm.parallel import map_jobs\n"
        "if __name__ == '__main__':\n"
        "    print(map_jobs(abs, [-1, -2, -3], backend='process', workers=2, progress=False))\n"
    )
    out = subprocess.run(
        [sys.executable, str(guarded)], capture_output=True, text=True, timeout=300, cwd=tmp_path
    )
    assert out.returncode == 0 and out.stdout.strip() == "[1, 2, 3]"


def test_the_package_errors_cross_a_process_pool_intact() -> None:
    import pickle

    from sa_arm.data.errors import EpisodeError
    from sa_arm.errors import CheckpointError, OperatorError, UnknownNameError

    for e in (
        UnknownNameError("mode", "x", ["b", "a"], "a hint"),
        OperatorError("o"),
        CheckpointError("c"),
        EpisodeError(["no a_u", "time not increasing"], path="f.h5", episode="demo_3"),
    ):
        back = pickle.loads(pickle.dumps(e))
        assert type(back) is type(e) and str(back) == str(e)


def test_a_job_run_in_this_process_gets_a_workers_threads_and_its_bits() -> None:
    """``one_thread`` sets torch (and BLAS) to one thread for the job and restores them; so a
    network mode run serially gives the same bits as in a pool of 2 (it gave other last digits
    of alpha and path with torch's default threads)."""
    import torch

    from sa_arm.parallel import one_thread
    from sa_arm.rollout import make_jobs, run_rollouts
    from sa_arm.scene import sample_scenes
    from sa_arm.study import episode_specs

    torch.set_num_threads(2)
    with one_thread():
        assert torch.get_num_threads() == 1
    assert torch.get_num_threads() == 2
    specs = episode_specs(sample_scenes("open", 40, 2), 40, 0, "train")  # batches of 20: torch
    runs = [  # splits their products over threads (batches of 2 it does not)
        run_rollouts(
            make_jobs("planar", "learned", specs, chunk_size=20, max_steps=40),
            backend=backend,
            workers=2,
            progress=False,
        )
        for backend in ("serial", "process")
    ]
    for a, b in zip(*runs):
        assert a.attrs == b.attrs
        for k in a.steps:
            assert (a.steps[k] == b.steps[k]).all(), k
