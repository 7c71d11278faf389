"""The one rule for every file a command writes (sct_sim.fileio.check_outputs), through the CLI.

Checked before any work: the commands' workers are replaced by ``_no_work``, which fails the
test if it is called, so a refusal that came after the work would show.
"""

import json
import os
import shutil

import pytest

from sct_sim import cli
from sct_sim.demos import DEMO_FILE
from sct_sim.errors import InvalidInputError
from sct_sim.fileio import JSON_REPORT, PNG_FILE, check_outputs
from sct_sim.resources import DEFAULT_SCT, SHIPPED_DEMOS
from sct_sim.sct.sct_file import SCT_FILE
from sct_sim.trials.output import OUTPUT_KINDS

FILES = ["d.npz", "old.png", "other.json", "sct.json"]
PNG = b"\x89PNG\r\n\x1a\n" + b"\0" * 16
REPORT = {"state": "approach", "satisfied": True, "modulation_time_s": 1.0, "mode_time_s": 2.0,
          "n_strokes": 1, "n_commands": 3, "deformation_pct": 4.0}  # fmt: skip


def _no_work(*args, **kwargs):
    raise AssertionError("the command started its work before refusing its output")


def _error(capsys) -> str:
    """The one line a refused command printed."""
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "Traceback" not in err[0], err
    return err[0]


@pytest.fixture
def files(tmp_path, monkeypatch):
    """A folder with two SCTs, demonstrations and a PNG, as the working directory."""
    monkeypatch.chdir(tmp_path)
    shutil.copy(DEFAULT_SCT, "sct.json")
    shutil.copy(DEFAULT_SCT, "other.json")
    shutil.copy(SHIPPED_DEMOS, "d.npz")
    (tmp_path / "old.png").write_bytes(PNG)
    return tmp_path


# Every command that writes a user-named file: its argv with OUT for one output, and the
# function that would start its work.
COMMANDS = {
    "learn": (["learn", "d.npz", "--out", "OUT"], "sct_sim.demos.DemoSet"),
    "adapt": (["adapt", "--scenario", "thermos", "--sct", "sct.json", "--out", "OUT"],
              "sct_sim.users.adapt.adapt"),
    "adapt --report": (["adapt", "--scenario", "thermos", "--sct", "sct.json", "--out",
                        "new.json", "--report", "OUT"], "sct_sim.users.adapt.adapt"),
    "record": (["record", "--scripted", "--out", "OUT"], "sct_sim.sim.load_scenario"),
    "render": (["render", "--out", "OUT"], "sct_sim.sim.load_scenario"),
    "playback --json": (["playback", "d.npz", "--json", "OUT"],
                        "sct_sim.demos.DemoSet"),
    "playback --plot": (["playback", "d.npz", "--plot", "OUT"],
                        "sct_sim.demos.DemoSet"),
    "trials": (["trials", "--n", "1", "--out", "OUT"], "sct_sim.trials.run_trials"),
    "trials --plot": (["trials", "--n", "1", "--plot", "OUT"],
                      "sct_sim.trials.run_trials"),
    "bench gc": (["bench", "gc", "--json", "OUT"], "sct_sim.benchmarks.gc.run_benchmark"),
    "bench kmp": (["bench", "kmp", "--json", "OUT"], "sct_sim.benchmarks.kmp.run_benchmark"),
    "bench kmp --png": (["bench", "kmp", "--png", "OUT"], "sct_sim.benchmarks.kmp.run_benchmark"),
    "bench sim": (["bench", "sim", "--json", "OUT"], "sct_sim.benchmarks.sim.run_benchmark"),
    "bench trials": (["bench", "trials", "--json", "OUT"],
                     "sct_sim.benchmarks.trials.run_benchmark"),
    "bench sweep": (["bench", "sweep", "--json", "OUT"],
                    "sct_sim.benchmarks.sweep.run_benchmark"),
    "bench startup": (["bench", "startup", "--json", "OUT"],
                      "sct_sim.benchmarks.startup.run_benchmark"),
    "bench all": (["bench", "all", "--json", "OUT"], "sct_sim.benchmarks.all.run_benchmark"),
}  # fmt: skip


def _refused(command, out, monkeypatch, capsys) -> str:
    argv, worker = COMMANDS[command]
    monkeypatch.setattr(worker, _no_work)
    flag = argv[argv.index("OUT") - 1]
    assert cli.main([str(out) if a == "OUT" else a for a in argv]) == 2
    line = _error(capsys)
    assert f"{flag} {out}:" in line
    return line


@pytest.mark.parametrize("command", COMMANDS)
def test_an_output_in_a_folder_that_cannot_be_made_is_refused_before_the_work(
    command, files, monkeypatch, capsys
):
    out = "/proc/sct_sim_nowhere/out.file"  # /proc takes no new files, even from root
    assert "cannot write in /proc" in _refused(command, out, monkeypatch, capsys)


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into a read-only folder")
@pytest.mark.parametrize("command", ["learn", "adapt --report", "render", "bench kmp --png"])
def test_an_output_in_a_read_only_folder_is_refused_before_the_work(
    command, files, monkeypatch, capsys
):
    folder = files / "ro"
    folder.mkdir()
    folder.chmod(0o555)
    try:
        line = _refused(command, folder / "out.file", monkeypatch, capsys)
    finally:
        folder.chmod(0o755)
    assert "Permission denied" in line


@pytest.mark.parametrize("command", COMMANDS)
def test_an_output_over_a_file_of_another_kind_is_refused_and_the_file_kept(
    command, files, monkeypatch, capsys
):
    # An SCT is never replaced by another kind; an SCT output refuses a PNG instead.
    victim = "old.png" if command in ("learn", "adapt") else "other.json"
    before = (files / victim).read_bytes()
    line = _refused(command, victim, monkeypatch, capsys)
    assert "refusing to replace a file that is not" in line
    assert (files / victim).read_bytes() == before


@pytest.mark.parametrize("command", COMMANDS)
def test_a_symlink_loop_as_an_output_is_one_line(command, files, monkeypatch, capsys):
    os.symlink("loop", files / "loop")
    assert "Too many levels of symbolic links" in _refused(command, "loop", monkeypatch, capsys)


def test_learn_onto_its_own_input_leaves_it_byte_identical(files, monkeypatch, capsys):
    before = (files / "d.npz").read_bytes()
    monkeypatch.setattr("sct_sim.sct.learn_sct", _no_work)
    assert cli.main(["learn", "d.npz", "--out", "d.npz"]) == 2
    line = "sct-sim learn: error: --out d.npz: is the same file as the input demos d.npz"
    assert _error(capsys) == line
    assert (files / "d.npz").read_bytes() == before


@pytest.mark.parametrize(
    "argv",
    [
        ["learn", "d.npz", "--out", "link"],
        ["playback", "d.npz", "--plot", "link"],
        ["adapt", "--scenario", "thermos", "--sct", "sct.json", "--out", "link"],
        ["trials", "--n", "1", "--sct", "sct.json", "--out", "link"],
    ],
)
def test_a_symlink_to_an_input_as_output_is_refused(argv, files, capsys):
    target = argv[1] if argv[0] in ("learn", "playback") else "sct.json"
    before = (files / target).read_bytes()
    os.symlink(target, files / "link")
    assert cli.main(argv) == 2
    assert "link: is the same file as the input" in _error(capsys)
    assert os.readlink(files / "link") == target and (files / target).read_bytes() == before


def test_a_hard_link_to_an_input_as_output_is_refused(files, capsys):
    os.link(files / "d.npz", files / "hard.npz")
    assert cli.main(["learn", "d.npz", "--out", "hard.npz"]) == 2
    assert "is the same file as the input demos" in _error(capsys)


@pytest.mark.parametrize(
    "argv",
    [
        ["adapt", "--scenario", "thermos", "--sct", "sct.json", "--out", "x.json",
         "--report", "x.json"],
        ["adapt", "--scenario", "thermos", "--sct", "sct.json", "--out", "x.json",
         "--report", "./sub/../x.json"],
        ["trials", "--n", "1", "--out", "r.json", "--csv", "r.json"],
        ["bench", "kmp", "--json", "x", "--png", "x"],
        ["playback", "d.npz", "--json", "x", "--plot", "x"],
    ],
)  # fmt: skip
def test_two_outputs_on_one_file_are_refused_before_the_work(argv, files, monkeypatch, capsys):
    for worker in ("sct_sim.users.adapt.adapt", "sct_sim.trials.run_trials",
                   "sct_sim.benchmarks.kmp.run_benchmark", "sct_sim.demos.DemoSet"):
        monkeypatch.setattr(worker, _no_work)
    assert cli.main(argv) == 2
    assert "is the same file as the output" in _error(capsys)
    assert sorted(p.name for p in files.iterdir()) == FILES


@pytest.fixture
def fake_adapt(monkeypatch):
    """``adapt`` without the simulation: the shipped SCT and a report, at once."""
    from sct_sim.sct import SharedControlTemplate

    def adapt(scenario, sct, *args, **kwargs):
        return SharedControlTemplate.load(sct), dict(REPORT)

    monkeypatch.setattr("sct_sim.users.adapt.adapt", adapt)


def test_adapt_replaces_files_of_their_own_kind(files, fake_adapt, capsys):
    argv = ["adapt", "--scenario", "thermos", "--sct", "sct.json", "--out", "a.json",
            "--report", "r.json"]  # fmt: skip
    (files / "a.json").write_text("")  # an empty file holds nothing to lose
    for _ in range(2):  # the second run replaces an SCT and a report
        assert cli.main(argv) == 0
        assert (files / "a.json").read_text() == (files / "sct.json").read_text()
        assert json.loads((files / "r.json").read_text()) == REPORT


def test_adapt_writes_neither_file_when_one_cannot_be_written(files, fake_adapt, monkeypatch,
                                                             capsys):
    """The disk fills up as the report is written (after the check): the SCT, written
    first, is not put in place either, and no temporary file is left."""
    import tempfile

    real = tempfile.mkstemp

    def mkstemp(prefix="", suffix="", dir=None):
        if prefix.startswith(".r.json.") and suffix == ".tmp":
            raise OSError(28, "No space left on device")
        return real(prefix=prefix, suffix=suffix, dir=dir)

    monkeypatch.setattr(tempfile, "mkstemp", mkstemp)
    argv = ["adapt", "--scenario", "thermos", "--sct", "sct.json", "--report", "r.json",
            "--out", "a.json"]  # fmt: skip
    assert cli.main(argv) == 2
    assert _error(capsys) == "sct-sim adapt: error: r.json: cannot write (No space left on device)"
    assert sorted(p.name for p in files.iterdir()) == FILES


# ------------------------------------------------------------------ the rule itself
KINDS = {
    "SCT": (SCT_FILE, lambda p: shutil.copy(DEFAULT_SCT, p)),
    "demos": (DEMO_FILE, lambda p: shutil.copy(SHIPPED_DEMOS, p)),
    "PNG": (PNG_FILE, lambda p: p.write_bytes(PNG)),
    "report": (JSON_REPORT, lambda p: p.write_text('{"rows": []}')),
    "trials JSON": (OUTPUT_KINDS["json"][0],
                    lambda p: p.write_text('{"config": {}, "summary": {}, "trials": []}')),
    "trials CSV": (OUTPUT_KINDS["csv"][0], lambda p: p.write_text("seed,success,reason,time_s,"
                   "path_length_m,finger_table_contacts,trigger_time_s,max_lift_m,max_tilt_deg,"
                   "object_x,object_y,object_moved_m\n1,True,,1,1,0,1,1,1,1,1,0\n")),
}  # fmt: skip


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("existing", KINDS)
def test_an_existing_file_is_replaced_only_by_its_own_kind(kind, existing, tmp_path):
    path = tmp_path / "f"
    KINDS[existing][1](path)
    same = kind == existing or (kind == "report" and existing == "trials JSON")
    if same:
        assert check_outputs([("--o", path, KINDS[kind][0])]) == {"--o": path}
    else:
        with pytest.raises(InvalidInputError, match="refusing to replace a file that is not"):
            check_outputs([("--o", path, KINDS[kind][0])])


def test_what_is_not_a_regular_file_is_never_replaced(tmp_path):
    with pytest.raises(InvalidInputError, match="--o /dev/null: is not a regular file"):
        check_outputs([("--o", "/dev/null", JSON_REPORT)])
    with pytest.raises(InvalidInputError, match="is a directory"):
        check_outputs([("--o", tmp_path, JSON_REPORT)])
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    with pytest.raises(InvalidInputError, match=r"a_file/x: cannot write \(Not a directory\)"):
        check_outputs([("--o", blocker / "x", JSON_REPORT)])
