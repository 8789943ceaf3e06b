"""Helpers for the data tests: a deterministic episode factory, and a writer process.

Run as a script, it appends episodes 0..N-1 (skipping those already in the file) to PATH with a
commit after each, printing ``committed <count>`` after every commit, so a test can SIGKILL it
at any moment and check what is on disk::

    python tests/_data_writer_proc.py PATH N [STEPS [STALL_AT]]

With STALL_AT, the commit of episode STALL_AT stops half-way through writing the temporary
HDF5 file (its group created, datasets partly written), prints ``stalled``, and sleeps, so a
test can kill it deterministically in the middle of an HDF5 write.
"""

from __future__ import annotations

import sys

import numpy as np

from sa_arm.data import Episode, EpisodeWriter

ENV_ARGS = {"world": "planar", "scenes": "open", "dt": 0.05}


def make_episode(index: int, steps: int = 50, *, arm: bool = False, extra: bool = False) -> Episode:
    """A valid episode whose content is a pure function of its arguments."""
    r = np.random.default_rng(index)
    n = steps
    arrays: dict[str, np.ndarray] = {
        "time": np.arange(1, n + 1) * 0.05,
        "position": r.uniform(0, 0.4, (n, 2)),
        "velocity": r.normal(0, 0.1, (n, 2)),
        "a_u": r.normal(0, 0.1, (n, 2)),
        "a_r": r.normal(0, 0.1, (n, 2)),
        "a_s": r.normal(0, 0.1, (n, 2)),
        "alpha": r.uniform(0, 1, n),
        "grasp": r.uniform(size=n) < 0.1,
        "phase": r.integers(0, 5, n),
        "held": r.integers(-1, 4, n),
        "intent_scores": r.dirichlet(np.ones(4), n),
        "goal_position": r.uniform(0, 0.4, (n, 2)),
        "goal_index": r.integers(0, 5, n),
        "contact": r.uniform(size=n) < 0.05,
        "fallback": np.zeros(n, bool),
    }
    if arm:
        arrays |= {
            "joint_q": r.normal(size=(n, 7)),
            "joint_qd": r.normal(size=(n, 7)),
            "ee_position": r.normal(size=(n, 3)),
            "ik_failed": np.zeros(n, bool),
        }
    if extra:
        arrays["heatmap"] = r.uniform(size=(n, 28, 28)).astype(np.float32)
    return Episode.from_arrays(
        arrays,
        scene={"family": "open", "objects": r.uniform(0, 0.4, (4, 2)).tolist(), "target": 1},
        operator={"name": "p03", "gain": 1.5, "lag": 0.1},
        mode="learned@2",
        seed=index,
        world="arm" if arm else "planar",
        participant="p03",
        outcome="SUCCESS",
        success=True,
        completion_time=n * 0.05,
        key=f"planar/learned@2/{index}",
    )


def _stall_at(index: int) -> None:
    import time

    import sa_arm.data.writer as writer_module

    original = writer_module.write_episode

    def write_episode(data, name, ep):  # type: ignore[no-untyped-def]
        if name == f"demo_{index}":
            g = data.create_group(name)
            g.create_dataset("time", data=ep.steps["time"])
            data.file.flush()
            print("stalled", flush=True)
            time.sleep(60)
        original(data, name, ep)

    writer_module.write_episode = write_episode


def main(path: str, n: int, steps: int) -> None:
    with EpisodeWriter(path, ENV_ARGS, commit_every=1, fsync=False) as w:
        print(f"committed {w.num_committed}", flush=True)
        for i in range(n):
            if w.has(i, attr="seed"):
                continue
            w.append(make_episode(i, steps))
            print(f"committed {w.num_committed}", flush=True)


if __name__ == "__main__":
    if len(sys.argv) > 4:
        _stall_at(int(sys.argv[4]))
    main(sys.argv[1], int(sys.argv[2]), int(sys.argv[3]) if len(sys.argv) > 3 else 50)
