import json
import subprocess
import sys

import pytest

import sa_arm.cli
from sa_arm.cli import main
from sa_arm.data import EpisodeFile


def test_collect_and_evaluate_smoke(tmp_path, capsys):
    out = tmp_path / "d.h5"
    assert main(["collect", "--episodes", "6", "--out", str(out), "--backend", "serial"]) == 0
    f = EpisodeFile(out)
    assert len(f) == 6
    ep = f.load(0)
    assert ep.attrs["mode"] == "direct" and ep.attrs["participant"].startswith("T")
    # Resume: nothing duplicated.
    assert main(["collect", "--episodes", "8", "--out", str(out), "--backend", "serial"]) == 0
    assert len(EpisodeFile(out)) == 8
    # A file is one run: another mode or seed is refused, and the file is left as it was.
    before = out.read_bytes()
    for flags, message in (
        (["--mode", "linear-aggressive"], "holds direct episodes; --mode linear-aggressive"),
        (["--seed", "5"], "collected with another --seed than 5"),
    ):
        argv = ["collect", "--episodes", "8", "--out", str(out), "--backend", "serial", *flags]
        assert main(argv) == 2
        assert message in capsys.readouterr().err
        assert out.read_bytes() == before
    js = tmp_path / "e.json"
    code = main(
        [
            "evaluate",
            "--scenes",
            "obstacles",
            "--modes",
            "direct",
            "--episodes",
            "4",
            "--seed",
            "1",
            "--participants",
            "heldout",
            "--json",
            str(js),
            "--backend",
            "serial",
        ]
    )
    assert code == 0
    row = json.loads(js.read_text())["results"][0]
    for k in (
        "world",
        "scenes",
        "mode",
        "episodes",
        "success_rate",
        "completion_time_mean",
        "completion_time_ci95",
        "path_length_mean",
        "disagreement_deg_mean",
        "alpha_mean",
    ):
        assert k in row


def test_unknown_names_give_clear_errors(tmp_path, capsys):
    assert (
        main(
            [
                "evaluate",
                "--modes",
                "telepathy",
                "--episodes",
                "1",
                "--json",
                str(tmp_path / "x.json"),
            ]
        )
        == 2
    )
    err = capsys.readouterr().err
    assert "unknown mode 'telepathy'" in err and "valid names" in err and "direct" in err
    assert main(["evaluate", "--participants", "nobody", "--json", str(tmp_path / "x.json")]) == 2


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["evaluate", "--arm-jerk", "50"], "--arm-jerk: applies to --world arm, not 'planar'"),
        (["evaluate", "--no-arm-grown-obstacles"], "--no-arm-grown-obstacles: applies to --world"),
        (["evaluate", "--world", "arm", "--arm-jerk", "0"], "--arm-jerk: expected a finite jerk"),
        (["transfer", "--arm-jerk", "nan"], "--arm-jerk: expected a finite jerk limit >= 0.01"),
        (["transfer", "--arm-jerk", "1e-12"], "--arm-jerk: expected a finite jerk limit >= 0.01"),
    ],
)
def test_arm_options_are_checked_before_any_work(tmp_path, capsys, argv, message):
    out = tmp_path / "out.json"
    assert main([*argv, "--episodes", "1", "--json", str(out)]) == 2
    assert message in capsys.readouterr().err
    assert not out.exists()


@pytest.mark.parametrize(
    ("argv", "flag", "minimum", "given"),
    [
        (["evaluate", "--episodes", "0"], "--episodes", 1, 0),
        (["evaluate", "--episodes", "-3"], "--episodes", 1, -3),
        (["transfer", "--episodes", "0"], "--episodes", 1, 0),
        (["collect", "--workers", "0"], "--workers", 1, 0),
        (["aggregate", "--episodes-per-round", "0"], "--episodes-per-round", 1, 0),
        (["report", "--transfer-episodes", "0"], "--transfer-episodes", 1, 0),
        (["check-kinematics", "--configurations", "0"], "--configurations", 1, 0),
        (["arm-tracking", "--episodes", "0"], "--episodes", 1, 0),
        (["train", "intent", "--epochs", "0"], "--epochs", 1, 0),
    ],
)
def test_counts_out_of_range_are_refused_before_any_work(
    tmp_path, capsys, argv, flag, minimum, given
):
    # a run of no episodes used to write a table of NaN; nothing is written now
    out = tmp_path / "out.json"
    extra = {"aggregate": ["--out", str(tmp_path / "agg")], "report": ["--out", str(tmp_path)]}
    extra.update({"collect": ["--out", str(tmp_path / "e.h5")], "train": []})
    tail = extra.get(argv[0], ["--json", str(out)])
    assert main(argv + tail) == 2
    err = capsys.readouterr().err
    assert f"{flag}: expected at least {minimum}, got {given}" in err
    assert not out.exists() and not (tmp_path / "e.h5").exists()
    assert not (tmp_path / "agg").exists()


def test_a_file_the_code_no_longer_reproduces_is_not_resumed(tmp_path, capsys):
    """A file recorded by code that behaves otherwise (here: one stored path moved by 1 mm,
    as a change of the participants would move it) is refused on resume, naming the episode,
    and left as it was; before, the resume found every episode present and wrote nothing."""
    import h5py

    out = tmp_path / "d.h5"
    argv = ["collect", "--episodes", "4", "--out", str(out), "--backend", "serial"]
    assert main(argv) == 0
    assert main(argv) == 0  # the same code: resumed
    with h5py.File(out, "r+") as f:
        f["data/demo_2/position"][5:] += 1e-3
    before = out.read_bytes()
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "episode 2 as stored is not what this code records for it (its gripper path " in err
    assert "differs by up to 0.001 m)" in err and "collect into a new --out" in err
    assert out.read_bytes() == before


def test_console_script_runs():
    """The installed ``sa-arm`` entry point (pyproject's [project.scripts]), and the module."""
    import os
    import shutil
    import sysconfig

    dirs = [sysconfig.get_path("scripts"), sysconfig.get_path("scripts", f"{os.name}_user")]
    script = shutil.which("sa-arm", path=os.pathsep.join(dirs)) or shutil.which("sa-arm")
    assert script is not None, f"the sa-arm console script is not installed (looked in {dirs})"
    for argv in ([script, "--help"], [sys.executable, "-m", "sa_arm.cli", "--help"]):
        r = subprocess.run(argv, capture_output=True, text=True)
        assert r.returncode == 0 and "evaluate" in r.stdout, argv


@pytest.mark.parametrize("command", ["evaluate", "transfer"])
def test_a_mode_given_twice_is_refused(tmp_path, capsys, command):
    # its two result rows would overwrite each other in the JSON
    out = tmp_path / "x.json"
    argv = [command, "--modes", "direct,learned,direct", "--episodes", "1", "--json", str(out)]
    assert main(argv) == 2
    assert "--modes: 'direct' given more than once" in capsys.readouterr().err
    assert not out.exists()


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["evaluate", "--json", "{dir}"], "--json {dir}: is a directory, expected a file path"),
        (
            ["evaluate", "--json", "{dir}/ok.json", "--markdown", "{dir}"],
            "--markdown {dir}: is a directory",
        ),
        (["bench", "--json", "{file}/x.json"], "--json {file}/x.json: {file} is a file"),
        (["report", "--out", "{file}"], "--out {file}: is a file, expected a directory"),
        (["replay", "{file}", "--html", "{dir}"], "--html {dir}: is a directory"),
    ],
)
def test_unwritable_outputs_are_refused_before_any_work(tmp_path, capsys, argv, message):
    existing = tmp_path / "old.json"
    existing.write_text('{"kept": true}')
    fill = {"dir": str(tmp_path), "file": str(existing)}
    assert main([a.format(**fill) for a in argv]) == 2
    assert message.format(**fill) in capsys.readouterr().err
    assert existing.read_text() == '{"kept": true}'
    assert sorted(p.name for p in tmp_path.iterdir()) == ["old.json"]


@pytest.mark.parametrize(
    ("modes", "message"),
    [
        ("direct@2", "only learned and learned-linear have rounds (@R)"),
        ("direct,,learned", "an empty name between commas"),
        ("telepathy", "learned@R, learned-linear@R: the model of aggregation round R"),
    ],
)
def test_mode_lists_are_parsed_strictly(tmp_path, capsys, modes, message):
    out = tmp_path / "x.json"
    assert main(["evaluate", "--modes", modes, "--episodes", "1", "--json", str(out)]) == 2
    assert message in capsys.readouterr().err and not out.exists()


def test_view_refuses_a_zero_frame_rate_and_an_unknown_mode_before_serving(capsys):
    assert main(["view", "--fps", "0", "--hold", "0"]) == 2
    assert "--fps: expected a finite value in (0, inf), got 0.0" in capsys.readouterr().err
    assert main(["view", "--mode", "telepathy", "--hold", "0"]) == 2
    err = capsys.readouterr().err
    assert "unknown mode 'telepathy'" in err and "meshcat" not in err


def test_a_missing_checkpoint_of_a_later_mode_is_refused_before_the_first_runs(tmp_path, capsys):
    out = tmp_path / "x.json"
    argv = ["evaluate", "--modes", "direct,learned@9", "--episodes", "2", "--json", str(out)]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "learned@9: no checkpoint" in err and "arbitration_open_r9.pt" in err
    assert not out.exists()


def test_check_kinematics_writes_its_contract(tmp_path):
    """ARCHITECTURE.md's fields; MuJoCo's kinematics agree with Pinocchio's on the URDF to
    rounding (both are exact rigid-body kinematics of the same model)."""
    out = tmp_path / "k.json"
    assert main(["check-kinematics", "--configurations", "5", "--json", str(out)]) == 0
    d = json.loads(out.read_text())
    assert d["configurations"] == 5
    for key in ("max_position_error_m", "max_rotation_error_rad", "max_jacobian_error"):
        assert 0.0 <= d[key] < 1e-9, (key, d[key])


def test_fitts_finds_movement_time_rising_with_the_index_of_difficulty(tmp_path):
    """Fitts' law (Shannon form, MacKenzie 1992): MT = a + b log2(A/W + 1) with b > 0, which
    the participant model does not contain. The written fit is the least-squares line through
    the written conditions, with the index of difficulty recomputed from A and W."""
    import numpy as np

    out = tmp_path / "f.json"
    assert main(["fitts", "--json", str(out)]) == 0  # the held-out people, 8 reaches each
    d = json.loads(out.read_text())
    ids = np.array([np.log2(c["A_m"] / c["W_m"] + 1) for c in d["conditions"]])
    mt = np.array([c["MT_mean_s"] for c in d["conditions"]])
    b, a = np.polyfit(ids, mt, 1)
    assert d["a_s"] == pytest.approx(a) and d["b_s_per_bit"] == pytest.approx(b)
    r2 = 1 - np.sum((mt - (a + b * ids)) ** 2) / np.sum((mt - mt.mean()) ** 2)
    assert d["r2"] == pytest.approx(r2)
    assert b > 0.2 and r2 > 0.7  # measured: 0.63 s/bit, R^2 0.82 (people: R^2 > 0.9)
    assert all(c["acquired"] == 1.0 for c in d["conditions"])


@pytest.mark.parametrize("backend", ["serial", "process"])
def test_an_error_in_a_plug_in_operator_names_where_it_was_raised(
    tmp_path, capsys, monkeypatch, backend
):
    argv = ["evaluate", "--operator", "_bad_operator:raises", "--modes", "direct"]
    argv += ["--episodes", "2", "--json", str(tmp_path / "e.json"), "--backend", backend]
    monkeypatch.delenv("SA_ARM_TRACEBACK", raising=False)
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "error: a bug in the plug-in (raised at " in err and "_bad_operator.py:" in err
    assert " in act); set SA_ARM_TRACEBACK=1 for the traceback" in err
    monkeypatch.setenv("SA_ARM_TRACEBACK", "1")
    with pytest.raises(ValueError, match="a bug in the plug-in"):
        main(argv)


@pytest.mark.parametrize("backend", ["serial", "process"])
def test_an_error_in_a_plug_in_factory_names_where_it_was_raised(
    tmp_path, capsys, monkeypatch, backend
):
    """The factory itself raises: the one-line error names its file and line, as for ``act``
    (before, only the message: the frame was on the error it was raised from)."""
    argv = ["evaluate", "--operator", "_bad_operator:factory_raises", "--modes", "direct"]
    argv += ["--episodes", "2", "--json", str(tmp_path / "e.json"), "--backend", backend]
    monkeypatch.delenv("SA_ARM_TRACEBACK", raising=False)
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "failed: RuntimeError: boom in factory (raised at " in err
    assert "_bad_operator.py:" in err and " in factory_raises)" in err


def test_a_plug_in_with_a_syntax_error_gets_one_line_naming_its_file_and_line(
    tmp_path, capsys, monkeypatch
):
    (tmp_path / "broken_op.py").write_text("def factory(seed):\n    return (\n")
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("SA_ARM_TRACEBACK", raising=False)
    argv = ["evaluate", "--operator", "broken_op:factory", "--episodes", "1"]
    assert main([*argv, "--json", str(tmp_path / "e.json")]) == 2
    err = capsys.readouterr().err
    assert "--operator 'broken_op:factory': cannot load: SyntaxError in " in err
    assert "broken_op.py, line 2" in err and err.count("\n") == 1


def test_errors_raised_by_sa_arm_itself_carry_no_location(tmp_path, capsys):
    assert main(["evaluate", "--episodes", "0", "--json", str(tmp_path / "e.json")]) == 2
    err = capsys.readouterr().err
    assert "error:" in err and "raised at" not in err


def test_ctrl_c_exits_130_with_one_line(capsys):
    from types import SimpleNamespace

    from sa_arm.cli import _run

    def interrupted(cfg):
        raise KeyboardInterrupt

    assert _run("evaluate", interrupted, SimpleNamespace()) == 130
    err = capsys.readouterr().err
    assert err.startswith("sa-arm evaluate: interrupted;") and err.count("\n") == 1


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (
            ["train", "motion", "--data", "{f}", "--out", "{f}"],
            "--out {f}: is also the input --data",
        ),
        (["train", "intent", "--data", "{f}", "--out", "{d}/./f.h5"], "is also the input --data"),
        (["replay", "{f}", "--html", "{f}"], "--html {f}: is also the input episodes"),
        (
            ["evaluate", "--intent", "{f}", "--json", "{f}"],
            "--json {f}: is also the input --intent",
        ),
        (
            ["evaluate", "--json", "{d}/r.json", "--markdown", "{d}/r.json"],
            "--markdown {d}/r.json: is also the output --json",
        ),
    ],
)
def test_an_output_that_is_an_input_or_another_output_is_refused(tmp_path, capsys, argv, message):
    """The input would be overwritten (or one output lost): refused before any work, and the
    file is left byte for byte."""
    f = tmp_path / "f.h5"
    f.write_bytes(b"saved data")
    args = [a.format(f=f, d=tmp_path) for a in argv]
    assert main(args) == 2
    assert message.format(f=f, d=tmp_path) in capsys.readouterr().err
    assert f.read_bytes() == b"saved data"
    assert not (tmp_path / "r.json").exists()


@pytest.mark.parametrize("backend", ["serial", "process"])
def test_any_exception_raised_in_a_plug_in_gets_the_one_line_error(
    tmp_path, capsys, monkeypatch, backend
):
    """A KeyError (or AttributeError...) in the user's operator: its type, message and line,
    exit 2, not a traceback with exit 1; a bug of sa_arm's own still shows its traceback."""
    argv = ["evaluate", "--operator", "_bad_operator:key_error", "--modes", "direct"]
    argv += ["--episodes", "2", "--json", str(tmp_path / "e.json"), "--backend", backend]
    monkeypatch.delenv("SA_ARM_TRACEBACK", raising=False)
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "error: KeyError: 'missing' (raised at " in err and "_bad_operator.py:" in err

    import functools
    import operator

    # a KeyError with no frame outside sa_arm (a C function stands in for sa_arm's code)
    monkeypatch.setattr(sa_arm.cli, "cmd_evaluate", functools.partial(operator.getitem, {}))
    with pytest.raises(KeyError):
        main(["evaluate", "--json", str(tmp_path / "x.json")])


def test_a_mismatched_arbiter_is_refused_before_any_episode(tmp_path, capsys, monkeypatch):
    """--arbitration of the wrong kind, or of the other blend than a listed learned mode:
    refused in the preflight, before the direct episodes run (they ran first before)."""
    import sa_arm.arm_rollout
    import sa_arm.rollout
    from sa_arm.policy.defaults import checkpoint_dir

    ran = []
    for module, name in ((sa_arm.rollout, "run_planar"), (sa_arm.arm_rollout, "run_arm")):
        real = getattr(module, name)
        monkeypatch.setattr(module, name, lambda job, real=real: ran.append(1) or real(job))
    ck = checkpoint_dir()
    cases = [
        (
            ["evaluate", "--modes", "direct,learned", "--arbitration", str(ck / "intent.pt")],
            "holds the 'intent' network, expected 'arbitration'",
        ),
        (
            ["transfer", "--arbitration", str(ck / "arbitration_open.pt")],
            "mode 'learned-linear' uses the linear blend",
        ),
    ]
    for argv, message in cases:
        out = tmp_path / "o.json"
        assert main([*argv, "--episodes", "2", "--backend", "serial", "--json", str(out)]) == 2
        assert message in capsys.readouterr().err
    assert ran == [] and not (tmp_path / "o.json").exists()


def test_command_configs_import_no_viewer_and_the_command_list_imports_no_torch() -> None:
    """Every command's configuration builds without meshcat (and IPython with it), which loads
    only when a viewer runs; ``sa-arm --help`` lists the commands without importing torch."""
    import subprocess
    import sys

    code = (
        "import sys, sa_arm.cli as c\n"
        "try:\n    c.main(['--help'])\nexcept SystemExit:\n    pass\n"
        "print('torch' in sys.modules)\n"
        "[c._config(n) for n in c.COMMANDS]\n"
        "print(sorted(m for m in ('meshcat', 'IPython') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.strip().splitlines()[-2:] == ["False", "[]"]


def test_the_command_list_shows_each_config_docstring() -> None:
    """The top-level help reads each config's docstring from source without importing it;
    it must be the docstring the imported class has."""
    import inspect

    from sa_arm import cli

    for name in cli.COMMANDS:
        assert cli._docstring(name) == inspect.cleandoc(cli._config(name).__doc__ or ""), name
        assert callable(cli._handler(name)), name


def test_a_frame_of_a_compiled_extension_is_not_taken_for_a_plug_in() -> None:
    """A Cython module's frames name a source path relative to nowhere (pyzmq's
    ``zmq/backend/cython/_zmq.py``); such an error was reported as "raised at" that file, as if
    it were the user's code."""
    from sa_arm.cli import _user_frame

    code = compile("raise RuntimeError('again')", "zmq/backend/cython/_zmq.py", "exec")
    try:
        exec(code)
    except RuntimeError as exc:
        only_compiled = exc.with_traceback(exc.__traceback__.tb_next)  # without this test's
        assert _user_frame(only_compiled) == ""
